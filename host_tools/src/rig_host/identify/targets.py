"""Measurements `rig identify` fits: steady peaks and release trends, read from CSV files.

Peak table (Table 3 style), one row per mode:

    config,temp_degc,mode,amp_deg,f_hz[,sweep][,amp_tol_pct][,f_tol_hz][,source]

`sweep` is `max` (the larger of the up- and down-sweep states, default), `up` or `down`;
the tolerances default to the twin's goal (10 %, 0.15 Hz).

Release trend (free decays at standstill, first mode), one row per value:

    config,temp_degc,quantity,amp_deg,value,tolerance[,amp_ref_deg][,source]

quantity `zeta_pct` (damping ratio [%] at amplitude amp_deg [deg]), `f_hz` (frequency at
amp_deg) or `f_drop_hz` (frequency at amp_ref_deg minus frequency at amp_deg: how much it
falls from the small amplitude amp_ref_deg to amp_deg).

Beside the measurements, `tension_limits` adds a physical limit per case with a release:
`min_tension_n`, the least spring tension once the twin's decay stays at or below 1 deg
(the rig's releases reach ~1 deg), must be at least 0 N: an extension spring cannot push.

Lines starting with '#' are comments.  A target marked `predict` in its source column (for
example `predict: not fitted`) is predicted and reported but not fitted.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from rig_host.identify.model import IdentifyError
from rig_host.scenario import RIG_TEMP_RANGE_DEGC

AMP_TOL_PCT = 10.0  # the twin's goal per peak amplitude [%]
F_TOL_HZ = 0.15  # the twin's goal per peak frequency [Hz]
QUANTITIES = ("zeta_pct", "f_hz", "f_drop_hz")
LOWER_LIMITS = ("min_tension_n",)  # quantities whose value is a lower limit, not a target
TENSION_LIMIT_N = 0.0  # [N] an extension spring's tension cannot fall below zero
TENSION_TOL_N = 0.1  # [N] the residual's unit: 0.1 N below the limit weighs as a missed goal
TENSION_AMP_DEG = 1.0  # [deg] up to the rig's release amplitudes
TEMP_RANGE_DEGC = RIG_TEMP_RANGE_DEGC  # [degC] what the runners take (--temp-degc)


def unit_of(quantity: str) -> str:
    """The unit a release quantity is given in."""
    return {"zeta_pct": "%", "min_tension_n": "N"}.get(quantity, "Hz")


@dataclass(frozen=True)
class PeakTarget:
    config: str
    temp_c: float
    mode: int
    amp_deg: float
    f_hz: float
    sweep: str = "max"
    amp_tol_pct: float = AMP_TOL_PCT
    f_tol_hz: float = F_TOL_HZ
    source: str = ""

    @property
    def fitted(self) -> bool:
        return not self.source.lower().startswith("predict")

    def label(self) -> str:
        return f"{case_name(self.config, self.temp_c)} mode {self.mode}"


@dataclass(frozen=True)
class ReleaseTarget:
    config: str
    temp_c: float
    quantity: str
    amp_deg: float
    value: float
    tolerance: float
    amp_ref_deg: float = math.nan
    source: str = ""

    @property
    def fitted(self) -> bool:
        return not self.source.lower().startswith("predict")

    def label(self) -> str:
        name = case_name(self.config, self.temp_c)
        if self.quantity == "min_tension_n":
            return f"{name} release springs in tension up to {self.amp_deg:g} deg"
        if self.quantity == "f_drop_hz":
            return f"{name} release f drop {self.amp_ref_deg:g}->{self.amp_deg:g} deg"
        what = "zeta" if self.quantity == "zeta_pct" else "f"
        return f"{name} release {what} at {self.amp_deg:g} deg"


def case_name(config: str, temp_c: float) -> str:
    return f"{config} {temp_c:g} degC"


def _rows(path: Path, required: tuple[str, ...]) -> list[tuple[int, dict[str, str]]]:
    try:
        text = path.read_text()
    except OSError as exc:
        raise IdentifyError(f"{path}: cannot read ({exc.strerror})") from None
    lines = [(n, ln) for n, ln in enumerate(text.splitlines(), 1)]
    body = [(n, ln) for n, ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
    if not body:
        raise IdentifyError(f"{path}: no header row")
    header = [h.strip() for h in next(csv.reader([body[0][1]]))]
    missing = [c for c in required if c not in header]
    if missing:
        raise IdentifyError(f"{path}: header lacks {missing} (has {header})")
    out = []
    for n, ln in body[1:]:
        vals = next(csv.reader([ln]))
        if len(vals) > len(header):
            raise IdentifyError(f"{path}:{n}: {len(vals)} fields, header has {len(header)}")
        out.append((n, {h: v.strip() for h, v in zip(header, vals, strict=False)}))
    return out


def _num(path: Path, n: int, row: dict[str, str], key: str, default: float | None = None) -> float:
    raw = row.get(key, "")
    if raw == "" and default is not None:
        return default
    try:
        v = float(raw)
    except ValueError:
        raise IdentifyError(f"{path}:{n}: {key}: not a number: {raw!r}") from None
    if not math.isfinite(v):
        raise IdentifyError(f"{path}:{n}: {key}: not finite: {raw!r}")
    return v


def _ranged(
    path: Path,
    n: int,
    row: dict[str, str],
    key: str,
    lo: float,
    hi: float,
    default: float | None = None,
    *,
    lo_open: bool = False,
) -> float:
    """A number of the row in [lo, hi] ((lo, hi] with lo_open), else one error naming it."""
    v = _num(path, n, row, key, default)
    if not (lo < v if lo_open else lo <= v) or not v <= hi:
        where = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise IdentifyError(f"{path}:{n}: {key}: {v:g} is outside {where}")
    return v


def _config(path: Path, n: int, row: dict[str, str]) -> str:
    c = row["config"]
    if c not in ("steel", "sma"):
        raise IdentifyError(f"{path}:{n}: config must be steel or sma, not {c!r}")
    return c


def read_peaks(path: str | Path) -> list[PeakTarget]:
    p = Path(path)
    out = []
    for n, row in _rows(p, ("config", "temp_degc", "mode", "amp_deg", "f_hz")):
        mode_v = _num(p, n, row, "mode")
        if mode_v not in (1, 2, 3, 4):
            raise IdentifyError(f"{p}:{n}: mode must be 1..4, not {row['mode']!r}")
        mode = int(mode_v)
        sweep = row.get("sweep", "") or "max"
        if sweep not in ("max", "up", "down"):
            raise IdentifyError(f"{p}:{n}: sweep must be max, up or down, not {sweep!r}")
        amp = _ranged(p, n, row, "amp_deg", 0.0, 10.0, lo_open=True)
        f = _ranged(p, n, row, "f_hz", 1.0, 50.0)
        temp = _ranged(p, n, row, "temp_degc", *TEMP_RANGE_DEGC)
        amp_tol = _ranged(p, n, row, "amp_tol_pct", 0.0, 100.0, AMP_TOL_PCT, lo_open=True)
        f_tol = _ranged(p, n, row, "f_tol_hz", 0.0, 10.0, F_TOL_HZ, lo_open=True)
        out.append(
            PeakTarget(
                _config(p, n, row), temp, mode, amp, f, sweep, amp_tol, f_tol,
                row.get("source", ""),
            )
        )  # fmt: skip
    return out


def read_release(path: str | Path) -> list[ReleaseTarget]:
    p = Path(path)
    out = []
    for n, row in _rows(p, ("config", "temp_degc", "quantity", "amp_deg", "value", "tolerance")):
        q = row["quantity"]
        if q not in QUANTITIES:
            raise IdentifyError(f"{p}:{n}: quantity must be one of {QUANTITIES}, not {q!r}")
        ref = _num(p, n, row, "amp_ref_deg", math.nan)
        if q == "f_drop_hz" and not ref > 0:
            raise IdentifyError(f"{p}:{n}: f_drop_hz needs amp_ref_deg > 0")
        tol = _num(p, n, row, "tolerance")
        if not tol > 0:
            raise IdentifyError(f"{p}:{n}: tolerance must be > 0")
        temp = _ranged(p, n, row, "temp_degc", *TEMP_RANGE_DEGC)
        amp = _ranged(p, n, row, "amp_deg", 0.0, 10.0, lo_open=True)
        out.append(
            ReleaseTarget(
                _config(p, n, row), temp, q, amp, _num(p, n, row, "value"), tol, ref,
                row.get("source", ""),
            )
        )  # fmt: skip
    return out


def tension_limits(targets: list) -> list[ReleaseTarget]:
    """One lower limit per (configuration, temperature) with a fitted release target: the
    springs stay in tension in the twin's release up to TENSION_AMP_DEG."""
    cases = sorted({(t.config, t.temp_c) for t in targets
                    if isinstance(t, ReleaseTarget) and t.fitted})  # fmt: skip
    return [
        ReleaseTarget(config, temp, "min_tension_n", TENSION_AMP_DEG, TENSION_LIMIT_N,
                      TENSION_TOL_N, source="physics: an extension spring cannot push")
        for config, temp in cases
    ]  # fmt: skip


def write_peaks(path: Path, peaks: list[PeakTarget]) -> None:
    lines = ["config,temp_degc,mode,amp_deg,f_hz,sweep,amp_tol_pct,f_tol_hz,source"]
    for t in peaks:
        lines.append(
            f"{t.config},{t.temp_c:g},{t.mode},{t.amp_deg:.5g},{t.f_hz:.5g},{t.sweep},"
            f"{t.amp_tol_pct:g},{t.f_tol_hz:g},{t.source}"
        )
    path.write_text("\n".join(lines) + "\n")


def write_release(path: Path, rel: list[ReleaseTarget]) -> None:
    lines = ["config,temp_degc,quantity,amp_deg,value,tolerance,amp_ref_deg,source"]
    for t in rel:
        ref = "" if math.isnan(t.amp_ref_deg) else f"{t.amp_ref_deg:g}"
        lines.append(
            f"{t.config},{t.temp_c:g},{t.quantity},{t.amp_deg:g},{t.value:.5g},"
            f"{t.tolerance:g},{ref},{t.source}"
        )
    path.write_text("\n".join(lines) + "\n")
