"""Validation of the C plant against the paper's simulation results (Enemark & Santos 2016).

Drives build/hil_plant_sim open-loop (prescribed speed and air temperature) like the paper's
simulations and checks: linear modes (eigen-analysis of the plant's Jacobian and a
time-domain ring-down fit), Table 3 steady-state peaks from stepped sweeps, jumps between
up- and down-sweeps through modes 3-4 that vanish without the cubic bearing terms, and the
release test trends.
"""

from __future__ import annotations

import numpy as np
import pytest
from plantsim import TABLE3, csv, harmonic_peak, linear_modes, matrix_pencil, run_many

STEEL_MODES_HZ = [6.79, 7.73, 12.73, 13.25]
SWEEP_12 = ["--sweep-hz", "5.0:9.0:0.05", "--dwell-s", "5", "--measure-s", "2"]
SWEEP_34_UP = ["--sweep-hz", "11.5:14.5:0.05", "--dwell-s", "4", "--measure-s", "1.5"]
SWEEP_34_DOWN = ["--sweep-hz", "14.5:11.5:0.05", "--dwell-s", "4", "--measure-s", "1.5"]
NO_KAPPA = ["--set", "kappa1_N_m3=0", "--set", "kappa2_N_m3=0"]


def test_steel_linear_modes_eigen():
    f, zeta = linear_modes("steel", 25.0)
    print("steel modes (Hz):", np.round(f, 3), "zeta (%):", np.round(100 * zeta, 3))
    assert len(f) == 4
    assert np.all(np.abs(f - STEEL_MODES_HZ) < 0.05)
    assert np.all(np.abs(zeta - 0.01) < 0.0015)


def test_steel_ringdown_modes():
    """Release from rest in alpha (modes 1 and 4) and in beta (modes 2 and 3); fit two
    damped sinusoids to the free response with a matrix pencil."""
    found: dict[int, tuple[float, float]] = {}
    for axis, col, modes in (("alpha", "alpha_rad", (0, 3)), ("beta", "beta_rad", (1, 2))):
        d = csv(
            [
                *("--config", "steel", f"--release-{axis}-deg", "0.05"),
                *("--duration-s", "12", "--rate-hz", "100"),
            ]
        )
        y = d[col][100:]  # from t = 1 s
        s = matrix_pencil(y - y.mean(), 0.01, 5)
        s = s[s.imag > 2 * np.pi * 2.0]
        s = s[np.argsort(np.abs(s))]
        assert len(s) == 2, s
        for k, m in enumerate(modes):
            found[m] = (abs(s[k]) / (2 * np.pi), -s[k].real / abs(s[k]))
    for m in range(4):
        f, zeta = found[m]
        print(f"mode {m + 1}: {f:.3f} Hz, zeta {100 * zeta:.3f} %")
        assert abs(f - STEEL_MODES_HZ[m]) < 0.05
        assert abs(zeta - 0.01) < 0.0015


def test_sma_linear_modes_move_with_temperature():
    """Modes 1-2 rise with the spring temperature (stiffer SMA), near Table 3's peaks."""
    f30, _ = linear_modes("sma", 30.0)
    f70, _ = linear_modes("sma", 70.0)
    print("SMA 30 degC:", np.round(f30, 3), " 70 degC:", np.round(f70, 3))
    assert f70[0] > f30[0] + 0.5 and f70[1] > f30[1] + 0.5
    assert abs(f30[0] - 6.1) < 0.3 and abs(f70[1] - 8.1) < 0.3


