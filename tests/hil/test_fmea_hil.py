"""HIL subset of the FMEA matrix (firmware/SAFETY.md): faults injected into the HIL plant over
LCM (PLANT_FAULT_CMD), detected by rig_ctrl over the real bus, judged from the CAN and LCM logs.

- a stuck encoder during a ramp through 10 Hz (row encoder_stuck_10hz),
- a welded heater relay in chamber A at 60 degC (row heater_welded_a),
- a thermocouple that falls off chamber A at 60 degC (row tc_detached_a),
- a host that stops its heartbeat while the rotor runs (row host_lost).

Plant and controller run in lockstep, so a plant fault is timed in plant time: the onset is
the plant's PLANT_FAULT record (tick), the reaction the first CTRL_MOTOR with the drive off or
the first state frame with the row's state, both at the plant tick the controller computed them
from (rig_host.hil.analysis.closing_ticks), and the consequence the plant's PLANT_TRUTH after
the onset. A host fault is timed on the wall clock, which the host's heartbeat and the
controller's host timeout run on (lockstep plant time runs at 0.1-1.5 x of it, with the load):
from the host's last frame to the first state frame with the row's state, both by the CAN
log's stamps, less the wall gap to the state frame before it (the report's latency).
The bounds and the accepted detections are the SIL matrix's (rig_host.faults.ROWS). A row that
is still open there (its detection is not in the firmware) must still fail here too: the test
then checks that and says so, and turns red once the row passes, so that its `open` mark goes.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lcm
import numpy as np
from rig_host import faults, lcmtypes, protocol
from rig_host.hil import analysis as ha
from rig_host.hil.session import Host, Rig, lcm_url_for
from rig_host.logio import read_lcm_log

FAULT, STOP = 5, 4
ROWS = {r.id: r for r in faults.ROWS}


class Injector:
    """PLANT_FAULT_CMD INJECT (the plant applies it before its next step). Made before the
    rig runs: importing the types and joining LCM take the TCG guest's CPU for a while, which
    at the moment of the injection would stall the lockstep pair."""

    def __init__(self) -> None:
        self.F = lcmtypes.rig().plant_fault_t
        self.lc = lcm.LCM(lcm_url_for("vcan0"))
        self.seq = 0

    def __call__(self, spec: str) -> None:
        m = self.F()
        m.utime_us = int(time.time() * 1e6)
        m.seq = self.seq
        self.seq += 1
        m.action = self.F.ACTION_INJECT
        m.spec = spec
        m.slot = -1
        m.kind = ""
        m.index = -1
        self.lc.publish("PLANT_FAULT_CMD", m.encode())


def onsets(log: Path) -> list[Any]:
    F = lcmtypes.rig().plant_fault_t
    msgs = [F.decode(e.data) for e in read_lcm_log(log).events if e.channel == "PLANT_FAULT"]
    return [m for m in msgs if m.action in (F.ACTION_ONSET, F.ACTION_REJECTED)]


@dataclass
class Verdict:
    figures: dict[str, Any]
    failures: list[str]


HOST_IDS = [m.frame_id for m in protocol.load_dbc().messages if "HOST" in m.senders]


def judge(
    rig: Rig, row: faults.Row, setpoint_degc: float | None, host_fault: bool = False
) -> Verdict:
    """host_fault: the host fell silent (its last frame on the bus is the onset, the reaction
    is timed on the wall clock); otherwise the plant's PLANT_FAULT record is the onset."""
    can = ha.read_can(rig.can_log)
    if host_fault:
        host = np.flatnonzero(np.isin(can.can_id, HOST_IDS))
        assert host.size, "no host frame in the CAN log"
        onset_tick = int(ha.closing_ticks(can, host[-1:])[0])
        onset_wall_s = float(can.t[host[-1]])
        what = "host silent"
    else:
        recs = onsets(rig.lcm_log)
        assert recs, "the plant recorded no fault onset (PLANT_FAULT)"
        assert recs[0].action == lcmtypes.rig().plant_fault_t.ACTION_ONSET, recs[0].spec
        onset_tick = int(recs[0].tick)
        what = recs[0].spec
    tr = ha.read_truth(rig.lcm_log)
    after = tr["tick"] >= onset_tick
    assert np.any(after), "no PLANT_TRUTH after the onset"
    # reaction: the drive off (FAULT) or the state the row names, at the controller's tick
    mi = can.sel(0x100)
    m_tick = ha.closing_ticks(can, mi)
    drive_off = can.field(mi, 12, 1) == 0
    si = np.flatnonzero((can.can_id == 0x020) | (can.can_id == 0x300))
    s_tick = ha.closing_ticks(can, si)
    s_state = can.field(si, 12, 4)
    want_state = FAULT if row.reaction == "FAULT" else STOP
    hit_state = np.flatnonzero((s_tick >= onset_tick) & (s_state == want_state))
    hi = can.sel(0x108)  # CTRL_HEATER: both duties 0
    h_tick = ha.closing_ticks(can, hi)
    heaters_off = (can.field(hi, 32, 16) == 0) & (can.field(hi, 48, 16) == 0)
    st = can.sel(0x020)
    st_tick = ha.closing_ticks(can, st)
    bits_after = can.field(st, 16, 32)[st_tick >= onset_tick]
    bits = int(np.bitwise_or.reduce(bits_after)) if bits_after.size else 0
    det_tick = int(s_tick[hit_state[0]]) if hit_state.size else None
    det_ms: float | None = None if det_tick is None else float(det_tick - onset_tick)
    report_gap_ms = 0.0
    if host_fault and det_tick is not None:
        k = hit_state[0]
        det_ms = (float(can.t[si[k]]) - onset_wall_s) * 1e3
        # The state is on the bus once per telemetry period of controller steps, which in
        # lockstep take the plant's pace (0.1-1.5 x real time): the decision came after the
        # report before, so the wall gap between the two, measured in this run, is the
        # report's latency, not the detection's.
        if k > 0:
            report_gap_ms = (float(can.t[si[k]]) - float(can.t[si[k - 1]])) * 1e3
    figures: dict[str, Any] = {
        "row": row.id,
        "fault": what,
        "onset_tick": onset_tick,
        "state_tick": det_tick,
        "state_after_ms": det_ms,
        "state_after_clock": "wall (CAN log stamps)" if host_fault else "plant ticks",
        "state_report_gap_ms": report_gap_ms,
        "drive_off_after_state_ms": None,
        "heaters_off_after_state_ms": None,
        "faults_reported": faults.fault_names(bits),
        "peak_shaft_hz": float(np.max(np.abs(tr["omega_rad_s"][after])) / (2 * np.pi)),
        "peak_air_degc": [
            float(np.max(tr["chamber_a_air_degc"][after])),
            float(np.max(tr["chamber_b_air_degc"][after])),
        ],
        "peak_housing_mm": float(np.max(np.hypot(tr["x_m"][after], tr["y_m"][after])) * 1e3),
        "contact": bool(np.any(tr["contact"][after])),
        "plant_s_after_onset": float((tr["tick"][-1] - onset_tick) * 1e-3),
    }
    if det_tick is not None:
        off = np.flatnonzero((h_tick >= det_tick) & heaters_off)
        if off.size:
            figures["heaters_off_after_state_ms"] = int(h_tick[off[0]]) - det_tick
        off = np.flatnonzero((m_tick >= det_tick) & drive_off)
        if off.size:
            figures["drive_off_after_state_ms"] = int(m_tick[off[0]]) - det_tick
    failures = []
    want = faults.fault_names(int(sum(int(faults.CtrlFBit[n]) for n in row.detect)))
    if not set(want) & set(figures["faults_reported"]):
        failures.append(f"none of {want} reported (got {figures['faults_reported']})")
    if det_ms is None or det_ms > row.bound_ms + report_gap_ms:
        failures.append(f"{row.reaction} not within {row.bound_ms:g} ms: {figures}")
    if setpoint_degc is not None:
        limit = min(faults.AIR_MAX_DEGC, setpoint_degc + faults.AIR_OVER_SETPOINT_K)
        if max(figures["peak_air_degc"]) > limit:
            failures.append(f"air {max(figures['peak_air_degc']):.2f} degC > {limit:g} degC")
    if figures["contact"]:
        failures.append("rotor-bearing contact")
    return Verdict(figures, failures)


