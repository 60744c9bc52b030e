"""Chamber air, spring and magnet temperatures as the firmware moves them (the replica of
firmware/core/chamber.h's fast mode and the plant's lags)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rig_host.schedule_planner.table import ScheduleError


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
