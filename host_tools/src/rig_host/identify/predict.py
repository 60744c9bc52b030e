"""What the model predicts for one case (configuration, temperature): a task function.

`predict_case` runs on a Dask worker (rig_host.tasks) and needs only the plant's two C tools
(`build/hil_plant_sma_modulus`, `build/hil_plant_sim`, same path on every worker): the plant
configuration travels with the task as text.
"""

from __future__ import annotations

import io
import math
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rig_host.identify.model import DEG, IdentifyError, config_text, mode1_shape, rig_params_of

# The modulus grid the harmonic balance interpolates (spring amplitude [mm]); the law is
# rate independent (hil_plant/README.md), so one frequency serves.
MODULUS_AMPS_MM = "0.02,0.05,0.1,0.2,0.35,0.5,0.75,1,1.25,1.5,1.75,2,2.5,3,4,5,6"
MODULUS_FREQ_HZ = "10"
HB_RANGE_HZ = (5.0, 15.5)
MODE_SPLIT_HZ = 10.0  # modes 1-2 below, 3-4 above (Table 3)
MODES = {1: ("alpha_deg", 0.0, MODE_SPLIT_HZ), 2: ("beta_deg", 0.0, MODE_SPLIT_HZ),
         3: ("beta_deg", MODE_SPLIT_HZ, 99.0), 4: ("alpha_deg", MODE_SPLIT_HZ, 99.0)}  # fmt: skip
RELEASE_START_DEG = 1.45  # first-mode release amplitude: the first eq.-39 fit lands near 1 deg
RELEASE_REACH_DEG = 1.0  # the rig's releases reach ~1 deg: the local fits must cover it
RELEASE_MAX_START_DEG = 3.5  # a heavily damped decay is released higher, up to this
RELEASE_TREND_MAX_DEG = 1.3  # the trend is fitted through the local fits up to this amplitude
RELEASE_S = 8.0  # simulated decay [s]
RELEASE_MIN_POINTS = 4
RELEASE_OUTLIER_MAD = 4.0  # a local fit this many MADs off the trend is dropped (mode beats)


@dataclass(frozen=True)
class Tools:
    sim: str  # build/hil_plant_sim
    modulus: str  # build/hil_plant_sma_modulus


@dataclass(frozen=True)
class CaseRequest:
    config: str  # "steel" or "sma"
    temp_c: float  # air = spring = magnet temperature [degC]
    plant: dict[str, float]  # every plant field of this configuration
    config_file: str  # the same as a plant configuration file (for the C tools)
    tools: Tools
    peaks: bool = True  # steady peaks by harmonic balance
    release: bool = False  # release trend in the time domain
    ramps: tuple[tuple[float, float, float], ...] = ()  # ramp-ups F0, F1, s (time domain)


@dataclass
class ReleaseTrend:
    amp_deg: np.ndarray  # amplitude of each eq.-39 fit [deg]
    zeta: np.ndarray  # damping ratio [-]
    f_hz: np.ndarray  # undamped frequency [Hz]
    # per sample of the decay: the largest |alpha| from there to the end [deg] and the least
    # of the four spring tensions [N] (empty for a measured release: no tensions in a log)
    rest_max_deg: np.ndarray = field(default_factory=lambda: np.empty(0))
    tension_min_n: np.ndarray = field(default_factory=lambda: np.empty(0))

    def least_tension_n(self, amp_deg: float) -> float:
        """The least spring tension [N] once the decay stays at or below amp_deg."""
        sel = self.rest_max_deg <= amp_deg
        return float(np.min(self.tension_min_n[sel])) if np.any(sel) else math.nan

    def at(self, amp_deg: float, what: str) -> float:
        """Smoothed trend at amp_deg: least-squares quadratic in amplitude through the local
        fits up to RELEASE_TREND_MAX_DEG, once refitted without the fits more than
        RELEASE_OUTLIER_MAD median absolute deviations off it (a local fit across a beat
        with another mode reads a wrong half period)."""
        keep = self.amp_deg <= RELEASE_TREND_MAX_DEG
        x, y = self.amp_deg[keep], (self.zeta if what == "zeta" else self.f_hz)[keep]
        if len(x) < RELEASE_MIN_POINTS:
            return math.nan
        deg = 2 if len(x) >= 6 else 1
        c = np.polyfit(x, y, deg)
        r = y - np.polyval(c, x)
        mad = float(np.median(np.abs(r - np.median(r))))
        good = np.abs(r) <= RELEASE_OUTLIER_MAD * 1.4826 * mad if mad > 0 else np.ones_like(x, bool)
        if RELEASE_MIN_POINTS <= int(good.sum()) < len(x):
            x, y = x[good], y[good]
            deg = 2 if len(x) >= 6 else 1
            c = np.polyfit(x, y, deg)
        lo, hi = float(np.min(x)), float(np.max(x))
        a = min(max(amp_deg, lo), hi)  # no extrapolation beyond the measured range
        return float(np.polyval(c, a))


