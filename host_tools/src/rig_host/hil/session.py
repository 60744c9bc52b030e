"""One HIL rig session on a SocketCAN bus: loggers, controller, plant node, bridge.

Runs INSIDE the rig environment (:mod:`rig_host.hil.environment`: vcan0 up, LCM multicast on
lo). :class:`Rig` starts, in this order,

  can     ``candump -l`` on the channel (16 MiB receive buffer, drop monitor) -> can.log
  lcm     ``build/hil_lcm_logger`` (deep queue, loss report; 16 MiB UDP buffer) -> run.lcmlog
  ctrl    ``build/rig_ctrl --channel CHANNEL [--lockstep]``  (when built)     -> ctrl.log
  bridge  ``rig bridge -i socketcan -c CHANNEL``              (when installed) -> bridge.log
  plant   ``build/hil_plant --channel CHANNEL ...``           (when built)     -> plant.log

and stops bridge, controller, plant, then the loggers (SIGINT, then SIGKILL after a grace
time). Every file of the run is in its out folder; ``rig.json`` records the command lines,
what was missing and exit codes.

:class:`Host` is the host's node on the bus: it sends HOST_HEARTBEAT (10 Hz, from a thread,
until ``close()`` or ``silence()``) and HOST_CMD / HOST_SETPOINT / HOST_ESTOP frames with the
E2E protection of firmware/rig.dbc (:mod:`rig_host.protocol`) and follows the controller's
state.

:class:`SessionSpec` and :func:`run_session` are the one way to run a whole session: start the
rig, run the scenario (in this process, on the plant's clock) or a command, stop the rig.
:func:`run_sessions` runs several from anywhere: directly when this process is already in the
rig environment, otherwise in one rig environment (one VM boot) for all of them.
"""

from __future__ import annotations

import json
import os
import secrets
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, TextIO

import can
from cantools.database.can import Database

from rig_host import dbc_enums, protocol
from rig_host.errors import RigError
from rig_host.hil import environment
from rig_host.socketcan_adapter import RigSocketcanBus

LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=16777216"
BIG = 16 * 1024 * 1024
LOCKSTEP_TIMEOUT_MS = 5000
LOGGER_RT_PRIO = 90
FIRST_PLANT_TIME_S = 30.0  # the plant starts after the scenario listens: allow for its start
BRIDGE_READY_S = 120.0  # the bridge's Python start-up in a TCG guest on a busy host
BRIDGE_READY_LINE = b"rig bridge: "  # printed by `rig bridge` once its CAN bus is bound


def lcm_url_for(channel: str) -> str:
    """One LCM port per bus (vcan0 -> 7667, vcan1 -> 7668, ...), so side-by-side rigs and
    their loggers do not see each other's messages."""
    digits = "".join(c for c in channel if c.isdigit())
    return LCM_URL.replace(":7667?", f":{7667 + int(digits or 0)}?")


def lcm_tool(name: str) -> Path:
    """An LCM program of the pinned wheel, the ELF itself (the .venv/bin entry is a Python
    wrapper: its pid would not own the socket, and it delays signals)."""
    import lcm

    return Path(lcm.__file__).resolve().parent.parent / "bin" / name


@dataclass
class Node:
    name: str
    argv: list[str]
    log: Path
    proc: subprocess.Popen[bytes] | None = None
    started_s: float = 0.0
    stopped_s: float = 0.0
    returncode: int | None = None
    killed_by_test: bool = False
    history: list[dict[str, Any]] = field(default_factory=list)


def _log_has(log: Path, offset: int, line_start: bytes) -> bool:
    """Whether a line of `log` after byte `offset` starts with `line_start`."""
    try:
        with log.open("rb") as f:
            f.seek(offset)
            text = f.read()
    except OSError:
        return False
    return any(line.startswith(line_start) for line in text.splitlines())


def _socket_count(pid: int) -> int:
    try:
        return sum(
            1 for fd in Path(f"/proc/{pid}/fd").iterdir() if os.readlink(fd).startswith("socket:")
        )
    except OSError:
        return 0


