"""The planner: model search, refinement in rig_sil, the steady table, constant-speed regret."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from rig_host.schedule_planner.responses import ResponseSet
from rig_host.schedule_planner.search import (
    Ramp,
    RampEvaluation,
    compress_table,
    evaluate_ramp,
    model_search,
    steady_schedule,
)
from rig_host.schedule_planner.sil import SilProtocol, SilResult, SilRunner
from rig_host.schedule_planner.table import (
    MAX_ENTRIES,
    MIN_INTERVAL_HZ,
    RAMP_START_HZ,
    SETPOINT_MAX_DEGC,
    SETPOINT_MIN_DEGC,
    Schedule,
    ScheduleError,
)
from rig_host.schedule_planner.thermal import ThermalModel


@dataclass
class SilReport:
    """The planner's tables in closed loop: the ramp table against constant set-points."""

    rig_sil: str
    protocol: SilProtocol
    scheduled: SilResult
    constant: dict[float, SilResult]
    model_table: Schedule  # the model search's best, before the refinement in rig_sil
    model_table_deg: float  # its simulated max envelope
    tried: list[tuple[Schedule, float]]  # every table simulated, with its max envelope
    runs: int

    @property
    def best_constant(self) -> tuple[float, float]:
        lv = min(self.constant, key=lambda k: self.constant[k].max_deg)
        return lv, self.constant[lv].max_deg

    @property
    def margin_pct(self) -> float:
        return 100.0 * (1.0 - self.scheduled.max_deg / self.best_constant[1])


def neighbours(s: Schedule, step: float, levels: Sequence[float], f_hi: float) -> list[Schedule]:
    """Tables one move away: a switch speed +-step, one entry's level to the next level up
    or down, or a different level at rest (an entry at RAMP_START_HZ keeps the ramp's)."""
    sp, lv = list(s.speed_hz), list(s.setpoint_degc)
    lvs = sorted(float(v) for v in levels)
    out: list[Schedule] = []

    def add(breaks: list[float], lvl: list[float]) -> None:
        try:
            out.append(compress_table(breaks, lvl))
        except ScheduleError:
            pass

    for k in range(1, len(sp)):
        for d in (-step, step):
            v = max(sp[k] + d, RAMP_START_HZ)
            lo = max(sp[k - 1] + MIN_INTERVAL_HZ, RAMP_START_HZ)
            hi = sp[k + 1] - MIN_INTERVAL_HZ if k + 1 < len(sp) else f_hi - MIN_INTERVAL_HZ
            if lo - 1e-9 <= v <= hi + 1e-9 and abs(v - sp[k]) > 1e-9:
                add([*sp[1:k], v, *sp[k + 1 :]], lv)

    def next_levels(x: float) -> list[float]:
        i = int(np.argmin([abs(x - v) for v in lvs]))
        return [lvs[j] for j in (i - 1, i + 1) if 0 <= j < len(lvs)] + (
            [lvs[i]] if lvs[i] != x else []
        )

    for k in range(len(lv)):
        for new in next_levels(lv[k]):
            add(sp[1:], [*lv[:k], new, *lv[k + 1 :]])
    if len(sp) < MAX_ENTRIES and (len(sp) < 2 or sp[1] > RAMP_START_HZ + 1e-9):
        for new in next_levels(lv[0]):
            add([RAMP_START_HZ, *sp[1:]], [new, *lv])
    seen, uniq = {s.to_csv()}, []
    for t in out:
        if t.to_csv() not in seen:
            seen.add(t.to_csv())
            uniq.append(t)
    return uniq


