"""Many simulations as tasks on Dask distributed: one engine for every batch of runs.

Identification (`rig identify`), the paper campaign (`paper/scripts/campaign*.py`), the
harmonic-balance comparison and the schedule planner hand their independent simulations to an
`Engine`:

* default: an embedded `distributed.LocalCluster` of `workers` single-threaded worker
  processes, listening on 127.0.0.1 only (random ports, no dashboard), started on first use
  and closed with the engine;
* `scheduler="tcp://HOST:PORT"`: a running Dask scheduler (`dask scheduler` on one machine,
  `dask worker tcp://HOST:PORT --nthreads 1` on each machine; see host_tools/README.md,
  "Running on a cluster").

Tasks are plain functions of this package (so a worker needs only `rig_host` installed) or a
`CommandTask`: an argument vector of one of the project's C runners plus the input files it
reads (sent with the task as bytes) and the output files it writes (returned as bytes), so a
worker needs the runner binary at the same path but no shared file system.

`Engine.map` returns the results in input order, re-raises the first task's error as a
`TaskError` naming the task, and prints progress to stderr: tasks done/total, elapsed time
and an estimate of the time left (mean task throughput so far).
"""

from __future__ import annotations

import argparse
import logging
import os
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from rig_host import progress
from rig_host.errors import RigError

DEFAULT_WORKERS = 2  # the development machine has two cores
PROGRESS_INTERVAL_S = 2.0  # at most one progress line per this many seconds (plus the last)


class TaskError(RigError):
    """A task failed or the cluster could not be reached; the message names which."""

    def __init__(self, message: str, exit_code: int = 3) -> None:
        super().__init__(message, exit_code)


# ---------------------------------------------------------------- command tasks


@dataclass(frozen=True)
class CommandTask:
    """One run of a C runner on a worker.

    `argv` may contain the placeholders `@NAME@` of `inputs` (files written into the task's
    scratch folder before the run) and of `outputs` (paths in that folder, read back after a
    successful run).  The scratch folder is removed afterwards.
    """

    argv: tuple[str, ...]
    inputs: dict[str, bytes] = field(default_factory=dict)
    outputs: tuple[str, ...] = ()
    label: str = ""
    cwd: str | None = None  # folder to run in (the project root: same path on every worker)

    def name(self) -> str:
        return self.label or " ".join(self.argv[:3])


@dataclass(frozen=True)
class CommandResult:
    returncode: int
    stdout: str
    stderr: str
    outputs: dict[str, bytes]
    cpu_s: float  # user + system CPU of the child [s]
    wall_s: float  # wall time of the run [s]


def run_command(task: CommandTask) -> CommandResult:
    """Run `task` in a scratch folder (a worker-side function; also usable locally)."""
    with tempfile.TemporaryDirectory(prefix="rig_task_") as tmp:
        scratch = Path(tmp)
        paths = {name: scratch / name for name in (*task.inputs, *task.outputs)}
        for name, data in task.inputs.items():
            paths[name].write_bytes(data)
        argv = [_substitute(a, paths) for a in task.argv]
        before = os.times()
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(argv, capture_output=True, text=True, check=False, cwd=task.cwd)
        except OSError as exc:
            raise TaskError(f"{task.name()}: cannot start {argv[0]}: {exc}") from None
        wall = time.perf_counter() - t0
        after = os.times()
        cpu = (after.children_user - before.children_user) + (
            after.children_system - before.children_system
        )
        outs: dict[str, bytes] = {}
        if proc.returncode == 0:
            for name in task.outputs:
                if paths[name].is_file():
                    outs[name] = paths[name].read_bytes()
        return CommandResult(proc.returncode, proc.stdout, proc.stderr, outs, cpu, wall)


def _substitute(arg: str, paths: dict[str, Path]) -> str:
    for name, path in paths.items():
        arg = arg.replace(f"@{name}@", str(path))
    return arg


# ---------------------------------------------------------------- progress


class Progress:
    """'LABEL: 12/40 tasks, 8.1 s, about 19 s left' lines on `stream`, rate-limited; without
    a stream, a progress bar on stderr that is quiet when stderr is not a terminal."""

    def __init__(self, label: str, total: int, stream: TextIO | None = None) -> None:
        self.label = label
        self.total = total
        self.done = 0
        self.stream = stream
        self._bar = None if stream is not None else progress.bar(total, label, "task")
        self.t0 = time.perf_counter()
        self._last = -1e9

    def eta_s(self) -> float | None:
        """Time left at the mean throughput so far [s]; None before the first task ends."""
        if self.done == 0:
            return None
        elapsed = time.perf_counter() - self.t0
        return elapsed / self.done * (self.total - self.done)

    def line(self) -> str:
        elapsed = time.perf_counter() - self.t0
        eta = self.eta_s()
        left = "estimating" if eta is None else f"about {eta:.0f} s left"
        if self.done == self.total:
            left = "done"
        return f"{self.label}: {self.done}/{self.total} tasks, {elapsed:.1f} s, {left}"

    def step(self) -> None:
        self.done += 1
        if self._bar is not None:
            self._bar.update(1)
            if self.done == self.total:
                self._bar.close()
            return
        now = time.perf_counter()
        if self.done == self.total or now - self._last >= PROGRESS_INTERVAL_S:
            self._last = now
            print(self.line(), file=self.stream, flush=True)


