"""Analysis functions against synthetic signals whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rig_host import analysis as A

FS = 1000.0


def damped(zeta: float, fn: float, a0: float, offset: float, dur: float, noise: float, seed=1):
    t = np.arange(0, dur, 1 / FS)
    wn = 2 * math.pi * fn
    wd = wn * math.sqrt(1 - zeta**2)
    x = offset + a0 * np.exp(-zeta * wn * t) * np.cos(wd * t + 0.3)
    x += np.random.default_rng(seed).normal(0, noise, len(t))
    return t, x


def test_eq39_fit_recovers_zeta_and_frequency():
    zeta, fn = 0.02, 6.8
    t, x = damped(zeta, fn, a0=0.02, offset=1e-3, dur=4.0, noise=2e-6)
    pts = A.release_fit(t, x)
    assert len(pts) > 20
    zetas = np.array([p.zeta for p in pts])
    fds = np.array([p.freq_hz for p in pts])
    fd_true = fn * math.sqrt(1 - zeta**2)
    # every local fit, not just the median, lands within the tolerances
    assert np.all(np.abs(zetas / zeta - 1) < 0.05), zetas
    assert np.all(np.abs(fds / fd_true - 1) < 0.005), fds
    assert np.all(np.abs(np.array([p.freq_undamped_hz for p in pts]) / fn - 1) < 0.005)
    amps = np.array([p.amplitude for p in pts])
    assert np.all(np.diff(amps) < 0)  # decays
    # amplitude about the fitted offset matches the envelope at the middle extremum
    p = pts[5]
    env = 0.02 * math.exp(-zeta * 2 * math.pi * fn * p.t_s)
    assert p.amplitude == pytest.approx(env, rel=0.01)


def test_eq39_fit_sees_amplitude_dependent_damping():
    # zeta grows with amplitude (as the SMA springs do): two halves with different damping
    t1, x1 = damped(0.035, 6.5, 0.03, 0.0, 1.0, 1e-6)
    a_end = 0.03 * math.exp(-0.035 * 2 * math.pi * 6.5 * 1.0)
    t2, x2 = damped(0.01, 6.5, a_end, 0.0, 3.0, 1e-6, seed=2)
    # join continuously in phase: the first segment ends where cos(...) returns to the phase
    # of t=0 only approximately, so fit each separately and check that the ordering holds
    hi = np.median([p.zeta for p in A.release_fit(t1, x1)])
    lo = np.median([p.zeta for p in A.release_fit(t2, x2)])
    assert hi == pytest.approx(0.035, rel=0.05) and lo == pytest.approx(0.01, rel=0.05)


def test_release_fit_rejects_pure_noise():
    rng = np.random.default_rng(3)
    t = np.arange(0, 2, 1 / FS)
    assert A.release_fit(t, rng.normal(0, 1e-5, len(t))) == []


def ramp(f0: float, f1: float, dur: float):
    t = np.arange(0, dur, 1 / FS)
    f = f0 + (f1 - f0) * t / dur
    theta = 2 * math.pi * (f0 * t + 0.5 * (f1 - f0) / dur * t**2)
    return t, f, theta


def test_per_revolution_envelope_follows_known_amplitude():
    t, f, theta = ramp(2.0, 20.0, 10.0)
    amp = 1e-3 * (1 + t)  # grows linearly
    x = amp * np.cos(theta) + 2e-4  # offset does not enter the half peak-to-peak
    env = A.revolution_envelope(t, theta, x, f)
    starts = A.window_starts(t, theta)
    assert len(env.t_s) == len(starts) - 1 > 100
    a_start = 1e-3 * (1 + t[starts[:-1]])
    a_end = 1e-3 * (1 + t[starts[1:] - 1])
    # half peak-to-peak lies between the amplitude at the window's start and end (less the
    # sampling of the cosine's top: at most 1 - cos(pi f / FS))
    assert np.all(env.amplitude >= a_start * (1 - 0.003))
    assert np.all(env.amplitude <= a_end * (1 + 1e-9))
    assert np.allclose(env.speed_hz, 2.0 + 1.8 * env.t_s, atol=0.05)


def sdof(f: np.ndarray, fn: float, zeta: float, gain: float) -> np.ndarray:
    r = f / fn
    return gain * r**2 / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)


def test_ramp_peaks_found_and_named_after_modes():
    t, f, theta = ramp(0.0, 20.0, 25.0)
    # quasi-static responses (no transient): peaks exactly where the curves peak
    fine = np.linspace(0.01, 20, 200001)
    a_alpha = lambda s: sdof(s, 6.1, 0.03, 1e-3) + sdof(s, 13.3, 0.02, 0.4e-3)  # noqa: E731
    a_beta = lambda s: sdof(s, 7.0, 0.03, 0.5e-3) + sdof(s, 12.8, 0.02, 0.5e-3)  # noqa: E731
    alpha = a_alpha(f) * np.cos(theta)
    beta = a_beta(f) * np.sin(theta)
    env = {
        "alpha": A.revolution_envelope(t, theta, alpha, f),
        "beta": A.revolution_envelope(t, theta, beta, f),
    }
    peaks = A.resonance_peaks(env)
    modes = A.assign_modes(peaks, env)
    expect = {
        1: ("alpha", a_alpha),
        2: ("beta", a_beta),
        3: ("beta", a_beta),
        4: ("alpha", a_alpha),
    }
    for mode, (sig, fun) in expect.items():
        m = modes[mode]
        assert m is not None and m.signal == sig
        ff = fine[
            (fine > {1: 5, 2: 6.5, 3: 12, 4: 13.1}[mode])
            & (fine < {1: 6.6, 2: 8, 3: 13.05, 4: 14.5}[mode])
        ]
        curve = fun(ff)
        f_peak, a_peak = ff[np.argmax(curve)], np.max(curve)
        assert m.speed_hz == pytest.approx(f_peak, abs=0.12)
        assert m.amplitude_rad == pytest.approx(a_peak, rel=0.03)


def test_find_peaks_prominence_and_separation():
    x = np.linspace(0, 10, 1001)
    y = np.exp(-((x - 3) ** 2) / 0.1) + 0.5 * np.exp(-((x - 7) ** 2) / 0.1) + 0.02 * np.sin(40 * x)
    peaks = A.find_peaks(x, y, min_prominence=0.2)
    assert [round(p.x, 1) for p in peaks] == [3.0, 7.0]
    assert A.find_peaks(x, y, min_prominence=0.2, min_separation=5)[0].x == pytest.approx(
        3.0, abs=0.05
    )


def test_harmonic_amplitude_and_phase_in_stepped_up_down_sweep():
    speeds = [5.0, 6.0, 7.0, 6.0, 5.0]
    amp = {5.0: 1e-3, 6.0: 3e-3, 7.0: 2e-3}
    ph_up = {5.0: -0.2, 6.0: -1.0, 7.0: -2.0}
    ph_down = {5.0: -0.3, 6.0: -1.2}
    t_all, th_all, x_all = [], [], []
    theta0, t0 = 0.0, 0.0
    for i, s in enumerate(speeds):
        t = t0 + np.arange(0, 3.0, 1 / FS)
        th = theta0 + 2 * math.pi * s * (t - t0)
        ph = (ph_up if i <= 2 else ph_down)[s]
        t_all.append(t)
        th_all.append(th)
        x_all.append(amp[s] * np.cos(th + ph) + 1e-4)
        t0, theta0 = t[-1] + 1 / FS, th[-1] + 2 * math.pi * s / FS
    pts = A.harmonic_vs_speed(np.concatenate(t_all), np.concatenate(th_all), np.concatenate(x_all))
    assert [round(p.speed_hz, 3) for p in pts] == speeds
    assert [p.direction for p in pts] == ["", "up", "up", "down", "down"]
    for i, (p, s) in enumerate(zip(pts, speeds, strict=True)):
        assert p.amplitude == pytest.approx(amp[s], rel=1e-3)
        ph = (ph_up if i <= 2 else ph_down)[s]
        assert p.phase_rad == pytest.approx(ph, abs=1e-3)


def test_chamber_regulation_figures():
    t = np.arange(0, 200, 0.01)
    sp = np.where(t < 100, 30.0, 70.0)
    # heating step at 100 s: an underdamped approach that overshoots by 40 e^-3 = 2 degC
    s = np.clip(t - 100, 0, None)
    T = np.where(
        t < 100,
        30.0 + 0.1 * np.sin(t),
        70.0 - 40.0 * np.exp(-s / 10.0) * np.cos(2 * math.pi * s / 60.0),
    )
    steps = A.chamber_regulation(t, T, sp, band_degc=0.3)
    assert len(steps) == 2
    first, second = steps
    assert first.settling_time_s == 0.0
    assert first.max_abs_err_after_settling_degc == pytest.approx(0.1, abs=1e-3)
    assert second.setpoint_from_degc == 30.0 and second.setpoint_degc == 70.0
    err = T[t >= 100] - 70.0
    assert second.overshoot_degc == pytest.approx(max(0.0, float(err.max())), abs=1e-9)
    assert second.overshoot_degc > 1.0
    inside = np.flatnonzero(np.abs(err) <= 0.3)
    assert second.settling_time_s == pytest.approx(inside[0] * 0.01, abs=1e-9)
    # the overshoot leaves the band again after the first entry: reported, not hidden
    assert second.stays_in_band is False
    assert second.max_abs_err_after_settling_degc == pytest.approx(second.overshoot_degc)
    # a well-behaved step stays in the band; a zero set-point (loop off) is skipped
    T2 = np.where(t < 100, 30.0, 70.0 - 40.0 * np.exp(-s / 10.0))
    sp2 = np.where(t < 50, 0.0, sp)
    steps2 = A.chamber_regulation(t, T2, sp2)
    assert [st.setpoint_degc for st in steps2] == [30.0, 70.0]
    assert steps2[1].stays_in_band is True
    assert steps2[1].settling_time_s == pytest.approx(10.0 * math.log(40 / 0.3), abs=0.011)


def test_speed_tracking_error():
    t = np.arange(0, 25, 0.001)
    ref = 0.8 * t
    speed = ref - 0.04 + 0.01 * np.sin(2 * math.pi * 3 * t)
    tr = A.speed_tracking(t, speed, ref, skip_s=1.0)
    assert tr is not None
    assert tr.mean_err_hz == pytest.approx(-0.04, abs=1e-3)
    assert tr.rms_err_hz == pytest.approx(math.sqrt(0.04**2 + 0.01**2 / 2), rel=1e-2)
    assert tr.max_abs_err_hz == pytest.approx(0.05, abs=1e-4)


def test_classify_kinds():
    t = np.arange(0, 25, 0.01)
    assert A.classify(t, 0.8 * t) == "ramp"
    assert A.classify(t, np.zeros_like(t)) == "release"
    assert A.classify(t, np.full_like(t, 8.2)) == "constant"
    assert A.classify(t, 10 + 5 * np.sin(t / 4)) == "sweep"


def test_a_hil_ramp_up_with_wait_hold_and_stop_is_a_ramp_and_a_stepped_sweep_is_not():
    """A HIL ramp-up run: 90 s standstill while the chambers heat, 0 -> 20 Hz in 25 s, a
    hold, then the stop ramps the speed down. The run-down is no sweep, and the ramp-up's
    peaks are searched up to the top speed only."""
    t = np.arange(0, 140, 0.01)
    speed = np.clip(0.8 * (t - 90.0), 0.0, 20.0)
    speed = np.where(t > 120.0, np.clip(20.0 - 2.0 * (t - 120.0), 0.0, None), speed)
    assert A.classify(t, speed) == "ramp"
    assert A.ramp_top_index(speed) == int(np.flatnonzero(speed >= 20.0 - 0.02)[0])
    # up and down the same way, in steps with dwells: a steady-state sweep
    steps = np.repeat(np.r_[np.arange(2.0, 20.0, 1.0), np.arange(20.0, 1.0, -1.0)], 300)
    assert A.classify(np.arange(len(steps)) * 0.01, steps) == "sweep"
    up_only = np.repeat(np.arange(2.0, 20.0, 1.0), 300)
    assert A.classify(np.arange(len(up_only)) * 0.01, up_only) == "sweep"
