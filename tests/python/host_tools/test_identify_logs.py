"""Identification proven on logs of the real pipeline: known parameters of both
configurations are perturbed, the runners produce the "measured" logs with them, and
`rig identify --logs` recovers them from those logs alone:

* stepped sweeps through modes 1-2 by the closed-loop SIL runner (firmware + plant, frames
  as on CAN: build/rig_sil, the speed and the chamber loops the firmware's) -- steel, SMA at
  30 degC and at 70 degC;
* a release test at standstill by the plant runner (build/hil_plant_sim: rig_sil has no
  release), steel, released in the builtin model's first-mode shape (what a lab aims at).

Perturbed (builtin -> true): imbalance 14.8 -> 18.5 (x1e-6 kg m^2), steel pre-tension 3 ->
4.2 N, mass-proportional damping 0.57 -> 0.80 1/s, the SMA backbone slope at 30 degC 487 ->
600 N/m and at 70 degC 1302 -> 1500 N/m; the truth's 50 degC node of every law parameter on
the straight line between its 30 and 70 degC nodes (the twin's temperature model).
One fit of the five on the four logs; tolerances: imbalance 3 %, pre-tension 5 %, damping 5
%, SMA slopes 5 % (the log's peaks are read at 0.04-0.08 Hz steps with a parabola; the
harmonic balance the fit uses and the time-domain logs agree to ~0.5 % in amplitude and 0.01
Hz at these peaks).  Then the temperature law: the twin, never fitted at 50 degC, predicts
the 50 degC sweep's peaks (a rig_sil log of the truth there) within 3 % and 0.05 Hz.  The
same steel run written as the bus's candump log (PLANT_ENC_PROBE frames packed with the DBC,
CRC and alive counter) gives the same peaks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rig_host.cli import main as rig_main
from rig_host.identify.model import DEG, SMA_UNITS, base_params, mode1_shape, rig_params_of
from rig_host.tasks import CommandTask, Engine

ROOT = Path(__file__).resolve().parents[3]
RIG_SIL = ROOT / "build" / "rig_sil"
SIM = ROOT / "build" / "hil_plant_sim"
MODULUS = ROOT / "build" / "hil_plant_sma_modulus"
TRUE = {
    "u_imb_kg_m2": 14.8e-6 * 1.25,
    "steel_Ft0_N": 4.2,
    "cm_1_s": 0.8,
    "sma_kb_lo_N_m": 600.0,
    "sma_kb_hi_N_m": 1500.0,
}
TOL = {"u_imb_kg_m2": 0.03, "steel_Ft0_N": 0.05, "cm_1_s": 0.05, "sma_kb_lo_N_m": 0.05,
       "sma_kb_hi_N_m": 0.05}  # fmt: skip
DWELL_S = 6.0
STEEL_SPEEDS = [*np.arange(6.6, 7.21, 0.04), *np.arange(7.5, 8.06, 0.04)]
SMA_SPEEDS = list(np.arange(5.9, 8.61, 0.08))  # modes 1-2 from 30 to 70 degC
RELEASE_ALPHA_DEG = 1.45


def _sweep_events(speeds: list[float], temp_c: float | None) -> tuple[list[str], float]:
    """Chambers held at the run's temperature (SMA), RUN to the first speed, then one new
    speed target per dwell."""
    ev = [] if temp_c is None else ["--at", f"0.4:chambers:{temp_c:g}:{temp_c:g}"]
    ev += ["--at", f"0.5:run:{speeds[0] - 0.05:.3f}:2"]
    t = 6.0
    for f in speeds:
        ev += ["--at", f"{t:g}:speed:{f:.3f}:2"]
        t += DWELL_S
    return ev, t


def _sil_sweep(config: str, temp_c: float, speeds: list[float], cfg: bytes) -> CommandTask:
    events, duration = _sweep_events(speeds, None if config == "steel" else temp_c)
    argv = (str(RIG_SIL), "--config", config, "--params", "@p.cfg@", "--temp-degc", f"{temp_c:g}",
            "--duration-s", f"{duration:g}", "--rate-hz", "500", "--out", "@log.csv@",
            "--result", "@result.json@", *events)  # fmt: skip
    return CommandTask(argv, {"p.cfg": cfg}, ("log.csv", "result.json"), f"{config} {temp_c:g}")


def _release(cfg: bytes) -> CommandTask:
    base = base_params("steel", SIM)
    shape = mode1_shape(base, rig_params_of(base).steel_lateral_stiffness_n_m())  # type: ignore[attr-defined]
    x_mm = RELEASE_ALPHA_DEG * DEG * shape[2] * 1e3
    argv = (str(SIM), "--config", "steel", "--params", "@p.cfg@", "--temp-degc", "25",
            "--release-alpha-deg", f"{RELEASE_ALPHA_DEG:g}", "--release-housing-mm",
            f"{x_mm:.5f}:0", "--duration-s", "8", "--rate-hz", "1000",
            "--out", "@log.csv@")  # fmt: skip
    return CommandTask(argv, {"p.cfg": cfg}, ("log.csv",), "steel release")


def _on_the_law(base: dict[str, float]) -> dict[str, float]:
    """The true 50 degC node of every SMA law parameter on the straight line between the true
    30 and 70 degC nodes: the truth is a law of the twin's temperature model (docs/TWIN.md)."""
    w = (base["sma_T_mid_degc"] - base["sma_T_lo_degc"]) / (
        base["sma_T_hi_degc"] - base["sma_T_lo_degc"]
    )
    out = {}
    for law, unit in SMA_UNITS.items():
        lo = TRUE.get(f"sma_{law}_lo_{unit}", base[f"sma_{law}_lo_{unit}"])
        hi = TRUE.get(f"sma_{law}_hi_{unit}", base[f"sma_{law}_hi_{unit}"])
        out[f"sma_{law}_mid_{unit}"] = lo + w * (hi - lo)
    return out


