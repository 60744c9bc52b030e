"""The committed twin of the paper's rig (hil_plant/configs/{steel,sma}_rig.cfg) against what
the rig measured (hil_plant/configs/experiment), judged with the goal of docs/TWIN.md (peaks
±10 %, ±0.15 Hz by the harmonic balance as fitted; release values within their tolerance
from time-domain releases):

* steel meets the goal at every target;
* the springs stay in tension in every case's release up to 1 deg (the limit rig identify
  fits with: an extension spring cannot push);
* every fitted SMA target is within the goal too: a target that leaves it fails the test
  (the predicted 50 degC release damping is reported, not judged: it is not fitted);
* over all targets the twin is at least twice as close to the rig as the paper's model (the
  builtin sets) in the fit's cost and meets the goal at more targets than the model."""

from __future__ import annotations

from pathlib import Path

import pytest
from rig_host.identify.cli import start_values
from rig_host.identify.fit import Evaluator, predicted, within_goal
from rig_host.identify.model import FitSpace, base_params
from rig_host.identify.predict import Tools
from rig_host.identify.targets import PeakTarget, read_peaks, read_release, tension_limits
from rig_host.tasks import Engine

ROOT = Path(__file__).resolve().parents[3]
CONFIGS = ROOT / "hil_plant" / "configs"
EXPERIMENT = CONFIGS / "experiment"
SIM = ROOT / "build" / "hil_plant_sim"
MODULUS = ROOT / "build" / "hil_plant_sma_modulus"


def _misses(preds: dict, targets: list) -> dict[str, str]:
    out = {}
    for t in targets:
        if not t.fitted or within_goal(t, preds[(t.config, t.temp_c)]):
            continue
        v = predicted(t, preds[(t.config, t.temp_c)])
        if isinstance(t, PeakTarget):
            da = (v[0] / t.amp_deg - 1.0) * 100.0
            df = v[1] - t.f_hz
            out[t.label()] = f"{v[0]:.3f} deg @ {v[1]:.2f} Hz ({da:+.1f} %, {df:+.2f} Hz)"
        else:
            out[t.label()] = f"{v[0]:.3g} vs {t.value:g} +- {t.tolerance:g}"
    return out


def _cost(preds: dict, targets: list) -> float:
    from rig_host.identify.fit import residuals_of

    r = [v for t in targets if t.fitted for v in residuals_of(t, preds[(t.config, t.temp_c)])]
    return 0.5 * sum(v * v for v in r)


def test_committed_twin_against_the_rig() -> None:
    for b in (SIM, MODULUS):
        if not b.exists():
            pytest.fail(f"{b} not built")
    base = {c: base_params(c, SIM) for c in ("steel", "sma")}
    # the committed configs as `rig identify --start` reads them
    configs = [str(CONFIGS / f"{config}_rig.cfg") for config in ("steel", "sma")]
    given = start_values(configs, FitSpace([], base))
    targets = [*read_peaks(EXPERIMENT / "peaks.csv"), *read_release(EXPERIMENT / "release.csv")]
    targets += tension_limits(targets)  # as rig identify fits: springs that never push
    tools = Tools(str(SIM), str(MODULUS))
    with Engine(workers=2, progress=False) as eng:
        twin = Evaluator(FitSpace([], base, fixed=given), targets, eng, tools)
        preds = twin.predict(twin.space.start())
        paper = Evaluator(FitSpace([], base), targets, eng, tools)
        paper_preds = paper.predict(paper.space.start())
    for t in targets:
        print(t.label(), "twin", predicted(t, preds[(t.config, t.temp_c)]),
              "paper", predicted(t, paper_preds[(t.config, t.temp_c)]))  # fmt: skip
    steel = [t for t in targets if t.config == "steel"]
    missed = _misses(preds, steel)
    assert not missed, f"the steel twin misses: {missed}"
    missed = _misses(preds, targets)
    for label, what in missed.items():
        print(f"outside the goal: {label}: {what}")
    assert not missed, f"outside the goal: {missed}"
    twin_cost, paper_cost = _cost(preds, targets), _cost(paper_preds, targets)
    print(f"cost: twin {twin_cost:.3g}, paper model {paper_cost:.3g}")
    assert twin_cost < 0.5 * paper_cost
    assert len(_misses(preds, targets)) < len(_misses(paper_preds, targets))
