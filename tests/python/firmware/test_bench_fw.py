"""The workload `make bench-firmware` measures is a sound rig in RUN: the bench's synthetic
plant (firmware/bench/bench_fw.c) drives the controller node through boot, RUN to 10 Hz, both
chambers and the set-point schedule without any fault, so the figures are those of the normal
tick and not of a controller in FAULT (a plant the guards take for faulty measures nothing)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
BENCH = ROOT / "build" / "firmware" / "bench" / "bench_fw"


def test_bench_workload_runs_in_run_without_faults() -> None:
    if not BENCH.exists():
        pytest.fail(f"{BENCH} not built (make build/firmware/bench/bench_fw)")
    proc = subprocess.run([str(BENCH), "20000"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    m = re.search(r"ticks 20000 state (\d+) faults 0x([0-9a-f]+)", proc.stdout)
    assert m is not None, proc.stdout
    assert (int(m.group(1)), int(m.group(2), 16)) == (2, 0)  # RUN, no fault or warning bit
