"""Linear limit of the harmonic-balance model: known eigenfrequencies and an independent
complex-phasor solve of the same equations (MODEL: steel modes 6.79, 7.73, 12.73, 13.25 Hz)."""

import math

import numpy as np
import pytest
from rig_host.harmonic_balance import SCALE, RotorHB, cubic_fundamental, solve_response
from rig_host.rig_params import (
    SMA_SPRING,
    STEEL_SPRING,
    RigParams,
    linear_modes_hz,
    modal_damping,
)

PAPER_STEEL_MODES_HZ = [6.79, 7.73, 12.73, 13.25]


def test_spring_constants_of_eqs_16_18():
    assert STEEL_SPRING.shear_coefficient() == pytest.approx(0.52, abs=0.005)
    assert SMA_SPRING.shear_coefficient() == pytest.approx(0.24, abs=0.005)
    assert RigParams().steel_lateral_stiffness_n_m() == pytest.approx(4024.0, rel=0.002)


def test_steel_eigenfrequencies_match_the_paper():
    p = RigParams()
    freqs = linear_modes_hz(p, p.steel_lateral_stiffness_n_m())
    assert freqs == pytest.approx(PAPER_STEEL_MODES_HZ, abs=0.01)


def test_steel_modal_damping_is_one_percent():
    p = RigParams()
    freqs, zeta = modal_damping(p, p.steel_lateral_stiffness_n_m())
    assert freqs == pytest.approx(PAPER_STEEL_MODES_HZ, abs=0.01)
    assert zeta == pytest.approx([0.01] * 4, abs=0.0015)


def test_gyroscopic_splitting_grows_with_speed():
    p = RigParams()
    k = p.steel_lateral_stiffness_n_m()
    f0 = linear_modes_hz(p, k, 0.0)
    f10 = linear_modes_hz(p, k, 10.0)
    assert len(f10) == 4
    assert not np.allclose(f0, f10, atol=1e-6)  # G couples alpha and beta once spinning
    assert np.max(np.abs(f10 - f0)) < 0.2  # but Ip/It is ~1 %, so only slightly


def _complex_linear_response(model: RotorHB, f_hz: float) -> np.ndarray:
    """Independent solve: q = Re(Q e^{i w t}), (K - w^2 M + i w (C + w G)) Q = F (phasors)."""
    p = model.p
    w = 2 * math.pi * f_hz
    e = lambda ph: np.exp(1j * ph)  # noqa: E731
    f = np.array(
        [
            p.u_imb_kg_m2 * w**2 * e(p.phi_u_rad)
            - (p.k1_N_m * p.l1_m + p.fz1_N) * p.e1_m * e(p.phi1_rad)
            - (p.k2_N_m * p.l2_m + p.fz2_N) * p.e2_m * e(p.phi2_rad),
            -1j * p.u_imb_kg_m2 * w**2 * e(p.phi_u_rad)
            + 1j * (p.k1_N_m * p.l1_m + p.fz1_N) * p.e1_m * e(p.phi1_rad)
            + 1j * (p.k2_N_m * p.l2_m + p.fz2_N) * p.e2_m * e(p.phi2_rad),
            p.k1_N_m * p.e1_m * e(p.phi1_rad) + p.k2_N_m * p.e2_m * e(p.phi2_rad),
            -1j * p.k2_N_m * p.e2_m * e(p.phi2_rad),
        ]
    )
    a = model.k - w**2 * model.m + 1j * w * (model.c + w * model.g)
    q = np.linalg.solve(a, f * model.forcing_scale)
    return np.concatenate([q.real, -q.imag])  # q = qc cos + qs sin


def test_linear_branch_equals_independent_phasor_solution():
    model = RotorHB(RigParams().without_cubic(), "steel", 25.0)
    res = solve_response(model, 5.0, 15.0, hill=False)
    assert res.branch.stopped_because == "reached lam_end"
    assert res.branch.folds == []
    z = res.z_physical()
    for i in range(0, len(res.f_hz), 7):
        ref = _complex_linear_response(model, res.f_hz[i])
        assert np.allclose(z[i], ref, rtol=1e-7, atol=1e-12 * np.max(np.abs(ref)))


def _peak_freqs(res) -> list[float]:
    amp = res.amplitudes()
    f = res.f_hz
    out = []
    for key, lo, hi in (
        ("alpha_deg", 5, 10),
        ("beta_deg", 5, 10),
        ("beta_deg", 10, 13.0),
        ("alpha_deg", 13.0, 15),
    ):
        sel = (f > lo) & (f < hi)
        out.append(float(f[sel][np.argmax(amp[key][sel])]))
    return out


@pytest.mark.parametrize("cubic", [False, True])
def test_small_forcing_peaks_at_the_eigenfrequencies(cubic):
    params = RigParams() if cubic else RigParams().without_cubic()
    model = RotorHB(params, "steel", 25.0, forcing_scale=0.01)
    res = solve_response(model, 5.0, 15.0, step_max=0.05, hill=False)
    assert res.branch.folds == []
    assert _peak_freqs(res) == pytest.approx(PAPER_STEEL_MODES_HZ, abs=0.05)


