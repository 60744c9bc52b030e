"""HIL tests 1, 2 and 4: plant node + controller firmware over real SocketCAN, lockstep.

Every run keeps can.log (candump format) and run.lcmlog in its out folder. Figures are taken
from the ground truth the plant publishes on LCM (PLANT_TRUTH) and from the controller's own
frames in the CAN log; the requirements are those of the firmware issue (speed tracking,
chamber band) and of the paper for the ramp-up (Enemark & Santos, JSV 369 (2016) 29-49:
four resonance peaks, modes 1 and 4 in alpha, 2 and 3 in beta).
"""

from __future__ import annotations

import json
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hil_drivers import out_dir_for, start_running
from rig_host import checkcan
from rig_host.hil import analysis as ha
from rig_host.hil.session import Host, Rig
from rig_host.identify.logs import targets_from_manifest

RAMP_HZ_S = 0.8  # 0 -> 20 Hz in 25 s
# what `rig check-can` calls each kind of bad traffic the third node injects
CHECK_CAN_KIND = {
    "wrong_dlc": checkcan.DLC,
    "bad_crc": checkcan.CRC,
    "unknown_id": checkcan.UNKNOWN_ID,
    "repeated": checkcan.REPEAT,
}


def telemetry(can: ha.CanLog) -> dict[str, np.ndarray]:
    i = can.sel(0x300)
    return {
        "t": can.t[i],
        "tick": ha.closing_ticks(can, i),
        "state": can.field(i, 12, 4),
        "est_hz": can.field(i, 16, 16, signed=True) * 1e-3,
        "ref_hz": can.field(i, 32, 16, signed=True) * 1e-3,
    }


def test_lockstep_ramp_up_tracks_speed_and_shows_four_resonance_peaks(
    run_dir: Path, chamber_step: ChamberStep | None
) -> None:
    """SMA springs at 30 degC, 0 -> 20 Hz in 25 s commanded over the bus. The ramp-tracking
    lag (reference minus true speed) stays <= 0.05 Hz after the first second of the ramp, and
    the per-revolution envelope shows four peaks: alpha near modes 1 and 4, beta near modes 2
    and 3 (paper Table 3, SMA 30 degC: 6.1, 7.0, 12.8, 13.3 Hz; a ramp shifts them up a bit)."""
    host = Host()
    with Rig(
        run_dir, config="sma", mode="lockstep", temp_degc=30.0, duration_s=29.0, with_bridge=False
    ) as rig:
        start_running(host, 30.0, 20.0, RAMP_HZ_S)
        assert rig.wait("plant", 600) == 0
    host.close()
    assert not rig.failed_nodes(), rig.failed_nodes()

    tr = ha.read_truth(rig.lcm_log)
    assert np.array_equal(tr["tick"], np.arange(29001)), "PLANT_TRUTH lost or duplicated"
    can = ha.read_can(rig.can_log)
    tel = telemetry(can)
    speed_true = ha.truth_at_ticks(tr, "omega_rad_s", tel["tick"]) / (2 * np.pi)
    ramp = (tel["ref_hz"] > RAMP_HZ_S * 1.0) & (tel["ref_hz"] < 20.0 - 1e-6)
    assert np.count_nonzero(ramp) > 20 * 25 * 0.8, "ramp segment missing from telemetry"
    lag = tel["ref_hz"][ramp] - speed_true[ramp]
    end = (tel["ref_hz"] >= 20.0 - 1e-6) & (tel["tick"] > tel["tick"][ramp][-1] + 1000)
    figures = {
        "ramp_lag_max_hz": float(np.max(np.abs(lag))),
        "ramp_lag_rms_hz": float(np.sqrt(np.mean(lag**2))),
        "est_err_rms_hz": float(np.sqrt(np.mean((tel["est_hz"][ramp] - speed_true[ramp]) ** 2))),
        "final_speed_hz": float(speed_true[end][-1]) if np.any(end) else float("nan"),
    }
    env = ha.envelope(tr[tr["omega_rad_s"] > 2 * np.pi * 2.0])
    bands = {
        "mode1_alpha": ("alpha_deg", 5.3, 7.6),
        "mode2_beta": ("beta_deg", 6.2, 8.6),
        "mode3_beta": ("beta_deg", 11.8, 14.6),
        "mode4_alpha": ("alpha_deg", 11.8, 14.6),
    }
    trough = (env["hz"] > 9.5) & (env["hz"] < 11.0)
    for name, (col, lo, hi) in bands.items():
        f, a = ha.band_peak(env["hz"], env[col], lo, hi)
        figures[f"{name}_hz"] = f
        figures[f"{name}_deg"] = a
        figures[f"{name}_over_trough"] = a / float(np.min(env[col][trough]))
    (run_dir / "figures.json").write_text(json.dumps(figures, indent=1))
    print(json.dumps(figures, indent=1))

    assert figures["ramp_lag_max_hz"] <= 0.05, figures
    assert abs(figures["final_speed_hz"] - 20.0) <= 0.05, figures
    for name in bands:
        # a resonance: a clear local maximum well above the response between the pairs
        assert figures[f"{name}_over_trough"] > 1.5, (name, figures)
    # four distinct peaks: the pairs are separated and the modes within a pair differ
    assert figures["mode4_alpha_hz"] - figures["mode1_alpha_hz"] > 4.0
    assert figures["mode3_beta_hz"] - figures["mode2_beta_hz"] > 4.0
    assert figures["mode2_beta_hz"] > figures["mode1_alpha_hz"]
    # The run's own logs as measurements (rig identify --logs, docs/TWIN.md): the candump log
    # captured on vcan (probes and encoder in PLANT_ENC_PROBE frames, timed by their Tick) gives
    # the ramp peaks that the plant's truth in the LCM log gives. Modes 1, 3 and 4 dominate
    # their windows; mode 2's beta window (below 10 Hz) also holds mode 3's rising flank, so
    # its largest maximum is reported, not judged.
    ramp = f'kind = "ramp"\nconfig = "sma"\ntemp_degc = 30\nramp_hz = "0:20:{20 / RAMP_HZ_S:g}"\n'
    manifest = run_dir / "identify_runs.toml"
    manifest.write_text(
        f'[[run]]\nlog = "{rig.can_log.name}"\nformat = "candump"\n{ramp}\n'
        f'[[run]]\nlog = "{rig.lcm_log.name}"\nformat = "lcm"\n{ramp}'
    )
    got = targets_from_manifest(manifest)
    from_can = {t.mode: (t.amp_deg, t.f_hz) for t in got if "candump" in t.source}
    from_lcm = {t.mode: (t.amp_deg, t.f_hz) for t in got if "lcm" in t.source}
    peaks = {"candump": from_can, "lcm": from_lcm}
    (run_dir / "identify_peaks.json").write_text(json.dumps(peaks, indent=1))
    print(json.dumps(peaks, indent=1))
    for m in (1, 3, 4):
        assert m in from_can and m in from_lcm, (m, peaks)
        assert from_can[m][0] == pytest.approx(from_lcm[m][0], rel=0.02), (m, peaks)
        assert from_can[m][1] == pytest.approx(from_lcm[m][1], abs=0.05), (m, peaks)


