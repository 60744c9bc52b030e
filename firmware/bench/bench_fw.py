#!/usr/bin/env python3
"""Instructions per 1 kHz controller tick, counted by callgrind (`make bench-firmware`).

Runs build/firmware/bench/bench_fw under valgrind --tool=callgrind twice, collecting only
inside node_ticks() (one controller tick: frame validation + decoding + ctrl_step + packing
the outgoing frames; the synthetic plant packs its frames outside the measurement) and
inside core_steps() (ctrl_step alone). A benchmark: it prints figures and
the goal, it is not a test.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

GOAL = 5000


def instructions(binary: Path, func: str, ticks: int) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                f"--toggle-collect={func}",
                f"--callgrind-out-file={out}",
                str(binary),
                str(ticks),
            ],
            check=True,
            capture_output=True,
        )
        text = out.read_text()
    m = re.search(r"^(?:summary|totals):\s+(\d+)", text, re.MULTILINE)
    if m is None:
        raise RuntimeError("no totals in the callgrind output")
    return int(m.group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--ticks", type=int, default=20000)
    a = ap.parse_args()
    binary = Path(a.build) / "firmware" / "bench" / "bench_fw"
    # node_ticks also runs 3300 warm-up ticks: the difference of two runs is per tick
    n1 = instructions(binary, "node_ticks", a.ticks)
    n2 = instructions(binary, "node_ticks", 2 * a.ticks)
    node = (n2 - n1) / a.ticks
    c1 = instructions(binary, "core_steps", a.ticks)
    c2 = instructions(binary, "core_steps", 2 * a.ticks)
    core = (c2 - c1) / a.ticks
    verdict = "ok" if node <= GOAL else "OVER GOAL"
    print(f"bench-firmware: {node:.0f} instructions per 1 kHz tick, goal <= {GOAL}: {verdict}")
    print("                (node: validate + decode ~2.2 frames, ctrl_step, pack + send 1-3)")
    print(f"                {core:.0f} instructions per ctrl_step (core only)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
