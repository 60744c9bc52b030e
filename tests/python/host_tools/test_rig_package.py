"""rig-host installed outside the checkout: a wheel built from host_tools/ alone carries the
DBC, the .lcm sources and the generated LCM types (`import rig`) and DBC enumerations, and
`rig` works from a folder outside the tree without --dbc and without sys.path edits.

The wheel goes into a new venv in a temporary folder. Its third-party dependencies come
from the checkout's venv through one path entry (so the test needs no network and installs
nothing into the checkout); that entry is a plain folder, so the checkout's own editable
rig_host and its `rig_lcm_types.pth` are not seen there, which the test checks.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


def run(cmd: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("pkg")
    wheels = tmp / "wheels"
    built = run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "--disable-pip-version-check",
            str(ROOT / "host_tools"),
            "-w",
            str(wheels),
        ],
        cwd=tmp,
    )
    assert built.returncode == 0, built.stderr
    (wheel,) = wheels.glob("rig_host-*.whl")
    env_dir = tmp / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    pip = [sys.executable, "-m", "pip", "--python", str(py), "--disable-pip-version-check"]
    got = run([*pip, "install", "-q", "--no-deps", "--no-index", str(wheel)], cwd=tmp)
    assert got.returncode == 0, got.stderr
    site = run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp)
    deps = Path(sysconfig.get_paths()["purelib"])  # this (the checkout's) venv
    (Path(site.stdout.strip()) / "checkout_deps.pth").write_text(f"{deps}\n")
    return env_dir


def test_the_wheel_carries_types_dbc_and_enums_and_imports_them_outside_the_tree(
    installed, tmp_path
):
    py = installed / "bin" / "python"
    probe = (
        "import json, rig, rig_host, rig_dbc_enums\n"
        "from rig_host import lcmtypes, protocol, dbc_enums\n"
        "print(json.dumps({'rig': rig.__file__, 'rig_host': rig_host.__file__,\n"
        "  'dbc': str(protocol.default_dbc()), 'root': str(lcmtypes.repo_root()),\n"
        "  'types': len(lcmtypes.by_fingerprint()), 'lcm': len(lcmtypes.lcm_sources()),\n"
        "  'state': dbc_enums.state_name(2)}))\n"
    )
    got = run([str(py), "-c", probe], cwd=tmp_path)
    assert got.returncode == 0, got.stderr
    info = json.loads(got.stdout)
    for key in ("rig", "rig_host", "dbc"):
        assert Path(info[key]).is_relative_to(installed), (key, info)
    assert info["root"] == "None"  # not the checkout
    assert info["types"] == len(lcmtypes_names()) and info["lcm"] == len(lcmtypes_names())
    assert info["state"] == "RUN"
    version = run([str(installed / "bin" / "rig"), "--version"], cwd=tmp_path)
    assert version.returncode == 0 and version.stdout.startswith("rig 0.1.0 ("), version
    assert str(installed) in version.stdout


def lcmtypes_names() -> list[Path]:
    return sorted((ROOT / "lcm_types").glob("*.lcm"))


def test_installed_rig_analyses_an_lcm_log_exports_and_checks_without_a_dbc_option(
    installed, tmp_path
):
    py = installed / "bin" / "python"
    rig = installed / "bin" / "rig"
    make_log = (
        "import math, sys, rig\n"
        "from rig_host.logio import write_lcm_log\n"
        "def ev():\n"
        "    for i in range(8000):\n"
        "        m = rig.plant_truth_t(); m.utime_us = 10**15 + 1000 * i; m.tick = i\n"
        "        m.t_s = i * 1e-3; m.omega_rad_s = 2 * math.pi * 0.8 * m.t_s\n"
        "        m.theta_rad = 2 * math.pi * 0.4 * m.t_s ** 2\n"
        "        m.alpha_rad = 1e-4 * math.cos(m.theta_rad)\n"
        "        yield m.utime_us, 'PLANT_TRUTH', m.encode()\n"
        "write_lcm_log(sys.argv[1], ev())\n"
    )
    log = tmp_path / "run.lcmlog"
    made = run([str(py), "-c", make_log, str(log)], cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    got = run([str(rig), "analyze", str(log), "--out", str(tmp_path / "a")], cwd=tmp_path)
    assert got.returncode == 0, got.stderr
    assert "corrupt" not in got.stderr and (tmp_path / "a" / "analysis.json").exists()
    exp = run([str(rig), "export", str(log), "--to", "mcap"], cwd=tmp_path)
    assert exp.returncode == 0, exp.stderr
    assert (tmp_path / "run.mcap").stat().st_size > 100_000
    # a CAN log written by the installed package's own DBC, checked with it
    can_log = tmp_path / "can.log"
    write = (
        "import can, sys\n"
        "from rig_host import protocol\n"
        "db = protocol.load_dbc()\n"
        "with can.Logger(sys.argv[1]) as log:\n"
        "    for i in range(100):\n"
        "        cid, data = protocol.encode(db, 'CTRL_TELEM_TIMING', {}, i % 16)\n"
        "        log.on_message_received(can.Message(timestamp=0.1 * i, arbitration_id=cid,\n"
        "            data=data, is_extended_id=False))\n"
    )
    assert run([str(py), "-c", write, str(can_log)], cwd=tmp_path).returncode == 0
    chk = run([str(rig), "check-can", str(can_log)], cwd=tmp_path)
    assert chk.returncode == 0, chk.stdout + chk.stderr
    assert "100 frames: no findings" in chk.stdout


def test_installed_rig_bridge_runs_without_a_dbc_option(installed, tmp_path):
    rig = installed / "bin" / "rig"
    got = run(
        [
            str(rig),
            "bridge",
            "-i",
            "virtual",
            "-c",
            "pkgtest",
            "--lcm-url",
            "memq://",
            "--duration-s",
            "0.3",
            "--nice",
            "0",
        ],
        cwd=tmp_path,
        timeout=60,
    )
    assert got.returncode == 0, got.stderr
    assert '"can_rx_frames": 0' in got.stderr
