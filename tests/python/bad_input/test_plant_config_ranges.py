"""Plant config fields (issue 16): every field has a documented physical range
(hil_plant/README.md "Parameter ranges", the RANGES table of hil_plant/src/params.c) and a
value outside it, from a config file or --set, is one line naming the file, line and field,
exit 2, in every program that takes --params."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
BUILD = ROOT / "build"
PARAMS_C = ROOT / "hil_plant" / "src" / "params.c"
README = ROOT / "hil_plant" / "README.md"
EXIT_USAGE = 2


def c_ranges() -> dict[str, tuple[float, float]]:
    text = PARAMS_C.read_text()
    rows = re.findall(r'^    \{"(\w+)", ([-0-9.e+]+), ([-0-9.e+]+)\},', text, re.M)
    return {n: (float(a), float(b)) for n, a, b in rows}


def readme_ranges() -> dict[str, tuple[float, float]]:
    section = README.read_text().split("### Parameter ranges", 1)[1].split("\n#", 1)[0]
    rows = re.findall(r"^\| `(\w+)` \| [^|]* \| ([^|]+) \| ([^|]+) \|$", section, re.M)
    return {n: (float(a), float(b)) for n, a, b in rows}


def field_names() -> list[str]:
    return re.findall(r"^    P\((\w+),", PARAMS_C.read_text(), re.M)


RANGES = c_ranges()


def test_every_field_has_a_documented_range() -> None:
    assert list(RANGES) == field_names()
    assert readme_ranges() == RANGES
    for lo, hi in RANGES.values():
        assert lo < hi


def sim(*args: str) -> subprocess.CompletedProcess[str]:
    exe = BUILD / "hil_plant_sim"
    if not exe.exists():
        pytest.fail(f"{exe} not built")
    return subprocess.run(
        [str(exe), *args], capture_output=True, text=True, check=False, timeout=60
    )


def assert_one_line(proc: subprocess.CompletedProcess[str], prog: str, *names: str) -> None:
    assert proc.returncode == EXIT_USAGE, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"{prog}: ")
    for n in names:
        assert n in lines[0], lines[0]


@pytest.mark.parametrize("field", list(RANGES))
def test_a_field_above_its_range_is_refused(tmp_path: Path, field: str) -> None:
    lo, hi = RANGES[field]
    cfg = tmp_path / "bad.cfg"
    cfg.write_text(f"# too large\n{field} = {hi * 10 + 1:g}\n")
    proc = sim("--config", "sma", "--params", str(cfg), "--speed-hz", "1", "--duration-s", "0.01")
    assert_one_line(proc, "hil_plant_sim", f"{cfg}:2", field)
    below = lo - 1.0 - abs(lo) * 10
    proc = sim("--config", "steel", "--set", f"{field}={below:g}", "--speed-hz", "1")
    assert_one_line(proc, "hil_plant_sim", field)


@pytest.mark.parametrize(
    ("prog", "args"),
    [
        ("rig_sil", ["--duration-s", "0.01"]),
        ("hil_plant_sma_modulus", []),
        ("hil_plant", ["-c", "vcan0", "--config", "sma", "--mode", "lockstep"]),
    ],
)
def test_every_program_refuses_the_huge_mass(tmp_path: Path, prog: str, args: list[str]) -> None:
    """The case of issue 16: mass 1e300 ran and exited 3; now exit 2 naming the field. The
    plant node checks the parameters before it opens the CAN channel."""
    cfg = tmp_path / "mass.cfg"
    cfg.write_text("mr_kg = 1e300\n")
    proc = subprocess.run(
        [str(BUILD / prog), *args, "--params", str(cfg)],
        capture_output=True, text=True, check=False, timeout=60,
    )  # fmt: skip
    assert_one_line(proc, prog, f"{cfg}:1", "mr_kg", "outside")


def test_builtins_and_the_twin_configs_are_in_range() -> None:
    for config, cfg in (("sma", "sma_rig.cfg"), ("steel", "steel_rig.cfg")):
        path = ROOT / "hil_plant" / "configs" / cfg
        proc = sim("--config", config, "--params", str(path), "--dump-params")
        assert proc.returncode == 0, proc.stderr