def _cfg(config: str) -> bytes:
    extra = _on_the_law(base_params("sma", SIM)) if config == "sma" else {}
    fields = {k: v for k, v in {**TRUE, **extra}.items()
              if not (config == "steel" and k.startswith("sma_"))
              and not (config == "sma" and k.startswith("steel_"))}  # fmt: skip
    return (
        "base = " + config + "\n" + "".join(f"{k} = {v!r}\n" for k, v in fields.items())
    ).encode()


RUNS = (  # name, manifest entry
    ("steel_sweep.csv", 'kind = "sweep"\nconfig = "steel"\ntemp_degc = 25\nmodes = [1, 2]\n'),
    ("steel_release.csv", 'kind = "release"\nconfig = "steel"\ntemp_degc = 25\n'),
    ("sma30_sweep.csv", 'kind = "sweep"\nconfig = "sma"\ntemp_degc = 30\nmodes = [1, 2]\n'),
    ("sma70_sweep.csv", 'kind = "sweep"\nconfig = "sma"\ntemp_degc = 70\nmodes = [1, 2]\n'),
)


def test_rig_identify_recovers_perturbed_parameters_from_runner_logs(tmp_path: Path) -> None:
    for b in (RIG_SIL, SIM, MODULUS):
        if not b.exists():
            pytest.fail(f"{b} not built")
    tasks = [
        _sil_sweep("steel", 25.0, STEEL_SPEEDS, _cfg("steel")),
        _release(_cfg("steel")),
        _sil_sweep("sma", 30.0, SMA_SPEEDS, _cfg("sma")),
        _sil_sweep("sma", 70.0, SMA_SPEEDS, _cfg("sma")),
        _sil_sweep("sma", 50.0, SMA_SPEEDS, _cfg("sma")),  # the prediction check, not fitted
    ]
    with Engine(workers=2, progress=False) as eng:
        results = eng.run_commands(tasks, label="measured logs")
    for task, res in zip(tasks, results, strict=True):
        assert res.returncode == 0, (task.label, res.stderr)
        if "result.json" in res.outputs:
            verdict = json.loads(res.outputs["result.json"])
            assert verdict["faults"] == 0 and verdict["rx_errors"] == 0, (task.label, verdict)
    names = [n for n, _ in RUNS] + ["sma50_sweep.csv"]
    for name, res in zip(names, results, strict=True):
        (tmp_path / name).write_bytes(res.outputs["log.csv"])
    manifest = tmp_path / "runs.toml"
    manifest.write_text("".join(f'[[run]]\nlog = "{n}"\n{body}\n' for n, body in RUNS))
    out = tmp_path / "fit"
    rc = rig_main(["identify", "--logs", str(manifest), "--fit", ",".join(TRUE),
                   "--out", str(out), "--workers", "2", "--max-evaluations", "12",
                   "--no-report"])  # fmt: skip
    assert rc == 0
    extracted = (out / "from_logs" / "peaks.csv").read_text()
    for case in ("steel,25,", "sma,30,", "sma,70,"):
        assert extracted.count(case) == 2, case  # modes 1 and 2 read from each sweep
    assert (out / "from_logs" / "release.csv").read_text().count("steel,25,") == 6
    doc = json.loads((out / "fit.json").read_text())
    got = {p["name"]: p for p in doc["parameters"]}
    for name, value in TRUE.items():
        p = got[name]
        print(f"{name}: true {value:.5g}, identified {p['value']:.5g} +- {p['sigma']}")
        assert p["value"] == pytest.approx(value, rel=TOL[name]), name
        assert p["sigma"] is not None and np.isfinite(p["sigma"]), name
    # the temperature law predicts 50 degC, where it was not fitted
    _predicts_50_degc(tmp_path, out / "sma_rig.cfg")
    # the steel sweep as the candump log of the bus (PLANT_ENC_PROBE frames, DBC-encoded with
    # CRC and alive counter): the same peaks come out of it
    _write_candump(tmp_path / "steel_sweep.csv", tmp_path / "can.log")
    can = tmp_path / "can.toml"
    can.write_text(f'[[run]]\nlog = "can.log"\n{RUNS[0][1]}')
    from rig_host.identify.logs import targets_from_manifest
    from rig_host.identify.targets import read_peaks

    from_csv = [t for t in read_peaks(out / "from_logs" / "peaks.csv") if t.config == "steel"]
    from_can = targets_from_manifest(can)
    assert [t.mode for t in from_can] == [t.mode for t in from_csv] == [1, 2]
    for a, b in zip(from_can, from_csv, strict=True):
        assert a.amp_deg == pytest.approx(b.amp_deg, rel=0.01)
        assert a.f_hz == pytest.approx(b.f_hz, abs=0.02)


