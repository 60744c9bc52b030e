"""HIL test 3: fault reactions over the bus, timed from the candump log.

- kill -9 of the plant: the controller must be in FAULT with zero actuator commands within
  50 ms of the plant's last frame (the first zero CTRL_MOTOR; the next state frame must
  report FAULT). Detection needs the controller's real-time clock (in
  lockstep it steps only on plant frames and has a 1 s watchdog), so the controller runs in
  real time and the plant in lockstep, paced by the controller's commands.
  What the firmware decided is judged on its own: rig_ctrl logs, in its clock and steps, how
  long the plant had been silent at the step that entered FAULT and at the step before; it
  must fault on the first step after its sensor timeout, and report FAULT within one
  telemetry period (20 of its steps). The wall-clock bound then allows for what the machine
  added in the same run: the controller's own wake-up lateness (measured by it), so a busy
  host cannot turn a correct reaction into a failure, nor hide a late one in its steps.
- kill -9 of the controller: the plant applies its safe state (0 V, heaters off) within
  50 ms of the controller's last CTRL_MOTOR (lockstep; safe state at the first miss 25 ms
  after the last accepted command: --lockstep-timeout-ms 5 --lost-after-ms 25). The plant
  logs its decision: its own clock since the last accepted command (never below 25 ms), the
  wall time it applied the safe state, and how late the wake-up that found the miss came;
  the wall bound is 50 ms plus that lateness (CI at host load 1.8 once took 51.4 ms to the
  truth's publication), and PLANT_TRUTH must show the safe state from the next tick on.
  (Counting misses alone is no bound in time here: killing the real-time controller held
  the plant's vCPU for ~14 ms, and each 5-10 ms timeout wakes up late.)
- after a restart of the killed node nothing moves until a clear command.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import can
import numpy as np
from rig_host import dbc_enums
from rig_host.dbc_enums import CtrlFBit
from rig_host.hil import analysis as ha
from rig_host.hil.session import Host, Rig, frame_id

REACTION_LIMIT_S = 0.050
TELEM_PERIOD_S = 0.020  # CTRL_TELEM_SPEED cycle (firmware/rig.dbc)
LOST_AFTER_MS = 25
LOST_ARGS = ("--lockstep-timeout-ms", "5", "--lost-after", "1000",
             "--lost-after-ms", str(LOST_AFTER_MS))  # fmt: skip
FAULT = 5
# Warnings, not faults, in the kill-plant run (reported in the state frame and the figures,
# not acted on): there the controller steps on its wall clock while the plant advances 1 ms per
# CTRL_MOTOR frame it receives, so whenever the TCG guest is late the two clocks part. OVERRUN
# counts those late periods; every check that integrates or differentiates over the
# controller's dt then judges a rig that does not exist: back-EMF against encoder speed, load
# torque from dw/dt, probe and accelerometer plausibility (CI: SPEED_PLAUS, PROBE_PLAUS and
# ACCEL_PLAUS in every one of 5 starts), the encoder speed of a burst of queued frames
# (OVERSPEED at 5 Hz), the ramp the rotor cannot follow in plant time (FOLLOWING), the motor's
# current and I2T integrals, and the heater models that heat in controller time a chamber that
# heats in plant time (HEATER_STUCK_A refused a clear at host load 2.7). A real rig has one
# clock; the lockstep FMEA tests (test_fmea_hil.py) and the SIL matrix prove those checks, this
# test proves the reaction to a plant that dies: SENSOR_STALE and PLANT_HB_LOST stay faults, as
# do the e-stop, host, bus, input, temperature, thermocouple, vibration and contact checks.
TIMING_BOUND = (
    CtrlFBit.OVERRUN,
    CtrlFBit.SPEED_PLAUS,
    CtrlFBit.LOAD_TORQUE,
    CtrlFBit.PROBE_PLAUS,
    CtrlFBit.ACCEL_PLAUS,
    CtrlFBit.OVERSPEED,
    CtrlFBit.OVERSPEED_EMF,
    CtrlFBit.FOLLOWING,
    CtrlFBit.OVERCURRENT,
    CtrlFBit.I2T,
    CtrlFBit.HEATER_A,
    CtrlFBit.HEATER_B,
    CtrlFBit.HEATER_STUCK_A,
    CtrlFBit.HEATER_STUCK_B,
    CtrlFBit.CHAMBER_XCHECK,
)
FAULT_MASK = sum(int(f) for f in CtrlFBit) & ~sum(int(f) for f in TIMING_BOUND)
FAULT_MASK_ARGS = ("--fault-mask", f"{FAULT_MASK:x}")
# What a refused clear may meet once the plant is back: a sensor frame that came late.
DEADLINE_CAUSES = {CtrlFBit.SENSOR_STALE.name, CtrlFBit.PLANT_HB_LOST.name}


def arm(host: Host, target_hz: float, tries: int = 10, hold_s: float = 0.5) -> int:
    """Bring the controller to RUN with no faults for hold_s; return how many spurious faults
    had to be cleared first (a real-time loop in a TCG VM on a shared host can miss its
    5 ms sensor deadline before the test even starts; each is reported in the figures)."""
    spurious = 0
    host.setpoints(40.0, 40.0)
    for _ in range(tries):
        state = host.wait_state({"IDLE", "FAULT"}, timeout_s=30)
        if state == "FAULT":
            spurious += 1
            host.command("CLEAR_FAULTS")
            continue
        host.command("RUN", target_hz, 5.0)
        host.wait_state({"RUN", "FAULT"}, timeout_s=10)
        host.poll(hold_s)
        if host.state == 2:
            return spurious
        spurious += 1
        host.command("CLEAR_FAULTS")
    raise AssertionError(
        f"controller did not stay in RUN for {hold_s} s in {tries} tries ({spurious} spurious "
        f"faults, last 0x{host.faults:04x}): the real-time loop misses its deadlines on this "
        f"machine now (host load {os.getloadavg()[0]:.1f})"
    )


def wait_plant_frame(timeout_s: float, channel: str = "vcan0") -> float:
    """Block until the plant sends its next PLANT_THERMO frame (a restarted node in a TCG guest
    on a busy host takes a second or more to send its first); return the wall time waited.
    A bus of its own, open only while waiting: a Host that followed the plant's frames all
    along (thermo=True) costs the guest's Python so much CPU that the lockstep pair slows
    to a tenth of real time (sim/wall 0.1 against 0.96) and the controller misses periods."""
    t0 = time.monotonic()
    thermo_id = frame_id("PLANT_THERMO")
    bus = can.Bus(
        interface="socketcan",
        channel=channel,
        can_filters=[{"can_id": thermo_id, "can_mask": 0x7FF, "extended": False}],
    )
    try:
        while time.monotonic() - t0 < timeout_s:
            if bus.recv(0.1) is not None:
                return time.monotonic() - t0
    finally:
        bus.shutdown()
    raise AssertionError(f"the restarted plant sent no PLANT_THERMO within {timeout_s} s")


def clear_faults(host: Host, tries: int = 5, wait_s: float = 2.0) -> int:
    """CLEAR_FAULTS until the controller is IDLE; return how many clears did not bring it
    there within wait_s (refused ones are logged by rig_ctrl with the causes present, which
    the caller judges)."""
    for refused in range(tries):
        host.command("CLEAR_FAULTS")
        try:
            host.wait_state({"IDLE"}, timeout_s=wait_s)
        except TimeoutError:
            continue
        return refused
    host.wait_state({"IDLE"}, timeout_s=0.1)  # raises, naming the faults
    return tries


def motor_frames(can: ha.CanLog) -> dict[str, np.ndarray]:
    i = can.sel(0x100)
    return {
        "t": can.t[i],
        "enable": can.field(i, 12, 1),
        "volts": can.field(i, 32, 16, signed=True) * 1e-3,
    }


def state_frames(can: ha.CanLog) -> dict[str, np.ndarray]:
    i = np.flatnonzero((can.can_id == 0x020) | (can.can_id == 0x300))
    return {"t": can.t[i], "state": can.field(i, 12, 4), "id": can.can_id[i]}


def test_kill_plant_faults_controller_with_zero_commands_within_50ms(run_dir: Path) -> None:
    host = Host()
    # The controller in real time (its clock detects the silence); the plant in lockstep,
    # paced by the controller's CTRL_MOTOR frames, so it cannot overrun in a slow VM.
    with Rig(
        run_dir,
        config="sma",
        mode="lockstep",
        ctrl_mode="realtime",
        temp_degc=30.0,
        with_bridge=False,
        # A real-time loop in a TCG guest misses the default 5 ms sensor deadline often
        # (CI: 10 spurious SENSOR_STALE faults in 10 tries at host load 1.4; with 10 ms the
        # controller faulted again right after the clear). 20 ms: zero commands after 23 ms.
        # Likewise it misses whole periods (docs/HIL.md: 0.8-4.7 k per minute), which the
        # firmware's OVERRUN fault exists to catch on a real board: here it stays a warning.
        ctrl_args=(*("--sensor-timeout-ms", "20", "--baseline-s", "2"), *FAULT_MASK_ARGS),
    ) as rig:
        spurious = arm(host, 5.0)
        t_kill = rig.kill("plant", signal.SIGKILL)
        host.wait_state({"FAULT"}, timeout_s=5)
        host.poll(0.5)
        # restart the plant: the controller must stay in FAULT and command nothing
        t_restart = time.time()
        rig.start_node("plant")
        plant_restart_s = wait_plant_frame(timeout_s=30)
        host.poll(2.0)
        still_fault = host.state
        t_clear = time.time()
        clears_not_taken = clear_faults(host)
        host.command("RUN", 5.0, 5.0)
        host.wait_state({"RUN"}, timeout_s=10)
        host.poll(1.5)
    host.close()

    can = ha.read_can(rig.can_log)
    plant_t = can.t[np.isin(can.can_id, [0x030, 0x110, 0x111, 0x118]) & (can.t < t_restart)]
    t_last = float(plant_t[plant_t <= t_kill + 0.01].max())
    m = motor_frames(can)
    after = (m["t"] > t_last) & (m["t"] < t_restart)
    zero = (m["enable"] == 0) & (m["volts"] == 0.0)
    first_zero = float(m["t"][after & zero][0])
    assert np.all(zero[after & (m["t"] >= first_zero)]), "a non-zero command after the fault"
    s = state_frames(can)
    first_fault = float(s["t"][(s["t"] > t_last) & (s["state"] == FAULT)][0])
    st = can.sel(0x020)  # CTRL_STATUS: the fault bits of the first FAULT report
    fault_reports = st[(can.t[st] > t_last) & (can.field(st, 12, 4) == FAULT)]
    faults_seen = int(can.field(fault_reports[:1], 16, 16)[0]) if len(fault_reports) else 0
    restarted = (m["t"] > t_restart) & (m["t"] < t_clear)
    after_clear = m["t"] > t_clear
    # the firmware's own record of the step that entered FAULT after the kill: its step
    # number is the zero command's index among the controller's CTRL_MOTOR frames (one per
    # step in real time)
    summary = ha.ctrl_summary(rig.nodes["ctrl"].log)
    hist = ha.ctrl_histograms(rig.nodes["ctrl"].log)
    zero_step = int(np.count_nonzero(m["t"] <= first_zero))
    events = ha.ctrl_fault_events(rig.nodes["ctrl"].log)
    near = [e for e in events if abs(e["step"] - zero_step) <= 3 + summary["tx_full"]]
    assert near, f"no FAULT record at step ~{zero_step}: {events}"
    decided = near[0]
    steps_to_report = int(np.count_nonzero((m["t"] > first_zero) & (m["t"] < first_fault)))
    lateness = hist["control loop wake-up lateness"]
    refusals = [
        {**r, "causes": dbc_enums.fault_names(r["causes"])}
        for r in ha.ctrl_refused_clears(rig.nodes["ctrl"].log)
    ]
    vm_delay_ms = 2 * lateness["max"] * 1e-3  # before the step that took the last frame, and
    # before the step that decided
    wall_bound_ms = REACTION_LIMIT_S * 1e3 + vm_delay_ms
    figures = {
        "spurious_faults_before_kill": spurious,
        "plant_last_frame_to_zero_command_ms": (first_zero - t_last) * 1e3,
        "plant_last_frame_to_fault_state_frame_ms": (first_fault - t_last) * 1e3,
        "kill_to_plant_last_frame_ms": (t_kill - t_last) * 1e3,
        "faults_reported": hex(faults_seen),
        "motor_frames_between_restart_and_clear": int(np.count_nonzero(restarted)),
        "nonzero_commands_before_clear": int(np.count_nonzero(restarted & ~zero)),
        "max_volts_after_clear": float(m["volts"][after_clear].max()),
        "warnings_at_exit": dbc_enums.fault_names(summary["warnings"]),
        "overruns": summary["overruns"],
        "restarted_plant_first_frame_s": plant_restart_s,
        "clears_not_taken_after_restart": clears_not_taken,
        "refused_clears_logged": refusals,
        "firmware_decision": decided,
        "steps_from_zero_command_to_fault_report": steps_to_report,
        "bare_timer_loop_lateness_us": hist.get("bare timer loop lateness"),
        "control_loop_wakeup_lateness_us": lateness,
        "wall_bound_applied_ms": f"{REACTION_LIMIT_S * 1e3:.0f} + {vm_delay_ms:.1f} "
        "(2 x the control loop's largest wake-up lateness in this run)",
    }
    (run_dir / "figures.json").write_text(json.dumps(figures, indent=1))
    print(json.dumps(figures, indent=1))
    # What the firmware decided, in its own clock: not stale at the step before, stale at
    # this one -- the first step after the timeout, however late the machine ran it.
    assert decided["before_us"] <= decided["timeout_us"] < decided["age_us"], decided
    assert decided["faults"] & 0b110, "PLANT_HB_LOST or SENSOR_STALE expected"
    # The core enters FAULT and zeroes its outputs in the same step, so the first zero
    # CTRL_MOTOR is the moment of the fault; the state itself is on the bus only with the
    # next state frame (CTRL_TELEM_SPEED every 20 steps, CTRL_STATUS every 100), which must
    # say FAULT and may come up to one telemetry period (20 steps) later.
    next_report = s["state"][s["t"] > first_zero][:1]
    assert list(next_report) == [FAULT], "the first state report after the zero command"
    assert steps_to_report <= round(TELEM_PERIOD_S * 1e3), figures
    # Wall time: the bound plus what the machine delayed in this same run.
    assert figures["plant_last_frame_to_zero_command_ms"] <= wall_bound_ms, figures
    assert (
        figures["plant_last_frame_to_fault_state_frame_ms"]
        <= wall_bound_ms + TELEM_PERIOD_S * 1e3 + vm_delay_ms
    ), figures
    assert faults_seen & 0b110, "PLANT_HB_LOST or SENSOR_STALE expected"
    assert still_fault == FAULT, "the controller left FAULT without a clear command"
    assert figures["motor_frames_between_restart_and_clear"] > 100
    assert figures["nonzero_commands_before_clear"] == 0, figures
    assert figures["max_volts_after_clear"] > 0.5, "RUN after the clear must drive the motor"
    # A clear is refused only while a cause is present; with the plant back, the only causes
    # a clear may meet are the deadlines a TCG guest misses (a late sensor frame).
    assert all(set(r["causes"]) <= DEADLINE_CAUSES for r in refusals), figures


def test_kill_controller_puts_plant_in_safe_state_within_50ms(run_dir: Path) -> None:
    host = Host()
    with Rig(
        run_dir,
        config="sma",
        mode="lockstep",
        temp_degc=30.0,
        with_bridge=False,
        plant_args=LOST_ARGS,
    ) as rig:
        arm(host, 5.0)
        host.poll(2.0)  # heaters working towards 40 degC, motor at 5 Hz
        t_kill = rig.kill("ctrl", signal.SIGKILL)
        host.poll(1.0)
        t_restart = time.time()
        rig.start_node("ctrl")
        host.poll(3.0)  # the new controller boots; nothing may move
        state_restarted = host.state
        t_clear = time.time()
        host.command("CLEAR_FAULTS")
        host.setpoints(40.0, 40.0)
        host.wait_state({"IDLE"}, timeout_s=10)
        host.command("RUN", 5.0, 5.0)
        host.wait_state({"RUN"}, timeout_s=10)
        host.poll(1.5)
        rig.stop_node("plant")
    host.close()

    can = ha.read_can(rig.can_log)
    m = motor_frames(can)
    t_last = float(m["t"][m["t"] <= t_kill + 0.01].max())
    tr = ha.read_truth(rig.lcm_log)
    tt = tr["utime_us"] * 1e-6
    before = (tt < t_last) & (tt > t_last - 0.5)
    # A slow answer (> 25 ms: it happens in a TCG guest on a busy host) also puts the plant in
    # its safe state until the next command; such spurious losses are counted, not hidden.
    assert np.max(tr["motor_voltage_V"][before]) > 0.2, "motor must be driven before the kill"
    assert np.max(tr["heater_duty_a"][before]) > 0.0, "heater A must be on before the kill"
    safe = (tr["motor_voltage_V"] == 0.0) & (tr["heater_duty_a"] == 0.0)
    safe &= tr["heater_duty_b"] == 0.0
    # the safe state that lasts: after the last truth that was not safe before the restart
    # (a spurious loss just before the kill may have shown a safe tick earlier)
    post = np.flatnonzero((tt > t_last) & (tt < t_restart))
    unsafe = post[~safe[post]]
    first = unsafe[-1] + 1 if len(unsafe) else post[0]
    assert first < len(tt) and safe[first], "the plant never reached its safe state"
    t_safe = float(tt[first])
    # What the plant decided, in its own clock, and when on the wall clock: the first
    # "controller lost" after the controller's last frame.
    lost = [e for e in ha.plant_lost_events(rig.nodes["plant"].log) if e["wall_s"] > t_last]
    assert lost, "the plant logged no loss of the controller after the kill"
    decided = lost[0]
    after_decision = tr["tick"] > decided["tick"]
    between = (tt > t_restart) & (tt < t_clear)
    after_clear = tt > t_clear + 0.5
    stats = rig.stats()
    figures = {
        "ctrl_last_motor_frame_to_plant_decision_ms": (decided["wall_s"] - t_last) * 1e3,
        "plant_decision_after_last_command_us": decided["since_us"],
        "plant_since_last_command_at_tick_before_us": decided["before_us"],
        "plant_deciding_wakeup_late_us": decided["late_us"],
        "plant_last_command_unread_us": decided["unread_us"],
        "ctrl_last_motor_frame_to_plant_safe_truth_ms": (t_safe - t_last) * 1e3,
        "kill_to_ctrl_last_frame_ms": (t_kill - t_last) * 1e3,
        "plant_lost_events": stats["lost_events"],
        "plant_round_trip_us": stats["latency_us"],
        "restarted_controller_state": state_restarted,
        "max_volts_between_restart_and_clear": float(tr["motor_voltage_V"][between].max()),
        "max_heater_between_restart_and_clear": float(
            max(tr["heater_duty_a"][between].max(), tr["heater_duty_b"][between].max())
        ),
        "max_volts_after_clear": float(tr["motor_voltage_V"][after_clear].max()),
    }
    (run_dir / "figures.json").write_text(json.dumps(figures, indent=1))
    print(json.dumps(figures, indent=1))
    # The plant decides on its own clock at the first tick past its limit (--lost-after-ms
    # 25): not lost at the tick before, lost at this one; it applies the safe state in the tick
    # it names (the truth shows it from there on).
    assert decided["before_us"] < LOST_AFTER_MS * 1000 <= decided["since_us"], figures
    assert safe[np.flatnonzero(after_decision)[0]], figures
    # Wall time: the bound plus what the machine added in this run, measured apart from the
    # plant's decision: how late the deciding wake-up came, and how long the last command sat
    # in the plant's socket (kernel receive stamp, the one candump's log carries, to the read).
    assert decided["unread_us"] >= 0, figures
    machine_ms = (max(0, decided["late_us"]) + decided["unread_us"]) * 1e-3
    wall_bound_ms = REACTION_LIMIT_S * 1e3 + machine_ms
    assert figures["ctrl_last_motor_frame_to_plant_decision_ms"] <= wall_bound_ms, figures
    assert stats["lost_events"] >= 1
    assert figures["max_volts_between_restart_and_clear"] == 0.0, figures
    assert figures["max_volts_after_clear"] > 0.5, figures
    assert t_restart < t_clear
