"""The C codec generated from rig.dbc (through firmware/protocol/rig_proto) and cantools in
Python agree on the same vectors, and the E2E CRC-8 of firmware/README.md computed here in
Python matches the firmware's.

Python builds random frames with cantools (raw values drawn inside each signal's range) and
its own CRC-8; build/tests/firmware/fw_vectors decodes them with the firmware code, re-packs
them from the decoded values, and prints both."""

from __future__ import annotations

import random
import subprocess
from pathlib import Path

import cantools
import pytest
from protocol_check import crc8  # tests/protocol_check.py: the tests' independent CRC-8

ROOT = Path(__file__).resolve().parents[3]
DBC = ROOT / "firmware" / "rig.dbc"
TOOL = ROOT / "build" / "tests" / "firmware" / "fw_vectors"
N_PER_FRAME = 200


def protect(frame_id: int, payload: bytearray) -> bytearray:
    payload[0] = crc8(bytes([frame_id & 0xFF, frame_id >> 8]) + bytes(payload[1:8]))
    return payload


def test_crc_check_values() -> None:
    assert crc8(b"123456789") == 0x4B
    assert crc8(bytes(4)) == 0x59


def random_raw(sig: cantools.database.can.Signal, rng: random.Random) -> float:
    """A physical value on the signal's raw grid, inside its [minimum, maximum]."""
    lo = round((sig.minimum - sig.offset) / sig.scale)
    hi = round((sig.maximum - sig.offset) / sig.scale)
    raw_lo = -(1 << (sig.length - 1)) if sig.is_signed else 0
    raw_hi = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    raw = rng.randint(max(lo, raw_lo), min(hi, raw_hi))
    if rng.random() < 0.1:
        raw = rng.choice([max(lo, raw_lo), min(hi, raw_hi)])  # the range ends
    return raw * sig.scale + sig.offset


def make_vectors(db: cantools.database.can.Database) -> list[tuple[int, bytes, dict]]:
    rng = random.Random(20260113)
    out = []
    for msg in db.messages:
        for _ in range(N_PER_FRAME):
            values = {s.name: random_raw(s, rng) for s in msg.signals}
            values["Crc"] = 0
            payload = bytearray(msg.encode(values, scaling=True, strict=True))
            out.append((msg.frame_id, bytes(protect(msg.frame_id, payload)), values))
    return out


def run_tool(lines: list[str]) -> list[str]:
    if not TOOL.exists():
        pytest.fail(f"{TOOL} not built (make build/tests/firmware/fw_vectors)")
    proc = subprocess.run(
        [str(TOOL)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True
    )
    return proc.stdout.splitlines()


def test_generated_c_and_cantools_agree() -> None:
    db = cantools.database.load_file(str(DBC))
    vectors = make_vectors(db)
    lines = run_tool([f"{fid:x} {data.hex()}" for fid, data, _ in vectors])
    assert len(lines) == len(vectors)
    checked = 0
    for (fid, data, _values), line in zip(vectors, lines, strict=True):
        f = line.split()
        assert int(f[0], 16) == fid
        assert f[1] == "1", f"C rejects the Python CRC: {line}"
        assert f[2] == "0", f"C unpack failed: {line}"
        assert f[3] == data.hex(), f"C re-pack differs for {fid:#x}: {f[3]} != {data.hex()}"
        msg = db.get_message_by_frame_id(fid)
        decoded = msg.decode(data, decode_choices=False)
        c_values = dict(kv.split("=") for kv in f[4:])
        for sig in msg.signals:
            if sig.name in ("Crc", "AliveCounter"):
                continue
            assert sig.name in c_values, (msg.name, sig.name)
            got = float(c_values[sig.name])
            want = float(decoded[sig.name])
            assert got == pytest.approx(want, rel=1e-6, abs=sig.scale * 1e-3), (
                msg.name,
                sig.name,
                got,
                want,
            )
            checked += 1
    assert checked > 5000


def test_c_sees_corrupted_frames() -> None:
    db = cantools.database.load_file(str(DBC))
    vectors = make_vectors(db)[:: N_PER_FRAME // 4]
    rng = random.Random(5)
    lines = []
    for fid, data, _ in vectors:
        bad = bytearray(data)
        bad[rng.randrange(1, 8)] ^= 1 << rng.randrange(8)
        lines.append(f"{fid:x} {bytes(bad).hex()}")
    for line in run_tool(lines):
        assert line.split()[1] == "0", line