# ---------------------------------------------------------------- the engine


@dataclass
class EngineOptions:
    scheduler: str | None = None  # tcp://HOST:PORT of a running scheduler; None = embedded
    workers: int = DEFAULT_WORKERS  # worker processes of the embedded cluster
    progress: bool = True

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> EngineOptions:
        return cls(
            scheduler=getattr(args, "scheduler", None),
            workers=int(getattr(args, "workers", DEFAULT_WORKERS)),
            progress=not getattr(args, "no_progress", False),
        )


def add_engine_arguments(ap: argparse.ArgumentParser, workers: int = DEFAULT_WORKERS) -> None:
    """The engine's flags, the same in every program: --scheduler, --workers, --no-progress."""
    ap.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run the simulations on this Dask scheduler's workers "
        "(default: an embedded local cluster on 127.0.0.1)",
    )
    ap.add_argument(
        "--workers",
        type=_positive_int,
        default=workers,
        help=f"worker processes of the embedded cluster (default {workers})",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 1 <= n <= 256:
        raise argparse.ArgumentTypeError(f"{n} is outside 1..256")
    return n


class Engine:
    """A Dask client on an embedded LocalCluster or on a given scheduler (context manager)."""

    def __init__(self, options: EngineOptions | None = None, **kw: Any) -> None:
        self.options = options or EngineOptions(**kw)
        if self.options.scheduler is not None and not self.options.scheduler.startswith(
            ("tcp://", "tls://", "inproc://")
        ):
            raise TaskError(
                f"--scheduler {self.options.scheduler!r}: expected tcp://HOST:PORT", exit_code=2
            )
        self._cluster: Any = None
        self._client: Any = None
        self.tasks_run = 0

    # -- life cycle ---------------------------------------------------------------------------
    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def client(self) -> Any:
        if self._client is None:
            self._start()
        return self._client

    def _start(self) -> None:
        from distributed import Client, LocalCluster

        for name in ("distributed", "tornado", "asyncio"):
            logging.getLogger(name).setLevel(logging.ERROR)
        opts = self.options
        try:
            if opts.scheduler is None:
                self._cluster = LocalCluster(
                    n_workers=opts.workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    scheduler_port=0,
                    # no dashboard; the scheduler's plain HTTP routes (health, metrics) on
                    # loopback at a free port (not 8787 on every interface)
                    dashboard_address="127.0.0.1:0",
                    scheduler_kwargs={"dashboard": False},
                    worker_dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
                self._client = Client(self._cluster)
            else:
                self._client = Client(opts.scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            where = opts.scheduler or "an embedded local cluster"
            self.close()
            raise TaskError(f"cannot start or reach {where}: {exc}") from None

    def workers(self) -> int:
        """Number of workers connected now."""
        return len(self.client().scheduler_info(n_workers=-1).get("workers", {}))

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    # -- running -------------------------------------------------------------------------------
    def map(
        self,
        fn: Callable[..., Any],
        items: Iterable[Any],
        *,
        label: str = "tasks",
        names: Sequence[str] | None = None,
    ) -> list[Any]:
        """fn(item) for every item on the workers, results in input order."""
        from distributed import as_completed

        items = list(items)
        if not items:
            return []
        client = self.client()
        futures = client.map(fn, items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * len(items)
        progress = Progress(label, len(items)) if self.options.progress else None
        try:
            for fut in as_completed(futures):
                i = index[fut.key]
                try:
                    results[i] = fut.result()
                except RigError as exc:
                    raise TaskError(f"{label}: {exc}", exit_code=exc.exit_code) from None
                except Exception as exc:  # a task's own failure, carried back by Dask
                    what = names[i] if names is not None else f"task {i + 1}/{len(items)}"
                    raise TaskError(
                        f"{label}: {what} failed: {type(exc).__name__}: {exc}"
                    ) from None
                if progress is not None:
                    progress.step()
        finally:
            for fut in futures:
                fut.cancel()
        self.tasks_run += len(items)
        return results

    def run_commands(self, tasks: Sequence[CommandTask], *, label: str) -> list[CommandResult]:
        return self.map(run_command, tasks, label=label, names=[t.name() for t in tasks])
