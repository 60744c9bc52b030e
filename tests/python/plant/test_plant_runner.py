"""The offline runner's command line: help, errors, CSV columns, determinism."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from plantsim import MODULUS, csv, run

UNIT = re.compile(r"_(s|hz|rad|rad_s|m|m_s|m_s2|N|degc|deg|flag|substeps|bits|mm|N_mm|mJ|c)$")


def test_help_documents_every_option():
    proc = run(["--help"])
    assert proc.returncode == 0
    for opt in (
        "--config", "--params", "--set", "--temp-degc", "--temp-switch-degc", "--seed",
        "--speed-hz", "--ramp-hz", "--release-alpha-deg", "--release-beta-deg",
        "--sweep-hz", "--dwell-s", "--measure-s", "--linearise", "--dump-params",
        "--duration-s", "--rate-hz", "--out",
    ):  # fmt: skip
        assert opt in proc.stdout, opt


def test_bad_arguments_fail_clearly(tmp_path: Path):
    cases = [
        (["--config", "brass", "--speed-hz", "5"], "brass"),
        (["--speed-hz", "fast"], "--speed-hz"),
        ([], "no scenario"),
        (["--speed-hz", "5", "--ramp-hz", "0:5:10"], "only one"),
        (["--ramp-hz", "0:5"], "--ramp-hz"),
        (["--speed-hz", "5", "--rate-hz", "300"], "--rate-hz"),
        (["--speed-hz", "5", "--set", "no_such=1"], "no_such"),
        (["--speed-hz", "5", "--set", "physics_dt_s=3e-4"], "physics_dt_s"),
        (["--speed-hz", "5", "--bogus", "1"], "unknown option"),
        (["--speed-hz", "5", "--out", str(tmp_path / "no" / "such" / "f.csv")], "--out"),
    ]
    for args, needle in cases:
        proc = run(args)
        assert proc.returncode == 2, (args, proc.returncode)
        assert needle in proc.stderr, (args, proc.stderr)
    cfg = tmp_path / "bad.cfg"
    cfg.write_text("base = sma\nkappa1_N_m3 = 9e6\nkappa2_N_m3 = lots\n")
    proc = run(["--params", str(cfg), "--speed-hz", "5"])
    assert proc.returncode == 2
    assert f"{cfg}:3: kappa2_N_m3: not a number" in proc.stderr


def test_csv_columns_have_units_and_config_file_applies(tmp_path: Path):
    d = csv(["--config", "sma", "--temp-degc", "50", "--speed-hz", "7", "--duration-s", "0.5"])
    names = d.dtype.names
    assert names[:6] == ("t_s", "speed_hz", "alpha_rad", "beta_rad", "x_m", "y_m")
    for n in names:
        assert UNIT.search(n), f"column {n} has no unit suffix"
    for n in ("spring_neg_x_tension_N", "air_a_degc", "spring_pos_y_degc", "magnet_degc"):
        assert n in names
    assert "contact_flag" in names
    assert len(d) == 501 and np.all(d["speed_hz"] == 7.0)
    assert np.allclose(d["air_a_degc"], 50.0) and np.allclose(d["spring_neg_x_degc"], 50.0)
    # the same run from a dumped config file gives the same bits
    cfg = tmp_path / "sma.cfg"
    cfg.write_text(run(["--config", "sma", "--dump-params"]).stdout)
    e = csv(["--params", str(cfg), "--temp-degc", "50", "--speed-hz", "7", "--duration-s", "0.5"])
    assert np.array_equal(d["alpha_rad"], e["alpha_rad"])


def test_seed_and_rate(tmp_path: Path):
    args = ["--config", "steel", "--speed-hz", "7", "--duration-s", "0.2"]
    a = csv([*args, "--seed", "5"])
    b = csv([*args, "--seed", "5"])
    c = csv([*args, "--seed", "6", "--rate-hz", "100"])
    assert np.array_equal(a["probe_x_m"], b["probe_x_m"])
    assert not np.array_equal(a["probe_x_m"][10::10], c["probe_x_m"][1:])
    assert np.array_equal(a["alpha_rad"][::10], c["alpha_rad"])  # truth ignores the seed


def test_ramp_and_temperature_switch():
    d = csv(
        [
            *("--config", "sma", "--temp-degc", "30", "--ramp-hz", "0:10:2"),
            *("--temp-switch-degc", "70:1.0", "--duration-s", "3", "--rate-hz", "100"),
        ]
    )
    t = d["t_s"]
    assert abs(np.interp(1.0, t, d["speed_hz"]) - 5.0) < 1e-6
    assert np.all(d["speed_hz"][t >= 2.0] == 10.0)
    assert np.all(d["air_a_degc"][t < 1.0] == 30.0) and np.all(d["air_a_degc"][t > 1.0] == 70.0)
    # the springs follow with their ~1.7 s lag
    ts = np.interp(2.7, t, d["spring_pos_x_degc"])
    assert 30.0 + 40.0 * 0.55 < ts < 30.0 + 40.0 * 0.75


def test_modulus_tool_writes_table_and_loops(tmp_path: Path):
    import subprocess

    table, loops = tmp_path / "t.csv", tmp_path / "l.csv"
    proc = subprocess.run(
        [
            *(str(MODULUS), "--temps-degc", "30,70", "--amps-mm", "1", "--freqs-hz", "10"),
            *("--out", str(table), "--loops-out", str(loops)),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    t = np.genfromtxt(table, delimiter=",", names=True)
    assert len(t) == 2 and 0.80 <= t["ks_N_mm"][0] <= 0.90 and 1.34 <= t["ks_N_mm"][1] <= 1.46
    lo = np.genfromtxt(loops, delimiter=",", names=True)
    assert lo["u_mm"].min() < 5.1 and lo["u_mm"].max() > 6.9
    bad = subprocess.run([str(MODULUS), "--amps-mm", "x"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--amps-mm" in bad.stderr
