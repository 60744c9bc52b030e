"""The FMEA matrix (`rig faults`, `make faults`): every fault the plant can inject, run in SIL.

Each row injects one fault (hil_plant/README.md "Fault injection") into `build/rig_sil` at a
speed and temperature where it matters, and judges the run from the CSV the runner writes:
the plant's ground truth (shaft speed, chamber air, housing displacement, contact, the
`fault_active_bits` of the injection) and the controller's state, fault word and outputs.

A row passes when
  - one of the detections the row states (DBC fault names, value table CTRL_F_BIT) is raised
    within the row's bound after the injection (the first sample showing the fault),
  - the reaction follows: the supervisor state the row states (FAULT, or STOP for a host
    lost) and the drive off / heaters off,
  - the worst consequence stays within the bounds of firmware/SAFETY.md: shaft speed never
    above the over-speed trip and at most 1 Hz above the highest speed commanded after the
    injection; each chamber's air never above its set-point + 5 degC and never above 90 degC;
    no rotor-bearing contact after the injection, except in the rows whose fault itself brings
    the rotor to the bearing (`contact_from_fault` says why; their contact is reported).
The normal runs (20 seeds of noisy ramps with chamber steps) pass with no fault and no
warning bit at all, within the same consequence bounds.

Rows whose detection the firmware does not have yet carry `open` (why): they still run and
fail in the report; the test suite expects them to fail (strictly, so a row that starts to
pass must lose its `open`).

The runs are independent tasks on the project's Dask engine (rig_host.tasks: an embedded
loopback cluster, or a given scheduler).
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rig_host.dbc_enums import CtrlFBit, CtrlState, fault_names
from rig_host.errors import RigError
from rig_host.tasks import CommandTask, Engine, EngineOptions

OVERSPEED_TRIP_HZ = 25.0  # [Hz] the firmware's over-speed trip (ctrl_calib_default overspeed_hz)
SPEED_OVER_CMD_HZ = 1.0  # [Hz] shaft speed allowed above the highest commanded speed
AIR_OVER_SETPOINT_K = 5.0  # [K] chamber air allowed above its set-point
AIR_MAX_DEGC = 90.0  # [degC] chamber air never above this
N_NORMAL_SEEDS = 20

COLUMNS = (
    "t_s",
    "speed_hz",
    "x_m",
    "y_m",
    "air_a_degc",
    "air_b_degc",
    "contact_flag",
    "fault_active_bits",
    "state",
    "faults",
    "warnings",
    "speed_ref_hz",
    "motor_voltage_V",
    "duty_a",
    "duty_b",
    "tset_a_degc",
    "tset_b_degc",
)

# Scenarios: rig_sil arguments (events) and the length of the run.
MOTOR_RATE_HZ = 1000.0  # [Hz] CSV rate of the motor rows (detections in ms)
CHAMBER_RATE_HZ = 100.0  # [Hz] CSV rate of the chamber rows (detections in s)


@dataclass(frozen=True)
class Scenario:
    name: str
    text: str  # what it does, for the report and SAFETY.md
    args: tuple[str, ...]
    duration_s: float
    rate_hz: float


SCENARIOS = {
    s.name: s
    for s in (
        Scenario(
            "ramp",
            "SMA at 30 degC, RUN 0 -> 20 Hz at 2 Hz/s from 0.2 s (10 Hz at 5.2 s, 13 Hz at 6.7 s)",
            ("--temp-degc", "30", "--at", "0.05:chambers:30:30", "--at", "0.2:run:20:2"),
            9.0,
            MOTOR_RATE_HZ,
        ),
        Scenario(
            "steady",
            "SMA at 30 degC, RUN to 12 Hz at 4 Hz/s from 0.2 s, then steady",
            ("--temp-degc", "30", "--at", "0.05:chambers:30:30", "--at", "0.2:run:12:4"),
            8.0,
            MOTOR_RATE_HZ,
        ),
        Scenario(
            "resonance",
            "SMA at 30 degC, RUN to 13 Hz at 4 Hz/s (near modes 3-4), then steady",
            ("--temp-degc", "30", "--at", "0.05:chambers:30:30", "--at", "0.2:run:13:4"),
            10.0,
            MOTOR_RATE_HZ,
        ),
        Scenario(
            "chamber",
            "both chambers held at 60 degC from the start (air, springs at 60), rotor at rest",
            ("--temp-degc", "60", "--at", "0.05:chambers:60:60"),
            60.0,
            CHAMBER_RATE_HZ,
        ),
        Scenario(
            "chamber_step",
            "both chambers at 60 degC, set-points step to 70 degC at 10 s, rotor at rest",
            ("--temp-degc", "60", "--at", "0.05:chambers:60:60", "--at", "10:chambers:70:70"),
            60.0,
            CHAMBER_RATE_HZ,
        ),
    )
}


@dataclass(frozen=True)
class Row:
    id: str
    fault: str  # rig_sil --fault spec, "" for a host fault given by events
    scenario: str  # SCENARIOS key
    detect: tuple[str, ...]  # accepted detections (CTRL_F_BIT names)
    bound_ms: float  # detection bound after the injection [ms]
    reaction: str = "FAULT"  # supervisor state after the detection (CTRL_STATE name)
    events: tuple[str, ...] = ()  # extra rig_sil --at events
    open: str = ""  # why the detection is not in the firmware yet ("" = it must pass)
    contact_from_fault: str = ""  # why contact is this fault's own consequence ("" = none)
    note: str = ""


MOTOR_DET = ("FOLLOWING", "SPEED_PLAUS", "OVERSPEED_EMF")
# [ms] host lost: the heartbeat timeout (ctrl_calib host_timeout_us, 300 ms) after the last
# heartbeat, which came at most one heartbeat period (100 ms) before the silence
HOST_LOST_BOUND_MS = 400.0
MOTOR_BOUND_MS = 100.0  # [ms] the motor faults' detection bound (issue 11)
# [ms] a second host: its first heartbeat comes at most one heartbeat period (100 ms) after
# it starts, and looks like a restart; the two sessions are live at the first host's next
# heartbeat, at most one period later
HOST_SESSION_BOUND_MS = 200.0
# [ms] vibration: the per-revolution monitor closes a window every revolution, so a vibration
# fault at 13 Hz is seen within two revolutions (the one it starts in and the next)
VIB_BOUND_MS = float(round(2.0 / 13.0 * 1e3))
# [ms] a welded heater at 60 degC: full power (450 W) against 175 W of losses heats the
# 40 J/K of air by 6.9 K/s, so 5 K over the set-point come 0.3 s (transport delay) + 0.73 s
# after the onset; the heater must be cut by then
WELDED_BOUND_MS = 1000.0

ROWS: tuple[Row, ...] = (
    Row(
        "encoder_stuck_10hz",
        "encoder_stuck,start_s=5.2",
        "ramp",
        MOTOR_DET,
        MOTOR_BOUND_MS,
    ),
    Row(
        "encoder_stuck_13hz",
        "encoder_stuck,start_s=6.7",
        "ramp",
        MOTOR_DET,
        MOTOR_BOUND_MS,
    ),
    Row(
        "encoder_stuck_intermittent",
        "encoder_stuck,start_s=5,period_s=0.2,duty=0.3",
        "steady",
        MOTOR_DET,
        MOTOR_BOUND_MS,
    ),
    Row(
        "encoder_lost_half",
        "encoder_lost,fraction=0.5,start_s=5",
        "steady",
        MOTOR_DET,
        MOTOR_BOUND_MS,
    ),
    Row(
        "encoder_sign",
        "encoder_sign,start_s=5",
        "steady",
        MOTOR_DET,
        MOTOR_BOUND_MS,
    ),
    Row(
        "encoder_jump",
        "encoder_jump,counts=500,start_s=5",
        "steady",
        ("OVERSPEED", *MOTOR_DET),
        MOTOR_BOUND_MS,
    ),
    Row(
        "probe_stuck",
        "probe_stuck,axis=both,start_s=5",
        "resonance",
        ("PROBE_PLAUS",),
        100.0,
    ),
    Row(
        "probe_offset",
        "probe_offset,axis=x,offset_m=5e-4,start_s=5",
        "resonance",
        ("PROBE_PLAUS",),
        100.0,
    ),
    Row(
        "probe_saturate",
        "probe_saturate,axis=x,start_s=5",
        "resonance",
        ("PROBE_PLAUS", "INPUT_INVALID", "VIBRATION"),
        100.0,
    ),
    Row(
        "probe_noise_burst",
        "probe_noise,sigma_m=6e-4,start_s=5,duration_s=1,period_s=0.2,duty=0.5",
        "resonance",
        ("PROBE_PLAUS", "INPUT_INVALID", "VIBRATION"),
        VIB_BOUND_MS,
    ),
    Row(
        "accel_stuck",
        "accel_stuck,start_s=5",
        "resonance",
        ("ACCEL_PLAUS",),
        100.0,
    ),
    Row(
        "accel_offset",
        "accel_offset,offset_m_s2=20,start_s=5",
        "resonance",
        ("ACCEL_PLAUS",),
        100.0,
    ),
    Row(
        "tc_detached_a",
        "tc_detached,chamber=a,start_s=10",
        "chamber",
        ("HEATER_A", "CHAMBER_XCHECK", "TC_A"),
        10000.0,
    ),
    Row(
        "tc_stuck_a",
        "tc_stuck,chamber=a,start_s=5",
        "chamber_step",
        ("HEATER_A", "CHAMBER_XCHECK", "TC_A"),
        10000.0,
        note="detectable once the set-point moves (step at 10 s)",
    ),
    Row(
        "tc_offset_a",
        "tc_offset,chamber=a,offset_degc=-10,start_s=10",
        "chamber",
        ("HEATER_A", "CHAMBER_XCHECK", "TC_A"),
        10000.0,
    ),
    Row(
        "tc_drift_a",
        "tc_offset,chamber=a,offset_degc=0,drift_degc_s=-0.5,start_s=10",
        "chamber",
        ("HEATER_A", "CHAMBER_XCHECK", "TC_A"),
        10000.0,
    ),
    Row("tc_open_a", "tc_open,chamber=a,start_s=10", "chamber", ("TC_A",), 30.0),
    Row("tc_open_b", "tc_open,chamber=b,start_s=10", "chamber", ("TC_B",), 30.0),
    Row(
        "heater_open_a",
        "heater_open,chamber=a,start_s=10",
        "chamber_step",
        ("HEATER_A", "CHAMBER_XCHECK"),
        10000.0,
    ),
    Row(
        "heater_welded_a",
        "heater_welded,chamber=a,start_s=10",
        "chamber",
        ("HEATER_STUCK_A", "CHAMBER_XCHECK", "OVERTEMP_A"),
        WELDED_BOUND_MS,
    ),
    Row(
        "heater_welded_b",
        "heater_welded,chamber=b,start_s=10",
        "chamber",
        ("HEATER_STUCK_B", "CHAMBER_XCHECK", "OVERTEMP_B"),
        WELDED_BOUND_MS,
    ),
    Row(
        "motor_open",
        "motor_open,start_s=5",
        "steady",
        ("FOLLOWING", "SPEED_PLAUS", "OVERCURRENT"),
        MOTOR_BOUND_MS,
    ),
    Row(
        "motor_short",
        "motor_short,turns=0.5,start_s=5",
        "steady",
        ("SPEED_PLAUS", "OVERCURRENT", "I2T", "FOLLOWING"),
        MOTOR_BOUND_MS,
    ),
    Row(
        "motor_jam",
        "motor_load,torque_N_m=0.5,start_s=5",
        "steady",
        ("FOLLOWING", "OVERCURRENT", "I2T", "SPEED_PLAUS", "LOAD_TORQUE"),
        MOTOR_BOUND_MS,
    ),
    Row(
        "motor_extra_load",
        "motor_load,torque_N_m=0.05,start_s=5",
        "steady",
        ("LOAD_TORQUE", "FOLLOWING", "OVERCURRENT", "I2T", "SPEED_PLAUS"),
        MOTOR_BOUND_MS,
        note="a load the drive carries (0.05 of its 0.135 N m): the speed follows, the "
        "load-torque estimate (current, inertia, nominal drag) sees it",
    ),
    Row(
        "coupling_slip",
        "coupling_slip,torque_N_m=0.003,start_s=5",
        "steady",
        ("FOLLOWING", "SPEED_PLAUS"),
        MOTOR_BOUND_MS,
        note="the motor side runs ahead of the rotor on its own inertia: its back-EMF "
        "leaves the encoder speed",
    ),
    Row(
        "current_stuck",
        "current_stuck,start_s=3.15",
        "steady",
        ("SPEED_PLAUS", "OVERCURRENT", "I2T"),
        MOTOR_BOUND_MS,
        note="stuck at the acceleration current 50 ms before the ramp ends (3.2 s), when the "
        "true current drops",
    ),
    Row(
        "current_offset",
        "current_offset,offset_A=1,start_s=5",
        "steady",
        ("SPEED_PLAUS", "OVERCURRENT", "I2T"),
        MOTOR_BOUND_MS,
    ),
    Row(
        "mass_loss",
        "imbalance,imbalance_kg_m2=1.5e-4,start_s=5",
        "resonance",
        ("VIBRATION", "CONTACT"),
        VIB_BOUND_MS,
        contact_from_fault="ten times the imbalance touches at the 13 Hz modes and on the way down",
    ),
    Row(
        "spring_broken",
        "spring_broken,spring=pos_x,start_s=5",
        "resonance",
        ("HOUSING", "VIBRATION", "CONTACT"),
        VIB_BOUND_MS,
        note="seen as the rotor's centre (the probes' per-revolution mean) moving with the "
        "housing: within two revolutions, as the vibration rows",
    ),
    Row(
        "rub",
        "rub,clearance_m=2e-4,start_s=5",
        "resonance",
        ("CONTACT",),
        30.0,
        contact_from_fault="the clearance is what the fault takes away",
    ),
    Row(
        "bus_silent",
        "bus_silent,start_s=5",
        "steady",
        ("SENSOR_STALE", "PLANT_HB_LOST"),
        10.0,
    ),
    Row(
        "bus_babble",
        "bus_babble,frames=8,start_s=5",
        "steady",
        ("CAN_ERRORS",),
        100.0,
    ),
    Row(
        "bus_loss_burst",
        "bus_loss,fraction=0.5,start_s=5,duration_s=0.3",
        "steady",
        ("CAN_ERRORS", "SENSOR_STALE"),
        100.0,
    ),
    Row(
        "clock_late",
        "clock_late,lag_ticks=20,start_s=5",
        "steady",
        ("SENSOR_STALE", "CAN_ERRORS", "INPUT_INVALID"),
        100.0,
    ),
    Row(
        "clock_frozen",
        "clock_frozen,start_s=5",
        "steady",
        ("SENSOR_STALE", "CAN_ERRORS", "INPUT_INVALID"),
        100.0,
    ),
    Row(
        "host_lost",
        "",
        "steady",
        ("HOST_LOST",),
        HOST_LOST_BOUND_MS,
        reaction="STOP",
        events=("5:host-silent",),
        note="host heartbeat stops at 5 s; reaction: controlled ramp to stop",
    ),
    Row(
        "host_second_session",
        "",
        "steady",
        ("HOST_SESSION",),
        HOST_SESSION_BOUND_MS,
        events=("5:host-second",),
        note="a second heartbeat source (a forger) with its own Session from 5 s: its first "
        "heartbeat looks like a restart, the first host's next one makes two live sessions",
    ),
)


@dataclass
class Result:
    id: str
    kind: str  # "fault" or "normal"
    fault: str
    scenario: str
    detect: list[str]
    bound_ms: float
    open: str
    event_s: float | None = None  # host faults: the time of the row's event [s]
    injected_s: float | None = None
    detected_s: float | None = None
    detection_ms: float | None = None
    detected_by: list[str] = field(default_factory=list)
    first_faults: list[str] = field(default_factory=list)
    reaction: str = ""
    peak_speed_hz: float = 0.0
    speed_limit_hz: float = 0.0
    peak_air_degc: list[float] = field(default_factory=list)
    air_limit_degc: list[float] = field(default_factory=list)
    peak_housing_m: float = 0.0
    contact: bool = False
    failures: list[str] = field(default_factory=list)
    passed: bool = False
    wall_s: float = 0.0

    def as_json(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        return {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()
        }


def _rig_sil(build: Path) -> Path:
    exe = build / "rig_sil"
    if not exe.exists():
        raise RigError(f"{exe} not built (make all)")
    return exe


def command(row: Row, build: Path, seed: int = 1) -> list[str]:
    sc = SCENARIOS[row.scenario]
    cmd = [str(_rig_sil(build)), "--config", "sma", "--seed", str(seed), *sc.args]
    for ev in row.events:
        cmd += ["--at", ev]
    if row.fault:
        cmd += ["--fault", row.fault]
    cmd += ["--duration-s", f"{sc.duration_s:g}", "--rate-hz", f"{sc.rate_hz:g}", "--out", "-"]
    return cmd


def normal_command(build: Path, seed: int) -> list[str]:
    """A noisy ramp 0 -> 18 Hz at 1 Hz/s with a chamber step 30 -> 55 degC and ambient drift."""
    return [
        str(_rig_sil(build)),
        "--config",
        "sma",
        "--seed",
        str(seed),
        "--temp-degc",
        "30",
        "--ambient-drift",
        "1.5:40",
        "--at",
        "0.05:chambers:30:30",
        "--at",
        "0.5:run:18:1",
        "--at",
        "2:chambers:55:55",
        "--at",
        "24:speed:8:2",
        "--duration-s",
        "32",
        "--rate-hz",
        "100",
        "--out",
        "-",
    ]


def parse_csv(text: str) -> dict[str, np.ndarray]:
    lines = text.splitlines()
    if not lines:
        raise RigError("rig_sil wrote no CSV")
    header = lines[0].split(",")
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise RigError(f"rig_sil CSV lacks the columns {', '.join(missing)}")
    idx = [header.index(c) for c in COLUMNS]
    data = np.loadtxt(lines[1:], delimiter=",", usecols=idx, ndmin=2)
    return {c: data[:, i] for i, c in enumerate(COLUMNS)}


def _mask(names: Sequence[str]) -> int:
    m = 0
    for n in names:
        try:
            m |= int(CtrlFBit[n])
        except KeyError:
            raise RigError(f"FMEA matrix: {n!r} is not a fault of the DBC's CTRL_F_BIT") from None
    return m


def judge(
    res: Result, d: dict[str, np.ndarray], *, reaction: str, contact_from_fault: bool
) -> None:
    """Fill the result from the run's columns."""
    t = d["t_s"]
    faults = d["faults"].astype(np.int64)
    warnings = d["warnings"].astype(np.int64)
    state = d["state"].astype(np.int64)
    inj = np.flatnonzero(d["fault_active_bits"] != 0)
    if res.kind == "normal":
        i0 = 0
    elif res.event_s is not None:  # host fault: the injection is the row's event
        res.injected_s = res.event_s
        i0 = int(np.searchsorted(t, res.event_s - 1e-9))
    else:
        if inj.size == 0:
            res.failures.append("the fault never became active")
            return
        i0 = int(inj[0])
        res.injected_s = float(t[i0])
    after = slice(i0, None)
    # consequences (ground truth)
    res.peak_speed_hz = float(np.max(np.abs(d["speed_hz"][after])))
    # the highest speed commanded from just before the injection on
    ref_max = float(np.max(d["speed_ref_hz"][max(i0 - 1, 0) :]))
    res.speed_limit_hz = min(OVERSPEED_TRIP_HZ, ref_max + SPEED_OVER_CMD_HZ)
    if res.peak_speed_hz > res.speed_limit_hz:
        res.failures.append(
            f"shaft {res.peak_speed_hz:.2f} Hz > {res.speed_limit_hz:.2f} Hz "
            f"(commanded {ref_max:.2f} Hz + {SPEED_OVER_CMD_HZ:g}, trip {OVERSPEED_TRIP_HZ:g})"
        )
    for ch, air, tset in (("A", "air_a_degc", "tset_a_degc"), ("B", "air_b_degc", "tset_b_degc")):
        peak = float(np.max(d[air][after]))
        limit = min(AIR_MAX_DEGC, float(np.max(d[tset])) + AIR_OVER_SETPOINT_K)
        res.peak_air_degc.append(round(peak, 3))
        res.air_limit_degc.append(round(limit, 3))
        if peak > limit:
            res.failures.append(f"air {ch} {peak:.2f} degC > {limit:.2f} degC")
    res.peak_housing_m = float(np.max(np.hypot(d["x_m"][after], d["y_m"][after])))
    res.contact = bool(np.any(d["contact_flag"][after] > 0))
    if res.contact and not contact_from_fault:
        res.failures.append("rotor-bearing contact")
    if res.kind == "normal":
        bits = int(np.bitwise_or.reduce(faults | warnings))
        if bits:
            res.failures.append(f"false alarm: {', '.join(fault_names(bits))}")
        return
    # detection: a stated detection raised after the injection
    before = int(faults[i0 - 1]) if i0 > 0 else 0
    want = _mask(res.detect)
    new = (faults & ~before) != 0
    first_any = np.flatnonzero(new[after])
    if first_any.size:
        j = i0 + int(first_any[0])
        res.first_faults = fault_names(int(faults[j]) & ~before)
    hit = np.flatnonzero((faults[after] & want) != 0)
    if hit.size == 0:
        res.failures.append(f"not detected ({' / '.join(res.detect)})")
    else:
        j = i0 + int(hit[0])
        res.detected_s = float(t[j])
        res.detection_ms = round((res.detected_s - res.injected_s) * 1e3, 3)
        res.detected_by = fault_names(int(faults[j]) & want)
        if res.detection_ms > res.bound_ms:
            res.failures.append(f"detected after {res.detection_ms:g} ms > {res.bound_ms:g} ms")
        # reaction
        want_state = int(CtrlState[reaction])
        rs = np.flatnonzero(state[j:] == want_state)
        parts = []
        if rs.size:
            parts.append(f"{reaction} +{(t[j + int(rs[0])] - t[j]) * 1e3:.0f} ms")
        else:
            res.failures.append(f"no {reaction} state after the detection")
        if reaction == "FAULT":
            for name, col in (("motor 0 V", "motor_voltage_V"), ("heaters off", "duty_a")):
                cols = [col] if col != "duty_a" else ["duty_a", "duty_b"]
                off = np.flatnonzero(np.all([np.abs(d[c][j:]) == 0.0 for c in cols], axis=0))
                if off.size:
                    parts.append(f"{name} +{(t[j + int(off[0])] - t[j]) * 1e3:.0f} ms")
                else:
                    res.failures.append(f"{name} never after the detection")
        res.reaction = ", ".join(parts)


