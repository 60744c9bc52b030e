#!/usr/bin/env python3
"""rig_ctrl on a real SocketCAN bus (vcan0): run INSIDE the rig environment
(scripts/hil/run -- .venv/bin/python tests/python/firmware/vcan_rig_ctrl.py), driven by
tests/python/firmware/test_rig_ctrl_vcan.py.

Plays the plant with python-can + cantools (CRC-8 and alive counters per firmware/README.md)
in lockstep against build/rig_ctrl --lockstep and checks: every tick answered with the
matching CTRL_MOTOR Tick; BOOT -> IDLE -> RUN on a host command (the host's HOST_HEARTBEAT
every 50 ms of wall time from a thread, as the controller times it); bad frames (DLC, CRC,
unknown ID) counted in CTRL_TELEM_RXERR; SIGTERM sends zero actuator commands before exit;
a missing interface and a bare real-time run give clear messages / a timing report.
Exit status 0 when every check holds; each failed check prints one line.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import cantools

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "tests"))
from protocol_check import crc8  # noqa: E402  (the tests' independent CRC-8)

RIG_CTRL = ROOT / "build" / "rig_ctrl"
DB = cantools.database.load_file(str(ROOT / "firmware" / "rig.dbc"))
FAILED: list[str] = []


def check(ok: bool, what: str) -> None:
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        FAILED.append(what)


class Sender:
    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self.alive: dict[int, int] = {}

    def send(self, name: str, **values: float) -> None:
        msg = DB.get_message_by_name(name)
        n = self.alive.get(msg.frame_id, 0)
        self.alive[msg.frame_id] = (n + 1) & 0xF
        full = {s.name: 0 for s in msg.signals}
        full.update(values)
        full["AliveCounter"] = n
        data = bytearray(msg.encode(full))
        fid = msg.frame_id
        data[0] = crc8(bytes([fid & 0xFF, fid >> 8]) + bytes(data[1:]))
        self.bus.send(can.Message(arbitration_id=fid, data=bytes(data), is_extended_id=False))

    def raw(self, fid: int, data: bytes) -> None:
        self.bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))


class Motor:
    """The plant's DC motor, reduced: current settled each 1 ms (L/R = 0.5 ms), so the
    controller's back-EMF plausibility sees a sound drive."""

    def __init__(self) -> None:
        self.w_rad_s = 0.0
        self.i_a = 0.0
        self.theta_counts = 0.0

    def step(self, volts: float) -> None:
        self.i_a = (volts - 0.045 * self.w_rad_s) / 2.0
        friction = 3e-3 * self.w_rad_s / (abs(self.w_rad_s) + 1.0) + 2e-5 * self.w_rad_s
        self.w_rad_s += 1e-3 * (0.045 * self.i_a - friction) / 366e-6
        self.theta_counts += 1e-3 * self.w_rad_s / (2 * math.pi) * 2000.0


def heartbeat(s: Sender, stop: threading.Event) -> None:
    """The host's heartbeat on the wall clock (the plant's ticks may crawl in the guest)."""
    while not stop.is_set():
        s.send("HOST_HEARTBEAT", Session=0x5EE5)
        stop.wait(0.05)


