"""`rig run`: a scenario as timed host commands on LCM, with the run's logs beside it.

A run writes out/<run>/run.lcmlog (every LCM channel; lcm-logger for a network URL, an
in-process recorder for memq://, which only exists inside one process) and, when a CAN
interface is given, out/<run>/can.log (python-can's candump-format writer), plus
out/<run>/scenario.toml (a copy) and out/<run>/run.json (what was sent, how it ended).
Ctrl-C sends a stop command, marks the run aborted and closes both logs.
"""

from __future__ import annotations

import json
import shutil
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import can
import lcm

from rig_host import lcmtypes
from rig_host.canbus import BusSpec
from rig_host.errors import RigError
from rig_host.scenario import Command, Scenario

LCM_QUEUE_CAPACITY = 100_000


def lcm_logger_path() -> str:
    exe = Path(sys.executable).parent / "lcm-logger"
    found = str(exe) if exe.exists() else shutil.which("lcm-logger")
    if not found:
        raise RigError("lcm-logger not found (it comes with the lcm wheel): scripts/bootstrap.sh")
    return found


def handle(lc: Any, timeout_s: float) -> int:
    """lc.handle_timeout that survives signals: a signal interrupts LCM's select (the binding
    raises OSError for EINTR); the signal's own handler (Ctrl-C -> KeyboardInterrupt) then runs
    in the caller, where it belongs. Returns 1 if a message was handled, else 0."""
    try:
        return 1 if lc.handle_timeout(max(0, int(timeout_s * 1000))) > 0 else 0
    except OSError:
        time.sleep(min(timeout_s, 0.01))
        return 0


class Recorder:
    """The run's LCM log (and optionally its CAN log) for as long as it is open."""

    def __init__(
        self,
        out_dir: Path,
        lcm_url: str,
        lc: Any,
        can_spec: BusSpec | None = None,
        mode: str = "auto",
    ) -> None:
        self.out_dir = out_dir
        self.lcm_path = out_dir / "run.lcmlog"
        self.can_path = out_dir / "can.log"
        self.lcm_url = lcm_url
        self.lc = lc
        self.mode = (
            ("inproc" if lcm_url.startswith("memq") else "lcm-logger") if mode == "auto" else mode
        )
        self.can_spec = can_spec
        self._proc: subprocess.Popen[bytes] | None = None
        self._log: Any = None
        self._sub: Any = None
        self._bus: can.BusABC | None = None
        self._notifier: can.Notifier | None = None
        self._writer: can.Listener | None = None
        self.lcm_events = 0

    def start(self) -> None:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        if self.mode == "lcm-logger":
            cmd = [lcm_logger_path(), "-q", "-f", f"--lcm-url={self.lcm_url}", str(self.lcm_path)]
            self._proc = subprocess.Popen(cmd)
            time.sleep(0.2)  # let it subscribe before the first marker
            if self._proc.poll() is not None:
                raise RigError(f"lcm-logger exited at once (status {self._proc.returncode})")
        elif self.mode == "inproc":
            self._log = lcm.EventLog(str(self.lcm_path), "w", overwrite=True)
            self._sub = self.lc.subscribe(".*", self._on_lcm)
            self._sub.set_queue_capacity(LCM_QUEUE_CAPACITY)
        if self.can_spec:
            from rig_host.canbus import open_bus

            self._bus = open_bus(self.can_spec)
            self._writer = can.Logger(str(self.can_path))
            self._notifier = can.Notifier(self._bus, [self._writer], timeout=0.05)

    def _on_lcm(self, channel: str, data: bytes) -> None:
        self._log.write_event(int(time.time() * 1e6), channel, data)
        self.lcm_events += 1

    def stop(self) -> None:
        """Close both logs (idempotent). lcm-logger gets SIGINT, so it flushes and closes."""
        if self._notifier is not None:
            self._notifier.stop()
            self._notifier = None
        if self._writer is not None:
            self._writer.stop()
            self._writer = None
        if self._bus is not None:
            self._bus.shutdown()
            self._bus = None
        if self._proc is not None:
            time.sleep(0.2)  # what is in flight reaches the logger
            self._proc.send_signal(signal.SIGINT)
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
            self._proc = None
        if self._log is not None:
            while handle(self.lc, 0.0):
                pass
            self.lc.unsubscribe(self._sub)
            self._log.close()
            self._log = None


