"""The CAN<->LCM bridge on python-can's virtual bus and LCM memq:// (no network at all)."""

from __future__ import annotations

import itertools
import uuid
from pathlib import Path

import can
import lcm
import pytest
from rig_host import lcmtypes, protocol
from rig_host.bridge import Bridge
from rig_host.logio import decode_channel, read_lcm_log, write_lcm_log


class Node:
    """A fake plant/controller: sends protected DBC frames with its own alive counters."""

    def __init__(self, bus: can.BusABC, db) -> None:
        self.bus, self.db = bus, db
        self.alive: dict[str, int] = {}

    def send(self, name: str, **signals: float) -> can.Message:
        a = self.alive.get(name, 0)
        can_id, data = protocol.encode(self.db, name, signals, a)
        self.alive[name] = (a + 1) % 16
        msg = can.Message(arbitration_id=can_id, data=data, is_extended_id=False)
        self.bus.send(msg)
        return msg

    def raw(self, can_id: int, data: bytes) -> None:
        self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))


@pytest.fixture
def rig_bus():
    channel = f"rig-test-{uuid.uuid4().hex}"
    opened: list[can.BusABC] = []

    def open_() -> can.BusABC:
        b = can.Bus(interface="virtual", channel=channel)
        opened.append(b)
        return b

    yield open_
    for b in opened:
        b.shutdown()


def drain(bridge: Bridge) -> None:
    for _ in range(50):
        if bridge.step(timeout_s=0.01) == 0:
            break


def test_frames_become_lcm_messages_and_counts_match_can_log(rig_bus, tmp_path: Path):
    db = protocol.load_dbc()
    node = Node(rig_bus(), db)
    logger_bus = rig_bus()
    can_log_path = tmp_path / "can.log"
    writer = can.Logger(str(can_log_path))
    lc = lcm.LCM("memq://")
    events: list[tuple[int, str, bytes]] = []
    lc.subscribe(".*", lambda ch, data: events.append((len(events), ch, data)))
    bridge = Bridge(rig_bus(), lc, db)

    for tick in range(300):
        node.send(
            "PLANT_ENC_PROBE", EncoderCount=(tick * 70) % 4096, Tick=tick, ProbeX=30.0, ProbeY=-12.5
        )
        node.send("PLANT_ACCEL", Tick=tick & 0xFF, AccelX=0.5, AccelY=-0.25)
        if tick % 10 == 0:
            node.send("PLANT_THERMO", Tick=tick, TempA=30.0, TempB=70.5)
            node.send(
                "CTRL_TELEM_SPEED",
                State=2,
                SpeedEst=tick * 0.01,
                SpeedRef=tick * 0.01,
                MotorVoltage=3.0,
            )
        node.send("CTRL_MOTOR", DriveEnable=1, Tick=tick, MotorVoltage=2.5)
        while (m := logger_bus.recv(timeout=0)) is not None:
            writer.on_message_received(m)
        bridge.step(timeout_s=0.0)
    drain(bridge)
    while (m := logger_bus.recv(timeout=0.01)) is not None:
        writer.on_message_received(m)
    writer.stop()

    can_counts: dict[int, int] = {}
    for m in can.LogReader(str(can_log_path)):
        can_counts[m.arbitration_id] = can_counts.get(m.arbitration_id, 0) + 1
    lcm_counts: dict[str, int] = {}
    for _, ch, _ in events:
        lcm_counts[ch] = lcm_counts.get(ch, 0) + 1
    # the bridge's own frames (its 10 Hz HOST_HEARTBEAT) are on the bus, not bridged back
    heartbeats = can_counts.pop(db.get_message_by_name("HOST_HEARTBEAT").frame_id, 0)
    assert heartbeats >= 1
    for msg in db.messages:
        assert lcm_counts.get(f"CAN.{msg.name}", 0) == can_counts.get(msg.frame_id, 0), msg.name
    assert sum(can_counts.values()) == 300 * 3 + 30 * 2
    assert lcm_counts["SENSORS"] == 300 * 2 + 30
    assert lcm_counts["ACTUATORS"] == 300
    assert lcm_counts["CTRL_TELEMETRY"] == 30
    s = bridge.stats
    assert s.can_rx_frames == sum(can_counts.values())
    assert s.crc_errors == s.counter_errors == s.unknown_frames == s.decode_errors == 0
    assert s.counter_skips == 0

    # The typed values are the physical ones; the encoder count is extended past 4096.
    log_path = tmp_path / "run.lcmlog"
    write_lcm_log(log_path, ((i, ch, d) for i, ch, d in events))
    log = read_lcm_log(log_path)
    assert not log.issues and len(log.events) == len(events)
    sens, _ = decode_channel(log, "SENSORS")
    enc = sens.get("encoder_count")[sens.get("updated") == 1]
    assert enc[-1] == 299 * 70  # 20930 counts: wrapped five times on the wire
    assert sens.get("probe_alpha_rad")[-1] == pytest.approx(30e-6 / 0.03)
    assert sens.get("tc_b_degc")[-1] == pytest.approx(70.5)
    act, _ = decode_channel(log, "ACTUATORS")
    assert act.get("motor_voltage_V")[-1] == pytest.approx(2.5)


