"""The committed E2E test vectors (firmware/e2e_vectors.csv, scheme in firmware/E2E.md)
against the host side's implementation, rig_host.protocol (used by the host tools and the
CAN bridge). tests/c/firmware/test_fw_e2e_vectors.c checks the same file against the
firmware on every target."""

from __future__ import annotations

import csv
from pathlib import Path

from rig_host import protocol

ROOT = Path(__file__).resolve().parents[3]
VECTORS = ROOT / "firmware" / "e2e_vectors.csv"


def vectors() -> list[dict[str, str]]:
    lines = [line for line in VECTORS.read_text().splitlines() if not line.startswith("#")]
    return list(csv.DictReader(lines))


def test_crc8_parameters() -> None:
    assert protocol.CRC8_POLY == 0x1D
    assert protocol.CRC8_INIT == 0xFF
    assert protocol.CRC8_XOR == 0xFF
    assert protocol.crc8(b"123456789") == 0x4B
    assert protocol.crc8(bytes(4)) == 0x59
    assert protocol.crc8(b"") == 0x00
    # residue: the register after a message and its CRC, before the final XOR
    assert protocol.crc8(b"123456789" + bytes([0x4B])) ^ 0xFF == 0xC4


def test_sender_vectors() -> None:
    rows = vectors()
    assert len(rows) >= 40
    for row in rows:
        can_id = int(row["can_id"], 16)
        payload = bytearray.fromhex(row["input"])
        protocol.protect(can_id, payload, int(row["alive"]))
        assert payload.hex() == row["output"], row["name"]
        assert protocol.frame_crc(can_id, bytes(payload)) == int(row["crc"], 16), row["name"]
        assert protocol.crc_ok(can_id, bytes(payload)), row["name"]
        assert protocol.alive_of(bytes(payload)) == int(row["alive"]), row["name"]
        assert int(row["next_alive"]) == (int(row["alive"]) + 1) % 16, row["name"]
        # one flipped bit anywhere but the CRC byte itself fails the check
        for bit in range(8, 64):
            bad = bytearray(payload)
            bad[bit // 8] ^= 1 << (bit % 8)
            assert not protocol.crc_ok(can_id, bytes(bad)), (row["name"], bit)


def test_counter_range_is_0_to_15() -> None:
    assert {int(r["alive"]) for r in vectors()} == set(range(16))
