"""Speed-scheduled SMA temperature: plan a shaft-speed -> chamber-set-point table.

The paper (Enemark & Santos, J. Sound Vib. 369 (2016) 29-49) shows that the best SMA spring
temperature depends on speed -- cold (30 degC) through the first two critical speeds, hot
(70 degC) through the third and fourth -- and switched it once by hand.  This planner makes
that a table the controller can follow:

1. Frequency responses A(T_spring, T_magnet, f), from the harmonic balance
   (rig_host.harmonic_balance, one continuation per temperature pair).  The amplitude is the
   rotor envelope max(|alpha|, |beta|) [deg] of the quasi-static sweep in the direction of
   travel (up-sweep for ramp-ups: the resonant branch until its jump).  The upper bearing's
   magnets are a second temperature: they follow the mean chamber air with a 30 s lag, and
   their stiffness sets where modes 3-4 are and how hard they stiffen (springs at 70 degC with
   magnets at 30 degC put the mode-3 peak 22 % above the all-70 degC one).
2. Thermal lag, as the firmware really moves the chambers.  While the schedule drives a
   chamber, the firmware's reference follows dr/dt = (T_set - r) / 1 s within 80 % of the
   heater power left above the holding power upward and within free cooling downward (fast
   mode, firmware/core/chamber.h); the model feed-forward inverts the chamber, so the air is
   that reference delayed by the heater's 0.3 s transport delay.  Springs lag the air by
   1.7 s, magnets by 30 s.  `ThermalModel` is that replica (checked against rig_sil).
3. Model search: tables of up to `max_segments` levels (the first entry is also the level the
   rig rests at before the ramp), switch speeds on a grid (including 0.1 Hz, "as soon as the
   ramp starts"), cost = the largest quasi-static envelope at the simulated spring and
   magnet temperatures along the ramp.
4. Simulation check and refinement (optional, `SilRunner`): the quasi-static HB amplitude
   overstates a 0.8 Hz/s passage through a 1 %-damped mode by up to 60 %, so the best model
   tables are run in closed loop in rig_sil (firmware + plant, ~0.3 s per 25 s ramp), and a
   coordinate search on their switch speeds and levels continues on rig_sil's measured
   largest envelope.  Predicted and simulated envelopes are both reported.
5. A steady table for constant speed: at every speed of the grid a level within `regret_tol`
   of the best in steady state (worst of co-existing states), with the fewest entries.

The table format (`Schedule`) is what the controller receives: up to MAX_ENTRIES entries
(speed_hz, setpoint_degc), speeds strictly increasing from 0 Hz at the wire's 1 mHz, each
set-point applying from its speed up to the next entry's; `validate_schedule` applies the
firmware's rules (firmware/README.md: set-points 20..85 degC, speeds 0..50 Hz).

CLI:  python -m rig_host.schedule_planner --ramp-hz 0:20:25 --out DIR
      [--temps-c 30,40,50,60,70] [--magnet-temps-c 30,50,70] [--modulus-table CSV |
      --fallback-bands] [--sil auto|none|PATH] [--sil-budget N] [--jobs N]
      [--check-speeds-hz F,F,...]
writes DIR/schedule.json, schedule.csv, steady_schedule.csv and schedule.png.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from itertools import pairwise
from pathlib import Path

import numpy as np

MAX_ENTRIES = 16  # table capacity of the controller [-]
SETPOINT_MIN_DEGC = 20.0  # [degC] the firmware's chamber limits (chamber.tref_min/max_degc)
SETPOINT_MAX_DEGC = 85.0  # [degC]
SPEED_MAX_HZ = 50.0  # [Hz] the firmware's sched_speed_max_hz
SPEED_RES_HZ = 0.001  # [Hz] wire resolution of an entry's speed (HOST_SCHED_ENTRY.SpeedHz)
SETPOINT_RES_DEGC = 0.01  # [degC] wire resolution of a set-point
RAMP_START_HZ = 0.1  # [Hz] "from the start of the ramp": twice the firmware's 0.05 Hz
#                      down-hysteresis above standstill, reached 0.125 s into a 0.8 Hz/s ramp
MIN_INTERVAL_HZ = 0.08  # [Hz] narrowest entry interval the planner writes (> the hysteresis)
REPO_ROOT = Path(__file__).resolve().parents[3]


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

    def to_csv(self) -> str:
        """The planner's CSV (what rig_sil --schedule and the campaign read)."""
        lines = ["speed_hz,setpoint_degc"] + [
            f"{s:.3f},{t:.2f}" for s, t in zip(self.speed_hz, self.setpoint_degc, strict=True)
        ]
        return "\n".join(lines) + "\n"

    def describe(self) -> str:
        rows = zip(self.speed_hz, self.setpoint_degc, strict=True)
        return ", ".join(f"{s:g} Hz -> {t:g} degC" for s, t in rows)