def node_and_bridge(rig_bus, channels: str = ".*"):
    """A sending node and a bridge on one virtual bus, LCM memq://; the channel names the
    bridge publishes (matching `channels`) collect in the returned list."""
    db = protocol.load_dbc()
    node = Node(rig_bus(), db)
    lc = lcm.LCM("memq://")
    got: list[str] = []
    lc.subscribe(channels, lambda ch, data: got.append(ch))
    return db, node, lc, got, Bridge(rig_bus(), lc, db)


def test_bad_frames_are_counted_and_not_published(rig_bus):
    db, node, _lc, got, bridge = node_and_bridge(rig_bus)

    good = node.send("PLANT_ACCEL", Tick=1, AccelX=0.0, AccelY=0.0)
    bad_crc = bytearray(good.data)
    bad_crc[0] ^= 0x5A
    node.raw(good.arbitration_id, bytes(bad_crc))  # 1 bad CRC
    node.raw(good.arbitration_id, bytes(good.data))  # 1 repeated counter
    node.raw(0x7F0, bytes(8))  # 1 unknown ID
    node.raw(good.arbitration_id, bytes(good.data[:6]))  # 1 wrong DLC
    # payload of PLANT_ACCEL under another known ID fails its CRC (the ID is covered)
    node.raw(db.get_message_by_name("PLANT_THERMO").frame_id, bytes(good.data))
    node.alive["PLANT_ACCEL"] = (node.alive["PLANT_ACCEL"] + 3) % 16  # skip 3 frames
    node.send("PLANT_ACCEL", Tick=2, AccelX=1.0, AccelY=0.0)
    drain(bridge)
    s = bridge.stats
    assert (s.crc_errors, s.counter_errors, s.unknown_frames, s.decode_errors) == (2, 1, 1, 1)
    assert s.counter_skips == 3
    assert s.can_rx_frames == 7
    assert got.count("CAN.PLANT_ACCEL") == 2 and got.count("SENSORS") == 2


def test_host_commands_become_protected_frames(rig_bus):
    db = protocol.load_dbc()
    node_bus = rig_bus()
    lc = lcm.LCM("memq://")
    bridge = Bridge(rig_bus(), lc, db, session=0xC0FFEE)
    H = lcmtypes.rig().host_command_t
    for seq, (code, extra) in enumerate(
        [
            (H.CMD_RUN, {"target_speed_hz": 20.0, "ramp_rate_hz_s": 0.8}),
            (
                H.CMD_SETPOINT,
                {
                    "chamber_a_enable": True,
                    "chamber_b_enable": True,
                    "chamber_a_setpoint_degc": 30.0,
                    "chamber_b_setpoint_degc": 70.0,
                },
            ),
            (H.CMD_SETPOINT, {"chamber_a_setpoint_degc": 99.0, "chamber_b_setpoint_degc": 30.0}),
            (H.CMD_STOP, {}),
            (H.CMD_ESTOP, {"estop": True}),
        ]
    ):
        cmd = H()
        cmd.seq = seq + (2 if seq == 4 else 0)  # two commands "lost" before the last
        cmd.command = code
        for k, v in extra.items():
            setattr(cmd, k, v)
        lc.publish("HOST_CMD", cmd.encode())
    drain(bridge)
    frames = []
    while (m := node_bus.recv(timeout=0.01)) is not None:
        frames.append(m)
    # the heartbeat (with the bridge's session) goes out before the first command
    hb_id = db.get_message_by_name("HOST_HEARTBEAT").frame_id
    assert frames[0].arbitration_id == hb_id
    beats = [m for m in frames if m.arbitration_id == hb_id]
    assert all(db.decode_message(hb_id, bytes(m.data))["Session"] == 0xC0FFEE for m in beats)
    frames = [m for m in frames if m.arbitration_id != hb_id]
    names = [db.get_message_by_frame_id(m.arbitration_id).name for m in frames]
    assert names == ["HOST_CMD", "HOST_SETPOINT", "HOST_CMD", "HOST_ESTOP"]
    for m in frames:
        assert protocol.crc_ok(m.arbitration_id, bytes(m.data))
    assert [protocol.alive_of(bytes(m.data)) for m in frames] == [0, 0, 1, 0]
    run = db.decode_message(frames[0].arbitration_id, bytes(frames[0].data), decode_choices=False)
    assert run["Request"] == 1 and run["TargetSpeed"] == pytest.approx(20.0)
    assert run["RampRate"] == pytest.approx(0.8)
    sp = db.decode_message(frames[1].arbitration_id, bytes(frames[1].data))
    assert (sp["TrefA"], sp["TrefB"], sp["EnableA"]) == (30.0, 70.0, 1)
    assert bridge.stats.command_errors == 1  # the 99 degC set-point
    assert bridge.stats.lcm_queue_overflows == 2
    assert bridge.stats.can_tx_frames == 4 + len(beats)