def test_bad_traffic_from_a_third_node_is_rejected_and_counted(
    run_dir: Path, chamber_step: ChamberStep | None
) -> None:
    """While the rig regulates 10 Hz and 30 degC, a third node sends wrong-DLC, bad-CRC,
    unknown-ID and replayed frames, then floods the bus for 10 s as fast as it takes frames.
    The controller accepts none (its target stays), keeps regulating, and its counters equal
    the numbers injected (kernel drops, reported by SO_RXQ_OVFL, must be 0). CAN_ERRORS is
    configured as a warning (--fault-mask 0x1fffbff) so the flood is survived, and it must be
    raised as one."""
    host = Host()
    evil = Host(heartbeat=False)  # a third node, not a host: its own alive counters
    injected = {"wrong_dlc": 0, "bad_crc": 0, "unknown_id": 0, "repeated": 0}
    with Rig(
        run_dir,
        config="sma",
        mode="lockstep",
        temp_degc=30.0,
        duration_s=0,
        ctrl_args=("--fault-mask", "1fffbff"),
        plant_args=("--truth-every", "10"),
        with_bridge=False,
    ) as rig:
        start_running(host, 30.0, 10.0, 2.0)
        host.wait_speed(10.0, 0.02, timeout_s=600)
        host.poll(2.0)
        # A replay needs a frame the controller accepted: one more good command first.
        host.command("SET_SPEED", 10.0, 2.0)
        host.poll(0.5)
        for k in range(50):
            # wrong DLC on a real ID, bad CRC on a command that would stop the rotor,
            # unknown IDs inside the controller's filter windows, exact replays.
            can_id, data = evil.encode("HOST_CMD", Request=3, TargetSpeed=0.0, RampRate=5.0)
            host.send_raw(can_id, data[:5], dlc=5)
            injected["wrong_dlc"] += 1
            host.send_raw(can_id, bytes([data[0] ^ 0x01]) + data[1:])
            injected["bad_crc"] += 1
            for unknown in (0x112, 0x20E):
                host.send_raw(unknown, data)
                injected["unknown_id"] += 1
            if k % 5 == 0:
                # the last accepted HOST_CMD again (same alive counter): a replay
                host.send_raw(0x200, host.last_sent[0x200])
                injected["repeated"] += 1
        # The flood: cangen as fast as the bus takes it, for 10 s, an ID the filter passes.
        flood = subprocess.run(
            [
                "timeout",
                "-s",
                "INT",
                "10",
                "cangen",
                rig.channel,
                "-g",
                "0",
                "-I",
                "20F",
                "-L",
                "8",
                "-D",
                "0123456789ABCDEF",
                "-p",
                "10",
            ],
            capture_output=True,
            text=True,
        )
        assert flood.returncode in (0, 124, 130), flood.stderr
        host.poll(2.0)
        state_after, faults_after = host.state, host.faults
        rig.stop_node("plant")
    host.close()
    evil.close()
    assert "DROPCOUNT" not in (rig.out / "candump.out").read_text(), "candump lost frames"
    can = ha.read_can(rig.can_log)
    n_flood = int(np.count_nonzero(can.can_id == 0x20F))
    injected["unknown_id"] += n_flood
    summary = ha.ctrl_summary(rig.nodes["ctrl"].log)
    stats = rig.stats()
    tr = ha.read_truth(rig.lcm_log)
    flood_i = can.sel(0x20F)
    flood_t = can.t[flood_i]
    flood_ticks = ha.closing_ticks(can, flood_i[[0, -1]])
    in_flood = (tr["tick"] >= flood_ticks[0]) & (tr["tick"] <= flood_ticks[1])
    speed = tr["omega_rad_s"][in_flood] / (2 * np.pi)
    figures = {
        "injected": injected,
        "flood_frames": n_flood,
        "flood_rate_frames_s": n_flood / max(1e-9, float(flood_t[-1] - flood_t[0])),
        "ctrl": summary,
        "flood_sim_s": float(flood_ticks[1] - flood_ticks[0]) * 1e-3,
        "faults_after_flood": faults_after,
        "speed_during_flood_min_hz": float(speed.min()),
        "speed_during_flood_max_hz": float(speed.max()),
        "plant_sim_s": stats["sim_s"],
    }
    (run_dir / "figures.json").write_text(json.dumps(figures, indent=1))
    print(json.dumps(figures, indent=1))
    assert summary["rxq_drops"] == 0, "kernel dropped frames: counters cannot match"
    for key, n in injected.items():
        assert summary[key] == n, (key, summary[key], n, figures)
    # (the exit summary is taken after the plant stopped, when faults are expected)
    assert faults_after == 0, f"controller faulted: 0x{faults_after:04x}"
    assert summary["warnings"] & (1 << 10), "the flood must raise the CAN_ERRORS warning"
    assert state_after == 2, f"controller left RUN: {state_after}"
    assert abs(float(speed.min()) - 10.0) < 0.1 and abs(float(speed.max()) - 10.0) < 0.1
    # the offline bus check (rig check-can) finds every injected frame in the CAN log, by kind
    found = checkcan.check(rig.can_log).totals()
    (run_dir / "check_can.json").write_text(json.dumps(found, indent=1))
    for key, kind in CHECK_CAN_KIND.items():
        assert found[kind] == injected[key], (kind, found, injected)


