"""Identification proven on logs of the real pipeline: known parameters are perturbed, the
closed-loop SIL runner (firmware + plant, frames as on CAN: build/rig_sil) runs a stepped
sweep with them, and `rig identify --logs` recovers them from that log alone.

Tolerances: imbalance 3 %, steel pre-tension 5 % (the log's peaks are read at 0.04 Hz
steps with a parabola; the harmonic balance the fit uses and the time-domain log agree to
~1 % in amplitude and 0.01 Hz at these lightly damped steel peaks)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rig_host.cli import main as rig_main
from rig_host.tasks import CommandTask, run_command

ROOT = Path(__file__).resolve().parents[3]
RIG_SIL = ROOT / "build" / "rig_sil"
TRUE = {"u_imb_kg_m2": 14.8e-6 * 1.25, "steel_Ft0_N": 4.2}
TOL = {"u_imb_kg_m2": 0.03, "steel_Ft0_N": 0.05}
DWELL_S = 6.0


def _stepped_sweep_args() -> tuple[list[str], float]:
    """RUN to the first speed, then one new speed target per dwell through modes 1-2."""
    speeds = [*np.arange(6.6, 7.21, 0.04), *np.arange(7.5, 8.06, 0.04)]
    ev = ["--at", "0.5:run:6.55:2"]
    t = 6.0
    for f in speeds:
        ev += ["--at", f"{t:g}:speed:{f:.3f}:2"]
        t += DWELL_S
    return ev, t


def test_rig_identify_recovers_perturbed_parameters_from_a_rig_sil_log(tmp_path: Path) -> None:
    if not RIG_SIL.exists():
        pytest.fail(f"{RIG_SIL} not built")
    cfg = tmp_path / "perturbed.cfg"
    cfg.write_text("base = steel\n" + "".join(f"{k} = {v!r}\n" for k, v in TRUE.items()))
    events, duration = _stepped_sweep_args()
    argv = (str(RIG_SIL), "--config", "steel", "--params", "@p.cfg@", "--temp-c", "25",
            "--duration-s", f"{duration:g}", "--rate-hz", "500", "--out", "@log.csv@",
            "--result", "@result.json@", *events)  # fmt: skip
    res = run_command(CommandTask(argv, {"p.cfg": cfg.read_bytes()}, ("log.csv", "result.json")))
    assert res.returncode == 0, res.stderr
    verdict = json.loads(res.outputs["result.json"])
    assert verdict["faults"] == 0 and verdict["rx_errors"] == 0, verdict
    (tmp_path / "sweep.csv").write_bytes(res.outputs["log.csv"])
    manifest = tmp_path / "runs.toml"
    manifest.write_text(
        '[[run]]\nlog = "sweep.csv"\nkind = "sweep"\nconfig = "steel"\ntemp_degc = 25\n'
        "modes = [1, 2]\n"
    )
    out = tmp_path / "fit"
    rc = rig_main(["identify", "--logs", str(manifest), "--fit", ",".join(TRUE),
                   "--out", str(out), "--workers", "2", "--max-evaluations", "10",
                   "--no-report"])  # fmt: skip
    assert rc == 0
    extracted = (out / "from_logs" / "peaks.csv").read_text()
    assert extracted.count("steel,25,") == 2  # modes 1 and 2 read from the log
    doc = json.loads((out / "fit.json").read_text())
    got = {p["name"]: p["value"] for p in doc["parameters"]}
    for name, value in TRUE.items():
        print(f"{name}: true {value:.5g}, identified {got[name]:.5g}")
        assert got[name] == pytest.approx(value, rel=TOL[name]), name
