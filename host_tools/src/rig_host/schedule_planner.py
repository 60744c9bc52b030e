"""Speed-scheduled SMA temperature: plan a shaft-speed -> chamber-set-point table.

The paper (Enemark & Santos, J. Sound Vib. 369 (2016) 29-49) shows that the best SMA spring
temperature depends on speed -- cold (30 degC) through the first two critical speeds, hot
(70 degC) through the third and fourth -- and switched it once by hand.  This planner makes
that a table the controller can follow:

1. Frequency responses A(T, f) at several spring temperatures T, from the harmonic balance
   (rig_host.harmonic_balance, one continuation per temperature).  The amplitude is the
   rotor envelope max(|alpha|, |beta|) [deg] of the quasi-static sweep in the direction of
   travel (up-sweep for ramp-ups: the resonant branch until its jump).
2. The static choice T*(f) = argmin_T A(T, f) over the candidate levels, compressed into
   speed segments.
3. Thermal lag.  The springs follow the chamber air with tau_s ~ 1.7 s; the air follows the
   heater through a first-order chamber (tau 8 s, 5 W/K, 450 W, 0.3 s transport delay) and
   can only cool passively towards ambient.  A ramp therefore needs each change of level to be
   commanded before the speed where it pays.  Each transition is moved (in speed) to the
   point that minimises the largest envelope along the ramp, simulating air and spring
   temperatures with a model of the regulated chamber; moves are allowed only where the new
   level is within `regret_tol` of the best level at that speed in steady state, so the
   table stays a good choice at constant speed too.

The table format (`Schedule`) is what the controller receives: up to MAX_ENTRIES entries
(speed_hz, setpoint_degc), speeds strictly increasing from 0 Hz, each set-point applying from
its speed up to the next entry's; `validate_schedule` is the receiving side's check.

CLI:  python -m rig_host.schedule_planner --ramp-hz 0:20:25 --out DIR
      [--temps-c 30,40,50,60,70] [--modulus-table CSV | --fallback-bands]
writes DIR/schedule.json, schedule.csv and schedule.png.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

MAX_ENTRIES = 16  # table capacity of the controller [-]
SETPOINT_MIN_DEGC = 20.0  # [degC]
SETPOINT_MAX_DEGC = 100.0  # [degC]
SPEED_MAX_HZ = 50.0  # [Hz]


class ScheduleError(ValueError):
    """An invalid schedule table or planner input."""


# ---------------------------------------------------------------- the table -----------------


@dataclass(frozen=True)
class Schedule:
    speed_hz: tuple[float, ...]  # start speed of each entry [Hz], strictly increasing, [0] = 0
    setpoint_degc: tuple[float, ...]  # chamber air set-point from that speed on [degC]

    def at(self, f_hz: float | np.ndarray) -> np.ndarray:
        """Set-point [degC] at shaft speed f_hz (|f| is used: the table is symmetric)."""
        f = np.abs(np.asarray(f_hz, dtype=float))
        idx = np.searchsorted(np.asarray(self.speed_hz), f, side="right") - 1
        return np.asarray(self.setpoint_degc)[np.clip(idx, 0, len(self.speed_hz) - 1)]

    def to_rows(self) -> list[dict[str, float]]:
        return [
            {"speed_hz": s, "setpoint_degc": t}
            for s, t in zip(self.speed_hz, self.setpoint_degc, strict=True)
        ]


def validate_schedule(speed_hz: Sequence[float], setpoint_degc: Sequence[float]) -> Schedule:
    """The receiving side's check: raise ScheduleError naming the first bad entry."""
    if len(speed_hz) != len(setpoint_degc):
        raise ScheduleError(f"{len(speed_hz)} speeds but {len(setpoint_degc)} set-points")
    if not 1 <= len(speed_hz) <= MAX_ENTRIES:
        raise ScheduleError(f"{len(speed_hz)} entries; the table holds 1..{MAX_ENTRIES}")
    for i, (s, t) in enumerate(zip(speed_hz, setpoint_degc, strict=True)):
        if not (math.isfinite(s) and math.isfinite(t)):
            raise ScheduleError(f"entry {i}: non-finite value ({s}, {t})")
        if not 0.0 <= s <= SPEED_MAX_HZ:
            raise ScheduleError(f"entry {i}: speed {s} Hz outside 0..{SPEED_MAX_HZ}")
        if not SETPOINT_MIN_DEGC <= t <= SETPOINT_MAX_DEGC:
            raise ScheduleError(
                f"entry {i}: set-point {t} degC outside {SETPOINT_MIN_DEGC}..{SETPOINT_MAX_DEGC}"
            )
        if i > 0 and not s > speed_hz[i - 1]:
            raise ScheduleError(f"entry {i}: speed {s} Hz not above {speed_hz[i - 1]} Hz")
    if speed_hz[0] != 0.0:
        raise ScheduleError(f"entry 0 must start at 0 Hz, not {speed_hz[0]}")
    return Schedule(tuple(float(s) for s in speed_hz), tuple(float(t) for t in setpoint_degc))


