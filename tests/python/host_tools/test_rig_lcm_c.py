"""C and Python generated from lcm_types/ agree byte for byte on the same values."""

from __future__ import annotations

import subprocess
from pathlib import Path

from rig_host import lcmtypes

ROOT = Path(__file__).resolve().parents[3]
VECTORS = ROOT / "build" / "tests" / "lcm_types" / "lcm_vectors"


def python_vectors() -> dict[str, str]:
    r = lcmtypes.rig()
    m = r.plant_truth_t()
    m.utime_us, m.tick, m.t_s = 1700000000123456, 4242, 4.242
    m.theta_rad, m.omega_rad_s = 12.5, -3.25
    m.alpha_rad, m.beta_rad, m.x_m, m.y_m = 1e-3, -2e-3, 1.5e-5, -2.5e-5
    m.motor_current_A = 0.75
    m.spring_force_N = [1.0 + i for i in range(4)]
    m.spring_temp_degc = [30.0 + i for i in range(4)]
    m.magnet_temp_degc, m.contact, m.contact_force_N = 29.5, True, 12.0
    m.lockstep_misses, m.rx_rejected = 7, 3
    c = r.host_command_t()
    c.utime_us, c.seq, c.command = 42, 9, r.host_command_t.CMD_SETPOINT
    c.chamber_a_enable, c.chamber_a_setpoint_degc, c.chamber_b_setpoint_degc = True, 30.0, 70.0
    return {"plant_truth_t": m.encode().hex(), "host_command_t": c.encode().hex()}


def test_c_and_python_encodings_are_identical():
    assert VECTORS.exists(), f"{VECTORS} not built (make {VECTORS.relative_to(ROOT)})"
    proc = subprocess.run([str(VECTORS)], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stderr
    c_out = dict(line.split(" ", 1) for line in proc.stdout.strip().splitlines())
    assert c_out == python_vectors()
