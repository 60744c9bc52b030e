"""rig identify: measurement files, the parameter space, and a small identification on a
2-worker local Dask cluster that recovers known parameters from synthetic peaks."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from rig_host.cli import main as rig_main
from rig_host.identify.model import PARAMETERS, FitSpace, IdentifyError, base_params, config_text
from rig_host.identify.predict import CaseRequest, Tools, predict_case
from rig_host.identify.targets import PeakTarget, read_peaks, read_release, write_peaks

ROOT = Path(__file__).resolve().parents[3]
SIM = ROOT / "build" / "hil_plant_sim"
MODULUS = ROOT / "build" / "hil_plant_sma_modulus"


@pytest.fixture(scope="module")
def base() -> dict[str, dict[str, float]]:
    if not SIM.exists():
        pytest.fail(f"{SIM} not built")
    return {c: base_params(c, SIM) for c in ("steel", "sma")}


def test_peak_and_release_files_of_the_paper_rig_read() -> None:
    d = ROOT / "hil_plant" / "configs" / "experiment"
    peaks = read_peaks(d / "peaks.csv")
    assert len(peaks) == 11 and {(p.config, p.temp_c) for p in peaks} == {
        ("steel", 25.0), ("sma", 30.0), ("sma", 70.0)}  # fmt: skip
    rel = read_release(d / "release.csv")
    assert next(r for r in rel if not r.fitted).temp_c == 50.0  # 50 degC is predicted only


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("config,temp_degc,mode,amp_deg\nsma,30,1,0.4\n", "header lacks"),
        ("config,temp_degc,mode,amp_deg,f_hz\nbrass,30,1,0.4,7\n", "steel or sma"),
        ("config,temp_degc,mode,amp_deg,f_hz\nsma,30,5,0.4,7\n", "mode must be 1..4"),
        ("config,temp_degc,mode,amp_deg,f_hz\nsma,30,1,x,7\n", "amp_deg: not a number"),
        ("config,temp_degc,mode,amp_deg,f_hz\nsma,30,1,nan,7\n", "not finite"),
    ],
)
def test_bad_peak_tables_name_file_and_line(tmp_path: Path, text: str, message: str) -> None:
    p = tmp_path / "p.csv"
    p.write_text(text)
    with pytest.raises(IdentifyError, match=message):
        read_peaks(p)


def test_cli_errors_are_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert rig_main(["identify", "--out", str(tmp_path)]) == 2
    assert "no measurements" in capsys.readouterr().err
    p = tmp_path / "p.csv"
    p.write_text("config,temp_degc,mode,amp_deg,f_hz\nsteel,25,1,1.0,7.0\n")
    assert (
        rig_main(["identify", "--peaks", str(p), "--fit", "nonsense", "--out", str(tmp_path)]) == 2
    )
    assert "unknown parameter" in capsys.readouterr().err
    for bad in ("1", "nan", "17"):
        args = ["identify", "--peaks", str(p), "--goal-norm", bad, "--out", str(tmp_path)]
        assert rig_main(args) == 2
        assert "--goal-norm must be a number in 2..16" in capsys.readouterr().err
    doc = tmp_path / "doc.md"
    doc.write_text("# no markers\n")
    args = ["identify", "--peaks", str(p), "--markdown", str(doc), "--out", str(tmp_path)]
    assert rig_main(args) == 2  # refused before the fit, the document untouched
    assert "no '<!-- rig identify --markdown: begin -->'" in capsys.readouterr().err
    assert doc.read_text() == "# no markers\n"


def test_markdown_table_is_written_between_the_markers(tmp_path: Path) -> None:
    from rig_host.identify.markdown import BEGIN, END, write_into

    rows = [
        {"target": "sma 30 degC mode 3", "fitted": True, "kind": "peak", "within": False,
         "measured_amp_deg": 0.63, "measured_f_hz": 12.8, "twin_amp_deg": 0.5103,
         "twin_f_hz": 12.6, "paper_amp_deg": 0.887, "paper_f_hz": 12.76,
         "amp_tol_pct": 10.0, "f_tol_hz": 0.15},
        {"target": "sma 50 degC release zeta at 1 deg", "fitted": False, "kind": "release",
         "quantity": "zeta_pct", "measured": 5.0, "tolerance": 0.75, "twin": 4.49,
         "paper": None, "within": True},
        {"target": "sma 70 degC mode 3", "fitted": True, "kind": "peak", "within": True,
         "measured_amp_deg": 0.52, "measured_f_hz": 13.3, "twin_amp_deg": 0.5,
         "twin_f_hz": 13.26, "paper_amp_deg": None, "paper_f_hz": None,
         "amp_tol_pct": 10.0, "f_tol_hz": 0.15},
    ]  # fmt: skip
    fit = {"targets": rows, "summary": {"cost": 4.466, "paper_cost": 115.2, "paper_within_goal": 0}}
    doc = tmp_path / "doc.md"
    doc.write_text(f"before\n{BEGIN}\nold table\n{END}\nafter\n")
    write_into(doc, fit)
    text = doc.read_text()
    assert text.startswith(f"before\n{BEGIN}\n| target |") and text.endswith(f"{END}\nafter\n")
    assert "old table" not in text
    assert "| sma 30 degC mode 3 | 0.63° @ 12.8 Hz | 0.510° @ 12.60 Hz | 0.887° @ 12.76 Hz | " \
        "no (\u221219.0 %, \u22120.20 Hz) |" in text  # fmt: skip
    predicted = "| sma 50 degC release zeta at 1 deg (predicted) | 5 % | 4.49 % | no value | yes |"
    assert predicted in text
    assert "| sma 70 degC mode 3 | 0.52° @ 13.3 Hz | 0.500° @ 13.26 Hz | no peak | yes |" in text
    assert "the twin at 1 of the 2 fitted targets (the paper's model at 0); cost" in text


def test_sma_law_between_fitted_temperatures_is_the_linear_law(base: dict) -> None:
    space = FitSpace(["sma_F0_lo_N", "sma_F0_hi_N"], base)
    f = space.fields("sma", space.values(space.start({"sma_F0_lo_N": 4.0, "sma_F0_hi_N": 10.0})))
    assert f["sma_F0_mid_N"] == pytest.approx(7.0)  # 50 degC halfway between 30 and 70 degC
    assert "steel_Ft0_N" not in f


def _synthetic_peaks(base: dict, true: dict[str, float], path: Path) -> None:
    space = FitSpace([], base, fixed=true)
    f = space.fields("steel", space.values(space.start()))
    req = CaseRequest("steel", 25.0, {**base["steel"], **f}, config_text("steel", f, []),
                      Tools(str(SIM), str(MODULUS)), peaks=True)  # fmt: skip
    pred = predict_case(req)
    targets = []
    for mode, sweep in ((1, "max"), (2, "max")):
        a, fr = pred.peak(mode, sweep)
        targets.append(PeakTarget("steel", 25.0, mode, a, fr, sweep, 1.0, 0.01, "synthetic"))
    write_peaks(path, targets)


def test_small_identification_on_two_local_workers(base: dict, tmp_path: Path) -> None:
    """Imbalance and steel pre-tension moved by +30 % and +50 %: the fit on the synthetic
    mode 1-2 peaks (tight weights) finds them again from the builtin values."""
    true = {"u_imb_kg_m2": 14.8e-6 * 1.3, "steel_Ft0_N": 4.5}
    peaks = tmp_path / "peaks.csv"
    _synthetic_peaks(base, true, peaks)
    out = tmp_path / "fit"
    rc = rig_main(["identify", "--peaks", str(peaks), "--fit", "u_imb_kg_m2,steel_Ft0_N",
                   "--out", str(out), "--workers", "2", "--max-evaluations", "12",
                   "--no-report"])  # fmt: skip
    assert rc == 0
    doc = json.loads((out / "fit.json").read_text())
    got = {p["name"]: p for p in doc["parameters"]}
    for name, value in true.items():
        p = got[name]
        print(f"{name}: true {value:.5g}, fitted {p['value']:.5g} +- {p['sigma']}")
        assert p["value"] == pytest.approx(value, rel=0.02), name
        assert p["sigma"] is not None and math.isfinite(p["sigma"])
    cfg = (out / "steel_rig.cfg").read_text()
    assert cfg.splitlines()[-3:] and "base = steel" in cfg and "u_imb_kg_m2 = " in cfg
    assert doc["summary"]["within_goal"] == 2
    assert all(PARAMETERS[p["name"]].lo <= p["value"] <= PARAMETERS[p["name"]].hi
               for p in doc["parameters"])  # fmt: skip


def test_spring_tension_is_a_one_sided_limit() -> None:
    """tension_limits adds one per case with a fitted release; its residual is zero above the
    limit and grows below it, and it is within the goal only at or above it."""
    import numpy as np
    from rig_host.identify.fit import residuals_of, within_goal
    from rig_host.identify.predict import CasePrediction, ReleaseTrend
    from rig_host.identify.targets import ReleaseTarget, tension_limits

    rel = [ReleaseTarget("sma", 30.0, "zeta_pct", 1.0, 7.0, 1.05),
           ReleaseTarget("sma", 50.0, "zeta_pct", 1.0, 5.0, 0.75, source="predict: x")]  # fmt: skip
    (limit,) = tension_limits(rel)  # none for the predicted 50 degC row
    got = (limit.config, limit.temp_c, limit.quantity, limit.value)
    assert got == ("sma", 30.0, "min_tension_n", 0.0)
    # a decay from 2 deg: the tension dips to -0.3 N while above 1 deg, to 0.2 N below it
    trend = ReleaseTrend(np.empty(0), np.empty(0), np.empty(0))
    trend.rest_max_deg = np.array([2.0, 1.5, 1.0, 0.6, 0.3])
    trend.tension_min_n = np.array([-0.3, 0.5, 0.2, 0.9, 1.0])
    pred = CasePrediction("sma", 30.0, release=trend)
    assert trend.least_tension_n(1.0) == 0.2
    assert residuals_of(limit, pred) == [0.0] and within_goal(limit, pred)
    trend.tension_min_n[3] = -0.05
    assert residuals_of(limit, pred) == [pytest.approx(-0.5)] and not within_goal(limit, pred)


@pytest.mark.parametrize("norm_p", [2.0, 4.0, 8.0])
def test_goal_norm_residuals_sum_to_the_norm_and_carry_their_jacobian(norm_p: float) -> None:
    import numpy as np
    from rig_host.identify.fit import goal_norm_residuals

    a = np.array([[1.0, -0.5], [0.3, 2.0], [-1.2, 0.1], [0.0, 0.0]])
    b = np.array([0.9, -1.3, 0.2, 0.0])  # a one-sided limit at 0: r = 0

    def r_of(u: np.ndarray) -> np.ndarray:
        return a @ u + b

    u = np.array([0.2, -0.1])
    g, dg = goal_norm_residuals(r_of(u), a, norm_p)
    assert float(g @ g) == pytest.approx(float(np.sum(np.abs(r_of(u)) ** norm_p)))
    h = 1e-6
    for j in range(2):
        step = np.eye(2)[j] * h
        fd = (goal_norm_residuals(r_of(u + step), a, norm_p)[0] - g) / h
        assert dg[:, j] == pytest.approx(fd, rel=1e-4, abs=1e-6)
    assert np.all(np.isfinite(dg))  # the zero residual has a zero, finite derivative


@pytest.mark.parametrize("twin", [False, True], ids=["model", "twin"])
def test_harmonic_balance_peaks_move_smoothly_with_the_parameters(base: dict, twin: bool) -> None:
    """Steel, up and down sweeps: a relative change of 1e-7 in the damping moves no peak by
    more than 1e-4 (deg, Hz). A peak at a jump is at the fold's speed (where the sweep lands
    on the other branch), not at whichever branch point the continuation placed after it
    (which moved a twin's mode 4 by 0.01 Hz and 0.007 deg for -1e-7 in cm_1_s)."""
    from rig_host.identify.model import parse_config
    from rig_host.identify.predict import hb_peaks

    plant = dict(base["steel"])
    if twin:
        cfg = ROOT / "hil_plant" / "configs" / "steel_rig.cfg"
        plant.update(parse_config(cfg.read_text(), str(cfg)))
    tools = Tools(str(SIM), str(MODULUS))
    peaks = []
    for rel in (0.0, 1e-7, -1e-7):
        p = {**plant, "cm_1_s": plant["cm_1_s"] * (1.0 + rel)}
        req = CaseRequest("steel", 25.0, p, config_text("steel", {}, []), tools, peaks=True)
        peaks.append(hb_peaks(req, None)[0])
    for sweep in ("up", "down"):
        assert set(peaks[0][sweep]) >= {1, 2, 4}
        for mode, (a0, f0) in peaks[0][sweep].items():
            for other in peaks[1:]:
                a1, f1 = other[sweep][mode]
                assert abs(a1 - a0) < 1e-4 and abs(f1 - f0) < 1e-4, (sweep, mode, a0, f0, a1, f1)