def validate_schedule(speed_hz: Sequence[float], setpoint_degc: Sequence[float]) -> Schedule:
    """The receiving side's check (the firmware's rules, firmware/README.md): 1..16 entries,
    finite, speeds 0..50 Hz from 0 Hz strictly increasing at the wire's 1 mHz, set-points
    within the chamber limits 20..85 degC.  Raise ScheduleError naming the first bad entry."""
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
        if i > 0 and not round(s / SPEED_RES_HZ) > round(speed_hz[i - 1] / SPEED_RES_HZ):
            raise ScheduleError(
                f"entry {i}: speed {s} Hz not above {speed_hz[i - 1]} Hz at the wire's 1 mHz"
            )
    if round(speed_hz[0] / SPEED_RES_HZ) != 0:
        raise ScheduleError(f"entry 0 must start at 0 Hz, not {speed_hz[0]}")
    return Schedule(tuple(float(s) for s in speed_hz), tuple(float(t) for t in setpoint_degc))


def read_schedule_csv(path: Path) -> Schedule:
    rows = np.genfromtxt(path, delimiter=",", names=True, ndmin=1)
    return validate_schedule(
        [float(v) for v in rows["speed_hz"]], [float(v) for v in rows["setpoint_degc"]]
    )


# ---------------------------------------------------------------- thermal model -------------


