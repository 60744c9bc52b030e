"""Closed-loop acceptance of the controller firmware against the plant library (rig_sil:
software in the loop, lockstep at 1 kHz, frames packed and validated as on CAN).

Figures (issue 4): speed error <= 0.02 Hz RMS at 10 Hz; ramp lag <= 0.05 Hz after the first
second; chambers within +/-0.3 degC over 120 s after settling with sensor noise and a
+/-0.5 degC ambient drift; a 30->70 degC step overshoots <= 1.0 degC and is in the band within
90 s; a 70->30 degC step never goes below 29.7 degC."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from rig_host.dbc_enums import CtrlFBit

ROOT = Path(__file__).resolve().parents[3]
RIG_SIL = ROOT / "build" / "rig_sil"


def run_sil(tmp_path: Path, name: str, *args: str) -> np.ndarray:
    if not RIG_SIL.exists():
        pytest.fail(f"{RIG_SIL} not built (make build/rig_sil)")
    out = tmp_path / f"{name}.csv"
    proc = subprocess.run(
        [str(RIG_SIL), "--out", str(out), *args], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stderr
    return np.genfromtxt(out, delimiter=",", names=True)


def window(d: np.ndarray, t0: float, t1: float) -> np.ndarray:
    return (d["t_s"] >= t0) & (d["t_s"] < t1)


def test_speed_ramp_and_steady_state(tmp_path: Path) -> None:
    # 0 -> 10 Hz at 0.8 Hz/s (the 0->20 Hz in 25 s acceleration), then hold 10 Hz
    d = run_sil(
        tmp_path,
        "speed",
        "--config", "sma", "--duration-s", "28", "--rate-hz", "1000",
        "--at", "0.5:run:10:0.8", "--at", "0.5:chambers:30:30",
    )  # fmt: skip
    assert np.all(d["faults"] == 0)
    ramp_end = 0.5 + 10.0 / 0.8
    lag = d["speed_ref_hz"] - d["speed_hz"]
    ramp = window(d, 1.5, ramp_end)
    steady = window(d, ramp_end + 5.0, 28.0)
    lag_max = float(np.max(np.abs(lag[ramp])))
    rms = float(np.sqrt(np.mean((d["speed_hz"][steady] - 10.0) ** 2)))
    print(f"ramp lag max {lag_max:.4f} Hz, steady-state error {rms:.4f} Hz RMS")
    assert lag_max <= 0.05
    assert rms <= 0.02
    # the reference really ramps at the commanded rate
    slope = np.polyfit(d["t_s"][ramp], d["speed_ref_hz"][ramp], 1)[0]
    assert slope == pytest.approx(0.8, rel=1e-3)


def test_speed_ramp_to_20_hz(tmp_path: Path) -> None:
    d = run_sil(
        tmp_path,
        "ramp20",
        "--config", "sma", "--duration-s", "26.5", "--rate-hz", "1000",
        "--at", "0.5:run:20:0.8",
    )  # fmt: skip
    assert np.all(d["faults"] == 0)
    m = window(d, 1.5, 25.5)
    lag_max = float(np.max(np.abs(d["speed_ref_hz"][m] - d["speed_hz"][m])))
    print(f"0->20 Hz ramp lag max {lag_max:.4f} Hz")
    assert lag_max <= 0.05
    assert d["speed_hz"][-1] == pytest.approx(20.0, abs=0.05)


def test_chamber_regulation_and_steps(tmp_path: Path) -> None:
    # A: 30 degC, hold, step to 70 at 150 s, back to 30 at 300 s; B the mirror image.
    # Ambient drifts +/-0.5 degC (period 100 s); thermocouple noise is the plant's.
    d = run_sil(
        tmp_path,
        "chambers",
        "--config", "sma", "--duration-s", "390", "--rate-hz", "100",
        "--ambient-drift", "0.5:100",
        "--at", "0.5:chambers:30:30", "--at", "150:chambers:70:30", "--at", "300:chambers:30:70",
    )  # fmt: skip
    assert np.all(d["faults"] == 0)
    amb = d["ambient_degc"]
    assert amb.max() - amb.min() == pytest.approx(1.0, abs=0.02)
    a, b = d["air_a_degc"], d["air_b_degc"]
    hold = window(d, 30.0, 150.0)
    err_hold = max(float(np.max(np.abs(a[hold] - 30))), float(np.max(np.abs(b[hold] - 30))))
    b_hold = window(d, 30.0, 300.0)
    err_b = float(np.max(np.abs(b[b_hold] - 30)))

    up = window(d, 150.0, 300.0)
    overshoot = float(np.max(a[up]) - 70.0)
    out = np.nonzero(np.abs(a[up] - 70.0) > 0.3)[0]
    in_band_after = float(d["t_s"][up][out[-1]] - 150.0) if len(out) else 0.0
    up_b = window(d, 300.0, 390.0)
    overshoot_b = float(np.max(b[up_b]) - 70.0)
    out_b = np.nonzero(np.abs(b[up_b] - 70.0) > 0.3)[0]
    in_band_b = float(d["t_s"][up_b][out_b[-1]] - 300.0) if len(out_b) else 0.0
    down = window(d, 300.0, 390.0)
    minimum = float(np.min(a[down]))
    print(
        f"hold |err| max {err_hold:.3f} degC (B 270 s: {err_b:.3f}); 30->70: overshoot "
        f"{overshoot:.3f}/{overshoot_b:.3f} degC, in band after {in_band_after:.1f}/"
        f"{in_band_b:.1f} s; 70->30: min {minimum:.3f} degC"
    )
    assert err_hold <= 0.3
    assert err_b <= 0.3
    assert overshoot <= 1.0 and overshoot_b <= 1.0
    assert in_band_after <= 90.0 and in_band_b <= 90.0
    assert minimum >= 29.7
    # after the 70->30 step the chamber settles back into the band
    late = window(d, 360.0, 390.0)
    assert float(np.max(np.abs(a[late] - 30.0))) <= 0.3


def test_estop_zeroes_outputs_and_clear_needs_cause_gone(tmp_path: Path) -> None:
    d = run_sil(
        tmp_path,
        "estop",
        "--config", "sma", "--duration-s", "6", "--rate-hz", "1000",
        "--at", "0.5:run:5:2", "--at", "0.5:chambers:40:40",
        "--at", "3:estop", "--at", "3.05:clear", "--at", "4:clear",
    )  # fmt: skip
    t = d["t_s"]
    i_fault = int(np.argmax(d["state"] == 5))
    assert t[i_fault] == pytest.approx(3.0, abs=0.002)
    assert int(d["faults"][i_fault]) & 1
    after = t >= t[i_fault]
    assert np.all(d["motor_voltage_V"][after][: int(np.sum(t < 4) - i_fault)] == 0.0)
    assert np.all(d["duty_a"][after][: int(np.sum(t < 4) - i_fault)] == 0.0)
    # the clear at 3.05 s is refused (e-stop still asserted), the one at 4 s is taken
    assert np.all(d["state"][window(d, 3.0, 4.0)] == 5)
    assert np.all(d["state"][window(d, 4.01, 6.0)] == 1)
    assert np.all(d["faults"][window(d, 4.01, 6.0)] == 0)


def test_sil_is_deterministic(tmp_path: Path) -> None:
    args = ("--config", "sma", "--duration-s", "2", "--at", "0.2:run:5:2", "--seed", "7")
    a = run_sil(tmp_path, "det_a", *args)
    b = run_sil(tmp_path, "det_b", *args)
    assert a.tobytes() == b.tobytes()


def test_bad_arguments_are_refused(tmp_path: Path) -> None:
    for bad in (
        ["--at", "1:warp:9"],
        ["--rate-hz", "7"],
        ["--bogus", "1"],
        ["--config", "x"],
        ["--chamber-rate-up-k-s", "0"],
        ["--at", "1:schedule-on:3"],
    ):
        proc = subprocess.run(
            [str(RIG_SIL), "--out", str(tmp_path / "x.csv"), *bad],
            capture_output=True,
            text=True,
            check=False,
        )
        assert proc.returncode == 2, bad
        assert "rig_sil:" in proc.stderr


def test_contact_fault_stops_the_rig_or_warns_when_masked(tmp_path: Path) -> None:
    # steel springs sweeping slowly through modes 3-4 touch the bearing (MODEL: 7.0 mm peak
    # relative displacement vs 6.5 mm clearance); the plant reports contact
    args = ("--config", "steel", "--duration-s", "36", "--rate-hz", "1000")
    d = run_sil(tmp_path, "contact", *args, "--at", "0.5:run:15:0.5")
    faulted = d["state"] == 5
    assert faulted.any()
    i = int(np.argmax(faulted))
    assert int(d["faults"][i]) == 1 << 9  # CONTACT only
    assert 12.0 < d["speed_hz"][i] < 14.5
    assert np.all(d["motor_voltage_V"][i:] == 0.0)
    assert d["speed_hz"][-1] < d["speed_hz"][i]  # coasting down
    # the same run with CONTACT masked: a sticky warning, the ramp goes on to 15 Hz
    all_but_contact = f"{sum(int(f) for f in CtrlFBit) & ~int(CtrlFBit.CONTACT):x}"
    w = run_sil(
        tmp_path, "contact_masked", *args, "--fault-mask", all_but_contact, "--at", "0.5:run:15:0.5"
    )
    assert np.all(w["state"] != 5)
    assert int(w["warnings"][-1]) == 1 << 9
    assert w["speed_hz"][-1] == pytest.approx(15.0, abs=0.05)


def test_csv_starts_with_the_plant_runner_columns(tmp_path: Path) -> None:
    plant_sim = ROOT / "build" / "hil_plant_sim"
    if not plant_sim.exists():
        pytest.fail(f"{plant_sim} not built")
    out = tmp_path / "plant.csv"
    subprocess.run(
        [str(plant_sim), "--speed-hz", "1", "--duration-s", "0.01", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    plant_cols = out.read_text().splitlines()[0].split(",")
    sil = run_sil(tmp_path, "cols", "--duration-s", "0.01")
    sil_cols = list(sil.dtype.names or ())
    assert sil_cols[: len(plant_cols)] == plant_cols
    assert {"state", "faults", "speed_est_hz", "duty_a", "vib_beta_amp_rad"} <= set(sil_cols)
