"""Issue 7, beyond the paper: the planner's speed -> chamber set-point tables against constant
set-points, in closed loop (rig_sil: the firmware against the plant, frames as on CAN).

The planner (rig_host.schedule_planner) runs here as `make paper-schedule` runs it, on the
plant's SMA law, with levels 30/50/70 degC and a smaller search (0.2 Hz model grid, 24 rig_sil
runs of refinement per ramp instead of 60).  Then this test measures on its own, with
rig_sil and its own envelope code:

* 25 s and 50 s ramp-ups 0 -> 20 Hz (RUN at 1 s, everything in equilibrium at the first
  set-point before): the scheduled run's largest per-revolution envelope max(|alpha|,
  |beta|) is at least MARGIN_PCT below the best of the constant 30/50/70 degC runs;
* constant speeds at the critical speeds of modes 1-4 at 30/50/70 degC (paper Table 3): the
  firmware following the planner's tables (steady table once on speed) is within REGRET_PCT
  of the best constant level, after spin-up at 1 Hz/s and 60 s at speed (constant levels:
  20 s, starting in equilibrium), mean envelope of the last 4 s;
* the planner's thermal model follows the firmware's chambers, springs and magnets.

Measured (`pytest -s`; plant of 1266b3b): 25 s 0.466 vs 0.500 deg at 70 degC (6.7 %), 50 s
0.553 vs 0.605 deg (8.6 %); constant speeds worst +1.6 % (12.9 Hz); firmware/README.md."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from rig_host.analysis import revolution_envelope
from rig_host.harmonic_balance import find_modulus_table
from rig_host.schedule_planner import (
    Plan,
    Ramp,
    ResponseSet,
    Schedule,
    SilRunner,
    ThermalModel,
    plan_schedule,
)
from rig_host.tasks import Engine

ROOT = Path(__file__).resolve().parents[3]
RIG_SIL = ROOT / "build" / "rig_sil"
LEVELS = (30.0, 50.0, 70.0)
MARGIN_PCT = 5.0  # the scheduled ramp's max envelope below the best constant one [%]
REGRET_PCT = 5.0  # constant speed: the planner's choice above the best of 30/50/70 [%]
CRITICAL_HZ = (6.1, 6.6, 7.0, 7.1, 7.5, 8.1, 12.8, 12.9, 13.3, 13.4)  # Table 3, 30/50/70 degC
T_RUN = 1.0  # RUN command [s]
RATE_HZ = 500  # CSV rows per second
DEG = 180.0 / math.pi


def rig_sil(tmp: Path, name: str, *args: str) -> tuple[dict[str, np.ndarray], str]:
    out = tmp / f"{name}.csv"
    proc = subprocess.run(
        [str(RIG_SIL), "--config", "sma", "--rate-hz", str(RATE_HZ), "--out", str(out), *args],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    header = out.read_text().split("\n", 1)[0].split(",")
    cols = ("t_s", "speed_hz", "alpha_rad", "beta_rad", "air_a_degc", "spring_neg_x_degc",
            "magnet_degc", "faults", "sched_on")  # fmt: skip
    data = np.loadtxt(out, delimiter=",", skiprows=1, usecols=[header.index(c) for c in cols])
    out.unlink()
    return {c: data[:, k] for k, c in enumerate(cols)}, proc.stderr


def envelopes(d: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per revolution (shaft angle integrated from the plant's speed): speed, alpha, beta [deg]."""
    t, f = d["t_s"], d["speed_hz"]
    theta = 2 * math.pi * np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))))
    ea = revolution_envelope(t, theta, d["alpha_rad"], f)
    eb = revolution_envelope(t, theta, d["beta_rad"], f)
    return ea.speed_hz, ea.amplitude * DEG, eb.amplitude * DEG


def start_at(level: float) -> list[str]:
    return ["--temp-degc", f"{level:g}", "--at", f"0.01:chambers:{level:g}:{level:g}"]


def write_tables(tmp: Path, plan: Plan, tag: str) -> list[str]:
    ramp_csv, steady_csv = tmp / f"{tag}_ramp.csv", tmp / f"{tag}_steady.csv"
    ramp_csv.write_text(plan.schedule.to_csv())
    steady_csv.write_text(plan.steady.to_csv())
    return ["--schedule", str(ramp_csv), "--steady-schedule", str(steady_csv)]


def max_envelope(d: dict[str, np.ndarray]) -> tuple[float, float]:
    sp, a, b = envelopes(d)
    env = np.where(sp >= 1.0, np.maximum(a, b), 0.0)
    j = int(np.argmax(env))
    return float(env[j]), float(sp[j])


@pytest.fixture(scope="module")
def plans(
    tmp_path_factory: pytest.TempPathFactory, request: pytest.FixtureRequest
) -> dict[float, Plan]:
    if not RIG_SIL.exists():
        pytest.fail(f"{RIG_SIL} not built (make build/rig_sil)")
    tmp = tmp_path_factory.mktemp("planner")
    modulus = find_modulus_table(None, tmp)  # the plant's SMA law (build/hil_plant_sma_modulus)
    grid = np.arange(0.0, 20.0001, 0.02)
    resp = ResponseSet.from_hb(LEVELS, 1, grid, modulus, 1.0, 20.0, magnet_temps_degc=LEVELS)
    engine = Engine(workers=2)
    request.addfinalizer(engine.close)
    sil = SilRunner(RIG_SIL, engine=engine)
    out = {}
    for d in (25.0, 50.0):
        plan = plan_schedule(
            resp, Ramp(0.0, 20.0, d), LEVELS, grid_hz=0.2, sil=sil, sil_budget=24, sil_seeds=2
        )
        assert plan.sil is not None
        print(
            f"\n{d:g} s plan: {plan.schedule.describe()} (model's own best: "
            f"{plan.model_schedule.describe() if plan.model_schedule else '-'}, "
            f"{plan.sil.model_table_deg:.3f} deg in rig_sil); predicted "
            f"{plan.evaluation.max_envelope_deg:.3f} deg, planner's rig_sil "
            f"{plan.sil.scheduled.max_deg:.3f} deg"
        )
        out[d] = plan
    return out


