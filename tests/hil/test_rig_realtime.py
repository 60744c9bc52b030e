"""HIL test 5: both nodes in real time for 60 s of wall time; jitter and overruns reported.

Real-time figures depend on the machine (a TCG VM on a shared host overruns; see
docs/HIL.md), so this test asserts that the figures are measured and consistent, not that
they meet a goal: the plant's wake-up lateness histogram and overruns, the controller's
wake-up lateness and step time, the bare 1 kHz timer loop measured by the controller in the
same run (the reference), and the controller's CTRL_TELEM_TIMING frames on the bus.

Every count is judged against what the same run did, never against an idle host: the
firmware sends CTRL_TELEM_TIMING once per 100 of its own steps (so the frame count follows
its step count), and its steps plus the periods it counted as overruns must fill the wall
time of its loop (seen on the bus: one CTRL_MOTOR per step). A busy host makes fewer steps
and more overruns; it cannot make the two disagree.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from rig_host.hil import analysis as ha
from rig_host.hil.session import Host, Rig

RUN_S = 60.0
BASELINE_S = 5.0


def test_realtime_60s_reports_jitter_and_overruns(run_dir: Path) -> None:
    host = Host()
    with Rig(
        run_dir,
        config="sma",
        mode="realtime",
        temp_degc=30.0,
        with_bridge=False,
        ctrl_args=("--baseline-s", str(BASELINE_S)),
    ) as rig:
        host.setpoints(30.0, 30.0)
        host.wait_state({"IDLE", "FAULT"}, timeout_s=60)
        host.command("CLEAR_FAULTS")
        host.command("RUN", 10.0, 2.0)
        # 60 s of wall time: an overrunning loop skips periods, so simulated time lags
        host.poll(RUN_S)
        rig.stop_node("plant")
    host.close()

    stats = rig.stats()
    hist = ha.ctrl_histograms(rig.nodes["ctrl"].log)
    summary = ha.ctrl_summary(rig.nodes["ctrl"].log)
    can = ha.read_can(rig.can_log)
    i = can.sel(0x303)
    telem_overruns = can.field(i, 16, 16)
    telem_jitter_max = can.field(i, 32, 16)
    lat = stats["latency_us"]
    report = {
        "backend": os.environ.get("HIL_INSIDE", "unknown"),
        "plant": {
            "loop_wakeup_lateness_us": lat,
            "overruns": stats["overruns"],
            "periods_skipped": stats["overruns_skipped"],
            "sim_s": stats["sim_s"],
            "wall_s": stats["wall_s"],
            "sim_per_wall": stats["sim_per_wall"],
            "misses": stats["misses"],
        },
        "ctrl": {
            "bare_timer_loop_lateness_us": hist.get("bare timer loop lateness"),
            "loop_wakeup_lateness_us": hist.get("control loop wake-up lateness"),
            "step_execution_us": hist.get("step execution time"),
            "overruns": summary["overruns"],
            "faults": hex(summary["faults"]),
            "telemetry_overruns_last": int(telem_overruns[-1]) if len(i) else None,
            "telemetry_jitter_max_us_max": int(telem_jitter_max.max()) if len(i) else None,
        },
    }
    (run_dir / "realtime_report.json").write_text(json.dumps(report, indent=1))
    print(json.dumps(report, indent=1))

    assert stats["mode"] == "realtime" and stats["wall_s"] >= RUN_S
    periods = stats["ticks"] + stats["overruns_skipped"]
    assert abs(periods - stats["wall_s"] * 1000) <= 0.02 * stats["wall_s"] * 1000 + 50, stats
    assert lat["n"] == stats["ticks"], "one lateness sample per plant period"
    assert 0 <= lat["p50"] <= lat["p99"] <= lat["max"]
    for name in ("bare timer loop lateness", "control loop wake-up lateness"):
        h = hist[name]
        assert h["n"] > 0 and 0 <= h["p50"] <= h["p99"] <= h["max"], (name, h)
    assert hist["bare timer loop lateness"]["n"] == int(BASELINE_S * 1000)
    # The firmware's own step count decides how many CTRL_TELEM_TIMING frames there are.
    motor = can.sel(0x100)
    steps_on_bus = len(motor)
    span_s = float(can.t[motor[-1]] - can.t[motor[0]])
    want_timing = summary["steps"] // 100
    periods = steps_on_bus + summary["overruns"]
    # A wake-up d >= 1 ms late counts floor(d / 1 ms) overruns and re-anchors the clock, so
    # each such event also loses less than one period: at most one per counted overrun.
    lo = span_s * 1000 - summary["overruns"] - 50
    hi = span_s * 1000 + 50
    verdict = {
        "timing_frames": len(i),
        "timing_frames_bound": f"{want_timing} +/- 1 (one per 100 of the firmware's "
        f"{summary['steps']} steps; an idle host would give {int(10 * (RUN_S - 5))}+)",
        "loop_periods": periods,
        "loop_periods_bound": f"{lo:.0f}..{hi:.0f} (the loop's {span_s:.1f} s of wall time on "
        "the bus, less up to one period per counted overrun, +/- 50)",
    }
    print(json.dumps(verdict, indent=1))
    assert abs(len(i) - want_timing) <= 1, verdict
    # one CTRL_MOTOR per step (less those the full tx queue refused), + <= 3 at the stop
    assert summary["steps"] - summary["tx_full"] <= steps_on_bus <= summary["steps"] + 3, summary
    assert lo <= periods <= hi, verdict
    assert np.all(np.diff(telem_overruns) >= 0), "overrun counter only grows"
    assert int(telem_overruns[-1]) <= summary["overruns"]
