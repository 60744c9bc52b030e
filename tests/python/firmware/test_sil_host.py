"""The host command path in closed loop (rig_sil with its simulated host): a host that goes
silent in RUN is HOST_LOST, the rotor ramps to a stop at the calibrated rate with the drive on
(not a free-wheel), then FAULT; the clear is refused while the host is silent and taken once
it is back. A host restart (a new Session) is followed; two live Sessions are HOST_SESSION."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rig_host.dbc_enums import CtrlFBit, CtrlState
from test_sil import run_sil, window

HOST_TIMEOUT_S = 0.3  # ctrl_calib_t.host_timeout_us
HOST_LOST_RATE_HZ_S = 5.0  # ctrl_calib_t.host_lost_stop_rate_hz_s
HEARTBEAT_S = 0.1


def test_host_lost_in_run_ramps_to_a_stop(tmp_path: Path) -> None:
    silent_s = 6.0
    d = run_sil(
        tmp_path,
        "host_lost",
        "--duration-s", "12", "--rate-hz", "1000",
        "--at", "0.5:run:20:5", "--at", f"{silent_s}:host-silent",
        "--at", "11:clear",
    )  # fmt: skip
    lost = (d["faults"].astype(np.int64) & int(CtrlFBit.HOST_LOST)) != 0
    assert not np.any(lost[d["t_s"] < silent_s])
    t_lost = float(d["t_s"][np.argmax(lost)])
    # the last heartbeat is the one at or before the silence (every 100 ms from 1 ms on)
    last_hb = np.floor((silent_s - 0.001) / HEARTBEAT_S) * HEARTBEAT_S + 0.001
    react_s = t_lost - last_hb
    print(f"HOST_LOST {1000 * react_s:.0f} ms after the last heartbeat")
    assert HOST_TIMEOUT_S < react_s <= HOST_TIMEOUT_S + 0.002
    # a controlled ramp (STOP, drive on) at the calibrated rate, never faster than commanded
    ramp = window(d, t_lost + 0.05, t_lost + 3.0)
    assert np.all(d["state"][ramp] == int(CtrlState.STOP))
    slope = np.polyfit(d["t_s"][ramp], d["speed_ref_hz"][ramp], 1)[0]
    assert slope == pytest.approx(-HOST_LOST_RATE_HZ_S, rel=1e-3)
    assert np.max(d["speed_hz"][d["t_s"] > t_lost]) <= 20.1
    # at rest: FAULT, 0 V; the clear at 11 s is refused (the host is still silent)
    at_rest = d["t_s"] > t_lost + 20.0 / HOST_LOST_RATE_HZ_S + 0.3
    assert np.all(d["state"][at_rest] == int(CtrlState.FAULT))
    assert np.all(d["motor_voltage_V"][at_rest] == 0.0)
    t_fault = float(d["t_s"][np.argmax(d["state"] == int(CtrlState.FAULT))])
    print(f"at rest and FAULT {t_fault - t_lost:.2f} s after HOST_LOST (from 20 Hz)")


def test_clear_is_taken_once_the_host_is_back(tmp_path: Path) -> None:
    d = run_sil(
        tmp_path,
        "host_back",
        "--duration-s", "6", "--rate-hz", "100",
        "--at", "0.5:run:5:5", "--at", "1.5:host-silent", "--at", "4:host-back",
        "--at", "4.5:clear",
    )  # fmt: skip
    assert int(d["state"][-1]) == int(CtrlState.IDLE)
    assert int(d["faults"][-1]) == 0


def test_a_host_restart_is_followed_and_no_fault(tmp_path: Path) -> None:
    # the host restarts (new Session, counters from 0) while the rotor runs: its next
    # command is taken, and no fault or warning is raised
    d = run_sil(
        tmp_path,
        "host_restart",
        "--duration-s", "4", "--rate-hz", "100",
        "--at", "0.5:run:5:5", "--at", "2:host-restart", "--at", "2.5:speed:8:5",
    )  # fmt: skip
    assert (
        int(np.bitwise_or.reduce(d["faults"].astype(np.int64) | d["warnings"].astype(np.int64)))
        == 0
    )
    assert int(d["state"][-1]) == int(CtrlState.RUN)
    assert float(d["speed_target_hz"][-1]) == pytest.approx(8.0)


def test_a_second_host_session_is_a_fault(tmp_path: Path) -> None:
    # a second heartbeat source with its own Session (a forger) from 2 s: its first
    # heartbeat (2.051 s) looks like a restart, the first host's next one (2.101 s) makes
    # two live sessions: HOST_SESSION, FAULT; the clear is refused while both send
    d = run_sil(
        tmp_path,
        "host_second",
        "--duration-s", "4", "--rate-hz", "1000",
        "--at", "0.5:run:5:5", "--at", "2:host-second", "--at", "3:clear",
    )  # fmt: skip
    bit = (d["faults"].astype(np.int64) & int(CtrlFBit.HOST_SESSION)) != 0
    assert not np.any(bit[d["t_s"] < 2.1])
    t_det = float(d["t_s"][np.argmax(bit)])
    assert t_det == pytest.approx(2.102, abs=0.0015)
    assert np.all(d["state"][d["t_s"] >= t_det] == int(CtrlState.FAULT))
    assert np.all(d["motor_voltage_V"][d["t_s"] >= t_det] == 0.0)
