"""Harmonic balance of the rotor/housing model with pseudo-arclength continuation over speed.

The paper (Enemark & Santos, J. Sound Vib. 369 (2016) 29-49, section 5.1) computes the steady
imbalance response of its 4-DOF model, eq. 21, in the frequency domain: every coordinate is
approximated by its fundamental (synchronous) harmonic q(t) = qc cos(theta) + qs sin(theta),
theta = Omega t, Omega = 2 pi f the shaft speed, and the equations of motion are balanced on
cos(theta) and sin(theta).  This module does the same:

* linear part: (K - Omega^2 M) qc + Omega (C + Omega G) qs = Fc and the sin twin, with the
  gyroscopic matrix G, the linear magnetic stiffness K (upper bearing scaled to the magnet
  temperature), C = cm M + ck (K + diag(0, 0, Kst, Kst)) at 25 degC, and the imbalance and
  PMB-eccentricity forcing of eq. 23;
* cubic PMB forces -kappa r |r|^2 on the relative shaft-bearing vectors (xa, ya), (xb, yb)
  of eqs. 24-26 through their exact first-harmonic describing function for an elliptic orbit
  r = P cos(theta) + Q sin(theta): fundamental of r|r|^2 = [P S0 + (P Sc + Q Ss)/2] cos +
  [Q S0 + (P Ss - Q Sc)/2] sin with S0 = (|P|^2 + |Q|^2)/2, Sc = (|P|^2 - |Q|^2)/2, Ss = P.Q;
* springs: steel -- the linear lateral stiffness of eq. 18 (4024 N/m) in each direction; SMA --
  along X the +-X springs act axially through their complex modulus 2 ks (1 + i eta) at the
  housing's x amplitude, and the +-Y springs swing sideways with 2 Fs0/hp (1 + cs), Fs0 at
  their own (y) amplitude; the same with X and Y swapped.  (Fs0, ks, eta) come from a table
  of the plant's SMA law, see rig_host.sma_modulus.

Unknowns are scaled (angles x100, displacements x1000, i.e. units of 10 mrad and mm) and the
speed f [Hz] is the continuation parameter.  Stability: sign of det dR/dz (fold criterion,
see rig_host.continuation) plus the eigenvalues of the fundamental-harmonic Hill problem
Mh z'' + Dh z' + J z = 0 (slowly modulated qc, qs), reported as `hill_max_real`.

CLI:  python -m rig_host.harmonic_balance --config steel|sma --temp-degc T --out DIR
writes DIR/hb_<config>_<T>C.json and .png.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from rig_host.continuation import (
    Branch,
    ContinuationError,
    continue_branch,
    jacobian,
    newton_fixed_lam,
    sweep_indices,
)
from rig_host.errors import RigRuntimeError
from rig_host.rig_params import (
    SMA_SPRING,
    RigParams,
    linear_modes_hz,
    modal_damping,
    sma_lateral_transverse_stiffness_n_m,
)
from rig_host.sma_modulus import ModulusTable, ModulusTableError

SCALE = np.array([100.0, 100.0, 1000.0, 1000.0] * 2)  # z_scaled = SCALE * z_physical
RAD2DEG = 180.0 / math.pi
HILL_UNSTABLE_1_S = 1e-6  # a Hill exponent with real part above this is growing [1/s]
# The plant's complex-modulus tool (hil_plant/tools/hil_plant_sma_modulus.c) and the grid
# the CLI measures with it when no table is given.
MODULUS_TOOL = "build/hil_plant_sma_modulus"
MODULUS_GRID = (
    ("--temps-degc", "25,30,35,40,45,50,55,60,65,70,75"),
    ("--amps-mm", "0.05,0.1,0.2,0.35,0.5,0.75,1,1.25,1.5,1.75,2,2.5,3,4,5"),
    ("--freqs-hz", "5,10,15"),
)
REPO_ROOT = Path(__file__).resolve().parents[3]


def cubic_fundamental(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fundamental harmonic of r |r|^2 for the orbit r = p cos(theta) + q sin(theta).

    p, q: (..., 2) vectors.  Returns (nc, ns) with r|r|^2 ~ nc cos(theta) + ns sin(theta):
    |r|^2 = S0 + Sc cos 2theta + Ss sin 2theta, and the products with cos/sin theta keep
    half of the 2theta terms.  Exact (the dropped part is the 3rd harmonic).
    """
    pp = np.sum(p * p, axis=-1, keepdims=True)
    qq = np.sum(q * q, axis=-1, keepdims=True)
    pq = np.sum(p * q, axis=-1, keepdims=True)
    s0, sc = 0.5 * (pp + qq), 0.5 * (pp - qq)
    return p * s0 + 0.5 * (p * sc + q * pq), q * s0 + 0.5 * (p * pq - q * sc)


