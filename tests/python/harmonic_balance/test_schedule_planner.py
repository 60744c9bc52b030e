"""Speed-scheduled SMA temperature planner: thermal model, table contract, planning."""

import json
import math

import numpy as np
import pytest
from rig_host import schedule_planner as sp
from rig_host.sma_modulus import ModulusTable

TH = sp.ThermalModel()


def test_passive_cooling_follows_the_chamber_time_constant():
    t = np.arange(0.0, 40.0, 0.05)
    air, spring = TH.simulate(t, np.full_like(t, 20.0), 70.0)
    # Heater off after the transport delay, then air -> ambient (25 degC) with tau = 8 s.
    t_cross = t[np.argmax(air < 30.0)]
    assert t_cross == pytest.approx(0.3 + 8.0 * math.log(45.0 / 5.0), abs=0.1)
    assert np.all(spring >= air - 1e-9)  # springs lag behind while cooling
    assert np.all(np.diff(air) <= 1e-12)


def test_heating_is_power_limited_and_settles_on_the_set_point():
    t = np.arange(0.0, 60.0, 0.05)
    air, spring = TH.simulate(t, np.full_like(t, 70.0), 30.0)
    assert np.all(air[t < 0.3 - 1e-9] == pytest.approx(30.0))  # transport delay
    i = np.searchsorted(t, 0.5)
    slope = (air[i + 1] - air[i - 1]) / (t[i + 1] - t[i - 1])
    assert slope == pytest.approx((450.0 - 5.0 * 5.0) / 40.0, rel=0.03)  # full heater
    assert air[-1] == pytest.approx(70.0, abs=0.05)
    assert spring[-1] == pytest.approx(70.0, abs=0.05)
    assert np.all(spring <= air + 1e-9)


def test_equilibrium_holds_and_batches_match_single_runs():
    t = np.arange(0.0, 10.0, 0.05)
    air, spring = TH.simulate(t, np.full_like(t, 50.0), 50.0)
    assert np.allclose(air, 50.0, atol=1e-9) and np.allclose(spring, 50.0, atol=1e-9)
    sps = np.stack([np.full_like(t, 40.0), np.where(t > 2, 60.0, 30.0)])
    ab, sb = TH.simulate(t, sps, np.array([40.0, 30.0]))
    for k in range(2):
        a1, s1 = TH.simulate(t, sps[k], float(sps[k, 0]))
        assert np.array_equal(ab[k], a1) and np.array_equal(sb[k], s1)


def test_table_contract():
    s = sp.validate_schedule([0.0, 8.0, 12.5], [30.0, 70.0, 50.0])
    assert s.at(np.array([0.0, 7.99, 8.0, 12.4, 12.5, 19.0, -9.0])).tolist() == [
        30.0, 30.0, 70.0, 70.0, 50.0, 50.0, 70.0
    ]  # fmt: skip
    bad = [
        ([0.0, 8.0], [30.0], "speeds but"),
        ([1.0, 8.0], [30.0, 70.0], "start at 0"),
        ([0.0, 8.0, 8.0], [30.0, 70.0, 50.0], "not above"),
        ([0.0, float("nan")], [30.0, 70.0], "non-finite"),
        ([0.0, 8.0], [30.0, 170.0], "outside"),
        ([0.0, 80.0], [30.0, 70.0], "outside"),
        (list(range(17)), [30.0] * 17, "holds"),
    ]
    for speeds, temps, msg in bad:
        with pytest.raises(sp.ScheduleError, match=msg):
            sp.validate_schedule(speeds, temps)


def _peak(f, f0, a0, zeta=0.02):
    r = f / f0
    return a0 * 2 * zeta / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)


def _synthetic() -> sp.ResponseSet:
    """Cold springs: low first peaks, high third; hot springs the other way round (paper)."""
    f = np.arange(0.0, 20.0001, 0.02)
    temps = np.array([30.0, 70.0])
    cold = _peak(f, 6.0, 0.5) + _peak(f, 12.8, 1.0)
    hot = _peak(f, 7.0, 0.8) + _peak(f, 13.0, 0.5)
    amp = np.stack([cold, hot])
    return sp.ResponseSet(temps, f, amp, amp, source="synthetic")


