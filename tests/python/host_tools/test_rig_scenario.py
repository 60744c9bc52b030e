"""Scenario files: schedules, and bad files named by file, line and field."""

from __future__ import annotations

from pathlib import Path

import pytest
from rig_host import scenario
from rig_host.errors import RigError

ROOT = Path(__file__).resolve().parents[3]


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def test_every_shipped_scenario_parses():
    files = sorted((ROOT / "scenarios").glob("*.toml"))
    assert len(files) >= 5
    for f in files:
        sc = scenario.load(f)
        assert sc.commands and sc.duration_s > 0


def test_demo_ramp_schedule():
    sc = scenario.load(ROOT / "scenarios" / "demo_ramp_sma30.toml")
    cmds = [(c.t_s, c.command) for c in sc.commands]
    assert cmds == [(0.0, "clear_faults"), (0.0, "setpoint"), (2.0, "run"), (28.0, "stop")]
    run = sc.commands[2].args
    assert run["target_speed_hz"] == 20.0 and run["ramp_rate_hz_s"] == pytest.approx(0.8)
    assert sc.rig == {"config": "sma", "temp_c": 30}
    assert sc.duration_s == pytest.approx(30.0)


def test_sweep_up_down_grid(tmp_path: Path):
    sc = scenario.load(
        write(
            tmp_path,
            """
[[step]]
kind = "sweep"
from_hz = 5.0
to_hz = 6.0
step_hz = 0.5
dwell_s = 2.0
rate_hz_s = 1.0
directions = ["up", "down"]
""",
        )
    )
    speeds = [c.args["target_speed_hz"] for c in sc.commands]
    assert speeds == [5.0, 5.5, 6.0, 6.0, 5.5, 5.0]
    assert [c.command for c in sc.commands][:2] == ["run", "set_speed"]
    # 0->5 Hz at 1 Hz/s + dwell, then 0.5 s + dwell per step, the repeated 6.0 costs a dwell
    assert [c.t_s for c in sc.commands] == [0.0, 7.0, 9.5, 12.0, 14.0, 16.5]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            '[[step]]\nkind = "ramp"\nto_hz = 30.0\nrate_hz_s = 1\n',
            r"s.toml:3: step 1, field 'to_hz': 30.0 outside 0..24",
        ),
        (  # the controller's highest target is the DBC's: 24.5 Hz would be refused there
            '[[step]]\nkind = "ramp"\nto_hz = 24.5\nrate_hz_s = 1\n',
            r"s.toml:3: step 1, field 'to_hz': 24.5 outside 0..24",
        ),
        (
            '[[step]]\nkind = "dwell"\nduration_s = 1\n\n[[step]]\nkind = "ramp"\nto_hz = 5\n',
            r"s.toml:5: step 2: give rate_hz_s or duration_s",
        ),
        ('[[step]]\nkind = "warp"\n', r"s.toml:2: step 1, field 'kind': kind must be one of"),
        (
            '[[step]]\nkind = "setpoint"\ndegc = 30\ncolour = "red"\n',
            r"s.toml:4: step 1, field 'colour': not a field of a 'setpoint' step",
        ),
        (
            '[[step]]\nkind = "setpoint"\na_degc = "hot"\nb_degc = 30\n',
            r"s.toml:3: step 1, field 'a_degc': must be a number",
        ),
        (
            '[[step]]\nkind = "sweep"\nfrom_hz = 5\nto_hz = 6\nstep_hz = 1\ndwell_s = 1\n'
            'directions = ["sideways"]\n',
            r"s.toml:7: step 1, field 'directions'",
        ),
        ('name = "x"\n', r"s.toml:1: no \[\[step\]\] entries"),
        ('[[step]\nkind = "dwell"\n', r"s.toml:1: TOML syntax error"),
    ],
)
def test_bad_scenarios_name_file_line_field(tmp_path: Path, text: str, message: str):
    with pytest.raises(RigError, match=message):
        scenario.load(write(tmp_path, text))


def test_missing_scenario_file(tmp_path: Path):
    with pytest.raises(RigError, match="no such scenario file"):
        scenario.load(tmp_path / "absent.toml")


def test_fault_step_checked_by_the_plant_parser(tmp_path: Path):
    """A `fault` step goes out at its scenario time with the plant library's canonical spec;
    a spec the plant would refuse stops the file at its line."""
    sc = scenario.load(
        write(
            tmp_path,
            '[[step]]\nkind = "ramp"\nto_hz = 10\nrate_hz_s = 2\n'
            '[[step]]\nkind = "fault"\nspec = "tc_detached,chamber=b,tau_s=5"\n'
            '[[step]]\nkind = "dwell"\nduration_s = 3\n',
        )
    )
    fault = [c for c in sc.commands if c.command == "fault"]
    assert len(fault) == 1 and fault[0].t_s == pytest.approx(5.0)
    assert fault[0].args["spec"].startswith("tc_detached,index=1,ambient_weight=0.7,tau_s=5")
    bad = [
        ('spec = "encoder_melted"', "line 3", "unknown fault kind 'encoder_melted'"),
        ('spec = "tc_open,chamber=c"', "line 3", "bad target 'c'"),
        ('spec = "motor_open,start_s=3"', "line 3", "start_s is the step's time"),
        ("spec = 3", "line 3", "needs spec"),
    ]
    for text, line, msg in bad:
        p = write(tmp_path, f'[[step]]\nkind = "fault"\n{text}\n')
        with pytest.raises(RigError) as err:
            scenario.load(p)
        assert f"{p}:{line[5:]}: step 1, field 'spec'" in str(err.value), str(err.value)
        assert msg in str(err.value)


def test_fault_step_published_on_plant_fault_cmd(tmp_path: Path):
    import lcm
    from rig_host import lcmtypes
    from rig_host.runner import ScenarioRunner

    sc = scenario.load(
        write(tmp_path, '[[step]]\nkind = "fault"\nspec = "encoder_stuck,duration_s=0.5"\n')
    )
    lc = lcm.LCM("memq://")
    got: list[bytes] = []
    lc.subscribe("PLANT_FAULT_CMD", lambda ch, data: got.append(data))
    fake_t = iter([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0])
    res = ScenarioRunner(sc, lc, "r", clock=lambda: next(fake_t, 1.0)).run()
    while lc.handle_timeout(0) > 0:
        pass
    F = lcmtypes.rig().plant_fault_t
    msgs = [F.decode(d) for d in got]
    assert res.completed and len(msgs) == 1
    assert msgs[0].action == F.ACTION_INJECT
    assert msgs[0].spec == "encoder_stuck,index=-1,start_s=0,duration_s=0.5"
