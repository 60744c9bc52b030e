"""The controller's fault word in the analysis and the report: each change, named from the
DBC (CTRL_F_BIT), from rig_sil's CSV columns."""

from pathlib import Path

import numpy as np
from rig_host import analysis, logio, report


def test_fault_events_name_each_new_bit() -> None:
    t = np.arange(6) * 0.001
    speed_plaus, heater_stuck_a = 1 << 15, 1 << 21
    faults = np.array([0, 0, speed_plaus, speed_plaus, speed_plaus | heater_stuck_a, 0])
    ev = analysis.fault_events(t, faults)
    assert [(e.t_s, e.bits) for e in ev] == [
        (0.002, speed_plaus),
        (0.004, speed_plaus | heater_stuck_a),
        (0.005, 0),
    ]
    assert ev[0].new == ["SPEED_PLAUS"]
    assert ev[1].new == ["HEATER_STUCK_A"] and ev[1].names == ["SPEED_PLAUS", "HEATER_STUCK_A"]
    assert ev[2].new == [] and ev[2].names == []


def test_rig_sil_csv_faults_reach_the_report(tmp_path: Path) -> None:
    csv = tmp_path / "run.csv"
    rows = ["t_s,speed_hz,state,faults"]
    for k in range(400):
        f = (1 << 16) | (1 << 17) if k >= 250 else 0
        rows.append(f"{k * 0.01:.2f},{min(k * 0.1, 24.0):.3f},{5 if f else 2},{f}")
    csv.write_text("\n".join(rows) + "\n")
    res = analysis.analyze(logio.load_run(csv), label="sil")
    assert [e.new for e in res.faults] == [["OVERSPEED_EMF", "OVERCURRENT"]]
    assert res.to_json()["faults"][0]["t_s"] == 2.5
    paths = report.write_run_report(res, None, tmp_path / "rep")
    html = Path(paths["html"]).read_text()
    assert "Controller faults" in html and "OVERSPEED_EMF, OVERCURRENT" in html