class Rig:
    """A rig session writing into ``out_dir``; use as a context manager or start()/stop()."""

    def __init__(
        self,
        out_dir: Path,
        *,
        config: str = "sma",
        params: str | None = None,
        mode: str = "lockstep",
        ctrl_mode: str | None = None,
        seed: int = 1,
        temp_degc: float = 30.0,
        channel: str = "vcan0",
        duration_s: float = 0.0,
        plant_args: tuple[str, ...] = (),
        ctrl_args: tuple[str, ...] = (),
        with_ctrl: bool = True,
        with_plant: bool = True,
        with_bridge: bool | None = None,
        lcm_url: str | None = None,
        bridge_max_rate_hz: float | None = None,
    ) -> None:
        ctrl_mode = ctrl_mode or mode
        for m in (mode, ctrl_mode):
            if m not in ("lockstep", "realtime"):
                raise ValueError(f"mode must be lockstep or realtime, not {m!r}")
        self.root = root = environment.project_root()
        build = root / "build"
        venv_bin = root / ".venv" / "bin"
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.channel = channel
        self.mode = mode
        self.ctrl_mode = ctrl_mode
        self.lcm_url = lcm_url = lcm_url or lcm_url_for(channel)
        self.env = dict(os.environ, LCM_DEFAULT_URL=lcm_url)
        self.env["PATH"] = f"{venv_bin}:{self.env.get('PATH', '/usr/bin:/bin')}"
        self.nodes: dict[str, Node] = {}
        self.missing: list[str] = []
        self.can_log = self.out / "can.log"
        self.lcm_log = self.out / "run.lcmlog"
        self.plant_stats = self.out / "plant_stats.json"

        candump = shutil.which("candump")
        if candump is None:
            raise RigError("candump (can-utils) is not installed", exit_code=3)
        self._add("can", [candump, "-l", "-d", "-r", str(BIG), channel], "candump.out")
        self.lcm_stats = self.out / "lcm_stats.json"
        ours = build / "hil_lcm_logger"
        if ours.exists():
            argv = [str(ours), "--lcm-url", lcm_url, "--stats", str(self.lcm_stats)]
            self._add("lcm", [*argv, str(self.lcm_log)])
        else:
            # lcm-logger keeps LCM's default queue of 30 messages and drops beyond it
            # without a word; the tests check PLANT_TRUTH for gaps either way.
            logger = lcm_tool("lcm-logger")
            if not logger.exists():
                raise RigError(f"{logger} missing: run scripts/bootstrap.sh", exit_code=3)
            self.missing.append(f"{ours} (make {ours.relative_to(root)}); using lcm-logger")
            self._add("lcm", [str(logger), "-q", "-f", f"--lcm-url={lcm_url}", str(self.lcm_log)])

        ctrl = build / "rig_ctrl"
        if with_ctrl:
            if ctrl.exists():
                argv = [str(ctrl), "--channel", channel]
                if ctrl_mode == "lockstep":
                    # the same patience as the plant's (below): a starved VM is not a fault
                    argv += ["--lockstep", "--lockstep-watchdog-ms", str(LOCKSTEP_TIMEOUT_MS)]
                self._add("ctrl", self._pinned(argv + list(ctrl_args), 1))
            else:
                self.missing.append(f"controller {ctrl} (firmware: make build/rig_ctrl)")
        plant = build / "hil_plant"
        if with_plant:
            if plant.exists():
                argv = [
                    str(plant),
                    "--channel",
                    channel,
                    "--config",
                    config,
                    # a plant configuration file on top (base = sma|steel plus fields, e.g.
                    # the rig's twin)
                    *(("--params", params) if params else ()),
                    "--mode",
                    mode,
                    "--seed",
                    str(seed),
                    "--temp-degc",
                    str(temp_degc),
                    "--duration-s",
                    str(duration_s),
                    "--stats",
                    str(self.plant_stats),
                    "--lcm-url",
                    lcm_url,
                    # Deterministic lockstep: wait for a slow controller rather than move on
                    # (a TCG VM on a busy host stalls for up to ~1 s); fault tests that
                    # want the safe state pass a short --lockstep-timeout-ms after this.
                    "--lockstep-timeout-ms",
                    str(LOCKSTEP_TIMEOUT_MS),
                ]
                self._add("plant", self._pinned(argv + list(plant_args), 0))
            else:
                self.missing.append(f"plant node {plant} (make build/hil_plant)")
        rig_cli = venv_bin / "rig"
        if with_bridge is None:
            with_bridge = rig_cli.exists() and self._has_bridge(rig_cli)
            if not with_bridge:
                self.missing.append("bridge `rig bridge` (host_tools)")
        if with_bridge:
            argv = [str(rig_cli), "bridge", "-i", "socketcan", "-c", channel, "--lcm-url", lcm_url]
            if bridge_max_rate_hz:
                argv += ["--max-rate-hz", f"{bridge_max_rate_hz:g}"]
            self._add("bridge", argv)

    @staticmethod
    def _pinned(argv: list[str], cpu: int) -> list[str]:
        """Pin a node to one CPU when there are two or more: a sender that migrates between
        two frames can have them delivered out of order (vcan and loopback queue per CPU),
        which the receivers then count as skipped alive counters."""
        taskset = shutil.which("taskset")
        ncpu = os.cpu_count() or 1
        if taskset is None or ncpu < 2:
            return argv
        return [taskset, "-c", str(cpu % ncpu), *argv]

    @staticmethod
    def _has_bridge(rig_cli: Path) -> bool:
        try:
            res = subprocess.run(
                [str(rig_cli), "bridge", "--help"], capture_output=True, timeout=60
            )
        except (OSError, subprocess.TimeoutExpired):
            return False
        return res.returncode == 0

    def _add(self, name: str, argv: list[str], log: str | None = None) -> None:
        lockstep = self.mode == "lockstep" and self.ctrl_mode == "lockstep"
        rt = name in ("can", "lcm", "bridge")
        if rt and lockstep and os.geteuid() == 0 and shutil.which("chrt"):
            # In lockstep the loggers and the bridge run above the rig's SCHED_FIFO nodes
            # (controller 80, plant 50): they mostly consume what arrives, so they cannot
            # hold the rig up beyond their own CPU time, but plant and controller
            # ping-ponging on both vCPUs would otherwise leave them ~5 % of the CPU (a
            # bridge below them handles ~30 frames/s in the TCG guest and has a backlog of
            # thousands at the stop). In real time they stay below, so they do not add to
            # the loops' latency (their deep buffers absorb the wait).
            argv = ["chrt", "-f", str(LOGGER_RT_PRIO), *argv]
        self.nodes[name] = Node(name, argv, self.out / (log or f"{name}.log"))

    # -- processes ------------------------------------------------------------------------

    def start_node(self, name: str) -> Node:
        node = self.nodes[name]
        if node.proc is not None and node.proc.poll() is None:
            raise RuntimeError(f"{name} is already running")
        with node.log.open("ab") as log:
            log.write(f"--- {time.time():.6f} start: {shlex.join(node.argv)}\n".encode())
            log.flush()
            node.proc = subprocess.Popen(
                node.argv,
                cwd=self.out if name == "can" else self.root,
                env=self.env,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
            )
        node.started_s = time.time()
        node.returncode = None
        node.killed_by_test = False
        if name in ("can", "lcm", "ctrl", "bridge"):
            self._wait_socket(node)
        return node

    def _wait_socket(self, node: Node, timeout_s: float = 20.0) -> None:
        """Wait until the process has opened its socket(s), so no early frame is missed.

        The bridge opens LCM (two sockets: its self-test sends and receives) before the CAN
        bus, so a socket count says nothing of its bus: it is ready when it has printed its
        ``rig bridge: BUS <-> URL`` line, which follows the bound CAN socket."""
        assert node.proc is not None
        log_from = node.log.stat().st_size if node.log.exists() else 0
        if node.name == "bridge":
            timeout_s = BRIDGE_READY_S
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if node.proc.poll() is not None:
                raise RigError(
                    f"{node.name} exited with {node.proc.returncode} at start; see {node.log}:\n"
                    + node.log.read_text(errors="replace")[-2000:],
                    exit_code=3,
                )
            if node.name == "bridge":
                if _log_has(node.log, log_from, BRIDGE_READY_LINE):
                    return
            elif _socket_count(node.proc.pid) >= 1:
                time.sleep(0.2)  # socket() to bind() and the receive loop
                return
            time.sleep(0.05)
        if node.name == "bridge":
            raise RigError(
                f"the bridge did not open its CAN bus within {timeout_s:.0f} s; see {node.log}", 3
            )
        if node.name in ("can", "lcm"):
            raise RigError(f"{node.name} did not open its socket within {timeout_s} s", 3)

    def start(self, plant: bool = True) -> Rig:
        """Start the nodes; the plant last (or not at all, ``plant=False``, for a caller that
        starts it itself): in lockstep nothing ticks before it, so the bridge's start-up
        (seconds of Python imports in a TCG guest) neither costs simulated time nor builds a
        backlog."""
        for name in ("can", "lcm", "ctrl", "bridge", "plant"):
            if name in self.nodes and (plant or name != "plant"):
                self.start_node(name)
        return self

    def running(self, name: str) -> bool:
        node = self.nodes.get(name)
        return node is not None and node.proc is not None and node.proc.poll() is None

    def kill(self, name: str, sig: int = signal.SIGKILL) -> float:
        """Send ``sig`` to a node (default SIGKILL); return the wall time it was sent."""
        node = self.nodes[name]
        assert node.proc is not None
        t = time.time()
        node.proc.send_signal(sig)
        node.killed_by_test = True
        node.returncode = node.proc.wait(30)
        node.stopped_s = time.time()
        node.history.append({"event": f"signal {sig}", "t": t, "returncode": node.returncode})
        return t

    def wait(self, name: str, timeout_s: float) -> int:
        """Wait for a node to exit by itself (e.g. the plant at --duration-s)."""
        node = self.nodes[name]
        assert node.proc is not None
        node.returncode = node.proc.wait(timeout_s)
        node.stopped_s = time.time()
        return node.returncode

    def stop_node(self, name: str, grace_s: float = 10.0) -> int | None:
        node = self.nodes[name]
        if node.proc is None:
            return None
        if node.proc.poll() is None:
            node.proc.send_signal(signal.SIGINT)
            try:
                node.proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                node.proc.kill()
                node.proc.wait()
                with node.log.open("ab") as log:
                    log.write(f"--- killed: no exit {grace_s} s after SIGINT\n".encode())
            node.stopped_s = time.time()
            node.returncode = node.proc.returncode
        elif node.returncode is None:
            node.returncode = node.proc.returncode
        return node.returncode

    def stop(self) -> dict[str, int | None]:
        for name in ("bridge", "ctrl", "plant"):
            if name in self.nodes:
                self.stop_node(name)
        time.sleep(0.3)  # let the loggers take the last frames and messages
        for name in ("lcm", "can"):
            if name in self.nodes:
                self.stop_node(name)
        self._collect_can_log()
        codes = {n: node.returncode for n, node in self.nodes.items()}
        summary = {
            "channel": self.channel,
            "mode": self.mode,
            "ctrl_mode": self.ctrl_mode,
            "lcm_url": self.lcm_url,
            "missing": self.missing,
            "nodes": {
                n: {
                    "argv": node.argv,
                    "returncode": node.returncode,
                    "killed_by_test": node.killed_by_test,
                    "history": node.history,
                }
                for n, node in self.nodes.items()
            },
        }
        (self.out / "rig.json").write_text(json.dumps(summary, indent=1))
        return codes

    def _collect_can_log(self) -> None:
        logs = sorted(self.out.glob("candump-*.log"))
        if not logs:
            return
        with self.can_log.open("ab") as dst:
            for src in logs:
                dst.write(src.read_bytes())
                src.unlink()

    def failed_nodes(self) -> list[str]:
        """Nodes that exited with an error and were not killed on purpose."""
        bad = []
        for name, node in self.nodes.items():
            if node.killed_by_test or node.returncode is None:
                continue
            if node.returncode not in (0, -signal.SIGINT, 130):
                bad.append(f"{name} (exit {node.returncode}, log {node.log})")
        return bad

    def __enter__(self) -> Rig:
        try:
            return self.start()
        except BaseException:
            self.stop()
            raise

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stats(self) -> dict[str, Any]:
        """The plant node's exit statistics (after it stopped)."""
        data: dict[str, Any] = json.loads(self.plant_stats.read_text())
        return data


