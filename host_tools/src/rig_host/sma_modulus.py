"""Complex modulus of one SMA spring: mean force Fs0, storage stiffness ks, loss factor eta.

Under a harmonic axial deflection u0 + A sin(2 pi f t) about the pre-tension u0 the spring's
tension is approximated by its first harmonic N ~ Fs0 + ks (1 + i eta) A e^{i 2 pi f t}
(the paper's Fig. 3 characterisation).  The harmonic-balance solver needs these three numbers
as functions of spring temperature T, amplitude A and frequency f:

* `ModulusTable.from_csv` reads the table the plant's measuring tool writes for the C SMA law
  (a regular T x A x f grid) and interpolates it trilinearly, clamping at the grid edges (the
  number of clamped look-ups is counted and reported);
* `ModulusTable.fallback_bands` builds a coarse table from the target bands of the plant
  specification (the middle of each band; for unit tests only -- it is not the plant's law).
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rig_host.errors import RigError


class ModulusTableError(RigError, ValueError):
    """A complex-modulus table file is malformed."""


# Column name patterns (case-insensitive) and the factor that converts to SI.
_COLUMNS: dict[str, list[tuple[str, float]]] = {
    "t": [
        (r"^t_?(spring)?_?(deg_?c|degc|c)$", 1.0),
        (r"^(temp|temperature)(_c|_degc)?$", 1.0),
        (r"^t$", 1.0),
    ],
    "a": [(r"^(a|amp|amplitude)_?mm$", 1e-3), (r"^(a|amp|amplitude)_?m$", 1.0)],
    "f": [(r"^(f|freq|frequency)_?(hz)?$", 1.0)],
    "fs0": [(r"^fs0_?(n)?$", 1.0)],
    "ks": [
        (r"^ks_?(n_?(per_)?mm|n/mm)$", 1e3),
        (r"^ks_?(n_?(per_)?m|n/m)$", 1.0),
    ],
    "eta": [(r"^eta(_1|_-)?$", 1.0), (r"^loss(_factor)?$", 1.0)],
}


def _match_columns(header: list[str], path: Path) -> dict[str, tuple[int, float]]:
    found: dict[str, tuple[int, float]] = {}
    for key, patterns in _COLUMNS.items():
        for col, name in enumerate(header):
            clean = re.sub(r"[\[\]() ]", "_", name.strip().lower()).strip("_")
            clean = re.sub(r"_+", "_", clean)
            for pat, factor in patterns:
                if re.match(pat, clean):
                    found.setdefault(key, (col, factor))
    missing = [k for k in _COLUMNS if k not in found]
    if missing:
        raise ModulusTableError(
            f"{path}: header {header!r} lacks column(s) for {missing} "
            "(expected e.g. T_degC, A_mm, f_Hz, Fs0_N, ks_N_per_mm, eta)"
        )
    return found


@dataclass
class ModulusTable:
    """Complex modulus on a regular grid: arrays of shape (nT, nA, nf), SI units.

    Treat the arrays as read-only once `lookup` has been called (it caches the table
    interpolated at each temperature it is asked for).
    """

    t_degc: np.ndarray
    a_m: np.ndarray
    f_hz: np.ndarray
    fs0_n: np.ndarray
    ks_n_m: np.ndarray
    eta: np.ndarray
    source: str
    clamped_lookups: int = field(default=0)

    def __post_init__(self) -> None:
        shape = (len(self.t_degc), len(self.a_m), len(self.f_hz))
        for name in ("fs0_n", "ks_n_m", "eta"):
            arr = getattr(self, name)
            if arr.shape != shape:
                raise ModulusTableError(f"{self.source}: {name} has shape {arr.shape} != {shape}")
            if not np.all(np.isfinite(arr)):
                raise ModulusTableError(f"{self.source}: {name} has non-finite entries")
        for k, name in enumerate(("t_degc", "a_m", "f_hz")):
            ax = np.asarray(getattr(self, name), dtype=float)
            if len(ax) > 1 and not np.all(np.diff(ax) > 0):
                raise ModulusTableError(f"{self.source}: axis {name} is not strictly increasing")
            if len(ax) == 1:  # a single node: make it a flat two-node axis
                setattr(self, name, np.array([ax[0], ax[0] + 1.0]))
                for arr_name in ("fs0_n", "ks_n_m", "eta"):
                    arr = getattr(self, arr_name)
                    setattr(self, arr_name, np.concatenate([arr, arr], axis=k))

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_csv(cls, path: str | Path) -> ModulusTable:
        """Read a long-format CSV (one row per (T, A, f) point) forming a full regular grid.

        Lines starting with '#' are comments.  Column names are matched loosely (units in the
        name select the scale: A_mm or A_m, ks_N_per_mm or ks_N_per_m).  Rows that do not
        parse are an error naming the line.
        """
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as exc:
            raise ModulusTableError(f"{p}: cannot read ({exc})") from exc
        lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines())]
        rows = [(n, ln) for n, ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
        if not rows:
            raise ModulusTableError(f"{p}: empty table")
        header = next(csv.reader([rows[0][1]]))
        cols = _match_columns(header, p)
        data: list[tuple[float, float, float, float, float, float]] = []
        for lineno, ln in rows[1:]:
            fields = next(csv.reader([ln]))
            try:
                vals = {k: float(fields[c]) * s for k, (c, s) in cols.items()}
            except (ValueError, IndexError) as exc:
                raise ModulusTableError(f"{p}:{lineno}: cannot parse row ({exc})") from exc
            data.append((vals["t"], vals["a"], vals["f"], vals["fs0"], vals["ks"], vals["eta"]))
        arr = np.array(data)
        axes = [np.unique(arr[:, k]) for k in range(3)]
        shape = tuple(len(a) for a in axes)
        if shape[0] * shape[1] * shape[2] != len(arr):
            raise ModulusTableError(
                f"{p}: {len(arr)} rows do not form a full grid of {shape} (T x A x f) points"
            )
        out = np.full((3, *shape), np.nan)
        it = np.searchsorted(axes[0], arr[:, 0])
        ia = np.searchsorted(axes[1], arr[:, 1])
        jf = np.searchsorted(axes[2], arr[:, 2])
        for k in range(3):
            out[k, it, ia, jf] = arr[:, 3 + k]
        if np.isnan(out).any():
            raise ModulusTableError(f"{p}: duplicate or missing (T, A, f) grid points")
        return cls(axes[0], axes[1], axes[2], out[0], out[1], out[2], source=str(p))

    @classmethod
    def fallback_bands(cls) -> ModulusTable:
        """A table from the middle of the specification bands (unit tests only).

        Fs0 and ks at the band centres of 30/50/70 degC; eta at A = 0.75 mm at the band
        centre, growing linearly with amplitude (half of it at A -> 0) up to the spec's
        large-amplitude value (14 %, 10 %, 5 %).  No frequency dependence.
        """
        t = np.array([30.0, 50.0, 70.0])
        a = np.array([0.0, 0.5e-3, 0.75e-3, 1.0e-3, 2.0e-3, 4.0e-3])
        f = np.array([5.0, 15.0])
        fs0 = np.array([5.3, 7.7, 9.5])
        ks = np.array([0.85e3, 1.01e3, 1.40e3])
        eta_mid = np.array([0.075, 0.055, 0.045])
        eta_max = np.array([0.14, 0.10, 0.05])
        eta = eta_mid[:, None] * (0.5 + 0.5 * a[None, :] / 0.75e-3)
        eta = np.minimum(eta, eta_max[:, None])
        shape = (len(t), len(a), len(f))
        return cls(
            t,
            a,
            f,
            np.broadcast_to(fs0[:, None, None], shape).copy(),
            np.broadcast_to(ks[:, None, None], shape).copy(),
            np.broadcast_to(eta[:, :, None], shape).copy(),
            source="fallback: centres of the MODEL spec bands (unit tests only)",
        )

    def outside(self, t_degc: float, a_m: np.ndarray, f_hz: np.ndarray) -> np.ndarray:
        """True where (t_degc, a_m, f_hz) lies beyond the grid (by more than 1e-5 of range)."""
        a = np.asarray(a_m, dtype=float)
        f = np.broadcast_to(np.asarray(f_hz, dtype=float), a.shape)
        tol_t = 1e-5 * max(self.t_degc[-1] - self.t_degc[0], 1.0)
        out_t = t_degc < self.t_degc[0] - tol_t or t_degc > self.t_degc[-1] + tol_t
        return (
            out_t
            | (a > self.a_m[-1] * (1.0 + 1e-5))
            | (f < self.f_hz[0] * (1.0 - 1e-5))
            | (f > self.f_hz[-1] * (1.0 + 1e-5))
        )

    # -- look-up ------------------------------------------------------------------------
    def lookup(
        self, t_degc: float, a_m: np.ndarray, f_hz: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Fs0 [N], ks [N/m], eta [-]) at temperature t_degc, amplitudes a_m, frequencies f_hz.

        Trilinear interpolation; values outside the grid are clamped to its edge (counted in
        `clamped_lookups`, trial points of the solver included; the amplitude axis is not
        counted below its first node, since the modulus is flat at small amplitudes).
        """
        a = np.asarray(a_m, dtype=float)
        f = np.broadcast_to(np.asarray(f_hz, dtype=float), a.shape)
        self.clamped_lookups += int(np.count_nonzero(self.outside(t_degc, a, f)))
        plane = self._plane(float(t_degc))  # (nA, nf, 3), interpolated in T once
        wa, ia = _weights(self.a_m, a)
        wf, jf = _weights(self.f_hz, f)
        wa = wa[..., None]
        wf = wf[..., None]
        res = (1.0 - wa) * ((1.0 - wf) * plane[ia, jf] + wf * plane[ia, jf + 1]) + wa * (
            (1.0 - wf) * plane[ia + 1, jf] + wf * plane[ia + 1, jf + 1]
        )
        return res[..., 0], res[..., 1], res[..., 2]

    def _plane(self, t_degc: float) -> np.ndarray:
        """The table at one temperature (linear in T, clamped), cached: (nA, nf, 3)."""
        cache: dict[float, np.ndarray] = self.__dict__.setdefault("_planes", {})
        plane = cache.get(t_degc)
        if plane is None:
            w, i = _weights(self.t_degc, np.asarray(t_degc, dtype=float))
            stack = np.stack([self.fs0_n, self.ks_n_m, self.eta], axis=-1)
            plane = (1.0 - w) * stack[i] + w * stack[i + 1]
            cache[t_degc] = plane
        return plane


def _weights(axis: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the lower node and the weight of the upper one (clamped), for a 1-D axis."""
    xc = np.clip(x, axis[0], axis[-1])
    i = np.clip(np.searchsorted(axis, xc, side="right") - 1, 0, len(axis) - 2)
    w = (xc - axis[i]) / (axis[i + 1] - axis[i])
    return w, i
