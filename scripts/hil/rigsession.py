#!/usr/bin/env python3
"""One HIL rig session on a SocketCAN bus: loggers, controller, plant node, bridge.

Runs INSIDE the rig environment (scripts/hil/harness.py: vcan0 up, LCM multicast on lo).
:class:`Rig` starts, in this order,

  can     ``candump -l`` on the interface (16 MiB receive buffer, drop monitor) -> can.log
  lcm     ``build/hil_lcm_logger`` (deep queue, loss report; 16 MiB UDP buffer) -> run.lcmlog
  ctrl    ``build/rig_ctrl --can IFACE [--lockstep]``      (when built)         -> ctrl.log
  bridge  ``rig bridge -i socketcan -c IFACE``              (when installed)    -> bridge.log
  plant   ``build/hil_plant --can IFACE ...``          (when built)        -> plant.log

and stops bridge, controller, plant, then the loggers (SIGINT, then SIGKILL after a grace
time). Every file of the run is in its out folder; ``rig.json`` records the command lines,
what was missing and exit codes.
:class:`Host` is the third node of the tests: it sends HOST_HEARTBEAT (10 Hz, from a thread,
until ``close()`` or ``silence()``) and HOST_CMD / HOST_SETPOINT / HOST_ESTOP
frames with the E2E protection of firmware/rig.dbc.

As a program (what ``scripts/hil/run --rig`` calls): start the rig, run the scenario
(``rig run FILE``) or the given command, stop the rig; exit with the command's status
(or 3 when a rig node failed).
"""

from __future__ import annotations

import argparse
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import canraw
import rigbus

ROOT = Path(__file__).resolve().parent.parent.parent
BUILD = ROOT / "build"
VENV_BIN = ROOT / ".venv" / "bin"
LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=16777216"


def lcm_url_for(iface: str) -> str:
    """One LCM port per bus (vcan0 -> 7667, vcan1 -> 7668, ...), so side-by-side rigs and
    their loggers do not see each other's messages."""
    digits = "".join(c for c in iface if c.isdigit())
    return LCM_URL.replace(":7667?", f":{7667 + int(digits or 0)}?")


BIG = 16 * 1024 * 1024
LOCKSTEP_TIMEOUT_MS = 5000
LOGGER_RT_PRIO = 90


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


def _socket_count(pid: int) -> int:
    try:
        return sum(
            1 for fd in Path(f"/proc/{pid}/fd").iterdir() if os.readlink(fd).startswith("socket:")
        )
    except OSError:
        return 0