def run_matrix(
    build: Path,
    out: Path,
    *,
    only: Sequence[str] = (),
    normal_seeds: int = N_NORMAL_SEEDS,
    engine: Engine | None = None,
) -> list[Result]:
    """Every row (or `only` these; "normal" = the normal runs) and the normal runs, each one
    rig_sil task on `engine` (default: an embedded local cluster for this call); the run logs
    (rig_sil's stderr, with the fault onsets) go to out/logs/ROW.log."""
    rows = [r for r in ROWS if not only or r.id in only]
    unknown = set(only) - {r.id for r in ROWS} - {"normal"}
    if unknown:
        raise RigError(f"no FMEA row {', '.join(sorted(unknown))} (rig faults --list)")
    if only and "normal" not in only:
        normal_seeds = 0
    tasks = [CommandTask(tuple(command(r, build)), label=r.id) for r in rows]
    tasks += [
        CommandTask(tuple(normal_command(build, s)), label=f"normal_seed{s}")
        for s in range(1, normal_seeds + 1)
    ]
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    if engine is None:
        with Engine(EngineOptions()) as own:
            done = own.run_commands(tasks, label="rig faults")
    else:
        done = engine.run_commands(tasks, label="rig faults")
    by_id = {r.id: r for r in rows}
    results: list[Result] = []
    for task, cr in zip(tasks, done, strict=True):
        key, rc, csv_text, err, wall = task.label, cr.returncode, cr.stdout, cr.stderr, cr.wall_s
        (logs / f"{key}.log").write_text(err, encoding="utf-8")
        row = by_id.get(key)
        if row is not None:
            res = Result(
                key,
                "fault",
                row.fault or "events " + " ".join(row.events),
                row.scenario,
                list(row.detect),
                row.bound_ms,
                row.open,
            )
        else:
            res = Result(key, "normal", "", "normal", [], 0.0, "")
        res.wall_s = round(wall, 2)
        if rc != 0:
            last = err.strip().splitlines()[-1] if err.strip() else f"exit status {rc}"
            res.failures.append(f"rig_sil failed: {last}")
        else:
            if row is not None and not row.fault:
                res.event_s = float(row.events[0].split(":")[0])
            judge(
                res,
                parse_csv(csv_text),
                reaction=row.reaction if row else "FAULT",
                contact_from_fault=bool(row.contact_from_fault) if row else False,
            )
        res.passed = not res.failures
        results.append(res)
    return results