@pytest.mark.parametrize("duration_s", [25.0, 50.0])
def test_plan_goes_cold_through_the_first_peak_and_hot_through_the_third(duration_s):
    resp = _synthetic()
    ramp = sp.Ramp(0.0, 20.0, duration_s)
    plan = sp.plan_schedule(resp, ramp, [30.0, 70.0], max_segments=2, grid_hz=0.25)
    assert plan.schedule.setpoint_degc[0] == 30.0
    assert float(plan.schedule.at(12.8)) == 70.0
    ev = plan.evaluation
    # the springs are hot when the speed reaches the hot peak: the switch was early enough
    assert ev.spring_degc[np.searchsorted(ev.speed_hz, 12.8)] > 68.0
    best_t, best = plan.best_constant
    assert best_t == 70.0 and best == pytest.approx(0.8, rel=0.05)
    assert plan.margin_pct > 25.0  # ~0.55 deg against 0.8 deg
    # the scheduled envelope is no worse than any constant-temperature ramp anywhere it matters
    assert ev.max_envelope_deg <= min(plan.constant.values())


def test_steady_table_is_the_best_level_at_the_critical_speeds():
    resp = _synthetic()
    steady = sp.steady_schedule(resp, [30.0, 70.0])
    checks = sp.constant_speed_regret(steady, resp, [6.0, 7.0, 12.8, 13.0], [30.0, 70.0])
    # at a critical speed of one level the other is best
    assert [c["table_degc"] for c in checks] == [70.0, 30.0, 70.0, 70.0]
    assert max(c["regret_pct"] for c in checks) <= 5.0


def test_plan_from_harmonic_balance_responses():
    table = ModulusTable.fallback_bands()
    grid = np.arange(0.0, 20.0001, 0.05)
    resp = sp.ResponseSet.from_hb([30.0, 50.0, 70.0], 1, grid, table, 1.0, 20.0)
    assert resp.amp_deg.shape == (3, len(grid))
    # paper Table 3: modes 1-2 lowest at 30 degC, modes 3-4 lowest at 70 degC
    lo = (grid > 5.5) & (grid < 8.5)
    hi = (grid > 12.0) & (grid < 14.0)
    assert np.argmin(resp.amp_deg[:, lo].max(axis=1)) == 0
    assert np.argmin(resp.amp_deg[:, hi].max(axis=1)) == 2
    plan = sp.plan_schedule(resp, sp.Ramp(0.0, 20.0, 50.0), max_segments=2, grid_hz=0.25)
    assert plan.margin_pct > 10.0
    steady = sp.constant_speed_regret(plan.steady, resp, [6.1, 7.0, 12.8, 13.3], [30, 50, 70])
    assert max(c["regret_pct"] for c in steady) <= 5.0


def test_cli(tmp_path):
    rc = sp.main(
        ["--ramp-hz", "0:20:50", "--temps-c", "30,70", "--fallback-bands", "--out",
         str(tmp_path), "--max-segments", "2", "--grid-hz", "0.5", "--check-speeds-hz", "7.0,12.9"]
    )  # fmt: skip
    assert rc == 0
    doc = json.loads((tmp_path / "schedule.json").read_text())
    rows = doc["schedule"]
    sp.validate_schedule([r["speed_hz"] for r in rows], [r["setpoint_degc"] for r in rows])
    assert doc["max_envelope_deg"]["scheduled"] < doc["max_envelope_deg"]["constant_70C"]
    assert (tmp_path / "schedule.csv").read_text().startswith("speed_hz,setpoint_degc\n")
    assert (tmp_path / "schedule.png").stat().st_size > 10_000
    assert sp.main(["--ramp-hz", "0:20", "--out", str(tmp_path), "--fallback-bands"]) == 2
