"""Speed-scheduled SMA temperature planner: thermal model (the firmware's chamber shaping),
table contract (the firmware's limits), planning, the closed-loop refinement's search."""

import json
import math
import subprocess
from pathlib import Path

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
    # the firmware's fast mode: 80 % of the heater power above the holding power at ~31 degC
    assert slope == pytest.approx(0.8 * (450.0 - 5.0 * 6.5) / 40.0, rel=0.03)
    # and 1 s time constant on the last kelvins: within 0.3 K of 70 degC about 9 s after
    t_in = t[np.argmax(air > 69.7)]
    assert 7.0 < t_in < 10.0
    assert air[-1] == pytest.approx(70.0, abs=0.01)
    assert spring[-1] == pytest.approx(70.0, abs=0.01)
    assert np.all(spring <= air + 1e-9)
    assert np.all(np.diff(air) >= -1e-12) and air.max() <= 70.0 + 1e-9  # no overshoot


def test_normal_mode_is_the_host_set_point_shaping():
    t = np.arange(0.0, 60.0, 0.05)
    normal = sp.ThermalModel(fast=False)
    air, _ = normal.simulate(t, np.full_like(t, 70.0), 30.0)
    i = np.searchsorted(t, 3.0)
    slope = (air[i + 1] - air[i - 1]) / (t[i + 1] - t[i - 1])
    assert slope == pytest.approx(2.0, rel=0.01)  # the +2 K/s limit, then tau 8 s
    assert 69.0 < air[np.searchsorted(t, 45.0)] < 69.8
    fast_air, _ = TH.simulate(t, np.full_like(t, 70.0), 30.0)
    assert fast_air[np.searchsorted(t, 10.0)] > 69.7 > air[np.searchsorted(t, 10.0)]
    # downward the normal mode falls at 1 K/s, the fast one at free cooling
    air_n, _ = normal.simulate(t, np.full_like(t, 30.0), 70.0)
    air_f, _ = TH.simulate(t, np.full_like(t, 30.0), 70.0)
    k = np.searchsorted(t, 5.3)
    assert air_n[k] == pytest.approx(65.0, abs=0.1)
    assert air_f[k] == pytest.approx(25.0 + 45.0 * math.exp(-5.0 / 8.0), abs=0.1)
    assert air_f.min() >= 30.0 - 1e-9 and air_n.min() >= 30.0 - 1e-9


def test_magnets_follow_the_air_with_their_30_s_lag():
    t = np.arange(0.0, 120.0, 0.05)
    _, spring, mag = TH.simulate_all(t, np.where(t > 1.0, 70.0, 30.0), 30.0)
    k = np.searchsorted(t, 31.0)
    assert 30.0 + 40.0 * 0.55 < mag[k] < 30.0 + 40.0 * 0.63  # ~ 1 - exp(-(30 - lag) / 30)
    assert np.all(mag <= spring + 1e-9)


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
        ([0.0, 8.0], [30.0, 90.0], "outside 20.0..85.0"),  # the firmware's chamber limit
        ([0.0, 8.0], [19.9, 70.0], "outside"),
        ([0.0, 8.0, 8.0004], [30.0, 70.0, 50.0], "at the wire's 1 mHz"),
        ([0.0006, 8.0], [30.0, 70.0], "start at 0"),  # 1 mHz on the wire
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
        ["--ramp-hz", "0:20:50", "--temps-degc", "30,70", "--fallback-bands", "--out",
         str(tmp_path), "--max-segments", "2", "--grid-hz", "0.5", "--check-speeds-hz", "7.0,12.9",
         "--sil", "none", "--magnet-temps-degc", ""]
    )  # fmt: skip
    assert rc == 0
    doc = json.loads((tmp_path / "schedule.json").read_text())
    rows = doc["schedule"]
    sp.validate_schedule([r["speed_hz"] for r in rows], [r["setpoint_degc"] for r in rows])
    assert doc["max_envelope_deg"]["scheduled"] < doc["max_envelope_deg"]["constant_70C"]
    assert (tmp_path / "schedule.csv").read_text().startswith("speed_hz,setpoint_degc\n")
    assert (tmp_path / "schedule.png").stat().st_size > 10_000
    assert doc["sil"] == {"status": "not run (--sil none)"}
    assert doc["simulated_max_envelope_deg"] is None
    steady = sp.read_schedule_csv(tmp_path / "steady_schedule.csv")
    assert steady.to_rows() == doc["steady_schedule"]
    assert sp.main(["--ramp-hz", "0:20", "--out", str(tmp_path), "--fallback-bands"]) == 2
    bad_sil = ["--ramp-hz", "0:20:25", "--out", str(tmp_path), "--fallback-bands", "--sil"]
    assert sp.main([*bad_sil, str(tmp_path / "no_such_rig_sil")]) == 2