class PlantStalled(Exception):
    """The plant's simulated time stopped advancing (plant or controller gone)."""


class PlantClock:
    """Scenario time from the plant's simulated time, PLANT_TRUTH.t_s: in lockstep the plant
    runs at whatever pace the bus allows (0.16x real time in the TCG VM, faster on a host),
    so a scenario timed by the wall clock would be compressed or stretched. Raises
    PlantStalled when no new plant time arrives for `stall_s` of wall time."""

    T_S_OFFSET = 24  # fingerprint, utime_us, tick: t_s is the 4th 8-byte field (big-endian)

    def __init__(self, lc: Any, stall_s: float = 10.0) -> None:
        self.lc = lc
        self.stall_s = stall_s
        self.t_s: float | None = None
        self._last_change = time.monotonic()
        self._fp = lcmtypes.rig().plant_truth_t._get_packed_fingerprint()
        self._sub = lc.subscribe("PLANT_TRUTH", self._on)
        self._sub.set_queue_capacity(LCM_QUEUE_CAPACITY)

    def _on(self, channel: str, data: bytes) -> None:
        if len(data) >= self.T_S_OFFSET + 8 and data[:8] == self._fp:
            (t,) = struct.unpack_from(">d", data, self.T_S_OFFSET)
            if self.t_s is None or t != self.t_s:
                self.t_s = t
                self._last_change = time.monotonic()

    def wait_first(self, timeout_s: float) -> bool:
        """Pump LCM until the first plant time arrives (True) or timeout_s passes."""
        end = time.monotonic() + timeout_s
        while self.t_s is None and time.monotonic() < end:
            handle(self.lc, 0.05)
        self._last_change = time.monotonic()
        return self.t_s is not None

    def __call__(self) -> float:
        if self.t_s is None or time.monotonic() - self._last_change > self.stall_s:
            raise PlantStalled(
                f"plant time has not advanced for {self.stall_s:.0f} s (last t = {self.t_s} s)"
            )
        return self.t_s

    def close(self) -> None:
        self.lc.unsubscribe(self._sub)


@dataclass
class RunResult:
    run_id: str
    completed: bool
    commands_sent: int
    elapsed_s: float
    sent: list[dict[str, Any]] = field(default_factory=list)
    reason: str = ""


class Progress:
    """A one-line progress bar on a terminal (silent when `stream` is None)."""

    def __init__(self, total_s: float, stream: TextIO | None) -> None:
        self.total_s = max(total_s, 1e-9)
        self.stream = stream
        self._last = -1.0

    def update(self, t_s: float, label: str) -> None:
        if self.stream is None or (t_s - self._last < 0.2 and t_s < self.total_s):
            return
        self._last = t_s
        frac = min(1.0, t_s / self.total_s)
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        self.stream.write(
            f"\r[{bar}] {100 * frac:5.1f} % {t_s:7.1f}/{self.total_s:.1f} s  {label[:30]:30s}"
        )
        self.stream.flush()

    def done(self) -> None:
        if self.stream is not None:
            self.stream.write("\n")
            self.stream.flush()