def conclude(
    run_dir: Path, row: faults.Row, v: Verdict, speed_limit_hz: float, spurious: int
) -> None:
    v.figures["spurious_faults_before_injection"] = spurious
    if v.figures["peak_shaft_hz"] > speed_limit_hz:
        v.failures.append(f"shaft {v.figures['peak_shaft_hz']:.2f} Hz > {speed_limit_hz:g} Hz")
    v.figures["failures"] = v.failures
    v.figures["open"] = row.open
    (run_dir / "figures.json").write_text(json.dumps(v.figures, indent=1))
    print(json.dumps(v.figures, indent=1))
    if row.open:
        assert v.failures, (
            f"{row.id} passes over the bus but is open in the SIL matrix ({row.open}): "
            "run make faults and remove its open mark"
        )
    else:
        assert not v.failures, v.failures


def arm(host: Host, setpoint: float, target_hz: float, ramp_hz_s: float, tries: int = 5) -> int:
    """Set-points on and (target_hz > 0) RUN; a fault before the injection (a TCG guest on a
    loaded host can miss a deadline or a heartbeat) is cleared and counted, not hidden: the
    count goes into the figures. Returns it."""
    spurious = 0
    for _ in range(tries):
        host.setpoints(setpoint, setpoint)
        if host.wait_state({"IDLE", "FAULT"}, timeout_s=60) == "FAULT":
            spurious += 1
            host.command("CLEAR_FAULTS")
            continue
        if target_hz <= 0.0:
            return spurious
        host.command("RUN", target_hz, ramp_hz_s)
        if host.wait_state({"RUN", "FAULT"}, timeout_s=20) == "RUN":
            return spurious
        spurious += 1
        host.command("CLEAR_FAULTS")
    raise AssertionError(f"no fault-free start in {tries} tries (faults 0x{host.faults:x})")


