"""rig_ctrl on real SocketCAN: boots the rig environment once (rig_host.hil.environment: host
vcan when the kernel has it, else the HIL VM) and runs tests/python/firmware/vcan_rig_ctrl.py
there."""

from __future__ import annotations

from pathlib import Path

import pytest
from rig_host.hil import environment as harness

ROOT = Path(__file__).resolve().parents[3]


def test_rig_ctrl_on_vcan() -> None:
    if harness.inside_rig():
        pytest.skip("already inside the rig: run vcan_rig_ctrl.py directly")
    if not (ROOT / "build" / "rig_ctrl").exists():
        pytest.fail("build/rig_ctrl not built")
    result = harness.run(
        [".venv/bin/python", "tests/python/firmware/vcan_rig_ctrl.py"],
        run_dir=harness.new_run_dir("fw-rig-ctrl-vcan"),
        timeout_s=300.0,
    )
    log = result.console_log.read_text(errors="replace")
    print(log[-6000:])
    assert result.returncode == 0, log[-3000:]