@dataclass(frozen=True)
class ThermalModel:
    """Chamber air, spring and magnet temperatures as the firmware moves them.

    Plant (MODEL section 4, hil_plant): C dT/dt = P(t - delay) - G (T - T_amb), springs a
    first-order lag behind their chamber's air, magnets a lag behind the mean air.
    Firmware (firmware/core/chamber.[ch], ctrl_calib_default): every thermocouple sample the
    reference r moves toward the set-point -- fast mode (scheduled chambers):
    dr/dt = (T_set - r) / fast_tau_s within [-hd G (r - T_amb) / C, hu (P_max - G (r - T_amb))
    / C] and never past T_set in a step; normal mode (host set-points): clamp((T_set - r) /
    ref_tau_s, -ref_rate_dn, +ref_rate_up) -- and the feed-forward P = C dr/dt + G (r - T_amb)
    inverts the chamber, so the air is r delayed by the transport delay (the PI on the
    thermocouple only corrects model errors; with the nominal plant it stays near zero).
    The normal mode's rate is also bounded by what the heater can do (0..P_max)."""

    chamber_tau_s: float = 8.0  # C_ch / G [s]
    chamber_G_W_K: float = 5.0  # loss conductance [W/K]
    heater_max_W: float = 450.0  # [W]
    heater_delay_s: float = 0.3  # transport delay heater -> air [s]
    spring_tau_s: float = 1.7  # spring wire lag behind the air [s]
    magnet_tau_s: float = 30.0  # upper-bearing magnets behind the mean air [s]
    ambient_degc: float = 25.0  # [degC]
    fast: bool = True  # the schedule drives the chambers (firmware fast mode)
    fast_tau_s: float = 1.0  # chamber.fast_tau_s [s]
    fast_headroom_up: float = 0.8  # chamber.fast_headroom_up [-]
    fast_headroom_dn: float = 1.0  # chamber.fast_headroom_dn [-]
    ref_tau_s: float = 8.0  # chamber.ref_tau_s (normal mode) [s]
    ref_rate_up: float = 2.0  # chamber.ref_rate_up [K/s]
    ref_rate_dn: float = 1.0  # chamber.ref_rate_dn [K/s]
    dt_s: float = 0.01  # the firmware's chamber update (thermocouple frames at 100 Hz) [s]

    def _ref_step(self, r: np.ndarray, sp: np.ndarray, h: float) -> np.ndarray:
        g = self.chamber_G_W_K
        c = self.chamber_tau_s * g
        hold = g * (r - self.ambient_degc)
        up_max = (self.heater_max_W - hold) / c
        dn_max = hold / c
        e = sp - r
        if self.fast:
            rd = e / self.fast_tau_s
            up = np.clip(rd, 0.0, np.maximum(self.fast_headroom_up * up_max, 0.0))
            dn = np.clip(rd, -np.maximum(self.fast_headroom_dn * dn_max, 0.0), 0.0)
            rn = r + h * np.where(e > 0.0, up, dn)
            return np.where((rn - sp) * (r - sp) < 0.0, sp, rn)
        rd = np.clip(e / self.ref_tau_s, -self.ref_rate_dn, self.ref_rate_up)
        return r + h * np.clip(rd, -np.maximum(dn_max, 0.0), np.maximum(up_max, 0.0))

    def simulate_all(
        self, t_s: np.ndarray, setpoint_degc: np.ndarray, start_degc: float | np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(air, spring, magnet) temperatures [degC] at the uniform times t_s for the set-point
        samples setpoint_degc (held between samples), shape (nt,) or (batch, nt); everything
        starts at start_degc (scalar or (batch,)) in equilibrium."""
        t = np.asarray(t_s, dtype=float)
        sp = np.atleast_2d(np.asarray(setpoint_degc, dtype=float))
        squeeze = np.ndim(setpoint_degc) == 1
        if sp.shape[-1] != len(t):
            raise ScheduleError("set-point samples must match the times")
        start = np.broadcast_to(np.asarray(start_degc, dtype=float), sp.shape[:1]).copy()
        air = np.empty_like(sp)
        spr = np.empty_like(sp)
        mag = np.empty_like(sp)
        if len(t) < 2:
            air[:] = spr[:] = mag[:] = start[:, None]
            return (air[0], spr[0], mag[0]) if squeeze else (air, spr, mag)
        dt = float(t[1] - t[0])
        if dt <= 0.0 or not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-9):
            raise ScheduleError("simulate needs uniform, increasing times")
        nsub = max(1, math.ceil(dt / self.dt_s - 1e-9))
        h = dt / nsub
        nd = max(0, round(self.heater_delay_s / h))
        hist = np.tile(start, (nd + 1, 1))  # the reference over the last nd steps
        pos = 0
        ks = -math.expm1(-h / self.spring_tau_s)
        km = -math.expm1(-h / self.magnet_tau_s)
        r = start.copy()
        ts = start.copy()
        tm = start.copy()
        a = start.copy()
        for i in range(len(t)):
            air[:, i] = a
            spr[:, i] = ts
            mag[:, i] = tm
            spi = sp[:, i]
            for _ in range(nsub):
                r = self._ref_step(r, spi, h)
                hist[pos] = r
                pos = (pos + 1) % (nd + 1)
                a = hist[pos]  # r, nd steps ago
                ts = ts + ks * (a - ts)
                tm = tm + km * (a - tm)
        return (air[0], spr[0], mag[0]) if squeeze else (air, spr, mag)

    def simulate(
        self, t_s: np.ndarray, setpoint_degc: np.ndarray, start_degc: float | np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(air, spring) temperatures [degC]; see simulate_all."""
        air, spr, _ = self.simulate_all(t_s, setpoint_degc, start_degc)
        return air, spr


# ---------------------------------------------------------------- responses -----------------


def _axis(grid: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower index and weight for linear interpolation on grid (x clamped to it)."""
    x = np.clip(x, grid[0], grid[-1])
    if len(grid) == 1:
        return np.zeros(x.shape, dtype=int), np.zeros(x.shape)
    i = np.clip(np.searchsorted(grid, x, side="right") - 1, 0, len(grid) - 2)
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])


@dataclass
class ResponseSet:
    """Envelope amplitude [deg] on a (temperature x speed) grid, for one sweep direction,
    plus the steady-state worst case of both directions (for constant-speed choices); magnets
    at the spring temperature (equilibrium).  Optionally the same along the sweep direction
    on a (spring temperature x magnet temperature x speed) grid, for the ramps."""

    temps_degc: np.ndarray  # (nT,)
    speed_hz: np.ndarray  # (nf,) increasing
    amp_deg: np.ndarray  # (nT, nf) along the sweep direction
    amp_static_deg: np.ndarray  # (nT, nf) max of up and down sweeps
    source: str = ""
    magnet_temps_degc: np.ndarray | None = None  # (nM,)
    amp_magnet_deg: np.ndarray | None = None  # (nT, nM, nf) along the sweep direction

    def amplitude(
        self,
        temp_degc: np.ndarray,
        f_hz: np.ndarray,
        static: bool = False,
        magnet_degc: np.ndarray | None = None,
    ) -> np.ndarray:
        """Linear interpolation in (T, [T_magnet,] f); temperatures clamped to the grid.
        The magnet axis is used when magnet_degc is given and the set has one."""
        if magnet_degc is not None and self.amp_magnet_deg is not None and not static:
            assert self.magnet_temps_degc is not None
            temp, mag, f = np.broadcast_arrays(
                np.asarray(temp_degc, dtype=float),
                np.asarray(magnet_degc, dtype=float),
                np.asarray(f_hz, dtype=float),
            )
            i, w = _axis(self.temps_degc, temp)
            m, v = _axis(self.magnet_temps_degc, mag)
            j, u = _axis(self.speed_hz, f)
            a = self.amp_magnet_deg
            i1 = np.minimum(i + 1, len(self.temps_degc) - 1)
            m1 = np.minimum(m + 1, len(self.magnet_temps_degc) - 1)

            def along_f(ii: np.ndarray, mm: np.ndarray) -> np.ndarray:
                return (1 - u) * a[ii, mm, j] + u * a[ii, mm, j + 1]

            lo = (1 - v) * along_f(i, m) + v * along_f(i, m1)
            hi = (1 - v) * along_f(i1, m) + v * along_f(i1, m1)
            return (1 - w) * lo + w * hi
        a2 = self.amp_static_deg if static else self.amp_deg
        temp, f = np.broadcast_arrays(np.asarray(temp_degc, dtype=float), np.asarray(f_hz, float))
        j, u = _axis(self.speed_hz, f)
        if len(self.temps_degc) == 1:
            return (1 - u) * a2[0, j] + u * a2[0, j + 1]
        i, w = _axis(self.temps_degc, temp)
        a00, a01 = a2[i, j], a2[i, j + 1]
        a10, a11 = a2[i + 1, j], a2[i + 1, j + 1]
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
        magnet_temps_degc: Sequence[float] | None = None,
    ) -> ResponseSet:
        """Run the harmonic balance (SMA springs) at each temperature (magnets at the spring
        temperature), and, with magnet_temps_degc, at each (spring, magnet) pair."""
        from rig_host.sma_modulus import ModulusTable

        assert isinstance(modulus, ModulusTable)
        grid = np.asarray(speed_hz, dtype=float)
        cache: dict[tuple[float, float], dict[int, np.ndarray]] = {}

        def curves(t_spring: float, t_mag: float) -> dict[int, np.ndarray]:
            key = (float(t_spring), float(t_mag))
            if key not in cache:
                cache[key] = _hb_curves(modulus, key[0], key[1], grid, f_lo_hz, f_hi_hz)
            return cache[key]

        amp = np.empty((len(temps_degc), len(grid)))
        amp_st = np.empty_like(amp)
        for k, temp in enumerate(temps_degc):
            c = curves(temp, temp)
            amp[k] = c[direction]
            amp_st[k] = np.maximum(c[1], c[-1])
        mags = amp_mag = None
        if magnet_temps_degc:
            mags = np.asarray(sorted(float(m) for m in magnet_temps_degc))
            amp_mag = np.empty((len(temps_degc), len(mags), len(grid)))
            for k, temp in enumerate(temps_degc):
                for m, tm in enumerate(mags):
                    amp_mag[k, m] = curves(temp, tm)[direction]
        return cls(
            np.asarray(temps_degc, dtype=float),
            grid,
            amp,
            amp_st,
            source=f"harmonic balance, SMA modulus: {modulus.source}",
            magnet_temps_degc=mags,
            amp_magnet_deg=amp_mag,
        )


def _hb_curves(
    modulus: object, t_spring: float, t_mag: float, grid: np.ndarray, f_lo: float, f_hi: float
) -> dict[int, np.ndarray]:
    """Envelope max(alpha, beta) [deg] of the quasi-static up (+1) and down (-1) sweeps on
    grid, springs at t_spring, upper-bearing magnets at t_mag."""
    from rig_host.harmonic_balance import RotorHB, solve_response
    from rig_host.rig_params import RigParams

    model = RotorHB(RigParams(), "sma", float(t_spring), modulus)  # type: ignore[arg-type]
    if t_mag != t_spring:
        # RotorHB scales the upper bearing to its own temperature; put the magnets elsewhere
        p = model.params.at_magnet_temp(float(t_mag))
        model.p, model.m, model.g, model.k = (
            p,
            p.mass_matrix(),
            p.gyro_matrix(),
            p.stiffness_matrix(),
        )
    res = solve_response(model, f_lo, f_hi, hill=False)
    amps = res.amplitudes()
    env = np.maximum(amps["alpha_deg"], amps["beta_deg"])
    out = {}
    for d in (1, -1):
        idx = res.sweep(d)
        f = res.f_hz[idx]
        order = np.argsort(f)
        out[d] = np.interp(grid, f[order], env[idx][order])
    return out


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


def _compress(breaks: Sequence[float], levels: Sequence[float]) -> Schedule:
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


def _model_search(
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


# ---------------------------------------------------------------- closed-loop check ---------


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


def _read_csv(path: Path, cols: Sequence[str]) -> dict[str, np.ndarray]:
    with open(path) as fh:
        header = fh.readline().strip().split(",")
    missing = [c for c in cols if c not in header]
    if missing:
        raise ScheduleError(f"{path}: no column {missing[0]}")
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=[header.index(c) for c in cols])
    data = np.atleast_2d(data)
    return {c: data[:, k] for k, c in enumerate(cols)}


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
    constant speeds; results cached by the exact command line."""

    COLS = ("t_s", "speed_hz", "alpha_rad", "beta_rad")

    def __init__(
        self,
        exe: str | Path,
        protocol: SilProtocol | None = None,
        jobs: int = 1,
        workdir: str | Path | None = None,
        extra_args: Sequence[str] = (),
    ) -> None:
        self.exe = Path(exe)
        if not self.exe.is_file() or not os.access(self.exe, os.X_OK):
            raise ScheduleError(f"rig_sil not found or not executable: {self.exe}")
        self.protocol = protocol or SilProtocol()
        self.jobs = max(1, int(jobs))
        self._tmp = None if workdir else tempfile.TemporaryDirectory(prefix="sched_sil_")
        self.dir = Path(workdir) if workdir else Path(self._tmp.name)  # type: ignore[union-attr]
        self.dir.mkdir(parents=True, exist_ok=True)
        self.extra_args = list(extra_args)
        self._cache: dict[str, object] = {}
        self.runs = 0

    # -- plumbing ----------------------------------------------------------------------------
    def table_file(self, sched: Schedule) -> Path:
        text = sched.to_csv()
        path = self.dir / f"table_{hashlib.sha1(text.encode()).hexdigest()[:12]}.csv"
        if not path.exists():
            path.write_text(text)
        return path

    def _exec(self, args: list[str]) -> dict[str, np.ndarray]:
        key = hashlib.sha1("\0".join(args).encode()).hexdigest()[:16]
        out = self.dir / f"run_{key}.csv"
        cmd = [str(self.exe), *self.extra_args, *args, "--out", str(out)]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        try:
            if proc.returncode != 0:
                raise ScheduleError(f"{' '.join(cmd)}: exit {proc.returncode}: {proc.stderr}")
            if "0 rejected" not in proc.stderr and "--schedule" in args:
                raise ScheduleError(f"rig_sil rejected a table: {proc.stderr.strip()}")
            return _read_csv(out, self.COLS)
        finally:
            out.unlink(missing_ok=True)

    def _run_all(self, items: list[RunItem]) -> list[object]:
        uncached = {key: (args, fn) for key, args, fn in items if key not in self._cache}

        def one(run: tuple[list[str], Callable[..., object]]) -> object:
            args, fn = run
            return fn(self._exec(args))

        if uncached:
            with ThreadPoolExecutor(self.jobs) as ex:
                results = list(ex.map(one, uncached.values()))
            self.runs += len(uncached)
            self._cache.update(zip(uncached, results, strict=True))
        return [self._cache[key] for key, _, _ in items]

    def _common(self) -> list[str]:
        p = self.protocol
        return ["--config", p.config, "--seed", str(p.seed), "--rate-hz", str(p.rate_hz)]

    @staticmethod
    def _start(level: float) -> list[str]:
        # the rig at rest in equilibrium at `level`; the chambers hold it from the start
        return ["--temp-c", f"{level:g}", "--at", f"0.01:chambers:{level:g}:{level:g}"]

    def _tables(self, table: Schedule, steady: Schedule | None) -> list[str]:
        args = ["--schedule", str(self.table_file(table))]
        if steady is not None:
            args += ["--steady-schedule", str(self.table_file(steady))]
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


def _neighbours(s: Schedule, step: float, levels: Sequence[float], f_hi: float) -> list[Schedule]:
    """Tables one move away: a switch speed +-step, one entry's level to the next level up
    or down, or a different level at rest (an entry at RAMP_START_HZ keeps the ramp's)."""
    sp, lv = list(s.speed_hz), list(s.setpoint_degc)
    lvs = sorted(float(v) for v in levels)
    out: list[Schedule] = []

    def add(breaks: list[float], lvl: list[float]) -> None:
        try:
            out.append(_compress(breaks, lvl))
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


def _extrapolate(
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
        return _compress(speeds[1:], new_lv)
    except ScheduleError:
        return None


def _sil_refine(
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
                run(_neighbours(best, step, levels, f_hi))
                fresh = [tried[k] for k in tried if k not in before]
                if not fresh:
                    break
                cand, cres = min(fresh, key=lambda x: x[1].max_deg)
                if not better(cres, res):
                    break
                prev, best, res = best, cand, cres
                while len(tried) < limit:  # the same move again while it pays
                    nxt = _extrapolate(prev, best, levels, f_hi)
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
    pool, constant, n_eval = _model_search(
        responses, ramp, lv, thermal, max_segments, grid_hz, keep
    )
    model_sched = _compress(pool[0][1], pool[0][2])
    steady = steady_schedule(responses, lv)
    sched, report, notes = model_sched, None, []
    if sil is not None and (ramp.f0_hz != 0.0 or ramp.f1_hz <= 0.0):
        notes.append("rig_sil check skipped: it runs ramp-ups from rest only")
    elif sil is not None:
        seeds: list[Schedule] = []
        for _, b, lvl in pool:
            t = _compress(b, lvl)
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
                    v = _compress(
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
        sched, res, history = _sil_refine(sil, ramp, steady, seeds, lv, sil_budget)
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


# ---------------------------------------------------------------- CLI -----------------------


def _plot(plan: Plan, responses: ResponseSet, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = 4 if plan.sil is not None else 3
    fig, axes = plt.subplots(n, 1, figsize=(8, 3 * n), sharex=True)
    for k, t in enumerate(responses.temps_degc):
        axes[0].plot(responses.speed_hz, responses.amp_deg[k], lw=1, label=f"{t:g} degC")
    axes[0].set_ylabel("HB envelope [deg]")
    axes[0].legend(fontsize=7)
    ev = plan.evaluation
    axes[1].plot(ev.speed_hz, ev.setpoint_degc, "k-", label="set-point (ramp table)")
    axes[1].plot(ev.speed_hz, ev.air_degc, "b-", lw=1, label="air (model)")
    axes[1].plot(ev.speed_hz, ev.spring_degc, "r-", lw=1, label="spring (model)")
    if ev.magnet_degc is not None:
        axes[1].plot(ev.speed_hz, ev.magnet_degc, "m-", lw=1, label="magnets (model)")
    axes[1].plot(ev.speed_hz, plan.steady.at(ev.speed_hz), "k:", label="steady-state table")
    axes[1].set_ylabel("temperature [degC]")
    axes[1].legend(fontsize=7)
    axes[2].plot(ev.speed_hz, ev.envelope_deg, "k-", lw=1.5, label="scheduled")
    for t in plan.levels:
        e = evaluate_ramp(t, plan.ramp, responses, plan.thermal)
        axes[2].plot(e.speed_hz, e.envelope_deg, lw=0.8, label=f"constant {t:g} degC")
    axes[2].set_ylabel("model envelope [deg]")
    axes[2].legend(fontsize=7)
    r = plan.ramp
    title = (
        f"ramp {r.f0_hz:g}->{r.f1_hz:g} Hz in {r.duration_s:g} s; model: "
        f"{ev.max_envelope_deg:.3f} deg, {plan.margin_pct:.1f} % below its best constant"
    )
    if plan.sil is not None:
        s = plan.sil
        axes[3].plot(s.scheduled.speed_hz, s.scheduled.envelope_deg, "k-", lw=1.5,
                     label="scheduled")  # fmt: skip
        for t, res in s.constant.items():
            axes[3].plot(res.speed_hz, res.envelope_deg, lw=0.8, label=f"constant {t:g} degC")
        axes[3].set_ylabel("rig_sil envelope [deg]")
        axes[3].legend(fontsize=7)
        bt, bd = s.best_constant
        title += (
            f"\nrig_sil: {s.scheduled.max_deg:.3f} deg vs {bd:.3f} deg at {bt:g} degC "
            f"({s.margin_pct:.1f} % below)"
        )
    axes[-1].set_xlabel("speed [Hz]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _sil_doc(plan: Plan) -> dict[str, object]:
    s = plan.sil
    assert s is not None
    bt, bd = s.best_constant
    c357 = {k: v for k, v in s.constant.items() if k in (30.0, 50.0, 70.0)}
    b3 = min(c357, key=lambda k: c357[k].max_deg) if c357 else bt
    return {
        "rig_sil": s.rig_sil,
        "protocol": asdict(s.protocol),
        "runs": s.runs,
        "scheduled": {
            "max_envelope_deg": s.scheduled.max_deg,
            "at_hz": s.scheduled.speed_at_max_hz,
            "signal": s.scheduled.signal,
        },
        "constant": {
            f"{k:g}": {"max_envelope_deg": v.max_deg, "at_hz": v.speed_at_max_hz}
            for k, v in s.constant.items()
        },
        "best_constant_degc": bt,
        "best_constant_deg": bd,
        "margin_pct": s.margin_pct,
        "margin_vs_30_50_70_pct": 100.0 * (1.0 - s.scheduled.max_deg / s.constant[b3].max_deg)
        if c357
        else None,
        "model_table": s.model_table.to_rows(),
        "model_table_simulated_deg": s.model_table_deg,
        "tables_tried": [{"table": t.to_rows(), "max_envelope_deg": d} for t, d in s.tried],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m rig_host.schedule_planner",
        description="Plan a speed -> chamber set-point table from harmonic-balance responses "
        "at several SMA (and magnet) temperatures, the firmware's chamber shaping and the "
        "thermal lags; check and refine it in closed loop with rig_sil.",
    )
    ap.add_argument("--ramp-hz", default="0:20:25", help="F0:F1:SECONDS of the design ramp")
    ap.add_argument("--temps-c", default="30,40,50,60,70", help="candidate levels [degC]")
    ap.add_argument(
        "--magnet-temps-c", default="30,50,70",
        help="magnet temperatures of the HB grid ('' = magnets at the spring temperature)",
    )  # fmt: skip
    ap.add_argument("--out", required=True)
    ap.add_argument("--modulus-table", help="SMA complex-modulus CSV (default: plant's tool)")
    ap.add_argument("--fallback-bands", action="store_true", help="spec-band modulus (tests)")
    ap.add_argument("--max-segments", type=int, default=3, help="levels in the ramp table")
    ap.add_argument("--grid-hz", type=float, default=0.1, help="switch-speed search grid")
    ap.add_argument("--check-speeds-hz", default="", help="constant speeds to report (comma)")
    ap.add_argument(
        "--sil", default="auto",
        help="rig_sil for the closed-loop check: auto (build/rig_sil if built), none, or a path",
    )  # fmt: skip
    ap.add_argument("--sil-budget", type=int, default=60, help="rig_sil runs for the refinement")
    ap.add_argument("--jobs", type=int, default=2, help="rig_sil runs at a time")
    args = ap.parse_args(argv)
    from rig_host.harmonic_balance import find_modulus_table
    from rig_host.sma_modulus import ModulusTable, ModulusTableError

    try:
        f0, f1, dur = (float(v) for v in args.ramp_hz.split(":"))
        ramp = Ramp(f0, f1, dur)
        temps = [float(v) for v in args.temps_c.split(",") if v]
        mags = [float(v) for v in args.magnet_temps_c.split(",") if v]
        if not temps:
            raise ScheduleError("--temps-c is empty")
        if not 0.01 <= args.grid_hz <= 2.0 or not 1 <= args.max_segments <= MAX_ENTRIES:
            raise ScheduleError("need 0.01 <= --grid-hz <= 2 and 1 <= --max-segments <= 16")
        if not 0 <= args.sil_budget <= 1000 or not 1 <= args.jobs <= 16:
            raise ScheduleError("need 0 <= --sil-budget <= 1000 and 1 <= --jobs <= 16")
        checks = [float(v) for v in args.check_speeds_hz.split(",") if v]
        sil: SilRunner | None = None
        sil_note = ""
        if args.sil == "auto":
            exe = default_rig_sil()
            sil = SilRunner(exe, jobs=args.jobs) if exe else None
            sil_note = "" if exe else "rig_sil not built (make build/rig_sil): no closed-loop check"
        elif args.sil == "none":
            sil_note = "not run (--sil none)"
        else:
            sil = SilRunner(args.sil, jobs=args.jobs)
        if args.sil_budget == 0:
            sil, sil_note = None, "--sil-budget 0: no closed-loop check"
        out = Path(args.out)
        table = (
            ModulusTable.fallback_bands()
            if args.fallback_bands
            else find_modulus_table(args.modulus_table, out)
        )
        hi = max(abs(f0), abs(f1), 5.0)
        grid = np.arange(0.0, hi + 1e-9, 0.02)
        resp = ResponseSet.from_hb(
            temps, ramp.direction, grid, table, 1.0, max(hi, 15.0), magnet_temps_degc=mags
        )
        plan = plan_schedule(
            resp, ramp, temps, max_segments=args.max_segments, grid_hz=args.grid_hz, sil=sil,
            sil_budget=args.sil_budget,
        )  # fmt: skip
        sil_checks = (
            sil_constant_speed_checks(sil, plan.schedule, plan.steady, checks)
            if sil is not None and plan.sil is not None and checks
            else None
        )
    except (ValueError, ModulusTableError) as exc:
        print(f"schedule_planner: error: {exc}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    sim = plan.sil
    doc: dict[str, object] = {
        "tool": "rig_host.schedule_planner",
        "responses": resp.source,
        "ramp": asdict(ramp),
        "thermal": asdict(plan.thermal),
        "levels_degc": plan.levels,
        "magnet_temps_degc": mags,
        "schedule": plan.schedule.to_rows(),
        "steady_schedule": plan.steady.to_rows(),
        "model_schedule": plan.model_schedule.to_rows() if plan.model_schedule else None,
        "candidate_tables_simulated": plan.evaluations,
        # the model's (quasi-static HB) predictions for the table above
        "max_envelope_deg": {
            "scheduled": plan.evaluation.max_envelope_deg,
            "steady_table_on_the_ramp": evaluate_ramp(
                plan.steady, ramp, resp, plan.thermal
            ).max_envelope_deg,
            **{f"constant_{k:g}C": v for k, v in plan.constant.items()},
        },
        "margin_below_best_constant_pct": plan.margin_pct,
        # rig_sil's measurement (closed loop, firmware + plant) when it ran
        "simulated_max_envelope_deg": {
            "scheduled": sim.scheduled.max_deg,
            **{f"constant_{k:g}C": v.max_deg for k, v in sim.constant.items()},
        }
        if sim
        else None,
        "simulated_margin_below_best_constant_pct": sim.margin_pct if sim else None,
        "sil": _sil_doc(plan) if sim else {"status": sil_note or "; ".join(plan.notes)},
        "constant_speed_checks": {
            "ramp_table": constant_speed_regret(plan.schedule, resp, checks, temps),
            "steady_table": constant_speed_regret(plan.steady, resp, checks, temps),
            "sil": sil_checks,
        },
    }
    (out / "schedule.json").write_text(json.dumps(doc, indent=1))
    (out / "schedule.csv").write_text(plan.schedule.to_csv())
    (out / "steady_schedule.csv").write_text(plan.steady.to_csv())
    _plot(plan, resp, out / "schedule.png")
    best_t, best_a = plan.best_constant
    msg = (
        f"schedule {plan.schedule.describe()}; model: max envelope "
        f"{plan.evaluation.max_envelope_deg:.3f} deg vs best constant {best_a:.3f} deg at "
        f"{best_t:g} degC ({plan.margin_pct:.1f} %)"
    )
    if sim:
        bt, bd = sim.best_constant
        msg += (
            f"; rig_sil: {sim.scheduled.max_deg:.3f} deg vs best constant {bd:.3f} deg at "
            f"{bt:g} degC ({sim.margin_pct:.1f} %, {sim.runs} runs)"
        )
    else:
        msg += f" [{sil_note or '; '.join(plan.notes)}]"
    print(msg)
    if sil_checks:
        worst = max(sil_checks, key=lambda c: float(c["regret_pct"]))  # type: ignore[arg-type]
        print(
            f"constant speeds (rig_sil): worst regret {float(worst['regret_pct']):+.1f} % at "  # type: ignore[arg-type]
            f"{worst['speed_hz']:g} Hz"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
