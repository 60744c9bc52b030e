"""Plain NumPy implementation of the hil_plant equations, for the speed comparison of
`make bench-plant` (and as an independent cross-check of the C code).

Same model as hil_plant/src (eq. 21 of Enemark & Santos 2016 with the cubic PMB forces, the
exact four-spring geometry of eqs. 16-17, the reduced Bouc-Wen SMA law, penalty contact),
same RK4 at the same step, for the open-loop scenario of the paper's simulations:
prescribed constant speed and constant, prescribed air temperature (the spring and magnet
temperatures then stay at their initial value, as they do in the C plant). Parameters come
from `hil_plant_sim --dump-params`, so both run the same numbers.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

# stretching direction a and lateral direction l of the -X, +X, -Y, +Y springs
FACE_A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
FACE_L = np.array([[0.0, 1.0], [0.0, 1.0], [1.0, 0.0], [1.0, 0.0]])


def load_params(sim: Path, config: str, params_file: Path | None = None) -> dict[str, float]:
    cmd = [str(sim), "--config", config, "--dump-params"]
    if params_file is not None:
        cmd += ["--params", str(params_file)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    params: dict[str, float] = {}
    for line in out.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            key, value = (s.strip() for s in line.split("=", 1))
            params[key] = float(value)
    return params


class NumpyPlant:
    """State x = [alpha, beta, x, y, their rates, theta, omega, z_-x, z_+x, z_-y, z_+y,
    y2_-x, y2_+x, y2_-y, y2_+y] (z, y2: the SMA law's narrow and wide hysteretic elements)."""

    def __init__(self, p: dict[str, float], temp_c: float, speed_hz: float) -> None:
        self.p = p
        self.dt = p["physics_dt_s"]
        s = (1.0 - p["mag_remanence_coef_1_K"] * (temp_c - p["mag_ref_degc"])) ** 2
        self.k1, self.k2 = p["k1_N_m"], p["k2_N_m"] * s
        self.kap1, self.kap2 = p["kappa1_N_m3"], p["kappa2_N_m3"] * s
        self.fz1, self.fz2 = p["fz1_N"], p["fz2_N"] * s
        self.M = np.array([p["It_kg_m2"], p["It_kg_m2"], p["m1_kg"] + p["m2_kg"], p["m2_kg"]])
        self.K = self._stiffness(self.k2, self.fz2)
        K25 = self._stiffness(p["k2_N_m"], p["fz2_N"])
        self.C = p["ck_s"] * (K25 + np.diag([0, 0, p["ck_Kst_N_m"], p["ck_Kst_N_m"]]))
        self.C += p["cm_1_s"] * np.diag(self.M)
        self.sma = p["spring_model"] == 1.0
        self.coef = self._sma_coef(temp_c)
        self.x = np.zeros(18)
        self.x[:4] = self._equilibrium(temp_c)
        self.x[9] = 2 * np.pi * speed_hz

    def _stiffness(self, k2: float, fz2: float) -> np.ndarray:
        p = self.p
        l1, l2, k1 = p["l1_m"], p["l2_m"], p["k1_N_m"]
        kK = (
            (p["kc_N_m_rad"] - p["lg_m"] * p["mr_kg"] * p["g_m_s2"] + p["fz1_N"] * l1 + fz2 * l2)
            + k1 * l1**2
            + k2 * l2**2
        )
        return np.array(
            [
                [kK, 0, -k1 * l1 - k2 * l2, 0],
                [0, kK, 0, -k2 * l2],
                [-k1 * l1 - k2 * l2, 0, p["kb1_N_m"] + k1 + k2, 0],
                [0, -k2 * l2, 0, p["kb2_N_m"] + k2],
            ]
        )

    def _sma_coef(self, T: float) -> tuple[float, float, float, float, float, float]:
        p = self.p
        nodes = [p["sma_T_lo_degc"], p["sma_T_mid_degc"], p["sma_T_hi_degc"]]

        def at(name: str, unit: str) -> float:
            vals = [p[f"sma_{name}_{n}_{unit}"] for n in ("lo", "mid", "hi")]
            return float(np.interp(T, nodes, vals))

        F0, kb = at("F0", "N"), at("kb", "N_m")
        kh, zs, zs2 = at("kh", "N_m"), at("zs", "N"), at("zs2", "N")
        ksoft = at("ksoft", "N_m")
        u0, lam = p["sma_u0_m"], p["sma_lambda_m"]
        E = np.exp(-u0 / lam)
        D = (F0 - kb * u0) / ((1 - E) - u0 * E / lam)
        return kb - D * E / lam, D, kh, zs, zs2, ksoft

    def _soft(self, ksoft: float, u: np.ndarray) -> np.ndarray:
        """Lossless softening about u0: ksoft d / sqrt(1 + (d / usoft)^2), d = u - u0."""
        if ksoft == 0.0:
            return np.zeros_like(u)
        d = u - self.p["sma_u0_m"]
        return ksoft * d / np.sqrt(1.0 + (d / self.p["sma_usoft_m"]) ** 2)

    def _lateral_stiffness(self) -> float:
        p = self.p
        hp, u = p["spring_hp_m"], p["spring_hp_m"] - p["spring_h0_m"]
        if self.sma:
            kinf, D, kh, _, zs2, ksoft = self.coef
            lam = p["sma_lambda_m"]
            F0 = kinf * u + D * (1 - np.exp(-u / lam))  # u = u0: no softening force at rest
            K = kinf + D / lam * np.exp(-u / lam) + kh + zs2 / p["sma_uy2_m"] + ksoft
        else:
            F0 = p["steel_Ft0_N"] + p["steel_Kt_N_m"] * u
            K = p["steel_Kt_N_m"]
        return 2 * (K + F0 / hp * (1 + self._cs(np.array([hp]))[0]))

    def _equilibrium(self, temp_c: float) -> np.ndarray:
        p = self.p
        K = self.K.copy()
        klat = self._lateral_stiffness()
        K[2, 2] += klat
        K[3, 3] += klat
        e1, e2, f1, f2 = p["e1_m"], p["e2_m"], p["phi1_rad"], p["phi2_rad"]
        l1, l2 = p["l1_m"], p["l2_m"]
        b = np.array(
            [
                -(self.k1 * l1 + self.fz1) * e1 * np.cos(f1)
                - (self.k2 * l2 + self.fz2) * e2 * np.cos(f2),
                -(self.k1 * l1 + self.fz1) * e1 * np.sin(f1)
                - (self.k2 * l2 + self.fz2) * e2 * np.sin(f2),
                self.k1 * e1 * np.cos(f1) + self.k2 * e2 * np.cos(f2),
                self.k2 * e2 * np.sin(f2),
            ]
        )
        return np.linalg.solve(K, b)

    def _cs(self, h: np.ndarray) -> np.ndarray:
        hr = h / self.p["spring_r_m"]
        e = np.exp(0.8 * hr)
        return 1.0 / (0.55 * hr * (e + 1) / (e - 1) - 1)

    def _contact(
        self, xr: float, yr: float, vx: float, vy: float, om: float
    ) -> tuple[float, float, float]:
        p = self.p
        r = np.hypot(xr, yr)
        cl = p["contact_clearance_m"]
        if r <= cl:
            return 0.0, 0.0, 0.0
        nx, ny = xr / r, yr / r
        fn = max(0.0, p["contact_k_N_m"] * (r - cl) + p["contact_c_N_s_m"] * (vx * nx + vy * ny))
        vt = -vx * ny + vy * nx + om * p["shaft_radius_m"]
        ft = -p["contact_mu"] * fn * np.tanh(vt / p["contact_v_eps_m_s"])
        return -fn * nx - ft * ny, -fn * ny + ft * nx, p["shaft_radius_m"] * ft

    def deriv(self, x: np.ndarray) -> np.ndarray:
        p = self.p
        q, qd = x[:4], x[4:8]
        th, om = x[8], x[9]
        z = x[10:14]
        y2 = x[14:18]
        l1, l2, e1, e2 = p["l1_m"], p["l2_m"], p["e1_m"], p["e2_m"]
        c1, s1 = np.cos(th + p["phi1_rad"]), np.sin(th + p["phi1_rad"])
        c2, s2 = np.cos(th + p["phi2_rad"]), np.sin(th + p["phi2_rad"])
        cu, su = np.cos(th + p["phi_u_rad"]), np.sin(th + p["phi_u_rad"])
        xa, ya = l1 * q[0] + e1 * c1 - q[2], l1 * q[1] + e1 * s1
        xb, yb = l2 * q[0] + e2 * c2 - q[2], l2 * q[1] + e2 * s2 - q[3]
        ra, rb = xa * xa + ya * ya, xb * xb + yb * yb
        fa_x, fa_y, _ = self._contact(
            xa, ya, l1 * qd[0] - e1 * s1 * om - qd[2], l1 * qd[1] + e1 * c1 * om, om
        )
        fb_x, fb_y, _ = self._contact(
            xb, yb, l2 * qd[0] - e2 * s2 * om - qd[2], l2 * qd[1] + e2 * c2 * om - qd[3], om
        )
        # springs, all four at once
        d = q[2:4]
        v = qd[2:4]
        s = p["spring_hp_m"] + FACE_A @ d
        w = FACE_L @ d
        h = np.sqrt(s * s + w * w)
        hd = (s * (FACE_A @ v) + w * (FACE_L @ v)) / h
        u = h - p["spring_h0_m"]
        phi = np.arctan(w / s)
        zdot = np.zeros(4)
        y2dot = np.zeros(4)
        if self.sma:
            kinf, D, kh, zs, zs2, ksoft = self.coef
            lam = p["sma_lambda_m"]
            N = np.where(u < 0, (kinf + D / lam) * u, kinf * u + D * (1 - np.exp(-u / lam)))
            N = N + self._soft(ksoft, u) + z + zs2 * y2
            rn = (np.abs(z) / zs) ** p["sma_bw_n"]
            beta = p["sma_bw_beta"]
            zdot = kh * hd * (1 - rn * (beta * np.sign(z * hd) + 1 - beta))
            rn2 = np.abs(y2) ** p["sma_bw2_n"]
            y2dot = hd / p["sma_uy2_m"] * (1 - rn2 * (beta * np.sign(y2 * hd) + 1 - beta))
        else:
            Kt = np.where(u >= 0, p["steel_Kt_N_m"], p["spring_Ksolid_N_m"])
            N = p["steel_Ft0_N"] + Kt * u
        S = phi * N * self._cs(h)
        fa = -(N * s / h - S * w / h)
        fl = -(N * w / h + S * s / h)
        fs = FACE_A.T @ fa + FACE_L.T @ fl
        ui, om2 = p["u_imb_kg_m2"], om * om
        k1, k2, kap1, kap2, fz1, fz2 = self.k1, self.k2, self.kap1, self.kap2, self.fz1, self.fz2
        f = np.array(
            [
                ui * om2 * cu
                - (k1 * l1 + fz1) * e1 * c1
                - (k2 * l2 + fz2) * e2 * c2
                - kap1 * l1 * xa * ra
                - kap2 * l2 * xb * rb
                + l1 * fa_x
                + l2 * fb_x
                - p["Ip_kg_m2"] * om * qd[1],
                ui * om2 * su
                - (k1 * l1 + fz1) * e1 * s1
                - (k2 * l2 + fz2) * e2 * s2
                - kap1 * l1 * ya * ra
                - kap2 * l2 * yb * rb
                + l1 * fa_y
                + l2 * fb_y
                + p["Ip_kg_m2"] * om * qd[0],
                k1 * e1 * c1 + k2 * e2 * c2 + kap1 * xa * ra + kap2 * xb * rb + fs[0] - fa_x - fb_x,
                k2 * e2 * s2 + kap2 * yb * rb + fs[1] - fb_y,
            ]
        )
        qdd = (f - self.K @ q - self.C @ qd) / self.M
        return np.concatenate([qd, qdd, [om, 0.0], zdot, y2dot])

    def step(self) -> None:
        x, dt = self.x, self.dt
        k1 = self.deriv(x)
        k2 = self.deriv(x + 0.5 * dt * k1)
        k3 = self.deriv(x + 0.5 * dt * k2)
        k4 = self.deriv(x + dt * k3)
        self.x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
