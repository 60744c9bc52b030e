"""The twin's parameters, their physical bounds, and what the model predicts for a target.

A `FitSpace` is the list of plant parameters `rig identify` may move (`PARAMETERS`, each with
the plant_params_t fields it sets, its bounds and why).  A parameter vector becomes plant
fields (`FitSpace.fields`) and a plant configuration file per configuration
(`config_text`), the one file every runner takes with `--params`.

Predictions (`predict_case`, one task per (configuration, temperature)):

* steady imbalance-response peaks (Table 3) by the harmonic balance (rig_host.harmonic_balance,
  valid for the steady synchronous response: ~25x faster than stepped time-domain sweeps,
  `make bench-hb`), the SMA law entering through its complex modulus measured by the plant's
  own tool (build/hil_plant_sma_modulus --params CFG) at the case's temperature;
* release trends (damping ratio and frequency against amplitude) by the time-domain plant
  (build/hil_plant_sim --release-alpha-deg ... --release-housing-mm ..., released in the first
  mode's shape) and the paper's eq. 39 local fits (rig_host.analysis.release_fit): a free
  decay through the hysteretic springs is what the describing function handles worst.

The SMA law's temperature dependence is a model, not a table: each law parameter p is fitted
at the two temperatures the measurements give (the `lo` and `hi` nodes, 30 and 70 degC) and
the plant's middle node is set on the straight line between them, i.e. p(T) is linear in T
(Clausius-Clapeyron: the transformation stress of NiTi rises linearly with temperature above
A_f, so force, stiffness and the width of the hysteresis follow it to first order).  So a
twin fitted at 30 and 70 degC predicts 50 degC (and any T between) without being fitted there.
"""

from __future__ import annotations

import math
import subprocess
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from rig_host.errors import RigError

REPO_ROOT = Path(__file__).resolve().parents[4]
DEG = math.pi / 180.0
SMA_NODES = ("lo", "hi")  # fitted temperature nodes; "mid" follows the linear law
SMA_LAW = ("F0", "kb", "kh", "zs", "zs2", "ksoft")  # per-node fields sma_<name>_<node>_<unit>
SMA_UNITS = {"F0": "N", "kb": "N_m", "kh": "N_m", "zs": "N", "zs2": "N", "ksoft": "N_m"}
MAGNET_FIELDS = ("k1_N_m", "k2_N_m", "kappa1_N_m3", "kappa2_N_m3")


class IdentifyError(RigError):
    """Bad measurements, bad parameter choice, or a prediction that failed."""


@dataclass(frozen=True)
class Parameter:
    """One identifiable parameter: the plant fields it sets, its physical bounds and why."""

    name: str
    lo: float
    hi: float
    unit: str
    why: str
    configs: tuple[str, ...] = ("steel", "sma")  # configurations it acts on
    scale_fields: tuple[str, ...] = ()  # a dimensionless factor on these base fields

    def fields_of(self, value: float, base: dict[str, float]) -> dict[str, float]:
        if self.scale_fields:
            return {f: base[f] * value for f in self.scale_fields}
        return {self.name: value}


def _sma(name: str, node: str, lo: float, hi: float, why: str) -> Parameter:
    return Parameter(
        f"sma_{name}_{node}_{SMA_UNITS[name]}", lo, hi, SMA_UNITS[name].replace("_", "/"), why,
        ("sma",),
    )  # fmt: skip


