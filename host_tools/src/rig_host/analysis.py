"""Analysis of rig runs with numpy only: envelopes, resonance peaks, release-test damping
(the paper's eq. 39 method), fundamental harmonic vs speed, chamber regulation, speed tracking.

All functions take plain arrays (time [s], shaft angle [rad], signal in its own unit), so they
work the same on LCM logs, on CSV from build/hil_plant_sim and build/rig_sil, and on synthetic
signals in the tests. Reference: Enemark & Santos, JSV 369 (2016) 29-49 (called "the paper").
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------- envelopes -----


@dataclass
class Envelope:
    """Per-revolution extremes of one signal. Arrays share one index (one per window)."""

    t_s: np.ndarray  # [s] window centre
    speed_hz: np.ndarray  # [Hz] mean shaft speed in the window
    upper: np.ndarray  # [signal unit] max in the window
    lower: np.ndarray  # [signal unit] min in the window

    @property
    def amplitude(self) -> np.ndarray:
        """Half peak-to-peak [signal unit]."""
        return 0.5 * (self.upper - self.lower)


def window_starts(t: np.ndarray, theta: np.ndarray, max_window_s: float = 1.0) -> np.ndarray:
    """Start indices of windows of one shaft revolution each; a revolution longer than
    `max_window_s` (slow or stopped shaft) is cut into pieces of at most that length."""
    n = len(t)
    if n == 0:
        return np.zeros(0, dtype=int)
    rev = np.floor((theta - theta[0]) / TWO_PI).astype(np.int64)
    starts = [0]
    change = np.flatnonzero(np.diff(rev) != 0) + 1
    bounds = [*change.tolist(), n]
    prev = 0
    for b in bounds:
        # subdivide [prev, b) into pieces no longer than max_window_s
        t0 = t[prev]
        while True:
            cut = int(np.searchsorted(t, t0 + max_window_s, side="left"))
            if cut >= b or cut <= prev:
                break
            starts.append(cut)
            prev, t0 = cut, t[cut]
        if b < n:
            starts.append(b)
        prev = b
    return np.asarray(sorted(set(starts)), dtype=int)


def revolution_envelope(
    t: np.ndarray,
    theta: np.ndarray,
    x: np.ndarray,
    speed_hz: np.ndarray | None = None,
    max_window_s: float = 1.0,
) -> Envelope:
    """Max and min of `x` over each shaft revolution (see `window_starts`)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    starts = window_starts(t, np.asarray(theta, dtype=float), max_window_s)
    if len(starts) == 0:
        z = np.zeros(0)
        return Envelope(z, z, z, z)
    upper = np.maximum.reduceat(x, starts)
    lower = np.minimum.reduceat(x, starts)
    counts = np.diff(np.append(starts, len(t)))
    tc = np.add.reduceat(t, starts) / counts
    if speed_hz is None:
        dtheta = np.diff(np.append(theta[starts], theta[-1]))
        dt = np.diff(np.append(t[starts], t[-1]))
        sp = np.where(dt > 0, dtheta / np.where(dt > 0, dt, 1.0) / TWO_PI, 0.0)
    else:
        sp = np.add.reduceat(np.asarray(speed_hz, dtype=float), starts) / counts
    # The last window is usually a partial revolution: drop it unless it is the only one.
    if len(starts) > 1:
        tc, sp, upper, lower = tc[:-1], sp[:-1], upper[:-1], lower[:-1]
    return Envelope(tc, sp, upper, lower)


# ---------------------------------------------------------------- peaks -----


@dataclass
class Peak:
    index: int
    x: float  # abscissa (e.g. speed [Hz])
    y: float  # height
    prominence: float


