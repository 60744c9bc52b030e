"""The paper campaign (make paper, paper/scripts/campaign.py) on a tiny case: every figure's
runs, analysis and report, with durations of seconds, so the pipeline cannot rot; and the
pieces its verdicts rest on (mode-4 filter of the release fit, up/down split, schedule
timing, kinetic energy), each shown able to fail."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "paper" / "scripts"))

import campaign  # noqa: E402
import figures as cc  # noqa: E402
from figures import table3  # noqa: E402
from rig_host import analysis  # noqa: E402
from rig_host.rig_params import RigParams  # noqa: E402

SIM = ROOT / "build" / "hil_plant_sim"
SIL = ROOT / "build" / "rig_sil"
STATUSES = {"pass", "fail", "info", "pending"}
SECTIONS = {"fig6", "fig7", "fig8", "table3", "twin", "fig12", "fig14", "schedule", "hil"}


def _schedule_dir(tmp_path: Path) -> Path:
    """A planner output as make paper-schedule writes it, for the 6 s quick ramp."""
    d = tmp_path / "schedule" / "ramp6"
    d.mkdir(parents=True)
    (d / "schedule.csv").write_text("speed_hz,setpoint_degc\n0.000,30.00\n9.000,70.00\n")
    (d / "steady_schedule.csv").write_text("speed_hz,setpoint_degc\n0.000,70.00\n6.5,30.00\n")
    doc = {
        "max_envelope_deg": {"scheduled": 0.5, "constant_30C": 0.9, "constant_70C": 0.7},
        "constant_speed_checks": {"steady_table": [{"speed_hz": 6.1}]},
    }
    (d / "schedule.json").write_text(json.dumps(doc))
    return d.parent


def test_quick_campaign_writes_the_report(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    for b in (SIM, SIL):
        if not b.exists():
            pytest.fail(f"{b} not built (make {b.relative_to(ROOT)})")
    out = tmp_path / "paper"
    twin = tmp_path / "twin"  # a stand-in twin: the builtin sets with more imbalance
    twin.mkdir()
    for config in ("steel", "sma"):
        (twin / f"{config}_rig.cfg").write_text(f"base = {config}\nu_imb_kg_m2 = 2e-5\n")
    rc = campaign.main(
        ["--quick", "--sim", str(SIM), "--sil", str(SIL), "--out", str(out),
         "--schedule-dir", str(_schedule_dir(tmp_path)), "--workers", "2",
         "--twin-dir", str(twin)]
    )  # fmt: skip
    assert rc == 0
    text = capsys.readouterr().out
    page = (out / "report.html").read_text()
    doc = json.loads((out / "campaign.json").read_text())
    assert {s["key"] for s in doc["sections"]} == SECTIONS
    for s in doc["sections"]:
        assert f"id='{s['key']}'" in page
        assert s["checks"], f"section {s['key']} has no checks"
        for c in s["checks"]:
            assert c["status"] in STATUSES, c
            if c["status"] != "info":  # every judged row is in the summary, on stdout too
                assert c["item"][:40] in page
    assert "<h2>Summary</h2>" in page and page.count("data:image/png;base64") >= 8
    last = text.strip().splitlines()[-1]
    counts = {k: int(n) for n, k in (p.split() for p in last.split(", "))}
    assert sum(counts.values()) == sum(1 for s in doc["sections"] for c in s["checks"]) - sum(
        1 for s in doc["sections"] for c in s["checks"] if c["status"] == "info"
    ) + counts.get("info", 0)
    sec = {s["key"]: s for s in doc["sections"]}
    # the release fits found the steel first mode through the mode-4 filter
    steel = sec["fig6"]["data"]["fits"]["steel"]
    assert steel and all(abs(p["freq_hz"] - 6.79) < 0.1 for p in steel)
    # the planned table ran as set-point events at the speeds of its entries (6 s ramp:
    # 9 Hz at t = 1 + 9/(20/6) = 3.7 s); the firmware table is pending in this build or used
    cmd = doc["runs"]["sched6_planned"]["command"]
    assert "3.7000:chambers:70:70" in cmd or "--schedule" in cmd
    assert sec["schedule"]["data"]["constant_speeds"][0]["choice_degc"] == 70.0
    # every run wrote its CSV; the HIL part is reported, not silently dropped
    assert all((out / "runs" / f"{n}.csv").exists() for n in doc["runs"])
    assert any(c["status"] == "pending" for c in sec["hil"]["checks"])
    # the twin section ran the twin's sweeps and releases beside the paper model's
    assert "twin_sma30_up" in doc["runs"] and "paper_release_steel25" in doc["runs"]
    assert len(sec["twin"]["data"]["rows"]) == 18  # 11 peaks + 7 release values


def test_campaign_refuses_missing_inputs(tmp_path: Path) -> None:
    assert campaign.main(["--sim", str(tmp_path / "nope"), "--out", str(tmp_path)]) == 2
    assert campaign.main(["--hb-dir", str(tmp_path / "nope"), "--out", str(tmp_path)]) == 2


def _decay(t: np.ndarray, f: float, zeta: float, a: float) -> np.ndarray:
    w = 2 * math.pi * f
    return a * np.exp(-zeta * w * t) * np.cos(w * math.sqrt(1 - zeta**2) * t)


def test_mode4_filter_keeps_the_first_mode_damping() -> None:
    t = np.arange(0, 12, 1e-3)
    x = _decay(t, 6.5, 0.02, 0.01) + _decay(t, 13.2, 0.01, 0.006)
    raw = analysis.release_fit(t, x)
    f = cc.Fig6Release
    y = cc.lowpass_zero_phase(t, x, f.F_PASS, f.F_STOP)
    sel = (t >= f.SKIP_S) & (t <= t[-1] - f.SKIP_S)
    pts = analysis.release_fit(t[sel], y[sel])
    z = np.array([p.zeta for p in pts])
    assert len(pts) > 20
    assert np.all(np.abs(z - 0.02) < 0.001)
    assert np.all(np.abs(np.array([p.freq_hz for p in pts]) - 6.5) < 0.01)
    # without the filter the two modes beat and the fits are wrong: the filter matters
    assert max(abs(p.zeta - 0.02) for p in raw) > 0.005


def _sweep(speeds: np.ndarray, amp: np.ndarray) -> np.ndarray:
    rec = np.zeros(len(speeds), dtype=[("speed_hz", float), ("alpha_amp_deg", float),
                                       ("beta_amp_deg", float)])  # fmt: skip
    rec["speed_hz"], rec["alpha_amp_deg"], rec["beta_amp_deg"] = speeds, amp, 0.1 * amp
    return rec


def test_up_down_split_sees_a_jump_and_not_its_absence() -> None:
    f = np.round(np.arange(11.0, 14.0, 0.02), 4)
    peak = 1.0 / (1.0 + ((f - 12.8) / 0.2) ** 2)
    up = _sweep(f, peak)
    same = _sweep(f[::-1], peak[::-1])
    jumped = peak.copy()
    jumped[(f > 12.6) & (f < 12.9)] *= 0.5  # down-sweep on the lower branch there
    down = _sweep(f[::-1], jumped[::-1])
    h0, _ = cc.Table3Sweeps.hysteresis(up, same)
    h1, at = cc.Table3Sweeps.hysteresis(up, down)
    assert h0 < 1e-12 < table3.JUMP_WITHOUT
    assert h1 > table3.JUMP_WITH and 12.6 < at < 12.9


def test_schedule_events_hit_the_table_speeds_on_a_ramp() -> None:
    table = cc.read_table_rows([0.0, 4.0, 12.3], [30.0, 70.0, 50.0])
    ev = cc.schedule_events(table, 1.0, 0.8)
    assert ev == ["--at", "0.5000:chambers:30:30", "--at", "6.0000:chambers:70:70",
                  "--at", "16.3750:chambers:50:50"]  # fmt: skip
    with pytest.raises(ValueError):
        cc.read_table_rows([0.0, 5.0, 4.0], [30.0, 70.0, 50.0])  # speeds must increase


def test_kinetic_energy_of_rotor_and_housings() -> None:
    p = RigParams()
    d = {k: np.array([0.0, 2.0]) for k in ("alpha_dot_rad_s", "beta_dot_rad_s")}
    d |= {"x_dot_m_s": np.array([0.0, 0.1]), "y_dot_m_s": np.array([0.0, 0.2])}
    rot, hou = cc.kinetic_energy(d, p)
    assert rot[1] == pytest.approx(0.5 * p.It_kg_m2 * 8.0)
    assert hou[1] == pytest.approx(0.5 * (p.m1_kg + p.m2_kg) * 0.01 + 0.5 * p.m2_kg * 0.04)
    assert rot[0] == hou[0] == 0.0
