"""Test drivers for the HIL tests: a scripted stand-in for the controller's side of the bus,
and the host's usual start of a run (start_running).

Used to test the plant node on its own (its rejection counters, lockstep timeouts, safe
state) with exactly known traffic. It is a test driver, not a controller: it sends whatever
the test scripts, including deliberately bad frames.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import can
import protocol_check
from rig_host import protocol
from rig_host.hil.session import Host
from rig_host.socketcan_adapter import RigSocketcanBus

ROOT = Path(__file__).resolve().parent.parent.parent
# Without a session folder (pytest run by hand in the rig): one fresh folder per pytest
# process. A shared out/hil-local/ let the logs of two runs pile up in one test folder,
# and the log readers then saw every tick twice.
LOCAL_RUN_DIR = ROOT / "out" / f"hil-local-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}"


def start_running(host: Host, tref_degc: float, target_hz: float, ramp_hz_s: float) -> None:
    """Set-points, then RUN once the controller is IDLE (it boots first)."""
    host.setpoints(tref_degc, tref_degc)
    host.wait_state({"IDLE"}, timeout_s=60)
    host.command("RUN", target_hz, ramp_hz_s)
    host.wait_state({"RUN"}, timeout_s=30)


def out_dir_for(name: str) -> Path:
    """out/<HIL session>/<test name>/ (created): where a test keeps its logs."""
    base = Path(os.environ.get("HIL_RUN_DIR", str(LOCAL_RUN_DIR)))
    path = base / name.replace("/", "_")
    path.mkdir(parents=True, exist_ok=True)
    return path


ENC_PROBE = 0x110
CTRL_MOTOR = 0x100
CTRL_HEATER = 0x108


def wire_tick(data: bytes, bit: int) -> int:
    return (int.from_bytes(data, "little") >> bit) & 0xFFFF


def enc_probe_tick(data: bytes) -> int:
    return wire_tick(data, 24)


def reprotect(can_id: int, data: bytes) -> bytes:
    """Recompute the CRC after patching a payload (so only the patched field is wrong)."""
    raw = bytearray(data)
    raw[0] = protocol_check.frame_crc(can_id, raw)
    return bytes(raw)


@dataclass
class ScriptedController:
    """Answers each PLANT_ENC_PROBE (tick n) by calling ``answer(n, self)``."""

    channel: str = "vcan0"
    alive: dict[int, int] = field(default_factory=dict)
    last_motor: tuple[int, bytes] | None = None

    def __post_init__(self) -> None:
        self.db = protocol.load_dbc()
        self.bus = RigSocketcanBus(self.channel)

    def close(self) -> None:
        self.bus.shutdown()

    def encode(self, name: str, **signals: float) -> tuple[int, bytes]:
        can_id = self.db.get_message_by_name(name).frame_id
        alive = self.alive.get(can_id, 0)
        self.alive[can_id] = (alive + 1) & 0x0F
        return protocol.encode(self.db, name, dict(signals), alive)

    def motor(self, tick: int, volts: float, enable: int = 1) -> None:
        can_id, data = self.encode(
            "CTRL_MOTOR", Tick=tick & 0xFFFF, MotorVoltage=volts, DriveEnable=enable
        )
        self.raw(can_id, data)
        self.last_motor = (can_id, data)

    def heater(self, tick: int, duty_a_pct: float, duty_b_pct: float) -> None:
        can_id, data = self.encode(
            "CTRL_HEATER",
            Tick=tick & 0xFFFF,
            DutyA=duty_a_pct,
            DutyB=duty_b_pct,
            PowerEnableA=1,  # the plant node powers a heater only when enabled
            PowerEnableB=1,
        )
        self.raw(can_id, data)

    def raw(self, can_id: int, data: bytes, dlc: int | None = None) -> None:
        """One frame as given; ``dlc`` may differ from len(data) (wrong-DLC frames)."""
        n = len(data) if dlc is None else dlc
        self.bus.send(can.Message(arbitration_id=can_id, is_extended_id=False, dlc=n, data=data))

    def run(
        self, answer: Callable[[int, ScriptedController], None], until_tick: int, timeout_s: float
    ) -> list[int]:
        """Serve ENC_PROBE frames until one with tick >= until_tick; return the ticks seen."""
        seen: list[int] = []
        while True:
            fr = self.bus.recv(timeout_s)
            if fr is None:
                raise TimeoutError(f"no PLANT_ENC_PROBE for {timeout_s} s (last ticks {seen[-3:]})")
            if fr.arbitration_id != ENC_PROBE:
                continue
            tick = enc_probe_tick(bytes(fr.data))
            if seen and tick == seen[-1]:
                continue  # the plant resent a tick it had no answer for yet: answer once
            seen.append(tick)
            if tick >= until_tick:
                return seen
            answer(tick, self)
