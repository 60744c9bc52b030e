"""Speed-scheduled chamber set-points in closed loop (rig_sil --schedule): the planner's tables
go to the firmware as HOST_SCHED_ENTRY/COMMIT frames through the same codec and E2E path as on
the bus; along a 25 s 0->20 Hz SMA ramp the chamber set-points follow the ramp table by the
estimated speed, then the steady table once the speed is held; the run is deterministic; bad
tables are rejected and counted; bad files are refused; a scheduled chamber (fast reference
shaping) meets the chamber acceptance figures.

The tables are an earlier result of the planner (rig_host.schedule_planner) for the 25 s ramp,
kept fixed here because this file tests the transfer and the following, not the plan (that is
test_schedule_closed_loop.py); they are checked with the planner's own validate_schedule and
written as the planner writes them for rig_sil (schedule.csv + steady_schedule.csv)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from rig_host.schedule_planner import Schedule, validate_schedule

ROOT = Path(__file__).resolve().parents[3]
RIG_SIL = ROOT / "build" / "rig_sil"

RAMP = validate_schedule([0.0, 4.0, 12.3], [30.0, 70.0, 50.0])
STEADY = validate_schedule(
    [0.0, 6.53, 6.85, 7.03, 9.15, 9.51, 9.93, 10.43, 12.77, 12.85, 12.97, 13.27],
    [70.0, 30.0, 40.0, 30.0, 40.0, 50.0, 60.0, 70.0, 50.0, 60.0, 70.0, 50.0],
)
HYST_HZ = 0.05  # ctrl_calib_t.sched_hyst_hz
RAMP_START_S = 0.5
RAMP_END_S = RAMP_START_S + 20.0 / 0.8


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, not reflected, no final XOR."""
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def table_checksum(table_id: int, sched: Schedule) -> int:
    """firmware/README.md: Table, Count, then raw speed [mHz] and set-point [0.01 degC], LE."""
    data = bytearray([table_id, len(sched.speed_hz)])
    for s, t in zip(sched.speed_hz, sched.setpoint_degc, strict=True):
        data += round(s * 1000).to_bytes(2, "little") + round(t * 100).to_bytes(2, "little")
    return crc16_ccitt_false(bytes(data))


def write_tables(d: Path, ramp: Schedule, steady: Schedule) -> tuple[str, ...]:
    """The planner's two CSV tables and the rig_sil arguments that send them."""
    r = write_csv(d / "schedule.csv", ramp)
    st = write_csv(d / "steady_schedule.csv", steady)
    return ("--schedule", str(r), "--steady-schedule", str(st))


