"""The desktop path: the `host` backend (a private network namespace with its own vcan0,
vcan1 and loopback), run inside the VM, whose kernel has CAN as a desktop's does.

A whole rig session (loggers, controller, plant node, bridge, a scenario on the plant's
clock) runs through that backend. It must complete with every node healthy and its logs
written, and stay inside its namespace: nothing of it appears on the VM's own vcan0 or on
the VM's loopback LCM port.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import lcm
import pytest
from rig_host.hil import analysis as ha
from rig_host.hil import environment
from rig_host.hil.session import SessionSpec, lcm_url_for, write_specs

SCENARIO = """\
name = "host backend check: clear, set-points, a slow start"
[[step]]
kind = "clear_faults"
[[step]]
kind = "setpoint"
degc = 30.0
[[step]]
kind = "ramp"
to_hz = 2.0
duration_s = 1.0
[[step]]
kind = "dwell"
duration_s = 1.0
"""


def test_host_backend_runs_a_session_in_its_own_namespace(run_dir: Path) -> None:
    if environment.inside_rig() != "vm":
        pytest.skip("the host backend is checked inside the VM (this kernel's own vcan0 is used)")
    assert environment.choose_backend("host") == "host"
    scenario = run_dir / "check.toml"
    scenario.write_text(SCENARIO)
    session_dir = run_dir / "session"
    spec = SessionSpec(
        out_dir=str(session_dir), config="sma", temp_degc=30.0, scenario=str(scenario)
    )
    write_specs(run_dir / "sessions.json", [spec])
    status = run_dir / "status.json"

    # The VM's own bus and LCM port, watched while the session runs in the namespace.
    outside_can = subprocess.Popen(
        ["candump", "-L", "vcan0"], stdout=(run_dir / "outside_can.log").open("w")
    )
    lc = lcm.LCM(lcm_url_for("vcan0"))
    outside_lcm: list[str] = []
    sub = lc.subscribe(".*", lambda channel, data: outside_lcm.append(channel))
    try:
        res = environment.run(
            [
                sys.executable,
                "-m",
                "rig_host.hil.inside",
                str(run_dir / "sessions.json"),
                str(status),
            ],
            run_dir=run_dir / "host-backend",
            backend="host",
            timeout_s=900,
        )
        while lc.handle_timeout(0) > 0:
            pass
    finally:
        lc.unsubscribe(sub)
        outside_can.terminate()
        outside_can.wait(10)
    console = res.console_log.read_text(errors="replace")
    print(console[-3000:])
    assert res.backend == "host"
    assert res.returncode == 0, console[-3000:]
    assert json.loads(status.read_text()) == [0]
    rig = json.loads((session_dir / "rig.json").read_text())
    assert not rig["missing"], rig["missing"]
    assert all(n["returncode"] in (0, -2, 130) for n in rig["nodes"].values()), rig["nodes"]
    assert json.loads((session_dir / "run.json").read_text())["completed"] is True
    tr = ha.read_truth(session_dir / "run.lcmlog")
    assert len(tr) > 2000, "the plant ran for the scenario's 2 simulated seconds"
    can_log = ha.read_can(session_dir / "can.log")
    assert len(can_log.t) > 4000, "the session's bus carried the rig's frames"
    assert (run_dir / "outside_can.log").read_text() == "", "frames leaked to the VM's vcan0"
    assert outside_lcm == [], f"LCM leaked to the VM's loopback: {sorted(set(outside_lcm))}"
