"""`rig hil`: commands and rig sessions on a real SocketCAN bus (host vcan or the HIL VM).

  rig hil exec [--backend B] [--run NAME] -- COMMAND [ARG...]
      COMMAND in the rig environment (vcan0/vcan1 up, LCM multicast on lo, 16 MiB socket
      buffers, the project root as working directory); its status is this command's status.
  rig hil session [--config sma|steel] [--params FILE] [--mode lockstep|realtime] [--temp-degc T]
                  [--scenario FILE | -- COMMAND [ARG...]] [--run NAME]
      One rig session (loggers, controller, plant node, bridge) running the scenario on the
      plant's clock, or COMMAND while the rig is up; logs in out/NAME/.
  rig hil bench   real-time latency and lockstep throughput (make bench-hil)

Exit status: the command's or session's own; 125 when the rig environment itself failed
(the VM did not boot, no kernel with CAN and no VM).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from rig_host.cli_args import integer, number, renamed
from rig_host.hil import environment
from rig_host.scenario import RIG_TEMP_RANGE_DEGC as TEMP_RANGE_DEGC


def _command(rest: list[str]) -> list[str]:
    return rest[1:] if rest[:1] == ["--"] else rest


def cmd_exec(args: argparse.Namespace) -> int:
    command = _command(args.argv)
    if not command:
        raise environment.HarnessError("nothing to run: rig hil exec -- COMMAND [ARG...]")
    root = environment.project_root()
    run_dir = environment.new_run_dir(args.run)
    res = environment.run(
        command,
        run_dir=run_dir,
        backend=args.backend,
        timeout_s=args.timeout_s,
        echo=not args.quiet,
    )
    boot = f", boot {res.boot_s:.1f} s" if res.boot_s is not None else ""
    print(
        f"rig hil: {shlex.join(command)}\nrig hil: backend {res.backend}{boot}, "
        f"wall {res.wall_s:.1f} s, exit {res.returncode}; "
        f"files in {res.run_dir.relative_to(root)}/",
        file=sys.stderr,
    )
    return res.returncode


def cmd_session(args: argparse.Namespace) -> int:
    from rig_host.hil.session import SessionSpec, run_sessions

    command = tuple(_command(args.argv))
    if not args.scenario and not command:
        raise environment.HarnessError("nothing to run: give --scenario FILE or -- COMMAND")
    if args.scenario and command:
        raise environment.HarnessError("give --scenario FILE or -- COMMAND, not both")
    run_dir = environment.new_run_dir(args.run)
    spec = SessionSpec(
        out_dir=str(run_dir),
        config=args.config,
        params=str(Path(args.params).resolve()) if args.params else None,
        mode=args.mode,
        seed=args.seed,
        temp_degc=args.temp_degc,
        channel=args.channel,
        scenario=args.scenario,
        command=command,
        bridge_max_rate_hz=args.bridge_max_rate_hz,
    )
    (status,) = run_sessions(
        [spec],
        run_dir=run_dir / "rig",
        backend=args.backend,
        timeout_s=args.timeout_s,
        echo=not args.quiet,
    ) or [3]
    print(f"rig hil: session exit {status}; files in {run_dir}/", file=sys.stderr)
    return status


def cmd_bench(args: argparse.Namespace) -> int:
    from rig_host.hil import bench

    return bench.outside(args)


def add_parser(sub: Any) -> None:
    """Register `rig hil` and its subcommands on the `rig` parser's subparsers."""
    h = sub.add_parser(
        "hil",
        help="commands and rig sessions on a real SocketCAN bus (host vcan or the VM)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    hs = h.add_subparsers(dest="hil_command", required=True, metavar="HIL_COMMAND")

    def common(p: argparse.ArgumentParser, timeout_s: float) -> None:
        p.add_argument("--backend", default="auto", choices=("auto", "vm", "host"))
        p.add_argument("--run", default=None, help="run name: files go to out/<run>/")
        p.add_argument(
            "--timeout-s",
            type=number(1.0, 86400.0, "s"),
            default=timeout_s,
            metavar="S",
            help="wall-time limit [s]",
        )
        p.add_argument("--quiet", action="store_true", help="do not echo the console")
        renamed(p, "--timeout", "--timeout-s")

    e = hs.add_parser("exec", help="a command in the rig environment")
    common(e, 1800.0)
    e.add_argument("argv", nargs=argparse.REMAINDER, metavar="COMMAND", help="-- COMMAND ...")
    e.set_defaults(func=cmd_exec)

    s = hs.add_parser("session", help="a rig session running a scenario or a command")
    common(s, 1800.0)
    s.add_argument("--config", default="sma", choices=("sma", "steel"))
    s.add_argument(
        "--params",
        metavar="FILE",
        help="plant configuration file the plant node runs (base = the --config set, plus "
        "fields: e.g. the rig's twin hil_plant/configs/sma_rig.cfg)",
    )
    s.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"))
    s.add_argument("--seed", type=integer(0, 2**64 - 1), default=1)
    s.add_argument(
        "--temp-degc",
        type=number(*TEMP_RANGE_DEGC, "degC"),
        default=30.0,
        help="initial chamber temperature [degC]",
    )
    s.add_argument("-c", "--channel", default="vcan0", help="SocketCAN interface (vcan0)")
    s.add_argument("--scenario", default=None, help="scenario file (TOML), on the plant's clock")
    s.add_argument(
        "--bridge-max-rate-hz",
        type=number(1e-3, 1e5, "Hz"),
        default=None,
        metavar="HZ",
        help="the bridge receives only frames sent at this rate or slower",
    )
    s.add_argument("argv", nargs=argparse.REMAINDER, metavar="COMMAND", help="-- COMMAND ...")
    s.set_defaults(func=cmd_session)

    b = hs.add_parser("bench", help="real-time latency and lockstep throughput (make bench-hil)")
    b.add_argument("--rt-s", type=number(0.1, 3600.0, "s"), default=20.0, help="real-time run [s]")
    b.add_argument(
        "--baseline-s", type=number(0.1, 3600.0, "s"), default=5.0, help="bare timer loop [s]"
    )
    b.add_argument(
        "--lockstep-s", type=number(0.1, 3600.0, "s"), default=20.0, help="simulated lockstep [s]"
    )
    b.set_defaults(func=cmd_bench)
