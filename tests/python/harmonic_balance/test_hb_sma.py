"""SMA configuration: complex-modulus tables, folds of modes 3-4 from the cubic PMB terms."""

import json

import numpy as np
import pytest
from rig_host import harmonic_balance as hb
from rig_host.rig_params import RigParams
from rig_host.sma_modulus import ModulusTable, ModulusTableError


def _write_csv(path, table: ModulusTable) -> None:
    lines = ["# test table", "T_degC,A_mm,f_Hz,Fs0_N,ks_N_per_mm,eta"]
    for i, t in enumerate(table.t_degc):
        for j, a in enumerate(table.a_m):
            for k, f in enumerate(table.f_hz):
                row = (t, a * 1e3, f, table.fs0_n[i, j, k], table.ks_n_m[i, j, k] / 1e3)
                lines.append(",".join(repr(float(v)) for v in (*row, table.eta[i, j, k])))
    path.write_text("\n".join(lines) + "\n")


def test_csv_round_trip_and_units(tmp_path):
    ref = ModulusTable.fallback_bands()
    _write_csv(tmp_path / "m.csv", ref)
    got = ModulusTable.from_csv(tmp_path / "m.csv")
    a = np.array([0.1e-3, 0.8e-3, 1.7e-3])
    for t in (30.0, 41.0, 70.0):
        for x, y in zip(ref.lookup(t, a, 9.0), got.lookup(t, a, 9.0), strict=True):
            assert np.allclose(x, y, rtol=1e-12)
    assert got.ks_n_m.min() > 500  # N/mm in the file became N/m


def test_trilinear_interpolation_is_exact_for_a_trilinear_function():
    t = np.array([20.0, 40.0, 80.0])
    a = np.array([0.0, 1e-3, 3e-3])
    f = np.array([5.0, 9.0, 15.0])
    tt, aa, ff = np.meshgrid(t, a, f, indexing="ij")
    fun = lambda T, A, F: 1 + 0.1 * T + 2e3 * A - 0.3 * F + 5e2 * A * T  # noqa: E731
    tab = ModulusTable(t, a, f, fun(tt, aa, ff), 1e3 + fun(tt, aa, ff), 0.01 * fun(tt, aa, ff), "x")
    rng = np.random.default_rng(1)
    for _ in range(20):
        T = rng.uniform(20, 80)
        A = rng.uniform(0, 3e-3, size=4)
        F = rng.uniform(5, 15, size=4)
        fs0, _, _ = tab.lookup(T, A, F)
        # T*A is bilinear -> exact within a cell; the whole function is trilinear per cell.
        assert np.allclose(fs0, fun(T, A, F), rtol=1e-12)
    assert tab.clamped_lookups == 0
    tab.lookup(90.0, np.array([1e-3]), np.array([10.0]))
    assert tab.clamped_lookups == 1


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("T_degC,A_mm,f_Hz,Fs0_N,eta\n30,1,10,5,0.1\n", "lacks column"),
        ("T_degC,A_mm,f_Hz,Fs0_N,ks_N_per_mm,eta\n30,1,10,5,0.8,0.1\n30,2,x,5,0.8,0.1\n", ":3:"),
        (
            "T_degC,A_mm,f_Hz,Fs0_N,ks_N_per_mm,eta\n30,1,10,5,.8,.1\n30,2,10,5,.8,.1\n"
            "50,1,10,5,.8,.1\n",
            "full grid",
        ),
        ("", "empty"),
    ],
)
def test_bad_tables_are_clear_errors(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ModulusTableError, match=message):
        ModulusTable.from_csv(p)


def _folds_between(res, lo, hi) -> list[float]:
    return [float(f.y[8]) for f in res.branch.folds if lo <= f.y[8] <= hi]


def _solve(temp_c: float, table: ModulusTable, cubic: bool = True, hill: bool = False):
    params = RigParams() if cubic else RigParams().without_cubic()
    return hb.solve_response(hb.RotorHB(params, "sma", temp_c, table), 10.0, 15.0, hill=hill)


def _low_loss_70() -> ModulusTable:
    """Band-centre table but 2.5 % loss at 70 degC (the paper's SMA model gives 2-4 %)."""
    tab = ModulusTable.fallback_bands()
    tab.eta[2] = 0.025
    return tab


CASES = [
    (30.0, ModulusTable.fallback_bands),
    (50.0, ModulusTable.fallback_bands),
    (70.0, _low_loss_70),
]