# -- the host's node ---------------------------------------------------------------------


@dataclass(frozen=True)
class _Field:
    """One DBC signal as bit arithmetic (cantools costs ~1 ms a frame in the TCG guest, and
    the host node may run beside a busy rig)."""

    start: int
    length: int
    signed: bool
    scale: float
    offset: float

    def value(self, word: int) -> float:
        raw = (word >> self.start) & ((1 << self.length) - 1)
        if self.signed and raw >= 1 << (self.length - 1):
            raw -= 1 << self.length
        return raw * self.scale + self.offset


@cache
def _dbc() -> Database:
    return protocol.load_dbc()


def _field(message: str, signal_name: str) -> _Field:
    sig = _dbc().get_message_by_name(message).get_signal_by_name(signal_name)
    if sig.byte_order != "little_endian":
        raise RigError(f"{message}.{signal_name}: only little-endian signals are decoded here")
    return _Field(sig.start, sig.length, sig.is_signed, float(sig.scale), float(sig.offset))


def choices(message: str, signal_name: str) -> dict[int, str]:
    """The value table of a DBC signal (e.g. CTRL_STATUS.State: 0 -> "BOOT")."""
    sig = _dbc().get_message_by_name(message).get_signal_by_name(signal_name)
    return {int(k): str(v) for k, v in (sig.choices or {}).items()}


