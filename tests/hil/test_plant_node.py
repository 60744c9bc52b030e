"""The plant node (build/hil_plant) on a real SocketCAN bus, driven by scripted traffic.

A scripted controller (tests/hil/drivers.py) answers the plant's frames so every frame on the
bus is known: the plant must follow good commands, publish its ground truth on LCM every
tick, reject and count every bad frame by reason without ever applying one, hold the last
command on lockstep timeouts and apply its safe state after --lost-after misses.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import lcm
import numpy as np
import protocol_check
import pytest
from hil_drivers import ScriptedController, reprotect
from rig_host import lcmtypes
from rig_host.hil.analysis import read_truth
from rig_host.hil.session import Rig

VOLTS = 4.0  # 2 A at standstill: below the 3 A drive limit, so applied == commanded


def start_plant(run_dir: Path, *plant_args: str, ticks: int) -> Rig:
    rig = Rig(
        run_dir,
        config="sma",
        mode="lockstep",
        duration_s=ticks / 1000.0,
        with_ctrl=False,
        with_bridge=False,
        plant_args=plant_args,
    )
    assert "plant" in rig.nodes, f"plant node not built: {rig.missing}"
    return rig


def good_answer(tick: int, c: ScriptedController) -> None:
    if tick % 10 == 0:
        c.heater(tick, 40.0, 60.0)
    c.motor(tick, VOLTS)


def finish(rig: Rig, ctl: ScriptedController) -> dict:
    rc = rig.wait("plant", 60)
    ctl.close()
    rig.stop()
    assert rc == 0, (rig.out / "plant.log").read_text()
    return rig.stats()


def test_plant_follows_commands_publishes_truth_and_sends_frames_in_order(run_dir: Path) -> None:
    """Also the one plant-side host command: CMD_RELEASE on LCM HOST_CMD sets the rotor tilt
    (release test); one beyond +/-5 deg is rejected and counted."""
    ticks = 600
    ctl = ScriptedController()
    rig = start_plant(run_dir, ticks=ticks).start()
    types = lcmtypes.rig()
    lc = lcm.LCM(rig.lcm_url)

    def release(alpha_deg: float) -> None:
        msg = types.host_command_t()
        msg.command = types.host_command_t.CMD_RELEASE
        msg.release_alpha_rad = np.radians(alpha_deg)
        lc.publish("HOST_CMD", msg.encode())

    def answer(tick: int, c: ScriptedController) -> None:
        if tick == 300:
            release(10.0)  # rejected
            release(1.0)
        good_answer(tick, c)

    seen = ctl.run(answer, ticks, timeout_s=30)
    stats = finish(rig, ctl)
    assert stats["releases"] == 1 and stats["release_rejected"] == 1, stats
    assert seen[-1] == ticks and seen == sorted(seen)
    assert stats["misses"] == 0 and stats["lost_events"] == 0
    assert stats["accepted_motor"] == ticks and stats["accepted_heater"] == ticks // 10
    assert stats["rxq_drops"] == 0
    rejected = sum(v for k, v in stats.items() if k.startswith("rej_"))
    assert rejected == 0, json.dumps(stats)

    tr = read_truth(rig.lcm_log)
    assert list(tr["tick"]) == list(range(ticks + 1)), "one PLANT_TRUTH per tick, none lost"
    after = tr["tick"] >= 2
    np.testing.assert_allclose(tr["motor_voltage_V"][after], VOLTS, atol=1e-3)
    np.testing.assert_allclose(tr["heater_duty_a"][tr["tick"] >= 2], 0.40, atol=1e-4)
    np.testing.assert_allclose(tr["heater_duty_b"][tr["tick"] >= 2], 0.60, atol=1e-4)
    after_release = (tr["tick"] > 300) & (tr["tick"] < 320)
    np.testing.assert_allclose(np.degrees(np.max(tr["alpha_rad"][after_release])), 1.0, atol=0.05)
    assert np.degrees(np.max(np.abs(tr["alpha_rad"][tr["tick"] < 300]))) < 0.5
    omega = tr["omega_rad_s"]
    assert omega[-1] > 1.0 and np.all(np.diff(omega[after]) >= -1e-9), "shaft spins up"
    np.testing.assert_allclose(tr["t_s"], (tr["tick"] + 1) * 1e-3, atol=1e-9)

    # Bus order per tick: THERMO (n%10==0) / STATUS (n%10==5), ACCEL, ENC_PROBE closes it.
    # The ENC_PROBE's 16-bit Tick names the tick its group closes; PLANT_ACCEL carries only
    # the tick's low 8 bits (firmware/rig.dbc).
    per_tick: dict[int, list[tuple[int, int]]] = defaultdict(list)
    group: list[tuple[int, int]] = []
    plant_ids = protocol_check.sender_ids("PLANT")
    for fr in protocol_check.read_candump(rig.can_log):
        if fr.can_id in plant_ids:
            assert protocol_check.crc_ok(fr.can_id, fr.data), fr
            sig = protocol_check.decode(fr.can_id, fr.data)
            assert sig is not None
            group.append((fr.can_id, int(sig["Tick"])))
            if fr.can_id == 0x110:
                per_tick[int(sig["Tick"])] = group
                group = []
    for n in range(1, ticks):
        head = [0x118] if n % 10 == 0 else [0x030] if n % 10 == 5 else []
        got = per_tick[n]
        assert [i for i, _ in got] == [*head, 0x111, 0x110], (n, got)
        assert [t for _, t in got] == [n] * len(head) + [n & 0xFF, n], (n, got)


def test_plant_rejects_and_counts_bad_frames_and_never_applies_them(run_dir: Path) -> None:
    """Out-of-range voltage and duty, frames for past and future ticks, wrong DLC, bad CRC,
    replayed alive counters: each kind injected a known number of times, each counted under
    its reason, none applied. (A NaN voltage cannot be put on the wire: the DBC field is a
    scaled int16; the node still checks the decoded value for finiteness.)"""
    ticks = 700
    injected: dict[str, int] = defaultdict(int)

    def answer(tick: int, c: ScriptedController) -> None:
        kind = ("range_v", "range_duty", "past", "future", "dlc", "crc", "repeat", None)[tick % 8]
        if tick < 20 or kind is None:
            good_answer(tick, c)
            return
        if kind == "range_v":
            can_id, data = c.encode("CTRL_MOTOR", Tick=tick, MotorVoltage=1.0, DriveEnable=1)
            raw = bytearray(data)
            raw[4:6] = (30000).to_bytes(2, "little", signed=True)  # 30 V > 24 V
            c.raw(can_id, reprotect(can_id, bytes(raw)))
            injected["rej_range"] += 1
        elif kind == "range_duty":
            can_id, data = c.encode("CTRL_HEATER", Tick=tick, DutyA=10.0, DutyB=10.0)
            raw = bytearray(data)
            raw[4:6] = (10001).to_bytes(2, "little")  # 100.01 %
            c.raw(can_id, reprotect(can_id, bytes(raw)))
            injected["rej_range"] += 1
        elif kind == "past":
            c.motor(tick - 1, 20.0)
            injected["rej_past"] += 1
        elif kind == "future":
            c.motor(tick + 1, 20.0)
            injected["rej_future"] += 1
        elif kind == "dlc":
            can_id, data = c.encode("CTRL_MOTOR", Tick=tick, MotorVoltage=20.0, DriveEnable=1)
            c.raw(can_id, data[:6], dlc=6)
            injected["rej_dlc"] += 1
        elif kind == "crc":
            can_id, data = c.encode("CTRL_MOTOR", Tick=tick, MotorVoltage=20.0, DriveEnable=1)
            c.raw(can_id, bytes([data[0] ^ 0xFF]) + data[1:])
            injected["rej_crc"] += 1
        elif kind == "repeat":
            assert c.last_motor is not None
            c.raw(*c.last_motor)  # the previous good frame again: same alive counter
            injected["rej_repeat"] += 1
        good_answer(tick, c)

    ctl = ScriptedController()
    rig = start_plant(run_dir, ticks=ticks).start()
    ctl.run(answer, ticks, timeout_s=30)
    stats = finish(rig, ctl)
    for key in ("rej_range", "rej_past", "rej_future", "rej_dlc", "rej_crc", "rej_repeat"):
        assert stats[key] == injected[key], (key, stats[key], injected[key])
    assert stats["rej_unknown"] == 0
    assert stats["accepted_motor"] == ticks and stats["misses"] == 0

    tr = read_truth(rig.lcm_log)
    after = tr["tick"] >= 2
    np.testing.assert_allclose(tr["motor_voltage_V"][after], VOLTS, atol=1e-3)
    np.testing.assert_allclose(tr["heater_duty_a"][after], 0.40, atol=1e-4)
    assert tr["rx_rejected"][-1] == sum(injected.values())


def test_lockstep_timeout_holds_command_then_safe_state_then_recovers(run_dir: Path) -> None:
    """Silence for ticks 200..211 with --lost-after 3: ticks 200 and 201 are held misses, the
    third miss applies the safe state (0 V, heaters off); the first answer after the silence
    restores the motor command, the heaters only with the next heater frame. The timeout is
    long (400 ms) so a slow answer of the scripted driver is never taken for silence."""
    ticks, quiet = 300, range(200, 212)

    def answer(tick: int, c: ScriptedController) -> None:
        if tick not in quiet:
            good_answer(tick, c)

    ctl = ScriptedController()
    rig = start_plant(
        run_dir, "--lockstep-timeout-ms", "400", "--lost-after", "3", ticks=ticks
    ).start()
    ctl.run(answer, ticks, timeout_s=30)
    stats = finish(rig, ctl)
    assert stats["misses"] == len(quiet)
    assert stats["lost_events"] == 1
    assert stats["safe_ticks"] == len(quiet) - 2

    tr = read_truth(rig.lcm_log)
    by_tick = {int(t): i for i, t in enumerate(tr["tick"])}

    def volts(t: int) -> float:
        return float(tr["motor_voltage_V"][by_tick[t]])

    def duty(t: int) -> float:
        return float(tr["heater_duty_a"][by_tick[t]])

    # truth of tick t shows the command decided at the end of tick t-1
    assert volts(200) == pytest.approx(VOLTS, abs=1e-3)
    assert volts(201) == pytest.approx(VOLTS, abs=1e-3)  # miss 1: held
    assert volts(202) == pytest.approx(VOLTS, abs=1e-3)  # miss 2: held
    for t in range(203, 213):  # miss 3 .. 12: safe state
        assert volts(t) == 0.0 and duty(t) == 0.0, t
    assert volts(213) == pytest.approx(VOLTS, abs=1e-3)  # answer to tick 212
    assert duty(213) == 0.0  # heaters wait for the next CTRL_HEATER (tick 220)
    assert duty(221) == pytest.approx(0.40, abs=1e-4)
    assert int(tr["lockstep_misses"][-1]) == len(quiet)