@dataclass
class CasePrediction:
    config: str
    temp_c: float
    peaks: dict[str, dict[int, tuple[float, float]]] = field(default_factory=dict)
    # direction ("up"/"down") -> mode -> (amplitude [deg], frequency [Hz])
    release: ReleaseTrend | None = None
    ramp_peaks: dict[tuple[float, float, float], dict[int, tuple[float, float]]] = field(
        default_factory=dict
    )
    branch: dict[str, list[float]] = field(default_factory=dict)  # HB curves for the plots
    seconds: float = 0.0
    note: str = ""

    def peak(self, mode: int, sweep: str) -> tuple[float, float]:
        """(amp, f) of a mode in the up or down sweep, or the larger of both ("max")."""
        cands = [self.peaks[d][mode] for d in ("up", "down") if mode in self.peaks.get(d, {})]
        if sweep in ("up", "down"):
            cands = [self.peaks[sweep][mode]] if mode in self.peaks.get(sweep, {}) else []
        if not cands:
            return math.nan, math.nan
        return max(cands, key=lambda v: v[0])


def _modulus_table(req: CaseRequest, cfg: Path, scratch: Path) -> object:
    from rig_host.sma_modulus import ModulusTable

    out = scratch / "modulus.csv"
    cmd = [req.tools.modulus, "--params", str(cfg), "--temps-degc", f"{req.temp_c:g}",
           "--amps-mm", MODULUS_AMPS_MM, "--freqs-hz", MODULUS_FREQ_HZ,
           "--out", str(out)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise IdentifyError(f"{' '.join(cmd)}: {proc.stderr.strip()}")
    return ModulusTable.from_csv(out)


GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
PEAK_TOL_HZ = 0.004  # golden-section refinement of an interior peak [Hz]


def _fold_at(res: object, i: int, step: int) -> np.ndarray | None:
    """The fold (z, speed) between branch points i and i + step, if one lies there."""
    lo = min(i, i + step)
    for fold in res.branch.folds:  # type: ignore[attr-defined]
        if fold.index == lo:
            return np.asarray(fold.y, dtype=float)
    return None


@dataclass
class _Stretch:
    """The quasi-static path on one side of a sweep point: it runs along the branch toward
    branch point `toward` up to speed `end_hz`; `end_y` is the solution there when it is
    known (the neighbour itself, or the fold the path jumps from), None where the path lands
    after a jump (solved for)."""

    end_hz: float
    toward: int
    end_y: np.ndarray | None = None


def _stretch(res: object, idx: np.ndarray, j: int, side: int) -> _Stretch | None:
    """The path on one side (-1: before, +1: after) of sweep point j: up to the next visited
    point when that is the branch neighbour of idx[j]; after a jump that landed at j, back to
    the speed of the jump (the fold the sweep left), on the branch j is on; before a jump, on
    to the fold it jumps at. None at the sweep's ends."""
    if not 0 <= j + side < len(idx):
        return None
    step = 1 if idx[-1] > idx[0] else -1  # the sweep walks the branch this way
    i = int(idx[j])
    nb = i + side * step
    f = res.f_hz  # type: ignore[attr-defined]
    if not 0 <= nb < len(f):
        return None
    if int(idx[j + side]) == nb:
        return _Stretch(float(f[nb]), nb, res.branch.y[nb])  # type: ignore[attr-defined]
    if side > 0:  # the path goes on to the fold right after j and jumps there
        fold = _fold_at(res, i, step)
        return None if fold is None else _Stretch(float(fold[-1]), nb, fold)
    fold = _fold_at(res, int(idx[j - 1]), step)  # the fold the sweep jumped from
    if fold is None or not min(f[i], f[nb]) <= fold[-1] <= max(f[i], f[nb]):
        return None
    return _Stretch(float(fold[-1]), nb)


def _refine(model: object, res: object, idx: np.ndarray, key: str, j: int) -> tuple[float, float]:
    """The sweep's peak near its largest branch point j: the maximum of the amplitude along
    the quasi-static path through j (golden-section search on Newton solutions at fixed speed,
    seeded from the branch j is on). The branch's own points are up to 0.15 Hz apart and a
    1 %-damped peak is 0.14 Hz wide; near a jump the path ends at the fold's speed (refined by
    the continuation), not at the last branch point before it, so the peak moves smoothly
    with the parameters."""
    from rig_host.continuation import ContinuationError, newton_fixed_lam
    from rig_host.harmonic_balance import RAD2DEG, SCALE

    f_all = res.f_hz  # type: ignore[attr-defined]
    y_all = res.branch.y  # type: ignore[attr-defined]
    i0 = int(idx[j])
    f0 = float(f_all[i0])
    k = 0 if key == "alpha_deg" else 1

    def amp_of(y: np.ndarray) -> float:
        z = y[:8] / SCALE
        return math.hypot(z[k], z[k + 4]) * RAD2DEG

    amp0 = amp_of(y_all[i0])
    sides = [st for st in (_stretch(res, idx, j, -1), _stretch(res, idx, j, +1)) if st]
    if not sides:
        return amp0, f0

    def amp_at(fq: float) -> float:
        st = next((st for st in sides if (fq - f0) * (st.end_hz - f0) > 0), None)
        if st is None:
            return amp0
        if st.end_y is not None and fq == st.end_hz:
            return amp_of(st.end_y)
        other = y_all[st.toward] if st.end_y is None else st.end_y
        w = (fq - f0) / (float(other[-1]) - f0)
        guess = y_all[i0] + w * (other - y_all[i0])
        guess[8] = fq
        try:
            sol, _ = newton_fixed_lam(model.residual, guess)  # type: ignore[attr-defined]
        except (ContinuationError, np.linalg.LinAlgError):
            return -math.inf  # no solution found there (at a fold's singular Jacobian)
        return amp_of(sol)

    cands = [(amp0, f0)] + [(amp_at(st.end_hz), st.end_hz) for st in sides]
    ends = [st.end_hz for st in sides]
    a, b = min(min(ends), f0), max(max(ends), f0)
    c, d = b - GOLDEN * (b - a), a + GOLDEN * (b - a)
    fc, fd = amp_at(c), amp_at(d)
    while b - a > PEAK_TOL_HZ:
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - GOLDEN * (b - a)
            fc = amp_at(c)
        else:
            a, c, fc = c, d, fd
            d = a + GOLDEN * (b - a)
            fd = amp_at(d)
    cands += [(fc, c), (fd, d)]
    best = max(cands)
    return best[0], best[1]


def hb_peaks(req: CaseRequest, modulus: object | None) -> tuple[dict, dict[str, list[float]]]:
    from rig_host.continuation import ContinuationError
    from rig_host.harmonic_balance import HBError, RotorHB, solve_response

    try:
        model = RotorHB(rig_params_of(req.plant), req.config, req.temp_c, modulus)  # type: ignore[arg-type]
        res = solve_response(model, *HB_RANGE_HZ, hill=False)
    except (HBError, ContinuationError, np.linalg.LinAlgError) as exc:
        raise IdentifyError(f"{req.config} {req.temp_c:g} degC: harmonic balance: {exc}") from None
    amp = res.amplitudes()
    out: dict[str, dict[int, tuple[float, float]]] = {}
    for name, direction in (("up", 1), ("down", -1)):
        idx = res.sweep(direction)
        f = res.f_hz[idx]
        modes: dict[int, tuple[float, float]] = {}
        for mode, (key, lo, hi) in MODES.items():
            sel = np.flatnonzero((f >= lo) & (f < hi))
            if len(sel) < 3:
                continue
            a = amp[key][idx]
            j = sel[int(np.argmax(a[sel]))]
            modes[mode] = _refine(model, res, idx, key, int(j))
        out[name] = modes
    branch = {"f_hz": res.f_hz.tolist(), "alpha_deg": amp["alpha_deg"].tolist(),
              "beta_deg": amp["beta_deg"].tolist(),
              "up": res.sweep(1).tolist(), "down": res.sweep(-1).tolist()}  # fmt: skip
    return out, branch


def release_x_mm_per_deg(req: CaseRequest, modulus: object | None) -> float:
    """The housing's displacement [mm] per degree of tilt in the first undamped mode's shape at
    standstill, the springs at their storage stiffness at 2 mm (SMA: the modulus table)."""
    from rig_host.rig_params import sma_lateral_transverse_stiffness_n_m

    if req.config == "steel":
        spring = rig_params_of(req.plant).steel_lateral_stiffness_n_m()  # type: ignore[attr-defined]
    else:
        fs0, ks, _ = modulus.lookup(req.temp_c, np.array([2e-3]), np.array([10.0]))  # type: ignore[attr-defined]
        spring = float(2.0 * ks[0] + sma_lateral_transverse_stiffness_n_m(float(fs0[0])))
    return float(mode1_shape(req.plant, spring)[2] * DEG * 1e3)


def release_trend(req: CaseRequest, cfg: Path, modulus: object | None) -> ReleaseTrend:
    """Release in the first mode's shape at standstill; eq.-39 fits of the free decay."""
    per_deg = release_x_mm_per_deg(req, modulus)
    return release_from_reach(req.tools.sim, req.config, req.temp_c, cfg, per_deg)[1]


def release_shape_mm_per_deg(tools: Tools, config: str, temp_c: float, cfg: Path | None) -> float:
    """release_x_mm_per_deg of a case given by its configuration file (None: the builtin set):
    the release `rig identify` fits the twin on, for others to repeat (`make paper`)."""
    from rig_host.identify.model import base_params, parse_config

    plant = base_params(config, Path(tools.sim))
    with tempfile.TemporaryDirectory(prefix="rig_release_") as tmp:
        path = cfg if cfg is not None else Path(tmp) / "plant.cfg"
        if cfg is None:
            path.write_text(config_text(config, {}, []))
        text = path.read_text()
        plant.update(parse_config(text, str(path)))
        req = CaseRequest(config, temp_c, plant, text, tools, peaks=False)
        modulus = _modulus_table(req, path, Path(tmp)) if config == "sma" else None
        return release_x_mm_per_deg(req, modulus)


def release_from_reach(
    sim: str, config: str, temp_c: float, cfg: Path | None, x_mm_per_deg: float
) -> tuple[float, ReleaseTrend]:
    """(start amplitude [deg], trend) of a first-mode release whose local fits reach
    RELEASE_REACH_DEG: from RELEASE_START_DEG, and, when a heavily damped decay is below it
    by its first local fit (three extrema), again from higher up (x1.15 of what it lacked, at
    most RELEASE_MAX_START_DEG). `x_mm_per_deg` is the housing's displacement per degree of
    tilt in the mode's shape; cfg None runs the builtin set."""
    start = RELEASE_START_DEG
    while True:
        trend = _release_once(sim, config, temp_c, cfg, start, start * x_mm_per_deg)
        first = float(np.max(trend.amp_deg)) if len(trend.amp_deg) else 0.0
        if first >= RELEASE_REACH_DEG or start >= RELEASE_MAX_START_DEG or first <= 0.0:
            return start, trend
        start = min(RELEASE_MAX_START_DEG, start * 1.15 * RELEASE_REACH_DEG / first)


def _release_once(
    sim: str, config: str, temp_c: float, cfg: Path | None, alpha_deg: float, x_mm: float
) -> ReleaseTrend:
    from rig_host import analysis

    cmd = [sim, "--config", config, *(("--params", str(cfg)) if cfg is not None else ()),
           "--temp-degc", f"{temp_c:g}", "--release-alpha-deg", f"{alpha_deg:.4f}",
           "--release-housing-mm", f"{x_mm:.5f}:0", "--duration-s", f"{RELEASE_S:g}",
           "--rate-hz", "1000", "--out", "-"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise IdentifyError(f"{' '.join(cmd)}: {proc.stderr.strip()}")
    header = proc.stdout.split("\n", 1)[0].split(",")
    tensions = [f"spring_{s}_tension_N" for s in ("neg_x", "pos_x", "neg_y", "pos_y")]
    try:
        cols = [header.index(c) for c in ("t_s", "alpha_rad", *tensions)]
    except ValueError:
        raise IdentifyError(f"{cmd[0]}: CSV without t_s, alpha_rad and the tensions") from None
    d = np.loadtxt(io.StringIO(proc.stdout), delimiter=",", skiprows=1, usecols=cols)
    trend = trend_of(analysis.release_fit(d[:, 0], d[:, 1]))
    trend.rest_max_deg = np.maximum.accumulate(np.abs(d[::-1, 1]))[::-1] / DEG
    trend.tension_min_n = np.min(d[:, 2:], axis=1)
    return trend


def ramp_run(req: CaseRequest, cfg: Path, ramp: tuple[float, float, float]) -> dict:
    """A ramp-up in the time-domain plant (prescribed speed, as the paper's simulations)."""
    f0, f1, dur = ramp
    cmd = [req.tools.sim, "--config", req.config, "--params", str(cfg),
           "--temp-degc", f"{req.temp_c:g}", "--ramp-hz", f"{f0:g}:{f1:g}:{dur:g}",
           "--duration-s", f"{dur + 0.5:g}", "--rate-hz", "1000", "--out", "-"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise IdentifyError(f"{' '.join(cmd)}: {proc.stderr.strip()}")
    header = proc.stdout.split("\n", 1)[0].split(",")
    names = ("t_s", "speed_hz", "alpha_rad", "beta_rad")
    try:
        cols = [header.index(c) for c in names]
    except ValueError:
        raise IdentifyError(f"{cmd[0]}: CSV without {names}") from None
    d = np.loadtxt(io.StringIO(proc.stdout), delimiter=",", skiprows=1, usecols=cols)
    t, f = d[:, 0], d[:, 1]
    theta = 2 * math.pi * np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))))
    return ramp_peaks(t, theta, d[:, 2], d[:, 3], f)