class HBError(RigRuntimeError, RuntimeError):
    """Bad configuration or a failed solve."""


@dataclass
class RotorHB:
    """Harmonic-balance residual of eq. 21 at one air/spring/magnet temperature."""

    params: RigParams
    config: str  # "steel" or "sma"
    temp_c: float
    modulus: ModulusTable | None = None
    forcing_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.config not in ("steel", "sma"):
            raise HBError(f"config must be 'steel' or 'sma', not {self.config!r}")
        if self.config == "sma" and self.modulus is None:
            raise HBError("the SMA configuration needs a complex-modulus table")
        p = self.params.at_magnet_temp(self.temp_c)
        self.p = p
        self.m = p.mass_matrix()
        self.g = p.gyro_matrix()
        self.k = p.stiffness_matrix()
        self.c = self.params.damping_matrix()  # C stays at its 25 degC value
        if self.config == "steel":
            kst = self.params.steel_lateral_stiffness_n_m()
            self.k = self.k + np.diag([0.0, 0.0, kst, kst])
        self.cs_sma = SMA_SPRING.shear_coefficient()

    # -- forcing ---------------------------------------------------------------------------
    def forcing(self, f_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Fc, Fs) of the imbalance and eccentricity forcing, each of shape (k, 4)."""
        p = self.p
        w2 = (2.0 * math.pi * np.asarray(f_hz, dtype=float)) ** 2
        fc = np.zeros((w2.size, 4))
        fs = np.zeros((w2.size, 4))
        ua = p.u_imb_kg_m2 * w2.ravel()
        e1a = (p.k1_N_m * p.l1_m + p.fz1_N) * p.e1_m
        e2a = (p.k2_N_m * p.l2_m + p.fz2_N) * p.e2_m
        c_u, s_u = math.cos(p.phi_u_rad), math.sin(p.phi_u_rad)
        c1, s1 = math.cos(p.phi1_rad), math.sin(p.phi1_rad)
        c2, s2 = math.cos(p.phi2_rad), math.sin(p.phi2_rad)
        # cos(theta + phi) = cos(phi) cos(theta) - sin(phi) sin(theta)
        # sin(theta + phi) = sin(phi) cos(theta) + cos(phi) sin(theta)
        fc[:, 0] = ua * c_u - e1a * c1 - e2a * c2
        fs[:, 0] = -ua * s_u + e1a * s1 + e2a * s2
        fc[:, 1] = ua * s_u - e1a * s1 - e2a * s2
        fs[:, 1] = ua * c_u - e1a * c1 - e2a * c2
        fc[:, 2] = p.k1_N_m * p.e1_m * c1 + p.k2_N_m * p.e2_m * c2
        fs[:, 2] = -p.k1_N_m * p.e1_m * s1 - p.k2_N_m * p.e2_m * s2
        fc[:, 3] = p.k2_N_m * p.e2_m * s2
        fs[:, 3] = p.k2_N_m * p.e2_m * c2
        return fc * self.forcing_scale, fs * self.forcing_scale

    # -- relative bearing orbits --------------------------------------------------------------
    def bearing_orbits(
        self, qc: np.ndarray, qs: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(Pa, Qa, Pb, Qb): cos/sin vectors of (xa, ya) and (xb, yb), each (k, 2) [m]."""
        p = self.p
        c1, s1 = math.cos(p.phi1_rad), math.sin(p.phi1_rad)
        c2, s2 = math.cos(p.phi2_rad), math.sin(p.phi2_rad)
        e1 = p.e1_m * self.forcing_scale
        e2 = p.e2_m * self.forcing_scale
        al_c, be_c, x_c, y_c = qc.T
        al_s, be_s, x_s, y_s = qs.T
        pa = np.stack([p.l1_m * al_c + e1 * c1 - x_c, p.l1_m * be_c + e1 * s1], axis=-1)
        qa = np.stack([p.l1_m * al_s - e1 * s1 - x_s, p.l1_m * be_s + e1 * c1], axis=-1)
        pb = np.stack([p.l2_m * al_c + e2 * c2 - x_c, p.l2_m * be_c + e2 * s2 - y_c], axis=-1)
        qb = np.stack([p.l2_m * al_s - e2 * s2 - x_s, p.l2_m * be_s + e2 * c2 - y_s], axis=-1)
        return pa, qa, pb, qb

    # -- springs -----------------------------------------------------------------------------
    def spring_complex_stiffness(
        self, qc: np.ndarray, qs: np.ndarray, f_hz: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(k_re, k_im) of shape (k, 2) for the x and y housing directions [N/m]."""
        if self.config == "steel" or self.modulus is None:
            z = np.zeros((qc.shape[0], 2))
            return z, z
        ax = np.hypot(qc[:, 2], qs[:, 2])
        ay = np.hypot(qc[:, 3], qs[:, 3])
        n = ax.shape[0]
        f2 = np.concatenate([np.broadcast_to(f_hz, ax.shape), np.broadcast_to(f_hz, ay.shape)])
        fs0, ks, eta = self.modulus.lookup(self.temp_c, np.concatenate([ax, ay]), f2)
        fs0_x, ks_x, eta_x = fs0[:n], ks[:n], eta[:n]
        fs0_y, ks_y, eta_y = fs0[n:], ks[n:], eta[n:]
        kt = sma_lateral_transverse_stiffness_n_m
        k_re = np.stack([2.0 * ks_x + kt(fs0_y), 2.0 * ks_y + kt(fs0_x)], axis=-1)
        k_im = np.stack([2.0 * ks_x * eta_x, 2.0 * ks_y * eta_y], axis=-1)
        return k_re, k_im

    # -- residual ----------------------------------------------------------------------------
    def residual(self, y: np.ndarray) -> np.ndarray:
        """R(y) for y of shape (k, 9) = (scaled qc, scaled qs, f_hz); returns (k, 8) [N, N m]."""
        y = np.atleast_2d(y)
        z = y[:, :8] / SCALE
        f = y[:, 8]
        qc, qs = z[:, :4], z[:, 4:]
        w = 2.0 * math.pi * f
        a = self.k[None] - (w**2)[:, None, None] * self.m[None]
        b = w[:, None, None] * (self.c[None] + w[:, None, None] * self.g[None])
        rc = np.einsum("kij,kj->ki", a, qc) + np.einsum("kij,kj->ki", b, qs)
        rs = np.einsum("kij,kj->ki", a, qs) - np.einsum("kij,kj->ki", b, qc)
        fc, fs = self.forcing(f)
        rc -= fc
        rs -= fs
        # Cubic PMB forces (describing function of r |r|^2 on each bearing's relative orbit).
        p = self.p
        pa, qa, pb, qb = self.bearing_orbits(qc, qs)
        for kap, lev, pv, qv, dofs in (
            (p.kappa1_N_m3, p.l1_m, pa, qa, (2, None)),
            (p.kappa2_N_m3, p.l2_m, pb, qb, (2, 3)),
        ):
            if kap == 0.0:
                continue
            nc, ns = cubic_fundamental(pv, qv)
            nc *= kap  # + kappa r|r|^2 (the force on the shaft is minus this)
            ns *= kap
            # f_nl = {-l nx, -l ny, nx, ny(upper only)}; residual gets -f_nl.
            rc[:, 0] += lev * nc[:, 0]
            rc[:, 1] += lev * nc[:, 1]
            rs[:, 0] += lev * ns[:, 0]
            rs[:, 1] += lev * ns[:, 1]
            rc[:, 2] -= nc[:, 0]
            rs[:, 2] -= ns[:, 0]
            if dofs[1] is not None:
                rc[:, 3] -= nc[:, 1]
                rs[:, 3] -= ns[:, 1]
        # Springs (SMA complex stiffness; steel is already in K).
        k_re, k_im = self.spring_complex_stiffness(qc, qs, f)
        xy_c, xy_s = qc[:, 2:], qs[:, 2:]
        rc[:, 2:] += k_re * xy_c + k_im * xy_s
        rs[:, 2:] += k_re * xy_s - k_im * xy_c
        return np.concatenate([rc, rs], axis=1)

    # -- helpers -------------------------------------------------------------------------------
    def linear_stiffness_small_amplitude(self) -> float:
        """Lateral spring stiffness [N/m] of the linearised model (SMA at A -> 0, f = 10 Hz)."""
        if self.config == "steel":
            return 0.0  # already in self.k
        assert self.modulus is not None
        fs0, ks, _ = self.modulus.lookup(self.temp_c, np.array([0.0]), np.array([10.0]))
        return float(2.0 * ks[0] + sma_lateral_transverse_stiffness_n_m(float(fs0[0])))

    def linear_guess(self, f_hz: float) -> np.ndarray:
        """Scaled solution of the linearised equations (no cubic terms) at f_hz."""
        w = 2.0 * math.pi * f_hz
        kspr = self.linear_stiffness_small_amplitude()
        k = self.k + np.diag([0.0, 0.0, kspr, kspr])
        a = k - w**2 * self.m
        b = w * (self.c + w * self.g)
        big = np.block([[a, b], [-b, a]])
        fc, fs = self.forcing(np.array([f_hz]))
        z = np.linalg.solve(big, np.concatenate([fc[0], fs[0]]))
        return np.concatenate([z * SCALE, [f_hz]])

    def hill_exponents(self, y: np.ndarray) -> np.ndarray:
        """Eigenvalues of Mh z'' + Dh z' + J z = 0 for slowly modulated (qc, qs) at y [1/s]."""
        _, jac = jacobian(self.residual, y)
        js = jac[:, :8]  # dR/dz_scaled
        w = 2.0 * math.pi * y[8]
        cg = self.c + w * self.g
        # The springs' loss k_im acts in the slow flow as the equivalent viscous damper
        # k_im / Omega (same fundamental-harmonic force); a hysteretic term left only in J
        # would be a circulatory force and give spurious growing exponents.
        z = y[:8] / SCALE
        _, k_im = self.spring_complex_stiffness(z[None, :4], z[None, 4:], y[None, 8])
        cg = cg + np.diag([0.0, 0.0, k_im[0, 0] / w, k_im[0, 1] / w])
        z4 = np.zeros((4, 4))
        mh = np.block([[self.m, z4], [z4, self.m]]) / SCALE[None, :]
        dh = np.block([[cg, 2.0 * w * self.m], [-2.0 * w * self.m, cg]]) / SCALE[None, :]
        minv = np.linalg.inv(mh)
        a = np.zeros((16, 16))
        a[:8, 8:] = np.eye(8)
        a[8:, :8] = -minv @ js
        a[8:, 8:] = -minv @ dh
        return np.linalg.eigvals(a)


@dataclass
class HBResult:
    """A solved frequency response (physical units) with its branch bookkeeping."""

    model: RotorHB
    branch: Branch
    seconds: float  # wall time of the continuation (without the Hill check)
    hill_max_real_1_s: np.ndarray | None = None  # largest Hill exponent real part per point

    @property
    def stable(self) -> np.ndarray:
        """Hill-exponent stability where computed, else the det (fold) criterion."""
        if self.hill_max_real_1_s is not None:
            return self.hill_max_real_1_s < HILL_UNSTABLE_1_S
        return self.branch.stable

    def z_physical(self) -> np.ndarray:
        return self.branch.y[:, :8] / SCALE

    @property
    def f_hz(self) -> np.ndarray:
        return self.branch.y[:, 8]

    def amplitudes(self) -> dict[str, np.ndarray]:
        """Fundamental-harmonic amplitudes along the branch."""
        z = self.z_physical()
        qc, qs = z[:, :4], z[:, 4:]
        amp = np.hypot(qc, qs)
        pa, qa, pb, qb = self.model.bearing_orbits(qc, qs)
        return {
            "alpha_deg": amp[:, 0] * RAD2DEG,
            "beta_deg": amp[:, 1] * RAD2DEG,
            "x_mm": amp[:, 2] * 1e3,
            "y_mm": amp[:, 3] * 1e3,
            "rel_a_max_mm": _ellipse_major(pa, qa) * 1e3,
            "rel_b_max_mm": _ellipse_major(pb, qb) * 1e3,
        }

    def points_outside_table(self) -> int:
        """Branch points whose x or y amplitude, speed or temperature is beyond the table."""
        mod = self.model.modulus
        if mod is None or self.model.config != "sma":
            return 0
        z = self.z_physical()
        ax = np.hypot(z[:, 2], z[:, 6])
        ay = np.hypot(z[:, 3], z[:, 7])
        t = self.model.temp_c
        return int(np.count_nonzero(mod.outside(t, ax, self.f_hz) | mod.outside(t, ay, self.f_hz)))

    def solutions_at(self, f_hz: float) -> list[dict[str, float]]:
        """Every solution on the branch at speed f_hz (co-existing states inside a fold),
        Newton-corrected from the branch, in branch order, with amplitudes and stability."""
        f = self.f_hz
        out: list[dict[str, float]] = []
        for i in range(len(f) - 1):
            if (f[i] - f_hz) * (f[i + 1] - f_hz) > 0.0 or f[i] == f[i + 1]:
                continue
            if i > 0 and f[i] == f_hz:
                continue  # counted with the previous interval
            w = (f_hz - f[i]) / (f[i + 1] - f[i])
            guess = self.branch.y[i] + w * (self.branch.y[i + 1] - self.branch.y[i])
            guess[8] = f_hz
            y, _ = newton_fixed_lam(self.model.residual, guess)
            z = y[:8] / SCALE
            hill_max = float(np.max(self.model.hill_exponents(y).real))
            out.append(
                {
                    "index": float(i),
                    "alpha_deg": math.hypot(z[0], z[4]) * RAD2DEG,
                    "beta_deg": math.hypot(z[1], z[5]) * RAD2DEG,
                    "hill_max_real_1_s": hill_max,
                    "stable": float(hill_max < HILL_UNSTABLE_1_S),
                }
            )
        return out

    def sweep(self, direction: int) -> np.ndarray:
        """Branch indices a quasi-static up (+1) or down (-1) sweep visits (stable points)."""
        return sweep_indices(self.f_hz, direction, self.stable)

    def peaks(self, split_hz: float = 10.0) -> dict[str, dict[str, dict[str, float]]]:
        """Table-3 style peaks (mode 1 alpha, 2 beta below split_hz; 3 beta, 4 alpha above)."""
        amp = self.amplitudes()
        out: dict[str, dict[str, dict[str, float]]] = {}
        for name, direction in (("up", 1), ("down", -1)):
            idx = self.sweep(direction)
            f = self.f_hz[idx]
            res: dict[str, dict[str, float]] = {}
            for mode, key, lo, hi in (
                ("mode1", "alpha_deg", -math.inf, split_hz),
                ("mode2", "beta_deg", -math.inf, split_hz),
                ("mode3", "beta_deg", split_hz, math.inf),
                ("mode4", "alpha_deg", split_hz, math.inf),
            ):
                sel = (f >= lo) & (f < hi)
                if not np.any(sel):
                    continue
                a = amp[key][idx][sel]
                j = int(np.argmax(a))
                res[mode] = {"amp_deg": float(a[j]), "f_hz": float(f[sel][j])}
            out[name] = res
        return out


def _ellipse_major(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Largest radius of the orbit p cos + q sin (semi-major axis)."""
    pp = np.sum(p * p, axis=-1)
    qq = np.sum(q * q, axis=-1)
    pq = np.sum(p * q, axis=-1)
    return np.sqrt(0.5 * (pp + qq) + np.sqrt(0.25 * (pp - qq) ** 2 + pq**2))


def solve_response(
    model: RotorHB,
    f_start_hz: float = 5.0,
    f_end_hz: float = 15.0,
    *,
    step: float = 0.05,
    step_max: float = 0.15,
    max_points: int = 20000,
    hill: bool = True,
) -> HBResult:
    """Continue the synchronous response from f_start_hz to f_end_hz.

    With hill=True the Hill exponents of every point are computed after the continuation (not
    included in `seconds`).
    """
    t0 = time.perf_counter()
    y0, _ = newton_fixed_lam(model.residual, model.linear_guess(f_start_hz))
    branch = continue_branch(
        model.residual, y0, f_end_hz, step=step, step_max=step_max, max_points=max_points
    )
    result = HBResult(model=model, branch=branch, seconds=time.perf_counter() - t0)
    if hill:
        result.hill_max_real_1_s = np.array(
            [np.max(model.hill_exponents(y).real) for y in branch.y]
        )
    return result


# -- the command line ------------------------------------------------------------------------
def find_modulus_table(explicit: str | None, out_dir: Path) -> ModulusTable:
    """The table given, else one measured now with the plant's tool (written to out_dir)."""
    if explicit:
        return ModulusTable.from_csv(explicit)
    for tool in (Path(MODULUS_TOOL), REPO_ROOT / MODULUS_TOOL):
        if tool.is_file():
            out_dir.mkdir(parents=True, exist_ok=True)
            csv_path = out_dir / "sma_modulus.csv"
            cmd = [str(tool), *(x for pair in MODULUS_GRID for x in pair), "--out", str(csv_path)]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise ModulusTableError(f"{' '.join(cmd)}: {proc.stderr.strip()}")
            return ModulusTable.from_csv(csv_path)
    raise ModulusTableError(
        f"no SMA complex-modulus table: pass --modulus-table CSV or build the plant's tool "
        f"({MODULUS_TOOL}, `make {MODULUS_TOOL}`); --fallback-bands is for tests only"
    )


def result_to_json(result: HBResult) -> dict[str, object]:
    model = result.model
    amp = result.amplitudes()
    br = result.branch
    kspr = model.linear_stiffness_small_amplitude()
    base = model.params.steel_lateral_stiffness_n_m() if model.config == "steel" else kspr
    modes, zetas = modal_damping(model.p, base)
    folds = []
    for fold in br.folds:
        zf = fold.y[:8] / SCALE
        folds.append(
            {
                "f_hz": float(fold.y[8]),
                "alpha_deg": float(math.hypot(zf[0], zf[4]) * RAD2DEG),
                "beta_deg": float(math.hypot(zf[1], zf[5]) * RAD2DEG),
            }
        )
    return {
        "tool": "rig_host.harmonic_balance",
        "method": "fundamental harmonic balance, pseudo-arclength continuation in speed",
        "reference": "Enemark & Santos, J. Sound Vib. 369 (2016) 29-49, section 5.1",
        "config": model.config,
        "temp_c": model.temp_c,
        "magnet_scale": model.params.magnet_scale(model.temp_c),
        "modulus_source": model.modulus.source if model.modulus is not None else "none (steel)",
        "modulus_lookups_clamped_in_solve": model.modulus.clamped_lookups if model.modulus else 0,
        "modulus_branch_points_outside_table": result.points_outside_table(),
        "params": asdict(model.params),
        "linear_spring_n_m": base,
        "linear_modes_hz": [float(v) for v in modes],
        "linear_modes_zeta": [float(v) for v in zetas],
        "undamped_modes_hz_at_standstill": [float(v) for v in linear_modes_hz(model.p, base)],
        "points": len(br.y),
        "newton_iterations": br.newton_iterations,
        "residual_points": br.residual_points,
        "rejected_steps": br.rejected_steps,
        "stopped_because": br.stopped_because,
        "seconds": result.seconds,
        "folds": folds,
        "peaks": result.peaks(),
        "branch": {
            "f_hz": result.f_hz.tolist(),
            **{k: v.tolist() for k, v in amp.items()},
            "stable": result.stable.astype(int).tolist(),
            "stable_det": br.stable.astype(int).tolist(),
            "det_sign": br.det_sign.tolist(),
            "hill_max_real_1_s": None
            if result.hill_max_real_1_s is None
            else result.hill_max_real_1_s.tolist(),
        },
        "sweep_up_index": result.sweep(1).tolist(),
        "sweep_down_index": result.sweep(-1).tolist(),
    }


def plot_result(result: HBResult, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    amp = result.amplitudes()
    stable = result.stable
    f = result.f_hz
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    for ax, key, label in ((axes[0], "alpha_deg", "alpha"), (axes[1], "beta_deg", "beta")):
        a = amp[key]
        ax.plot(f, np.where(stable, a, np.nan), "b-", lw=1.4, label="stable")
        ax.plot(f, np.where(~stable, a, np.nan), "r--", lw=1.2, label="unstable")
        for fold in result.branch.folds:
            zf = fold.y[:8] / SCALE
            j = 0 if key == "alpha_deg" else 1
            ax.plot(fold.y[8], math.hypot(zf[j], zf[j + 4]) * RAD2DEG, "ko", ms=5)
        ax.set_ylabel(f"{label} amplitude [deg]")
        ax.grid(True, alpha=0.3)
    axes[0].plot([], [], "ko", ms=5, label="saddle-node")
    axes[0].legend(loc="upper left", fontsize=8)
    axes[0].set_title(title, fontsize=10)
    axes[1].set_xlabel("speed [Hz]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m rig_host.harmonic_balance",
        description="Harmonic-balance frequency response of the rig (paper section 5.1) by "
        "pseudo-arclength continuation in speed; writes JSON + PNG.",
    )
    ap.add_argument("--config", choices=("steel", "sma"), required=True)
    ap.add_argument("--temp-degc", type=float, default=25.0, help="air/spring/magnet temp [degC]")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--f-start-hz", type=float, default=5.0)
    ap.add_argument("--f-end-hz", type=float, default=15.0)
    ap.add_argument(
        "--modulus-table",
        help=f"SMA complex-modulus CSV (default: measure one with {MODULUS_TOOL})",
    )
    ap.add_argument(
        "--fallback-bands",
        action="store_true",
        help="use the spec-band parametrisation instead of a measured table (tests only)",
    )
    ap.add_argument("--no-cubic", action="store_true", help="set kappa1 = kappa2 = 0")
    ap.add_argument("--no-hill", action="store_true", help="skip the Hill-exponent check")
    args = ap.parse_args(argv)
    if not math.isfinite(args.temp_degc) or not -20.0 <= args.temp_degc <= 150.0:
        ap.error(f"--temp-degc {args.temp_degc} is outside -20..150 degC")
    if not 0.5 <= args.f_start_hz < args.f_end_hz <= 100.0:
        ap.error("need 0.5 <= --f-start-hz < --f-end-hz <= 100")
    params = RigParams()
    if args.no_cubic:
        params = params.without_cubic()
    modulus: ModulusTable | None = None
    try:
        if args.config == "sma":
            modulus = (
                ModulusTable.fallback_bands()
                if args.fallback_bands
                else find_modulus_table(args.modulus_table, Path(args.out))
            )
        model = RotorHB(params, args.config, args.temp_degc, modulus)
        result = solve_response(model, args.f_start_hz, args.f_end_hz, hill=not args.no_hill)
    except (ModulusTableError, HBError, ContinuationError) as exc:
        print(f"harmonic_balance: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"hb_{args.config}_{args.temp_degc:g}C" + ("_nocubic" if args.no_cubic else "")
    doc = result_to_json(result)
    (out / f"{stem}.json").write_text(json.dumps(doc, indent=1))
    title = f"HB {args.config} {args.temp_degc:g} degC ({doc['modulus_source']})"
    plot_result(result, out / f"{stem}.png", title)
    pk = doc["peaks"]
    print(
        f"{stem}: {doc['points']} points, {len(result.branch.folds)} saddle-nodes, "
        f"{result.seconds:.3f} s; peaks up {json.dumps(pk['up'])}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