def test_magnet_axis_interpolates_and_defaults_to_the_diagonal():
    f = np.arange(0.0, 20.0001, 0.5)
    temps = np.array([30.0, 70.0])
    mags = np.array([30.0, 70.0])
    diag = np.stack([np.full_like(f, 1.0), np.full_like(f, 3.0)])
    full = np.empty((2, 2, len(f)))
    for i, ts in enumerate(temps):
        for m, tm in enumerate(mags):
            full[i, m] = ts / 10.0 + tm / 100.0 + 0.01 * f  # linear: interpolation is exact
    resp = sp.ResponseSet(temps, f, diag, diag, "synthetic", mags, full)
    ts, tm, ff = np.array([40.0, 65.0]), np.array([55.0, 35.0]), np.array([3.2, 12.7])
    got = resp.amplitude(ts, ff, magnet_degc=tm)
    assert got == pytest.approx(ts / 10.0 + tm / 100.0 + 0.01 * ff, abs=1e-12)
    # clamped outside the grid; without magnets (or static) the (T, f) table
    assert resp.amplitude(np.array([90.0]), np.array([1.0]), magnet_degc=np.array([10.0]))[
        0
    ] == pytest.approx(7.0 + 0.3 + 0.01)
    assert resp.amplitude(ts, ff) == pytest.approx([1.5, 2.75])
    assert resp.amplitude(ts, ff, static=True, magnet_degc=tm) == pytest.approx([1.5, 2.75])


def test_neighbour_moves_respect_the_table_rules():
    s = sp.validate_schedule([0.0, 0.1, 6.0], [70.0, 30.0, 70.0])
    moves = sp.neighbours(s, 0.5, [30.0, 50.0, 70.0], 20.0)
    rows = [m.to_rows() for m in moves]
    assert len({json.dumps(r) for r in rows}) == len(rows)  # no duplicates, not s itself
    assert s.to_rows() not in rows
    for m in moves:
        sp.validate_schedule(list(m.speed_hz), list(m.setpoint_degc))
        assert all(b >= sp.RAMP_START_HZ for b in m.speed_hz[1:])
    texts = {m.describe() for m in moves}
    assert "0 Hz -> 70 degC, 0.6 Hz -> 30 degC, 6 Hz -> 70 degC" in texts  # a switch later
    assert "0 Hz -> 70 degC, 0.1 Hz -> 30 degC, 5.5 Hz -> 70 degC" in texts  # one earlier
    assert "0 Hz -> 70 degC, 0.1 Hz -> 50 degC, 6 Hz -> 70 degC" in texts  # a level up
    assert "0 Hz -> 70 degC, 0.1 Hz -> 30 degC, 6 Hz -> 50 degC" in texts  # one down
    assert "0 Hz -> 70 degC, 0.1 Hz -> 30 degC, 6 Hz -> 30 degC" not in texts  # never merged
    # a table without a ramp-start entry may get one (another level at rest)
    pre = {m.describe() for m in sp.neighbours(sp.validate_schedule([0.0, 7.0], [30.0, 70.0]),
                                                 0.5, [30.0, 50.0], 20.0)}  # fmt: skip
    assert "0 Hz -> 50 degC, 0.1 Hz -> 30 degC, 7 Hz -> 70 degC" in pre


class FakeSil:
    """Stands in for SilRunner: a known objective of the ramp table (best: 70 at rest, 30
    from the ramp's start, 70 from 6.3 Hz)."""

    def __init__(self):
        self.runs = 0

    def ramps(self, tables, ramp, steady=None):
        out = []
        for t in tables:
            self.runs += 1
            s, lv = t.speed_hz, t.setpoint_degc
            cost = 1.0 + 0.01 * abs(lv[0] - 70.0)
            if len(s) == 3:
                cost = 0.5 + 0.05 * abs(s[2] - 6.3) + 0.001 * abs(lv[1] - 30.0) + 0.01 * s[1]
                cost += 0.01 * abs(lv[2] - 70.0) + 0.01 * abs(lv[0] - 70.0)
            out.append(sp.SilResult(cost, 7.0, "alpha", np.zeros(1), np.zeros(1)))
        return out


def test_closed_loop_refinement_finds_the_objectives_optimum():
    fake = FakeSil()
    seed = sp.validate_schedule([0.0, 0.1, 4.0], [70.0, 50.0, 70.0])
    steady = sp.validate_schedule([0.0], [50.0])
    best, res, history = sp.sil_refine(
        fake, sp.Ramp(0.0, 20.0, 25.0), steady, [seed], [30.0, 50.0, 70.0], budget=200
    )
    assert best.setpoint_degc == (70.0, 30.0, 70.0)
    assert best.speed_hz[1] == sp.RAMP_START_HZ
    assert best.speed_hz[2] == pytest.approx(6.3, abs=0.051)
    assert res.max_deg == min(d for _, d in history)
    assert fake.runs == len(history) <= 200
    # the budget is a hard limit
    fake2 = FakeSil()
    _, _, h2 = sp.sil_refine(
        fake2, sp.Ramp(0.0, 20.0, 25.0), steady, [seed], [30.0, 50.0, 70.0], budget=7
    )
    assert fake2.runs == len(h2) == 7


