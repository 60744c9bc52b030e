"""The rig environment: run a command on a real SocketCAN bus, host vcan or the HIL VM.

The rig environment every HIL command sees, whichever backend provides it:

- SocketCAN interfaces ``vcan0`` and ``vcan1``, up (two buses, so two rigs can run side by
  side);
- ``lo`` up with a multicast route (``224.0.0.0/4 dev lo``) so LCM's udpm provider works and
  its traffic never leaves the machine;
- ``net.core.rmem_max`` / ``wmem_max`` at 16 MiB where the backend can raise them, so CAN and
  LCM receivers can size their buffers for bursts;
- the project root as working directory, the project's ``.venv/bin`` first on ``PATH``, and
  ``HIL_INSIDE`` set to the backend name (``vm`` or ``host``).

Backends:

``vm``   Debian's stock kernel (``scripts/vm/fetch_kernel.sh``) under ``qemu-system-x86_64``
         with TCG, the host's ``/`` read-only over 9p, the project folder writable over 9p at
         its host path, no network device. The command's exit status comes back through a
         file on the writable share. Boot costs about 10 s, so callers batch work into one VM.
``host`` the host kernel has CAN (``socket(AF_CAN)`` works): as root, a private network
         namespace with its own ``vcan0`` and ``vcan1``; otherwise existing ``vcan0`` and
         ``vcan1`` are used as they are.

Every run keeps its files under ``out/<run>/`` (console log, job script, exit status).
"""

from __future__ import annotations

import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from rig_host.errors import RigError
from rig_host.lcmtypes import repo_root

RMEM_MAX = 16 * 1024 * 1024

# Exit statuses of the guest's stage 2 when the rig environment could not be set up.
GUEST_SETUP_ERRORS = {
    201: "lo could not be brought up",
    202: "the multicast route on lo could not be added",
    203: "vcan0/vcan1 could not be created",
    204: "the project folder is not reachable in the guest",
}


# Exit status of `rig hil` when the environment itself failed (as `env` and `timeout` use
# it): distinct from every status the command run inside can return.
EXIT_ENVIRONMENT = 125


class HarnessError(RigError):
    """The rig environment could not be provided (VM does not boot, no kernel, ...)."""

    def __init__(self, message: str) -> None:
        super().__init__(message, exit_code=EXIT_ENVIRONMENT)


def project_root() -> Path:
    """The project checkout (build/, .venv, scripts/vm/): the VM and the nodes need it."""
    root = repo_root()
    if root is None:
        raise HarnessError("the HIL rig needs the project checkout (build/, scripts/vm/)")
    return root


@dataclass
class RunResult:
    """Outcome of one command run in the rig environment."""

    returncode: int
    backend: str
    run_dir: Path
    console_log: Path
    wall_s: float
    boot_s: float | None  # VM: qemu start until the guest's rig network was up


