"""One set of flag names (issue 14, README.md "Flag names"): an old name is refused with one
line naming the new flag and exit 2, in every program; it is never a silent alias (nor an
abbreviation of the new name)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
BUILD = ROOT / "build"
EXIT_USAGE = 2

C_RENAMED = [
    ("rig_sil", ["--temp-c", "30"], "--temp-degc"),
    ("rig_sil", ["--temp-c=30"], "--temp-degc"),
    ("rig_sil", ["--chamber-rate-up", "2"], "--chamber-rate-up-k-s"),
    ("rig_sil", ["--chamber-fast-tau", "1"], "--chamber-fast-tau-s"),
    ("hil_plant_sim", ["--speed-hz", "1", "--temp-c", "30"], "--temp-degc"),
    ("hil_plant_sim", ["--speed-hz", "1", "--temp-switch-c", "30:1"], "--temp-switch-degc"),
    ("hil_plant_sma_modulus", ["--temps-c", "30"], "--temps-degc"),
    ("hil_lcm_logger", ["--channel", "PLANT_.*", "x.lcmlog"], "--lcm-channel"),
    ("hil_plant", ["-c", "vcan0", "--config", "hil_plant/configs/sma_rig.cfg"], "--params"),
]

PY_RENAMED = [
    (["bridge", "-i", "virtual", "-c", "x", "--duration", "1"], "--duration-s"),
    (["bridge", "-i", "virtual", "-c", "x", "--stats-period", "1"], "--stats-period-s"),
    (["log", "--out", "OUT", "--duration", "1"], "--duration-s"),
    (["check-can", "LOG", "--max-load", "50"], "--max-load-pct"),
    (["check-can", "LOG", "--load-window", "0.1"], "--load-window-s"),
    (["hil", "exec", "--timeout", "5", "--", "true"], "--timeout-s"),
]


def one_line(stderr: str, prog: str, *names: str) -> None:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, stderr
    assert lines[0].startswith(prog), lines[0]
    for n in names:
        assert n in lines[0], lines[0]


@pytest.mark.parametrize(("prog", "args", "new"), C_RENAMED)
def test_c_program_refuses_an_old_name(prog: str, args: list[str], new: str) -> None:
    exe = BUILD / prog
    if not exe.exists():
        pytest.fail(f"{exe} not built (make {exe.relative_to(ROOT)})")
    proc = subprocess.run(
        [str(exe), *args], capture_output=True, text=True, check=False, timeout=60, cwd=ROOT
    )
    assert proc.returncode == EXIT_USAGE, proc.stderr
    assert proc.stdout == ""
    one_line(proc.stderr, f"{prog}: ", new)


@pytest.mark.parametrize(("args", "new"), PY_RENAMED)
def test_rig_refuses_an_old_name(tmp_path: Path, args: list[str], new: str) -> None:
    log = tmp_path / "can.log"
    log.write_text("(0.000000) vcan0 123#00\n")
    subst = {"OUT": str(tmp_path / "o"), "LOG": str(log)}
    proc = subprocess.run(
        [sys.executable, "-m", "rig_host.cli", *[subst.get(a, a) for a in args]],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert proc.returncode == EXIT_USAGE, proc.stderr
    one_line(proc.stderr, "rig ", args[0], new, "is now")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("args", "new"),
    [(["--temps-c", "30"], "--temps-degc"), (["--magnet-temps-c", "30"], "--magnet-temps-degc")],
)
def test_schedule_planner_refuses_an_old_name(tmp_path: Path, args: list[str], new: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "rig_host.schedule_planner", "--out", str(tmp_path), *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert proc.returncode == EXIT_USAGE, proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"is now {new}" in proc.stderr


def test_new_names_run() -> None:
    """The new names are taken (a refusal that refused everything would pass the above)."""
    sim = BUILD / "hil_plant_sim"
    proc = subprocess.run(
        [str(sim), "--speed-hz", "1", "--duration-s", "0.01", "--rate-hz", "100",
         "--temp-degc", "30", "--temp-switch-degc", "40:0.005"],
        capture_output=True, text=True, check=False, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    sil = subprocess.run(
        [str(BUILD / "rig_sil"), "--duration-s", "0.01", "--temp-degc", "30",
         "--chamber-rate-up-k-s", "2", "--chamber-fast-tau-s", "1"],
        capture_output=True, text=True, check=False, timeout=60,
    )  # fmt: skip
    assert sil.returncode == 0, sil.stderr
