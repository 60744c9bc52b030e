"""Run metadata sidecars and reports that judge what they show: configuration from the
sidecar (never from the file name), tolerances on the page, --strict with nothing judged,
a CAN log handed to `rig analyze`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from rig_host import runmeta
from rig_host.cli import main
from rig_host.errors import RigError


def ramp(path: Path, hold_and_stop: bool = False) -> Path:
    """0 -> 20 Hz at 0.8 Hz/s with two resonances; optionally 20 s standstill first and a
    hold and a stop after (as a HIL ramp-up run folder has them)."""
    dt = 1e-3
    t = np.arange(0, 45 if hold_and_stop else 25, dt)
    t_ramp = t - (20.0 if hold_and_stop else 0.0)
    f = np.clip(0.8 * t_ramp, 0.0, 20.0)
    if hold_and_stop:
        f = np.where(t > 44.0, np.clip(20.0 - 20.0 * (t - 44.0), 0.0, None), f)
    theta = 2 * math.pi * np.cumsum(f) * dt

    def amp(fn: float, g: float) -> np.ndarray:
        r = f / fn
        return g * r**2 / np.sqrt((1 - r**2) ** 2 + (0.06 * r) ** 2)

    alpha = (amp(6.1, 1e-3) + amp(13.3, 0.5e-3)) * np.cos(theta)
    beta = (amp(7.0, 0.5e-3) + amp(12.8, 1e-3)) * np.sin(theta)
    with path.open("w") as fh:
        fh.write("t_s,speed_hz,alpha_rad,beta_rad\n")
        np.savetxt(fh, np.column_stack((t, f, alpha, beta)), delimiter=",", fmt="%.9g")
    return path


def test_sidecar_round_trip_and_bad_values(tmp_path):
    csv = ramp(tmp_path / "a.csv")
    side = runmeta.write(csv, runmeta.RunMeta(config="sma", temp_degc=30.0, seed=1, kind="ramp"))
    assert side == tmp_path / "a.csv.meta.json"
    back = runmeta.read(csv)
    assert back is not None and back.config == "sma" and back.temp_degc == 30.0
    assert back.tools["rig-host"] and back.created_utc.endswith("Z")
    assert back.analysis_meta()["temp_c"] == "30"
    assert runmeta.sidecar_path(tmp_path) == tmp_path / "meta.json"
    assert runmeta.sidecar_path(tmp_path / "run.lcmlog") == tmp_path / "meta.json"
    with pytest.raises(RigError, match="brass"):
        runmeta.RunMeta(config="brass")
    with pytest.raises(RigError, match="finite"):
        runmeta.RunMeta(config="sma", temp_degc=math.nan)
    side.write_text("{not json")
    with pytest.raises(RigError, match="not a readable"):
        runmeta.read(csv)


def test_configuration_comes_from_the_sidecar_not_the_file_name(tmp_path, capsys):
    original = ramp(tmp_path / "steel.csv")  # the name says steel; the sidecar says SMA 30
    runmeta.write(original, runmeta.RunMeta(config="sma", temp_degc=30.0))
    out = tmp_path / "a"
    assert main(["analyze", str(original), "--out", str(out)]) == 0
    js = json.loads((out / "analysis.json").read_text())
    assert js["meta"]["config"] == "sma" and js["meta"]["temp_c"] == "30"
    # a copy under another name without its sidecar: no configuration, and a warning
    copy = tmp_path / "myrun.csv"
    copy.write_bytes(original.read_bytes())
    capsys.readouterr()
    assert main(["analyze", str(copy), "--out", str(tmp_path / "b")]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "no run metadata" in err and "--config" in err
    js = json.loads((tmp_path / "b" / "analysis.json").read_text())
    assert "config" not in js["meta"]
    # the same copy named sma30.csv is not guessed either
    named = tmp_path / "sma30.csv"
    named.write_bytes(original.read_bytes())
    assert main(["analyze", str(named), "--out", str(tmp_path / "c")]) == 0
    assert "config" not in json.loads((tmp_path / "c" / "analysis.json").read_text())["meta"]


def test_unknown_configuration_and_nan_temperature_are_refused(tmp_path, capsys):
    csv = ramp(tmp_path / "a.csv")
    for bad in (["--config", "brass"], ["--temp-degc", "nan"], ["--temp-degc", "warm"]):
        with pytest.raises(SystemExit) as exc:
            main(["analyze", str(csv), *bad])
        assert exc.value.code == 2
        assert bad[1] in capsys.readouterr().err


def test_strict_report_with_nothing_judged_fails(tmp_path, capsys):
    csv = ramp(tmp_path / "a.csv")  # no metadata: nothing to compare it with
    assert main(["report", str(csv), "--out", str(tmp_path / "r")]) == 0
    assert main(["report", str(csv), "--out", str(tmp_path / "r"), "--strict"]) == 1
    captured = capsys.readouterr()
    assert "0 passed, 0 failed" in captured.out and "nothing was judged" in captured.err
    assert "Nothing was judged" in (tmp_path / "r" / "report.html").read_text()


def test_a_ramp_with_wait_hold_and_stop_is_judged_as_a_ramp_with_its_tolerances(tmp_path, capsys):
    runs = []
    for name, temp in (("a", 30.0), ("b", 70.0)):
        p = ramp(tmp_path / f"{name}.csv", hold_and_stop=True)
        runmeta.write(p, runmeta.RunMeta(config="sma", temp_degc=temp, source="hil"))
        runs.append(str(p))
    out = tmp_path / "r"
    main(["report", *runs, "--out", str(out)])
    rep = json.loads((out / "report.json").read_text())
    assert {r["kind"] for r in rep["runs"]} == {"ramp"}
    assert {r["status"] for r in rep["rows"]} <= {"info", "n/a"}  # not judged vs Table 3
    assert all(
        r["tolerance"] == "not judged: Table 3 is steady state"
        for r in rep["rows"]
        if r["status"] == "info"
    )
    judged = [c for c in rep["checks"] if c["status"] in ("pass", "fail")]
    assert judged and all(c["tolerance"] for c in judged)
    assert rep["passed"] + rep["failed"] == len(judged)
    page = (out / "report.html").read_text()
    assert "judged with" in page and "strictly lower" in page
    # --kind overrides: the same runs as sweeps are judged against Table 3, tolerances shown
    main(["report", *runs, "--out", str(out), "--kind", "sweep"])
    rows = json.loads((out / "report.json").read_text())["rows"]
    assert any(r["tolerance"].startswith("±30 % amplitude") for r in rows)
    assert "±30 % amplitude, ±0.3 Hz" in (out / "report.html").read_text()


def test_analyze_on_a_can_log_says_what_it_is(tmp_path, capsys):
    log = tmp_path / "can.log"
    log.write_text("(1700000000.000100) vcan0 110#A5000000000AD000\n")
    assert main(["analyze", str(log)]) == 2
    err = capsys.readouterr().err
    assert "is a CAN log" in err and "rig check-can" in err and "rig export" in err
