"""The DBC is the one source of truth: it loads, passes `cantools dump`, carries the E2E
fields in the documented place on every frame, and keeps the bus load within budget."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cantools
import pytest

ROOT = Path(__file__).resolve().parents[3]
DBC = ROOT / "firmware" / "rig.dbc"
BITRATE = 1_000_000
WORST_CASE_BITS = 135  # 11-bit ID, 8 data bytes, worst-case stuffing, 3 bits interframe
NOMINAL_BITS = 111
EVENT_BUDGET_HZ = 10.0  # event frames without a GenMsgDelayTime


@pytest.fixture(scope="module")
def db() -> cantools.database.can.Database:
    return cantools.database.load_file(str(DBC))


def test_cantools_dump_passes() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "cantools", "dump", str(DBC)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "PLANT_ENC_PROBE" in proc.stdout


def test_frame_set_complete(db: cantools.database.can.Database) -> None:
    names = {m.name for m in db.messages}
    for required in (
        "HOST_ESTOP",
        "HOST_HEARTBEAT",
        "CTRL_STATUS",
        "PLANT_STATUS",
        "CTRL_MOTOR",
        "CTRL_HEATER",
        "PLANT_ENC_PROBE",
        "PLANT_ACCEL",
        "PLANT_THERMO",
        "HOST_CMD",
        "HOST_SETPOINT",
        "CTRL_TELEM_SPEED",
        "CTRL_TELEM_CHAMBER",
        "CTRL_TELEM_VIB",
        "CTRL_TELEM_TIMING",
        "CTRL_TELEM_RXERR",
        "HOST_SCHED_ENTRY",
        "HOST_SCHED_COMMIT",
        "CTRL_TELEM_SCHED",
    ):
        assert required in names
    by_name = {m.name: m for m in db.messages}
    # e-stop and heartbeats win arbitration against everything else
    top = sorted(db.messages, key=lambda m: m.frame_id)[:3]
    assert {m.name for m in top} == {"HOST_ESTOP", "CTRL_STATUS", "PLANT_STATUS"}
    # the host heartbeat next, ahead of the 1 kHz frames
    assert sorted(db.messages, key=lambda m: m.frame_id)[3].name == "HOST_HEARTBEAT"
    assert by_name["HOST_HEARTBEAT"].cycle_time == 100
    assert by_name["PLANT_ENC_PROBE"].cycle_time == 1
    assert by_name["PLANT_ACCEL"].cycle_time == 1
    assert by_name["CTRL_MOTOR"].cycle_time == 1
    assert by_name["PLANT_THERMO"].cycle_time == 10
    assert by_name["CTRL_HEATER"].cycle_time == 10
    assert by_name["CTRL_STATUS"].cycle_time == 100
    for name in ("PLANT_ENC_PROBE", "PLANT_THERMO", "PLANT_STATUS"):
        assert by_name[name].get_signal_by_name("Tick").length == 16
    # PLANT_ACCEL gave 8 tick bits to the motor current (matched with its closing frame)
    accel = by_name["PLANT_ACCEL"]
    assert accel.get_signal_by_name("Tick").length == 8
    current = accel.get_signal_by_name("MotorCurrent")
    assert current.scale == 0.002 and current.minimum <= -3.0 and current.maximum >= 3.0
    heater = by_name["CTRL_HEATER"]
    assert {"PowerEnableA", "PowerEnableB"} <= {s.name for s in heater.signals}
    # schedule transfer: sporadic host frames, entries paced at >= 20 ms
    assert by_name["HOST_SCHED_ENTRY"].cycle_time is None
    assert by_name["HOST_SCHED_COMMIT"].cycle_time is None
    assert event_rate_hz(by_name["HOST_SCHED_ENTRY"]) == 50.0
    assert by_name["CTRL_TELEM_SCHED"].cycle_time == 100
    entry = by_name["HOST_SCHED_ENTRY"]
    assert entry.get_signal_by_name("Index").length == 4  # 16 entries
    assert entry.get_signal_by_name("Count").maximum == 16
    assert entry.get_signal_by_name("SpeedHz").scale == 0.001
    assert entry.get_signal_by_name("SetpointDegc").scale == 0.01
    assert by_name["HOST_SCHED_COMMIT"].get_signal_by_name("Checksum").length == 16


def test_every_frame_has_e2e_fields_units_and_ranges(db: cantools.database.can.Database) -> None:
    for msg in db.messages:
        assert msg.length == 8, msg.name
        assert not msg.is_extended_frame, msg.name
        assert msg.frame_id <= 0x7FF
        crc = msg.get_signal_by_name("Crc")
        alive = msg.get_signal_by_name("AliveCounter")
        assert (crc.start, crc.length, crc.byte_order) == (0, 8, "little_endian"), msg.name
        assert (alive.start, alive.length) == (8, 4), msg.name
        for sig in msg.signals:
            assert sig.byte_order == "little_endian", (msg.name, sig.name)
            assert sig.minimum is not None and sig.maximum is not None, (msg.name, sig.name)
            assert sig.comment and sig.comment.startswith("["), (msg.name, sig.name)
            unit = sig.comment[1 : sig.comment.index("]")]
            if sig.unit:
                assert unit == sig.unit, (msg.name, sig.name, unit, sig.unit)


def event_rate_hz(msg: cantools.database.can.Message) -> float:
    """Budgeted rate of an event frame: 1 / GenMsgDelayTime (the sender's minimum gap)
    when the DBC gives one, else EVENT_BUDGET_HZ."""
    attrs = msg.dbc.attributes if msg.dbc is not None else {}
    delay = attrs.get("GenMsgDelayTime")
    if delay is not None and int(delay.value) > 0:
        return 1000.0 / int(delay.value)
    return EVENT_BUDGET_HZ


def bus_load(db: cantools.database.can.Database, bits: int) -> float:
    frames_per_s = 0.0
    for msg in db.messages:
        if msg.cycle_time:
            frames_per_s += 1000.0 / msg.cycle_time
        else:
            frames_per_s += event_rate_hz(msg)
    return frames_per_s * bits / BITRATE


def test_bus_load_within_budget(db: cantools.database.can.Database) -> None:
    worst = bus_load(db, WORST_CASE_BITS)
    nominal = bus_load(db, NOMINAL_BITS)
    print(f"bus load: worst case {100 * worst:.1f} %, nominal {100 * nominal:.1f} %")
    assert worst <= 0.50
    # the README's figure must be the DBC's figure
    readme = (ROOT / "firmware" / "README.md").read_text()
    assert f"{100 * worst:.1f} %" in readme


def test_worst_case_frame_bits() -> None:
    data_bits = 64
    stuffed_region = 34 + data_bits
    stuff = (stuffed_region - 1) // 4
    assert 47 + data_bits + stuff == WORST_CASE_BITS
    assert 47 + data_bits == NOMINAL_BITS