# ---------------------------------------------------------------- thermal model -------------


@dataclass(frozen=True)
class ThermalModel:
    """Chamber air + spring temperature as seen by the planner (plant spec section 4)."""

    chamber_tau_s: float = 8.0  # C_ch / G [s]
    chamber_G_W_K: float = 5.0  # loss conductance [W/K]
    heater_max_W: float = 450.0  # [W]
    heater_delay_s: float = 0.3  # transport delay heater -> air [s]
    spring_tau_s: float = 1.7  # spring wire lag behind the air [s]
    ambient_degc: float = 25.0  # [degC]
    # [assumption] the chamber loop: P = G (Tset - Tamb) + Kp (Tset - Tair), clamped to
    # [0, Pmax], with Kp giving this closed-loop time constant when not saturated [s].
    loop_tau_s: float = 2.0
    dt_s: float = 0.02  # integration step [s]

    def simulate(
        self, t_s: np.ndarray, setpoint_degc: np.ndarray, start_degc: float | np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(air, spring) temperatures [degC] at the uniform times t_s for the set-point
        samples setpoint_degc, shape (nt,) or (batch, nt); air and springs start at
        start_degc (scalar or (batch,)) in equilibrium, the heater at its holding power."""
        t = np.asarray(t_s, dtype=float)
        sp = np.atleast_2d(np.asarray(setpoint_degc, dtype=float))
        squeeze = np.ndim(setpoint_degc) == 1
        if sp.shape[-1] != len(t):
            raise ScheduleError("set-point samples must match the times")
        start = np.broadcast_to(np.asarray(start_degc, dtype=float), sp.shape[:1]).copy()
        air = np.empty_like(sp)
        spr = np.empty_like(sp)
        if len(t) < 2:
            air[:] = start[:, None]
            spr[:] = start[:, None]
            return (air[0], spr[0]) if squeeze else (air, spr)
        dt = float(t[1] - t[0])
        if dt <= 0.0 or not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-9):
            raise ScheduleError("simulate needs uniform, increasing times")
        g = self.chamber_G_W_K
        c = self.chamber_tau_s * g
        kp = max(0.0, c / self.loop_tau_s - g)
        nsub = max(1, math.ceil(dt / self.dt_s - 1e-9))
        h = dt / nsub
        delay_n = max(0, round(self.heater_delay_s / h))
        p_hold = np.clip(g * (start - self.ambient_degc), 0.0, self.heater_max_W)
        line = np.tile(p_hold, (delay_n + 1, 1))
        pos = 0
        ta = start.copy()
        ts = start.copy()
        for i in range(len(t)):
            air[:, i] = ta
            spr[:, i] = ts
            spi = sp[:, i]
            for _ in range(nsub):
                p_cmd = g * (spi - self.ambient_degc) + kp * (spi - ta)
                line[pos] = np.clip(p_cmd, 0.0, self.heater_max_W)
                pos = (pos + 1) % (delay_n + 1)
                ta = ta + h * (line[pos] - g * (ta - self.ambient_degc)) / c
                ts = ts + h * (ta - ts) / self.spring_tau_s
        return (air[0], spr[0]) if squeeze else (air, spr)


# ---------------------------------------------------------------- responses -----------------


@dataclass
class ResponseSet:
    """Envelope amplitude [deg] on a (temperature x speed) grid, for one sweep direction,
    plus the steady-state worst case of both directions (for constant-speed choices)."""

    temps_degc: np.ndarray  # (nT,)
    speed_hz: np.ndarray  # (nf,) increasing
    amp_deg: np.ndarray  # (nT, nf) along the sweep direction
    amp_static_deg: np.ndarray  # (nT, nf) max of up and down sweeps
    source: str = ""

    def amplitude(
        self, temp_degc: np.ndarray, f_hz: np.ndarray, static: bool = False
    ) -> np.ndarray:
        """Bilinear interpolation in (T, f); T clamped to the grid."""
        a = self.amp_static_deg if static else self.amp_deg
        temp = np.clip(np.asarray(temp_degc, dtype=float), self.temps_degc[0], self.temps_degc[-1])
        f = np.clip(np.asarray(f_hz, dtype=float), self.speed_hz[0], self.speed_hz[-1])
        temp, f = np.broadcast_arrays(temp, f)
        if len(self.temps_degc) == 1:
            return np.interp(f, self.speed_hz, a[0])
        i = np.clip(np.searchsorted(self.temps_degc, temp, side="right") - 1, 0, len(a) - 2)
        w = (temp - self.temps_degc[i]) / (self.temps_degc[i + 1] - self.temps_degc[i])
        j = np.clip(np.searchsorted(self.speed_hz, f, side="right") - 1, 0, len(self.speed_hz) - 2)
        u = (f - self.speed_hz[j]) / (self.speed_hz[j + 1] - self.speed_hz[j])
        a00, a01 = a[i, j], a[i, j + 1]
        a10, a11 = a[i + 1, j], a[i + 1, j + 1]
        return (1 - w) * ((1 - u) * a00 + u * a01) + w * ((1 - u) * a10 + u * a11)

    @classmethod
    def from_hb(
        cls,
        temps_degc: Sequence[float],
        direction: int,
        speed_hz: np.ndarray,
        modulus: object,
        f_lo_hz: float = 1.0,
        f_hi_hz: float = 20.0,
    ) -> ResponseSet:
        """Run the harmonic balance (SMA springs) at each temperature."""
        from rig_host.harmonic_balance import RotorHB, solve_response
        from rig_host.rig_params import RigParams
        from rig_host.sma_modulus import ModulusTable

        assert isinstance(modulus, ModulusTable)
        amp = np.empty((len(temps_degc), len(speed_hz)))
        amp_st = np.empty_like(amp)
        for k, temp in enumerate(temps_degc):
            res = solve_response(
                RotorHB(RigParams(), "sma", float(temp), modulus), f_lo_hz, f_hi_hz, hill=False
            )
            amps = res.amplitudes()
            env = np.maximum(amps["alpha_deg"], amps["beta_deg"])
            curves = {}
            for d in (1, -1):
                idx = res.sweep(d)
                f = res.f_hz[idx]
                order = np.argsort(f)
                curves[d] = np.interp(speed_hz, f[order], env[idx][order])
            amp[k] = curves[direction]
            amp_st[k] = np.maximum(curves[1], curves[-1])
        return cls(
            np.asarray(temps_degc, dtype=float),
            np.asarray(speed_hz, dtype=float),
            amp,
            amp_st,
            source=f"harmonic balance, SMA modulus: {modulus.source}",
        )


# ---------------------------------------------------------------- planning ------------------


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


@dataclass
class RampEvaluation:
    t_s: np.ndarray
    speed_hz: np.ndarray
    setpoint_degc: np.ndarray
    air_degc: np.ndarray
    spring_degc: np.ndarray
    envelope_deg: np.ndarray

    @property
    def max_envelope_deg(self) -> float:
        return float(np.max(self.envelope_deg))


EVAL_DT_S = 0.05  # time step of ramp evaluations [s]


def _ramp_times(ramp: Ramp) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, ramp.duration_s + 0.5 * EVAL_DT_S, EVAL_DT_S)
    return t, ramp.speed(t)


def evaluate_ramp(
    schedule: Schedule | float,
    ramp: Ramp,
    responses: ResponseSet,
    thermal: ThermalModel,
) -> RampEvaluation:
    """Follow the ramp with the set-point the table gives at each speed (a float: constant
    temperature); quasi-static rotor response at the simulated spring temperature.  Air and
    springs start in equilibrium at the first set-point."""
    t, f = _ramp_times(ramp)
    sp = schedule.at(f) if isinstance(schedule, Schedule) else np.full_like(f, float(schedule))
    air, spr = thermal.simulate(t, sp, float(sp[0]))
    return RampEvaluation(t, f, sp, air, spr, responses.amplitude(spr, f))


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
    _, spr = thermal.simulate(t, sp, sp[:, 0])
    env = resp.amplitude(spr, np.broadcast_to(f, spr.shape))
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


def _compress(breaks: np.ndarray, levels: np.ndarray) -> Schedule:
    sp, lv = [0.0], [float(levels[0])]
    for b, level in zip(breaks, levels[1:], strict=True):
        if level != lv[-1]:
            sp.append(float(b))
            lv.append(float(level))
    return validate_schedule([round(v, 6) for v in sp], lv)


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
        starts.append(0.0 if i == 0 else 0.5 * (f[i] + f[i - 1]))
        temps.append(float(lv[k]))
        i += max(1, runs[k])
    if len(starts) > MAX_ENTRIES:
        raise ScheduleError(
            f"a steady table within {100 * regret_tol:g} % needs {len(starts)} entries "
            f"(> {MAX_ENTRIES}); allow a larger regret or fewer levels"
        )
    return validate_schedule([round(v, 6) for v in starts], temps)


@dataclass
class Plan:
    schedule: Schedule  # the ramp-optimised table
    steady: Schedule  # best level per speed in steady state (constant-speed operation)
    ramp: Ramp
    evaluation: RampEvaluation
    constant: dict[float, float]  # level -> max envelope of a constant-temperature ramp [deg]
    levels: list[float]
    thermal: ThermalModel = field(default_factory=ThermalModel)
    evaluations: int = 0  # candidate tables simulated

    @property
    def best_constant(self) -> tuple[float, float]:
        lv = min(self.constant, key=lambda k: self.constant[k])
        return lv, self.constant[lv]

    @property
    def margin_pct(self) -> float:
        """How far the scheduled ramp's max envelope lies below the best constant one [%]."""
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
    keep: int = 4,
) -> Plan:
    """Search the table (<= max_segments levels from `levels`) that minimises the largest
    rotor envelope along `ramp`, with the thermal lag simulated: all one- and two-level
    tables on a grid_hz grid of switch speeds, then greedy insertion of a further level into
    the `keep` best, then refinement of each switch speed to grid_hz / 5."""
    thermal = thermal or ThermalModel()
    lv = np.asarray(levels if levels is not None else responses.temps_degc, dtype=float)
    if len(lv) == 0 or np.any(~np.isfinite(lv)):
        raise ScheduleError("need at least one finite candidate level")
    if ramp.duration_s <= 0.0:
        raise ScheduleError("ramp duration must be positive")
    f_lo = min(abs(ramp.f0_hz), abs(ramp.f1_hz))
    f_hi = max(abs(ramp.f0_hz), abs(ramp.f1_hz))
    grid = np.arange(max(grid_hz, f_lo + grid_hz), f_hi, grid_hz)
    n_eval = 0
    # one level
    pool = _best_of(np.zeros((len(lv), 0)), lv[:, None], ramp, responses, thermal, len(lv))
    n_eval += len(lv)
    constant = {float(lvl[0]): 0.0 for _, _, lvl in pool}
    for lvl in lv:
        constant[float(lvl)] = evaluate_ramp(float(lvl), ramp, responses, thermal).max_envelope_deg
    # two levels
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
        offs = np.arange(-grid_hz, grid_hz + 1e-9, fine)
        trial = np.repeat(b_best[None, :], len(offs), axis=0)
        trial[:, k] += offs
        lo = b_best[k - 1] + fine if k > 0 else fine
        hi = b_best[k + 1] - fine if k + 1 < len(b_best) else f_hi
        okay = (trial[:, k] >= lo) & (trial[:, k] <= hi)
        trial = trial[okay]
        res = _best_of(
            trial, np.repeat(l_best[None, :], len(trial), 0), ramp, responses, thermal, 1
        )
        n_eval += len(trial)
        if res and res[0][0] < cost:
            cost, b_best = res[0][0], res[0][1]
    sched = _compress(b_best, l_best)
    ev = evaluate_ramp(sched, ramp, responses, thermal)
    return Plan(
        schedule=sched,
        steady=steady_schedule(responses, lv),
        ramp=ramp,
        evaluation=ev,
        constant=constant,
        levels=lv.tolist(),
        thermal=thermal,
        evaluations=n_eval,
    )


