#!/usr/bin/env python3
"""Run the libFuzzer targets of tests/fuzz/ and report executions and coverage per target.

Each target starts from its committed corpus tests/fuzz/corpus/<target>/ (read only) and keeps
the inputs it finds in <build>/fuzz/corpus/<target>/; a crash is written to
<build>/fuzz/artifacts/<target>/ (turn it into a corpus file once fixed). With --seconds 0 each
target only runs its committed corpus once (what a regression run needs at least).

Output: one line per target "fuzz_<t>: N execs in S s, cov C, ft F, corpus K: ok|FAILED",
the same as JSON in <build>/fuzz/stats.json; exit status 1 if a target failed.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORPUS = ROOT / "tests" / "fuzz" / "corpus"
STAT = re.compile(r"^stat::(\w+):\s+(\d+)", re.MULTILINE)
COV = re.compile(r"cov: (\d+) ft: (\d+)(?: corp: (\d+))?")


@dataclass
class Result:
    target: str
    ok: bool
    execs: int
    seconds: float
    cov: int
    ft: int
    corpus_files: int
    message: str


def run_target(build: Path, target: str, seconds: int) -> Result:
    exe = build / "fuzz" / f"fuzz_{target}"
    seeds = CORPUS / target
    work = build / "fuzz" / "corpus" / target
    artifacts = build / "fuzz" / "artifacts" / target
    for d in (work, artifacts):
        d.mkdir(parents=True, exist_ok=True)
    if not exe.exists():
        return Result(target, False, 0, 0.0, 0, 0, 0, f"{exe} not built (make fuzz-build)")
    if not seeds.is_dir() or not any(seeds.iterdir()):
        return Result(target, False, 0, 0.0, 0, 0, 0, f"no committed corpus in {seeds}")
    args = [
        str(exe),
        "-print_final_stats=1",
        f"-artifact_prefix={artifacts}/",
        "-rss_limit_mb=1024",
    ]
    if seconds > 0:
        args += [f"-max_total_time={seconds}", "-timeout=10", str(work), str(seeds)]
    else:
        args += ["-runs=0", str(seeds)]
    t0 = time.monotonic()
    proc = subprocess.run(args, capture_output=True, text=True, check=False, cwd=ROOT)
    dt = time.monotonic() - t0
    log = proc.stderr
    stats = {k: int(v) for k, v in STAT.findall(log)}
    cov = COV.findall(log)
    last = cov[-1] if cov else ("0", "0", "0")
    ok = proc.returncode == 0
    msg = "ok"
    if not ok:
        crash = [ln for ln in log.splitlines() if "ERROR:" in ln or "invariant failed" in ln]
        msg = (crash[0] if crash else f"exit {proc.returncode}") + f" (artifacts in {artifacts})"
        sys.stdout.write(log[-4000:])
    return Result(
        target,
        ok,
        stats.get("number_of_executed_units", 0),
        round(dt, 1),
        int(last[0]),
        int(last[1]),
        sum(1 for _ in seeds.iterdir()) + sum(1 for _ in work.iterdir()),
        msg,
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build", help="build folder (default build)")
    ap.add_argument("--seconds", type=int, default=60, help="budget per target [s] (0: corpus)")
    ap.add_argument("targets", nargs="+", help="target names (rig_node, plant_node, ...)")
    args = ap.parse_args()
    if args.seconds < 0 or args.seconds > 86400:
        print(f"run_fuzz: --seconds: {args.seconds} is outside [0, 86400]", file=sys.stderr)
        return 2
    build = Path(args.build)
    results = [run_target(build, t, args.seconds) for t in args.targets]
    for r in results:
        print(
            f"fuzz_{r.target}: {r.execs} execs in {r.seconds:g} s, cov {r.cov}, ft {r.ft}, "
            f"corpus {r.corpus_files}: {r.message}"
        )
    out = build / "fuzz" / "stats.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps([asdict(r) for r in results], indent=1) + "\n")
    return 0 if all(r.ok for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