def find_peaks(
    x: np.ndarray, y: np.ndarray, min_prominence: float, min_separation: float = 0.0
) -> list[Peak]:
    """Local maxima of y(x) whose topographic prominence is at least `min_prominence`;
    of two peaks closer than `min_separation` in x only the higher is kept. Sorted by x."""
    y = np.asarray(y, dtype=float)
    x = np.asarray(x, dtype=float)
    n = len(y)
    cands: list[Peak] = []
    i = 1
    while i < n - 1:
        if y[i] > y[i - 1]:
            j = i
            while j + 1 < n and y[j + 1] == y[i]:  # plateau
                j += 1
            if j + 1 < n and y[j + 1] < y[i]:
                k = (i + j) // 2
                left = i - 1
                while left >= 0 and y[left] <= y[k]:
                    left -= 1
                right = j + 1
                while right < n and y[right] <= y[k]:
                    right += 1
                lmin = float(np.min(y[left + 1 : k + 1]))
                rmin = float(np.min(y[k:right]))
                prom = float(y[k]) - max(lmin, rmin)
                if prom >= min_prominence:
                    cands.append(Peak(k, float(x[k]), float(y[k]), prom))
            i = j + 1
        else:
            i += 1
    kept: list[Peak] = []
    for p in sorted(cands, key=lambda p: -p.y):
        if all(abs(p.x - q.x) >= min_separation for q in kept):
            kept.append(p)
    return sorted(kept, key=lambda p: p.x)