def frame_id(message: str) -> int:
    return int(_dbc().get_message_by_name(message).frame_id)


class Host:
    """The host node: commands to the controller over CAN, E2E-protected, and the
    controller's state from its CTRL_STATUS / CTRL_TELEM_SPEED frames (kernel-filtered)."""

    def __init__(
        self, channel: str = "vcan0", thermo: bool = False, heartbeat: bool = True
    ) -> None:
        """``thermo``: also follow the plant's thermocouple frames (temps, simulated time).
        ``heartbeat=False``: a node that is not a host (it forges frames, sends no
        HOST_HEARTBEAT): a second heartbeat with its own session would resynchronise the
        controller's host channels at every session change."""
        self.status_id = frame_id("CTRL_STATUS")
        self.speed_id = frame_id("CTRL_TELEM_SPEED")
        self.thermo_id = frame_id("PLANT_THERMO")
        ids = [self.status_id, self.speed_id] + ([self.thermo_id] if thermo else [])
        self.states = choices("CTRL_STATUS", "State")
        self.requests = {v: k for k, v in choices("HOST_CMD", "Request").items()}
        self._f = {
            "state": _field("CTRL_STATUS", "State"),
            "faults": _field("CTRL_STATUS", "Faults"),
            "speed": _field("CTRL_TELEM_SPEED", "SpeedEst"),
            "tc_a": _field("PLANT_THERMO", "TempA"),
            "tc_b": _field("PLANT_THERMO", "TempB"),
            "tick": _field("PLANT_THERMO", "Tick"),
        }
        self.tx = RigSocketcanBus(channel, rcvbuf_bytes=0)
        self.rx = RigSocketcanBus(
            channel,
            rcvbuf_bytes=1 << 20,
            can_filters=[{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in ids],
        )
        self.alive: dict[int, int] = {}
        self.state: int | None = None
        self.faults = 0
        self.speed_hz = 0.0
        self.tc_degc = (float("nan"), float("nan"))
        self.sim_s = 0.0  # plant time from the thermocouple frames' Tick (unwrapped)
        self._tick_hi = 0
        self._tick_last = -1
        self.last_sent: dict[int, bytes] = {}
        # The controller takes no RUN from a host it does not hear, and ramps the rotor to a
        # stop when the heartbeat stops (HOST_LOST). One session per Host: a new Host is a
        # restarted host for the controller.
        self.session = 1 + secrets.randbelow(2**32 - 1)
        self._hb_id, hb = self.encode("HOST_HEARTBEAT", Session=self.session)
        self._hb = bytearray(hb)
        self._hb_alive = 0
        self._hb_stop = threading.Event()
        self._hb_thread = threading.Thread(target=self._heartbeat, daemon=True)
        if heartbeat:
            self._beat()  # the first one before any command
            self._hb_thread.start()
        else:
            self._hb_stop.set()

    def _beat(self) -> None:
        # encoded once (cantools is slow in the guest): only the counter and the CRC change
        self._hb[1] = (self._hb[1] & 0xF0) | self._hb_alive
        self._hb[0] = protocol.frame_crc(self._hb_id, self._hb)
        self._hb_alive = (self._hb_alive + 1) & 0x0F
        self.send_raw(self._hb_id, bytes(self._hb))

    def _heartbeat(self) -> None:
        # On a fixed schedule at the DBC's cycle time: a late wake-up does not delay the
        # next beats (a wait of one period after each beat ran 10-22 % slow in the guest).
        period_s = protocol.cycle_time_s(_dbc(), "HOST_HEARTBEAT")
        next_s = time.monotonic() + period_s
        while not self._hb_stop.wait(max(0.0, next_s - time.monotonic())):
            try:
                self._beat()
            except (OSError, can.CanError):  # the bus went away (close): nothing to keep alive
                return
            next_s += period_s
            now_s = time.monotonic()
            if next_s <= now_s:  # stalled for a whole period: one beat now, then on
                next_s = now_s + period_s

    def silence(self) -> None:
        """Stop the heartbeat (a host that died): the controller reports HOST_LOST."""
        self._hb_stop.set()
        if self._hb_thread.is_alive():
            self._hb_thread.join(timeout=1.0)

    def close(self) -> None:
        self.silence()
        self.tx.shutdown()
        self.rx.shutdown()

    def poll(self, timeout_s: float = 0.0) -> None:
        """Read the controller's state frames that are waiting (at most ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        f = self._f
        while True:
            msg = self.rx.recv(max(0.0, deadline - time.monotonic()))
            if msg is None:
                return
            can_id, data = msg.arbitration_id, bytes(msg.data)
            if not protocol.crc_ok(can_id, data):
                continue
            word = int.from_bytes(data, "little")
            if can_id == self.thermo_id:
                self.tc_degc = (f["tc_a"].value(word), f["tc_b"].value(word))
                tick = int(f["tick"].value(word))
                if tick < self._tick_last:
                    self._tick_hi += 1 << f["tick"].length
                self._tick_last = tick
                self.sim_s = (self._tick_hi + tick) * 1e-3
                continue
            self.state = int(f["state"].value(word))
            if can_id == self.status_id:
                self.faults = int(f["faults"].value(word))
            else:
                self.speed_hz = f["speed"].value(word)

    def wait_speed(self, target_hz: float, tol_hz: float, timeout_s: float) -> float:
        """Block until the controller's speed estimate is within tol of the target."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.poll(0.05)
            if abs(self.speed_hz - target_hz) <= tol_hz:
                return self.speed_hz
        raise TimeoutError(f"speed {self.speed_hz:.3f} Hz, not {target_hz} Hz, after {timeout_s} s")

    def wait_plant_s(self, plant_s: float, wall_limit_s: float) -> bool:
        """Poll until the plant's time (``thermo=True``: its thermocouple frames' Tick) passes
        ``plant_s``; False if ``wall_limit_s`` ran out first."""
        deadline = time.monotonic() + wall_limit_s
        while self.sim_s < plant_s:
            if time.monotonic() >= deadline:
                return False
            self.poll(0.05)
        return True

    def wait_state(self, wanted: set[str], timeout_s: float) -> str:
        """Block until the controller reports one of ``wanted`` (names); return it."""
        codes = {v: k for k, v in self.states.items()}
        want = {codes[w] for w in wanted}
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.poll(0.05)
            if self.state in want:
                return self.states[self.state]
        now = self.states.get(self.state, "none") if self.state is not None else "none"
        faults = " ".join(dbc_enums.fault_names(self.faults)) or "none"
        raise TimeoutError(
            f"controller not in {sorted(wanted)} after {timeout_s} s (is {now}, faults {faults})"
        )

    def encode(self, name: str, **signals: float) -> tuple[int, bytes]:
        """A frame of this node's E2E sequence (the next alive counter of its ID)."""
        can_id = frame_id(name)
        alive = self.alive.get(can_id, 0)
        can_id, data = protocol.encode(_dbc(), name, dict(signals), alive)
        self.alive[can_id] = (alive + 1) & 0x0F
        return can_id, data

    def send_raw(self, can_id: int, data: bytes, dlc: int | None = None) -> None:
        """One frame as given; ``dlc`` may differ from len(data) to forge wrong-DLC frames."""
        n = len(data) if dlc is None else dlc
        self.tx.send(can.Message(arbitration_id=can_id, is_extended_id=False, dlc=n, data=data))

    def send(self, name: str, **signals: float) -> None:
        can_id, data = self.encode(name, **signals)
        self.send_raw(can_id, data)
        self.last_sent[can_id] = data

    def command(self, request: str, target_hz: float = 0.0, ramp_hz_s: float = 0.0) -> None:
        self.send(
            "HOST_CMD",
            Request=self.requests[request],
            TargetSpeed=target_hz,
            RampRate=ramp_hz_s,
        )

    def setpoints(self, tref_a: float, tref_b: float, enable: bool = True) -> None:
        self.send(
            "HOST_SETPOINT",
            EnableA=int(enable),
            EnableB=int(enable),
            TrefA=tref_a,
            TrefB=tref_b,
        )

    def estop(self, on: bool = True) -> None:
        self.send("HOST_ESTOP", EStop=int(on))


# -- whole sessions ----------------------------------------------------------------------


@dataclass(frozen=True)
class SessionSpec:
    """What one session runs: the rig's set-up and a scenario file or a command."""

    out_dir: str  # run folder (absolute, or relative to the project)
    config: str = "sma"
    params: str | None = None  # plant configuration file on top of `config` (the twin)
    mode: str = "lockstep"
    seed: int = 1
    temp_degc: float = 30.0
    channel: str = "vcan0"
    scenario: str | None = None  # scenario file (TOML), run on the plant's clock
    command: tuple[str, ...] = ()  # or a command run while the rig is up
    bridge_max_rate_hz: float | None = None

    def out_path(self) -> Path:
        p = Path(self.out_dir)
        return p if p.is_absolute() else environment.project_root() / p


def _bridge_listens(lc: Any, timeout_s: float) -> bool:
    """Wait for the bridge's first BRIDGE_STATS: it subscribes to HOST_CMD before it
    publishes them, so a command sent after this reaches the bus."""
    from rig_host import runner

    heard: list[bool] = []
    sub = lc.subscribe("BRIDGE_STATS", lambda channel, data: heard.append(True))
    deadline = time.monotonic() + timeout_s
    try:
        while not heard and time.monotonic() < deadline:
            runner.handle(lc, 0.1)
    finally:
        lc.unsubscribe(sub)
    return bool(heard)


def _run_scenario(spec: SessionSpec, rig: Rig, out: Path, log: TextIO) -> int:
    """The scenario on the plant's clock, sent through the bridge over LCM; the plant starts
    once this listens, so simulated time starts with the scenario (otherwise the plant would
    tick at rest, heaters off, through the start-up, and a run meant at 70 degC would begin
    with chambers that had cooled towards the ambient)."""
    from rig_host import runner, scenario

    assert spec.scenario is not None
    path = Path(spec.scenario)
    if not path.is_absolute():
        path = rig.root / path
    sc = scenario.load(path)
    lc = runner.open_lcm(rig.lcm_url)
    if "bridge" in rig.nodes and not _bridge_listens(lc, BRIDGE_READY_S):
        raise RigError(
            f"the bridge published no BRIDGE_STATS within {BRIDGE_READY_S:.0f} s: the "
            f"scenario's commands would be lost; see {rig.nodes['bridge'].log}",
            exit_code=3,
        )
    start_plant = (lambda: rig.start_node("plant")) if "plant" in rig.nodes else None
    result = runner.run_scenario(
        sc,
        lc,
        rig.lcm_url,
        out,
        out.name,
        scenario_path=path,
        first_plant_s=FIRST_PLANT_TIME_S,
        on_listening=start_plant,
        progress=None,
        log=log,
    )
    if result.completed:
        return 0
    return 130 if result.reason == "interrupted" else 3


def run_session(spec: SessionSpec, log: TextIO = sys.stderr) -> int:
    """Start the rig, run the scenario or command, stop the rig (in the rig environment).

    Returns the scenario's or command's status, or 3 when it succeeded but a rig node failed.
    """
    if not spec.scenario and not spec.command:
        raise RigError("a session needs a scenario file or a command")
    out = spec.out_path()
    rig = Rig(
        out,
        config=spec.config,
        params=spec.params,
        mode=spec.mode,
        seed=spec.seed,
        temp_degc=spec.temp_degc,
        channel=spec.channel,
        bridge_max_rate_hz=spec.bridge_max_rate_hz,
    )
    for what in rig.missing:
        log.write(f"rig session: not started, missing: {what}\n")

    def on_term(signum: int, frame: object) -> None:
        raise KeyboardInterrupt  # SIGTERM ends a session like Ctrl-C: stop sent, logs closed

    old_term = signal.signal(signal.SIGTERM, on_term)
    try:
        rig.start(plant=False)
        if spec.scenario:
            rc = _run_scenario(spec, rig, out, log)
        else:
            if "plant" in rig.nodes:
                rig.start_node("plant")
            rc = subprocess.run(list(spec.command), cwd=rig.root, env=rig.env).returncode
    finally:
        rig.stop()
        signal.signal(signal.SIGTERM, old_term)
        write_run_meta(out, spec)
    bad = rig.failed_nodes()
    for what in bad:
        log.write(f"rig session: node failed: {what}\n")
    log.write(f"rig session: CAN log {rig.can_log}, LCM log {rig.lcm_log}\n")
    return rc if rc != 0 else (3 if bad else 0)


def write_run_meta(out: Path, spec: SessionSpec) -> None:
    """The run folder's sidecar (rig_host.runmeta): what `rig analyze` / `rig report` read."""
    from rig_host import runmeta

    runmeta.write(
        out,
        runmeta.RunMeta(
            config=spec.config if spec.config in runmeta.CONFIGS else None,
            temp_degc=spec.temp_degc,
            seed=spec.seed,
            scenario=spec.scenario,
            source="hil",
            speed="controlled",
            mode=spec.mode,
            command=list(spec.command),
        ),
    )


def run_sessions(
    specs: list[SessionSpec],
    *,
    run_dir: Path,
    backend: str = "auto",
    timeout_s: float = 3600.0,
    echo: bool = False,
) -> list[int]:
    """Run every session in one rig environment (one VM boot); return their statuses.

    Already inside the rig environment, they run here one after the other. ``run_dir`` keeps
    the environment's own files (console log, the sessions' description and statuses).
    Raises :class:`~rig_host.hil.environment.HarnessError` when the environment fails.
    """
    if environment.inside_rig():
        return [run_session(s) for s in specs]
    run_dir.mkdir(parents=True, exist_ok=True)
    spec_file = run_dir / "sessions.json"
    status_file = run_dir / "sessions-status.json"
    status_file.unlink(missing_ok=True)
    write_specs(spec_file, specs)
    python = environment.project_root() / ".venv" / "bin" / "python"
    res = environment.run(
        [str(python), "-m", "rig_host.hil.inside", str(spec_file), str(status_file)],
        run_dir=run_dir,
        backend=backend,
        timeout_s=timeout_s,
        echo=echo,
    )
    if not status_file.exists():
        tail = res.console_log.read_text(errors="replace")[-3000:]
        raise environment.HarnessError(
            f"the rig sessions wrote no statuses (exit {res.returncode}); "
            f"console log {res.console_log}:\n{tail}"
        )
    statuses: list[int] = json.loads(status_file.read_text())
    return statuses


def write_specs(path: Path, specs: list[SessionSpec]) -> None:
    """The sessions as JSON, for ``python -m rig_host.hil.inside``."""
    path.write_text(json.dumps([asdict(s) for s in specs], indent=1))


def load_specs(path: Path) -> list[SessionSpec]:
    raw = json.loads(path.read_text())
    return [SessionSpec(**{**d, "command": tuple(d.get("command", ()))}) for d in raw]