@pytest.mark.parametrize("duration_s", [25.0, 50.0])
def test_scheduled_ramp_beats_every_constant_temperature(
    plans: dict[float, Plan], duration_s: float, tmp_path: Path
) -> None:
    plan = plans[duration_s]
    rate = 20.0 / duration_s
    motion = ["--at", f"{T_RUN:g}:run:20:{rate:g}", "--duration-s", f"{T_RUN + duration_s + 1:g}"]
    const = {}
    for level in LEVELS:
        d, _ = rig_sil(tmp_path, f"c{level:g}", *start_at(level), *motion)
        assert np.all(d["faults"] == 0)
        const[level] = max_envelope(d)
    t0 = plan.schedule.setpoint_degc[0]
    d, log = rig_sil(tmp_path, "sched", *start_at(t0), *write_tables(tmp_path, plan, "p"), *motion)
    assert "2 tables committed, 0 rejected, 0 entry errors" in log
    assert np.all(d["faults"] == 0) and np.all(d["sched_on"][d["t_s"] >= 0.35] == 1)
    sched, at = max_envelope(d)
    best = min(const, key=lambda k: const[k][0])
    margin = 100.0 * (1.0 - sched / const[best][0])
    print(
        f"{duration_s:g} s ramp 0->20 Hz: scheduled {sched:.3f} deg at {at:.2f} Hz; constant "
        + ", ".join(f"{k:g} degC {v[0]:.3f} deg at {v[1]:.2f} Hz" for k, v in const.items())
        + f"; margin {margin:.1f} % below {best:g} degC"
    )
    assert margin >= MARGIN_PCT
    # the planner's own rig_sil figure is this measurement (same protocol, same bits)
    assert plan.sil is not None
    assert plan.sil.scheduled.max_deg == pytest.approx(sched, rel=1e-9)


def steady_amp(d: dict[str, np.ndarray], measure_s: float = 4.0) -> float:
    sel = d["t_s"] >= d["t_s"][-1] - measure_s
    _, a, b = envelopes({k: v[sel] for k, v in d.items()})
    return float(max(np.mean(a), np.mean(b)))


def test_constant_speed_choice_is_within_5_percent_of_the_best_level(
    plans: dict[float, Plan], tmp_path: Path
) -> None:
    plan = plans[25.0]  # the campaign's constant-speed runs load the 25 s tables
    tables = write_tables(tmp_path, plan, "p")
    worst = -math.inf
    for f in CRITICAL_HZ:
        spin = ["--at", f"{T_RUN:g}:run:{f:g}:1"]
        amps = {}
        for level in LEVELS:
            d, _ = rig_sil(tmp_path, "c", *start_at(level), *spin, "--duration-s",
                           f"{T_RUN + f + 20:g}")  # fmt: skip
            amps[level] = steady_amp(d)
        choice = float(plan.steady.at(f))
        d, log = rig_sil(tmp_path, "p", *start_at(choice), *tables, *spin, "--duration-s",
                         f"{T_RUN + f + 60:g}")  # fmt: skip
        assert "0 rejected" in log and np.all(d["faults"] == 0)
        tail = d["t_s"] >= d["t_s"][-1] - 4.0
        assert np.all(np.abs(d["air_a_degc"][tail] - choice) < 0.5)  # the steady table's level
        a = steady_amp(d)
        best = min(amps, key=lambda k: amps[k])
        regret = 100.0 * (a / amps[best] - 1.0)
        worst = max(worst, regret)
        print(
            f"{f:5.2f} Hz: planner {choice:g} degC {a:.3f} deg; "
            + " / ".join(f"{k:g} degC {v:.3f}" for k, v in amps.items())
            + f"; regret {regret:+.1f} %"
        )
        assert regret <= REGRET_PCT, f"{f} Hz"
    print(f"worst regret {worst:+.1f} %")


def test_planner_thermal_model_follows_the_firmware(
    plans: dict[float, Plan], tmp_path: Path
) -> None:
    plan = plans[25.0]
    sched: Schedule = plan.schedule
    t0 = sched.setpoint_degc[0]
    d, _ = rig_sil(tmp_path, "th", *start_at(t0), *write_tables(tmp_path, plan, "p"),
                   "--at", f"{T_RUN:g}:run:20:0.8", "--duration-s", "26")  # fmt: skip
    t = np.arange(0.0, 25.0, 0.05)
    air, spring, mag = ThermalModel().simulate_all(t, sched.at(Ramp(0.0, 20.0, 25.0).speed(t)), t0)
    late = t >= 2.0  # before: the plant's heaters start cold (0.4 s without heat at boot)
    err = {
        name: float(np.max(np.abs(np.interp(t + T_RUN, d["t_s"], d[col]) - m)[late]))
        for name, col, m in (("air", "air_a_degc", air), ("spring", "spring_neg_x_degc", spring),
                             ("magnet", "magnet_degc", mag))
    }  # fmt: skip
    print("planner thermal model vs rig_sil, max |error| after 2 s: "
          + ", ".join(f"{k} {v:.2f} K" for k, v in err.items()))  # fmt: skip
    assert err["air"] <= 1.5 and err["spring"] <= 1.0 and err["magnet"] <= 0.3