def plant_tick(s: Sender, tick: int, motor: Motor) -> None:
    t16 = tick & 0xFFFF
    if t16 % 10 == 0:
        s.send("PLANT_THERMO", Tick=t16, TempA=25.0 + 0.01 * (tick // 10 % 2), TempB=25.0)
    if t16 % 10 == 5:
        s.send("PLANT_STATUS", Tick=t16)
    # a sound rotor's once-per-revolution whirl: 50 um at the probes, 2 m/s^2 at the housing
    # (a turning rotor whose readings never change is a sensor fault, PROBE_/ACCEL_PLAUS)
    angle = 2 * math.pi * (motor.theta_counts % 2000.0) / 2000.0
    s.send(
        "PLANT_ACCEL",
        Tick=t16 & 0xFF,
        AccelX=round(-2.0 * math.cos(angle), 4),
        AccelY=round(-2.0 * math.sin(angle), 4),
        MotorCurrent=round(motor.i_a, 3),
    )
    s.send(
        "PLANT_ENC_PROBE",
        Tick=t16,
        EncoderCount=math.floor(motor.theta_counts) & 0xFFF,
        ProbeX=round(50.0 * math.cos(angle), 1),
        ProbeY=round(50.0 * math.sin(angle), 1),
    )


def wait_motor(bus: can.BusABC, tick: int, seen: dict[str, dict], timeout: float = 2.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = bus.recv(timeout=0.2)
        if m is None:
            continue
        try:
            msg = DB.get_message_by_frame_id(m.arbitration_id)
        except KeyError:
            continue
        seen[msg.name] = msg.decode(m.data, decode_choices=False)
        if msg.name == "CTRL_MOTOR" and seen[msg.name]["Tick"] == (tick & 0xFFFF):
            return True
    return False


def main() -> int:
    proc = subprocess.run(
        [str(RIG_CTRL), "-c", "vcan9"], capture_output=True, text=True, check=False
    )
    check(proc.returncode == 3 and "no such interface" in proc.stderr, "missing interface")

    proc = subprocess.run(
        [str(RIG_CTRL), "-c", "vcan0", "--duration-s", "1", "--no-rt", "--baseline-s", "0.5"],
        capture_output=True,
        text=True,
        check=False,
    )
    check(
        proc.returncode == 0
        and "control loop wake-up lateness" in proc.stderr
        and "bare timer loop" in proc.stderr,
        "real-time mode runs and reports timing",
    )
    print(proc.stderr.strip())

    bus = can.Bus(interface="socketcan", channel="vcan0", receive_own_messages=False)
    ctrl = subprocess.Popen(
        [str(RIG_CTRL), "-c", "vcan0", "--lockstep", "--no-rt"],
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(0.5)
    s = Sender(bus)
    hb_stop = threading.Event()
    hb = threading.Thread(target=heartbeat, args=(s, hb_stop), daemon=True)
    hb.start()
    seen: dict[str, dict] = {}
    answered = 0
    n_ticks = 700
    motor = Motor()
    for tick in range(n_ticks):
        if tick == 250:
            s.send("HOST_CMD", Request=1, TargetSpeed=2.0, RampRate=1.0)
        if tick == 400:
            s.raw(0x111, b"\x00\x01\x02")  # wrong DLC
            s.raw(0x111, bytes(8))  # bad CRC
            s.raw(0x115, bytes(8))  # unknown ID inside the filtered range
        plant_tick(s, tick, motor)
        if wait_motor(bus, tick, seen):
            answered += 1
        m = seen.get("CTRL_MOTOR", {})
        motor.step(float(m.get("MotorVoltage", 0.0)) if m.get("DriveEnable") else 0.0)
        if tick == 240:
            check(seen.get("CTRL_STATUS", {}).get("State") == 1, "BOOT -> IDLE")
    check(answered == n_ticks, f"lockstep: {answered}/{n_ticks} ticks answered with their Tick")
    check(seen.get("CTRL_TELEM_SPEED", {}).get("State") == 2, "RUN after the host command")
    check(seen.get("CTRL_MOTOR", {}).get("DriveEnable") == 1, "drive enabled in RUN")
    check(seen.get("CTRL_STATUS", {}).get("Faults") == 0, f"no fault {seen.get('CTRL_STATUS')}")
    rx = seen.get("CTRL_TELEM_RXERR", {})
    check(
        rx.get("RxErrDlc") == 1 and rx.get("RxErrCrc") == 1 and rx.get("RxErrUnknown") == 1,
        f"bad frames counted {rx}",
    )

    hb_stop.set()
    hb.join(timeout=1.0)
    ctrl.send_signal(signal.SIGTERM)
    last: dict[str, dict] = {}
    end = time.monotonic() + 3.0
    while time.monotonic() < end and ctrl.poll() is None:
        m = bus.recv(timeout=0.1)
        if m is not None and m.arbitration_id in (0x100, 0x108):
            last[hex(m.arbitration_id)] = DB.decode_message(m.arbitration_id, m.data)
    while (m := bus.recv(timeout=0.2)) is not None:
        if m.arbitration_id in (0x100, 0x108):
            last[hex(m.arbitration_id)] = DB.decode_message(m.arbitration_id, m.data)
    err = ctrl.stderr.read() if ctrl.stderr else ""
    rc = ctrl.wait(timeout=5)
    print(err.strip())
    motor = last.get("0x100", {})
    heater = last.get("0x108", {})
    check(rc == 0, f"clean exit on SIGTERM (status {rc})")
    check(
        motor.get("MotorVoltage") == 0 and motor.get("DriveEnable") == 0,
        f"last motor frame is zero ({motor})",
    )
    check(heater.get("DutyA") == 0 and heater.get("DutyB") == 0, f"last heater frame zero {heater}")
    check("zero actuator commands sent" in err, "shutdown message")
    bus.shutdown()
    print(f"{len(FAILED)} failed")
    return 1 if FAILED else 0


if __name__ == "__main__":
    sys.exit(main())