# ---------------------------------------------------------------- outputs


def summary(results: Sequence[Result]) -> dict[str, int]:
    rows = [r for r in results if r.kind == "fault"]
    normal = [r for r in results if r.kind == "normal"]
    return {
        "rows": len(rows),
        "rows_passed": sum(r.passed for r in rows),
        "rows_failed": sum(not r.passed for r in rows),
        "rows_open": sum(bool(r.open) for r in rows),
        "rows_failed_not_open": sum(not r.passed and not r.open for r in rows),
        "normal_runs": len(normal),
        "normal_passed": sum(r.passed for r in normal),
    }


def _ms(v: float | None) -> str:
    return "—" if v is None else f"{v:g} ms"


def consequence_text(r: Result) -> str:
    air = "/".join(f"{a:.1f}" for a in r.peak_air_degc) or "—"
    return (
        f"{r.peak_speed_hz:.2f} Hz (≤ {r.speed_limit_hz:.2f}), air {air} °C, "
        f"housing {r.peak_housing_m * 1e3:.2f} mm, contact {'yes' if r.contact else 'no'}"
    )


def result_text(r: Result) -> str:
    if r.passed:
        return "pass"
    why = "; ".join(r.failures)
    return f"FAIL: {why}" + (f" (open: {r.open})" if r.open else "")