@pytest.fixture(scope="module")
def sweeps() -> dict[tuple[str, float, str], np.ndarray]:
    """All stepped sweeps of this module, run two at a time."""
    jobs: dict[tuple[str, float, str], list[str]] = {}
    steel_grid = "6.5:7.2:0.02,7.25:7.45:0.05,7.5:8.1:0.02"
    jobs[("steel", 25.0, "12")] = [
        *("--config", "steel", "--temp-degc", "25", "--sweep-hz", steel_grid),
        *("--dwell-s", "8", "--measure-s", "3"),
    ]
    jobs[("steel", 25.0, "up")] = ["--config", "steel", *SWEEP_34_UP]
    for t in (30.0, 50.0, 70.0):
        base = ["--config", "sma", "--temp-degc", str(t)]
        jobs[("sma", t, "12")] = base + SWEEP_12
        jobs[("sma", t, "up")] = base + SWEEP_34_UP
        jobs[("sma", t, "down")] = base + SWEEP_34_DOWN
        if t != 30.0:
            jobs[("sma0", t, "up")] = base + NO_KAPPA + SWEEP_34_UP
            jobs[("sma0", t, "down")] = base + NO_KAPPA + SWEEP_34_DOWN
    keys = list(jobs)
    return dict(zip(keys, run_many([jobs[k] for k in keys]), strict=True))


def test_table3_steel(sweeps):
    d = sweeps[("steel", 25.0, "12")]
    (a1, f1), (a2, f2) = TABLE3[("steel", 25.0)]
    m1 = harmonic_peak(d, "alpha_amp_deg", 6.5, 7.3)
    m2 = harmonic_peak(d, "beta_amp_deg", 7.4, 8.1)
    print(f"steel mode 1: {m1[0]:.3f} deg at {m1[1]:.2f} Hz (paper {a1} deg at {f1} Hz)")
    print(f"steel mode 2: {m2[0]:.3f} deg at {m2[1]:.2f} Hz (paper {a2} deg at {f2} Hz)")
    assert abs(m1[0] - a1) < 0.10 * a1 and abs(m1[1] - f1) < 0.2
    assert abs(m2[0] - a2) < 0.10 * a2 and abs(m2[1] - f2) < 0.2


@pytest.mark.parametrize("temp_c", [30.0, 50.0, 70.0])
def test_table3_sma(sweeps, temp_c):
    low = sweeps[("sma", temp_c, "12")]
    up, down = sweeps[("sma", temp_c, "up")], sweeps[("sma", temp_c, "down")]
    ours = [
        harmonic_peak(low, "alpha_amp_deg", 5.0, 9.0),
        harmonic_peak(low, "beta_amp_deg", 5.0, 9.0),
        # modes 3-4: the larger of the co-existing states found sweeping up and down
        max(harmonic_peak(d, "beta_amp_deg", 11.5, 14.5) for d in (up, down)),
        max(harmonic_peak(d, "alpha_amp_deg", 11.5, 14.5) for d in (up, down)),
    ]
    bad = []
    for m, ((amp, f), (pa, pf)) in enumerate(zip(ours, TABLE3[("sma", temp_c)], strict=True)):
        tol_f = 0.3 if m < 2 else 0.5
        ok = abs(amp - pa) <= 0.30 * pa and abs(f - pf) <= tol_f
        print(
            f"SMA {temp_c:.0f} degC mode {m + 1}: {amp:.3f} deg at {f:.2f} Hz "
            f"(paper {pa} deg at {pf} Hz, {100 * (amp / pa - 1):+.0f} %)" + ("" if ok else " FAIL")
        )
        if not ok:
            bad.append(m + 1)
    assert not bad, f"modes out of tolerance: {bad}"


def test_contact_only_with_steel_through_modes_34(sweeps):
    """The paper saw impacts only with steel springs sweeping up through modes 3-4."""
    steel = sweeps[("steel", 25.0, "up")]
    print("steel up-sweep contact at (Hz):", steel["speed_hz"][steel["contact_flag"] > 0])
    for t in (30.0, 50.0, 70.0):
        for k in ("up", "down"):
            d = sweeps[("sma", t, k)]
            print(
                f"SMA {t:.0f} degC {k}: max bearing-b radius {1e3 * d['rel_b_max_m'].max():.2f} mm"
            )
    assert steel["contact_flag"].sum() >= 3
    for t in (30.0, 50.0, 70.0):
        for k in ("up", "down"):
            assert sweeps[("sma", t, k)]["contact_flag"].sum() == 0


