"""The CAN<->LCM bridge (`rig bridge`, the real process) on vcan0 and LCM udpm on loopback.

The same checks as tests/python/host_tools/test_rig_bridge.py on python-can's virtual bus,
here on SocketCAN through the rig session: a node sends protected DBC frames (and a few bad
ones), the host publishes a command on LCM; candump and the LCM logger of the session record
both sides. Per frame name the LCM log holds exactly as many CAN.<name> messages as the CAN
log has frames, the bridge's exit counters equal the CAN log, and nothing is left unread.
Its alive-counter verdicts are judged against the bus itself: the repeats and skips that
candump's log shows (a sender that a busy host moves between CPUs can have frames delivered
out of order, to every receiver alike), never against an idle host's zero.
"""

from __future__ import annotations

import itertools
import json
import time
from pathlib import Path

import can
import lcm
import protocol_check
from rig_host import lcmtypes, protocol
from rig_host.hil.session import Rig
from rig_host.logio import read_lcm_log

# Its own port: no other rig on the bus, no other logger hears these messages.
LCM_URL = "udpm://239.255.76.67:7695?ttl=0&recv_buf_size=16777216"
TICKS = 400


def can_log_counts(path: Path) -> dict[int, int]:
    counts: dict[int, int] = {}
    for m in can.LogReader(str(path)):
        counts[m.arbitration_id] = counts.get(m.arbitration_id, 0) + 1
    return counts


def test_bridge_counts_match_the_can_log_on_vcan(run_dir: Path) -> None:
    db = protocol.load_dbc()
    rig = Rig(
        run_dir,
        with_ctrl=False,
        with_plant=False,
        with_bridge=True,
        lcm_url=LCM_URL,
    )
    assert "bridge" in rig.nodes, f"bridge not available: {rig.missing}"
    bus = can.Bus(interface="socketcan", channel="vcan0")
    alive: dict[str, int] = {}

    def send(name: str, **signals: float) -> None:
        a = alive.get(name, 0)
        can_id, data = protocol.encode(db, name, signals, a)
        alive[name] = (a + 1) % 16
        bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))

    with rig:
        for tick in range(TICKS):
            enc = (tick * 70) % 4096
            send("PLANT_ENC_PROBE", EncoderCount=enc, Tick=tick, ProbeX=30.0, ProbeY=-12.5)
            send("PLANT_ACCEL", Tick=tick & 0xFF, AccelX=0.5, AccelY=-0.25)
            send("CTRL_MOTOR", DriveEnable=1, Tick=tick, MotorVoltage=2.5)
            if tick % 10 == 0:
                send("PLANT_THERMO", Tick=tick, TempA=30.0, TempB=70.5)
            if tick % 4 == 0:
                time.sleep(0.004)  # ~1.5k frames/s: a steady stream, not one burst
        accel_id = db.get_message_by_name("PLANT_ACCEL").frame_id
        bus.send(can.Message(arbitration_id=accel_id, data=bytes(8), is_extended_id=False))
        bus.send(can.Message(arbitration_id=0x7F0, data=bytes(8), is_extended_id=False))
        H = lcmtypes.rig().host_command_t
        cmd = H()
        cmd.command = H.CMD_STOP
        lcm.LCM(LCM_URL).publish("HOST_CMD", cmd.encode())
        time.sleep(2.0)  # the command's way out; a backlog is drained at the stop
    bus.shutdown()

    stats = json.loads((run_dir / "bridge.log").read_text().strip().splitlines()[-1])
    can_counts = can_log_counts(rig.can_log)
    log = read_lcm_log(rig.lcm_log)
    assert not log.issues, log.issues
    lcm_counts = log.channels()
    host_cmd_id = db.get_message_by_name("HOST_CMD").frame_id
    # the bridge's own frames (the command, its 10 Hz HOST_HEARTBEAT) are on the bus, not
    # bridged back
    heartbeat_id = db.get_message_by_name("HOST_HEARTBEAT").frame_id
    own_ids = (host_cmd_id, heartbeat_id)
    heartbeats = can_counts.get(heartbeat_id, 0)

    sent = {
        "PLANT_ENC_PROBE": TICKS,
        "PLANT_ACCEL": TICKS + 1,
        "CTRL_MOTOR": TICKS,
        "PLANT_THERMO": TICKS // 10,
    }
    for name, n in sent.items():
        assert can_counts.get(db.get_message_by_name(name).frame_id) == n, name
    for msg in db.messages:
        if msg.frame_id in own_ids:
            continue
        want = can_counts.get(msg.frame_id, 0) - (1 if msg.name == "PLANT_ACCEL" else 0)
        assert lcm_counts.get(f"CAN.{msg.name}", 0) == want, msg.name
    assert can_counts.get(host_cmd_id) == 1, "the LCM command did not reach the bus"
    assert lcm_counts.get("HOST_CMD") == 1

    # the heartbeat at the DBC's period over the bridge's run (> 2 s): the typical interval
    # is the period (a stall in the guest delays one beat, not the schedule after it)
    period_s = db.get_message_by_name("HOST_HEARTBEAT").cycle_time / 1000.0
    beat_t = [f.t_s for f in protocol_check.read_candump(rig.can_log) if f.can_id == heartbeat_id]
    assert heartbeats >= 20 and len(beat_t) == heartbeats, heartbeats
    gaps_s = sorted(b - a for a, b in itertools.pairwise(beat_t))
    assert abs(gaps_s[len(gaps_s) // 2] / period_s - 1) <= 0.05, gaps_s
    received = sum(can_counts.values()) - 1 - heartbeats  # all but the bridge's own frames
    assert stats["can_rx_frames"] == received, stats
    assert stats["can_tx_frames"] == 1 + heartbeats and stats["lcm_commands"] == 1, stats
    assert (stats["crc_errors"], stats["unknown_frames"]) == (1, 1), stats
    bus_frames = [f for f in protocol_check.read_candump(rig.can_log) if f.can_id not in own_ids]
    bus_repeated, bus_skipped = protocol_check.alive_errors(bus_frames)
    print(
        f"alive counters: bridge {stats['counter_errors']} repeated, {stats['counter_skips']} "
        f"skipped; bound applied: the bus's own, from candump: {bus_repeated} repeated, "
        f"{bus_skipped} skipped"
    )
    assert stats["decode_errors"] == 0, stats
    assert (stats["counter_errors"], stats["counter_skips"]) == (bus_repeated, bus_skipped)
    assert stats["kernel_drops"] == stats["lcm_queue_overflows"] == 0, stats
    assert stats["unread_at_exit"] == 0, stats
    print(
        f"bridge on vcan0: {received} frames in the CAN log, {stats['can_rx_frames']} bridged "
        f"({stats['drained_at_exit']} after the stop request), {stats['lcm_published']} LCM "
        "messages published"
    )