def test_heartbeat_keeps_the_dbc_rate_when_the_loop_wakes_late(rig_bus, monkeypatch):
    # a loop that looks every 30 ms: beats must stay on the 100 ms schedule (a period counted
    # from each late beat gives one beat every 120 ms, 25 in 3 s instead of 30)
    db = protocol.load_dbc()
    period_s = db.get_message_by_name("HOST_HEARTBEAT").cycle_time / 1000.0
    node_bus = rig_bus()
    now_s = [1000.0]
    monkeypatch.setattr("rig_host.bridge.time.monotonic", lambda: now_s[0])
    bridge = Bridge(rig_bus(), lcm.LCM("memq://"), db, session=7)
    for _ in range(100):  # 3 s
        bridge.step(timeout_s=0.0)
        now_s[0] += 0.030
    hb_id = db.get_message_by_name("HOST_HEARTBEAT").frame_id
    beats = 0
    while (m := node_bus.recv(timeout=0.01)) is not None:
        beats += m.arbitration_id == hb_id
    assert beats == round(3.0 / period_s)


class FlakyBus(can.BusABC):
    """A bus whose receive fails a given number of times (a bus error / interface down)."""

    def __init__(self, inner: can.BusABC, failures: int) -> None:
        self.inner, self.failures = inner, failures
        self.channel_info = "flaky"
        super().__init__(channel="flaky")

    def _recv_internal(self, timeout):
        if self.failures > 0:
            self.failures -= 1
            raise can.CanOperationError("interface went down")
        return self.inner.recv(timeout), False

    def send(self, msg, timeout=None):
        self.inner.send(msg, timeout)

    def shutdown(self):
        super().shutdown()
        self.inner.shutdown()


def test_bridge_survives_bus_errors_and_reopens(rig_bus):
    db = protocol.load_dbc()
    node = Node(rig_bus(), db)
    lc = lcm.LCM("memq://")
    got: list[str] = []
    lc.subscribe("SENSORS", lambda ch, data: got.append(ch))
    reopened = itertools.count()

    def factory() -> can.BusABC:
        next(reopened)
        return rig_bus()

    bridge = Bridge(FlakyBus(rig_bus(), failures=1), lc, db, bus_factory=factory)
    bridge.step(timeout_s=0.0)
    assert bridge.stats.bus_errors == 1
    import time

    time.sleep(0.06)
    bridge.step(timeout_s=0.0)  # reopens
    assert bridge.stats.bus_restarts == 1
    node.send("PLANT_ACCEL", Tick=5, AccelX=0.0, AccelY=0.0)
    drain(bridge)
    assert got == ["SENSORS"]
    stats = lcmtypes.rig().bridge_stats_t.decode(bridge.stats_message().encode())
    assert stats.bus_errors == 1 and stats.bus_restarts == 1 and stats.can_rx_frames == 1


def test_ancillary_parsing_reads_kernel_drop_counter():
    import socket
    import struct

    from rig_host.socketcan_adapter import SO_RXQ_OVFL, SO_TIMESTAMPNS, parse_ancillary

    anc = [
        (socket.SOL_SOCKET, SO_TIMESTAMPNS, struct.pack("=qq", 12, 500_000_000)),
        (socket.SOL_SOCKET, SO_RXQ_OVFL, struct.pack("=I", 722)),
    ]
    ts, drops = parse_ancillary(anc)
    assert ts == pytest.approx(12.5) and drops == 722
    assert parse_ancillary([]) == (None, None)


def test_backlog_of_frames_does_not_delay_commands(rig_bus):
    db = protocol.load_dbc()
    node_bus = rig_bus()
    node = Node(node_bus, db)
    lc = lcm.LCM("memq://")
    bridge = Bridge(rig_bus(), lc, db)
    for tick in range(1000):
        node.send("PLANT_ACCEL", Tick=tick & 0xFF, AccelX=0.0, AccelY=0.0)
    H = lcmtypes.rig().host_command_t
    cmd = H()
    cmd.command = H.CMD_STOP
    lc.publish("HOST_CMD", cmd.encode())
    handled = bridge.step(timeout_s=0.0)
    assert handled == 200  # one bounded batch...
    sent = node_bus.recv(timeout=0.1)  # ...but the command went out first
    assert (
        sent is not None
        and sent.arbitration_id == db.get_message_by_name("HOST_HEARTBEAT").frame_id
    )
    sent = node_bus.recv(timeout=0.1)  # (after the bridge's first heartbeat)
    assert sent is not None and sent.arbitration_id == db.get_message_by_name("HOST_CMD").frame_id
    drain(bridge)
    assert bridge.stats.can_rx_frames == 1000


