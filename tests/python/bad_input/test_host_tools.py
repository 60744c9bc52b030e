"""Bad input to the host tools (issue 16): each case gives a clear one-line error and the exit
code of the table in rig_host.errors (README.md "Exit status"), or a correct result; no
traceback, no NaN written as a number."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from rig_host import cli, lcmtypes, scenario
from rig_host.errors import (
    EXIT_INPUT_PROBLEMS,
    EXIT_USAGE,
    CampaignError,
    RigError,
)
from rig_host.logio import write_lcm_log

ROOT = Path(__file__).resolve().parents[3]
SIM = ROOT / "build" / "hil_plant_sim"


def rig(*args: str, timeout: float = 120) -> tuple[int, str]:
    """`rig ARGS` in a subprocess from the project root (exit code and stderr: no traceback may
    appear there)."""
    proc = subprocess.run(
        [sys.executable, "-m", "rig_host.cli", *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=timeout,
        cwd=ROOT,
    )
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc.returncode, proc.stderr


def one_error_line(err: str, *names: str) -> str:
    lines = [ln for ln in err.splitlines() if "error" in ln]
    assert len(lines) == 1, err
    for n in names:
        assert n in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def good_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if not SIM.exists():
        pytest.fail(f"{SIM} not built")
    out = tmp_path_factory.mktemp("csv") / "sma30.csv"
    subprocess.run([str(SIM), "--config", "sma", "--speed-hz", "5", "--duration-s", "2",
                    "--rate-hz", "100", "--out", str(out)], check=True)  # fmt: skip
    return out


def header_of(p: Path) -> str:
    return p.read_text().splitlines()[0]


# ---------------------------------------------------------------- scenario files


@pytest.mark.parametrize(
    ("text", "names"),
    [
        ("step = [1, 2]", ("step 1", "[[step]] table")),
        ('[[step]]\nkind = ["ramp"]', ("kind",)),
        ("[[step]]\nkind = {a = 1}", ("kind",)),
        ("x = " + "[" * 5000 + "]" * 5000, ("nested too deeply",)),
        (
            '[[step]]\nkind = "sweep"\nfrom_hz = 0\nto_hz = 20\nstep_hz = 0.001\ndwell_s = 1\n'
            "directions = [" + ", ".join(['"up"'] * 20000) + "]",
            ("directions",),
        ),
        ('[[step]]\nkind = "sweep"\nfrom_hz = 0\nto_hz = 20\nstep_hz = 0.001\ndwell_s = 1\n'
         'directions = ["up", "down", "up", "down", "up"]', ("step_hz", "commands")),
        ('[[step]]\nkind = "setpoint"\ndegc = 30\na_enable = "false"', ("a_enable",)),
        ('[[step]]\nkind = "setpoint"\ndegc = 30\nb_enable = 0', ("b_enable",)),
        ('[rig]\ntemp_c = "hot"\n[[step]]\nkind = "dwell"\nduration_s = 1', ("temp_c",)),
        ('[rig]\nconfig = "wood"\n[[step]]\nkind = "dwell"\nduration_s = 1', ("config",)),
        ('name = 3\n[[step]]\nkind = "dwell"\nduration_s = 1', ("name",)),
        ('[[step]]\nkind = "dwell"\nduration_s = nan', ("duration_s",)),
        ('[[step]]\nkind = "ramp"\nto_hz = 5\nrate_hz_s = 1\nduration_s = 2', ("not both",)),
        ('[[step]]\nkind = "dwell"\nlabel = 5\nduration_s = 1', ("label",)),
    ],
)  # fmt: skip
def test_bad_scenarios_are_refused(tmp_path: Path, text: str, names: tuple[str, ...]) -> None:
    f = tmp_path / "s.toml"
    f.write_text(text)
    with pytest.raises(RigError) as exc:
        scenario.load(f)
    assert exc.value.exit_code == EXIT_USAGE
    for n in names:
        assert n in str(exc.value), str(exc.value)
    rc, err = rig("run", str(f), "--dry-run")
    assert rc == EXIT_USAGE
    one_error_line(err, str(f))


def test_ramp_to_the_current_speed_sends_a_valid_rate(tmp_path: Path) -> None:
    """RUN/SET_SPEED with rate 0 is refused by the firmware: a ramp that has nothing to do
    still sends the smallest rate the wire carries and lasts its duration_s."""
    sc = scenario.loads(
        tmp_path / "r.toml",
        '[[step]]\nkind = "ramp"\nto_hz = 0\nduration_s = 5\n'
        '[[step]]\nkind = "ramp"\nto_hz = 10\nrate_hz_s = 1\n'
        '[[step]]\nkind = "ramp"\nto_hz = 10\nduration_s = 3\n'
        '[[step]]\nkind = "ramp"\nto_hz = 10.0001\nduration_s = 3\n',
    )
    cmds = [(c.t_s, c.command, c.args["ramp_rate_hz_s"]) for c in sc.commands]
    assert cmds == [(0.0, "run", 1e-3), (5.0, "set_speed", 1.0), (15.0, "set_speed", 1e-3),
                    (18.0, "set_speed", 1e-3)]  # fmt: skip
    assert sc.duration_s == pytest.approx(21.0)


def test_enable_flags_are_booleans(tmp_path: Path) -> None:
    sc = scenario.loads(tmp_path / "e.toml", '[[step]]\nkind = "setpoint"\ndegc = 30\n'
                        "a_enable = false\n")  # fmt: skip
    assert sc.commands[0].args["chamber_a_enable"] is False
    assert sc.commands[0].args["chamber_b_enable"] is True


# ---------------------------------------------------------------- CLI arguments


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["bridge", "-i", "virtual", "-c", "x", "--duration-s", "nan"], ("--duration-s",)),
        (["bridge", "-i", "virtual", "-c", "x", "--duration-s", "-1"], ("--duration-s",)),
        (["bridge", "-i", "virtual", "-c", "x", "--duration-s", "inf"], ("--duration-s",)),
        (["log", "--out", "OUT", "--duration-s", "-5"], ("--duration-s",)),
        (["bridge", "-i", "virtual", "-c", "x", "--nice", "40"], ("--nice",)),
        (["bridge", "-i", "virtual", "-c", "x", "--stats-period-s", "0"], ("--stats-period-s",)),
        (["run", "SC", "--stall-s", "nan"], ("--stall-s",)),
        (["analyze", "CSV", "--temp-degc", "nan"], ("--temp-degc",)),
        (["analyze", "CSV", "--temp-degc", "inf"], ("--temp-degc",)),
        (["report", "CSV", "--temp-degc", "nan"], ("--temp-degc",)),
        (["analyze", "CSV", "--out", "/proc/nope"], ("--out", "/proc/nope")),
        (["analyze", "CSV", "--out", "/dev/null"], ("--out", "/dev/null")),
        (["report", "CSV", "--out", "/proc/nope"], ("--out", "/proc/nope")),
        (["log", "--out", "/proc/nope", "--lcm-url", "memq://", "--duration-s", "1"], ("--out",)),
        (["run", "SC", "--out", "/proc/nope", "--lcm-url", "memq://", "--logger", "none"],
         ("--out",)),
        (["bridge", "-i", "virtual", "-c", "x", "--lcm-url", "memq://", "--can-log", "/proc/nope/x",
          "--duration-s", "0.1"], ("--can-log",)),
        (["demo", "--source", "csv", "--out", "/dev/null"], ("--out",)),
    ],
)  # fmt: skip
def test_bad_arguments_exit_2_with_one_line(
    tmp_path: Path, good_csv: Path, args: list[str], names: tuple[str, ...]
) -> None:
    sc = tmp_path / "s.toml"
    sc.write_text('[[step]]\nkind = "dwell"\nduration_s = 0.1\n')
    subst = {"CSV": str(good_csv), "SC": str(sc), "OUT": str(tmp_path / "o")}
    rc, err = rig(*[subst.get(a, a) for a in args])
    assert rc == EXIT_USAGE, err
    one_error_line(err, *names)


# ---------------------------------------------------------------- run metadata and logs


@pytest.mark.parametrize("temp", ["hot", "nan", "1e999", "-300"])
def test_csv_metadata_temp_c_is_checked(tmp_path: Path, good_csv: Path, temp: str) -> None:
    f = tmp_path / "meta.csv"
    f.write_text(f"# config = sma\n# temp_c = {temp}\n" + good_csv.read_text())
    rc, err = rig("analyze", str(f), "--out", str(tmp_path / "o"))
    assert rc == EXIT_USAGE
    one_error_line(err, "temp_c", str(f))


def _truth(n: int, value: float = 1e-3) -> list[tuple[int, str, bytes]]:
    rig_t = lcmtypes.rig()
    ev = []
    for i in range(n):
        m = rig_t.plant_truth_t()
        m.utime_us = 1_700_000_000_000_000 + i * 1000
        m.t_s = i * 1e-3
        m.omega_rad_s = 2 * math.pi * 5.0 if math.isfinite(value) else value
        m.theta_rad = m.omega_rad_s * m.t_s
        m.alpha_rad = value
        m.beta_rad = value
        ev.append((m.utime_us, "PLANT_TRUTH", m.encode()))
    return ev


def _marker(event: int, detail: str, utime: int) -> tuple[int, str, bytes]:
    m = lcmtypes.rig().run_marker_t()
    m.utime_us = utime
    m.event = event
    m.run_id = m.scenario = m.label = "x"
    m.detail_json = detail
    return utime, "RUN_MARKER", m.encode()


def test_lcm_run_start_with_bad_temp_c(tmp_path: Path) -> None:
    f = tmp_path / "run.lcmlog"
    t0 = 1_700_000_000_000_000
    write_lcm_log(f, [_marker(1, json.dumps({"config": "sma", "temp_c": "hot"}), t0),
                      *_truth(200)])  # fmt: skip
    rc, err = rig("analyze", str(f), "--out", str(tmp_path / "o"))
    assert rc == EXIT_USAGE
    one_error_line(err, "temp_c", "hot")


def test_lcm_setpoint_marker_not_an_object(tmp_path: Path) -> None:
    f = tmp_path / "run.lcmlog"
    t0 = 1_700_000_000_000_000
    write_lcm_log(f, [*_truth(200), _marker(3, "[1,2]", t0 + 50_000)])
    rc, err = rig("analyze", str(f), "--out", str(tmp_path / "o"))
    assert rc == EXIT_INPUT_PROBLEMS, err
    assert "SETPOINT marker" in err


def test_lcm_log_with_one_sensors_event(tmp_path: Path) -> None:
    m = lcmtypes.rig().sensor_data_t()
    m.utime_us = 1_700_000_000_000_000
    f = tmp_path / "one.lcmlog"
    write_lcm_log(f, [(m.utime_us, "SENSORS", m.encode())])
    rc, err = rig("analyze", str(f), "--out", str(tmp_path / "o"))
    assert rc == EXIT_USAGE
    one_error_line(err, "SENSORS", "at least 2")


@pytest.mark.parametrize("value", ["nan", "1e308", "inf"])
def test_csv_without_finite_time_is_refused(tmp_path: Path, good_csv: Path, value: str) -> None:
    head = header_of(good_csv)
    f = tmp_path / "bad.csv"
    f.write_text(head + "\n" + (",".join([value] * len(head.split(","))) + "\n") * 40)
    rc, err = rig("analyze", str(f), "--out", str(tmp_path / "o"))
    assert rc == EXIT_USAGE
    one_error_line(err, "usable sample")


@pytest.mark.parametrize("fmt", ["csv", "lcm"])
def test_all_nan_signals_give_null_and_exit_4(tmp_path: Path, good_csv: Path, fmt: str) -> None:
    """All-NaN signals on a good time base: analysis.json is valid JSON with null where a
    result could not be computed, the problem is listed and the exit code says so; report
    --strict does not pass it as 0."""
    if fmt == "csv":
        head = header_of(good_csv)
        n = len(head.split(","))
        f = tmp_path / "nan.csv"
        rows = [",".join([f"{i * 0.01:.2f}", "5"] + ["nan"] * (n - 2)) for i in range(200)]
        f.write_text(head + "\n" + "\n".join(rows) + "\n")
    else:
        f = tmp_path / "nan.lcmlog"
        write_lcm_log(f, _truth(400, value=float("nan")))
    rc, err = rig("analyze", str(f), "--out", str(tmp_path / "o"))
    assert rc == EXIT_INPUT_PROBLEMS, err
    text = (tmp_path / "o" / "analysis.json").read_text()
    doc = json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c} in analysis.json"))
    assert any("not finite" in i for i in doc["issues"])
    rc, err = rig("report", str(f), "--out", str(tmp_path / "r"), "--strict")
    assert rc != 0, err
    json.loads((tmp_path / "r" / "report.json").read_text(),
               parse_constant=lambda c: pytest.fail(f"bare {c} in report.json"))  # fmt: skip


def test_good_csv_still_analyses(tmp_path: Path, good_csv: Path) -> None:
    rc, err = rig("analyze", str(good_csv), "--out", str(tmp_path / "o"))
    assert rc == 0, err
    doc = json.loads((tmp_path / "o" / "analysis.json").read_text())
    assert doc["issues"] == [] and doc["summary"]["max_speed_hz"] == pytest.approx(5.0)


def test_write_error_is_exit_3_without_traceback(tmp_path: Path, good_csv: Path) -> None:
    """A write that fails after the checks (here: the report file is a folder) is an error."""
    out = tmp_path / "o"
    (out / "analysis.json").mkdir(parents=True)
    rc, err = rig("analyze", str(good_csv), "--out", str(out))
    assert rc == 3, err
    one_error_line(err, "analysis.json")


def test_exception_root() -> None:
    """Every error class of the host tools is a RigError (the CLI maps it to an exit code)."""
    from rig_host.continuation import ContinuationError
    from rig_host.harmonic_balance import HBError
    from rig_host.schedule_planner.table import ScheduleError
    from rig_host.sma_modulus import ModulusTableError

    for cls, code in ((ScheduleError, 2), (ModulusTableError, 2), (HBError, 3),
                      (ContinuationError, 3), (CampaignError, 3)):  # fmt: skip
        e = cls("x")
        assert isinstance(e, RigError) and e.exit_code == code
    assert issubclass(ScheduleError, ValueError)  # callers that catch ValueError still do
    assert cli.EXIT_INPUT_PROBLEMS == EXIT_INPUT_PROBLEMS
