"""`make bench-identify`: the speed-up of 2 Dask workers over 1 on one identification batch.

The batch is what one `rig identify` evaluation sends: the prediction tasks of the paper
rig's cases (steel 25 degC, SMA 30 and 70 degC: harmonic-balance peaks and a time-domain
release each) at the builtin parameters and at forward-difference neighbours.  Each engine
(embedded LocalCluster, 1 then 2 single-threaded workers) is started and warmed up before
the clock starts; the batch runs `--repeat` times and the best wall time counts.  Prints
wall times, tasks per second, the speed-up and the load average (the machine is shared:
the figures hold for the load shown).

    python -m rig_host.identify.bench [--tasks N] [--repeat R] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from rig_host.identify.model import REPO_ROOT, FitSpace, IdentifyError, base_params, config_text
from rig_host.identify.predict import CaseRequest, Tools
from rig_host.tasks import Engine

CASES = (("steel", 25.0), ("sma", 30.0), ("sma", 70.0))
NEIGHBOURS = ("u_imb_kg_m2", "cm_1_s", "sma_F0_lo_N", "sma_kh_hi_N_m")


def batch(n_tasks: int, tools: Tools) -> list[CaseRequest]:
    base = {c: base_params(c, Path(tools.sim)) for c in ("steel", "sma")}
    space = FitSpace(list(NEIGHBOURS), base)
    x0 = space.start()
    vectors = [x0]
    for j in range(len(NEIGHBOURS)):
        x = x0.copy()
        x[j] += 0.01 * (space.upper[j] - space.lower[j])
        vectors.append(x)
    reqs = []
    for x in vectors:
        vals = space.values(x)
        for config, temp in CASES:
            f = space.fields(config, vals)
            reqs.append(CaseRequest(config, temp, {**base[config], **f},
                                    config_text(config, f, []), tools, True, True))  # fmt: skip
    return reqs[:n_tasks]


def timed(workers: int, reqs: list[CaseRequest], repeat: int) -> float:
    from rig_host.identify.fit import robust_predict

    with Engine(workers=workers, progress=False) as eng:
        eng.map(abs, [-1.0] * workers)  # workers up and connected
        best = float("inf")
        for _ in range(repeat):
            t0 = time.perf_counter()
            preds = eng.map(robust_predict, reqs)
            best = min(best, time.perf_counter() - t0)
        bad = [p.note for p in preds if p.note]
        if bad:
            raise IdentifyError(f"bench: a prediction failed: {bad[0]}")
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rig_host.identify.bench", description=__doc__)
    ap.add_argument("--tasks", type=int, default=12, help="tasks in the batch (1..15)")
    ap.add_argument("--repeat", type=int, default=1, help="batches per engine (best counts)")
    ap.add_argument("--out", help="also write the figures as JSON here")
    args = ap.parse_args(argv)
    if not 1 <= args.tasks <= 15 or not 1 <= args.repeat <= 10:
        print("bench: error: need 1 <= --tasks <= 15 and 1 <= --repeat <= 10", file=sys.stderr)
        return 2
    tools = Tools(str(REPO_ROOT / "build" / "hil_plant_sim"),
                  str(REPO_ROOT / "build" / "hil_plant_sma_modulus"))  # fmt: skip
    try:
        reqs = batch(args.tasks, tools)
        load0 = os.getloadavg()[0]
        t1 = timed(1, reqs, args.repeat)
        t2 = timed(2, reqs, args.repeat)
        load1 = os.getloadavg()[0]
    except IdentifyError as exc:
        print(f"bench: error: {exc}", file=sys.stderr)
        return 3
    doc = {
        "tasks": len(reqs), "repeat": args.repeat, "wall_1_worker_s": t1, "wall_2_workers_s": t2,
        "tasks_per_s_1": len(reqs) / t1, "tasks_per_s_2": len(reqs) / t2, "speed_up": t1 / t2,
        "cpus": os.cpu_count(), "load_average_1min": [load0, load1],
    }  # fmt: skip
    print(
        f"bench-identify: {len(reqs)} prediction tasks (HB peaks + time-domain release): "
        f"1 worker {t1:.1f} s ({len(reqs) / t1:.2f} tasks/s), 2 workers {t2:.1f} s "
        f"({len(reqs) / t2:.2f} tasks/s): speed-up {t1 / t2:.2f}x on {os.cpu_count()} CPUs "
        f"(load average {load0:.1f} -> {load1:.1f})"
    )
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
