"""Pseudo-arclength continuation of the solutions of R(z, lam) = 0 (numpy only).

The residual is a vectorised callable: given y of shape (k, n + 1) -- n unknowns z followed by
the continuation parameter lam in the last column -- it returns R of shape (k, n).  The
Jacobian is formed by central differences on one batched call, so a Newton step costs one
residual evaluation of 2(n + 1) points.

Each point of a branch carries sign(det dR/dz).  Turning points (saddle-nodes) in lam are
where the tangent's lam component changes sign; there det dR/dz passes through zero, and they
are refined by bisection on the arclength.  For harmonic-balance equations of a damped system
dR/dz is the real form of a complex matrix in the linear limit, so det dR/dz = |det|^2 > 0
there: a branch connected to the linear regime is stable where the sign is positive, and a
sign change marks the exchange of stability at a saddle-node.  This criterion sees only
real-eigenvalue (fold) instabilities; secondary Hopf/Neimark-Sacker instabilities need an
eigenvalue check (see harmonic_balance.hill_exponents).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rig_host.errors import RigRuntimeError

Residual = Callable[[np.ndarray], np.ndarray]


class ContinuationError(RigRuntimeError, RuntimeError):
    """The corrector failed to converge even at the minimum step."""


@dataclass
class Fold:
    """A saddle-node (turning point in lam) located on a branch."""

    index: int  # the branch point just before the fold
    y: np.ndarray  # refined location (z, lam)


@dataclass
class Branch:
    y: np.ndarray  # (npts, n + 1) points, lam in the last column
    det_sign: np.ndarray  # (npts,) sign of det dR/dz at each point (+1 / -1)
    tangent_lam: np.ndarray  # (npts,) lam component of the unit tangent
    folds: list[Fold] = field(default_factory=list)
    newton_iterations: int = 0
    residual_points: int = 0  # number of residual evaluations (points, not calls)
    rejected_steps: int = 0
    stopped_because: str = ""

    @property
    def lam(self) -> np.ndarray:
        return self.y[:, -1]

    @property
    def stable(self) -> np.ndarray:
        """Fold-criterion stability: det dR/dz has the sign of the (stable) start point."""
        return self.det_sign == self.det_sign[0]


class _Counted:
    def __init__(self, residual: Residual) -> None:
        self.residual = residual
        self.points = 0

    def __call__(self, y: np.ndarray) -> np.ndarray:
        y2 = np.atleast_2d(y)
        self.points += y2.shape[0]
        return self.residual(y2)


def jacobian(
    residual: Residual, y: np.ndarray, step: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """(R(y), dR/dy) by central differences; dR/dy has shape (n, n + 1)."""
    m = y.shape[0]
    h = step * np.maximum(1.0, np.abs(y))
    pts = np.empty((2 * m + 1, m))
    pts[:] = y
    idx = np.arange(m)
    pts[1 + idx, idx] += h
    pts[1 + m + idx, idx] -= h
    r = residual(pts)
    jac = ((r[1 : 1 + m] - r[1 + m :]) / (2.0 * h)[:, None]).T
    return r[0], jac


def newton_fixed_lam(
    residual: Residual, y0: np.ndarray, tol: float = 1e-10, max_iter: int = 30
) -> tuple[np.ndarray, int]:
    """Solve R(z, lam0) = 0 for z at the lam of y0 (Newton).  Returns (y, iterations)."""
    f = _Counted(residual)
    y = y0.astype(float).copy()
    for it in range(1, max_iter + 1):
        r, jac = jacobian(f, y)
        dz = np.linalg.solve(jac[:, :-1], -r)
        y[:-1] += dz
        if np.linalg.norm(dz) <= tol * (1.0 + np.linalg.norm(y[:-1])):
            return y, it
    raise ContinuationError(f"Newton at fixed parameter did not converge in {max_iter} steps")


def _tangent(jac: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """Unit null vector of jac (n x (n+1)) oriented along prev."""
    a = np.vstack([jac, prev])
    b = np.zeros(jac.shape[1])
    b[-1] = 1.0
    t = np.linalg.solve(a, b)
    t /= np.linalg.norm(t)
    if float(t @ prev) < 0.0:
        t = -t
    return t


def _det_sign(jac: np.ndarray) -> int:
    sign, _ = np.linalg.slogdet(jac[:, :-1])
    return 1 if sign >= 0.0 else -1


def _correct(
    f: _Counted,
    y_pred: np.ndarray,
    t: np.ndarray,
    tol: float,
    max_iter: int,
) -> tuple[np.ndarray, int, np.ndarray, np.ndarray] | None:
    """Pseudo-arclength corrector: R(y) = 0, t.(y - y_pred) = 0.  None on failure."""
    y = y_pred.copy()
    for it in range(1, max_iter + 1):
        r, jac = jacobian(f, y)
        if not np.all(np.isfinite(r)):
            return None
        a = np.vstack([jac, t])
        rhs = np.concatenate([-r, [-(t @ (y - y_pred))]])
        try:
            dy = np.linalg.solve(a, rhs)
        except np.linalg.LinAlgError:
            return None
        y = y + dy
        if np.linalg.norm(dy) <= tol * (1.0 + np.linalg.norm(y)):
            r, jac = jacobian(f, y)
            return y, it, r, jac
    return None


def continue_branch(
    residual: Residual,
    y0: np.ndarray,
    lam_end: float,
    *,
    step: float = 0.05,
    step_min: float = 1e-6,
    step_max: float = 0.2,
    tol: float = 1e-10,
    max_iter: int = 12,
    max_points: int = 20000,
    refine_folds: bool = True,
) -> Branch:
    """Follow the branch through y0 (a solution) from lam0 = y0[-1] towards lam_end.

    Steps adapt to the Newton iteration count (grow after <= 3 iterations, shrink after more
    than 6, halve and retry on failure).  The branch stops once lam passes lam_end, or if lam
    runs back beyond its start, or after max_points points.
    """
    f = _Counted(residual)
    direction = 1.0 if lam_end >= y0[-1] else -1.0
    lam0 = float(y0[-1])
    r, jac = jacobian(f, y0)
    if np.linalg.norm(r) > 1e-6 * (1.0 + np.linalg.norm(y0)):
        raise ContinuationError(f"start point is not a solution (|R| = {np.linalg.norm(r):.3e})")
    seed = np.zeros_like(y0)
    seed[-1] = direction
    t = _tangent(jac, seed)
    ys = [y0.copy()]
    signs = [_det_sign(jac)]
    tl = [float(t[-1])]
    branch = Branch(y=np.empty(0), det_sign=np.empty(0), tangent_lam=np.empty(0))
    h = step
    y = y0.copy()
    stop = "max_points"
    while len(ys) < max_points:
        res = _correct(f, y + h * t, t, tol, max_iter)
        if res is None:
            branch.rejected_steps += 1
            h *= 0.5
            if h < step_min:
                raise ContinuationError(
                    f"corrector failed at lam = {y[-1]:.6g} with step {h:.3g} < {step_min:.3g}"
                )
            continue
        y_new, iters, _, jac_new = res
        branch.newton_iterations += iters
        t_new = _tangent(jac_new, t)
        ys.append(y_new)
        signs.append(_det_sign(jac_new))
        tl.append(float(t_new[-1]))
        y, t = y_new, t_new
        if iters <= 3:
            h = min(step_max, h * 1.4)
        elif iters > 6:
            h = max(step_min, h * 0.6)
        if direction * (y[-1] - lam_end) >= 0.0:
            stop = "reached lam_end"
            _land_on_end(f, ys, signs, tl, lam_end, tol)
            break
        if direction * (y[-1] - lam0) < 0.0:
            stop = "turned back beyond the start"
            break
    branch.y = np.array(ys)
    branch.det_sign = np.array(signs, dtype=int)
    branch.tangent_lam = np.array(tl)
    branch.stopped_because = stop
    for i in range(len(tl) - 1):
        if tl[i] * tl[i + 1] < 0.0:
            yf = _refine_fold(f, branch.y[i], tl[i], tol, max_iter) if refine_folds else None
            branch.folds.append(Fold(index=i, y=branch.y[i] if yf is None else yf))
    branch.residual_points = f.points
    return branch


def _land_on_end(
    f: _Counted, ys: list[np.ndarray], signs: list[int], tl: list[float], lam_end: float, tol: float
) -> None:
    """Replace the last point (past lam_end) by the solution exactly at lam_end, if the
    branch is monotonic in lam over the last step (else keep the overshooting point)."""
    y_a, y_b = ys[-2], ys[-1]
    if tl[-1] * tl[-2] <= 0.0 or y_b[-1] == lam_end or y_b[-1] == y_a[-1]:
        return
    w = (lam_end - y_a[-1]) / (y_b[-1] - y_a[-1])
    guess = y_a + w * (y_b - y_a)
    guess[-1] = lam_end
    try:
        y_end, _ = newton_fixed_lam(f, guess, tol=tol)
    except (ContinuationError, np.linalg.LinAlgError):
        return
    _, jac = jacobian(f, y_end)
    seed = np.zeros_like(y_end)
    seed[-1] = tl[-1]
    ys[-1] = y_end
    signs[-1] = _det_sign(jac)
    tl[-1] = float(_tangent(jac, seed)[-1])


def _refine_fold(
    f: _Counted, y_a: np.ndarray, tl_a: float, tol: float, max_iter: int, n_bisect: int = 40
) -> np.ndarray | None:
    """Bisect the arclength after y_a until the tangent's lam component vanishes."""
    _, jac = jacobian(f, y_a)
    seed = np.zeros_like(y_a)
    seed[-1] = math.copysign(1.0, tl_a)
    t_a = _tangent(jac, seed)
    # Find an arclength s_hi at which the lam tangent has flipped.
    s_lo, s_hi = 0.0, 0.0
    s = 1e-3
    best: np.ndarray | None = None
    for _ in range(60):
        res = _correct(f, y_a + s * t_a, t_a, tol, max_iter)
        if res is None:
            return None
        t_s = _tangent(res[3], t_a)
        if t_s[-1] * tl_a < 0.0:
            s_hi = s
            best = res[0]
            break
        s_lo = s
        s *= 1.5
    if best is None:
        return None
    for _ in range(n_bisect):
        s_mid = 0.5 * (s_lo + s_hi)
        res = _correct(f, y_a + s_mid * t_a, t_a, tol, max_iter)
        if res is None:
            break
        t_s = _tangent(res[3], t_a)
        if t_s[-1] * tl_a < 0.0:
            s_hi, best = s_mid, res[0]
        else:
            s_lo = s_mid
        if s_hi - s_lo < 1e-9:
            break
    return best


def sweep_indices(lam: np.ndarray, direction: int, stable: np.ndarray | None = None) -> np.ndarray:
    """Indices of the points a quasi-static sweep in `direction` (+1 up, -1 down) would visit.

    A sweep follows the branch while lam keeps moving its way and jumps past a fold to the
    first later (stable) point that goes beyond the furthest lam reached: for a branch that
    folds back this is the classical jump-up / jump-down picture.  An up-sweep walks the
    branch from its low-lam end, a down-sweep from its high-lam end.
    """
    n = len(lam)
    ok = np.ones(n, dtype=bool) if stable is None else np.asarray(stable, dtype=bool)
    order = np.arange(n)
    if direction * (lam[-1] - lam[0]) < 0.0:
        order = order[::-1]
    keep = []
    best = -math.inf
    for i in order:
        v = direction * lam[i]
        if ok[i] and v >= best:
            keep.append(i)
            best = v
    return np.array(keep, dtype=int)