def write_csv(path: Path, sched: Schedule) -> Path:
    lines = ["speed_hz,setpoint_degc"] + [
        f"{r['speed_hz']:.3f},{r['setpoint_degc']:.2f}" for r in sched.to_rows()
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def run(out: Path, *args: str) -> subprocess.CompletedProcess[str]:
    if not RIG_SIL.exists():
        pytest.fail(f"{RIG_SIL} not built (make build/rig_sil)")
    return subprocess.run(
        [str(RIG_SIL), "--out", str(out), *args], capture_output=True, text=True, check=False
    )


RAMP_ARGS = ("--config", "sma", "--duration-s", "27", "--rate-hz", "200", "--seed", "3",
             "--at", f"{RAMP_START_S}:run:20:0.8")  # fmt: skip


def near_break(speed: np.ndarray, sched: Schedule) -> np.ndarray:
    """Where the down-hysteresis may hold the previous entry (within HYST_HZ below a break)."""
    b = np.asarray(sched.speed_hz[1:])
    d = np.abs(speed)[:, None] - b[None, :]
    return np.any((d > -HYST_HZ - 1e-6) & (d < 1e-6), axis=1)


def test_ramp_follows_the_planner_tables(tmp_path: Path) -> None:
    tables = write_tables(tmp_path, RAMP, STEADY)
    out = tmp_path / "ramp.csv"
    proc = run(out, *RAMP_ARGS, *tables)
    assert proc.returncode == 0, proc.stderr
    # the checksums rig_sil put on the wire are the README's CRC-16, and both were accepted
    sums = dict(re.findall(r"schedule (\w+) table: \d+ entries, checksum 0x([0-9a-f]{4})",
                           proc.stderr))  # fmt: skip
    assert int(sums["ramp"], 16) == table_checksum(0, RAMP)
    assert int(sums["steady"], 16) == table_checksum(1, STEADY)
    assert "2 tables committed, 0 rejected, 0 entry errors" in proc.stderr
    assert "rx errors 0" in proc.stderr and "plant-side rx errors 0" in proc.stderr

    d = np.genfromtxt(out, delimiter=",", names=True)
    t, f = d["t_s"], d["speed_est_hz"]
    assert np.all(d["faults"] == 0)
    assert np.all(d["sched_rejected"] == 0)
    # transfer: 15 entries + 2 commits + ON, 20 ms apart from 1 ms -> on at 0.341 s
    on = d["sched_on"] == 1
    assert t[np.argmax(on)] == pytest.approx(0.345, abs=0.006)
    assert np.all(on[t >= 0.35])
    # both chambers follow; at rest before the ramp: the ramp table's 0 Hz entry
    assert np.array_equal(d["tset_a_degc"][on], d["tset_b_degc"][on])
    rest = on & (t < RAMP_START_S)
    assert rest.any() and np.all(d["tset_a_degc"][rest] == 30.0)
    # accelerating: the ramp table at the estimated speed (step function)
    acc = (t > RAMP_START_S + 0.01) & (t < RAMP_END_S - 0.01)
    assert np.all(d["sched_table"][acc] == 0)
    want = RAMP.at(f[acc])
    ok = (d["tset_a_degc"][acc] == want) | near_break(f[acc], RAMP)
    print(f"ramp: {int(np.sum(~ok))} of {int(acc.sum())} rows off the ramp table")
    assert np.all(ok)
    assert np.mean(d["tset_a_degc"][acc] == want) > 0.995
    for lo, hi, level in ((0.0, 3.9, 30.0), (4.1, 12.2, 70.0), (12.4, 19.9, 50.0)):
        m = acc & (f > lo) & (f < hi)
        assert m.sum() > 100 and np.all(d["tset_a_degc"][m] == level)
    # the switch speeds as measured (first row at the new level)
    for brk, level in ((4.0, 70.0), (12.3, 50.0)):
        i = int(np.argmax(acc & (d["tset_a_degc"] == level)))
        print(f"set-point -> {level:g} degC at {t[i]:.3f} s, speed_est {f[i]:.4f} Hz")
        assert brk <= f[i] < brk + 0.8 / 200 + 0.005
    # holding 20 Hz: the steady table
    hold = t > RAMP_END_S + 0.05
    assert hold.sum() > 200
    assert np.all(d["sched_table"][hold] == 1)
    assert np.all(d["tset_a_degc"][hold] == STEADY.at(f[hold]))
    # the chambers really move with the set-point (heating in the fast mode: the air is at
    # 70 degC well before 12.3 Hz, 10 s after the step at 4 Hz)
    air = d["air_a_degc"]
    i12 = int(np.argmax(f >= 12.3))
    print(f"air A: {air[np.argmax(f >= 4.0)]:.2f} degC at 4 Hz, {air[i12]:.2f} degC at 12.3 Hz, "
          f"{air[-1]:.2f} degC at the end")  # fmt: skip
    assert air[i12] > 69.0
    assert 49.0 < air[-1] < 51.0


def test_schedule_run_is_deterministic(tmp_path: Path) -> None:
    tables = write_tables(tmp_path, RAMP, STEADY)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    for out in (a, b):
        assert run(out, *RAMP_ARGS, *tables).returncode == 0
    assert a.read_bytes() == b.read_bytes()


def test_rejected_table_is_counted_and_never_used(tmp_path: Path) -> None:
    # 90 degC fits the wire (20..100) but not the chamber limits (20..85): the firmware
    # rejects the commit (SETPOINT, 8); the ON that follows finds no table (NO_TABLE, 12)
    # (the planner's validate_schedule refuses it as the firmware does; written unchecked)
    with pytest.raises(ValueError, match=r"outside 20\.0\.\.85\.0"):
        validate_schedule([0.0, 5.0], [30.0, 90.0])
    bad = write_csv(tmp_path / "bad.csv", Schedule((0.0, 5.0), (30.0, 90.0)))
    out = tmp_path / "bad_run.csv"
    proc = run(out, "--duration-s", "1", "--rate-hz", "100", "--schedule", str(bad),
               "--at", "0.5:chambers:40:40")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "0 tables committed, 2 rejected, 0 entry errors, last error 12, off" in proc.stderr
    d = np.genfromtxt(out, delimiter=",", names=True)
    assert np.all(d["sched_on"] == 0)
    assert d["sched_rejected"][-1] == 1
    assert d["sched_reject_count"][-1] == 2
    assert np.all(d["tset_a_degc"][d["t_s"] >= 0.5] == 40.0)  # the host set-point, untouched


def test_setpoint_and_off_events_end_scheduling(tmp_path: Path) -> None:
    tables = write_tables(tmp_path, RAMP, STEADY)
    out = tmp_path / "off.csv"
    events = ("--at", "1:chambers:45:45", "--at", "2:schedule-on", "--at", "2.5:schedule-off")
    proc = run(out, "--duration-s", "3", "--rate-hz", "100", *tables, *events)
    assert proc.returncode == 0, proc.stderr
    d = np.genfromtxt(out, delimiter=",", names=True)
    t = d["t_s"]
    assert np.all(d["sched_on"][(t > 0.4) & (t < 0.99)] == 1)
    assert np.all(d["sched_on"][(t > 1.0) & (t < 1.99)] == 0)
    assert np.all(d["tset_a_degc"][(t > 1.0) & (t < 1.99)] == 45.0)
    assert np.all(d["sched_on"][(t > 2.0) & (t < 2.49)] == 1)
    assert np.all(d["tset_a_degc"][(t > 2.0) & (t < 2.49)] == 30.0)
    assert np.all(d["sched_on"][t > 2.5] == 0)


@pytest.mark.parametrize(
    ("content", "suffix", "message"),
    [
        ("speed_hz,setpoint_degc\n" + "".join(f"{i}.0,30\n" for i in range(17)), ".csv",
         "more than 16 entries"),
        ("speed_hz,setpoint_degc\n0,30\n5,120\n", ".csv", "outside the wire range"),
        ("speed,temp\n0,30\n", ".csv", "must name speed_hz and setpoint_degc"),
        ("speed_hz,setpoint_degc\n0,abc\n", ".csv", "numeric"),
        ("speed_hz,setpoint_degc\n0,30,1\n", ".csv", "line 2: expected 2 columns"),
        ("speed_hz,setpoint_degc\n0,nan\n", ".csv", "line 2:"),
        ("speed_hz,setpoint_degc\n", ".csv", "no entries"),
        ("", ".csv", "no CSV header"),
        ('{"schedule": [{"speed_hz": 0, "setpoint_degc": 30}]}', ".json", "must name speed_hz"),
    ],
)  # fmt: skip
def test_bad_schedule_files_are_refused(
    tmp_path: Path, content: str, suffix: str, message: str
) -> None:
    f = tmp_path / f"s{suffix}"
    f.write_text(content)
    proc = run(tmp_path / "x.csv", "--duration-s", "0.1", "--schedule", str(f))
    assert proc.returncode == 2
    assert message in proc.stderr, proc.stderr
    missing = run(tmp_path / "x.csv", "--schedule", str(tmp_path / "nope.csv"))
    assert missing.returncode == 2 and "No such file" in missing.stderr


def test_scheduled_chamber_steps_meet_the_acceptance_figures(tmp_path: Path) -> None:
    """A scheduled chamber shapes its reference in the fast mode (firmware/core/chamber.h):
    the chamber acceptance figures of test_sil.py hold for it too, with the plant's
    thermocouple noise and a +/-0.5 degC ambient drift: a 30 -> 70 degC step (the schedule's
    entry at 2 Hz, crossed at 2 s) overshoots <= 1.0 degC and is in +/-0.3 degC within 90 s,
    holds +/-0.3 degC, and 70 -> 30 degC (back below 1.95 Hz at 150.5 s) never goes below
    29.7 degC."""
    table = write_csv(tmp_path / "step.csv", validate_schedule([0.0, 2.0], [30.0, 70.0]))
    out = tmp_path / "steps.csv"
    proc = run(out, "--config", "sma", "--temp-degc", "30", "--duration-s", "300",
               "--rate-hz", "100", "--ambient-drift", "0.5:100", "--schedule", str(table),
               "--at", "1:run:3:2", "--at", "150:speed:1:2")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    d = np.genfromtxt(out, delimiter=",", names=True)
    t, sp = d["t_s"], d["tset_a_degc"]
    assert np.all(d["faults"] == 0)
    t_up = t[np.argmax(sp == 70.0)]
    t_dn = t[np.argmax((sp == 30.0) & (t > 100.0))]
    assert t_up == pytest.approx(2.0, abs=0.01) and t_dn == pytest.approx(150.5, abs=0.1)
    for ch in ("a", "b"):
        air = d[f"air_{ch}_degc"]
        up = (t >= t_up) & (t < t_dn)
        out_up = np.nonzero(np.abs(air[up] - 70.0) > 0.3)[0]
        in_band = float(t[up][out_up[-1]] - t_up) if len(out_up) else 0.0
        overshoot = float(np.max(air[up]) - 70.0)
        hold = float(np.max(np.abs(air[(t >= t_up + 30.0) & (t < t_dn)] - 70.0)))
        dn = t >= t_dn
        out_dn = np.nonzero(np.abs(air[dn] - 30.0) > 0.3)[0]
        in_band_dn = float(t[dn][out_dn[-1]] - t_dn) if len(out_dn) else 0.0
        minimum = float(np.min(air[dn]))
        hold_dn = float(np.max(np.abs(air[t >= t_dn + 60.0] - 30.0)))
        print(
            f"chamber {ch.upper()} (fast mode): 30->70 in band after {in_band:.1f} s, overshoot "
            f"{overshoot:.3f} degC, hold |err| {hold:.3f} degC; 70->30 min {minimum:.3f} degC, "
            f"in band after {in_band_dn:.1f} s, hold |err| {hold_dn:.3f} degC"
        )
        assert overshoot <= 1.0 and in_band <= 90.0 and hold <= 0.3
        assert minimum >= 29.7 and hold_dn <= 0.3
        assert in_band < 20.0 and in_band_dn < 30.0  # the point of the fast mode (normal: 44 s)