# Bounds (docs/TWIN.md explains each): wide enough for a rig that differs from the paper's
# model, narrow enough to stay physical.
PARAMETERS: dict[str, Parameter] = {
    p.name: p
    for p in (
        Parameter("cm_1_s", 0.05, 3.0, "1/s",
                  "mass-proportional damping: structural damping 0.1-3 % of the 7-13 Hz modes"),
        Parameter("ck_s", 0.0, 0.6e-3, "s",
                  "stiffness-proportional damping: below 4 % at 13 Hz alone (the erratum's "
                  "16e-3 s would be 65 %)"),
        Parameter("u_imb_kg_m2", 2e-6, 60e-6, "kg m^2",
                  "disc imbalance moment: 0.1-4 g at the disc's 10-15 mm radius and lever"),
        Parameter("phi_u_rad", -math.pi, math.pi, "rad", "imbalance phase (any)"),
        Parameter("e1_m", 0.0, 0.5e-3, "m",
                  "lower magnet eccentricity: below the 0.5 mm machining/assembly tolerance"),
        Parameter("phi1_rad", -math.pi, math.pi, "rad", "lower eccentricity phase (any)"),
        Parameter("e2_m", 0.0, 0.5e-3, "m", "upper magnet eccentricity, as e1"),
        Parameter("phi2_rad", -math.pi, math.pi, "rad", "upper eccentricity phase (any)"),
        Parameter("magnet_scale", 0.75, 1.3, "-",
                  "one factor on k1, k2, kappa1, kappa2: NdFeB remanence spread and the "
                  "air gap's +-10 % tolerance (force ~ 1/gap^2)",
                  scale_fields=MAGNET_FIELDS),
        Parameter("mag_remanence_coef_1_K", 0.0008, 0.0013, "1/K",
                  "NdFeB reversible remanence coefficient: 0.08-0.13 %/K (grades N-SH)"),
        Parameter("steel_Ft0_N", 0.5, 8.0, "N",
                  "steel spring initial tension (pre-tension at the fixture)", ("steel",)),
        Parameter("steel_Kt_N_m", 0.9e3, 1.3e3, "N/m",
                  "steel spring axial stiffness: Table 1's 1.1 N/mm +-20 % (wire, coils)",
                  ("steel",)),
        _sma("F0", "lo", 2.0, 12.0, "mean tension at u0 (the pre-tension), 30 degC"),
        _sma("F0", "hi", 4.0, 16.0, "mean tension at u0, 70 degC"),
        _sma("kb", "lo", 100.0, 2500.0, "backbone slope at u0 (large-amplitude stiffness)"),
        _sma("kb", "hi", 200.0, 3000.0, "backbone slope at u0, 70 degC"),
        _sma("kh", "lo", 0.0, 3000.0, "narrow hysteresis element's initial stiffness"),
        _sma("kh", "hi", 0.0, 3000.0, "narrow element's initial stiffness, 70 degC"),
        _sma("zs", "lo", 0.0, 3.0, "narrow element's saturation force (loop height)"),
        _sma("zs", "hi", 0.0, 3.0, "narrow element's saturation force, 70 degC"),
        _sma("zs2", "lo", 0.0, 3.0, "wide element's strength (loss at large amplitude)"),
        _sma("zs2", "hi", 0.0, 3.0, "wide element's strength, 70 degC"),
        Parameter("sma_uy2_m", 0.5e-3, 6e-3, "m",
                  "wide element's yield deflection (one for all temperatures): where the "
                  "springs soften and their loss grows", ("sma",)),
        Parameter("sma_bw2_n", 1.0, 6.0, "-",
                  "wide element's Bouc-Wen exponent: how sharply it yields", ("sma",)),
        _sma("ksoft", "lo", 0.0, 2000.0,
             "lossless softening stiffness at u0, 30 degC: stiffness in small motions that "
             "large ones lose without loss (up to the rig's ~1.1 N/mm between 0.2 and 2 mm)"),
        _sma("ksoft", "hi", 0.0, 2000.0, "lossless softening stiffness at u0, 70 degC"),
        Parameter("sma_lambda_m", 0.5e-3, 6e-3, "m",
                  "backbone knee length (one for all temperatures): how soon the force turns "
                  "from the steep first stretch into the flat transformation plateau (the "
                  "model's 3 mm is an assumption; a short knee gives a flat plateau at u0)",
                  ("sma",)),
        Parameter("sma_usoft_m", 0.1e-3, 3e-3, "m",
                  "lossless softening width (one for all temperatures): the deflection over "
                  "which the small-motion stiffness fades (the rig's between 0.2 and 2 mm)",
                  ("sma",)),
    )
}  # fmt: skip


def base_params(config: str, exe: Path | None = None) -> dict[str, float]:
    """The builtin plant parameters of `config`, as the plant itself prints them."""
    exe = exe or REPO_ROOT / "build" / "hil_plant_sim"
    try:
        proc = subprocess.run(
            [str(exe), "--config", config, "--dump-params"], capture_output=True, text=True
        )
    except OSError as exc:
        raise IdentifyError(f"cannot run {exe}: {exc} (make build/hil_plant_sim)") from None
    if proc.returncode != 0:
        raise IdentifyError(f"{exe} --dump-params: {proc.stderr.strip()}")
    return parse_config(proc.stdout, f"{config} builtin")