def test_stop_drains_the_backlog_and_counts_what_it_could_not_handle(rig_bus):
    _, node, lc, published, bridge = node_and_bridge(rig_bus, "CAN.PLANT_ACCEL")
    for tick in range(700):  # queued when the stop request comes: more than one step takes
        node.send("PLANT_ACCEL", Tick=tick & 0xFF, AccelX=0.0, AccelY=0.0)
    stats = bridge.run(lambda: True, drain_s=5.0)
    assert (stats.can_rx_frames, stats.drained_at_exit, stats.unread_at_exit) == (700, 700, 0)
    while lc.handle_timeout(0) > 0:
        pass
    assert len(published) == 700

    # No time to handle them: each queued frame is still accounted for, as unread.
    for tick in range(300):
        node.send("PLANT_ACCEL", Tick=tick & 0xFF, AccelX=0.0, AccelY=0.0)
    bridge.stats = type(bridge.stats)()
    stats = bridge.run(lambda: True, drain_s=0.0)
    assert (stats.can_rx_frames, stats.drained_at_exit, stats.unread_at_exit) == (0, 0, 300)


def test_without_generic_channels_each_frame_is_still_one_message(rig_bus):
    db = protocol.load_dbc()
    node = Node(rig_bus(), db)
    lc = lcm.LCM("memq://")
    got: list[str] = []
    lc.subscribe(".*", lambda ch, data: got.append(ch))
    bridge = Bridge(rig_bus(), lc, db, generic=False)
    node.send("PLANT_ENC_PROBE", EncoderCount=1, Tick=1, ProbeX=0.0, ProbeY=0.0)
    node.send("PLANT_STATUS", Contact=0, Tick=1)  # no typed channel: generic
    node.send("CTRL_TELEM_SPEED", State=2, SpeedEst=1.0, SpeedRef=1.0, MotorVoltage=0.0)
    drain(bridge)
    assert sorted(got) == ["CAN.PLANT_STATUS", "CTRL_TELEMETRY", "SENSORS"]


def test_lcm_time_is_the_frames_receive_time_not_the_bridges():
    db = protocol.load_dbc()
    lc = lcm.LCM("memq://")
    got: list[bytes] = []
    lc.subscribe("SENSORS", lambda ch, data: got.append(data))
    bridge = Bridge(
        can.Bus(interface="virtual", channel=uuid.uuid4().hex), lc, db, clock=lambda: 5000.0
    )  # the bridge gets to the frame "late"
    can_id, data = protocol.encode(db, "PLANT_ACCEL", {"Tick": 1}, 0)
    # SocketCAN stamps each frame in the kernel (SO_TIMESTAMPNS): that time is kept
    bridge.on_frame(
        can.Message(arbitration_id=can_id, data=data, is_extended_id=False, timestamp=1234.5)
    )
    lc.handle_timeout(0)
    msg = lcmtypes.rig().sensor_data_t.decode(got[0])
    assert msg.utime_us == 1_234_500_000
    bridge.bus.shutdown()


def test_max_rate_filter_keeps_slow_and_event_frames_only(rig_bus):
    db = protocol.load_dbc()
    filters = protocol.slow_frame_filters(db, 100.0)
    kept = {f["can_id"] for f in filters}
    by_name = {m.name: m.frame_id for m in db.messages}
    assert by_name["PLANT_ENC_PROBE"] not in kept  # 1 kHz
    assert by_name["CTRL_MOTOR"] not in kept  # 1 kHz
    assert by_name["PLANT_THERMO"] in kept  # 100 Hz
    assert by_name["HOST_ESTOP"] in kept  # event frame
    node = Node(rig_bus(), db)
    bus = rig_bus()
    bus.set_filters(filters)
    node.send("PLANT_ENC_PROBE", EncoderCount=1, Tick=1, ProbeX=0.0, ProbeY=0.0)
    node.send("PLANT_THERMO", Tick=1, TempA=30.0, TempB=30.0)
    received = [bus.recv(timeout=0.2), bus.recv(timeout=0.05)]
    assert [m.arbitration_id for m in received if m is not None] == [by_name["PLANT_THERMO"]]
    with pytest.raises(protocol.RigError):
        protocol.slow_frame_filters(db, 0.0)
