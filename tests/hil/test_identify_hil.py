"""Identification proven on a log captured on the bus (issue: a calibrated twin; docs/TWIN.md,
"Identification proven on logs"): the plant node runs with a known imbalance that differs
from the paper's model, the controller ramps the rotor up over real SocketCAN, and
`rig identify --logs` on the candump log alone (PLANT_ENC_PROBE frames decoded with the DBC,
timed by their Tick) finds that imbalance again, starting from the model's value."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hil_drivers import start_running
from rig_host.cli import main as rig_main
from rig_host.hil.session import Host, Rig

RAMP_HZ_S = 0.8  # 0 -> 16 Hz in 20 s: through modes 1-4 (SMA 30 degC: 6.1-13.3 Hz)
TOP_HZ = 16.0
U_IMB_MODEL_KG_M2 = 14.8e-6  # the builtin sma set (the paper's Table 1)
U_IMB_TRUE_KG_M2 = 18.5e-6  # the plant node's: +25 %
# The twin's ramp is the open-loop plant at exactly 30 degC along the commanded ramp; the run
# is closed loop (speed within 0.05 Hz of the ramp), with probe noise and the chambers held
# within +-0.3 degC: the candump and the truth peaks agree within 2 % (test_rig_lockstep).
RECOVERY_REL = 0.02
TARGET_KEYS = ("target", "measured_amp_deg", "measured_f_hz", "twin_amp_deg", "twin_f_hz")


def test_identify_recovers_the_imbalance_from_a_hil_candump_log(run_dir: Path) -> None:
    params = run_dir / "plant_truth.cfg"
    params.write_text(f"base = sma\nu_imb_kg_m2 = {U_IMB_TRUE_KG_M2!r}\n")
    host = Host()
    with Rig(
        run_dir,
        config="sma",
        mode="lockstep",
        temp_degc=30.0,
        duration_s=TOP_HZ / RAMP_HZ_S + 2.0,
        with_bridge=False,
        plant_args=("--params", str(params)),
    ) as rig:
        start_running(host, 30.0, TOP_HZ, RAMP_HZ_S)
        assert rig.wait("plant", 600) == 0
    host.close()
    assert not rig.failed_nodes(), rig.failed_nodes()

    manifest = run_dir / "identify_runs.toml"
    manifest.write_text(
        f'[[run]]\nlog = "{rig.can_log.name}"\nformat = "candump"\nkind = "ramp"\n'
        f'config = "sma"\ntemp_degc = 30\nramp_hz = "0:{TOP_HZ:g}:{TOP_HZ / RAMP_HZ_S:g}"\n'
        "modes = [1, 3, 4]\n"
    )
    out = run_dir / "identify"
    rc = rig_main(
        ["identify", "--logs", str(manifest), "--fit", "u_imb_kg_m2", "--out", str(out),
         "--workers", "1", "--max-evaluations", "8", "--no-report", "--no-progress"]
    )  # fmt: skip
    assert rc == 0
    doc = json.loads((out / "fit.json").read_text())
    (fitted,) = doc["parameters"]
    figures = {
        "u_imb_true_kg_m2": U_IMB_TRUE_KG_M2,
        "u_imb_start_kg_m2": U_IMB_MODEL_KG_M2,
        "u_imb_fitted_kg_m2": fitted["value"],
        "u_imb_sigma_kg_m2": fitted["sigma"],
        "error_pct": (fitted["value"] / U_IMB_TRUE_KG_M2 - 1.0) * 100.0,
        "targets": [{k: t[k] for k in TARGET_KEYS} for t in doc["targets"]],
        "evaluations": doc["summary"]["evaluations"],
    }
    (run_dir / "figures.json").write_text(json.dumps(figures, indent=1))
    print(json.dumps(figures, indent=1))
    assert len(doc["targets"]) == 3, "modes 1, 3 and 4 from the candump log"
    assert fitted["value"] == pytest.approx(U_IMB_TRUE_KG_M2, rel=RECOVERY_REL), figures
    assert fitted["value"] > U_IMB_MODEL_KG_M2 * 1.15, "the fit must leave the model's value"