def smooth(y: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average over `width` samples (odd), edges shrink the window."""
    if width <= 1 or len(y) < 3:
        return np.asarray(y, dtype=float)
    width = min(width | 1, len(y) | 1)
    kernel = np.ones(width)
    num = np.convolve(y, kernel, mode="same")
    den = np.convolve(np.ones_like(y, dtype=float), kernel, mode="same")
    return num / den


# Mode -> signal in which the paper reports its peak (Table 3): 1 alpha, 2 beta, 3 beta, 4 alpha.
MODE_SIGNAL = {1: "alpha", 2: "beta", 3: "beta", 4: "alpha"}
# Linear modes at standstill of the steel configuration [Hz] (paper, MODEL.md §6): only used
# to name the peaks that were found, never to find them.
NOMINAL_MODES_HZ = {1: 6.79, 2: 7.73, 3: 12.73, 4: 13.25}


@dataclass
class ModePeak:
    mode: int
    signal: str
    speed_hz: float
    amplitude_rad: float
    t_s: float
    prominence_rad: float


def resonance_peaks(
    env: dict[str, Envelope],
    rel_prominence: float = 0.08,
    min_separation_hz: float = 0.3,
    smooth_windows: int = 3,
) -> dict[str, list[Peak]]:
    """Resonance peaks (speed, amplitude) of each envelope amplitude vs speed: local maxima
    whose prominence is at least `rel_prominence` of that signal's largest amplitude."""
    out: dict[str, list[Peak]] = {}
    for name, e in env.items():
        if len(e.amplitude) < 3:
            out[name] = []
            continue
        a = smooth(e.amplitude, smooth_windows)
        out[name] = find_peaks(e.speed_hz, a, rel_prominence * float(np.max(a)), min_separation_hz)
        for p in out[name]:  # report the unsmoothed height at the peak
            p.y = float(e.amplitude[p.index])
    return out


def assign_modes(
    peaks: dict[str, list[Peak]],
    env: dict[str, Envelope],
    reference_hz: dict[int, float] | None = None,
    max_distance_hz: float = 1.5,
) -> dict[int, ModePeak | None]:
    """Name the found peaks after the paper's modes: for each mode, the peak of its signal
    (MODE_SIGNAL) nearest to the reference frequency, within `max_distance_hz`."""
    ref = reference_hz or NOMINAL_MODES_HZ
    out: dict[int, ModePeak | None] = {}
    used: set[tuple[str, int]] = set()
    for mode in sorted(ref):
        sig = MODE_SIGNAL[mode]
        best: Peak | None = None
        for p in peaks.get(sig, []):
            if (sig, p.index) in used or abs(p.x - ref[mode]) > max_distance_hz:
                continue
            if best is None or abs(p.x - ref[mode]) < abs(best.x - ref[mode]):
                best = p
        if best is None:
            out[mode] = None
            continue
        used.add((sig, best.index))
        e = env[sig]
        out[mode] = ModePeak(mode, sig, best.x, best.y, float(e.t_s[best.index]), best.prominence)
    return out


# ---------------------------------------------------------------- release test (eq. 39) -----


@dataclass
class ReleasePoint:
    """One local damped-sine fit through three successive extrema."""

    t_s: float  # [s] time of the middle extremum
    amplitude: float  # [signal unit] amplitude about the fitted offset at t_s
    freq_hz: float  # [Hz] damped frequency 1 / (t3 - t1)
    freq_undamped_hz: float  # [Hz] f_d / sqrt(1 - zeta^2)
    zeta: float  # [1] damping ratio


def noise_sigma(x: np.ndarray) -> float:
    """Robust estimate of white-noise sigma from the second difference (smooth parts cancel)."""
    if len(x) < 4:
        return 0.0
    d2 = np.diff(np.asarray(x, dtype=float), 2)
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def extrema(
    t: np.ndarray, x: np.ndarray, offset: float, threshold: float
) -> list[tuple[float, float]]:
    """Alternating extrema of x about `offset`: one per lobe where |x - offset| > threshold
    (hysteresis against noise), refined by a least-squares parabola over the samples within
    40 % of the lobe's half-width of the peak sample. Returns (time, value) pairs."""
    x0 = np.asarray(x, dtype=float) - offset
    state = 0
    lobes: list[tuple[int, int, int]] = []  # (sign, start, end)
    start = 0
    for i, v in enumerate(x0):
        s = 1 if v > threshold else (-1 if v < -threshold else 0)
        if s != 0 and s != state:
            if state != 0:
                lobes.append((state, start, i))
            state, start = s, i
    if state != 0:
        lobes.append((state, start, len(x0)))
    out: list[tuple[float, float]] = []
    # A lobe cut by the start or end of the record may not contain its extremum: drop it.
    if lobes and lobes[-1][2] == len(x0):
        lobes = lobes[:-1]
    if lobes and lobes[0][1] == 0:
        lobes = lobes[1:]
    for sign, a, b in lobes:
        seg = sign * x0[a:b]
        k = a + int(np.argmax(seg))
        half = max(1, int(0.4 * (b - a) / 2))
        lo, hi = max(0, k - half), min(len(x0), k + half + 1)
        if hi - lo >= 3:
            tt = t[lo:hi] - t[k]
            c2, c1, c0 = np.polyfit(tt, x0[lo:hi], 2)
            if c2 != 0 and abs(-c1 / (2 * c2)) <= (tt[-1] - tt[0]):
                tp = -c1 / (2 * c2)
                out.append((float(t[k] + tp), float(c0 - c1 * c1 / (4 * c2) + offset)))
                continue
        out.append((float(t[k]), float(x[k])))
    return out


def release_fit(
    t: np.ndarray, x: np.ndarray, min_amplitude: float = 0.0, offset: float | None = None
) -> list[ReleasePoint]:
    """Frequency and damping vs amplitude from a free decay, by the paper's method (eq. 39):
    through each three successive extrema (x1, x2, x3 at t1 < t2 < t3) a damped sine
    x = c + a e^{-zeta w t} sin(w_d t + phi) is fitted locally. Successive extrema of such a
    signal are half a damped period apart and shrink by r = e^{-delta/2} about c, so

        r = (x3 - x2) / (x1 - x2),  delta = -2 ln r,  zeta = delta / sqrt(4 pi^2 + delta^2),
        f_d = 1 / (t3 - t1),        c = x1 - (x1 - x2) / (1 + r),  amplitude = |x2 - c|.

    Fits below `min_amplitude` or below 6 noise sigmas are not reported."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if len(t) < 8:
        return []
    sigma = noise_sigma(x)
    if offset is None:
        tail = x[int(0.8 * len(x)) :]
        offset = float(np.median(tail))
    peak = float(np.max(np.abs(x - offset)))
    threshold = max(3.0 * sigma, 0.02 * peak)
    ex = extrema(t, x, offset, threshold)
    floor = max(min_amplitude, 6.0 * sigma)
    pts: list[ReleasePoint] = []
    for (t1, x1), (t2, x2), (t3, x3) in zip(ex, ex[1:], ex[2:], strict=False):
        d12, d32 = x1 - x2, x3 - x2
        if d12 == 0 or t3 <= t1:
            continue
        r = d32 / d12
        if not 0.0 < r < 1.0:  # growing or non-alternating: not a free decay here
            continue
        delta = -2.0 * math.log(r)
        zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
        fd = 1.0 / (t3 - t1)
        c = x1 - d12 / (1.0 + r)
        amp = abs(x2 - c)
        if amp < floor:
            break
        pts.append(ReleasePoint(t2, amp, fd, fd / math.sqrt(1.0 - zeta**2), zeta))
    return pts


# ---------------------------------------------------------------- fundamental harmonic -----


@dataclass
class HarmonicPoint:
    t_s: float
    speed_hz: float
    amplitude: float  # [signal unit] of the 1x (synchronous) component
    phase_rad: float  # x ~ amplitude cos(theta + phase)
    direction: str  # "up", "down" or "" (dwell of a stepped sweep: compared with the last)


def harmonic_vs_speed(
    t: np.ndarray,
    theta: np.ndarray,
    x: np.ndarray,
    revs_per_window: int = 4,
    min_speed_hz: float = 0.5,
    steady_tol_hz: float = 0.02,
) -> list[HarmonicPoint]:
    """Fundamental (1x shaft speed) amplitude and phase over windows of whole revolutions,
    by least squares on [cos theta, sin theta, 1]. Stepped sweeps (dwells at constant speed)
    give one point per dwell, from its last window (steady state); continuous sweeps give one
    point per window. `direction` is the sign of the speed change."""
    t = np.asarray(t, dtype=float)
    theta = np.asarray(theta, dtype=float)
    x = np.asarray(x, dtype=float)
    if len(t) < 4:
        return []
    rev = np.floor((theta - theta[0]) / (TWO_PI * revs_per_window)).astype(np.int64)
    starts = np.concatenate(([0], np.flatnonzero(np.diff(rev) != 0) + 1))
    raw: list[tuple[float, float, float, float, float, float]] = []  # t, f, f0, f1, amp, ph
    for a, b in itertools.pairwise(starts):  # drops the partial last window
        if b - a < 8:
            continue
        dt = t[b - 1] - t[a]
        if dt <= 0:
            continue
        f = (theta[b - 1] - theta[a]) / dt / TWO_PI
        if f < min_speed_hz:
            continue
        th = theta[a:b]
        basis = np.column_stack((np.cos(th), np.sin(th), np.ones_like(th)))
        coef, *_ = np.linalg.lstsq(basis, x[a:b], rcond=None)
        amp = math.hypot(coef[0], coef[1])
        ph = math.atan2(-coef[1], coef[0])
        mid = (a + b) // 2
        f0 = (theta[mid] - theta[a]) / max(t[mid] - t[a], 1e-12) / TWO_PI
        f1 = (theta[b - 1] - theta[mid]) / max(t[b - 1] - t[mid], 1e-12) / TWO_PI
        raw.append((float(0.5 * (t[a] + t[b - 1])), f, f0, f1, amp, ph))
    # Group runs of windows at one speed (dwells); a single window right before or after a
    # dwell straddles a speed step and is dropped, other single windows are sweep points.
    groups: list[tuple[int, int]] = []
    i = 0
    while i < len(raw):
        j = i
        while j + 1 < len(raw) and abs(raw[j + 1][1] - raw[i][1]) < steady_tol_hz:
            j += 1
        groups.append((i, j))
        i = j + 1
    is_dwell = [j > i for i, j in groups]
    points: list[HarmonicPoint] = []
    last_f: float | None = None
    for g, (i, j) in enumerate(groups):
        if is_dwell[g]:  # keep its last (most settled) window
            tm, f, _, _, amp, ph = raw[j]
            direction = "" if last_f is None else ("up" if f > last_f else "down")
        else:
            near_dwell = (g > 0 and is_dwell[g - 1]) or (g + 1 < len(groups) and is_dwell[g + 1])
            if near_dwell:
                continue
            tm, f, f0, f1, amp, ph = raw[i]
            direction = "up" if f1 > f0 else "down"
        points.append(HarmonicPoint(tm, f, amp, ph, direction))
        last_f = f
    return points


# ---------------------------------------------------------------- chamber regulation -----


@dataclass
class RegulationStep:
    t_start_s: float
    t_end_s: float
    setpoint_from_degc: float
    setpoint_degc: float
    overshoot_degc: float  # beyond the set-point in the direction of the step (>= 0)
    min_degc: float  # lowest temperature in the segment (undershoot of a cooling step)
    settling_time_s: float | None  # first entry into +-band after the step
    max_abs_err_after_settling_degc: float | None  # from that entry to the segment's end
    rms_err_after_settling_degc: float | None
    stays_in_band: bool | None  # max |err| after settling <= band


def chamber_regulation(
    t: np.ndarray,
    temp_degc: np.ndarray,
    setpoint_degc: np.ndarray,
    band_degc: float = 0.3,
    off_below_degc: float = 1.0,
) -> list[RegulationStep]:
    """Per constant-set-point segment: overshoot, settling time (first entry into +-band),
    and the largest and RMS error from then on. The first segment's 'step' is from the
    starting temperature. Segments with a set-point below `off_below_degc` (loop off, as
    rig_sil writes 0) are skipped."""
    t = np.asarray(t, dtype=float)
    T = np.asarray(temp_degc, dtype=float)
    sp = np.asarray(setpoint_degc, dtype=float)
    if len(t) == 0:
        return []
    change = np.flatnonzero(np.abs(np.diff(sp)) > 1e-9) + 1
    bounds = [0, *change.tolist(), len(t)]
    steps: list[RegulationStep] = []
    for a, b in itertools.pairwise(bounds):
        target = float(sp[a])
        if b - a < 2 or not math.isfinite(target) or target < off_below_degc:
            continue
        before = float(sp[a - 1]) if a > 0 and sp[a - 1] >= off_below_degc else float(T[a])
        sign = 1.0 if target >= before else -1.0
        err = T[a:b] - target
        overshoot = max(0.0, float(np.max(sign * err)))
        inside = np.flatnonzero(np.abs(err) <= band_degc)
        if len(inside) == 0:
            ts = mx = rms = None
            stays = None
        else:
            k = int(inside[0])
            ts = float(t[a + k] - t[a])
            tail = err[k:]
            mx = float(np.max(np.abs(tail)))
            rms = float(np.sqrt(np.mean(tail**2)))
            stays = mx <= band_degc
        steps.append(
            RegulationStep(
                float(t[a]),
                float(t[b - 1]),
                before,
                target,
                overshoot,
                float(np.min(T[a:b])),
                ts,
                mx,
                rms,
                stays,
            )
        )
    return steps


# ---------------------------------------------------------------- speed tracking -----


@dataclass
class FaultEvent:
    """The controller's sticky fault word changed (CTRL_STATUS.Faults)."""

    t_s: float
    bits: int
    names: list[str]  # the DBC names of the bits set now (value table CTRL_F_BIT)
    new: list[str]  # the names that were not set before


def fault_events(t: np.ndarray, faults: np.ndarray) -> list[FaultEvent]:
    """Every change of the fault word, with the faults named from the DBC."""
    from rig_host.dbc_enums import fault_names

    out: list[FaultEvent] = []
    prev = 0
    f = np.nan_to_num(np.asarray(faults, dtype=float), nan=0.0).astype(np.int64)
    for i in np.flatnonzero(np.diff(f, prepend=0) != 0):
        bits = int(f[i]) & 0xFFFFFFFF
        out.append(
            FaultEvent(float(t[i]), bits, fault_names(bits), fault_names(bits & ~prev & 0xFFFFFFFF))
        )
        prev = bits
    return out


@dataclass
class Tracking:
    rms_err_hz: float
    max_abs_err_hz: float
    mean_err_hz: float  # measured - reference: negative = lagging in a ramp-up
    samples: int


def speed_tracking(
    t: np.ndarray, speed_hz: np.ndarray, ref_hz: np.ndarray, skip_s: float = 1.0
) -> Tracking | None:
    """Tracking error of the shaft speed against the controller reference, ignoring the first
    `skip_s` after the reference starts moving (start-up transient)."""
    t = np.asarray(t, dtype=float)
    err = np.asarray(speed_hz, dtype=float) - np.asarray(ref_hz, dtype=float)
    moving = np.flatnonzero(np.abs(np.asarray(ref_hz)) > 1e-9)
    if len(moving) == 0:
        return None
    keep = t >= t[moving[0]] + skip_s
    if not np.any(keep):
        return None
    e = err[keep]
    return Tracking(
        float(np.sqrt(np.mean(e**2))), float(np.max(np.abs(e))), float(np.mean(e)), len(e)
    )


# ---------------------------------------------------------------- whole run -----


def json_safe(obj: Any, where: str = "", bad: list[str] | None = None) -> Any:
    """obj with every non-finite float replaced by None (JSON null; bare NaN is no JSON), the
    path of each replaced value appended to `bad`."""
    if isinstance(obj, float | np.floating):
        v = float(obj)
        if math.isfinite(v):
            return v
        if bad is not None:
            bad.append(where or "value")
        return None
    if isinstance(obj, dict):
        return {k: json_safe(v, f"{where}.{k}" if where else str(k), bad) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v, f"{where}[{i}]", bad) for i, v in enumerate(obj)]
    return obj