def extrapolate(
    best: Schedule, cand: Schedule, levels: Sequence[float], f_hi: float
) -> Schedule | None:
    """The move from `best` to `cand` once more (switch speeds and level steps continued),
    or None when the tables differ in shape or the move leaves the rules."""
    if len(best.speed_hz) != len(cand.speed_hz):
        return None
    lvs = sorted(float(v) for v in levels)
    speeds = [2.0 * c - b for b, c in zip(best.speed_hz, cand.speed_hz, strict=True)]
    new_lv = []
    for b, c in zip(best.setpoint_degc, cand.setpoint_degc, strict=True):
        if b == c:
            new_lv.append(c)
            continue
        if b not in lvs or c not in lvs:
            return None
        j = 2 * lvs.index(c) - lvs.index(b)
        if not 0 <= j < len(lvs):
            return None
        new_lv.append(lvs[j])
    if any(v < RAMP_START_HZ - 1e-9 or v > f_hi - MIN_INTERVAL_HZ for v in speeds[1:]):
        return None
    if any(b - a < MIN_INTERVAL_HZ - 1e-9 for a, b in pairwise(speeds[1:])):
        return None
    try:
        return compress_table(speeds[1:], new_lv)
    except ScheduleError:
        return None


def sil_refine(
    sil: SilRunner,
    ramp: Ramp,
    steady: Schedule,
    seeds: Sequence[Schedule],
    levels: Sequence[float],
    budget: int,
    steps_hz: Sequence[float] = (0.5, 0.2),
    starts: int = 2,
) -> tuple[Schedule, SilResult, list[tuple[Schedule, float]]]:
    """Pattern search on rig_sil's largest envelope, from the best seed of each of the
    `starts` best levels at rest (tables resting hot and cold sit in different valleys): all
    tables one move away are run (in parallel) and the best is taken if it is 0.1 % better,
    then that move is repeated while it keeps improving; the step of the switch speeds
    shrinks when no move improves; at most `budget` runs in all."""
    f_hi = max(abs(ramp.f0_hz), abs(ramp.f1_hz))
    tried: dict[str, tuple[Schedule, SilResult]] = {}

    def run(tables: Sequence[Schedule]) -> None:
        new = [t for t in tables if t.to_csv() not in tried][: max(0, budget - len(tried))]
        for t, r in zip(new, sil.ramps(new, ramp, steady), strict=True):
            tried[t.to_csv()] = (t, r)

    def better(r: SilResult, than: SilResult) -> bool:
        return r.max_deg < than.max_deg * (1.0 - 1e-3)

    run(seeds)
    # one start per level at rest (the magnets' level): the best seed of each of the `starts`
    # best rest levels, each searched with an equal share of the budget that is left
    by_rest: dict[float, tuple[Schedule, SilResult]] = {}
    for t, r in sorted(tried.values(), key=lambda x: x[1].max_deg):
        by_rest.setdefault(t.setpoint_degc[0], (t, r))
    origins = list(by_rest.values())[: max(1, starts)]
    for n, (best, res) in enumerate(origins):
        limit = len(tried) + (budget - len(tried)) // (len(origins) - n)
        for step in steps_hz:
            while len(tried) < limit:
                before = set(tried)
                run(neighbours(best, step, levels, f_hi))
                fresh = [tried[k] for k in tried if k not in before]
                if not fresh:
                    break
                cand, cres = min(fresh, key=lambda x: x[1].max_deg)
                if not better(cres, res):
                    break
                prev, best, res = best, cand, cres
                while len(tried) < limit:  # the same move again while it pays
                    nxt = extrapolate(prev, best, levels, f_hi)
                    if nxt is None or nxt.to_csv() in tried:
                        break
                    run([nxt])
                    if nxt.to_csv() not in tried or not better(tried[nxt.to_csv()][1], res):
                        break
                    prev, (best, res) = best, tried[nxt.to_csv()]
    best, res = min(tried.values(), key=lambda x: x[1].max_deg)
    history = [(t, r.max_deg) for t, r in tried.values()]
    return best, res, history


# ---------------------------------------------------------------- the plan ------------------


