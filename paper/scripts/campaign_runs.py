"""Running the campaign's simulations and reading what they write.

A `Run` is one invocation of the offline plant runner (build/hil_plant_sim: prescribed speed
and air temperature, as the paper's simulations), of the software-in-the-loop runner
(build/rig_sil: controller firmware + plant in lockstep, chambers and speed closed-loop) or
of any other command (the HIL harness). `execute` runs a batch as tasks on a
`rig_host.tasks.Engine` (an embedded Dask cluster or a given scheduler: the runner writes its
CSV in the task's scratch folder and the bytes come back here), and fails with the command
line and the tool's own message when one fails. "cmd" runs (the HIL harness: it needs this
machine's bus or VM) run here, one after the other.

`load` reads the columns a figure needs from a time-series CSV (numpy's C parser, a few
columns out of ~60: the Python CSV reader of rig_host.logio is exact but slow on 10^5 rows)
and adds the shaft angle integrated from the speed when the CSV has none.
"""

from __future__ import annotations

import math
import shlex
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np
from rig_host.errors import CampaignError
from rig_host.tasks import CommandResult, CommandTask, Engine


@dataclass
class Run:
    name: str  # unique; the CSV is <out>/runs/<name>.csv
    tool: str  # "sim" (hil_plant_sim), "sil" (rig_sil) or "cmd" (args[0] is the program)
    args: list[str]
    simulated_s: float  # simulated time [s] (for the run log)
    meta: dict[str, str] = field(default_factory=dict)


@dataclass
class RunResult:
    run: Run
    path: Path  # CSV (or LCM log for cmd runs)
    wall_s: float
    cpu_s: float
    command: list[str]


@dataclass
class Tools:
    sim: Path
    sil: Path
    root: Path

    def sil_help(self) -> str:
        proc = subprocess.run([str(self.sil), "--help"], capture_output=True, text=True)
        return proc.stdout + proc.stderr


def command_of(run: Run, tools: Tools, csv: Path | str) -> list[str]:
    if run.tool == "sim":
        return [str(tools.sim), *run.args, "--out", str(csv)]
    if run.tool == "sil":
        return [str(tools.sil), *run.args, "--out", str(csv)]
    if run.tool == "cmd":
        return list(run.args)
    raise CampaignError(f"run {run.name}: unknown tool {run.tool!r}")


def _failed(run: Run, cmd: list[str], status: int, text: str) -> CampaignError:
    return CampaignError(
        f"run {run.name} failed with status {status}:\n  {shlex.join(cmd)}\n{text.strip()[-1500:]}"
    )


def _local(run: Run, tools: Tools, out: Path, log: TextIO) -> RunResult:
    """A "cmd" run (the HIL harness) in this process's machine."""
    cmd = command_of(run, tools, out / f"{run.name}.csv")
    t0 = time.perf_counter()
    c0 = _children_cpu()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tools.root)
    except FileNotFoundError as exc:
        raise CampaignError(
            f"run {run.name}: cannot start {exc.filename!r} (make it first)"
        ) from None
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise _failed(run, cmd, proc.returncode, proc.stderr or proc.stdout)
    log.write(f"paper: {run.name}: {wall:.1f} s wall, {run.simulated_s:g} s simulated\n")
    log.flush()
    return RunResult(run, out / f"{run.name}.csv", wall, max(0.0, _children_cpu() - c0), cmd)


def _children_cpu() -> float:
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def execute(
    runs: Sequence[Run], tools: Tools, out: Path, engine: Engine, log: TextIO = sys.stderr
) -> dict[str, RunResult]:
    """Run every `run` as a task on `engine` ("cmd" runs here, in order); results by name."""
    names = [r.name for r in runs]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise CampaignError(f"duplicate run names: {sorted(dup)}")
    out.mkdir(parents=True, exist_ok=True)
    remote = [r for r in runs if r.tool != "cmd"]
    tasks = [
        CommandTask(
            tuple(command_of(r, tools, "@out.csv@")),
            outputs=("out.csv",),
            label=r.name,
            cwd=str(tools.root),
        )
        for r in remote
    ]
    results: dict[str, RunResult] = {}
    done: list[CommandResult] = engine.run_commands(tasks, label="paper runs") if tasks else []
    for run, task, res in zip(remote, tasks, done, strict=True):
        cmd = command_of(run, tools, out / f"{run.name}.csv")
        if res.returncode != 0:
            raise _failed(run, cmd, res.returncode, res.stderr or res.stdout)
        if "out.csv" not in res.outputs:
            raise CampaignError(f"run {run.name}: {task.argv[0]} wrote no CSV")
        path = out / f"{run.name}.csv"
        path.write_bytes(res.outputs["out.csv"])
        log.write(f"paper: {run.name}: {res.wall_s:.1f} s wall, {run.simulated_s:g} s simulated\n")
        results[run.name] = RunResult(run, path, res.wall_s, res.cpu_s, cmd)
    for run in runs:
        if run.tool == "cmd":
            results[run.name] = _local(run, tools, out, log)
    log.flush()
    return {n: results[n] for n in names}


# ---------------------------------------------------------------- reading -----


def header_of(path: Path) -> tuple[list[str], int]:
    """Column names and the number of lines before the first data row."""
    with path.open() as fh:
        for i, line in enumerate(fh):
            s = line.strip()
            if s and not s.startswith("#"):
                return [c.strip() for c in s.split(",")], i + 1
    raise CampaignError(f"{path}: no header row")


def load(path: Path, cols: Sequence[str], optional: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """The named columns of a runner's time-series CSV as float arrays, plus `theta_rad`
    (shaft angle integrated from speed_hz by the trapezoid rule) when speed_hz is read."""
    header, skip = header_of(path)
    missing = [c for c in cols if c not in header]
    if missing:
        raise CampaignError(f"{path}: no column(s) {missing} (header has {len(header)} columns)")
    want = [*cols, *(c for c in optional if c in header and c not in cols)]
    idx = [header.index(c) for c in want]
    data = np.loadtxt(path, delimiter=",", skiprows=skip, usecols=idx, ndmin=2)
    if data.shape[0] < 2:
        raise CampaignError(f"{path}: {data.shape[0]} data rows")
    if not np.all(np.isfinite(data)):
        bad = [want[j] for j in range(len(want)) if not np.all(np.isfinite(data[:, j]))]
        raise CampaignError(f"{path}: non-finite values in {bad}")
    out = {c: data[:, j] for j, c in enumerate(want)}
    if "speed_hz" in out and "t_s" in out and "theta_rad" not in out:
        t, f = out["t_s"], out["speed_hz"]
        out["theta_rad"] = (
            2 * math.pi * np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))))
        )
    return out


def window(d: dict[str, np.ndarray], t0: float, t1: float) -> np.ndarray:
    t = d["t_s"]
    return (t >= t0) & (t < t1)
