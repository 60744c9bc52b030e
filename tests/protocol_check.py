"""The tests' own check of the bus protocol, independent of the code they test (rig_host,
the firmware's codec): the HIL tests, tests/python/firmware/ and the VM scripts use it.

firmware/rig.dbc (read with cantools) plus the E2E rules of firmware/README.md: byte 0 is a
CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xorout 0xFF) over the CAN ID as two little-endian
bytes and payload bytes 1..7. Deliberately a separate small copy of rig_host.protocol's CRC:
a test that checked frames with the code that made them could not fail on a shared bug.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import cantools
from cantools.database.can import Database

DBC = Path(__file__).resolve().parents[1] / "firmware" / "rig.dbc"


def crc8(data: bytes) -> int:
    """CRC-8 SAE J1850, bit by bit; crc8(b"123456789") == 0x4B."""
    c = 0xFF
    for b in data:
        c ^= b
        for _ in range(8):
            c = ((c << 1) ^ 0x1D) & 0xFF if c & 0x80 else (c << 1) & 0xFF
    return c ^ 0xFF


def frame_crc(can_id: int, payload: bytes) -> int:
    return crc8(bytes((can_id & 0xFF, (can_id >> 8) & 0xFF)) + bytes(payload[1:8]))


def crc_ok(can_id: int, payload: bytes) -> bool:
    return len(payload) == 8 and payload[0] == frame_crc(can_id, payload)


@cache
def database() -> Database:
    db = cantools.database.load_file(str(DBC))
    assert isinstance(db, Database)
    return db


def sender_ids(node: str) -> set[int]:
    """Frame IDs the DBC lists as sent by ``node`` (PLANT, CTRL, HOST)."""
    return {m.frame_id for m in database().messages if node in m.senders}


def decode(can_id: int, data: bytes) -> dict[str, Any] | None:
    """Decoded signals of a well-formed frame (DLC 8, CRC good, known ID), else None."""
    if not crc_ok(can_id, data):
        return None
    try:
        msg = database().get_message_by_frame_id(can_id)
    except KeyError:
        return None
    return dict(msg.decode(data, decode_choices=False, scaling=True))


@dataclass(frozen=True)
class LoggedFrame:
    t_s: float  # receive time, CLOCK_REALTIME [s]
    can_id: int
    data: bytes


_LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]+)#([0-9A-Fa-f]*)\s*$")


def read_candump(path: Path) -> Iterator[LoggedFrame]:
    """Frames of a candump `-l`/`-L` log (``(ts) iface ID#DATA`` lines); others are skipped."""
    with path.open() as f:
        for line in f:
            m = _LINE.match(line)
            if m:
                yield LoggedFrame(float(m.group(1)), int(m.group(3), 16), bytes.fromhex(m.group(4)))


def alive_errors(frames: list[LoggedFrame], stale_s: float = 0.1) -> tuple[int, int]:
    """(repeated, skipped) alive counters of the well-formed frames (DLC 8, CRC good, known
    ID) as the receivers judge them (firmware/README.md): per ID, a repeat is rejected, a
    jump counts the frames it skipped, and the first frame after `stale_s` of silence
    (receive time) resynchronises."""
    known = {m.frame_id for m in database().messages}
    last: dict[int, tuple[int, float]] = {}
    repeated = skipped = 0
    for fr in frames:
        if fr.can_id not in known or not crc_ok(fr.can_id, fr.data):
            continue
        counter = fr.data[1] & 0x0F
        prev = last.get(fr.can_id)
        if prev is None or fr.t_s - prev[1] > stale_s:
            last[fr.can_id] = (counter, fr.t_s)
            continue
        delta = (counter - prev[0]) % 16
        if delta == 0:
            repeated += 1
            continue
        skipped += delta - 1
        last[fr.can_id] = (counter, fr.t_s)
    return repeated, skipped