def constant_speed_regret(
    schedule: Schedule, responses: ResponseSet, speeds_hz: Sequence[float], levels: Sequence[float]
) -> list[dict[str, float]]:
    """At constant speeds: the table's level against the best of `levels` (steady state)."""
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


# ---------------------------------------------------------------- CLI -----------------------


def _plot(plan: Plan, responses: ResponseSet, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for k, t in enumerate(responses.temps_degc):
        axes[0].plot(responses.speed_hz, responses.amp_deg[k], lw=1, label=f"{t:g} degC")
    axes[0].set_ylabel("HB envelope [deg]")
    axes[0].legend(fontsize=7)
    ev = plan.evaluation
    axes[1].plot(ev.speed_hz, ev.setpoint_degc, "k-", label="set-point (planned)")
    axes[1].plot(ev.speed_hz, ev.air_degc, "b-", lw=1, label="air")
    axes[1].plot(ev.speed_hz, ev.spring_degc, "r-", lw=1, label="spring")
    axes[1].plot(ev.speed_hz, plan.steady.at(ev.speed_hz), "k:", label="steady-state table")
    axes[1].set_ylabel("temperature [degC]")
    axes[1].legend(fontsize=7)
    axes[2].plot(ev.speed_hz, ev.envelope_deg, "k-", lw=1.5, label="scheduled")
    for t in plan.levels:
        e = evaluate_ramp(t, plan.ramp, responses, plan.thermal)
        axes[2].plot(e.speed_hz, e.envelope_deg, lw=0.8, label=f"constant {t:g} degC")
    axes[2].set_ylabel("envelope along ramp [deg]")
    axes[2].set_xlabel("speed [Hz]")
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    r = plan.ramp
    axes[0].set_title(f"ramp {r.f0_hz:g}->{r.f1_hz:g} Hz in {r.duration_s:g} s: max envelope "
                      f"{ev.max_envelope_deg:.3f} deg, {plan.margin_pct:.1f} % below best "
                      "constant", fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m rig_host.schedule_planner",
        description="Plan a speed -> chamber set-point table from harmonic-balance responses "
        "at several SMA temperatures and the thermal lag of chambers and springs.",
    )
    ap.add_argument("--ramp-hz", default="0:20:25", help="F0:F1:SECONDS of the design ramp")
    ap.add_argument("--temps-c", default="30,40,50,60,70", help="candidate levels [degC]")
    ap.add_argument("--out", required=True)
    ap.add_argument("--modulus-table", help="SMA complex-modulus CSV (default: plant's tool)")
    ap.add_argument("--fallback-bands", action="store_true", help="spec-band modulus (tests)")
    ap.add_argument("--max-segments", type=int, default=3, help="levels in the ramp table")
    ap.add_argument("--grid-hz", type=float, default=0.1, help="switch-speed search grid")
    ap.add_argument("--check-speeds-hz", default="", help="constant speeds to report (comma)")
    args = ap.parse_args(argv)
    from rig_host.harmonic_balance import find_modulus_table
    from rig_host.sma_modulus import ModulusTable, ModulusTableError

    try:
        f0, f1, dur = (float(v) for v in args.ramp_hz.split(":"))
        ramp = Ramp(f0, f1, dur)
        temps = [float(v) for v in args.temps_c.split(",") if v]
        if not temps:
            raise ScheduleError("--temps-c is empty")
        out = Path(args.out)
        table = (
            ModulusTable.fallback_bands()
            if args.fallback_bands
            else find_modulus_table(args.modulus_table, out)
        )
        hi = max(abs(f0), abs(f1), 5.0)
        grid = np.arange(0.0, hi + 1e-9, 0.02)
        resp = ResponseSet.from_hb(temps, ramp.direction, grid, table, 1.0, max(hi, 15.0))
        if not 0.01 <= args.grid_hz <= 2.0 or not 1 <= args.max_segments <= MAX_ENTRIES:
            raise ScheduleError("need 0.01 <= --grid-hz <= 2 and 1 <= --max-segments <= 16")
        plan = plan_schedule(
            resp, ramp, temps, max_segments=args.max_segments, grid_hz=args.grid_hz
        )
    except (ValueError, ModulusTableError) as exc:
        print(f"schedule_planner: error: {exc}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    checks = [float(v) for v in args.check_speeds_hz.split(",") if v]
    doc = {
        "tool": "rig_host.schedule_planner",
        "responses": resp.source,
        "ramp": asdict(ramp),
        "thermal": asdict(plan.thermal),
        "levels_degc": plan.levels,
        "schedule": plan.schedule.to_rows(),
        "steady_schedule": plan.steady.to_rows(),
        "candidate_tables_simulated": plan.evaluations,
        "max_envelope_deg": {
            "scheduled": plan.evaluation.max_envelope_deg,
            "steady_table_on_the_ramp": evaluate_ramp(
                plan.steady, ramp, resp, plan.thermal
            ).max_envelope_deg,
            **{f"constant_{k:g}C": v for k, v in plan.constant.items()},
        },
        "margin_below_best_constant_pct": plan.margin_pct,
        "constant_speed_checks": {
            "ramp_table": constant_speed_regret(plan.schedule, resp, checks, temps),
            "steady_table": constant_speed_regret(plan.steady, resp, checks, temps),
        },
    }
    (out / "schedule.json").write_text(json.dumps(doc, indent=1))
    lines = ["speed_hz,setpoint_degc"] + [
        f"{r['speed_hz']:.3f},{r['setpoint_degc']:.2f}" for r in plan.schedule.to_rows()
    ]
    steady = ["speed_hz,setpoint_degc"] + [
        f"{r['speed_hz']:.3f},{r['setpoint_degc']:.2f}" for r in plan.steady.to_rows()
    ]
    (out / "steady_schedule.csv").write_text("\n".join(steady) + "\n")
    (out / "schedule.csv").write_text("\n".join(lines) + "\n")
    _plot(plan, resp, out / "schedule.png")
    best_t, best_a = plan.best_constant
    print(
        f"schedule {plan.schedule.to_rows()}; max envelope {plan.evaluation.max_envelope_deg:.3f}"
        f" deg vs best constant {best_a:.3f} deg at {best_t:g} degC ({plan.margin_pct:.1f} %)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
