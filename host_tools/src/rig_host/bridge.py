"""CAN <-> LCM bridge (`rig bridge`).

CAN -> LCM: every frame is checked (known ID, DLC, CRC-8, alive counter; see protocol.py),
decoded with the DBC and published twice: generically on `CAN.<MessageName>`
(rig.can_signals_t, one message per accepted frame, so counts compare one to one with the CAN
log) and, for the frames that have one, as a typed message (SENSORS, ACTUATORS, CTRL_STATUS,
CTRL_TELEMETRY; lcm_types/README.md). Rejected frames are counted, never published.

LCM -> CAN: rig.host_command_t on HOST_CMD becomes HOST_CMD / HOST_SETPOINT / HOST_ESTOP
frames with their own alive counters and CRC. A gap in the commands' `seq` counts as LCM
queue overflow (messages lost between publisher and bridge).

Failures never stop the bridge: a bus error is counted and the bus is reopened (when the
bridge was given a way to open it), with a back-off; counters only grow.
"""

from __future__ import annotations

import logging
import math
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import can
from cantools.database.can import Database

from rig_host import lcmtypes, protocol
from rig_host.dbc_enums import bound

log = logging.getLogger("rig.bridge")

PROBE_HEIGHT_M = 0.03  # probes measure 0.03 m above the pivot (firmware DBC ProbeX/ProbeY)
ENCODER_WRAP = 4096  # the frame carries the low 12 bits of the count
_TARGET = bound("HOST_CMD", "TargetSpeed")  # the ranges the firmware checks (firmware/rig.dbc)
_RAMP = bound("HOST_CMD", "RampRate")
_TREF = bound("HOST_SETPOINT", "TrefA")
LCM_QUEUE_CAPACITY = 100_000
MAX_FRAMES_PER_STEP = 200
# At a stop request: handle the frames still queued for up to this long, then count the
# rest for up to DRAIN_COUNT_S (within the 10 s a rig session waits before SIGKILL).
DRAIN_AT_EXIT_S = 5.0
DRAIN_COUNT_S = 2.0