def _predicts_50_degc(tmp_path: Path, twin_cfg: Path) -> None:
    from rig_host.identify.logs import targets_from_manifest
    from rig_host.identify.model import parse_config
    from rig_host.identify.predict import CaseRequest, Tools, predict_case

    m = tmp_path / "sma50.toml"
    m.write_text('[[run]]\nlog = "sma50_sweep.csv"\nkind = "sweep"\nconfig = "sma"\n'
                 "temp_degc = 50\nmodes = [1, 2]\n")  # fmt: skip
    measured = targets_from_manifest(m)
    text = twin_cfg.read_text()
    fields = parse_config(text, str(twin_cfg))
    assert fields["sma_kb_mid_N_m"] == pytest.approx(
        0.5 * (fields["sma_kb_lo_N_m"] + fields["sma_kb_hi_N_m"])
    )
    req = CaseRequest("sma", 50.0, {**base_params("sma", SIM), **fields}, text,
                      Tools(str(SIM), str(MODULUS)), peaks=True)  # fmt: skip
    pred = predict_case(req)
    assert [t.mode for t in measured] == [1, 2]
    for t in measured:
        a, f = pred.peak(t.mode, t.sweep)
        print(f"50 degC mode {t.mode}: log {t.amp_deg:.4f} deg @ {t.f_hz:.3f} Hz, "
              f"twin {a:.4f} deg @ {f:.3f} Hz")  # fmt: skip
        assert a == pytest.approx(t.amp_deg, rel=0.03)
        assert f == pytest.approx(t.f_hz, abs=0.05)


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
        sig = {"EncoderCount": round(rev * 2000) % 4096, "Tick": round(tk * 1e3) % 65536,
               "ProbeX": float(np.clip(px * 1e6, -1024, 1023.5)),
               "ProbeY": float(np.clip(py * 1e6, -1024, 1023.5))}  # fmt: skip
        can_id, data = protocol.encode(db, "PLANT_ENC_PROBE", sig, k % 16)
        lines.append(f"({1000.0 + tk:.6f}) vcan0 {can_id:03X}#{data.hex().upper()}")
    log.write_text("\n".join(lines) + "\n")
