"""Bounded least squares of the twin's parameters on the measurements, tasks on Dask.

Residual of a target = (twin - measured) / tolerance, so |r| <= 1 is "within the goal":
peak amplitude relative to its tolerance in %, peak frequency in units of its tolerance
[Hz], a release value in units of its tolerance.  The parameters are scaled to [0, 1]
between their bounds (model.PARAMETERS); scipy.optimize.least_squares (trust-region
reflective) moves them, and every evaluation is one batch of `predict_case` tasks on the
engine: the cases at the point and, with it, the forward-difference columns of the Jacobian
(one case per parameter that acts on it: an SMA node parameter only on its temperatures).

Uncertainty: the covariance s^2 (J^T J)^-1 of the scaled residuals at the solution
(s^2 = chi^2 / (m - n)) gives a 1-sigma band per parameter; the sensitivity is how far the
residuals move when the parameter spans its whole bounds, |dr/du|.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from rig_host.identify.logs import RampTarget
from rig_host.identify.model import PARAMETERS, FitSpace, IdentifyError, config_text
from rig_host.identify.predict import CasePrediction, CaseRequest, Tools, predict_case
from rig_host.identify.targets import LOWER_LIMITS, PeakTarget, ReleaseTarget
from rig_host.tasks import Engine

FD_STEP = 0.01  # forward-difference step in the scaled [0, 1] coordinates
MISSING_RESIDUAL = 10.0  # a target the model cannot produce (no such peak, failed solve)
Target = PeakTarget | ReleaseTarget | RampTarget


def robust_predict(req: CaseRequest) -> CasePrediction:
    """predict_case, a failed solve becoming an empty prediction with the reason (a task)."""
    try:
        return predict_case(req)
    except IdentifyError as exc:
        return CasePrediction(req.config, req.temp_c, note=str(exc))


def cases_of(targets: Sequence[Target]) -> list[tuple[str, float]]:
    return sorted({(t.config, t.temp_c) for t in targets})


def affects(name: str, case: tuple[str, float], base: dict[str, dict[str, float]]) -> bool:
    """Whether parameter `name` can change the prediction of `case`."""
    p = PARAMETERS[name]
    config, temp = case
    if config not in p.configs:
        return False
    b = base[config]
    if name.startswith("sma_") and name.split("_")[2] == "lo":
        return temp < b["sma_T_hi_degc"]
    if name.startswith("sma_") and name.split("_")[2] == "hi":
        return temp > b["sma_T_lo_degc"]
    if name == "mag_remanence_coef_1_K":
        return temp != b["mag_ref_degc"]
    return True


def predicted(t: Target, pred: CasePrediction) -> tuple[float, ...]:
    """(amp, f) for a peak, (value,) for a release target; NaN where the model has none."""
    if isinstance(t, PeakTarget):
        return pred.peak(t.mode, t.sweep)
    if isinstance(t, RampTarget):
        return pred.ramp_peaks.get(t.ramp_hz, {}).get(t.mode, (math.nan, math.nan))
    tr = pred.release
    if tr is None:
        return (math.nan,)
    if t.quantity == "min_tension_n":
        return (tr.least_tension_n(t.amp_deg),)
    if t.quantity == "zeta_pct":
        return (100.0 * tr.at(t.amp_deg, "zeta"),)
    if t.quantity == "f_hz":
        return (tr.at(t.amp_deg, "f"),)
    return (tr.at(t.amp_ref_deg, "f") - tr.at(t.amp_deg, "f"),)


def residuals_of(t: Target, pred: CasePrediction) -> list[float]:
    vals = predicted(t, pred)
    if isinstance(t, PeakTarget | RampTarget):
        a, f = vals
        r = [(a / t.amp_deg - 1.0) * 100.0 / t.amp_tol_pct, (f - t.f_hz) / t.f_tol_hz]
    elif t.quantity in LOWER_LIMITS:  # one-sided: nothing while the value is above its limit
        r = [min(0.0, vals[0] - t.value) / t.tolerance]
    else:
        r = [(vals[0] - t.value) / t.tolerance]
    return [v if math.isfinite(v) else MISSING_RESIDUAL for v in r]


def within_goal(t: Target, pred: CasePrediction) -> bool:
    """The target meets the twin's goal: every residual within its tolerance (|r| <= 1; a
    value the model cannot produce is MISSING_RESIDUAL), a lower limit not undershot at all."""
    if isinstance(t, ReleaseTarget) and t.quantity in LOWER_LIMITS:
        v = predicted(t, pred)[0]
        return math.isfinite(v) and v >= t.value
    return all(abs(r) <= 1.0 for r in residuals_of(t, pred))


@dataclass
class FitResult:
    space: FitSpace
    x: np.ndarray  # fitted values (physical units)
    sigma: np.ndarray  # 1-sigma uncertainty (physical units; nan if not identifiable)
    sensitivity: np.ndarray  # |dr/du| over the bounds (scaled residual units)
    predictions: dict[tuple[str, float], CasePrediction]
    targets: list[Target]
    residuals: np.ndarray  # of the fitted targets, scaled
    cost_start: float
    cost: float
    evaluations: int
    tasks: int
    seconds: float
    message: str
    history: list[float] = field(default_factory=list)

    def values(self) -> dict[str, float]:
        return self.space.values(self.x)

    def config_files(self, header: list[str]) -> dict[str, str]:
        vals = self.values()
        return {
            c: config_text(c, self.space.fields(c, vals), header)
            for c in sorted({t.config for t in self.targets})
        }


class Evaluator:
    """Predictions at parameter vectors (scaled u), one engine batch per call."""

    def __init__(
        self,
        space: FitSpace,
        targets: Sequence[Target],
        engine: Engine,
        tools: Tools,
        log: Callable[[str], None] = lambda s: None,
    ) -> None:
        self.space = space
        self.targets = list(targets)
        self.fitted = [t for t in self.targets if t.fitted]
        self.cases = cases_of(self.targets)
        self.fitted_cases = set(cases_of(self.fitted))  # the Jacobian needs only these
        self.engine = engine
        self.tools = tools
        self.log = log
        self.lo, self.hi = space.lower, space.upper
        self.calls = 0
        self.tasks = 0
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self.last: dict[tuple[str, float], CasePrediction] = {}

    def physical(self, u: np.ndarray) -> np.ndarray:
        return self.lo + np.clip(u, 0.0, 1.0) * (self.hi - self.lo)

    def request(self, x: np.ndarray, case: tuple[str, float]) -> CaseRequest:
        config, temp = case
        vals = self.space.values(x)
        f = self.space.fields(config, vals)
        plant = {**self.space.base[config], **f}
        want_release = any(
            isinstance(t, ReleaseTarget) and (t.config, t.temp_c) == case for t in self.targets
        )
        want_peaks = any(
            isinstance(t, PeakTarget) and (t.config, t.temp_c) == case for t in self.targets
        )
        ramps = tuple(
            sorted(
                {t.ramp_hz for t in self.targets
                 if isinstance(t, RampTarget) and (t.config, t.temp_c) == case}
            )
        )  # fmt: skip
        return CaseRequest(
            config, temp, plant, config_text(config, f, []), self.tools, want_peaks,
            want_release, ramps,
        )  # fmt: skip

    def predict(self, x: np.ndarray) -> dict[tuple[str, float], CasePrediction]:
        preds = self.engine.map(
            robust_predict, [self.request(x, c) for c in self.cases], label="identify"
        )
        return dict(zip(self.cases, preds, strict=True))

    def residual_vector(self, preds: dict[tuple[str, float], CasePrediction]) -> np.ndarray:
        out: list[float] = []
        for t in self.fitted:
            out += residuals_of(t, preds[(t.config, t.temp_c)])
        return np.array(out)

    def _rows(self, case: tuple[str, float]) -> list[int]:
        rows, k = [], 0
        for t in self.fitted:
            n = 2 if isinstance(t, PeakTarget | RampTarget) else 1
            if (t.config, t.temp_c) == case:
                rows += list(range(k, k + n))
            k += n
        return rows

    def evaluate(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(residuals, Jacobian d r / d u) at u: one batch for the point and its columns."""
        key = np.asarray(u, dtype=float).tobytes()
        if key in self._cache:
            return self._cache[key]
        x0 = self.physical(u)
        jobs: list[tuple[int, tuple[str, float], np.ndarray]] = [(-1, c, x0) for c in self.cases]
        steps = np.zeros(len(u))
        for j, name in enumerate(self.space.names):
            h = FD_STEP if u[j] + FD_STEP <= 1.0 else -FD_STEP
            steps[j] = h
            uj = np.array(u, dtype=float)
            uj[j] += h
            xj = self.physical(uj)
            for c in self.cases:
                if c in self.fitted_cases and affects(name, c, self.space.base):
                    jobs.append((j, c, xj))
        t0 = time.perf_counter()
        preds = self.engine.map(
            robust_predict, [self.request(x, c) for _, c, x in jobs], label="identify"
        )
        self.calls += 1
        self.tasks += len(jobs)
        at0 = {c: p for (j, c, _), p in zip(jobs, preds, strict=True) if j < 0}
        r0 = self.residual_vector(at0)
        jac = np.zeros((len(r0), len(u)))
        for (j, c, _), p in zip(jobs, preds, strict=True):
            if j < 0:
                continue
            mixed = {**at0, c: p}
            rows = self._rows(c)
            rj = self.residual_vector(mixed)
            jac[rows, j] = (rj[rows] - r0[rows]) / steps[j]
        self.last = at0
        self._cache = {key: (r0, jac)}
        notes = [p.note for p in at0.values() if p.note]
        vals = ", ".join(f"{n}={v:.5g}" for n, v in zip(self.space.names, x0, strict=True))
        self.log(f"identify: at {vals}")
        self.log(
            f"identify: evaluation {self.calls}: cost {0.5 * float(r0 @ r0):.4g}, "
            f"largest |r| {float(np.max(np.abs(r0))) if len(r0) else 0.0:.3g}, "
            f"{len(jobs)} tasks, {time.perf_counter() - t0:.1f} s"
            + (f" ({'; '.join(notes)})" if notes else "")
        )
        return r0, jac


