"""Identification proven on logs of the real pipeline: known parameters are perturbed, the
closed-loop SIL runner (firmware + plant, frames as on CAN: build/rig_sil) runs a stepped
sweep with them, and `rig identify --logs` recovers them from that log alone; the same
run written as the bus's candump log (PLANT_ENC_PROBE frames packed with the DBC, CRC and
alive counter) gives the same peaks.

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
    # the same run as the candump log of the bus (PLANT_ENC_PROBE frames, DBC-encoded with
    # CRC and alive counter): the same peaks come out of it
    _write_candump(tmp_path / "sweep.csv", tmp_path / "can.log")
    manifest.write_text(manifest.read_text().replace('"sweep.csv"', '"can.log"'))
    from rig_host.identify.logs import targets_from_manifest
    from rig_host.identify.targets import read_peaks

    from_csv = read_peaks(out / "from_logs" / "peaks.csv")
    from_can = targets_from_manifest(manifest)
    assert [t.mode for t in from_can] == [t.mode for t in from_csv] == [1, 2]
    for a, b in zip(from_can, from_csv, strict=True):
        assert a.amp_deg == pytest.approx(b.amp_deg, rel=0.01)
        assert a.f_hz == pytest.approx(b.f_hz, abs=0.02)


def _write_candump(csv_path: Path, log: Path) -> None:
    """PLANT_ENC_PROBE frames as the plant node sends them (encoder 12 bits, probes [um]),
    one per CSV row, in candump -l format."""
    from rig_host import protocol

    db = protocol.load_dbc()
    header = csv_path.read_text().split("\n", 1)[0].split(",")
    cols = [header.index(c) for c in ("t_s", "speed_hz", "probe_x_m", "probe_y_m")]
    d = np.loadtxt(csv_path, delimiter=",", skiprows=1, usecols=cols)
    t, f = d[:, 0], d[:, 1]
    turns = np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))))
    lines = []
    for k, (tk, rev, px, py) in enumerate(zip(t, turns, d[:, 2], d[:, 3], strict=True)):
        sig = {"EncoderCount": round(rev * 2000) % 4096, "Tick": k % 65536,
               "ProbeX": float(np.clip(px * 1e6, -1024, 1023.5)),
               "ProbeY": float(np.clip(py * 1e6, -1024, 1023.5))}  # fmt: skip
        can_id, data = protocol.encode(db, "PLANT_ENC_PROBE", sig, k % 16)
        lines.append(f"({1000.0 + tk:.6f}) vcan0 {can_id:03X}#{data.hex().upper()}")
    log.write_text("\n".join(lines) + "\n")
