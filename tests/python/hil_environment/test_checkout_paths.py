"""A project checked out under /tmp runs over the bus like any other (issue 14).

The HIL VM mounts the project folder at its host path and gives the guest its own tmpfs on
/tmp; a checkout under /tmp used to be hidden by that tmpfs ("HIL VM did not boot: wrote no
exit status"). Here a copy of the parts the rig environment needs (scripts/vm, the host
tools' sources, lcm_types) is made under /tmp, with the VM kernel cache of this checkout
linked in, and the rig environment is started from that copy: inside, a frame sent on vcan0
must come back through candump into a file of the copied project.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from rig_host.hil import environment

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture
def tmp_checkout() -> Iterator[Path]:
    base = Path(tempfile.mkdtemp(prefix="rig-checkout-", dir="/tmp"))
    copy = base / "project"
    copy.mkdir()
    for part in ("scripts/vm", "host_tools/src", "lcm_types"):
        shutil.copytree(ROOT / part, copy / part, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / ".cache").symlink_to(ROOT / ".cache")  # the VM kernel and initramfs
    try:
        yield copy
    finally:
        shutil.rmtree(base, ignore_errors=True)


def test_a_checkout_under_tmp_runs_commands_over_the_bus(tmp_checkout: Path) -> None:
    if environment.inside_rig():
        pytest.skip("boots its own rig environment: run from the host")
    assert str(tmp_checkout).startswith("/tmp/")
    job = "candump -L -n 1 vcan0 > bus.txt & sleep 2; cansend vcan0 123#C0FFEE; wait; cat bus.txt"
    code = (
        "import sys; from rig_host.hil import environment as e; "
        f"r = e.run(['sh', '-c', {job!r}], backend='auto', timeout_s=600); "
        "print('backend', r.backend, 'root', e.project_root()); sys.exit(r.returncode)"
    )
    env = dict(os.environ, PYTHONPATH=str(tmp_checkout / "host_tools" / "src"))
    env.pop("HIL_BACKEND", None)
    proc = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_checkout,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    print(proc.stdout[-2000:], proc.stderr[-3000:])
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"root {tmp_checkout}" in proc.stdout, "the rig environment ran from another checkout"
    got = (tmp_checkout / "bus.txt").read_text().split()
    assert got[1:] == ["vcan0", "123#C0FFEE"], got
