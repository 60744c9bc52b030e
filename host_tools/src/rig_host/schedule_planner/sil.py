"""The closed-loop check: build/rig_sil runs (firmware + plant, frames as on CAN) of ramps and
constant speeds as tasks on the engine (rig_host.tasks); the verdict of each run is read
from rig_sil's machine-readable result (--result), not from its messages."""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rig_host.schedule_planner.search import Ramp
from rig_host.schedule_planner.table import Schedule, ScheduleError
from rig_host.tasks import CommandResult, CommandTask, Engine, run_command

REPO_ROOT = Path(__file__).resolve().parents[4]


@dataclass(frozen=True)
class SilProtocol:
    """How the rig_sil runs are made: the campaign's protocol (paper/scripts), everything in
    equilibrium at the first set-point before the motion starts."""

    config: str = "sma"
    seed: int = 1
    ramp_start_s: float = 1.0  # RUN at this time [s]
    tail_s: float = 1.0  # simulated after the ramp's end [s]
    rate_hz: int = 500  # CSV rows per second (25 per revolution at 20 Hz) [1/s]
    min_speed_hz: float = 1.0  # envelope counted from this speed on [Hz]
    spinup_hz_s: float = 1.0  # constant-speed checks: spin-up rate [Hz/s]
    dwell_const_s: float = 20.0  # constant speed, constant set-point: time at speed [s]
    dwell_table_s: float = 60.0  # constant speed, firmware tables: time at speed [s]
    measure_s: float = 4.0  # constant speed: mean envelope over the last seconds [s]


@dataclass
class SilResult:
    """A ramp in rig_sil: per-revolution envelope max(|alpha|, |beta|) [deg] against speed."""

    max_deg: float
    speed_at_max_hz: float
    signal: str
    speed_hz: np.ndarray
    envelope_deg: np.ndarray


def _read_csv(text: str, cols: Sequence[str], what: str) -> dict[str, np.ndarray]:
    header = text.split("\n", 1)[0].strip().split(",")
    missing = [c for c in cols if c not in header]
    if missing:
        raise ScheduleError(f"{what}: no column {missing[0]}")
    data = np.loadtxt(
        io.StringIO(text), delimiter=",", skiprows=1, usecols=[header.index(c) for c in cols]
    )
    data = np.atleast_2d(data)
    return {c: data[:, k] for k, c in enumerate(cols)}


def sil_verdict(result_json: bytes, schedule: bool, what: str) -> dict[str, object]:
    """rig_sil's --result object; with a schedule, every table it sent must be committed and
    none rejected (rig_sil's own counts, not its messages)."""
    try:
        verdict = json.loads(result_json)
    except ValueError as exc:
        raise ScheduleError(f"{what}: unreadable --result: {exc}") from None
    if not isinstance(verdict, dict):
        raise ScheduleError(f"{what}: --result is not an object")
    if schedule:
        rejected = int(verdict.get("sched_rejected", -1))
        errors = int(verdict.get("sched_entry_errors", -1))
        committed = int(verdict.get("sched_committed", 0))
        if rejected != 0 or errors != 0 or committed < 1:
            raise ScheduleError(
                f"rig_sil rejected a table ({committed} committed, {rejected} rejected, "
                f"{errors} entry errors, last error {verdict.get('sched_last_error')}): {what}"
            )
    return verdict


def revolution_envelopes(d: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(speed [Hz], alpha, beta half peak-to-peak [deg]) per shaft revolution, the shaft angle
    integrated from speed_hz as rig_host.logio does (the campaign's measure)."""
    from rig_host.analysis import revolution_envelope

    t, f = d["t_s"], d["speed_hz"]
    theta = 2.0 * math.pi * np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))))
    ea = revolution_envelope(t, theta, d["alpha_rad"], f)
    eb = revolution_envelope(t, theta, d["beta_rad"], f)
    return ea.speed_hz, np.degrees(ea.amplitude), np.degrees(eb.amplitude)


RunItem = tuple[str, list[str], Callable[[dict[str, np.ndarray]], object]]