@dataclass
class Plan:
    schedule: Schedule  # the ramp table (refined in rig_sil when a SilRunner was given)
    steady: Schedule  # best level per speed in steady state (constant-speed operation)
    ramp: Ramp
    evaluation: RampEvaluation  # the model's prediction for `schedule`
    constant: dict[float, float]  # level -> model max envelope of a constant ramp [deg]
    levels: list[float]
    thermal: ThermalModel = field(default_factory=ThermalModel)
    evaluations: int = 0  # candidate tables simulated with the model
    model_schedule: Schedule | None = None  # the model search's best table
    sil: SilReport | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def best_constant(self) -> tuple[float, float]:
        lv = min(self.constant, key=lambda k: self.constant[k])
        return lv, self.constant[lv]

    @property
    def margin_pct(self) -> float:
        """How far the model's scheduled max envelope lies below its best constant one [%]."""
        _, best = self.best_constant
        return 100.0 * (1.0 - self.evaluation.max_envelope_deg / best)


def plan_schedule(
    responses: ResponseSet,
    ramp: Ramp,
    levels: Sequence[float] | None = None,
    thermal: ThermalModel | None = None,
    *,
    max_segments: int = 3,
    grid_hz: float = 0.1,
    keep: int = 8,
    sil: SilRunner | None = None,
    sil_budget: int = 40,
    sil_seeds: int = 4,
    sil_constants: Sequence[float] = (30.0, 50.0, 70.0),
) -> Plan:
    """Search the table (<= max_segments levels from `levels`) that minimises the largest
    rotor envelope along `ramp` with the firmware's chamber shaping and the spring and magnet
    lags simulated: all one- and two-level tables on a grid_hz grid of switch speeds, greedy
    insertion of a further level into the `keep` best, refinement of each switch speed to
    grid_hz / 5.  With `sil`, the `sil_seeds` best distinct tables are run in rig_sil and
    refined there (at most `sil_budget` runs), against constant-level ramps at the levels and
    `sil_constants`; the table returned is rig_sil's best."""
    thermal = thermal or ThermalModel()
    lv = np.asarray(levels if levels is not None else responses.temps_degc, dtype=float)
    if len(lv) == 0 or np.any(~np.isfinite(lv)):
        raise ScheduleError("need at least one finite candidate level")
    for v in lv:
        if not SETPOINT_MIN_DEGC <= v <= SETPOINT_MAX_DEGC:
            raise ScheduleError(f"level {v:g} degC outside the chamber limits 20..85 degC")
    if ramp.duration_s <= 0.0:
        raise ScheduleError("ramp duration must be positive")
    pool, constant, n_eval = model_search(responses, ramp, lv, thermal, max_segments, grid_hz, keep)
    model_sched = compress_table(pool[0][1], pool[0][2])
    steady = steady_schedule(responses, lv)
    sched, report, notes = model_sched, None, []
    if sil is not None and (ramp.f0_hz != 0.0 or ramp.f1_hz <= 0.0):
        notes.append("rig_sil check skipped: it runs ramp-ups from rest only")
    elif sil is not None:
        seeds: list[Schedule] = []
        for _, b, lvl in pool:
            t = compress_table(b, lvl)
            if len(t.speed_hz) > 1 and all(t.to_csv() != s.to_csv() for s in seeds):
                seeds.append(t)
            if len(seeds) >= sil_seeds:
                break
        # The magnets (30 s) cannot be heated during a ramp; only the level the rig rests at
        # sets them, and they stiffen modes 3-4 less when hot.  The quasi-static model
        # overrates what a warm start costs at mode 1 (a ramp passes it at a fraction of its
        # steady peak), so each seed also runs resting at the hottest level.
        hot = float(np.max(lv))
        for t in list(seeds):
            if t.setpoint_degc[0] != hot:
                try:
                    v = compress_table(
                        [RAMP_START_HZ, *t.speed_hz[1:]] if t.speed_hz[1] > RAMP_START_HZ
                        else list(t.speed_hz[1:]),
                        [hot, *t.setpoint_degc] if t.speed_hz[1] > RAMP_START_HZ
                        else [hot, *t.setpoint_degc[1:]],
                    )  # fmt: skip
                except ScheduleError:
                    continue
                if all(v.to_csv() != s.to_csv() for s in seeds):
                    seeds.append(v)
        const_levels = sorted({float(v) for v in lv} | {float(v) for v in sil_constants})
        const_res = dict(zip(const_levels, sil.ramps(const_levels, ramp), strict=True))
        runs0 = sil.runs
        sched, res, history = sil_refine(sil, ramp, steady, seeds, lv, sil_budget)
        model_deg = next(d for t, d in history if t.to_csv() == model_sched.to_csv())
        report = SilReport(
            rig_sil=str(sil.exe),
            protocol=sil.protocol,
            scheduled=res,
            constant=const_res,
            model_table=model_sched,
            model_table_deg=model_deg,
            tried=history,
            runs=sil.runs - runs0 + len(const_levels),
        )
    return Plan(
        schedule=sched,
        steady=steady,
        ramp=ramp,
        evaluation=evaluate_ramp(sched, ramp, responses, thermal),
        constant=constant,
        levels=lv.tolist(),
        thermal=thermal,
        evaluations=n_eval,
        model_schedule=model_sched,
        sil=report,
        notes=notes,
    )