def trend_of(points: list) -> ReleaseTrend:
    return ReleaseTrend(
        np.array([p.amplitude / DEG for p in points]),
        np.array([p.zeta for p in points]),
        np.array([p.freq_undamped_hz for p in points]),
    )


def _parabola_peak(f: np.ndarray, a: np.ndarray, j: int) -> tuple[float, float]:
    if 0 < j < len(a) - 1 and (f[j - 1] - f[j]) * (f[j + 1] - f[j]) < 0:
        x = f[j - 1 : j + 2] - f[j]
        c2, c1, c0 = np.polyfit(x, a[j - 1 : j + 2], 2)
        if c2 < 0 and abs(-c1 / (2 * c2)) <= np.max(np.abs(x)):
            xm = -c1 / (2 * c2)
            return float(c0 - c1 * c1 / (4 * c2)), float(f[j] + xm)
    return float(a[j]), float(f[j])


def mode_peaks(f: np.ndarray, amps: dict[str, np.ndarray]) -> dict[int, tuple[float, float]]:
    """Per mode window (predict.MODES), the largest amplitude [deg] and its speed [Hz]."""
    out = {}
    for mode, (key, lo, hi) in MODES.items():
        sel = np.flatnonzero((f >= lo) & (f < hi))
        if len(sel) < 3:
            continue
        a = amps[key]
        j = sel[int(np.argmax(a[sel]))]
        if j in (sel[0], sel[-1]):  # the window's edge: no resonance peak inside
            continue
        out[mode] = _parabola_peak(f, a, int(j))
    return out


