#!/usr/bin/env python3
"""Write the seed inputs of tests/fuzz/corpus/ from the DBC (deterministic; rerun after a DBC
change). Each seed is a well-formed run of its target's record format (see the header of
tests/fuzz/fuzz_<target>.c), so the fuzzer starts past the decoders into the logic."""

from __future__ import annotations

import struct
import sys
from pathlib import Path

from rig_host import protocol

ROOT = Path(__file__).resolve().parents[2]
CORPUS = ROOT / "tests" / "fuzz" / "corpus"
# rig_node_rx_spec order (firmware/node/rig_node.c)
NODE_RX = ["PLANT_ENC_PROBE", "PLANT_ACCEL", "PLANT_THERMO", "PLANT_STATUS", "HOST_ESTOP",
           "HOST_CMD", "HOST_SETPOINT", "HOST_SCHED_ENTRY", "HOST_SCHED_COMMIT"]  # fmt: skip


def rec(db: object, name: str, signals: dict[str, float], flags: int, dt_100us: int) -> bytes:
    _, data = protocol.encode(db, name, signals, 0)  # type: ignore[arg-type]
    return bytes([NODE_RX.index(name), 0]) + data + bytes([flags, dt_100us])


def rig_node_seed(db: object, ticks: int, cmds: list[tuple[int, dict[str, float]]]) -> bytes:
    """Lockstep plant frames for `ticks` ms, host commands at the given ticks (E2E fixed up)."""
    out = bytearray([1])
    enc = 0
    for k in range(1, ticks + 1):
        if k % 10 == 0:
            out += rec(db, "PLANT_THERMO", {"Tick": k, "TempA": 30.0, "TempB": 30.0}, 1, 0)
        if k % 10 == 5:
            out += rec(db, "PLANT_STATUS", {"Tick": k}, 1, 0)
        out += rec(db, "PLANT_ACCEL", {"Tick": k, "AccelX": 0.1, "AccelY": -0.1}, 1, 0)
        for at, sig in cmds:
            if at == k:
                out += rec(db, "HOST_CMD", sig, 1, 0)
        enc = (enc + 3) & 0xFFF
        out += rec(db, "PLANT_ENC_PROBE", {"Tick": k, "EncoderCount": enc}, 1, 10)
    return bytes(out)


def plant_node_seed(db: object, ticks: int) -> bytes:
    out = bytearray([0x06])
    for k in range(ticks):
        _, m = protocol.encode(db, "CTRL_MOTOR", {"Tick": k, "MotorVoltage": 3.0,
                                                 "DriveEnable": 1}, 0)  # fmt: skip
        out += bytes([0, 0]) + m + bytes([0x07, 20])
        if k % 10 == 0:
            _, h = protocol.encode(db, "CTRL_HEATER", {"Tick": k, "DutyA": 0.5, "DutyB": 0.2}, 0)
            out += bytes([1, 0]) + h + bytes([0x03, 0])
        if k % 100 == 3:
            _, s = protocol.encode(db, "CTRL_STATUS", {"State": 2}, 0)
            out += bytes([2, 0]) + s + bytes([0x01, 0])
    return bytes(out)


def tsched_seed(entries: list[tuple[float, float]], table: int) -> bytes:
    out = bytearray()
    n = len(entries)
    for i, (hz, degc) in enumerate(entries):
        out += struct.pack("<BBBBHH", 0, table, i, n, round(hz * 1000), round(degc * 100))
    out += struct.pack("<BBBBHH", 3 | 16, table, 0, n, 0, 0)  # commit, checksum fixed up
    out += struct.pack("<BBBBHH", 4, 0, 0, 0, 3, 0)  # on, both chambers
    for s in (0, 150, 450, 900, 1300, 2000, 600):
        out += struct.pack("<BBBBHH", 7, 0, 0, 0, s, 1)
    return bytes(out)


RUN = {"Request": 1, "TargetSpeed": 5.0, "RampRate": 2.0}
STOP = {"Request": 3}


def main() -> int:
    db = protocol.load_dbc()
    seeds: dict[str, dict[str, bytes]] = {
        "rig_node": {
            "boot_idle": rig_node_seed(db, 120, []),
            "run": rig_node_seed(db, 400, [(150, RUN)]),
            "run_stop": rig_node_seed(db, 400, [(150, RUN), (300, STOP)]),
        },
        "plant_node": {"lockstep": plant_node_seed(db, 150)},
        "plant_config": {
            "sma": b"base = sma\nchamber_tau_s = 30  # [s]\n",
            "steel": b"# steel\nbase = steel\nmr_kg = 1.5\n",
            "bad": b"mr_kg = x\n",
        },
        "tsched": {
            "ramp": tsched_seed([(0.0, 30.0), (4.0, 70.0), (12.3, 50.0)], 0),
            "steady": tsched_seed([(0.0, 70.0), (6.53, 30.0), (9.15, 40.0)], 1),
        },
        "sched_csv": {
            "planner": b"speed_hz,setpoint_degc\n0.000,30.00\n4.000,70.00\n12.300,50.00\n",
            "extra_cols": b"# c\r\nsetpoint_degc,x,speed_hz\r\n30,1,0\r\n\r\n70,2,9\r\n",
        },
    }
    for target, files in seeds.items():
        d = CORPUS / target
        d.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            (d / f"seed_{name}").write_bytes(data)
    print(f"wrote {sum(len(f) for f in seeds.values())} seeds under {CORPUS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