class ScenarioRunner:
    """Publishes a scenario's commands and markers at their times (clock injected)."""

    def __init__(
        self,
        sc: Scenario,
        lc: Any,
        run_id: str,
        *,
        clock: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
        progress: Progress | None = None,
    ) -> None:
        self.sc, self.lc, self.run_id = sc, lc, run_id
        self.clock, self.wall = clock, wall
        self.rig = lcmtypes.rig()
        self.seq = 0
        self.progress = progress
        self.sent: list[dict[str, Any]] = []

    def _marker(
        self, event: int, segment: int, label: str, t_s: float, detail: dict[str, Any]
    ) -> None:
        m = self.rig.run_marker_t()
        m.utime_us = int(self.wall() * 1e6)
        m.event = event
        m.run_id = self.run_id
        m.scenario = str(self.sc.path)
        m.segment = segment
        m.label = label
        m.t_scenario_s = t_s
        m.detail_json = json.dumps(detail)
        self.lc.publish("RUN_MARKER", m.encode())

    def fault(self, spec: str) -> Any:
        """Inject a plant fault now (PLANT_FAULT_CMD; the HIL plant records its onset with
        the plant time on PLANT_FAULT)."""
        F = self.rig.plant_fault_t
        m = F()
        m.utime_us = int(self.wall() * 1e6)
        m.seq = self.seq
        self.seq += 1
        m.action = F.ACTION_INJECT
        m.spec = spec
        m.slot = -1
        m.kind = ""
        m.index = -1
        self.lc.publish("PLANT_FAULT_CMD", m.encode())
        self.sent.append({"seq": m.seq, "command": "fault", "spec": spec})
        return m

    def command(self, name: str, args: dict[str, Any] | None = None) -> Any:
        if name == "fault":
            return self.fault(str((args or {})["spec"]))
        H = self.rig.host_command_t
        codes = {
            "run": H.CMD_RUN,
            "set_speed": H.CMD_SET_SPEED,
            "setpoint": H.CMD_SETPOINT,
            "hold": H.CMD_HOLD,
            "stop": H.CMD_STOP,
            "clear_faults": H.CMD_CLEAR_FAULTS,
            "release": H.CMD_RELEASE,
            "estop": H.CMD_ESTOP,
        }
        cmd = H()
        cmd.utime_us = int(self.wall() * 1e6)
        cmd.seq = self.seq
        self.seq += 1
        cmd.command = codes[name]
        for k, v in (args or {}).items():
            setattr(cmd, k, v)
        self.lc.publish("HOST_CMD", cmd.encode())
        self.sent.append({"seq": cmd.seq, "command": name, **(args or {})})
        return cmd

    def _wait_until(self, t0: float, t_s: float, label: str) -> None:
        while True:
            now = self.clock() - t0
            if self.progress:
                self.progress.update(now, label)
            remaining = t_s - now
            if remaining <= 0:
                return
            handle(self.lc, min(0.1, remaining))

    def run(self) -> RunResult:
        sc = self.sc
        R = self.rig.run_marker_t
        start_detail = {"name": sc.name, **sc.rig, "duration_s": sc.duration_s}
        t0 = self.clock()
        self._marker(R.EVENT_RUN_START, -1, sc.name, 0.0, start_detail)
        seg_iter = iter(sc.segments)
        next_seg = next(seg_iter, None)
        completed = False
        reason = ""
        label = ""
        try:
            events: list[tuple[float, int, Command | None]] = [
                (c.t_s, i, c) for i, c in enumerate(sc.commands)
            ]
            for cmd_t, _, c in events:
                while next_seg is not None and next_seg.t_start_s <= cmd_t:
                    self._wait_until(t0, next_seg.t_start_s, label)
                    label = next_seg.detail["kind"]
                    self._marker(
                        R.EVENT_SEGMENT_START,
                        next_seg.index,
                        label,
                        next_seg.t_start_s,
                        next_seg.detail,
                    )
                    next_seg = next(seg_iter, None)
                assert c is not None
                self._wait_until(t0, cmd_t, label)
                self.command(c.command, c.args)
                if c.command == "setpoint":
                    self._marker(R.EVENT_SETPOINT, c.segment, c.label, cmd_t, dict(c.args))
            while next_seg is not None:
                self._wait_until(t0, next_seg.t_start_s, label)
                label = next_seg.detail["kind"]
                self._marker(
                    R.EVENT_SEGMENT_START,
                    next_seg.index,
                    label,
                    next_seg.t_start_s,
                    next_seg.detail,
                )
                next_seg = next(seg_iter, None)
            self._wait_until(t0, sc.duration_s, label)
            completed = True
            self._marker(R.EVENT_RUN_STOP, -1, "completed", self.clock() - t0, {})
        except (KeyboardInterrupt, PlantStalled) as exc:
            reason = "interrupted" if isinstance(exc, KeyboardInterrupt) else str(exc)
            self.command("stop")
            try:
                t_abort = self.clock() - t0
            except PlantStalled:
                t_abort = -1.0
            self._marker(R.EVENT_RUN_ABORT, -1, reason, t_abort, {})
        finally:
            if self.progress:
                self.progress.done()
            while handle(self.lc, 0.0):
                pass
        try:
            elapsed = self.clock() - t0
        except PlantStalled:
            elapsed = -1.0
        return RunResult(
            self.run_id, completed, len(self.sent), elapsed, self.sent, "" if completed else reason
        )