def wait_listening(proc: subprocess.Popen[bytes], timeout_s: float = 60.0) -> None:
    """Wait until ``proc`` has a socket open (LCM), then a moment for its subscriptions;
    return at once if it exited, and after ``timeout_s`` in any case."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        if _socket_count(proc.pid) >= 1:
            time.sleep(1.0)
            return
        time.sleep(0.05)


class Rig:
    """A rig session writing into ``out_dir``; use as a context manager or start()/stop()."""

    def __init__(
        self,
        out_dir: Path,
        *,
        config: str = "sma",
        mode: str = "lockstep",
        ctrl_mode: str | None = None,
        seed: int = 1,
        temp_degc: float = 30.0,
        iface: str = "vcan0",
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
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.iface = iface
        self.mode = mode
        self.ctrl_mode = ctrl_mode
        self.lcm_url = lcm_url = lcm_url or lcm_url_for(iface)
        self.env = dict(os.environ, LCM_DEFAULT_URL=lcm_url)
        self.env["PATH"] = f"{VENV_BIN}:{self.env.get('PATH', '/usr/bin:/bin')}"
        self.nodes: dict[str, Node] = {}
        self.missing: list[str] = []
        self.can_log = self.out / "can.log"
        self.lcm_log = self.out / "run.lcmlog"
        self.plant_stats = self.out / "plant_stats.json"

        candump = shutil.which("candump")
        if candump is None:
            raise RuntimeError("candump (can-utils) is not installed")
        self._add("can", [candump, "-l", "-d", "-r", str(BIG), iface], "candump.out")
        self.lcm_stats = self.out / "lcm_stats.json"
        ours = BUILD / "hil_lcm_logger"
        if ours.exists():
            argv = [str(ours), "--lcm", lcm_url, "--stats", str(self.lcm_stats)]
            self._add("lcm", [*argv, str(self.lcm_log)])
        else:
            # lcm-logger keeps LCM's default queue of 30 messages and drops beyond it
            # without a word; the tests check PLANT_TRUTH for gaps either way.
            logger = lcm_tool("lcm-logger")
            if not logger.exists():
                raise RuntimeError(f"{logger} missing: run scripts/bootstrap.sh")
            self.missing.append(f"{ours} (make {ours.relative_to(ROOT)}); using lcm-logger")
            self._add("lcm", [str(logger), "-q", "-f", f"--lcm-url={lcm_url}", str(self.lcm_log)])

        ctrl = BUILD / "rig_ctrl"
        if with_ctrl:
            if ctrl.exists():
                argv = [str(ctrl), "--can", iface]
                if ctrl_mode == "lockstep":
                    argv.append("--lockstep")
                self._add("ctrl", self._pinned(argv + list(ctrl_args), 1))
            else:
                self.missing.append(f"controller {ctrl} (firmware: make build/rig_ctrl)")
        plant = BUILD / "hil_plant"
        if with_plant:
            if plant.exists():
                argv = [
                    str(plant),
                    "--can",
                    iface,
                    "--config",
                    config,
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
                    "--lcm",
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
        rig_cli = VENV_BIN / "rig"
        if with_bridge is None:
            with_bridge = rig_cli.exists() and self._has_bridge(rig_cli)
            if not with_bridge:
                self.missing.append("bridge `rig bridge` (host_tools)")
        if with_bridge:
            argv = [str(rig_cli), "bridge", "-i", "socketcan", "-c", iface, "--lcm-url", lcm_url]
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
            # ping-ponging on both vCPUs would otherwise leave them ~5 % of the CPU (measured:
            # a bridge below them handled ~30 frames/s in the TCG guest and had a backlog of
            # thousands at the stop). In real time they stay below, so they do not add to the
            # loops' latency (their deep buffers absorb the wait).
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
                cwd=self.out if name == "can" else ROOT,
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
        """Wait until the process has opened its socket(s), so no early frame is missed."""
        assert node.proc is not None
        want = 2 if node.name == "bridge" else 1
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if node.proc.poll() is not None:
                raise RuntimeError(
                    f"{node.name} exited with {node.proc.returncode} at start; see {node.log}:\n"
                    + node.log.read_text(errors="replace")[-2000:]
                )
            if _socket_count(node.proc.pid) >= want:
                time.sleep(0.2)  # socket() to bind() and the receive loop
                return
            time.sleep(0.05)
        if node.name in ("can", "lcm"):
            raise RuntimeError(f"{node.name} did not open its socket within {timeout_s} s")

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
            "iface": self.iface,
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
        return json.loads(self.plant_stats.read_text())


class Host:
    """The host node: commands to the controller over CAN, E2E-protected, and the
    controller's state from its CTRL_STATUS / CTRL_TELEM_SPEED frames (kernel-filtered)."""

    def __init__(self, iface: str = "vcan0", thermo: bool = False) -> None:
        """``thermo``: also follow the plant's thermocouple frames (temps, simulated time)."""
        ids = (0x020, 0x300, 0x118) if thermo else (0x020, 0x300)
        self.bus = canraw.RawCan(iface, rcvbuf=0, loopback=False, ids=())
        self.rx = canraw.RawCan(iface, rcvbuf=1 << 20, loopback=False, ids=ids)
        self.enc = rigbus.Encoder()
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
        self._hb_id, hb = self.enc.encode("HOST_HEARTBEAT", Session=self.session)
        self._hb = bytearray(hb)
        self._hb_alive = 0
        self._hb_stop = threading.Event()
        self._beat()  # the first one before any command
        self._hb_thread = threading.Thread(target=self._heartbeat, daemon=True)
        self._hb_thread.start()

    def _beat(self) -> None:
        # encoded once (cantools is slow in the guest): only the counter and the CRC change
        self._hb[1] = (self._hb[1] & 0xF0) | self._hb_alive
        self._hb[0] = rigbus.frame_crc(self._hb_id, self._hb)
        self._hb_alive = (self._hb_alive + 1) & 0x0F
        self.bus.send(self._hb_id, bytes(self._hb))

    def _heartbeat(self) -> None:
        while not self._hb_stop.wait(0.1):
            try:
                self._beat()
            except OSError:  # the bus went away (close): nothing left to keep alive
                return

    def silence(self) -> None:
        """Stop the heartbeat (a host that died): the controller reports HOST_LOST."""
        self._hb_stop.set()
        self._hb_thread.join(timeout=1.0)

    def close(self) -> None:
        self.silence()
        self.bus.close()
        self.rx.close()

    def poll(self, timeout_s: float = 0.0) -> None:
        """Read the controller's state frames that are waiting (at most ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        while True:
            fr = self.rx.recv(max(0.0, deadline - time.monotonic()))
            if fr is None:
                return
            # Decoded by hand (layouts of firmware/rig.dbc): cantools costs ~1 ms a frame in
            # the TCG guest, and this may run beside a busy rig.
            if not rigbus.crc_ok(fr.can_id, fr.data):
                continue
            v = int.from_bytes(fr.data, "little")
            if fr.can_id == 0x118:  # PLANT_THERMO
                self.tc_degc = (
                    ((v >> 32) & 0xFFFF) * 0.01 - 100.0,
                    ((v >> 48) & 0xFFFF) * 0.01 - 100.0,
                )
                tick = (v >> 16) & 0xFFFF
                if tick < self._tick_last:
                    self._tick_hi += 1 << 16
                self._tick_last = tick
                self.sim_s = (self._tick_hi + tick) * 1e-3
                continue
            self.state = (v >> 12) & 0xF
            if fr.can_id == 0x020:  # CTRL_STATUS
                self.faults = (v >> 16) & 0xFFFFFFFF
            else:  # CTRL_TELEM_SPEED
                est = (v >> 16) & 0xFFFF
                self.speed_hz = (est - 65536 if est >= 32768 else est) * 1e-3

    def wait_speed(self, target_hz: float, tol_hz: float, timeout_s: float) -> float:
        """Block until the controller's speed estimate is within tol of the target."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.poll(0.05)
            if abs(self.speed_hz - target_hz) <= tol_hz:
                return self.speed_hz
        raise TimeoutError(f"speed {self.speed_hz:.3f} Hz, not {target_hz} Hz, after {timeout_s} s")

    def wait_state(self, wanted: set[str], timeout_s: float) -> str:
        """Block until the controller reports one of ``wanted`` (names); return it."""
        codes = {v: k for k, v in rigbus.STATES.items()}
        want = {codes[w] for w in wanted}
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.poll(0.05)
            if self.state in want:
                return rigbus.STATES[self.state]
        now = rigbus.STATES.get(self.state, "none") if self.state is not None else "none"
        raise TimeoutError(f"controller not in {sorted(wanted)} after {timeout_s} s (is {now})")

    def send(self, name: str, **signals: float) -> None:
        can_id, data = self.enc.encode(name, **signals)
        self.bus.send(can_id, data)
        self.last_sent[can_id] = data

    def command(self, request: str, target_hz: float = 0.0, ramp_hz_s: float = 0.0) -> None:
        self.send(
            "HOST_CMD",
            Request=rigbus.REQUESTS[request],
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="run folder (relative to the project)")
    parser.add_argument("--config", default="sma")
    parser.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--temp-degc", type=float, default=30.0)
    parser.add_argument("--iface", default="vcan0")
    parser.add_argument("--scenario", default=None, help="scenario file for `rig run`")
    parser.add_argument(
        "--bridge-max-rate-hz",
        type=float,
        default=None,
        help="bridge receives only frames sent at this rate or slower (rig bridge --max-rate-hz)",
    )
    parser.add_argument("command", nargs=argparse.REMAINDER)
    args = parser.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    out = (ROOT / args.out).resolve()
    if args.scenario:
        rig_cli = VENV_BIN / "rig"
        if not rig_cli.exists():
            print("rig: --scenario needs the host tools' `rig` command", file=sys.stderr)
            return 2
        command = [str(rig_cli), "run", args.scenario, *command]
    if not command:
        print("rig: nothing to run (give --scenario FILE or -- COMMAND)", file=sys.stderr)
        return 2
    rig = Rig(
        out,
        config=args.config,
        mode=args.mode,
        seed=args.seed,
        temp_degc=args.temp_degc,
        iface=args.iface,
        bridge_max_rate_hz=args.bridge_max_rate_hz,
    )
    for what in rig.missing:
        print(f"rig: not started, missing: {what}", file=sys.stderr)
    try:
        rig.start(plant=False)
        env = dict(rig.env, HIL_RUN_DIR=str(out))
        proc = subprocess.Popen(command, cwd=ROOT, env=env)
        if "plant" in rig.nodes:
            # The plant starts once the command listens on LCM: simulated time starts with
            # the scenario. Otherwise the plant would tick at rest, heaters off, through the
            # command's start-up (~15 simulated s in a TCG guest), and a run meant at 70 degC
            # would begin with chambers that had cooled towards the ambient.
            wait_listening(proc)
            rig.start_node("plant")
        rc = proc.wait()
    finally:
        rig.stop()
        write_run_meta(out, args, command)
    bad = rig.failed_nodes()
    for what in bad:
        print(f"rig: node failed: {what}", file=sys.stderr)
    print(f"rig: CAN log {rig.can_log}, LCM log {rig.lcm_log}", file=sys.stderr)
    return rc if rc != 0 else (3 if bad else 0)


def write_run_meta(out: Path, args: argparse.Namespace, command: list[str]) -> None:
    """The run folder's sidecar (rig_host.runmeta): what `rig analyze` / `rig report` read."""
    from rig_host import runmeta

    runmeta.write(
        out,
        runmeta.RunMeta(
            config=args.config if args.config in runmeta.CONFIGS else None,
            temp_degc=args.temp_degc,
            seed=args.seed,
            scenario=args.scenario,
            source="hil",
            speed="controlled",
            mode=args.mode,
            command=command,
        ),
    )


if __name__ == "__main__":
    sys.exit(main())