def ramp_peaks(t: np.ndarray, theta: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
               speed: np.ndarray) -> dict[int, tuple[float, float]]:  # fmt: skip
    from rig_host.analysis import revolution_envelope

    ea = revolution_envelope(t, theta, alpha, speed)
    eb = revolution_envelope(t, theta, beta, speed)
    n = min(len(ea.speed_hz), len(eb.speed_hz))
    amps = {"alpha_deg": ea.amplitude[:n] / DEG, "beta_deg": eb.amplitude[:n] / DEG}
    return mode_peaks(ea.speed_hz[:n], amps)


def predict_case(req: CaseRequest) -> CasePrediction:
    """Peaks (harmonic balance) and release trend (time domain) of one case."""
    t0 = time.perf_counter()
    pred = CasePrediction(req.config, req.temp_c)
    with tempfile.TemporaryDirectory(prefix="rig_identify_") as tmp:
        scratch = Path(tmp)
        cfg = scratch / "plant.cfg"
        cfg.write_text(req.config_file)
        modulus = _modulus_table(req, cfg, scratch) if req.config == "sma" else None
        if req.peaks:
            pred.peaks, pred.branch = hb_peaks(req, modulus)
        if req.release:
            pred.release = release_trend(req, cfg, modulus)
        for ramp in req.ramps:
            pred.ramp_peaks[ramp] = ramp_run(req, cfg, ramp)
    pred.seconds = time.perf_counter() - t0
    return pred