def test_extrapolate_continues_a_move():
    lv = [30.0, 50.0, 70.0]
    a = sp.validate_schedule([0.0, 0.1, 4.0], [70.0, 50.0, 70.0])
    b = sp.validate_schedule([0.0, 0.1, 4.5], [70.0, 30.0, 70.0])
    c = sp.extrapolate(a, b, lv, 20.0)
    assert c is None  # 50 -> 30 -> (below the lowest level)
    b = sp.validate_schedule([0.0, 0.1, 4.5], [70.0, 50.0, 70.0])
    assert sp.extrapolate(a, b, lv, 20.0).describe() == (
        "0 Hz -> 70 degC, 0.1 Hz -> 50 degC, 5 Hz -> 70 degC"
    )
    # shapes differ, or the move leaves the speed range: nothing to continue
    assert sp.extrapolate(a, sp.validate_schedule([0.0, 4.0], [50.0, 70.0]), lv, 20.0) is None
    far = sp.validate_schedule([0.0, 0.1, 19.8], [70.0, 50.0, 70.0])
    near = sp.validate_schedule([0.0, 0.1, 19.6], [70.0, 50.0, 70.0])
    assert sp.extrapolate(near, far, lv, 20.0) is None


class TwoValleys(FakeSil):
    """Resting cold is best at first sight (the seed), resting hot has the lower valley."""

    def ramps(self, tables, ramp, steady=None):
        out = []
        for t in tables:
            self.runs += 1
            s, lv = t.speed_hz, t.setpoint_degc
            heat = s[-1] if lv[-1] == 70.0 and len(s) > 1 else 20.0
            if lv[0] == 70.0:
                cost = 0.45 + 0.02 * abs(heat - 6.0) + (0.0 if 30.0 in lv else 0.05)
            else:
                cost = 0.47 + 0.02 * abs(heat - 4.8)
            out.append(sp.SilResult(cost, 7.0, "alpha", np.zeros(1), np.zeros(1)))
        return out


def test_refinement_starts_in_each_rest_level_valley():
    seeds = [
        sp.validate_schedule([0.0, 4.8], [30.0, 70.0]),  # 0.470: the best seed
        sp.validate_schedule([0.0, 0.1, 3.0], [70.0, 30.0, 70.0]),  # 0.510, its valley: 0.45
    ]
    steady = sp.validate_schedule([0.0], [50.0])
    ramp = sp.Ramp(0.0, 20.0, 25.0)
    best, res, _ = sp.sil_refine(TwoValleys(), ramp, steady, seeds, [30.0, 50.0, 70.0], 60)
    assert best.setpoint_degc[0] == 70.0 and res.max_deg == pytest.approx(0.45, abs=0.005)
    one, res1, _ = sp.sil_refine(
        TwoValleys(), ramp, steady, seeds, [30.0, 50.0, 70.0], 60, starts=1
    )
    assert one.setpoint_degc[0] == 30.0 and res1.max_deg == pytest.approx(0.47, abs=0.005)


def test_rig_sil_verdict_is_read_from_its_result_not_its_messages() -> None:
    """rig_sil --result counts decide; '10 rejected' no longer passes for '0 rejected'."""
    from rig_host.schedule_planner.sil import sil_verdict

    ok = b'{"sched_committed": 2, "sched_rejected": 0, "sched_entry_errors": 0}'
    assert sil_verdict(ok, True, "run")["sched_committed"] == 2
    for bad in (
        b'{"sched_committed": 2, "sched_rejected": 10, "sched_entry_errors": 0}',
        b'{"sched_committed": 0, "sched_rejected": 0, "sched_entry_errors": 0}',
        b'{"sched_committed": 1, "sched_rejected": 0, "sched_entry_errors": 3}',
        b"not json",
    ):
        with pytest.raises(sp.ScheduleError):
            sil_verdict(bad, True, "run")
    # without a schedule the counts do not matter
    assert sil_verdict(b'{"sched_rejected": 10}', False, "run")["sched_rejected"] == 10


def test_rig_sil_writes_its_result(tmp_path: Path) -> None:
    exe = Path(__file__).resolve().parents[3] / "build" / "rig_sil"
    if not exe.exists():
        pytest.fail(f"{exe} not built")
    table = tmp_path / "t.csv"
    table.write_text("speed_hz,setpoint_degc\n0.000,30.00\n5.000,70.00\n")
    res = tmp_path / "r.json"
    cmd = [str(exe), "--duration-s", "0.5", "--schedule", str(table), "--out", "/dev/null",
           "--result", str(res)]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True)
    doc = json.loads(res.read_text())
    assert doc["ticks"] == 500 and doc["sched_committed"] == 1 and doc["sched_rejected"] == 0
    bad = subprocess.run([*cmd[:-1], str(tmp_path / "no" / "r.json")], capture_output=True)
    assert bad.returncode == 3 and b"cannot write" in bad.stderr