class SilRunner:
    """Runs build/rig_sil (the firmware against the plant, frames as on CAN) for ramps and
    constant speeds as tasks on `engine` (here, one after the other, without one); results
    cached by the exact command line."""

    COLS = ("t_s", "speed_hz", "alpha_rad", "beta_rad")

    def __init__(
        self,
        exe: str | Path,
        protocol: SilProtocol | None = None,
        engine: Engine | None = None,
        extra_args: Sequence[str] = (),
    ) -> None:
        self.exe = Path(exe).resolve()
        if not self.exe.is_file() or not os.access(self.exe, os.X_OK):
            raise ScheduleError(f"rig_sil not found or not executable: {self.exe}")
        self.protocol = protocol or SilProtocol()
        self.engine = engine
        self.extra_args = list(extra_args)
        self._tables_text: dict[str, bytes] = {}  # input name -> table CSV
        self._cache: dict[str, object] = {}
        self.runs = 0

    # -- plumbing ----------------------------------------------------------------------------
    def table_input(self, sched: Schedule) -> str:
        """The placeholder of a table file in a task's argument vector (see CommandTask)."""
        text = sched.to_csv().encode()
        name = f"table_{hashlib.sha1(text).hexdigest()[:12]}.csv"
        self._tables_text[name] = text
        return f"@{name}@"

    def _task(self, args: list[str]) -> CommandTask:
        inputs = {n: t for n, t in self._tables_text.items() if f"@{n}@" in args}
        argv = (str(self.exe), *self.extra_args, *args, "--out", "@out.csv@")
        return CommandTask(
            (*argv, "--result", "@result.json@"),
            inputs=inputs,
            outputs=("out.csv", "result.json"),
            label="rig_sil " + " ".join(args[:8]),
        )

    def _parse(self, task: CommandTask, res: CommandResult) -> dict[str, np.ndarray]:
        what = " ".join(task.argv)
        if res.returncode != 0:
            raise ScheduleError(f"{what}: exit {res.returncode}: {res.stderr.strip()}")
        if "result.json" not in res.outputs or "out.csv" not in res.outputs:
            raise ScheduleError(f"{what}: wrote no CSV or no --result")
        sil_verdict(res.outputs["result.json"], "--schedule" in task.argv, what)
        return _read_csv(res.outputs["out.csv"].decode(), self.COLS, what)

    def _run_all(self, items: list[RunItem]) -> list[object]:
        uncached = {key: (args, fn) for key, args, fn in items if key not in self._cache}
        if uncached:
            tasks = [self._task(args) for args, _ in uncached.values()]
            if self.engine is not None:
                done = self.engine.run_commands(tasks, label="rig_sil runs")
            else:
                done = [run_command(t) for t in tasks]
            results = [
                fn(self._parse(task, res))
                for (_, fn), task, res in zip(uncached.values(), tasks, done, strict=True)
            ]
            self.runs += len(uncached)
            self._cache.update(zip(uncached, results, strict=True))
        return [self._cache[key] for key, _, _ in items]

    def _common(self) -> list[str]:
        p = self.protocol
        return ["--config", p.config, "--seed", str(p.seed), "--rate-hz", str(p.rate_hz)]

    @staticmethod
    def _start(level: float) -> list[str]:
        # the rig at rest in equilibrium at `level`; the chambers hold it from the start
        return ["--temp-degc", f"{level:g}", "--at", f"0.01:chambers:{level:g}:{level:g}"]

    def _tables(self, table: Schedule, steady: Schedule | None) -> list[str]:
        args = ["--schedule", self.table_input(table)]
        if steady is not None:
            args += ["--steady-schedule", self.table_input(steady)]
        return args

    # -- ramps ---------------------------------------------------------------------------------
    def ramp_args(self, table: Schedule | float, ramp: Ramp, steady: Schedule | None) -> list[str]:
        if ramp.f0_hz != 0.0 or ramp.f1_hz <= 0.0:
            raise ScheduleError("rig_sil checks ramp-ups from rest (f0 = 0, f1 > 0)")
        p = self.protocol
        start = float(table.setpoint_degc[0]) if isinstance(table, Schedule) else float(table)
        args = [*self._common(), *self._start(start)]
        if isinstance(table, Schedule):
            args += self._tables(table, steady)
        return [
            *args,
            "--at", f"{p.ramp_start_s:g}:run:{ramp.f1_hz:g}:{ramp.rate_hz_s:.9g}",
            "--duration-s", f"{p.ramp_start_s + ramp.duration_s + p.tail_s:g}",
        ]  # fmt: skip

    def _ramp_result(self, d: dict[str, np.ndarray]) -> SilResult:
        sp, ea, eb = revolution_envelopes(d)
        env = np.maximum(ea, eb)
        sel = sp >= self.protocol.min_speed_hz
        if not np.any(sel):
            raise ScheduleError("rig_sil ramp: no revolution above the minimum speed")
        j = int(np.argmax(np.where(sel, env, -1.0)))
        return SilResult(
            float(env[j]), float(sp[j]), "alpha" if ea[j] >= eb[j] else "beta", sp[sel], env[sel]
        )

    def ramps(
        self, tables: Sequence[Schedule | float], ramp: Ramp, steady: Schedule | None = None
    ) -> list[SilResult]:
        items: list[RunItem] = []
        for tab in tables:
            args = self.ramp_args(tab, ramp, steady if isinstance(tab, Schedule) else None)
            items.append(("\0".join(args), args, self._ramp_result))
        return [r for r in self._run_all(items) if isinstance(r, SilResult)]

    # -- constant speeds ----------------------------------------------------------------------
    def _steady_amp(self, d: dict[str, np.ndarray]) -> float:
        t = d["t_s"]
        sel = t >= t[-1] - self.protocol.measure_s
        _, ea, eb = revolution_envelopes({k: v[sel] for k, v in d.items()})
        if len(ea) == 0:
            raise ScheduleError("rig_sil constant speed: no whole revolution measured")
        return float(max(np.mean(ea), np.mean(eb)))

    def constant_speed(
        self, runs: Sequence[tuple[float, float | tuple[Schedule, Schedule | None]]]
    ) -> list[float]:
        """Mean envelope [deg] after spinning up to each speed (1 Hz/s) and dwelling: at a
        constant set-point (a float), or with the firmware following (ramp, steady) tables
        (the rig starting at the steady table's level for that speed)."""
        p = self.protocol
        items: list[RunItem] = []
        for f, how in runs:
            t_run = p.ramp_start_s + f / p.spinup_hz_s
            if isinstance(how, tuple):
                ramp_t, steady = how
                level = float((steady or ramp_t).at(f))
                args = [*self._common(), *self._start(level), *self._tables(ramp_t, steady)]
                dwell = p.dwell_table_s
            else:
                args = [*self._common(), *self._start(float(how))]
                dwell = p.dwell_const_s
            args += [
                "--at", f"{p.ramp_start_s:g}:run:{f:g}:{p.spinup_hz_s:g}",
                "--duration-s", f"{t_run + dwell:g}",
            ]  # fmt: skip
            items.append(("\0".join(args), args, self._steady_amp))
        return [float(r) for r in self._run_all(items)]  # type: ignore[arg-type]


def default_rig_sil() -> Path | None:
    exe = REPO_ROOT / "build" / "rig_sil"
    return exe if exe.is_file() and os.access(exe, os.X_OK) else None
