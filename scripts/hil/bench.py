#!/usr/bin/env python3
"""make bench-hil: real-time loop latency and lockstep throughput of the HIL rig.

Runs on every backend available: always the VM (qemu TCG, Debian kernel), and host vcan
when this kernel has it. On each:

  1. real time, --rt-s seconds: plant node and controller both in real-time mode, the
     controller first measuring the bare 1 kHz timer loop (--baseline-s) as the reference;
     prints wake-up lateness p50/p99/max [us] and overruns of both loops;
  2. lockstep, --lockstep-s simulated seconds of a 0 -> 10 Hz ramp: simulated seconds per
     wall second, and the plant's sensor-frame -> actuator-frame round trip.

A figure, not a test: nothing here passes or fails on the numbers.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tests" / "hil"))


def inside(args: argparse.Namespace) -> int:
    """The measurement itself, in the rig environment."""
    import hil_analysis as ha
    from rigsession import Host, Rig

    out = Path(args.out)
    results: dict[str, object] = {"backend": args.backend}
    host = Host()
    with Rig(
        out / "realtime",
        mode="realtime",
        with_bridge=False,
        ctrl_args=("--baseline-s", str(args.baseline_s)),
        plant_args=("--duration-s", str(args.rt_s), "--truth-every", "10"),
    ) as rig:
        host.wait_state({"IDLE", "FAULT"}, timeout_s=120)
        host.command("CLEAR_FAULTS")
        host.command("RUN", 10.0, 2.0)
        rig.wait("plant", args.rt_s * 30 + 60)
    st = rig.stats()
    hist = ha.ctrl_histograms(rig.nodes["ctrl"].log)
    summ = ha.ctrl_summary(rig.nodes["ctrl"].log)
    results["realtime"] = {
        "plant_wakeup_lateness_us": st["latency_us"],
        "plant_overruns": st["overruns"],
        "plant_periods": st["ticks"],
        "plant_sim_per_wall": st["sim_per_wall"],
        "ctrl_bare_timer_lateness_us": hist.get("bare timer loop lateness"),
        "ctrl_wakeup_lateness_us": hist.get("control loop wake-up lateness"),
        "ctrl_step_us": hist.get("step execution time"),
        "ctrl_overruns": summ["overruns"],
    }
    with Rig(
        out / "lockstep",
        mode="lockstep",
        with_bridge=False,
        plant_args=("--duration-s", str(args.lockstep_s)),
    ) as rig:
        host.setpoints(30.0, 30.0)
        host.wait_state({"IDLE"}, timeout_s=120)
        host.command("RUN", 10.0, 1.0)
        rig.wait("plant", args.lockstep_s * 30 + 60)
    st = rig.stats()
    results["lockstep"] = {
        "sim_s": st["sim_s"],
        "wall_s": st["wall_s"],
        "sim_s_per_wall_s": st["sim_per_wall"],
        "round_trip_us": st["latency_us"],
        "misses": st["misses"],
    }
    host.close()
    (out / "bench.json").write_text(json.dumps(results, indent=1))
    return 0


def fmt_hist(h: object) -> str:
    if not isinstance(h, dict):
        return "n/a"
    mx = f"{h['max']}{'+' if h.get('max_is_lower_bound') else ''}"
    return f"p50 {h['p50']:>6} p99 {h['p99']:>6} max {mx:>7}"


def outside(args: argparse.Namespace) -> int:
    import harness

    backends = ["vm"]
    if harness.choose_backend("auto") == "host":
        backends.insert(0, "host")
    rc = 0
    for backend in backends:
        run_dir = harness.new_run_dir(time.strftime(f"bench-hil-{backend}-%Y%m%d-%H%M%S"))
        rel = run_dir.relative_to(ROOT)
        cmd = [
            str(ROOT / ".venv" / "bin" / "python"),
            str(HERE / "bench.py"),
            "--inside",
            "--backend",
            backend,
            "--out",
            str(rel),
            "--rt-s",
            str(args.rt_s),
            "--baseline-s",
            str(args.baseline_s),
            "--lockstep-s",
            str(args.lockstep_s),
        ]
        try:
            res = harness.run(cmd, run_dir=run_dir, backend=backend, timeout_s=3600)
        except harness.HarnessError as exc:
            print(f"bench-hil: {backend}: {exc}", file=sys.stderr)
            rc = 1
            continue
        if res.returncode != 0 or not (run_dir / "bench.json").exists():
            print(f"bench-hil: {backend}: failed (exit {res.returncode}), see {res.console_log}")
            rc = 1
            continue
        b = json.loads((run_dir / "bench.json").read_text())
        rt, ls = b["realtime"], b["lockstep"]
        where = "inside the VM (qemu TCG, Debian kernel)" if backend == "vm" else "on host vcan"
        boot = f", VM boot {res.boot_s:.1f} s" if res.boot_s else ""
        print(f"\n== HIL bench, measured {where}{boot}; files in {rel}/")
        print(f"real time ({args.rt_s:g} s), wake-up lateness [us]:")
        print(f"  bare 1 kHz timer loop    {fmt_hist(rt['ctrl_bare_timer_lateness_us'])}")
        print(
            f"  controller loop          {fmt_hist(rt['ctrl_wakeup_lateness_us'])}"
            f"   overruns {rt['ctrl_overruns']}"
        )
        print(
            f"  plant loop               {fmt_hist(rt['plant_wakeup_lateness_us'])}"
            f"   overruns {rt['plant_overruns']} of {rt['plant_periods']} periods"
        )
        print(f"  controller step time     {fmt_hist(rt['ctrl_step_us'])}")
        print(
            f"lockstep ({ls['sim_s']:g} simulated s): {ls['sim_s_per_wall_s']:.3f} simulated s "
            f"per wall s; plant sensor->command round trip {fmt_hist(ls['round_trip_us'])}"
        )
    if "host" not in backends:
        print("\n(host vcan not measured: this kernel has no vcan)")
    return rc


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--backend", default="vm", help=argparse.SUPPRESS)
    parser.add_argument("--out", default="out/bench-hil", help=argparse.SUPPRESS)
    parser.add_argument("--rt-s", type=float, default=20.0, help="real-time run [s]")
    parser.add_argument("--baseline-s", type=float, default=5.0, help="bare timer loop [s]")
    parser.add_argument("--lockstep-s", type=float, default=20.0, help="simulated lockstep [s]")
    args = parser.parse_args()
    return inside(args) if args.inside else outside(args)


if __name__ == "__main__":
    sys.exit(main())