def constant_speed_regret(
    schedule: Schedule, responses: ResponseSet, speeds_hz: Sequence[float], levels: Sequence[float]
) -> list[dict[str, float]]:
    """At constant speeds: the table's level against the best of `levels` (steady state,
    the model's worst of co-existing states)."""
    out = []
    lv = np.asarray(levels, dtype=float)
    for f in speeds_hz:
        fa = np.array([float(f)])
        amps = {float(t): float(responses.amplitude(np.array([t]), fa, True)[0]) for t in lv}
        best = min(amps, key=lambda k: amps[k])
        chosen = float(schedule.at(f))
        a_ch = float(responses.amplitude(np.array([chosen]), fa, True)[0])
        out.append(
            {
                "speed_hz": float(f),
                "table_degc": chosen,
                "table_amp_deg": a_ch,
                "best_degc": best,
                "best_amp_deg": amps[best],
                "regret_pct": 100.0 * (a_ch / amps[best] - 1.0),
            }
        )
    return out


def sil_constant_speed_checks(
    sil: SilRunner,
    ramp_table: Schedule,
    steady: Schedule,
    speeds_hz: Sequence[float],
    levels: Sequence[float] = (30.0, 50.0, 70.0),
) -> list[dict[str, object]]:
    """At constant speeds in rig_sil: the firmware with the planner's tables (it picks the
    steady table once on speed) against constant set-points at `levels`, each after the
    spin-up and dwell of the protocol; regret of the firmware's run against the best level."""
    lv = [float(v) for v in levels]
    runs: list[tuple[float, float | tuple[Schedule, Schedule | None]]] = []
    for f in speeds_hz:
        runs += [(float(f), t) for t in lv] + [(float(f), (ramp_table, steady))]
    amps = sil.constant_speed(runs)
    out: list[dict[str, object]] = []
    for i, f in enumerate(speeds_hz):
        a = amps[i * (len(lv) + 1) : (i + 1) * (len(lv) + 1)]
        by_level = dict(zip(lv, a[:-1], strict=True))
        best = min(by_level, key=lambda k: by_level[k])
        out.append(
            {
                "speed_hz": float(f),
                "choice_degc": float(steady.at(f)),
                "choice_amp_deg": a[-1],
                "amps_deg": {f"{k:g}": v for k, v in by_level.items()},
                "best_degc": best,
                "best_amp_deg": by_level[best],
                "regret_pct": 100.0 * (a[-1] / by_level[best] - 1.0),
            }
        )
    return out
