"""Frequency responses A(T_spring, T_magnet, f) from the harmonic balance, interpolated."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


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
