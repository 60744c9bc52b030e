"""LCM log round trip through lcm.EventLog, and bad inputs: missing, truncated, corrupt."""

from __future__ import annotations

import math
from pathlib import Path

import lcm
import numpy as np
import pytest
from rig_host import lcmtypes
from rig_host.errors import RigError
from rig_host.logio import load_run, read_csv, read_lcm_log, run_from_lcm, write_lcm_log


def truth_events(n: int, t0_us: int = 1_700_000_000_000_000):
    rig = lcmtypes.rig()
    for i in range(n):
        m = rig.plant_truth_t()
        m.utime_us = t0_us + i * 1000
        m.tick = i
        m.t_s = i * 1e-3
        m.omega_rad_s = 2 * math.pi * 10.0
        m.theta_rad = 2 * math.pi * 10.0 * m.t_s
        m.alpha_rad = 1e-3 * math.cos(m.theta_rad)
        m.beta_rad = 1e-3 * math.sin(m.theta_rad)
        m.spring_force_N = [1.0, 2.0, 3.0, float(i)]
        m.spring_temp_degc = [30.0] * 4
        m.chamber_a_air_degc = 30.0
        yield m.utime_us, "PLANT_TRUTH", m.encode()


def test_round_trip_through_lcm_eventlog(tmp_path: Path):
    path = tmp_path / "run.lcmlog"
    events = list(truth_events(500))
    assert write_lcm_log(path, events) == 500
    # lcm's own reader sees the same events...
    ours = read_lcm_log(path)
    theirs = list(lcm.EventLog(str(path), "r"))
    assert len(theirs) == len(ours.events) == 500 and not ours.issues
    for a, b in zip(ours.events, theirs, strict=True):
        assert (a.eventnum, a.timestamp_us, a.channel, a.data) == (
            b.eventnum,
            b.timestamp,
            b.channel,
            b.data,
        )
    run = run_from_lcm(ours)
    assert np.allclose(run.get("speed_hz"), 10.0)
    assert run.get("spring_force_N3")[-1] == 499.0
    assert np.allclose(run.get("alpha_rad"), 1e-3 * np.cos(run.get("theta_rad")))
    assert run.get("chamber_a_degc")[0] == 30.0  # canonical alias of chamber_a_air_degc


def test_truncated_log_keeps_every_complete_event(tmp_path: Path):
    path = tmp_path / "cut.lcmlog"
    write_lcm_log(path, truth_events(100))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 17])
    log = read_lcm_log(path)
    assert len(log.events) == 99
    assert len(log.issues) == 1 and "truncated" in log.issues[0]


def test_corrupt_region_is_skipped_and_reading_resumes(tmp_path: Path):
    path = tmp_path / "bad.lcmlog"
    write_lcm_log(path, truth_events(50))
    data = bytearray(path.read_bytes())
    size = len(data) // 50
    data[10 * size : 10 * size + 4] = b"\x00\x11\x22\x33"  # break event 10's sync word
    data[20 * size + 40 : 20 * size + 60] = bytes(20)  # break event 20's body
    path.write_bytes(bytes(data))
    log = read_lcm_log(path)
    assert len(log.events) == 49
    assert any("corrupt data at byte" in i for i in log.issues)
    run = run_from_lcm(log)  # event 20 fails to decode: counted, the rest kept
    assert len(run.get("t_s")) == 48
    assert any("event #20" in i for i in run.issues)


def test_missing_and_unknown_channel(tmp_path: Path):
    with pytest.raises(RigError, match="no such file"):
        read_lcm_log(tmp_path / "nope.lcmlog")
    path = tmp_path / "other.lcmlog"
    write_lcm_log(path, [(1, "SOMETHING_ELSE", b"\x01\x02\x03\x04\x05\x06\x07\x08xx")])
    with pytest.raises(RigError, match=r"no readable PLANT_TRUTH.*SOMETHING_ELSE \(1\)"):
        load_run(path)


def test_csv_with_units_comments_and_a_bad_row(tmp_path: Path):
    path = tmp_path / "sim.csv"
    rows = ["# config = sma", "# temp_c: 30", "t [s],speed [Hz],alpha [rad],beta_rad,x_m,y_m"]
    for i in range(10):
        rows.append(f"{i * 0.001},{i * 0.1},{i * 1e-4},0,0,0")
    rows.insert(6, "0.0025,1,2")  # wrong field count
    rows.insert(8, "0.0041,x,0,0,0,0")  # not a number
    path.write_text("\n".join(rows) + "\n")
    run = read_csv(path)
    assert run.meta == {"config": "sma", "temp_c": "30"}
    assert len(run.get("t_s")) == 10
    assert run.get("speed_hz")[3] == pytest.approx(0.3)
    assert len(run.issues) == 2
    assert f"{path}:7:" in run.issues[0] and "3 fields" in run.issues[0]
    assert f"{path}:9:" in run.issues[1] and "'speed_hz'" in run.issues[1]
    assert "theta_rad" in run.columns  # integrated from speed


def test_csv_without_time_column_names_the_line(tmp_path: Path):
    path = tmp_path / "nohdr.csv"
    path.write_text("# c\nfoo,bar\n1,2\n")
    with pytest.raises(RigError, match=r"nohdr.csv:2: header has no time column"):
        read_csv(path)


def test_setpoints_come_from_host_commands_not_controller_reference(tmp_path: Path):
    rig = lcmtypes.rig()
    t0 = 1_700_000_000_000_000
    events = list(truth_events(3000, t0))
    tel = rig.controller_telemetry_t()
    tel.utime_us, tel.chamber_a_setpoint_degc = t0 + 100_000, 27.3  # ramped reference
    events.append((tel.utime_us, "CTRL_TELEMETRY", tel.encode()))
    cmd = rig.host_command_t()
    cmd.utime_us, cmd.command = t0 + 1_000_000, rig.host_command_t.CMD_SETPOINT
    cmd.chamber_a_enable = cmd.chamber_b_enable = True
    cmd.chamber_a_setpoint_degc, cmd.chamber_b_setpoint_degc = 30.0, 70.0
    events.append((cmd.utime_us, "HOST_CMD", cmd.encode()))
    events.sort(key=lambda e: e[0])
    path = tmp_path / "sp.lcmlog"
    write_lcm_log(path, events)
    run = run_from_lcm(read_lcm_log(path))
    t, a, b = run.t, run.get("setpoint_a_degc"), run.get("setpoint_b_degc")
    assert np.all(a[t < 0.999] == 0.0) and np.all(a[t >= 1.0] == 30.0)
    assert np.all(b[t >= 1.0] == 70.0)
    assert run.get("ctrl_tref_a_degc")[-1] == pytest.approx(27.3)
