"""Pseudo-arclength continuation on a Duffing oscillator whose frequency response is known
in closed form: x'' + 2 zeta x' + x + gamma x^3 = F cos(W t), x = a cos + b sin, A^2 = a^2 + b^2,
A^2 [(1 + 3/4 gamma A^2 - W^2)^2 + (2 zeta W)^2] = F^2, backbone W^2 = 1 + 3/4 gamma A^2."""

import math

import numpy as np
import pytest
from rig_host.continuation import continue_branch, newton_fixed_lam, sweep_indices

ZETA, GAMMA, FORCE = 0.02, 1.0, 0.05


def residual(y: np.ndarray) -> np.ndarray:
    a, b, w = y[:, 0], y[:, 1], y[:, 2]
    k = 1.0 + 0.75 * GAMMA * (a * a + b * b) - w * w
    return np.stack([k * a + 2 * ZETA * w * b - FORCE, k * b - 2 * ZETA * w * a], axis=1)


def analytic_frc(amp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(W_lower, W_upper) of amplitude amp on the closed-form response curve (nan if none)."""
    kap = 1.0 + 0.75 * GAMMA * amp**2
    c = kap - 2 * ZETA**2
    disc = c**2 - kap**2 + FORCE**2 / amp**2
    root = np.sqrt(np.where(disc >= 0, disc, np.nan))
    s_lo, s_hi = c - root, c + root
    return np.sqrt(np.where(s_lo > 0, s_lo, np.nan)), np.sqrt(s_hi)


def analytic_folds() -> list[tuple[float, float]]:
    """Turning points in W: local extrema of W(A) on both sides of the closed-form curve."""
    amp = np.linspace(0.05, 3.0, 200001)
    out = []
    for side in analytic_frc(amp):
        d = np.diff(side)
        idx = np.flatnonzero(np.isfinite(d[:-1]) & np.isfinite(d[1:]) & (d[:-1] * d[1:] < 0))
        for i in idx:
            out.append((float(side[i + 1]), float(amp[i + 1])))
    return sorted(out)


@pytest.fixture(scope="module")
def branch():
    y0, _ = newton_fixed_lam(residual, np.array([FORCE, 0.0, 0.5]))
    return continue_branch(residual, y0, 2.0, step=0.02, step_max=0.05)


def test_branch_reaches_the_end_through_both_turning_points(branch):
    assert branch.stopped_because == "reached lam_end"
    assert len(branch.folds) == 2
    # Every point satisfies the closed-form response equation.
    a2 = branch.y[:, 0] ** 2 + branch.y[:, 1] ** 2
    w = branch.y[:, 2]
    lhs = a2 * ((1 + 0.75 * GAMMA * a2 - w**2) ** 2 + (2 * ZETA * w) ** 2)
    assert np.allclose(lhs, FORCE**2, rtol=1e-8)


def test_turning_points_match_the_closed_form(branch):
    ref = analytic_folds()
    assert len(ref) == 2
    got = sorted((float(f.y[2]), float(math.hypot(f.y[0], f.y[1]))) for f in branch.folds)
    for (wg, ag), (wr, ar) in zip(got, ref, strict=True):
        assert wg == pytest.approx(wr, abs=1e-6)
        assert ag == pytest.approx(ar, abs=1e-3)  # amplitude is flat in W at a fold


def test_peak_lies_on_the_backbone(branch):
    amp = np.hypot(branch.y[:, 0], branch.y[:, 1])
    i = int(np.argmax(amp))
    w_bb = math.sqrt(1 + 0.75 * GAMMA * amp[i] ** 2 - 2 * ZETA**2)  # exact peak location
    assert branch.y[i, 2] == pytest.approx(w_bb, abs=2e-3)
    # There the discriminant vanishes: A = F / (2 zeta sqrt(W^2 + zeta^2)).
    w = branch.y[i, 2]
    assert amp[i] == pytest.approx(FORCE / (2 * ZETA * math.sqrt(w**2 + ZETA**2)), rel=1e-3)


def test_middle_branch_is_unstable_and_sweeps_jump(branch):
    i1, i2 = sorted(f.index for f in branch.folds)
    sign = branch.det_sign
    assert np.all(sign[: i1 + 1] == 1)
    assert np.all(sign[i1 + 1 : i2 + 1] == -1)
    assert np.all(sign[i2 + 1 :] == 1)
    amp = np.hypot(branch.y[:, 0], branch.y[:, 1])
    up = sweep_indices(branch.lam, 1, branch.stable)
    down = sweep_indices(branch.lam, -1, branch.stable)
    folds = sorted(float(f.y[2]) for f in branch.folds)
    # The up-sweep rides the resonant branch to the upper fold, the down-sweep jumps up at
    # the lower one: the hysteresis loop of a hardening oscillator.
    assert amp[up].max() > 1.5 * amp[down].max()
    assert branch.lam[up][np.argmax(amp[up])] == pytest.approx(folds[1], abs=0.01)
    assert branch.lam[down][np.argmax(amp[down])] == pytest.approx(folds[0], abs=0.01)
    assert np.all(np.diff(branch.lam[up]) > 0)
    assert np.all(np.diff(branch.lam[down]) < 0)
