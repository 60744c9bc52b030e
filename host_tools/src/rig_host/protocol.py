"""The rig's CAN protocol on the host side: the DBC (firmware/rig.dbc) and its end-to-end
protection, mirrored from firmware/README.md ("E2E protection"):

- byte 0 is a CRC-8 SAE J1850 (poly 0x1D, init 0xFF, final XOR 0xFF, not reflected) over
  the CAN ID as two little-endian bytes (id & 0xFF, id >> 8) and then payload bytes 1..7;
- byte 1 bits 0..3 is a 4-bit alive counter, +1 per frame per ID, wrapping 15 -> 0.

`AliveChecker` applies the receiver's rules: repeat (delta 0) rejected, delta 2..15 accepted
but counted as skipped, and the first frame (or the first after the channel went stale)
accepted with any counter.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cantools.database.can import Database

from rig_host import dbcgen
from rig_host.errors import RigError
from rig_host.lcmtypes import package_data, repo_root

CRC8_POLY = 0x1D
CRC8_INIT = 0xFF
CRC8_XOR = 0xFF
FRAME_LEN = 8


def _table() -> list[int]:
    out = []
    for b in range(256):
        c = b
        for _ in range(8):
            c = ((c << 1) ^ CRC8_POLY) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        out.append(c)
    return out


_CRC_TABLE = _table()


def crc8(data: bytes, init: int = CRC8_INIT) -> int:
    """CRC-8 SAE J1850: crc8(b"123456789") == 0x4B, crc8(bytes(4)) == 0x59."""
    c = init
    for b in data:
        c = _CRC_TABLE[c ^ b]
    return c ^ CRC8_XOR


def frame_crc(can_id: int, payload: bytes) -> int:
    """The E2E CRC of an 8-byte frame (byte 0 is not covered)."""
    return crc8(bytes((can_id & 0xFF, (can_id >> 8) & 0xFF)) + bytes(payload[1:FRAME_LEN]))


def protect(can_id: int, payload: bytearray, alive: int) -> None:
    """Write the alive counter (low nibble of byte 1) and then the CRC into `payload`."""
    payload[1] = (payload[1] & 0xF0) | (alive & 0x0F)
    payload[0] = frame_crc(can_id, payload)


def crc_ok(can_id: int, payload: bytes) -> bool:
    return len(payload) == FRAME_LEN and payload[0] == frame_crc(can_id, payload)


def alive_of(payload: bytes) -> int:
    return payload[1] & 0x0F


@dataclass
class AliveVerdict:
    accepted: bool
    repeated: bool = False
    skipped: int = 0  # frames missed before this one (delta - 1)


class AliveChecker:
    """Per-ID alive-counter check with resynchronisation after `stale_s` of silence."""

    def __init__(self, stale_s: float = 0.1) -> None:
        self.stale_s = stale_s
        self._last: dict[int, tuple[int, float]] = {}

    def check(self, can_id: int, counter: int, now_s: float) -> AliveVerdict:
        last = self._last.get(can_id)
        if last is None or now_s - last[1] > self.stale_s:
            self._last[can_id] = (counter, now_s)
            return AliveVerdict(True)
        delta = (counter - last[0]) % 16
        if delta == 0:
            return AliveVerdict(False, repeated=True)
        self._last[can_id] = (counter, now_s)
        return AliveVerdict(True, skipped=delta - 1)


def default_dbc() -> Path:
    """The checkout's firmware/rig.dbc, else the copy an installed rig-host carries."""
    root = repo_root()
    if root is not None:
        return root / "firmware" / "rig.dbc"
    packaged = package_data("rig.dbc")
    if packaged is None:
        raise RigError("no --dbc given, and neither a checkout nor an installed rig.dbc")
    return packaged


def load_dbc(path: str | Path | None = None) -> Database:
    p = Path(path) if path else default_dbc()
    if not p.exists():
        raise RigError(f"{p}: no such DBC file")
    try:
        return dbcgen.load(p)
    except dbcgen.GenError as exc:
        raise RigError(str(exc)) from None


def encode(db: Database, name: str, signals: dict[str, float], alive: int) -> tuple[int, bytes]:
    """Pack a frame by DBC message name (Crc and AliveCounter are filled in here)."""
    msg = db.get_message_by_name(name)
    values = {s.name: 0 for s in msg.signals}
    values.update(signals)
    values["Crc"] = 0
    values["AliveCounter"] = 0
    data = bytearray(msg.encode(values, scaling=True, strict=True))
    protect(msg.frame_id, data, alive)
    return msg.frame_id, bytes(data)


def cycle_time_s(db: Database, name: str) -> float:
    """The DBC's cycle time (GenMsgCycleTime) of frame `name`, in seconds."""
    msg = db.get_message_by_name(name)
    if not msg.cycle_time:
        raise RigError(f"{name} has no cycle time in the DBC")
    return float(msg.cycle_time) / 1000.0


def slow_frame_filters(db: Database, max_rate_hz: float) -> list[dict[str, int | bool]]:
    """python-can filters for the DBC frames sent at `max_rate_hz` or less (by their cycle
    time) and for every event frame (no cycle time)."""
    if not max_rate_hz > 0:
        raise RigError(f"--max-rate-hz must be positive, not {max_rate_hz}")
    min_cycle_ms = 1000.0 / max_rate_hz
    return [
        {"can_id": m.frame_id, "can_mask": 0x7FF, "extended": False}
        for m in db.messages
        if not m.cycle_time or m.cycle_time >= min_cycle_ms - 1e-9
    ]