def _hysteresis(up: np.ndarray, down: np.ndarray) -> float:
    """Largest up/down difference of the harmonic amplitude, relative to the peak."""
    down = down[::-1]
    assert np.allclose(up["speed_hz"], down["speed_hz"])
    worst = 0.0
    for col in ("alpha_amp_deg", "beta_amp_deg"):
        peak = max(up[col].max(), down[col].max())
        worst = max(worst, float(np.max(np.abs(up[col] - down[col]))) / peak)
    return worst


@pytest.mark.parametrize("temp_c", [50.0, 70.0])
def test_modes34_jump_needs_cubic_terms(sweeps, temp_c):
    with_k = _hysteresis(sweeps[("sma", temp_c, "up")], sweeps[("sma", temp_c, "down")])
    without = _hysteresis(sweeps[("sma0", temp_c, "up")], sweeps[("sma0", temp_c, "down")])
    print(f"SMA {temp_c:.0f} degC up/down difference: {with_k:.3f}, without kappa {without:.3f}")
    # a clear jump (measured 0.42 at 50 degC, 0.41 at 70 degC), not a bent peak
    assert with_k > 0.25
    assert without < 0.04
    # and the stiffening goes with them: without kappa mode 3 peaks at its linear frequency
    f_lin, _ = linear_modes("sma", temp_c)
    _, f3 = harmonic_peak(sweeps[("sma0", temp_c, "up")], "beta_amp_deg", 11.5, 14.5)
    _, f3k = harmonic_peak(sweeps[("sma", temp_c, "up")], "beta_amp_deg", 11.5, 14.5)
    print(f"mode 3 peak: {f3k:.2f} Hz with kappa, {f3:.2f} Hz without, linear {f_lin[2]:.2f} Hz")
    assert abs(f3 - f_lin[2]) < 0.15
    assert f3k > f3 + 0.2


def _release_zeta(config: str, temp_c: float, amp_deg: float) -> tuple[float, float]:
    """First-mode frequency and damping from the first 3 s of a release in alpha."""
    d = csv(
        [
            *("--config", config, "--temp-degc", str(temp_c)),
            *("--release-alpha-deg", str(amp_deg), "--duration-s", "3", "--rate-hz", "100"),
        ]
    )
    y = d["alpha_rad"]
    s = matrix_pencil(y - y.mean(), 0.01, 5)
    s = s[(s.imag > 2 * np.pi * 4.0) & (s.imag < 2 * np.pi * 9.0)]
    assert len(s) >= 1
    return abs(s[0]) / (2 * np.pi), -s[0].real / abs(s[0])


def test_release_damping_trends():
    """Steel: ~1 %, amplitude-independent. SMA: damping grows with amplitude and falls with
    temperature; the first-mode frequency rises with temperature."""
    st_small = _release_zeta("steel", 25.0, 0.1)
    st_large = _release_zeta("steel", 25.0, 0.5)
    s30_small = _release_zeta("sma", 30.0, 0.1)
    s30_large = _release_zeta("sma", 30.0, 0.5)
    s70_large = _release_zeta("sma", 70.0, 0.5)
    for name, (f, z) in (
        ("steel 0.1 deg", st_small),
        ("steel 0.5 deg", st_large),
        ("SMA 30 degC 0.1 deg", s30_small),
        ("SMA 30 degC 0.5 deg", s30_large),
        ("SMA 70 degC 0.5 deg", s70_large),
    ):
        print(f"release {name}: {f:.3f} Hz, zeta {100 * z:.2f} %")
    assert abs(st_small[1] - 0.01) < 0.0015 and abs(st_large[1] - st_small[1]) < 0.001
    assert s30_large[1] > s30_small[1] + 0.003
    assert s30_large[1] > s70_large[1]
    assert s70_large[0] > s30_large[0]
    assert s30_large[0] < s30_small[0]  # softer at larger amplitude