def goal_norm_residuals(
    r: np.ndarray, jac: np.ndarray, norm_p: float
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals g = sign(r) |r|^(p/2) and their Jacobian (p/2) |r|^(p/2 - 1) dr/du, so that
    least squares on g minimises sum |r|^p. p = 2 is plain least squares; a larger p weighs
    the targets furthest outside their tolerance most (p -> infinity: the largest |r|), which
    is what "every target within its tolerance" asks for."""
    if norm_p == 2.0:
        return r, jac
    half = 0.5 * norm_p
    a = np.abs(r)
    g = np.sign(r) * a**half
    dg = half * a ** (half - 1.0)
    return g, jac * dg[:, None]


def fit(
    space: FitSpace,
    targets: Sequence[Target],
    engine: Engine,
    tools: Tools,
    *,
    start: np.ndarray | None = None,
    max_evaluations: int = 30,
    norm_p: float = 2.0,
    log: Callable[[str], None] = lambda s: None,
) -> FitResult:
    """Fit space.names to the targets; start at `start` (physical) or the space's start;
    minimise sum |r|^norm_p (goal_norm_residuals). The result's cost, sigma and
    sensitivities are those of the plain residuals r."""
    from scipy.optimize import least_squares

    if not any(t.fitted for t in targets):
        raise IdentifyError("no target to fit (every target is marked 'predict')")
    t0 = time.perf_counter()
    ev = Evaluator(space, targets, engine, tools, log)
    x_start = space.start() if start is None else np.asarray(start, dtype=float)
    u0 = (x_start - ev.lo) / (ev.hi - ev.lo)
    history: list[float] = []
    if space.names:
        r_start, _ = ev.evaluate(u0)
        sol = least_squares(
            lambda u: goal_norm_residuals(*ev.evaluate(u), norm_p)[0],
            u0,
            jac=lambda u: goal_norm_residuals(*ev.evaluate(u), norm_p)[1],
            bounds=(0.0, 1.0),
            method="trf",
            x_scale=1.0,
            max_nfev=max_evaluations,
            xtol=1e-4,
            ftol=1e-4,
        )
        u, message = sol.x, str(sol.message)
    else:
        u, message = u0, "no parameters to fit: predictions only"
        r_start = np.zeros(0)
    r, jac = ev.evaluate(u) if space.names else (ev.residual_vector(ev.predict(x_start)), None)
    if not space.names:
        ev.last = ev.predict(x_start)
    history.append(0.5 * float(r @ r))
    x = ev.physical(u) if space.names else x_start
    n, m = len(u), len(r)
    sigma = np.full(n, math.nan)
    sens = np.zeros(n)
    if jac is not None and n:
        sens = np.sqrt(np.sum(jac**2, axis=0))
        s2 = float(r @ r) / max(1, m - n) if m > n else 1.0
        jtj = jac.T @ jac
        ok = sens > 1e-6
        if np.any(ok):
            cov = np.linalg.pinv(jtj[np.ix_(ok, ok)]) * s2
            sigma[ok] = np.sqrt(np.clip(np.diag(cov), 0.0, None)) * (ev.hi - ev.lo)[ok]
    return FitResult(
        space, x, sigma, sens, ev.last, list(targets), r,
        0.5 * float(r_start @ r_start) if len(r_start) else 0.5 * float(r @ r),
        0.5 * float(r @ r), ev.calls, ev.tasks, time.perf_counter() - t0, message, history,
    )  # fmt: skip