def host_has_can() -> bool:
    """True when this kernel offers raw CAN sockets (vcan may still be missing)."""
    af_can = getattr(socket, "AF_CAN", None)
    if af_can is None:
        return False
    try:
        sock = socket.socket(af_can, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError:
        return False
    sock.close()
    return True


def _host_can_create_vcan() -> bool:
    """True when we may create a vcan device in a private network namespace (root + vcan)."""
    if os.geteuid() != 0 or not host_has_can() or shutil.which("ip") is None:
        return False
    ns = f"hilprobe{os.getpid()}"
    try:
        if subprocess.run(["ip", "netns", "add", ns], capture_output=True).returncode != 0:
            return False
        probe = subprocess.run(
            ["ip", "-n", ns, "link", "add", "dev", "vcan0", "type", "vcan"], capture_output=True
        )
        return probe.returncode == 0
    finally:
        subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def _host_has_vcan0() -> bool:
    return host_has_can() and all(Path(f"/sys/class/net/{b}").exists() for b in ("vcan0", "vcan1"))


def choose_backend(requested: str = "auto") -> str:
    """Resolve ``auto`` to ``host`` (kernel has vcan) or ``vm``; validate explicit choices."""
    if requested not in ("auto", "vm", "host"):
        raise HarnessError(f"unknown backend {requested!r} (auto, vm or host)")
    env = os.environ.get("HIL_BACKEND")
    if requested == "auto" and env:
        requested = env
    if requested == "auto":
        return "host" if (_host_can_create_vcan() or _host_has_vcan0()) else "vm"
    if requested == "host" and not (_host_can_create_vcan() or _host_has_vcan0()):
        raise HarnessError(
            "backend 'host' needs a kernel with vcan: as root it creates vcan0 in a private "
            "network namespace, otherwise it needs an existing vcan0 "
            "(sudo modprobe vcan, then for vcan0 and vcan1: sudo ip link add dev vcanN type "
            "vcan && sudo ip link set vcanN up)"
        )
    return requested


def new_run_dir(name: str | None = None, parent: Path | None = None) -> Path:
    """Create and return out/<name> (default: hil-<date>-<time>-<pid>)."""
    parent = parent or project_root() / "out"
    if name is None:
        name = time.strftime("hil-%Y%m%d-%H%M%S") + f"-{os.getpid()}"
    run_dir = parent / name
    run_dir.mkdir(parents=True, exist_ok=True)
    return run_dir


def _job_script(cmd: list[str] | str) -> str:
    line = cmd if isinstance(cmd, str) else shlex.join(cmd)
    return f"# written by rig_host.hil.environment\n{line}\n"


def _env_script(env: dict[str, str]) -> str:
    return "".join(f"export {k}={shlex.quote(v)}\n" for k, v in sorted(env.items()))


def _pump(stream: object, sink_path: Path, echo: bool) -> None:
    """Copy a child's output to a log file (and optionally to our stdout) as it comes."""
    assert hasattr(stream, "readline")
    with sink_path.open("wb") as sink:
        for line in iter(stream.readline, b""):  # type: ignore[attr-defined]
            line = line.replace(b"\r\n", b"\n")
            sink.write(line)
            sink.flush()
            if echo:
                sys.stdout.buffer.write(line)
                sys.stdout.flush()


def vm_kernel() -> tuple[Path, Path]:
    """Return (vmlinuz, initramfs), fetching the kernel and building the initramfs if needed."""
    root = project_root()
    vm_cache = root / ".cache" / "vm"
    build = root / "scripts" / "vm" / "build_initramfs.sh"
    proc = subprocess.run([str(build)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise HarnessError(
            "cannot prepare the HIL VM (scripts/vm/build_initramfs.sh failed):\n"
            + proc.stdout
            + proc.stderr
        )
    env: dict[str, str] = {}
    for line in (vm_cache / "kernel.env").read_text().splitlines():
        key, _, value = line.partition("=")
        env[key] = value
    vmlinuz = Path(env["VM_VMLINUZ"])
    if not vmlinuz.is_absolute():
        vmlinuz = root / vmlinuz
    return vmlinuz, vm_cache / "initramfs.cpio.gz"


def qemu_command(vmlinuz: Path, initrd: Path, job_rel: str, memory_mb: int, cpus: int) -> list[str]:
    qemu = shutil.which("qemu-system-x86_64")
    if qemu is None:
        raise HarnessError("qemu-system-x86_64 is not installed (apt-get install qemu-system-x86)")
    root = project_root()
    append = f"console=ttyS0 quiet panic=-1 hil_root={root} hil_job={job_rel}"
    return [
        qemu,
        # A stock Debian guest kernel hangs under KVM here; TCG boots it in ~10 s.
        "-accel",
        "tcg,thread=multi",
        # numpy needs x86-64-v2+ instructions; the default qemu64 model lacks them.
        "-cpu",
        "max",
        "-m",
        str(memory_mb),
        "-smp",
        str(cpus),
        "-nographic",
        "-no-reboot",
        "-nic",
        "none",  # no network device: nothing can leave the VM
        "-kernel",
        str(vmlinuz),
        "-initrd",
        str(initrd),
        "-append",
        append,
        "-virtfs",
        "local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap",
        "-virtfs",
        f"local,path={root},mount_tag=project,security_model=none,multidevs=remap",
    ]


def _run_vm(
    cmd: list[str] | str,
    run_dir: Path,
    env: dict[str, str],
    timeout_s: float,
    echo: bool,
    memory_mb: int = 1024,
    cpus: int = 2,
) -> RunResult:
    root = project_root()
    try:
        job_rel = str(run_dir.resolve().relative_to(root)) + "/vm"
    except ValueError as exc:
        raise HarnessError(f"run folder {run_dir} must be inside the project {root}") from exc
    job = root / job_rel
    job.mkdir(parents=True, exist_ok=True)
    for stale in ("rc", "rc.tmp", "booted"):
        (job / stale).unlink(missing_ok=True)
    (job / "cmd.sh").write_text(_job_script(cmd))
    (job / "env.sh").write_text(_env_script(env))
    vmlinuz, initrd = vm_kernel()
    argv = qemu_command(vmlinuz, initrd, job_rel, memory_mb, cpus)
    (job / "qemu.argv").write_text(shlex.join(argv) + "\n")
    console = run_dir / "console.log"
    t0 = time.monotonic()
    proc = subprocess.Popen(
        argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT
    )
    pump = threading.Thread(target=_pump, args=(proc.stdout, console, echo), daemon=True)
    pump.start()
    boot_s: float | None = None
    timed_out = False
    while proc.poll() is None:
        if boot_s is None and (job / "booted").exists():
            boot_s = time.monotonic() - t0
        if time.monotonic() - t0 > timeout_s:
            timed_out = True
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            break
        time.sleep(0.05)
    pump.join(5)
    wall_s = time.monotonic() - t0
    if boot_s is None and (job / "booted").exists():
        boot_s = wall_s
    tail = console.read_text(errors="replace")[-3000:] if console.exists() else ""
    if timed_out:
        raise HarnessError(
            f"HIL VM did not finish within {timeout_s:.0f} s (killed); console log: {console}\n"
            + tail
        )
    rc_file = job / "rc"
    if not rc_file.exists():
        what = "booted but" if boot_s is not None else "did not boot:"
        raise HarnessError(
            f"HIL VM {what} wrote no exit status (qemu exit {proc.returncode}); "
            f"console log: {console}\n{tail}"
        )
    rc = int(rc_file.read_text().strip() or "255")
    if rc in GUEST_SETUP_ERRORS and boot_s is None:
        raise HarnessError(f"HIL VM: {GUEST_SETUP_ERRORS[rc]}; console log: {console}\n{tail}")
    return RunResult(rc, "vm", run_dir, console, wall_s, boot_s)


def _run_host(
    cmd: list[str] | str, run_dir: Path, env: dict[str, str], timeout_s: float, echo: bool
) -> RunResult:
    script = run_dir / "host_cmd.sh"
    script.write_text(_job_script(cmd))
    root = project_root()
    full_env = dict(os.environ)
    full_env.update(env)
    full_env["HIL_INSIDE"] = "host"
    full_env["HIL_ROOT"] = str(root)
    full_env["PATH"] = f"{root / '.venv' / 'bin'}:{full_env.get('PATH', '/usr/bin:/bin')}"
    argv = ["sh", str(script)]
    ns = None
    if _host_can_create_vcan():
        # A private namespace: its own vcan0 and lo, so multicast stays inside it.
        ns = f"hil{os.getpid()}"
        setup = [
            ["ip", "netns", "add", ns],
            ["ip", "-n", ns, "link", "set", "lo", "up"],
            ["ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", "lo"],
            ["ip", "-n", ns, "link", "add", "dev", "vcan0", "type", "vcan"],
            ["ip", "-n", ns, "link", "set", "vcan0", "up"],
            ["ip", "-n", ns, "link", "add", "dev", "vcan1", "type", "vcan"],
            ["ip", "-n", ns, "link", "set", "vcan1", "up"],
        ]
        for step in setup:
            res = subprocess.run(step, capture_output=True, text=True)
            if res.returncode != 0:
                subprocess.run(["ip", "netns", "del", ns], capture_output=True)
                raise HarnessError(f"host backend: {shlex.join(step)} failed: {res.stderr}")
        argv = ["ip", "netns", "exec", ns, *argv]
    console = run_dir / "console.log"
    t0 = time.monotonic()
    try:
        proc = subprocess.Popen(
            argv,
            cwd=root,
            env=full_env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        pump = threading.Thread(target=_pump, args=(proc.stdout, console, echo), daemon=True)
        pump.start()
        try:
            rc = proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            raise HarnessError(f"HIL command did not finish within {timeout_s:.0f} s") from None
        pump.join(5)
    finally:
        if ns is not None:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
    return RunResult(rc, "host", run_dir, console, time.monotonic() - t0, None)


def run(
    cmd: list[str] | str,
    *,
    run_dir: Path | None = None,
    backend: str = "auto",
    env: dict[str, str] | None = None,
    timeout_s: float = 900.0,
    echo: bool = False,
) -> RunResult:
    """Run ``cmd`` (argv list or one shell line) in the rig environment; return its status.

    Raises HarnessError when the environment cannot be provided (the VM does not boot, the
    kernel cannot be fetched, the run exceeds ``timeout_s``). The command's own failure is
    not an exception: it is ``RunResult.returncode``.
    """
    run_dir = run_dir or new_run_dir()
    run_dir.mkdir(parents=True, exist_ok=True)
    chosen = choose_backend(backend)
    if chosen == "vm":
        return _run_vm(cmd, run_dir, env or {}, timeout_s, echo)
    return _run_host(cmd, run_dir, env or {}, timeout_s, echo)


def inside_rig() -> str | None:
    """The backend name when this process already runs in the rig environment, else None."""
    return os.environ.get("HIL_INSIDE") or None