def test_linear_response_scales_with_forcing_and_cubic_terms_do_not():
    lin = [RotorHB(RigParams().without_cubic(), "steel", 25.0, forcing_scale=s) for s in (1, 2)]
    y1 = lin[0].linear_guess(9.0)
    y2 = lin[1].linear_guess(9.0)
    assert np.allclose(y2[:8], 2 * y1[:8], rtol=1e-12)
    assert np.max(np.abs(lin[1].residual(np.concatenate([y2[:8], [9.0]])))) < 1e-12
    nl = RotorHB(RigParams(), "steel", 25.0)
    # The cubic PMB terms make the linear solution no longer balance the equations.
    assert np.max(np.abs(nl.residual(y1))) > 1e-6


def test_cubic_describing_function_matches_quadrature():
    rng = np.random.default_rng(7)
    p = rng.normal(size=(5, 2))
    q = rng.normal(size=(5, 2))
    th = np.linspace(0, 2 * math.pi, 256, endpoint=False)
    r = p[:, None, :] * np.cos(th)[None, :, None] + q[:, None, :] * np.sin(th)[None, :, None]
    f = r * np.sum(r * r, axis=-1, keepdims=True)
    nc_ref = 2 * np.mean(f * np.cos(th)[None, :, None], axis=1)
    ns_ref = 2 * np.mean(f * np.sin(th)[None, :, None], axis=1)
    nc, ns = cubic_fundamental(p, q)
    assert np.allclose(nc, nc_ref, atol=1e-12)
    assert np.allclose(ns, ns_ref, atol=1e-12)


def test_residual_is_the_fundamental_of_the_time_domain_equations():
    """Project eq. 21 (written out from MODEL in the time domain) onto cos/sin theta."""
    params = RigParams()
    model = RotorHB(params, "steel", 50.0)  # 50 degC: magnet scaling of the upper bearing
    p = params.at_magnet_temp(50.0)
    rng = np.random.default_rng(3)
    z = rng.normal(size=8) * np.array([5e-3, 5e-3, 1e-3, 1e-3] * 2)
    f_hz = 11.3
    w = 2 * math.pi * f_hz
    th = np.linspace(0, 2 * math.pi, 512, endpoint=False)
    qc, qs = z[:4], z[4:]
    q = np.outer(np.cos(th), qc) + np.outer(np.sin(th), qs)
    qd = w * (np.outer(-np.sin(th), qc) + np.outer(np.cos(th), qs))
    qdd = -(w**2) * q
    al, be, x, y = q.T
    c = lambda ph: np.cos(th + ph)  # noqa: E731
    s = lambda ph: np.sin(th + ph)  # noqa: E731
    fl = np.stack(
        [
            p.u_imb_kg_m2 * w**2 * c(p.phi_u_rad)
            - (p.k1_N_m * p.l1_m + p.fz1_N) * p.e1_m * c(p.phi1_rad)
            - (p.k2_N_m * p.l2_m + p.fz2_N) * p.e2_m * c(p.phi2_rad),
            p.u_imb_kg_m2 * w**2 * s(p.phi_u_rad)
            - (p.k1_N_m * p.l1_m + p.fz1_N) * p.e1_m * s(p.phi1_rad)
            - (p.k2_N_m * p.l2_m + p.fz2_N) * p.e2_m * s(p.phi2_rad),
            p.k1_N_m * p.e1_m * c(p.phi1_rad) + p.k2_N_m * p.e2_m * c(p.phi2_rad),
            p.k2_N_m * p.e2_m * s(p.phi2_rad),
        ],
        axis=1,
    )
    xa = p.l1_m * al + p.e1_m * c(p.phi1_rad) - x
    ya = p.l1_m * be + p.e1_m * s(p.phi1_rad)
    xb = p.l2_m * al + p.e2_m * c(p.phi2_rad) - x
    yb = p.l2_m * be + p.e2_m * s(p.phi2_rad) - y
    ra, rb = xa**2 + ya**2, xb**2 + yb**2
    k1, k2 = p.kappa1_N_m3, p.kappa2_N_m3
    fnl = np.stack(
        [
            -k1 * p.l1_m * xa * ra - k2 * p.l2_m * xb * rb,
            -k1 * p.l1_m * ya * ra - k2 * p.l2_m * yb * rb,
            k1 * xa * ra + k2 * xb * rb,
            k2 * yb * rb,
        ],
        axis=1,
    )
    kst = params.steel_lateral_stiffness_n_m()
    k = p.stiffness_matrix() + np.diag([0, 0, kst, kst])
    cmat = params.damping_matrix()  # 25 degC damping
    g = p.gyro_matrix()
    eom = qdd @ p.mass_matrix().T + qd @ (cmat + w * g).T + q @ k.T - fl - fnl
    rc = 2 * np.mean(eom * np.cos(th)[:, None], axis=0)
    rs = 2 * np.mean(eom * np.sin(th)[:, None], axis=0)
    got = model.residual(np.concatenate([z * SCALE, [f_hz]]))[0]
    ref = np.concatenate([rc, rs])
    assert np.allclose(got, ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))