def test_encoder_stuck_during_ramp(run_dir: Path) -> None:
    row = ROWS["encoder_stuck_10hz"]
    inject = Injector()
    host = Host(thermo=True)
    with Rig(run_dir, config="sma", mode="lockstep", temp_degc=30.0, with_bridge=False) as rig:
        spurious = arm(host, 30.0, 20.0, 2.0)
        host.wait_speed(10.0, 0.25, timeout_s=180)
        t0 = host.sim_s
        inject("encoder_stuck")
        host.wait_plant_s(t0 + 1.5, wall_limit_s=120)
        host.command("STOP")
        host.poll(1.0)
    host.close()
    v = judge(rig, row, None)
    # commanded: the ramp's reference just after the onset (10 Hz + what 1.5 s of a 2 Hz/s
    # ramp adds at most) + 1 Hz
    conclude(run_dir, row, v, min(faults.OVERSPEED_TRIP_HZ, 10.25 + 3.0 + 1.0), spurious)


def chamber_case(run_dir: Path, row_id: str, spec: str, watch_s: float) -> None:
    row = ROWS[row_id]
    inject = Injector()
    host = Host(thermo=True)
    with Rig(run_dir, config="sma", mode="lockstep", temp_degc=60.0, with_bridge=False) as rig:
        spurious = arm(host, 60.0, 0.0, 0.0)
        host.wait_plant_s(host.sim_s + 3.0, wall_limit_s=120)
        t0 = host.sim_s
        inject(spec)
        host.wait_plant_s(t0 + watch_s, wall_limit_s=400)
    host.close()
    conclude(run_dir, row, judge(rig, row, 60.0), 1.0, spurious)


# Plant seconds watched after the onset: in SIL the welded heater takes chamber A over
# 65 degC 1.0 s after the onset and the detached thermocouple 3.7 s after (make faults), so
# an undetected fault has broken the air bound well within these windows.


def test_heater_welded_on(run_dir: Path) -> None:
    chamber_case(run_dir, "heater_welded_a", "heater_welded,chamber=a", 4.0)


def test_thermocouple_detached(run_dir: Path) -> None:
    chamber_case(run_dir, "tc_detached_a", "tc_detached,chamber=a", 6.0)


def test_host_lost(run_dir: Path) -> None:
    row = ROWS["host_lost"]
    host = Host(thermo=True)
    with Rig(run_dir, config="sma", mode="lockstep", temp_degc=30.0, with_bridge=False) as rig:
        spurious = arm(host, 30.0, 12.0, 4.0)
        host.wait_speed(12.0, 0.25, timeout_s=180)
        host.silence()  # the host dies: no heartbeat, no command from now on
        host.wait_plant_s(host.sim_s + 3.0, wall_limit_s=200)
    host.close()
    v = judge(rig, row, None, host_fault=True)
    conclude(run_dir, row, v, min(faults.OVERSPEED_TRIP_HZ, 12.0 + 1.0), spurious)