def parse_config(text: str, what: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for n, line in enumerate(text.splitlines(), 1):
        body = line.split("#", 1)[0].strip()
        if not body or body.startswith("base"):
            continue
        name, sep, value = body.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise IdentifyError(f"{what}:{n}: not 'field = number': {line!r}") from None
        if not sep:
            raise IdentifyError(f"{what}:{n}: not 'field = number': {line!r}")
    return out


@dataclass
class FitSpace:
    """The parameters being fitted (names of PARAMETERS) and the values of the rest."""

    names: list[str]
    base: dict[str, dict[str, float]]  # config -> builtin fields
    fixed: dict[str, float] = field(default_factory=dict)  # parameter values not fitted

    def __post_init__(self) -> None:
        unknown = [n for n in self.names if n not in PARAMETERS]
        if unknown:
            raise IdentifyError(
                f"unknown parameter(s) {unknown}; choose from {', '.join(PARAMETERS)}"
            )

    @property
    def lower(self) -> np.ndarray:
        return np.array([PARAMETERS[n].lo for n in self.names])

    @property
    def upper(self) -> np.ndarray:
        return np.array([PARAMETERS[n].hi for n in self.names])

    def start(self, config_values: dict[str, float] | None = None) -> np.ndarray:
        """Start vector: the given values, else the builtin value, clipped into the bounds."""
        x = []
        for n in self.names:
            v = (config_values or {}).get(n, self.fixed.get(n, self.default(n)))
            p = PARAMETERS[n]
            x.append(min(max(v, p.lo), p.hi))
        return np.array(x)

    def default(self, name: str) -> float:
        p = PARAMETERS[name]
        if p.scale_fields:
            return 1.0
        cfg = "sma" if "sma" in p.configs and name.startswith("sma_") else p.configs[0]
        return self.base[cfg][name]

    def values(self, x: np.ndarray) -> dict[str, float]:
        """Every parameter's value: the fitted ones from x, the others fixed or builtin."""
        vals = {n: self.fixed.get(n, self.default(n)) for n in PARAMETERS}
        vals.update({n: float(v) for n, v in zip(self.names, x, strict=True)})
        return vals

    def fields(self, config: str, values: dict[str, float]) -> dict[str, float]:
        """Plant fields of `config` that differ from its builtin set for these values."""
        base = self.base[config]
        out: dict[str, float] = {}
        for n, v in values.items():
            p = PARAMETERS[n]
            if config not in p.configs:
                continue
            out.update(p.fields_of(v, base))
        if config == "sma":
            tl, tm, th = base["sma_T_lo_degc"], base["sma_T_mid_degc"], base["sma_T_hi_degc"]
            w = (tm - tl) / (th - tl)
            for law in SMA_LAW:
                unit = SMA_UNITS[law]
                lo = out.get(f"sma_{law}_lo_{unit}", base[f"sma_{law}_lo_{unit}"])
                hi = out.get(f"sma_{law}_hi_{unit}", base[f"sma_{law}_hi_{unit}"])
                if f"sma_{law}_lo_{unit}" in out or f"sma_{law}_hi_{unit}" in out:
                    out[f"sma_{law}_mid_{unit}"] = lo + w * (hi - lo)
        return {k: v for k, v in out.items() if v != base.get(k)}


def config_text(config: str, fields_: dict[str, float], header: list[str]) -> str:
    """A plant configuration file (hil_plant/README.md, "Config file format")."""
    lines = [f"# {h}" if h else "#" for h in header]
    lines += [f"base = {config}"]
    for k in sorted(fields_):
        lines.append(f"{k} = {fields_[k]:.10g}")
    return "\n".join(lines) + "\n"


def rig_params_of(plant: dict[str, float]) -> object:
    """rig_host.rig_params.RigParams from plant fields (the harmonic balance's parameters)."""
    from rig_host.rig_params import RigParams

    names = {f.name for f in fields(RigParams)}
    return RigParams(**{k: v for k, v in plant.items() if k in names})


def mode1_shape(plant: dict[str, float], spring_n_m: float) -> np.ndarray:
    """(alpha, beta, x, y) of the first undamped mode at standstill, alpha = 1."""
    p = rig_params_of(plant)
    m = p.mass_matrix()  # type: ignore[attr-defined]
    k = p.stiffness_matrix() + np.diag([0.0, 0.0, spring_n_m, spring_n_m])  # type: ignore[attr-defined]
    w2, v = np.linalg.eig(np.linalg.solve(m, k))
    order = np.argsort(w2.real)
    vec = v[:, order[0]].real
    return vec / vec[0]
