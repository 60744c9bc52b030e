#!/usr/bin/env python3
"""Speed-up of harmonic-balance continuation over time-domain stepped sweeps (a benchmark).

For each case it times (wall clock and CPU) the continuation 5-15 Hz (best of --repeat runs,
without and with the Hill stability check) and the two stepped sweeps of the C plant that
give the same up/down frequency response, then prints the ratio. Not a test: the figures
depend on the machine and its load; CPU time is the steadier of the two.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

from hb_common import CampaignError, Case, make_modulus_table, run_hb, run_td_sweep, sweep_spec


def child_cpu_s() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim", default="build/hil_plant_sim")
    ap.add_argument("--modulus-tool", default="build/hil_plant_sma_modulus")
    ap.add_argument("--out", default="out/paper/hb_bench")
    ap.add_argument("--cases", default="sma:50,steel:25")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dwell-s", type=float, default=6.0)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        cases = [Case.parse(c) for c in args.cases.split(",") if c]
        table, _ = make_modulus_table(Path(args.modulus_tool), out / "sma_modulus.csv")
    except (CampaignError, ValueError) as exc:
        print(f"hb_bench: error: {exc}", file=sys.stderr)
        return 2
    results = {}
    print(
        f"{'case':18s} {'HB wall':>8s} {'HB cpu':>7s} {'HB+Hill':>8s} {'pts':>4s} "
        f"{'TD wall':>8s} {'TD cpu':>7s} {'TD sim':>7s} {'steps':>5s} "
        f"{'speed-up wall':>13s} {'cpu':>6s}"
    )
    for case in cases:
        hb_wall, hb_cpu = [], []
        for _ in range(max(1, args.repeat)):
            c0, w0 = time.process_time(), time.perf_counter()
            res = run_hb(case, table, hill=False)
            hb_wall.append(time.perf_counter() - w0)
            hb_cpu.append(time.process_time() - c0)
        w0 = time.perf_counter()
        run_hb(case, table, hill=True)
        hb_hill = time.perf_counter() - w0
        cpu0 = child_cpu_s()
        sweeps = []
        try:
            for d in (1, -1):
                sweeps.append(run_td_sweep(Path(args.sim), case, d, spec=sweep_spec(d),
                                           dwell_s=args.dwell_s))  # fmt: skip
        except CampaignError as exc:
            print(f"hb_bench: {case.name}: error: {exc}", file=sys.stderr)
            return 2
        td_cpu = child_cpu_s() - cpu0
        td_wall = sum(s.seconds for s in sweeps)
        sim_s = sum(s.simulated_s for s in sweeps)
        steps = sum(len(s.speed_hz) for s in sweeps)
        r = {
            "hb_wall_s": min(hb_wall),
            "hb_cpu_s": min(hb_cpu),
            "hb_with_hill_wall_s": hb_hill,
            "hb_points": len(res.f_hz),
            "hb_residual_points": res.branch.residual_points,
            "td_wall_s": td_wall,
            "td_cpu_s": td_cpu,
            "td_simulated_s": sim_s,
            "td_real_time_factor": sim_s / td_wall,
            "td_steps": steps,
            "speed_up_wall": td_wall / min(hb_wall),
            "speed_up_cpu": td_cpu / min(hb_cpu),
            "speed_up_wall_incl_hill": td_wall / hb_hill,
        }
        results[case.name] = r
        print(
            f"{case.name:18s} {r['hb_wall_s']:8.3f} {r['hb_cpu_s']:7.3f} {hb_hill:8.3f} "
            f"{r['hb_points']:4d} {td_wall:8.2f} {td_cpu:7.2f} {sim_s:7.0f} {steps:5d} "
            f"{r['speed_up_wall']:12.0f}x {r['speed_up_cpu']:5.0f}x",
            flush=True,
        )
    (out / "bench.json").write_text(json.dumps(results, indent=1))
    print(f"(seconds; TD = two stepped sweeps {sweep_spec(1)} and back, dwell {args.dwell_s:g} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
