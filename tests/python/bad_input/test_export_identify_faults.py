"""Bad input to `rig export`, `rig identify` and `rig faults` (issue 16): missing or garbage
files, bad numbers, NaN, outputs that cannot be written. Each is one error line with the exit
code of README.md "Exit status" (2: nothing ran or was written; 3: a write failed), never a
traceback, and the output checks come before the work (a fit or the FMEA runs take minutes)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "tests" / "python" / "host_tools"))
from test_host_tools import one_error_line as one_error  # noqa: E402
from test_host_tools import rig  # noqa: E402
from test_rig_export import make_run  # noqa: E402

EXIT_USAGE, EXIT_RUNTIME = 2, 3
PEAKS_HEADER = "config,temp_degc,mode,amp_deg,f_hz,sweep,amp_tol_pct,f_tol_hz,source"


@pytest.fixture(scope="module")
def good_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_run(tmp_path_factory.mktemp("run"))


# ---------------------------------------------------------------- rig export


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--to", "csv", "--out", "/proc/nope"], ("--out", "/proc/nope")),
        (["--to", "parquet", "--out", "/dev/null"], ("--out", "/dev/null")),
        (["--to", "mf4", "--out", "/proc/nope/x.mf4"], ("--out", "/proc/nope")),
        (["--to", "mcap", "--out", "/proc/nope/x.mcap"], ("--out", "/proc/nope")),
        (["--to", "mf4", "--out", "DIR"], ("--out", "is a folder")),
        (["--to", "csv", "--dbc", "/nope.dbc"], ("/nope.dbc",)),
        (["--to", "csv", "--dbc", "/etc/hostname"], ("/etc/hostname", "DBC")),
        (["--to", "xls"], ("--to",)),
    ],
)
def test_export_bad_arguments(
    tmp_path: Path, good_run: Path, args: list[str], names: tuple[str, ...]
) -> None:
    rc, err = rig("export", str(good_run), *[str(tmp_path) if a == "DIR" else a for a in args])
    assert rc == EXIT_USAGE, err
    one_error(err, *names)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fmt", ["mf4", "mcap"])
def test_export_write_error_is_exit_3(good_run: Path, fmt: str) -> None:
    """asammdf only logged a failed save: `--to mf4 --out /dev/full` reported success."""
    rc, err = rig("export", str(good_run), "--to", fmt, "--out", "/dev/full")
    assert rc == EXIT_RUNTIME, err
    one_error(err, "/dev/full", "write failed")


@pytest.mark.parametrize(
    ("can_log", "names"),
    [
        ("", ("no events",)),
        ("garbage\n", ("CAN log",)),
        ("(nan) vcan0 100#0000000000000000\n", ("no events",)),
        ("(1e999) vcan0 100#0000000000000000\n", ("no events",)),
        ("(1e300) vcan0 100#0000000000000000\n", ("no events",)),
        ("(-5.0) vcan0 100#0000000000000000\n", ("no events",)),
    ],
)
def test_export_garbage_can_logs(tmp_path: Path, can_log: str, names: tuple[str, ...]) -> None:
    (tmp_path / "can.log").write_text(can_log)
    rc, err = rig("export", str(tmp_path), "--to", "csv", "--out", str(tmp_path / "o"))
    assert rc == EXIT_USAGE, err
    one_error(err, *names)
    assert not (tmp_path / "o").exists()


def test_export_missing_run(tmp_path: Path) -> None:
    rc, err = rig("export", str(tmp_path / "nope"), "--to", "csv")
    assert rc == EXIT_USAGE, err
    one_error(err, "nope")


def test_export_skips_frames_without_a_time(tmp_path: Path, good_run: Path) -> None:
    """A time stamp out of range among good frames (1e300 s overflowed the MF4 start time):
    the rest is exported, the problem listed (exit 4)."""
    lines = (good_run / "can.log").read_text().splitlines()
    rest = lines[1].partition(")")[2]
    (tmp_path / "can.log").write_text("\n".join([lines[0], "(1e300" + rest, *lines[2:]]) + "\n")
    rc, err = rig("export", str(tmp_path), "--to", "csv", "--out", str(tmp_path / "o"))
    assert rc == 4, err
    assert "time stamp" in err
    assert any((tmp_path / "o").iterdir())


# ---------------------------------------------------------------- rig identify


@pytest.mark.parametrize(
    ("row", "names"),
    [
        ("steel,25,1,nan,7.0,max,10,0.15,x", ("amp_deg", "not finite")),
        ("steel,25,1,1.04,1e300,max,10,0.15,x", ("f_hz", "outside")),
        ("steel,hot,1,1.04,7.0,max,10,0.15,x", ("temp_degc", "not a number")),
        ("steel,200,1,1.04,7.0,max,10,0.15,x", ("temp_degc", "outside")),
        ("steel,25,1.5,1.04,7.0,max,10,0.15,x", ("mode",)),
        ("steel,25,1,1.04,7.0,max,10,-1,x", ("f_tol_hz", "outside")),
        ("steel,25,1,1.04,7.0,max,0,0.15,x", ("amp_tol_pct", "outside")),
        ("steel,25,1,1.04,7.0,max,inf,0.15,x", ("amp_tol_pct", "not finite")),
        ("wood,25,1,1.04,7.0,max,10,0.15,x", ("config",)),
    ],
)
def test_identify_bad_peak_rows(tmp_path: Path, row: str, names: tuple[str, ...]) -> None:
    peaks = tmp_path / "peaks.csv"
    peaks.write_text(f"{PEAKS_HEADER}\n{row}\n")
    rc, err = rig("identify", "--peaks", str(peaks), "--out", str(tmp_path / "o"),
                  "--max-evaluations", "1", "--no-report", timeout=60)  # fmt: skip
    assert rc == EXIT_USAGE, err
    one_error(err, f"{peaks}:2", *names)


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--out", "/proc/nope"], ("--out", "/proc/nope")),
        (["--out", "/dev/null"], ("--out", "/dev/null")),
        (["--out", "OUT", "--config-dir", "/proc/x"], ("--config-dir", "/proc/x")),
        (["--out", "OUT", "--peaks", "/nope.csv"], ("/nope.csv",)),
        (["--out", "OUT", "--peaks", "/etc/hostname"], ("/etc/hostname",)),
        (["--out", "OUT", "--start", "/etc/hostname"], ("/etc/hostname",)),
        (["--out", "OUT", "--release", "/etc/hostname"], ("/etc/hostname",)),
        (["--out", "OUT", "--max-evaluations", "0"], ("--max-evaluations",)),
        (["--out", "OUT", "--max-evaluations", "nan"], ("--max-evaluations",)),
    ],
)
def test_identify_bad_arguments(tmp_path: Path, args: list[str], names: tuple[str, ...]) -> None:
    """--config-dir /proc/x ran the whole fit and failed only when writing the configs."""
    peaks = ROOT / "hil_plant" / "configs" / "experiment" / "peaks.csv"
    full = ["--peaks", str(peaks), *[str(tmp_path / "o") if a == "OUT" else a for a in args]]
    rc, err = rig("identify", *full, "--no-report", timeout=60)
    assert rc == EXIT_USAGE, err
    one_error(err, *names)


# ---------------------------------------------------------------- rig faults


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--out", "/proc/nope"], ("--out", "/proc/nope")),
        (["--out", "/dev/null"], ("--out", "/dev/null")),
        (["--doc", "/nope/x.md"], ("--doc", "/nope/x.md")),
        (["--doc", "/etc/hostname"], ("--doc", "no generated block")),
        (["--doc", "DIR"], ("--doc", "cannot read")),
        (["--only", "no_such_row"], ("no_such_row",)),
        (["--workers", "0"], ("--workers",)),
        (["--build", "/nope"], ("/nope",)),
    ],
)
def test_faults_bad_arguments_before_any_run(
    tmp_path: Path, args: list[str], names: tuple[str, ...]
) -> None:
    """--doc and --out were found bad only after the minute of runs (and --out gave exit 3)."""
    full = ["--only", "encoder_stuck_10hz", "--out", str(tmp_path / "o"), *args]
    rc, err = rig("faults", *[str(tmp_path) if a == "DIR" else a for a in full], timeout=30)
    assert rc == EXIT_USAGE, err
    one_error(err, *names)
    assert not (tmp_path / "o" / "logs").exists()