def open_lcm(url: str) -> Any:
    """An LCM instance on `url` (a clear RigError when it cannot be opened)."""
    try:
        return lcm.LCM(url)
    except Exception as exc:  # the lcm module raises RuntimeError/IOError variants
        raise RigError(f"cannot open LCM {url!r}: {exc}", exit_code=3) from None


def run_scenario(
    sc: Scenario,
    lc: Any,
    url: str,
    out_dir: Path,
    run_id: str,
    *,
    scenario_path: Path,
    recorder: Recorder | None = None,
    clock: str = "auto",
    stall_s: float = 10.0,
    first_plant_s: float = 3.0,
    on_listening: Callable[[], object] | None = None,
    progress: TextIO | None = None,
    log: TextIO = sys.stderr,
) -> RunResult:
    """Run a scenario: timed host commands and run markers on LCM, then out_dir/run.json.

    ``clock``: ``plant`` (PLANT_TRUTH.t_s, lockstep HIL), ``wall``, or ``auto`` (plant time if
    a plant publishes within ``first_plant_s``; never for memq://, which no plant can reach).
    ``on_listening`` runs once this listens on LCM, before the first plant time is awaited:
    a rig session starts its plant there, so simulated time starts with the scenario.
    ``recorder``: the run's own logs (None when a rig session's loggers write them).
    Ctrl-C (KeyboardInterrupt) sends stop and ends the run as aborted.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "scenario.toml").write_bytes(scenario_path.read_bytes())
    time_source: Callable[[], float] = time.monotonic
    plant_clock = None
    if clock == "plant" or (clock == "auto" and not url.startswith("memq")):
        plant_clock = PlantClock(lc, stall_s=stall_s)
    if on_listening is not None:
        on_listening()
    if plant_clock is not None:
        if plant_clock.wait_first(first_plant_s):
            time_source = plant_clock
            log.write("rig run: scenario time = plant time (PLANT_TRUTH.t_s)\n")
        elif clock == "plant":
            plant_clock.close()
            raise RigError(
                f"--clock plant: no PLANT_TRUTH on LCM within {first_plant_s:g} s", exit_code=3
            )
        else:
            plant_clock.close()
            plant_clock = None
            log.write("rig run: no plant on LCM: scenario time = wall clock\n")
    runner = ScenarioRunner(
        sc, lc, run_id, clock=time_source, progress=Progress(sc.duration_s, progress)
    )
    if recorder:
        recorder.start()
    try:
        result = runner.run()
    finally:
        if plant_clock is not None:
            plant_clock.close()
        if recorder:
            recorder.stop()
    (out_dir / "run.json").write_text(
        json.dumps(
            {
                "run_id": run_id,
                "scenario": str(scenario_path),
                "lcm_url": url,
                "completed": result.completed,
                "reason": result.reason,
                "elapsed_s": result.elapsed_s,
                "commands": result.sent,
            },
            indent=1,
        )
    )
    where = f"{out_dir}/run.lcmlog"
    state = "completed" if result.completed else f"ABORTED: {result.reason} (stop sent)"
    log.write(f"rig run: {state}; {result.commands_sent} commands; log {where}\n")
    return result