@dataclass
class RunAnalysis:
    source: str
    label: str
    kind: str  # "ramp", "sweep", "release", "constant", "idle"
    meta: dict[str, str] = field(default_factory=dict)
    issues: list[str] = field(default_factory=list)
    envelopes: dict[str, Envelope] = field(default_factory=dict)
    peaks: dict[str, list[Peak]] = field(default_factory=dict)
    modes: dict[int, ModePeak | None] = field(default_factory=dict)
    release: dict[str, list[ReleasePoint]] = field(default_factory=dict)
    harmonics: dict[str, list[HarmonicPoint]] = field(default_factory=dict)
    chambers: dict[str, list[RegulationStep]] = field(default_factory=dict)
    tracking: Tracking | None = None
    faults: list[FaultEvent] = field(default_factory=list)
    summary: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (arrays as lists; envelopes included for replotting)."""

        def arr(a: np.ndarray) -> list[float]:
            return [round(float(v), 9) for v in a]

        return json_safe(
            {
                "source": self.source,
                "label": self.label,
                "kind": self.kind,
                "meta": self.meta,
                "issues": self.issues,
                "summary": self.summary,
                "modes": {str(k): (asdict(v) if v else None) for k, v in self.modes.items()},
                "peaks": {k: [asdict(p) for p in v] for k, v in self.peaks.items()},
                "release": {k: [asdict(p) for p in v] for k, v in self.release.items()},
                "harmonics": {k: [asdict(p) for p in v] for k, v in self.harmonics.items()},
                "chambers": {k: [asdict(s) for s in v] for k, v in self.chambers.items()},
                "tracking": asdict(self.tracking) if self.tracking else None,
                "faults": [asdict(e) for e in self.faults],
                "envelopes": {
                    k: {
                        "t_s": arr(e.t_s),
                        "speed_hz": arr(e.speed_hz),
                        "upper": arr(e.upper),
                        "lower": arr(e.lower),
                    }
                    for k, e in self.envelopes.items()
                },
            }
        )

    def note_nonfinite(self) -> None:
        """Record, as an input problem, every result that came out NaN/Inf (written as null)."""
        bad: list[str] = []
        self.issues = [i for i in self.issues if not i.startswith("results not finite")]
        json_safe(self.to_json(), "", bad)
        if bad:
            shown = ", ".join(sorted({b.split("[")[0] for b in bad})[:6])
            self.issues.append(
                f"results not finite (written as null): {len(bad)} value(s) in {shown}; "
                "the input has no finite samples there"
            )


def classify(t: np.ndarray, speed_hz: np.ndarray) -> str:
    """ramp (up to its highest speed, the speed grows over > 5 Hz, mostly monotonic and
    without dwells; whatever follows the top, a stop or run-down, does not count), sweep
    (both directions, or steps with dwells), release (no rotation), constant (one speed),
    idle (nothing rotating, nothing moving)."""
    s = np.asarray(speed_hz, dtype=float)
    s = s[np.isfinite(s)]  # missing samples (NaN) say nothing about the profile
    if len(s) == 0:
        return "idle"
    smax = float(np.max(np.abs(s)))
    if smax < 0.5:
        return "release"
    span = float(np.max(s) - np.min(s))
    if span < 0.5:
        return "constant"
    top = ramp_top_index(s)
    # from the last standstill (or lowest speed) before the top: waiting for the chambers
    # before a ramp is no dwell of a sweep
    low = float(np.min(s[: top + 1]))
    start = int(np.flatnonzero(s[: top + 1] <= low + 0.01 * span)[-1])
    rise = s[start : top + 1]
    step = max(1, len(rise) // 200)
    ds = np.diff(rise[::step])
    up = float(np.sum(ds[ds > 0]))
    down = float(-np.sum(ds[ds < 0]))
    rise_span = float(np.max(rise) - np.min(rise)) if len(rise) else 0.0
    # a stepped sweep dwells: many windows without change between the steps
    dwelling = float(np.mean(np.abs(ds) < 1e-3 * max(rise_span, 1e-9))) if len(ds) else 1.0
    if rise_span > 5.0 and down < 0.1 * up and dwelling < 0.5:
        return "ramp"
    return "sweep"


def ramp_top_index(speed_hz: np.ndarray) -> int:
    """The sample where a ramp-up reaches its highest speed (first time within 0.1 % of it):
    what comes after (a hold, a stop, a run-down) is not the ramp."""
    s = np.asarray(speed_hz, dtype=float)
    if len(s) == 0 or not np.any(np.isfinite(s)):
        return 0
    top = float(np.nanmax(s))
    return int(np.flatnonzero(s >= top - 1e-3 * max(abs(top), 1e-9))[0])


def analyze(
    run: Any,
    label: str = "",
    reference_hz: dict[int, float] | None = None,
    band_degc: float = 0.3,
    kind: str | None = None,
) -> RunAnalysis:
    """Everything that applies to this run (a logio.RunData); `kind` overrides `classify`
    (or the run's metadata `kind`)."""
    if run.meta.get("table") == "sweep":
        return analyze_sweep_table(run, label, reference_hz)
    t = run.get("t_s")
    speed = run.columns.get("speed_hz", np.zeros_like(t))
    kind = kind or run.meta.get("kind") or classify(t, speed)
    res = RunAnalysis(
        str(run.source),
        label or run.meta.get("label", "") or run.source.stem,
        kind,
        meta=dict(run.meta),
        issues=list(run.issues),
    )
    theta = run.columns.get("theta_rad")
    # a ramp-up is judged up to its top speed, not on the run-down after a stop
    upto = ramp_top_index(speed) + 1 if kind == "ramp" else len(t)
    if upto < len(t):
        res.summary["ramp_top_s"] = float(t[upto - 1])
    for sig in ("alpha", "beta"):
        col = f"{sig}_rad"
        if col not in run.columns:
            continue
        x = run.columns[col]
        if theta is not None and kind != "release":
            res.envelopes[sig] = revolution_envelope(t[:upto], theta[:upto], x[:upto], speed[:upto])
            res.harmonics[sig] = harmonic_vs_speed(t, theta, x)
        elif kind == "release":
            res.release[sig] = release_fit(t, x)
            zeros = np.zeros_like(t)
            res.envelopes[sig] = revolution_envelope(t, zeros, x, zeros, max_window_s=0.1)
    if kind in ("ramp", "sweep") and res.envelopes:
        res.peaks = resonance_peaks(res.envelopes)
        res.modes = assign_modes(res.peaks, res.envelopes, reference_hz)
    for ch in ("a", "b"):
        tc, spc = f"chamber_{ch}_degc", f"setpoint_{ch}_degc"
        if tc in run.columns and spc in run.columns:
            res.chambers[ch] = chamber_regulation(t, run.columns[tc], run.columns[spc], band_degc)
    if "speed_ref_hz" in run.columns and "speed_hz" in run.columns:
        res.tracking = speed_tracking(t, speed, run.columns["speed_ref_hz"])
    if "ctrl_faults" in run.columns:
        res.faults = fault_events(t, run.columns["ctrl_faults"])
    for sig, e in res.envelopes.items():
        if len(e.amplitude):
            res.summary[f"{sig}_max_amplitude_rad"] = float(np.max(e.amplitude))
    res.summary["duration_s"] = float(t[-1] - t[0]) if len(t) else 0.0
    res.summary["max_speed_hz"] = float(np.max(speed)) if len(speed) else 0.0
    res.note_nonfinite()
    return res


def analyze_sweep_table(
    run: Any, label: str = "", reference_hz: dict[int, float] | None = None
) -> RunAnalysis:
    """A steady-state sweep given as one row per speed (speed_hz, alpha_amp_rad, beta_amp_rad,
    in the order swept; `hil_plant_sim --sweep-hz`). The up and down branches are searched
    for peaks separately; each mode's peak is the larger of the two (the paper's Table 3
    reports the largest steady-state amplitude reached)."""
    speed = run.get("speed_hz")
    res = RunAnalysis(
        str(run.source),
        label or run.source.stem,
        "sweep",
        meta=dict(run.meta),
        issues=list(run.issues),
    )
    d = np.diff(speed)
    direction = ["", *["up" if v > 0 else ("down" if v < 0 else "") for v in d]]
    # A repeated speed (the turn of an up/down sweep) starts the branch that follows it;
    # the first row belongs to the first branch.
    for i in range(len(direction) - 2, -1, -1):
        if direction[i] == "" or (i > 0 and d[i - 1] == 0):
            direction[i] = direction[i + 1]
    branches: dict[str, np.ndarray] = {
        b: np.asarray([k for k, dd in enumerate(direction) if dd == b], dtype=int)
        for b in ("up", "down")
    }
    for sig in ("alpha", "beta"):
        col = f"{sig}_amp_rad"
        if col not in run.columns:
            continue
        amp = run.columns[col]
        res.harmonics[sig] = [
            HarmonicPoint(float(k), float(speed[k]), float(amp[k]), 0.0, direction[k])
            for k in range(len(speed))
        ]
        res.summary[f"{sig}_max_amplitude_rad"] = float(np.max(amp)) if len(amp) else 0.0
    best: dict[int, ModePeak | None] = {}
    for b, idx in branches.items():
        if len(idx) < 3:
            continue
        env = {
            sig: Envelope(
                idx.astype(float),
                speed[idx],
                run.columns[f"{sig}_amp_rad"][idx],
                -run.columns[f"{sig}_amp_rad"][idx],
            )
            for sig in ("alpha", "beta")
            if f"{sig}_amp_rad" in run.columns
        }
        if b == "up" or not res.envelopes:
            res.envelopes = env
        peaks = resonance_peaks(env, smooth_windows=1)
        for sig, pk in peaks.items():
            res.peaks[f"{sig}_{b}"] = pk
        for mode, m in assign_modes(peaks, env, reference_hz).items():
            if m is not None and (
                best.get(mode) is None or m.amplitude_rad > best[mode].amplitude_rad
            ):  # type: ignore[union-attr]
                best[mode] = m
            best.setdefault(mode, None)
    res.modes = best
    res.summary["max_speed_hz"] = float(np.max(speed)) if len(speed) else 0.0
    res.summary["duration_s"] = 0.0
    res.note_nonfinite()
    return res