@dataclass
class BridgeStats:
    can_rx_frames: int = 0
    can_tx_frames: int = 0
    lcm_published: int = 0
    lcm_commands: int = 0
    unknown_frames: int = 0
    decode_errors: int = 0
    crc_errors: int = 0
    counter_errors: int = 0  # repeated counters (rejected)
    counter_skips: int = 0  # frames missed according to the alive counters (accepted frames)
    command_errors: int = 0
    kernel_drops: int = 0
    lcm_queue_overflows: int = 0
    bus_errors: int = 0
    bus_restarts: int = 0
    error_frames: int = 0
    drained_at_exit: int = 0  # frames still queued at the stop request, then handled
    unread_at_exit: int = 0  # frames still queued when the drain time ran out (not bridged)

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class Bridge:
    """Moves frames between one CAN bus and one LCM instance; see the module docstring.

    `bus_factory` reopens the bus after an error (None: keep using the same object).
    `clock` returns the host time [s] used for utime_us (injected for tests).
    `session`: the HOST_HEARTBEAT Session (default: drawn at random, nonzero), so the
    controller knows a restarted bridge and resynchronises its host channels.
    """

    def __init__(
        self,
        bus: can.BusABC,
        lc: Any,
        db: Database,
        *,
        bus_factory: Callable[[], can.BusABC] | None = None,
        clock: Callable[[], float] = time.time,
        stale_s: float = 0.1,
        can_log: can.Listener | None = None,
        generic: bool = True,
        session: int | None = None,
    ) -> None:
        self.bus = bus
        self.lc = lc
        self.db = db
        self.bus_factory = bus_factory
        self.clock = clock
        self.can_log = can_log
        self.generic = generic
        self.stats = BridgeStats()
        self.rig = lcmtypes.rig()
        self.alive = protocol.AliveChecker(stale_s)
        self._by_id = {m.frame_id: m for m in db.messages}
        self._tx_alive: dict[int, int] = {}
        self._last_seq: int | None = None
        self._restart_at = 0.0
        self._backoff_s = 0.05
        self._t0 = clock()
        self.session = session if session is not None else 1 + secrets.randbelow(2**32 - 1)
        if not 1 <= self.session < 2**32:
            raise ValueError(f"session {self.session} outside 1..2^32-1")
        self._next_heartbeat = 0.0
        # HOST_HEARTBEAT's cycle time in the DBC: the controller takes the host as lost after
        # its host timeout (300 ms by default, 3 heartbeats) and ramps the rotor to a stop.
        self._heartbeat_period_s = protocol.cycle_time_s(self.db, "HOST_HEARTBEAT")
        self._enc_low: int | None = None
        self._last_tick: int | None = None  # 16-bit tick of the last frame that carries one
        self._enc_full = 0
        self._target_speed_hz = 0.0
        self._sensors = self.rig.sensor_data_t()
        self._actuators = self.rig.actuator_cmd_t()
        self._telemetry = self.rig.controller_telemetry_t()
        self._status = self.rig.controller_status_t()
        sub = lc.subscribe("HOST_CMD", self._on_command_lcm)
        sub.set_queue_capacity(LCM_QUEUE_CAPACITY)

    # ---------------------------------------------------------------- CAN -> LCM

    def on_frame(self, msg: can.Message) -> None:
        self.stats.can_rx_frames += 1
        if self.can_log is not None:
            self.can_log.on_message_received(msg)
        if msg.is_error_frame:
            self.stats.error_frames += 1
            return
        spec = self._by_id.get(msg.arbitration_id)
        if spec is None or msg.is_extended_id or msg.is_remote_frame:
            self.stats.unknown_frames += 1
            return
        data = bytes(msg.data)
        if len(data) != protocol.FRAME_LEN:
            self.stats.decode_errors += 1
            return
        if not protocol.crc_ok(msg.arbitration_id, data):
            self.stats.crc_errors += 1
            return
        # Staleness on the frame's receive time (the kernel's stamp): what the bus carried
        # decides, not how late this process got to it on a busy machine.
        stamp = msg.timestamp if msg.timestamp and msg.timestamp > 0 else self.clock()
        verdict = self.alive.check(msg.arbitration_id, protocol.alive_of(data), stamp)
        if not verdict.accepted:
            self.stats.counter_errors += 1
            return
        self.stats.counter_skips += verdict.skipped
        try:
            values = spec.decode(data, decode_choices=False, scaling=True)
        except Exception:  # cantools raises DecodeError, ValueError, KeyError...
            self.stats.decode_errors += 1
            return
        # The frame's receive time (kernel timestamp on SocketCAN), not the time the bridge got
        # to it: a bridge that lags behind the bus must not shift the data in time.
        utime = int(stamp * 1e6)
        typed = self._typed(spec.name, values, utime)
        if self.generic or typed is None:
            gen = self.rig.can_signals_t()
            gen.utime_us = utime
            gen.can_id = msg.arbitration_id
            gen.name = spec.name
            names = [n for n in values if n not in ("Crc", "AliveCounter")]
            gen.num_signals = len(names)
            gen.signal_names = names
            gen.values = [float(values[n]) for n in names]
            self._publish(f"CAN.{spec.name}", gen)
        if typed is not None:
            self._publish(*typed)

    def _publish(self, channel: str, msg: Any) -> None:
        self.lc.publish(channel, msg.encode())
        self.stats.lcm_published += 1

    def _typed(self, name: str, v: dict[str, Any], utime: int) -> tuple[str, Any] | None:
        r = self.rig
        if name in ("PLANT_ENC_PROBE", "PLANT_ACCEL", "PLANT_THERMO"):
            s = self._sensors
            s.utime_us = utime
            if name == "PLANT_ACCEL":
                # its frame carries the low 8 bits: extended from the last full tick
                low = int(v["Tick"])
                if self._last_tick is None:
                    s.tick = low
                else:
                    d = (low - self._last_tick) % 256
                    s.tick = (self._last_tick + (d - 256 if d >= 128 else d)) % 65536
            else:
                s.tick = int(v["Tick"])
                self._last_tick = s.tick
            if name == "PLANT_ENC_PROBE":
                low = int(v["EncoderCount"])
                if self._enc_low is None:
                    self._enc_full = low
                else:
                    d = (low - self._enc_low) % ENCODER_WRAP
                    self._enc_full += d - ENCODER_WRAP if d >= ENCODER_WRAP // 2 else d
                self._enc_low = low
                s.encoder_count = self._enc_full
                s.probe_alpha_rad = float(v["ProbeX"]) * 1e-6 / PROBE_HEIGHT_M
                s.probe_beta_rad = float(v["ProbeY"]) * 1e-6 / PROBE_HEIGHT_M
                s.updated = r.sensor_data_t.UPDATED_ENCODER_PROBES
            elif name == "PLANT_ACCEL":
                s.accel_x_m_s2 = float(v["AccelX"])
                s.accel_y_m_s2 = float(v["AccelY"])
                s.motor_current_A = float(v["MotorCurrent"])
                s.updated = r.sensor_data_t.UPDATED_ACCEL
            else:
                s.tc_a_degc = float(v["TempA"])
                s.tc_b_degc = float(v["TempB"])
                s.tc_fault_a = bool(v["TcFaultA"])
                s.tc_fault_b = bool(v["TcFaultB"])
                s.updated = r.sensor_data_t.UPDATED_THERMO
            return "SENSORS", s
        if name in ("CTRL_MOTOR", "CTRL_HEATER"):
            a = self._actuators
            a.utime_us = utime
            a.tick = int(v["Tick"])
            if name == "CTRL_MOTOR":
                a.motor_voltage_V = float(v["MotorVoltage"]) if v["DriveEnable"] else 0.0
                a.updated = r.actuator_cmd_t.UPDATED_MOTOR
            else:
                a.heater_duty_a = float(v["DutyA"]) / 100.0
                a.heater_duty_b = float(v["DutyB"]) / 100.0
                a.heater_power_a = bool(v["PowerEnableA"])
                a.heater_power_b = bool(v["PowerEnableB"])
                a.updated = r.actuator_cmd_t.UPDATED_HEATERS
            return "ACTUATORS", a
        if name == "CTRL_STATUS":
            st = self._status
            st.utime_us = utime
            st.state = int(v["State"])
            st.fault_bits = int(v["Faults"])
            st.uptime_s = float(v["Uptime"])
            return "CTRL_STATUS", st
        if name == "CTRL_TELEM_RXERR":
            self._status.rx_errors = int(
                sum(
                    v[k]
                    for k in (
                        "RxErrDlc",
                        "RxErrCrc",
                        "RxErrRepeat",
                        "RxErrSkip",
                        "RxErrUnknown",
                        "RxErrStale",
                    )
                )
            )
            return None
        if name.startswith("CTRL_TELEM_"):
            t = self._telemetry
            t.utime_us = utime
            t.speed_target_hz = self._target_speed_hz
            T = r.controller_telemetry_t
            if name == "CTRL_TELEM_SPEED":
                t.state = int(v["State"])
                t.speed_est_hz = float(v["SpeedEst"])
                t.speed_ref_hz = float(v["SpeedRef"])
                t.motor_voltage_V = float(v["MotorVoltage"])
                t.updated = T.UPDATED_SPEED | T.UPDATED_OUTPUTS
            elif name == "CTRL_TELEM_CHAMBER":
                t.chamber_a_setpoint_degc = float(v["TrefA"])
                t.chamber_b_setpoint_degc = float(v["TrefB"])
                t.heater_duty_a = float(v["DutyA"]) / 100.0
                t.heater_duty_b = float(v["DutyB"]) / 100.0
                t.updated = T.UPDATED_CHAMBERS | T.UPDATED_OUTPUTS
            elif name == "CTRL_TELEM_VIB":
                t.vib_alpha_amp_rad = math.radians(float(v["AmpAlpha"]))
                t.vib_beta_amp_rad = math.radians(float(v["AmpBeta"]))
                t.vib_rev_count = float(v["RevCount"])
                t.updated = T.UPDATED_VIBRATION
            elif name == "CTRL_TELEM_TIMING":
                t.loop_overruns = int(v["Overruns"])
                t.loop_jitter_max_us = float(v["JitterMax"])
                self._status.rxq_drops = int(v["RxqDrops"])
                t.updated = T.UPDATED_TIMING
            else:
                return None
            return "CTRL_TELEMETRY", t
        return None

    # ---------------------------------------------------------------- LCM -> CAN

    def _on_command_lcm(self, channel: str, data: bytes) -> None:
        self.stats.lcm_commands += 1
        try:
            cmd = self.rig.host_command_t.decode(data)
        except Exception as exc:
            self.stats.command_errors += 1
            log.warning("undecodable message on %s: %s", channel, exc)
            return
        if self._last_seq is not None and cmd.seq > self._last_seq + 1:
            self.stats.lcm_queue_overflows += cmd.seq - self._last_seq - 1
        self._last_seq = cmd.seq
        self.send_command(cmd)

    def command_frames(self, cmd: Any) -> list[tuple[str, dict[str, float]]]:
        """The DBC frames (name, signals) a host_command_t becomes; ValueError if none."""
        H = self.rig.host_command_t
        c = cmd.command
        if c in (H.CMD_RUN, H.CMD_SET_SPEED):
            if not (_TARGET.contains(cmd.target_speed_hz) and _RAMP.contains(cmd.ramp_rate_hz_s)):
                raise ValueError(
                    f"speed {cmd.target_speed_hz} Hz / ramp {cmd.ramp_rate_hz_s} Hz/s outside "
                    f"{_TARGET.text()} / {_RAMP.text()}"
                )
            return [
                (
                    "HOST_CMD",
                    {
                        "Request": c,
                        "TargetSpeed": cmd.target_speed_hz,
                        "RampRate": cmd.ramp_rate_hz_s,
                    },
                )
            ]
        if c in (H.CMD_HOLD, H.CMD_STOP, H.CMD_CLEAR_FAULTS):
            return [("HOST_CMD", {"Request": c})]
        if c == H.CMD_SETPOINT:
            for sp in (cmd.chamber_a_setpoint_degc, cmd.chamber_b_setpoint_degc):
                if not _TREF.contains(sp):
                    raise ValueError(f"chamber set-point {sp} degC outside {_TREF.text()}")
            return [
                (
                    "HOST_SETPOINT",
                    {
                        "EnableA": int(cmd.chamber_a_enable),
                        "EnableB": int(cmd.chamber_b_enable),
                        "TrefA": cmd.chamber_a_setpoint_degc,
                        "TrefB": cmd.chamber_b_setpoint_degc,
                    },
                )
            ]
        if c == H.CMD_ESTOP:
            return [("HOST_ESTOP", {"EStop": int(cmd.estop)})]
        raise ValueError(f"command {c} has no CAN frame (CMD_RELEASE is plant-side)")

    def send_command(self, cmd: Any) -> bool:
        try:
            frames = self.command_frames(cmd)
        except ValueError as exc:
            self.stats.command_errors += 1
            log.warning("host command seq %d rejected: %s", cmd.seq, exc)
            return False
        H = self.rig.host_command_t
        if cmd.command in (H.CMD_RUN, H.CMD_SET_SPEED):
            self._target_speed_hz = cmd.target_speed_hz
        elif cmd.command in (H.CMD_STOP, H.CMD_ESTOP):
            self._target_speed_hz = 0.0
        self._heartbeat_due()  # the controller takes no RUN from a host it has not heard
        ok = True
        for name, sigs in frames:
            ok = self._send_frame(name, sigs) and ok
        return ok

    def _heartbeat_due(self) -> None:
        # On a fixed schedule (a beat that came late does not delay the next ones), so the
        # rate is the DBC's even when the loop is busy; after a stall, one beat and on.
        now = time.monotonic()
        if now >= self._next_heartbeat:
            self._next_heartbeat += self._heartbeat_period_s
            if self._next_heartbeat <= now:
                self._next_heartbeat = now + self._heartbeat_period_s
            self._send_frame("HOST_HEARTBEAT", {"Session": self.session})

    def _send_frame(self, name: str, sigs: dict[str, float]) -> bool:
        """Encode, E2E-protect and send one frame; False (counted) if that failed."""
        spec = self.db.get_message_by_name(name)
        alive = self._tx_alive.get(spec.frame_id, 0)
        try:
            can_id, data = protocol.encode(self.db, name, sigs, alive)
        except Exception as exc:  # cantools range errors
            self.stats.command_errors += 1
            log.warning("cannot encode %s: %s", name, exc)
            return False
        frame = can.Message(
            arbitration_id=can_id, data=data, is_extended_id=False, timestamp=self.clock()
        )
        try:
            self.bus.send(frame, timeout=0.1)
        except can.CanError as exc:
            self.stats.bus_errors += 1
            self.stats.command_errors += 1
            log.warning("send %s failed: %s", name, exc)
            self._schedule_restart()
            return False
        self._tx_alive[spec.frame_id] = (alive + 1) % 16
        self.stats.can_tx_frames += 1
        if self.can_log is not None:
            self.can_log.on_message_received(frame)
        return True

    # ---------------------------------------------------------------- loop

    def _schedule_restart(self) -> None:
        if self.bus_factory is not None and self._restart_at == 0.0:
            self._restart_at = time.monotonic() + self._backoff_s

    def _maybe_restart(self) -> None:
        if self._restart_at == 0.0 or time.monotonic() < self._restart_at:
            return
        assert self.bus_factory is not None
        self.stats.bus_restarts += 1
        try:
            self.bus.shutdown()
        except Exception:  # the old bus may already be gone
            pass
        try:
            self.bus = self.bus_factory()
        except Exception as exc:
            log.warning("reopening the CAN bus failed: %s", exc)
            self._backoff_s = min(2.0, self._backoff_s * 2)
            self._restart_at = time.monotonic() + self._backoff_s
            return
        self._backoff_s = 0.05
        self._restart_at = 0.0
        log.info("CAN bus reopened")

    def _handle_lcm(self) -> None:
        while True:
            try:
                if self.lc.handle_timeout(0) <= 0:
                    return
            except OSError:  # EINTR from a signal: its handler decides whether to stop
                return

    def step(self, timeout_s: float = 0.001, max_frames: int = MAX_FRAMES_PER_STEP) -> int:
        """Host commands first (they must not wait behind a backlog of frames), then up to
        `max_frames` CAN frames (waiting up to timeout_s for the first). Returns the number
        of frames handled; a backlog is taken up by the next steps, so a bridge that is
        slower than the bus (e.g. in an emulated VM) still sends commands and stops promptly.
        """
        self._handle_lcm()
        self._maybe_restart()
        if self._restart_at == 0.0:
            self._heartbeat_due()
        n = 0
        if self._restart_at == 0.0:
            wait: float = timeout_s
            while n < max_frames:
                try:
                    msg = self.bus.recv(timeout=wait)
                except can.CanError as exc:
                    self.stats.bus_errors += 1
                    log.warning("CAN receive failed: %s", exc)
                    self._schedule_restart()
                    if self.bus_factory is None:
                        time.sleep(timeout_s)
                    break
                if msg is None:
                    break
                self.on_frame(msg)
                n += 1
                wait = 0.0
        else:
            time.sleep(timeout_s)
        drops = getattr(self.bus, "kernel_drops", None)
        if isinstance(drops, int):
            self.stats.kernel_drops = max(self.stats.kernel_drops, drops)
        self._handle_lcm()
        return n

    def stats_message(self) -> Any:
        m = self.rig.bridge_stats_t()
        m.utime_us = int(self.clock() * 1e6)
        m.uptime_s = self.clock() - self._t0
        for k, v in self.stats.as_dict().items():
            if hasattr(m, k):
                setattr(m, k, v)
        return m

    def publish_stats(self) -> None:
        self.lc.publish("BRIDGE_STATS", self.stats_message().encode())

    def run(
        self,
        should_stop: Callable[[], bool],
        stats_period_s: float = 1.0,
        drain_s: float = DRAIN_AT_EXIT_S,
    ) -> BridgeStats:
        """Bridge until `should_stop()`; then drain what the socket still holds (a bridge
        slower than the bus has a backlog in its receive buffer): handled for up to
        `drain_s`, the rest counted as `unread_at_exit`, so no frame goes unaccounted."""
        next_stats = time.monotonic() + stats_period_s
        try:
            while not should_stop():
                self.step()
                if time.monotonic() >= next_stats:
                    self.publish_stats()
                    next_stats += stats_period_s
            self.drain(drain_s)
        finally:
            self.publish_stats()
        return self.stats

    def drain(self, drain_s: float, count_s: float = DRAIN_COUNT_S) -> None:
        """Handle the queued frames for up to `drain_s`, then only count them for up to
        `count_s` more (reading without decoding is much faster)."""
        deadline = time.monotonic() + drain_s
        while time.monotonic() < deadline:
            n = self.step(timeout_s=0.0)
            self.stats.drained_at_exit += n
            if n == 0:
                return
        deadline = time.monotonic() + count_s
        while time.monotonic() < deadline:
            try:
                if self.bus.recv(timeout=0.0) is None:
                    return
            except can.CanError:
                return
            self.stats.unread_at_exit += 1
        log.warning(
            "stopped counting the frames left unread at exit after %.1f s: %d or more",
            count_s,
            self.stats.unread_at_exit,
        )
