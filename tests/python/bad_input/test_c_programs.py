"""Bad input to the C programs (issue 16): every numeric argument has a documented range and
outside it the program prints one line naming the argument and exits 2 (README.md, "Exit
status"); a write that fails is an error (exit 3); no NaN reaches an output as a number."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
BUILD = ROOT / "build"
EXIT_USAGE, EXIT_RUNTIME = 2, 3


def run(prog: str, *args: str) -> subprocess.CompletedProcess[str]:
    exe = BUILD / prog
    if not exe.exists():
        pytest.fail(f"{exe} not built (make {exe.relative_to(ROOT)})")
    return subprocess.run(
        [str(exe), *args], capture_output=True, text=True, check=False, timeout=120
    )


def one_line_error(proc: subprocess.CompletedProcess[str], prog: str, names: str) -> None:
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"{prog}: "), lines[0]
    assert names in lines[0], lines[0]


SIM_BAD = [
    (["--speed-hz", "10", "--duration-s", "1e300"], "--duration-s"),
    (["--speed-hz", "10", "--duration-s", "1e19"], "--duration-s"),
    (["--speed-hz", "10", "--duration-s", "1e12"], "--duration-s"),
    (["--linearise", "--speed-hz", "1e300"], "--speed-hz"),
    (["--sweep-hz", "5:5.1:0.1", "--dwell-s", "1e300", "--measure-s", "1", "--settle-s", "0"],
     "--dwell-s"),
    (["--sweep-hz", "5:5.1:0.1", "--settle-s", "1e300"], "--settle-s"),
    (["--sweep-hz", "0:20:1e-9"], "--sweep-hz"),
    (["--sweep-hz", "0:20:0.001,0:20:0.001"], "--sweep-hz"),
    (["--speed-hz", "nan"], "--speed-hz"),
    (["--speed-hz", "inf"], "--speed-hz"),
    (["--speed-hz", "1", "--temp-degc", "1e999"], "--temp-degc"),
    (["--speed-hz", "1", "--temp-degc", "nan"], "--temp-degc"),
    (["--speed-hz", "1", "--seed", ""], "--seed"),
    (["--speed-hz", "1", "--seed", "-1"], "--seed"),
    (["--speed-hz", "1", "--rate-hz", "3"], "--rate-hz"),
    (["--speed-hz", "1", "--temp-switch-degc", "30:2garbage"], "--temp-switch-degc"),
    (["--speed-hz", "1", "--duration-s", "1", "--temp-switch-degc", "30:5"], "--temp-switch-degc"),
    (["--ramp-hz", "0:10:0"], "--ramp-hz"),
    (["--ramp-hz", "0:10"], "--ramp-hz"),
    (["--release-alpha-deg", "90"], "--release-alpha-deg"),
    (["--speed-hz"], "--speed-hz"),
    (["--speed-hz", "1", "--bogus"], "--bogus"),
    (["--speed-hz", "1", "stray"], "stray"),
    (["--speed-hz", "1", "--out", "/proc/nope/x.csv"], "--out"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "names"), SIM_BAD)
def test_hil_plant_sim_refuses(args: list[str], names: str) -> None:
    proc = run("hil_plant_sim", *args)
    assert proc.returncode == EXIT_USAGE, proc.stderr
    assert proc.stdout == ""
    one_line_error(proc, "hil_plant_sim", names)


MODULUS_BAD = [
    (["--temps-degc", "30", "--amps-mm", "1e300", "--freqs-hz", "10"], "--amps-mm"),
    (["--temps-degc", "nan"], "--temps-degc"),
    (["--freqs-hz", "0"], "--freqs-hz"),
    (["--freqs-hz", ",".join(["5"] * 40)], "--freqs-hz"),
    (["--cycles", "1"], "--cycles"),
    (["--set", "sma_u0_m=x"], "--set"),
    (["--out", "/proc/nope/x.csv"], "--out"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "names"), MODULUS_BAD)
def test_hil_plant_sma_modulus_refuses(args: list[str], names: str) -> None:
    proc = run("hil_plant_sma_modulus", *args)
    assert proc.returncode == EXIT_USAGE, proc.stderr
    one_line_error(proc, "hil_plant_sma_modulus", names)


SIL_BAD = [
    (["--at", "1:chambers:300:300"], "TA"),
    (["--at", "1:run:1e300:2"], "F"),
    (["--at", "1:run:10:1e9"], "R"),
    (["--at", "1:run:10:0"], "R"),
    (["--at", "1e300:stop"], "--at"),
    (["--at", "5:stop"], "--duration-s"),
    (["--at", "1:stop:3"], "--at"),
    (["--at", "1:warp"], "--at"),
    (["--ambient-drift", "1:2garbage"], "--ambient-drift"),
    (["--seed", ""], "--seed"),
    (["--temp-degc", "inf"], "--temp-degc"),
    (["--duration-s", "1e12"], "--duration-s"),
    (["--fault-mask", "zz"], "--fault-mask"),
    (["--config", "wood"], "--config"),
    (["--chamber-fast-headroom", "0:1"], "--chamber-fast-headroom"),
    (["--out", "/proc/nope/x.csv"], "--out"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "names"), SIL_BAD)
def test_rig_sil_refuses(args: list[str], names: str) -> None:
    proc = run("rig_sil", "--duration-s", "2", *args)
    assert proc.returncode == EXIT_USAGE, proc.stderr
    one_line_error(proc, "rig_sil", names)


# The programs on the bus check every argument before they open the CAN channel (vcan9 need
# not exist: a refusal comes first).
CTRL_BAD = [
    (["--duration-s", "1e300"], "--duration-s"),
    (["--duration-s", "1e12"], "--duration-s"),
    (["--duration-s", "nan"], "--duration-s"),
    (["--duration-s", "0"], "--duration-s"),
    (["--status-s", "1e300"], "--status-s"),
    (["--rt-prio", "100"], "--rt-prio"),
    (["--rt-prio", "50.5"], "--rt-prio"),
    (["--rcvbuf", "-1"], "--rcvbuf"),
    (["--sensor-timeout-ms", "1"], "--sensor-timeout-ms"),
    (["--host-timeout-ms", "inf"], "--host-timeout-ms"),
    (["--fault-mask", "-1"], "--fault-mask"),
    (["--bogus"], "--bogus"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "names"), CTRL_BAD)
def test_rig_ctrl_refuses(args: list[str], names: str) -> None:
    proc = run("rig_ctrl", "-c", "vcan9", *args)
    assert proc.returncode == EXIT_USAGE, proc.stderr
    one_line_error(proc, "rig_ctrl", names)


PLANT_BAD = [
    (["--duration-s", "1e300"], "--duration-s"),
    (["--duration-s", "-1"], "--duration-s"),
    (["--seed", "1e3"], "--seed"),
    (["--seed", "-1"], "--seed"),
    (["--seed", "18446744073709551616"], "--seed"),  # 2^64: read as a double it passed
    (["--temp-degc", "150"], "--temp-degc"),
    (["--lockstep-timeout-ms", "0"], "--lockstep-timeout-ms"),
    (["--lost-after", "2.5"], "--lost-after"),
    (["--truth-every", "0"], "--truth-every"),
    (["--wait-controller-s", "1e300"], "--wait-controller-s"),
    (["--config", "wood"], "--config"),
    (["--params", "/nope.cfg"], "--params"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "names"), PLANT_BAD)
def test_plant_node_refuses(args: list[str], names: str) -> None:
    proc = run("hil_plant", "-c", "vcan9", "--config", "sma", "--mode", "lockstep", *args)
    assert proc.returncode == EXIT_USAGE, proc.stderr
    one_line_error(proc, "hil_plant", names)


@pytest.mark.parametrize(
    ("prog", "args"),
    [
        ("hil_plant_sim", ["--speed-hz", "1", "--duration-s", "0.05"]),
        ("hil_plant_sim", ["--dump-params"]),
        ("hil_plant_sma_modulus", ["--temps-degc", "30", "--amps-mm", "1", "--freqs-hz", "10"]),
        ("rig_sil", ["--duration-s", "0.05"]),
    ],
)
def test_a_write_that_fails_is_an_error(prog: str, args: list[str]) -> None:
    """--out /dev/full (and stdout on /dev/full): the program says so and exits 3."""
    proc = run(prog, *args, "--out", "/dev/full") if "--dump-params" not in args else None
    if proc is not None:
        assert proc.returncode == EXIT_RUNTIME, proc.stderr
        assert "/dev/full" in proc.stderr and "write failed" in proc.stderr
    with open("/dev/full", "w") as full:
        exe = BUILD / prog
        p2 = subprocess.run(
            [str(exe), *args], stdout=full, stderr=subprocess.PIPE, text=True, check=False
        )
    assert p2.returncode == EXIT_RUNTIME, p2.stderr
    assert "write failed" in p2.stderr


def test_modulus_loops_out_write_error() -> None:
    proc = run("hil_plant_sma_modulus", "--temps-degc", "30", "--amps-mm", "1", "--freqs-hz", "10",
               "--loops-out", "/dev/full")  # fmt: skip
    assert proc.returncode == EXIT_RUNTIME
    assert "--loops-out /dev/full" in proc.stderr


def test_linearise_in_range_is_finite() -> None:
    proc = run("hil_plant_sim", "--linearise", "--speed-hz", "50", "--config", "sma")
    assert proc.returncode == 0, proc.stderr
    rows = proc.stdout.splitlines()[1:]
    assert rows and all(math.isfinite(float(v)) for r in rows for v in r.split(","))


def test_sweep_edge_has_no_nan() -> None:
    """The shortest dwell and measurement still give finite amplitudes (no -nan rows)."""
    proc = run("hil_plant_sim", "--sweep-hz", "5:5.1:0.1", "--dwell-s", "0.001",
               "--measure-s", "0.001", "--settle-s", "0", "--step-ramp-s", "0")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rows = proc.stdout.splitlines()[1:]
    assert len(rows) == 2
    assert all(math.isfinite(float(v)) for r in rows for v in r.split(","))
