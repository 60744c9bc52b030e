"""Model parameters of the adaptive-rotor rig for the host-side (frequency-domain) analyses.

The values are those of Enemark & Santos, "Rotor-bearing system integrated with shape memory
alloy springs for ensuring adaptable dynamics and damping enhancement -- Theory and experiment",
J. Sound Vib. 369 (2016) 29-49, doi:10.1016/j.jsv.2016.01.023 (called "the paper"), Table 2,
with one erratum: the paper's table prints ck = 16e-3 s, but its text states that cm and ck give
1 % modal damping at 7 Hz and 13 Hz; solving zeta = cm/(2 w) + ck w/2 for that gives
cm = 0.57 1/s and ck = 0.16e-3 s, which is what is used here.

Field names are those of the C plant's parameter struct `plant_params_t`
(hil_plant/include/hil_plant/plant.h): the paper's symbol followed by the SI unit, so a value
can be checked field by field against the plant's builtin configurations and config files
(tests/python/harmonic_balance checks the shared fields against hil_plant/src/params.c).

Everything in SI units.  Angles of the forcing phases are stored in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

DEG = math.pi / 180.0


@dataclass(frozen=True)
class SpringGeometry:
    """One helical spring of the housing suspension (paper section 2.2, eqs. 16-18)."""

    wire_diameter_m: float  # 2c [m]
    coil_diameter_m: float  # 2 r0 [m]
    h0_m: float  # unstretched length [m]
    hp_m: float  # length at the equilibrium (pre-tensioned) position [m]
    n_coils: int  # number of active coils [-]

    @property
    def coil_radius_m(self) -> float:
        return 0.5 * self.coil_diameter_m

    @property
    def pretension_m(self) -> float:
        """Axial deflection at equilibrium u0 = hp - h0 [m]."""
        return self.hp_m - self.h0_m

    def shear_coefficient(self, h_m: float | None = None) -> float:
        """cs(h) of eq. 16: 1/cs = 0.55 (h/r) coth(0.40 h/r) - 1 [-] (default h = hp)."""
        h = self.hp_m if h_m is None else h_m
        ratio = h / self.coil_radius_m
        e = math.exp(0.80 * ratio)
        return 1.0 / (0.55 * ratio * (e + 1.0) / (e - 1.0) - 1.0)


STEEL_SPRING = SpringGeometry(
    wire_diameter_m=0.75e-3, coil_diameter_m=6.25e-3, h0_m=10e-3, hp_m=16e-3, n_coils=12
)
SMA_SPRING = SpringGeometry(
    wire_diameter_m=0.56e-3, coil_diameter_m=2.56e-3, h0_m=6e-3, hp_m=12e-3, n_coils=6
)


def steel_lateral_stiffness(kt_n_m: float = 1.1e3, ft0_n: float = 3.0) -> float:
    """Small-motion lateral stiffness of the four steel springs, eq. 18 [N/m].

    2 [Kt + F0/hp (1 + cs)], F0 = Ft0 + Kt (hp - h0): 4028 N/m with cs from eq. 16 exactly
    (the plant specification's 4024 N/m rounds cs to 0.52).
    """
    geo = STEEL_SPRING
    f0 = ft0_n + kt_n_m * geo.pretension_m
    return 2.0 * (kt_n_m + f0 / geo.hp_m * (1.0 + geo.shear_coefficient()))


@dataclass(frozen=True)
class RigParams:
    """The 4-DOF rotor/housing model of the paper (eq. 21) with Table 2 values."""

    g_m_s2: float = 9.81  # gravity [m/s^2]
    mr_kg: float = 0.616  # rotor mass [kg]
    m1_kg: float = 0.474  # lower housing mass [kg]
    m2_kg: float = 1.410  # upper housing mass [kg]
    It_kg_m2: float = 31.2e-3  # rotor transverse inertia about the pivot [kg m^2]
    Ip_kg_m2: float = 326e-6  # rotor polar inertia [kg m^2]
    kc_N_m_rad: float = 0.7  # coupling angular stiffness [N m/rad]
    lg_m: float = 0.188  # pivot to rotor centre of mass [m]
    l1_m: float = 0.118  # pivot to lower bearing magnet [m]
    l2_m: float = 0.263  # pivot to upper bearing magnet [m]
    fz1_N: float = -0.01  # lower bearing axial force [N]
    fz2_N: float = -5.04  # upper bearing axial force [N]
    kb1_N_m: float = 1.18e3  # lower housing beam stiffness [N/m]
    kb2_N_m: float = 0.72e3  # upper housing beam stiffness [N/m]
    k1_N_m: float = 1.66e3  # lower PMB linear stiffness [N/m]
    k2_N_m: float = 1.61e3  # upper PMB linear stiffness [N/m]
    kappa1_N_m3: float = 9.37e6  # lower PMB cubic stiffness [N/m^3]
    kappa2_N_m3: float = 6.78e6  # upper PMB cubic stiffness [N/m^3]
    cm_1_s: float = 0.57  # mass-proportional damping [1/s]
    ck_s: float = 0.16e-3  # stiffness-proportional damping [s] (erratum, see module doc)
    ck_Kst_N_m: float = steel_lateral_stiffness()  # spring stiffness added to K in C [N/m]
    u_imb_kg_m2: float = 14.8e-6  # imbalance moment [kg m^2]
    phi_u_rad: float = 7.0 * DEG  # imbalance phase [rad]
    e1_m: float = 0.11e-3  # lower PMB eccentricity [m]
    phi1_rad: float = 38.0 * DEG  # lower PMB eccentricity phase [rad]
    e2_m: float = 0.14e-3  # upper PMB eccentricity [m]
    phi2_rad: float = -118.0 * DEG  # upper PMB eccentricity phase [rad]
    # Magnet temperature: remanence -0.11 %/K, force ~ remanence^2, upper bearing only.
    mag_remanence_coef_1_K: float = 0.0011  # [1/K]
    mag_ref_degc: float = 25.0  # [degC]
    # Steel springs (paper Table 1).
    steel_Kt_N_m: float = 1.1e3  # axial stiffness Kt [N/m]
    steel_Ft0_N: float = 3.0  # initial tension Ft0 [N]

    def magnet_scale(self, t_mag_degc: float) -> float:
        """s(T) = (1 - 0.0011 (T - 25 degC))^2, applied to k2, kappa2 and fz2 [-]."""
        return (1.0 - self.mag_remanence_coef_1_K * (t_mag_degc - self.mag_ref_degc)) ** 2

    def at_magnet_temp(self, t_mag_degc: float) -> RigParams:
        """These parameters with the upper bearing scaled to magnet temperature t_mag_degc."""
        s = self.magnet_scale(t_mag_degc)
        return replace(
            self, k2_N_m=self.k2_N_m * s, kappa2_N_m3=self.kappa2_N_m3 * s, fz2_N=self.fz2_N * s
        )

    def without_cubic(self) -> RigParams:
        return replace(self, kappa1_N_m3=0.0, kappa2_N_m3=0.0)

    # -- matrices of eq. 21 ----------------------------------------------------------------
    def mass_matrix(self) -> np.ndarray:
        return np.diag([self.It_kg_m2, self.It_kg_m2, self.m1_kg + self.m2_kg, self.m2_kg])

    def gyro_matrix(self) -> np.ndarray:
        g = np.zeros((4, 4))
        g[0, 1] = self.Ip_kg_m2
        g[1, 0] = -self.Ip_kg_m2
        return g

    def kK_N_m_rad(self) -> float:
        """Total angular stiffness of the rotor about its pivot kK [N m/rad]."""
        return (
            self.kc_N_m_rad
            - self.lg_m * self.mr_kg * self.g_m_s2
            + self.fz1_N * self.l1_m
            + self.fz2_N * self.l2_m
            + self.k1_N_m * self.l1_m**2
            + self.k2_N_m * self.l2_m**2
        )

    def stiffness_matrix(self) -> np.ndarray:
        """Linear magnetic/structural stiffness K of eq. 21, without the housing springs."""
        kk = self.kK_N_m_rad()
        c13 = -self.k1_N_m * self.l1_m - self.k2_N_m * self.l2_m
        c24 = -self.k2_N_m * self.l2_m
        return np.array(
            [
                [kk, 0.0, c13, 0.0],
                [0.0, kk, 0.0, c24],
                [c13, 0.0, self.kb1_N_m + self.k1_N_m + self.k2_N_m, 0.0],
                [0.0, c24, 0.0, self.kb2_N_m + self.k2_N_m],
            ]
        )

    def steel_lateral_stiffness_n_m(self) -> float:
        """Small-motion lateral stiffness of the four steel springs, eq. 18 [N/m]."""
        return steel_lateral_stiffness(self.steel_Kt_N_m, self.steel_Ft0_N)

    def damping_matrix(self) -> np.ndarray:
        """C = cm M + ck (K + diag(0, 0, Kst, Kst)) at these parameters (use 25 degC ones)."""
        kst = self.ck_Kst_N_m
        return self.cm_1_s * self.mass_matrix() + self.ck_s * (
            self.stiffness_matrix() + np.diag([0.0, 0.0, kst, kst])
        )


def sma_lateral_transverse_stiffness_n_m(fs0_n: float) -> float:
    """Lateral stiffness that two SMA springs under mean tension fs0 add across their axis.

    For motion along X the +-Y springs swing sideways: 2 Fs0/hp (1 + cs) (second term of
    eq. 18).  Their axial deflection is second order, so their hysteresis does not enter.
    """
    geo = SMA_SPRING
    return 2.0 * fs0_n / geo.hp_m * (1.0 + geo.shear_coefficient())


def linear_modes_hz(params: RigParams, spring_n_m: float, speed_hz: float = 0.0) -> np.ndarray:
    """Undamped natural frequencies [Hz] of eq. 21 with lateral spring stiffness spring_n_m.

    With speed_hz > 0 the gyroscopic matrix is included (quadratic eigenvalue problem without
    damping), giving the forward/backward whirl frequencies at that speed, sorted ascending.
    """
    m = params.mass_matrix()
    k = params.stiffness_matrix() + np.diag([0.0, 0.0, spring_n_m, spring_n_m])
    omega = 2.0 * math.pi * speed_hz
    g = omega * params.gyro_matrix()
    n = m.shape[0]
    # First-order form  [0 I; -M^-1 K  -M^-1 G] .
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -np.linalg.solve(m, k)
    a[n:, n:] = -np.linalg.solve(m, g)
    lam = np.linalg.eigvals(a)
    freqs = np.abs(lam.imag[lam.imag > 0.0]) / (2.0 * math.pi)
    return np.sort(freqs)


def modal_damping(params: RigParams, spring_n_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Damped modes at standstill: (natural frequencies [Hz], damping ratios [-])."""
    m = params.mass_matrix()
    k = params.stiffness_matrix() + np.diag([0.0, 0.0, spring_n_m, spring_n_m])
    c = params.damping_matrix()
    n = m.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -np.linalg.solve(m, k)
    a[n:, n:] = -np.linalg.solve(m, c)
    lam = np.linalg.eigvals(a)
    lam = lam[lam.imag > 0.0]
    wn = np.abs(lam)
    order = np.argsort(wn)
    return wn[order] / (2.0 * math.pi), (-lam.real / np.abs(lam))[order]