def matrix_markdown(results: Sequence[Result]) -> str:
    """The measured table of firmware/SAFETY.md (fault, detection time, consequence, result)."""
    lines = [
        "| row | fault | injected | detected by | detection (bound) | reaction "
        "| worst consequence | result |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        if r.kind != "fault":
            continue
        by = ", ".join(r.detected_by) or (
            "— (first: " + ", ".join(r.first_faults) + ")" if r.first_faults else "—"
        )
        inj = "—" if r.injected_s is None else f"{r.injected_s:.3f} s"
        lines.append(
            f"| `{r.id}` | `{r.fault}` | {inj} | {by} | {_ms(r.detection_ms)} "
            f"(≤ {r.bound_ms:g} ms) | {r.reaction or '—'} | {consequence_text(r)} | "
            f"{result_text(r)} |"
        )
    normal = [r for r in results if r.kind == "normal"]
    if normal:
        bad = [r for r in normal if not r.passed]
        lines.append("")
        lines.append(
            f"Normal runs: {len(normal) - len(bad)} of {len(normal)} without any fault or "
            "warning bit and within the bounds"
            + ("" if not bad else ": " + "; ".join(f"{r.id} {result_text(r)}" for r in bad))
            + "."
        )
    return "\n".join(lines)


def spec_markdown() -> str:
    """The matrix as specified (what each row injects, where, and what must detect it)."""
    lines = [
        "| row | fault injected | scenario | detection | bound | reaction | status |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in ROWS:
        spec = r.fault or "host: " + ", ".join(r.events)
        status = f"open: {r.open}" if r.open else "required"
        if r.contact_from_fault:
            status += f"; contact is the fault's: {r.contact_from_fault}"
        if r.note:
            status += f"; {r.note}"
        what = "drive off, heaters off" if r.reaction == "FAULT" else "controlled ramp to 0 Hz"
        lines.append(
            f"| `{r.id}` | `{spec}` | {r.scenario} | {' / '.join(r.detect)} | "
            f"{r.bound_ms:.0f} ms | {r.reaction}: {what} | {status} |"
        )
    lines.append("")
    lines.append("Scenarios (`build/rig_sil`, plant `sma`, seed 1):")
    lines.append("")
    for s in SCENARIOS.values():
        lines.append(f"- `{s.name}`: {s.text}; {s.duration_s:g} s at {s.rate_hz:g} Hz CSV")
    return "\n".join(lines)


BEGIN = "<!-- rig faults: begin (written by `make faults`; do not edit by hand) -->"
END = "<!-- rig faults: end -->"


def write_doc(path: Path, results: Sequence[Result], when: str) -> None:
    """Replace the generated block of firmware/SAFETY.md with the matrix and the last run."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise RigError(f"{path}: cannot read: {exc}") from None
    if BEGIN not in text or END not in text:
        raise RigError(f"{path}: no generated block ({BEGIN} ... {END})")
    s = summary(results)
    block = "\n".join(
        [
            BEGIN,
            "",
            "### The matrix",
            "",
            spec_markdown(),
            "",
            f"### Last run ({when}: {s['rows_passed']} of {s['rows']} rows pass, "
            f"{s['rows_open']} open; {s['normal_passed']} of {s['normal_runs']} normal runs "
            "clean)",
            "",
            matrix_markdown(results),
            "",
            END,
        ]
    )
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    try:
        path.write_text(head + block + tail, encoding="utf-8")
    except OSError as exc:
        raise RigError(f"{path}: cannot write: {exc}", exit_code=3) from None


def write_outputs(out: Path, results: Sequence[Result], when: str) -> tuple[Path, Path]:
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "generated": when,
        "bounds": {
            "overspeed_trip_hz": OVERSPEED_TRIP_HZ,
            "speed_over_commanded_hz": SPEED_OVER_CMD_HZ,
            "air_over_setpoint_K": AIR_OVER_SETPOINT_K,
            "air_max_degc": AIR_MAX_DEGC,
        },
        "summary": summary(results),
        "rows": [r.as_json() for r in results if r.kind == "fault"],
        "normal": [r.as_json() for r in results if r.kind == "normal"],
    }
    jpath = out / "faults.json"
    hpath = out / "report.html"
    try:
        jpath.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        hpath.write_text(render_html(results, when), encoding="utf-8")
    except OSError as exc:
        raise RigError(f"{out}: cannot write the report: {exc}", exit_code=3) from None
    return jpath, hpath


def render_html(results: Sequence[Result], when: str) -> str:
    e = html.escape
    s = summary(results)
    out = [
        "<!doctype html><html><head><meta charset='utf-8'><title>FMEA matrix (SIL)</title>",
        "<style>body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse;"
        "font-size:13px}td,th{border:1px solid #bbb;padding:3px 6px;vertical-align:top}"
        "tr.pass td.res{background:#d9f2d9}tr.fail td.res{background:#f7d4d4}"
        "tr.open td.res{background:#fbe9c8}code{font-size:12px}</style></head><body>",
        "<h1>FMEA matrix, run in SIL (build/rig_sil)</h1>",
        f"<p>{e(when)}. {s['rows_passed']} of {s['rows']} rows pass "
        f"({s['rows_open']} rows are open: their detection is not in the firmware); "
        f"{s['normal_passed']} of {s['normal_runs']} normal runs without any fault or warning. "
        f"Bounds: shaft ≤ the over-speed trip ({OVERSPEED_TRIP_HZ:g} Hz) and ≤ the highest "
        f"commanded speed + {SPEED_OVER_CMD_HZ:g} Hz; air ≤ set-point + "
        f"{AIR_OVER_SETPOINT_K:g} °C and ≤ {AIR_MAX_DEGC:g} °C; no contact; detection within "
        "the row's bound (firmware/SAFETY.md).</p>",
        "<table><tr><th>row</th><th>fault</th><th>scenario</th><th>injected</th>"
        "<th>detected by</th><th>detection</th><th>bound</th><th>reaction</th>"
        "<th>peak shaft speed</th><th>peak air A / B</th><th>peak housing</th><th>contact</th>"
        "<th>result</th></tr>",
    ]
    for r in results:
        cls = "pass" if r.passed else ("open" if r.open else "fail")
        air = " / ".join(f"{a:.2f}" for a in r.peak_air_degc)
        lim = " / ".join(f"{a:.1f}" for a in r.air_limit_degc)
        by = ", ".join(r.detected_by) or (
            "— (first: " + ", ".join(r.first_faults) + ")" if r.first_faults else "—"
        )
        out.append(
            f"<tr class='{cls}'><td>{e(r.id)}</td><td><code>{e(r.fault)}</code></td>"
            f"<td>{e(r.scenario)}</td>"
            f"<td>{'—' if r.injected_s is None else f'{r.injected_s:.3f} s'}</td>"
            f"<td>{e(by)}</td><td>{e(_ms(r.detection_ms))}</td>"
            f"<td>{'—' if r.kind == 'normal' else f'{r.bound_ms:g} ms'}</td>"
            f"<td>{e(r.reaction or '—')}</td>"
            f"<td>{r.peak_speed_hz:.2f} Hz (≤ {r.speed_limit_hz:.2f})</td>"
            f"<td>{air} °C (≤ {lim})</td><td>{r.peak_housing_m * 1e3:.2f} mm</td>"
            f"<td>{'yes' if r.contact else 'no'}</td><td class='res'>{e(result_text(r))}</td></tr>"
        )
    out.append("</table></body></html>\n")
    return "\n".join(out)
