"""`rig hil bench` (make bench-hil): real-time loop latency and lockstep throughput.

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

from rig_host.hil import analysis as ha
from rig_host.hil import environment
from rig_host.hil.session import Host, Rig


def inside(out: Path, backend: str, rt_s: float, baseline_s: float, lockstep_s: float) -> int:
    """The measurement itself, in the rig environment."""
    results: dict[str, object] = {"backend": backend}
    host = Host()
    with Rig(
        out / "realtime",
        mode="realtime",
        with_bridge=False,
        ctrl_args=("--baseline-s", str(baseline_s)),
        plant_args=("--duration-s", str(rt_s), "--truth-every", "10"),
    ) as rig:
        host.wait_state({"IDLE", "FAULT"}, timeout_s=120)
        host.command("CLEAR_FAULTS")
        host.command("RUN", 10.0, 2.0)
        rig.wait("plant", rt_s * 30 + 60)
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
        plant_args=("--duration-s", str(lockstep_s)),
    ) as rig:
        host.setpoints(30.0, 30.0)
        host.wait_state({"IDLE"}, timeout_s=120)
        host.command("RUN", 10.0, 1.0)
        rig.wait("plant", lockstep_s * 30 + 60)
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
    """On every backend there is: the VM always, host vcan when this kernel has it."""
    rt_s, baseline_s, lockstep_s = args.rt_s, args.baseline_s, args.lockstep_s
    root = environment.project_root()
    backends = ["vm"]
    if environment.choose_backend("auto") == "host":
        backends.insert(0, "host")
    rc = 0
    for backend in backends:
        run_dir = environment.new_run_dir(time.strftime(f"bench-hil-{backend}-%Y%m%d-%H%M%S"))
        rel = run_dir.relative_to(root)
        cmd = [
            str(root / ".venv" / "bin" / "python"),
            "-m",
            "rig_host.hil.bench",
            *("--backend", backend, "--out", str(run_dir)),
            *("--rt-s", str(rt_s), "--baseline-s", str(baseline_s)),
            *("--lockstep-s", str(lockstep_s)),
        ]
        try:
            res = environment.run(cmd, run_dir=run_dir, backend=backend, timeout_s=3600)
        except environment.HarnessError as exc:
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
        print(f"real time ({rt_s:g} s), wake-up lateness [us]:")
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
    """Inside the rig environment (what `outside` starts there)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", required=True)
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--rt-s", type=float, required=True)
    parser.add_argument("--baseline-s", type=float, required=True)
    parser.add_argument("--lockstep-s", type=float, required=True)
    a = parser.parse_args()
    return inside(a.out, a.backend, a.rt_s, a.baseline_s, a.lockstep_s)


if __name__ == "__main__":
    sys.exit(main())
