"""The rig's CAN protocol for the HIL harness: DBC encode/decode with E2E, candump logs.

The protocol is firmware/rig.dbc (the one source of truth, read with cantools) plus the E2E
rules of firmware/README.md: byte 0 is a CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xorout 0xFF)
over the CAN ID as two little-endian bytes and payload bytes 1..7; the low nibble of byte 1
is a 4-bit alive counter per ID. This module is the harness's own small copy so HIL tests do
not depend on the host tools they are testing.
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

ROOT = Path(__file__).resolve().parent.parent.parent
DBC = ROOT / "firmware" / "rig.dbc"

PLANT_IDS = {0x030, 0x110, 0x111, 0x118}
CTRL_IDS = {0x020, 0x100, 0x108, 0x300, 0x301, 0x302, 0x303, 0x304}
HOST_IDS = {0x010, 0x040, 0x200, 0x201}


def _crc_table() -> list[int]:
    table = []
    for b in range(256):
        c = b
        for _ in range(8):
            c = ((c << 1) ^ 0x1D) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table.append(c)
    return table


_TABLE = _crc_table()


def crc8(data: bytes) -> int:
    """CRC-8 SAE J1850; crc8(b"123456789") == 0x4B."""
    c = 0xFF
    for b in data:
        c = _TABLE[c ^ b]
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


def _value_table(name: str) -> dict[int, str]:
    spec = database().dbc
    assert spec is not None
    return {int(v): str(k) for v, k in spec.value_tables[name].items()}


# The DBC's value tables (the build's rig_enums.h comes from the same ones).
STATES = _value_table("CTRL_STATE")
REQUESTS = {name: value for value, name in _value_table("CTRL_REQ").items()}


class Encoder:
    """Encodes DBC messages by name with a running alive counter per ID and the CRC."""

    def __init__(self) -> None:
        self.alive: dict[int, int] = {}

    def encode(self, name: str, **signals: float) -> tuple[int, bytes]:
        msg = database().get_message_by_name(name)
        values = {s.name: 0 for s in msg.signals}
        values.update(signals)
        raw = bytearray(msg.encode(values, scaling=True, strict=True))
        alive = self.alive.get(msg.frame_id, 0)
        raw[1] = (raw[1] & 0xF0) | alive
        raw[0] = frame_crc(msg.frame_id, raw)
        self.alive[msg.frame_id] = (alive + 1) & 0x0F
        return msg.frame_id, bytes(raw)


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


def decoded_log(path: Path, ids: set[int] | None = None) -> list[tuple[float, int, dict[str, Any]]]:
    """(t, id, signals) of every valid frame in a candump log, optionally only ``ids``."""
    out = []
    for fr in read_candump(path):
        if ids is not None and fr.can_id not in ids:
            continue
        sig = decode(fr.can_id, fr.data)
        if sig is not None:
            out.append((fr.t_s, fr.can_id, sig))
    return out