@pytest.mark.parametrize(("temp_c", "table"), CASES)
def test_cubic_pmb_terms_fold_modes_3_and_4(temp_c, table):
    res = _solve(temp_c, table())
    assert res.branch.stopped_because == "reached lam_end"
    folds = _folds_between(res, 12.4, 13.7)
    assert len(folds) >= 2 and len(folds) % 2 == 0, folds
    assert len(folds) == len(res.branch.folds)  # nothing folds elsewhere
    # Inside a fold pair three states co-exist: two stable ones apart, an unstable between.
    pairs = sorted(zip(folds[::2], folds[1::2], strict=True), key=lambda p: -abs(p[0] - p[1]))
    f_mid = 0.5 * sum(pairs[0])
    sols = res.solutions_at(f_mid)
    assert [s["stable"] for s in sols] == [1.0, 0.0, 1.0]
    key = "beta_deg" if f_mid < 13.0 else "alpha_deg"
    assert sols[0][key] > 1.03 * sols[2][key]  # branch order: resonant state first
    # Without kappa the branch is single-valued: the linear response.
    flat = _solve(temp_c, table(), cubic=False)
    assert flat.branch.folds == []
    assert len(flat.solutions_at(f_mid)) == 1
    assert np.all(np.diff(flat.f_hz) > 0)


def test_hill_exponents_agree_with_the_fold_criterion_and_the_linear_limit():
    res = _solve(30.0, ModulusTable.fallback_bands(), hill=True)
    det_unstable = ~res.branch.stable
    hill_unstable = res.hill_max_real_1_s > hb.HILL_UNSTABLE_1_S
    assert det_unstable.any()
    assert np.array_equal(det_unstable, hill_unstable)
    # Far from resonance every exponent has the damping of a linear mode: negative.
    assert res.hill_max_real_1_s[0] < -0.1


def test_first_modes_stiffen_with_spring_temperature():
    peaks = []
    for t in (30.0, 50.0, 70.0):
        model = hb.RotorHB(RigParams(), "sma", t, ModulusTable.fallback_bands())
        res = hb.solve_response(model, 5.0, 9.5, hill=False)
        pk = res.peaks()["up"]
        peaks.append((pk["mode1"]["f_hz"], pk["mode2"]["f_hz"], pk["mode1"]["amp_deg"]))
    f1 = [p[0] for p in peaks]
    f2 = [p[1] for p in peaks]
    assert f1 == sorted(f1) and f2 == sorted(f2)
    assert f1[2] - f1[0] > 0.5  # paper: 6.1 -> 7.1 Hz from 30 to 70 degC


def test_cli_writes_json_and_png(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc = hb.main(["--config", "sma", "--temp-degc", "50", "--fallback-bands", "--out", "o"])
    assert rc == 0
    doc = json.loads((tmp_path / "o" / "hb_sma_50C.json").read_text())
    assert (tmp_path / "o" / "hb_sma_50C.png").stat().st_size > 10_000
    assert doc["modulus_source"].startswith("fallback")
    assert len(doc["folds"]) >= 2
    assert len(doc["branch"]["f_hz"]) == doc["points"]
    assert doc["branch"]["f_hz"][-1] == pytest.approx(15.0)
    # An SMA run without any table (and without the plant's tool) says what to do.
    monkeypatch.setattr(hb, "MODULUS_TOOL", "no/such/tool")
    assert hb.main(["--config", "sma", "--temp-degc", "50", "--out", "o"]) == 2
    assert "no SMA complex-modulus table" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        hb.main(["--config", "brass", "--out", "o"])


PLANT_TOOL = hb.REPO_ROOT / hb.MODULUS_TOOL
PAPER_TABLE3_SMA_50 = {"mode1": (0.70, 6.6), "mode2": (0.39, 7.5), "mode3": (0.77, 12.8),
                       "mode4": (0.68, 13.3)}  # fmt: skip


@pytest.mark.skipif(not PLANT_TOOL.is_file(), reason=f"{hb.MODULUS_TOOL} not built")
def test_cli_with_the_plant_sma_law_lands_near_table_3(tmp_path):
    """HB with the modulus the plant's tool measures on its own SMA law, at 50 degC."""
    assert (
        hb.main(["--config", "sma", "--temp-degc", "50", "--out", str(tmp_path), "--no-hill"]) == 0
    )
    doc = json.loads((tmp_path / "hb_sma_50C.json").read_text())
    assert doc["modulus_source"] == str(tmp_path / "sma_modulus.csv")
    assert doc["modulus_branch_points_outside_table"] == 0
    for mode, (amp, f) in PAPER_TABLE3_SMA_50.items():
        got = doc["peaks"]["up"][mode]
        assert got["amp_deg"] == pytest.approx(amp, rel=0.3), mode
        assert got["f_hz"] == pytest.approx(f, abs=0.5), mode