CHAMBER_TEST = "test_chamber_step_30_to_70_enters_and_holds_the_band"
SETTLE_S, HOLD_S = 90.0, 120.0


class ChamberStep(threading.Thread):
    """The chamber step runs on the second bus (vcan1) beside the other tests of this module:
    lockstep runs are bound by one plant-controller ping-pong, so two rigs share the VM's
    two CPUs. It stops once both thermocouples have been in the band for the hold time."""

    def __init__(self, run_dir: Path) -> None:
        super().__init__(daemon=True)
        self.run_dir = run_dir
        self.rig: Rig | None = None
        self.error: BaseException | None = None
        self.stopped_early = False

    def run(self) -> None:
        try:
            self._run()
        except BaseException as exc:  # reported by the test
            self.error = exc

    def _run(self) -> None:
        host = Host("vcan1", thermo=True)
        cap_s = 4.0 + SETTLE_S + HOLD_S + 10.0
        self.rig = rig = Rig(
            self.run_dir,
            channel="vcan1",
            config="sma",
            mode="lockstep",
            temp_degc=30.0,
            duration_s=cap_s,
            with_bridge=False,
            plant_args=("--truth-every", "10"),
        )
        with rig:
            host.setpoints(30.0, 30.0)
            host.wait_state({"IDLE"}, timeout_s=300)
            host.poll(1.0)
            host.setpoints(70.0, 70.0)
            t_step = host.sim_s
            entered = None
            while rig.running("plant"):
                host.poll(0.2)
                if all(abs(t - 70.0) <= 0.3 for t in host.tc_degc):
                    entered = host.sim_s if entered is None else entered
                else:
                    entered = None
                if entered is not None and host.sim_s >= entered + HOLD_S + 5.0:
                    self.stopped_early = True
                    break
                if entered is None and host.sim_s > t_step + SETTLE_S + 5.0:
                    break  # never settled: the analysis reports it
            rig.stop_node("plant")
        host.close()


