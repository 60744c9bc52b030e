"""Ramps, the quasi-static evaluation of a table along a ramp, the model search and the
steady (constant-speed) table."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rig_host.schedule_planner.responses import ResponseSet
from rig_host.schedule_planner.table import (
    MAX_ENTRIES,
    RAMP_START_HZ,
    Schedule,
    ScheduleError,
    validate_schedule,
)
from rig_host.schedule_planner.thermal import ThermalModel


@dataclass(frozen=True)
class Ramp:
    f0_hz: float
    f1_hz: float
    duration_s: float

    def speed(self, t_s: np.ndarray) -> np.ndarray:
        return self.f0_hz + (self.f1_hz - self.f0_hz) * np.clip(t_s / self.duration_s, 0.0, 1.0)

    @property
    def direction(self) -> int:
        return 1 if self.f1_hz >= self.f0_hz else -1

    @property
    def rate_hz_s(self) -> float:
        return abs(self.f1_hz - self.f0_hz) / self.duration_s


@dataclass
class RampEvaluation:
    t_s: np.ndarray
    speed_hz: np.ndarray
    setpoint_degc: np.ndarray
    air_degc: np.ndarray
    spring_degc: np.ndarray
    envelope_deg: np.ndarray
    magnet_degc: np.ndarray | None = None

    @property
    def max_envelope_deg(self) -> float:
        return float(np.max(self.envelope_deg))


EVAL_DT_S = 0.05  # time step of ramp evaluations [s]


def _ramp_times(ramp: Ramp) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, ramp.duration_s + 0.5 * EVAL_DT_S, EVAL_DT_S)
    return t, ramp.speed(t)


def _envelope(
    resp: ResponseSet, spring: np.ndarray, magnet: np.ndarray, f: np.ndarray
) -> np.ndarray:
    return resp.amplitude(spring, np.broadcast_to(f, spring.shape), magnet_degc=magnet)


def evaluate_ramp(
    schedule: Schedule | float,
    ramp: Ramp,
    responses: ResponseSet,
    thermal: ThermalModel,
) -> RampEvaluation:
    """Follow the ramp with the set-point the table gives at each speed (a float: constant
    temperature); quasi-static rotor response at the simulated spring and magnet
    temperatures.  Air, springs and magnets start in equilibrium at the first set-point."""
    t, f = _ramp_times(ramp)
    sp = schedule.at(f) if isinstance(schedule, Schedule) else np.full_like(f, float(schedule))
    air, spr, mag = thermal.simulate_all(t, sp, float(sp[0]))
    return RampEvaluation(t, f, sp, air, spr, _envelope(responses, spr, mag, f), mag)


def _batch_cost(
    breaks: np.ndarray, levels: np.ndarray, ramp: Ramp, resp: ResponseSet, thermal: ThermalModel
) -> np.ndarray:
    """Cost of many tables at once: breaks (N, K-1) start speeds of entries 1.., levels (N, K).
    Cost = max envelope + 1 % of the mean envelope along the ramp [deg]."""
    t, f = _ramp_times(ramp)
    sp = np.repeat(levels[:, :1], len(f), axis=1)
    for k in range(breaks.shape[1]):
        step = levels[:, k + 1] - levels[:, k]
        sp = sp + step[:, None] * (np.abs(f)[None, :] >= breaks[:, k : k + 1])
    _, spr, mag = thermal.simulate_all(t, sp, sp[:, 0])
    env = _envelope(resp, spr, mag, f)
    return np.max(env, axis=1) + 0.01 * np.mean(env, axis=1)


def _best_of(
    breaks: np.ndarray,
    levels: np.ndarray,
    ramp: Ramp,
    resp: ResponseSet,
    thermal: ThermalModel,
    keep: int,
    chunk: int = 800,
) -> list[tuple[float, np.ndarray, np.ndarray]]:
    costs = np.concatenate(
        [
            _batch_cost(breaks[i : i + chunk], levels[i : i + chunk], ramp, resp, thermal)
            for i in range(0, len(levels), chunk)
        ]
    )
    order = np.argsort(costs, kind="stable")[:keep]
    return [(float(costs[i]), breaks[i], levels[i]) for i in order]


def compress_table(breaks: Sequence[float], levels: Sequence[float]) -> Schedule:
    """A table from switch speeds and levels: equal neighbours merged, wire resolution."""
    sp, lv = [0.0], [round(float(levels[0]), 2)]
    for b, level in zip(breaks, levels[1:], strict=True):
        level = round(float(level), 2)
        if level != lv[-1]:
            sp.append(round(float(b), 3))
            lv.append(level)
    return validate_schedule(sp, lv)


def static_choice(responses: ResponseSet, levels: Sequence[float]) -> np.ndarray:
    """Best level at each speed of the response grid (steady state, worst of up/down)."""
    lv = np.asarray(levels, dtype=float)
    f = responses.speed_hz
    a = np.stack([responses.amplitude(np.full_like(f, t), f, static=True) for t in lv])
    return lv[np.argmin(a, axis=0)]


def steady_schedule(
    responses: ResponseSet, levels: Sequence[float], regret_tol: float = 0.05
) -> Schedule:
    """Table for constant-speed operation: at every speed of the response grid its level is
    within regret_tol of the best of `levels` in steady state (worst of co-existing states),
    with the fewest entries (greedy interval cover: from each switch, the level that stays
    acceptable longest)."""
    f = responses.speed_hz
    lv = np.asarray(levels, dtype=float)
    amp = np.stack([responses.amplitude(np.full_like(f, t), f, static=True) for t in lv])
    ok = amp <= (1.0 + regret_tol) * np.min(amp, axis=0)[None, :] + 1e-12
    starts, temps = [], []
    i = 0
    while i < len(f):
        runs = [
            int(np.argmin(ok[k, i:])) if not ok[k, i:].all() else len(f) - i for k in range(len(lv))
        ]
        k = int(np.argmax(runs))
        starts.append(0.0 if i == 0 else round(0.5 * (f[i] + f[i - 1]), 3))
        temps.append(float(lv[k]))
        i += max(1, runs[k])
    if len(starts) > MAX_ENTRIES:
        raise ScheduleError(
            f"a steady table within {100 * regret_tol:g} % needs {len(starts)} entries "
            f"(> {MAX_ENTRIES}); allow a larger regret or fewer levels"
        )
    return validate_schedule(starts, temps)


def model_search(
    responses: ResponseSet,
    ramp: Ramp,
    lv: np.ndarray,
    thermal: ThermalModel,
    max_segments: int,
    grid_hz: float,
    keep: int,
) -> tuple[list[tuple[float, np.ndarray, np.ndarray]], dict[float, float], int]:
    """Pool of (cost, breaks, levels), best first; constant-level costs; tables simulated."""
    f_lo = min(abs(ramp.f0_hz), abs(ramp.f1_hz))
    f_hi = max(abs(ramp.f0_hz), abs(ramp.f1_hz))
    grid = np.arange(max(grid_hz, f_lo + grid_hz), f_hi, grid_hz)
    if f_lo < RAMP_START_HZ < grid_hz:
        grid = np.concatenate(([RAMP_START_HZ], grid))  # "as soon as the ramp starts"
    n_eval = len(lv)
    pool = _best_of(np.zeros((len(lv), 0)), lv[:, None], ramp, responses, thermal, len(lv))
    constant = {
        float(lvl): evaluate_ramp(float(lvl), ramp, responses, thermal).max_envelope_deg
        for lvl in lv
    }
    if max_segments >= 2 and len(lv) >= 2 and grid.size:
        pairs = [(a, b) for a in lv for b in lv if a != b]
        br = np.repeat(grid, len(pairs))[:, None]
        lvl = np.tile(np.array(pairs), (len(grid), 1))
        pool = sorted(pool + _best_of(br, lvl, ramp, responses, thermal, keep), key=lambda x: x[0])
        n_eval += len(br)
    # further levels: insert one more switch into the best tables
    for _ in range(max(0, max_segments - 2)):
        cand_b, cand_l = [], []
        for _, b0, l0 in pool[:keep]:
            for g in grid:
                if np.any(np.abs(b0 - g) < 0.5 * grid_hz):
                    continue
                k = int(np.searchsorted(b0, g))
                for new in lv:
                    if new == l0[k]:
                        continue
                    cand_b.append(np.insert(b0, k, g))
                    cand_l.append(np.insert(l0, k + 1, new))
        if cand_b:
            width = max(len(b) for b in cand_b)
            same = [i for i, b in enumerate(cand_b) if len(b) == width]
            bb = np.array([cand_b[i] for i in same])
            ll = np.array([cand_l[i] for i in same])
            pool = sorted(
                pool + _best_of(bb, ll, ramp, responses, thermal, keep), key=lambda x: x[0]
            )
            n_eval += len(bb)
    # refine the switch speeds of the best table one at a time
    cost, b_best, l_best = pool[0]
    fine = grid_hz / 5.0
    for k in range(len(b_best)):
        if b_best[k] == RAMP_START_HZ:
            continue
        offs = np.arange(-grid_hz, grid_hz + 1e-9, fine)
        trial = np.repeat(b_best[None, :], len(offs), axis=0)
        trial[:, k] += offs
        lo = b_best[k - 1] + fine if k > 0 else fine
        hi = b_best[k + 1] - fine if k + 1 < len(b_best) else f_hi
        okay = (trial[:, k] >= max(lo, RAMP_START_HZ)) & (trial[:, k] <= hi)
        trial = trial[okay]
        res = _best_of(
            trial, np.repeat(l_best[None, :], len(trial), 0), ramp, responses, thermal, 1
        )
        n_eval += len(trial)
        if res and res[0][0] < cost:
            cost, b_best = res[0][0], res[0][1]
    pool = sorted([(cost, b_best, l_best), *pool], key=lambda x: x[0])
    return pool, constant, n_eval