@pytest.fixture(scope="module")
def chamber_step(request: pytest.FixtureRequest) -> Iterator[ChamberStep | None]:
    """Started by the first test of this module when the chamber test is selected."""
    if not any(item.name == CHAMBER_TEST for item in request.session.items):
        yield None
        return
    th = ChamberStep(out_dir_for(CHAMBER_TEST))
    th.start()
    yield th
    th.join(3600)


def test_chamber_step_30_to_70_enters_and_holds_the_band(chamber_step: ChamberStep) -> None:
    """Both chambers at 30 degC, then a set-point step to 70 degC over the bus: overshoot
    <= 1.0 degC, the +/-0.3 degC band entered within 90 s and held for 120 s (firmware issue),
    measured on the true chamber air temperature the plant publishes."""
    chamber_step.join(3600)
    if chamber_step.error is not None:
        raise chamber_step.error
    rig = chamber_step.rig
    assert rig is not None and not rig.failed_nodes(), rig and rig.failed_nodes()
    run_dir = chamber_step.run_dir

    tr = ha.read_truth(rig.lcm_log)
    assert np.array_equal(tr["tick"], np.arange(0, tr["tick"][-1] + 1, 10)), "PLANT_TRUTH lost"
    can = ha.read_can(rig.can_log)
    i = can.sel(0x201)  # HOST_SETPOINT: the step is when the host sent 70 degC
    tref_a = can.field(i, 16, 16) * 0.01
    step_tick = ha.closing_ticks(can, i[np.flatnonzero(tref_a >= 69.99)[:1]])[0]
    t_sim = tr["t_s"]
    t_step = (float(step_tick) + 1.0) * 1e-3
    figures: dict[str, float] = {"t_step_s": t_step, "sim_end_s": float(t_sim[-1])}
    for ch in ("a", "b"):
        temp = tr[f"chamber_{ch}_air_degc"]
        after = t_sim >= t_step
        err = temp - 70.0
        # Entered for good: after the LAST sample outside the band, so the band is held from
        # t_enter to the end of the run; held_s then says how long that is.
        outside = np.flatnonzero(after & (np.abs(err) > 0.3))
        t_enter = float(t_sim[outside[-1] + 1]) - t_step if len(outside) else 0.0
        inside = np.flatnonzero(after & (np.abs(err) <= 0.3))
        t_first = float(t_sim[inside[0]]) - t_step if len(inside) else float("nan")
        figures[f"{ch}_first_in_band_s"] = t_first
        window = after & (t_sim >= t_step + t_enter) & (t_sim <= t_step + t_enter + HOLD_S)
        figures[f"{ch}_overshoot_degc"] = float(np.max(err[after]))
        figures[f"{ch}_enter_band_s"] = t_enter
        figures[f"{ch}_held_s"] = float(t_sim[window][-1] - t_sim[window][0]) if any(window) else 0
        figures[f"{ch}_max_err_in_window_degc"] = float(np.max(np.abs(err[window])))
    (run_dir / "figures.json").write_text(json.dumps(figures, indent=1))
    print(json.dumps(figures, indent=1))
    for ch in ("a", "b"):
        assert figures[f"{ch}_overshoot_degc"] <= 1.0, figures
        assert figures[f"{ch}_enter_band_s"] <= SETTLE_S, figures
        assert figures[f"{ch}_held_s"] >= HOLD_S - 0.1, figures
        # no excursion out of the band once entered (a re-exit would move t_enter later)
        assert figures[f"{ch}_enter_band_s"] - figures[f"{ch}_first_in_band_s"] < 1.0, figures
