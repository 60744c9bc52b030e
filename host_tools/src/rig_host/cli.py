"""`rig`: the host tools' one command line. `rig COMMAND --help` documents each command.

Exit status: 0 ok; 1 checks failed (`rig report --strict`); 2 bad input (missing or bad
file, field, argument); 3 runtime failure (a tool or runner failed); 4 results written, but
the input had problems (truncated/corrupt log, bad CSV rows: readable data kept, problems
listed); 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

from rig_host import cli_args
from rig_host.cli_args import OneLineParser, integer, number, renamed
from rig_host.errors import (
    EXIT_CHECKS_FAILED,
    EXIT_INPUT_PROBLEMS,
    EXIT_INTERRUPTED,
    EXIT_RUNTIME,
    RigError,
)

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=16777216"
DURATION_MAX_S = 1e7  # [s] --duration-s of bridge and log (about 4 months)
TEMP_RANGE_DEGC = (-20.0, 120.0)  # [degC] --temp-degc, and temp_c in a run's metadata


def _lcm_url(arg: str | None) -> str:
    return arg or os.environ.get("LCM_DEFAULT_URL") or DEFAULT_LCM_URL


def _lcm(url: str) -> Any:
    from rig_host.runner import open_lcm

    return open_lcm(url)


class _StopFlag:
    """Set by SIGTERM (and SIGINT where Ctrl-C should end a loop rather than raise)."""

    def __init__(self, sigint: bool) -> None:
        self.stop = False
        self._old = {signal.SIGTERM: signal.signal(signal.SIGTERM, self._set)}
        if sigint:
            self._old[signal.SIGINT] = signal.signal(signal.SIGINT, self._set)

    def restore(self) -> None:
        """Put back the handlers that were there before."""
        for sig, handler in self._old.items():
            signal.signal(sig, handler)

    def _set(self, signum: int, frame: object) -> None:
        self.stop = True

    def __call__(self) -> bool:
        return self.stop


# ---------------------------------------------------------------- bridge


def cmd_bridge(args: argparse.Namespace) -> int:
    import can

    from rig_host import canbus, protocol
    from rig_host.bridge import Bridge

    spec = canbus.bus_spec(args)
    if spec is None:
        raise RigError("rig bridge needs a bus: -c/--channel CHANNEL [-i INTERFACE]")
    db = protocol.load_dbc(args.dbc)
    if args.nice:
        os.nice(args.nice)  # a monitor: it must not take CPU from plant and controller
    url = _lcm_url(args.lcm_url)
    lc = _lcm(url)

    filters = protocol.slow_frame_filters(db, args.max_rate_hz) if args.max_rate_hz else None

    def factory() -> can.BusABC:
        return canbus.open_bus(spec, can_filters=filters)

    can_log_path = cli_args.out_file(args.can_log, "--can-log") if args.can_log else None
    bus = factory()
    can_log = None
    if can_log_path is not None:
        try:
            can_log = can.Logger(str(can_log_path))
        except (OSError, ValueError) as exc:
            bus.shutdown()
            raise RigError(f"--can-log {can_log_path}: {exc}") from None
    bridge = Bridge(bus, lc, db, bus_factory=factory, can_log=can_log, generic=args.generic)
    stop = _StopFlag(sigint=True)
    deadline = time.monotonic() + args.duration_s if args.duration_s is not None else None

    def should_stop() -> bool:
        return stop() or (deadline is not None and time.monotonic() >= deadline)

    rcvbuf = getattr(bus, "rcvbuf_bytes", None)
    # after the bus is bound: rig_host.hil.session waits for this line (BRIDGE_READY_LINE)
    print(
        f"rig bridge: {spec} <-> {url}" + (f" (rcvbuf {rcvbuf} B)" if rcvbuf else ""),
        file=sys.stderr,
    )
    try:
        stats = bridge.run(should_stop, stats_period_s=args.stats_period_s)
    finally:
        stop.restore()
        if can_log is not None:
            can_log.stop()
        bridge.bus.shutdown()
    print(json.dumps(stats.as_dict()), file=sys.stderr)
    return 0


# ---------------------------------------------------------------- run / log


def cmd_run(args: argparse.Namespace) -> int:
    from rig_host import scenario
    from rig_host.runner import Recorder, run_scenario

    sc = scenario.load(args.scenario)
    if args.dry_run:
        for c in sc.commands:
            print(f"{c.t_s:9.2f} s  {c.command:12s} {json.dumps(c.args)}  [{c.label}]")
        print(f"{sc.duration_s:9.2f} s  end ({len(sc.commands)} commands)")
        return 0
    run_id = args.name or f"{Path(args.scenario).stem}-{time.strftime('%Y%m%d-%H%M%S')}"
    out_dir = cli_args.out_dir(Path(args.out or "out") / run_id)
    from rig_host import canbus

    url = _lcm_url(args.lcm_url)
    lc = _lcm(url)
    bus = canbus.bus_spec(args)
    rec = None if args.logger == "none" else Recorder(out_dir, url, lc, bus, args.logger)
    show = sys.stderr if (args.progress or sys.stderr.isatty()) else None

    def on_term(signum: int, frame: object) -> None:
        raise KeyboardInterrupt  # SIGTERM ends a run like Ctrl-C: stop sent, logs closed

    old_term = signal.signal(signal.SIGTERM, on_term)
    try:
        result = run_scenario(
            sc,
            lc,
            url,
            out_dir,
            run_id,
            scenario_path=Path(args.scenario),
            recorder=rec,
            clock=args.clock,
            stall_s=args.stall_s,
            progress=show,
        )
    finally:
        signal.signal(signal.SIGTERM, old_term)
    if result.completed:
        return 0
    return EXIT_INTERRUPTED if result.reason == "interrupted" else EXIT_RUNTIME


def cmd_log(args: argparse.Namespace) -> int:
    from rig_host import canbus
    from rig_host.runner import Recorder, handle

    url = _lcm_url(args.lcm_url)
    lc = _lcm(url)
    bus = canbus.bus_spec(args)
    rec = Recorder(cli_args.out_dir(args.out), url, lc, bus, args.logger)
    stop = _StopFlag(sigint=True)
    deadline = time.monotonic() + args.duration_s if args.duration_s is not None else None
    rec.start()
    try:
        while not stop() and (deadline is None or time.monotonic() < deadline):
            handle(lc, 0.1)
    finally:
        stop.restore()
        rec.stop()
    print(f"rig log: {rec.lcm_path}" + (f", {rec.can_path}" if bus else ""), file=sys.stderr)
    return 0


# ---------------------------------------------------------------- analyze / report / demo


def _meta_temp(path: str, text: str | None) -> float | None:
    """temp_c from a run's metadata (CSV '# temp_c = ..', RUN_START marker, sidecar): a number
    in TEMP_RANGE_DEGC, else a RigError naming the file."""
    if text is None or str(text).strip() == "":
        return None
    lo, hi = TEMP_RANGE_DEGC
    try:
        v = float(text)
    except ValueError:
        raise RigError(f"{path}: metadata temp_c {text!r}: not a number") from None
    if not math.isfinite(v) or not lo <= v <= hi:
        raise RigError(f"{path}: metadata temp_c {text!r}: outside {lo:g}..{hi:g} degC")
    return v


def _load_and_analyze(
    path: str, config: str | None, temp_degc: float | None, kind: str | None = None
) -> tuple[Any, Any]:
    """A run with its metadata: the command line's, else its sidecar's (runmeta), else what
    the log itself carries (CSV `# key = value` lines, the RUN_START marker). Nothing is
    guessed from the file name; a run with no configuration says so."""
    from rig_host import analysis, logio, paper, runmeta

    data = logio.load_run(path)
    side = runmeta.read(path)
    if side is not None:
        data.meta.update(side.analysis_meta())
    if config:
        data.meta["config"] = config
    if temp_degc is not None:
        data.meta["temp_c"] = f"{temp_degc:g}"
    if "config" not in data.meta:
        print(f"rig: warning: {runmeta.missing_warning(path)}", file=sys.stderr)
    key = None
    if "config" in data.meta:
        config_name = data.meta["config"].strip().lower()
        if config_name not in ("steel", "sma"):
            raise RigError(f"{path}: metadata config {data.meta['config']!r}: not steel or sma")
        key = paper.config_key(config_name, _meta_temp(path, data.meta.get("temp_c")))
    ref = None
    if key in paper.TABLE3:
        ref = {m: r.speed_hz for m, r in paper.TABLE3[key].items() if r is not None} or None
        if ref and len(ref) < 4:
            ref = {**analysis.NOMINAL_MODES_HZ, **ref}
    label = Path(path).stem if Path(path).stem != "run" else Path(path).parent.name
    return analysis.analyze(data, label=label, reference_hz=ref, kind=kind), data


def _report_issues(results: list[Any]) -> int:
    n = 0
    for res in results:
        for issue in res.issues:
            print(f"rig: {issue}", file=sys.stderr)
            n += 1
    if n:
        print(f"rig: {n} input problem(s); results are from the readable part", file=sys.stderr)
    return n


def cmd_analyze(args: argparse.Namespace) -> int:
    from rig_host import progress, report

    results = []
    for i, path in progress.each(enumerate(args.logs), len(args.logs), "rig analyze"):
        res, data = _load_and_analyze(path, args.config, args.temp_degc, args.kind)
        out = Path(args.out) if args.out else Path("out") / "analysis" / res.label
        if len(args.logs) > 1 and args.out:
            out = out / f"{i}_{res.label}"
        cli_args.out_dir(out)
        files = report.write_run_report(res, data, out)
        print(f"{path}: {res.kind}; {files['json']}; {files['html']}")
        results.append(res)
    return EXIT_INPUT_PROBLEMS if _report_issues(results) else 0


def cmd_report(args: argparse.Namespace) -> int:
    from rig_host import progress, report

    out = cli_args.out_dir(args.out)
    runs = [
        _load_and_analyze(p, args.config, args.temp_degc, args.kind)
        for p in progress.each(args.runs, len(args.runs), "rig report")
    ]
    rep = report.write_comparison_report(runs, out)
    print(report.peak_table_text(rep["rows"]))
    for c in rep["checks"]:
        print(f"[{c.status:4s}] {c.claim} [{c.tolerance or '-'}]: {c.detail}")
    print(f"{rep['passed']} passed, {rep['failed']} failed; report: {rep['html']}")
    problems = _report_issues([r for r, _ in runs])
    if args.strict and rep["passed"] + rep["failed"] == 0:
        print(
            "rig report: --strict: nothing was judged (no configuration known, or no run of "
            "a kind the paper's values apply to); see --config, --temp-degc, --kind",
            file=sys.stderr,
        )
        return EXIT_CHECKS_FAILED
    if args.strict and rep["failed"]:
        return EXIT_CHECKS_FAILED
    return EXIT_INPUT_PROBLEMS if problems else 0


def cmd_demo(args: argparse.Namespace) -> int:
    from rig_host import report
    from rig_host.demo import run_demo

    t0 = time.monotonic()
    rep = run_demo(
        args.source,
        cli_args.out_dir(args.out),
        Path(args.csv_dir) if args.csv_dir else None,
        args.runner,
        params=[Path(p) for p in args.params],
    )
    print(report.peak_table_text(rep["rows"]))
    for c in rep["checks"]:
        print(f"[{c.status:4s}] {c.claim} [{c.tolerance or '-'}]: {c.detail}")
    print(
        f"demo finished in {time.monotonic() - t0:.1f} s: "
        f"{rep['passed']} passed, {rep['failed']} failed"
    )
    print(f"report: {Path(rep['html']).resolve()}")
    if args.strict and rep["passed"] + rep["failed"] == 0:
        print("rig demo: --strict: nothing was judged", file=sys.stderr)
        return EXIT_CHECKS_FAILED
    return EXIT_CHECKS_FAILED if args.strict and rep["failed"] else 0


def _check_doc(doc: Path, begin: str, end: str) -> None:
    """--doc: a document that can be read and written and has the generated block."""
    try:
        text = doc.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        why = getattr(exc, "strerror", None) or str(exc)
        raise RigError(f"--doc {doc}: cannot read: {why}") from None
    if begin not in text or end not in text:
        raise RigError(f"--doc {doc}: no generated block ({begin} ... {end})")
    if not os.access(doc, os.W_OK):
        raise RigError(f"--doc {doc}: not writable")


def cmd_faults(args: argparse.Namespace) -> int:
    from rig_host import faults

    if args.list:
        for r in faults.ROWS:
            print(f"{r.id:28s} {r.fault or ' '.join(r.events)}")
        return 0
    # outputs before the minute of runs: a folder or document that cannot be written is exit 2
    out = cli_args.out_dir(args.out, "--out")
    if args.doc:
        _check_doc(Path(args.doc), faults.BEGIN, faults.END)
    t0 = time.monotonic()
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    from rig_host.tasks import Engine, EngineOptions

    with Engine(EngineOptions.from_args(args)) as engine:
        results = faults.run_matrix(Path(args.build), out, only=args.only or (), engine=engine)
    jpath, hpath = faults.write_outputs(out, results, when)
    if args.doc:
        faults.write_doc(Path(args.doc), results, when)
    for r in results:
        print(f"[{'pass' if r.passed else 'FAIL'}] {r.id}: {faults.result_text(r)}")
    s = faults.summary(results)
    print(
        f"rig faults: {s['rows_passed']} of {s['rows']} rows pass ({s['rows_open']} open), "
        f"{s['normal_passed']} of {s['normal_runs']} normal runs clean, "
        f"{time.monotonic() - t0:.1f} s; {jpath}, {hpath}"
    )
    failed = s["rows_failed"] + s["normal_runs"] - s["normal_passed"]
    return 1 if args.strict and failed else 0


# ---------------------------------------------------------------- export / check-can


def cmd_export(args: argparse.Namespace) -> int:
    from rig_host import export

    out = Path(args.out) if args.out else export.default_output(args.run, args.to)
    run = export.read_run(args.run, args.dbc)
    # the output is checked before anything is written (exit 2); a write that fails later is 3
    if args.to in ("mf4", "mcap"):
        cli_args.out_file(out, "--out")
    else:
        cli_args.out_dir(out, "--out")
    files = export.export(run, args.to, out)
    n = sum(len(s) for s in run.series)
    print(
        f"rig export: {len(run.series)} series, {n} samples -> "
        + (str(files[0]) if len(files) == 1 else f"{out}/ ({len(files)} files)")
    )
    return EXIT_INPUT_PROBLEMS if _print_issues(run.issues) else 0


def cmd_check_can(args: argparse.Namespace) -> int:
    from rig_host import checkcan, protocol

    rep = checkcan.check(
        args.log,
        args.dbc,
        clock=args.clock,
        cycle_tol=args.cycle_tol,
        bitrate=args.bitrate,
        max_load_pct=args.max_load_pct,
        load_window_s=args.load_window_s,
    )
    names = {m.frame_id: m.name for m in protocol.load_dbc(args.dbc).messages}
    print(checkcan.frame_table(rep, names, every=args.all))
    print(checkcan.id_table(rep))
    print(checkcan.summary_text(rep))
    if args.json:
        checkcan.write_json(rep, Path(args.json))
    problems = _print_issues(rep.issues)
    if not rep.ok:
        return EXIT_CHECKS_FAILED
    return EXIT_INPUT_PROBLEMS if problems else 0


def _print_issues(issues: list[str]) -> int:
    for issue in issues:
        print(f"rig: {issue}", file=sys.stderr)
    return len(issues)


# ---------------------------------------------------------------- parser


def _version() -> str:
    """rig-host's version and where it runs from, with the versions of the tools it uses."""
    from importlib import metadata

    def ver(name: str) -> str:
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"

    import rig_host

    tools = ", ".join(f"{n} {ver(n)}" for n in ("python-can", "cantools", "lcm", "asammdf", "mcap"))
    return f"{ver('rig-host')} ({Path(rig_host.__file__).parent}; {tools})"


def _add_run_conditions(p: argparse.ArgumentParser, whose: str, default: str) -> None:
    """--config, --temp-degc, --kind of `rig analyze` and `rig report`: what the runs are when
    their metadata does not say (or to override it)."""
    p.add_argument(
        "--config",
        choices=("steel", "sma"),
        help=f"{whose} spring configuration (default: {default})",
    )
    p.add_argument(
        "--temp-degc",
        type=number(*TEMP_RANGE_DEGC, "degC"),
        help=f"{whose} SMA chamber temperature [degC] (default: {default})",
    )
    p.add_argument(
        "--kind",
        choices=("ramp", "sweep", "release", "constant"),
        help=f"what the runs are (default: {default}, else from the speed profile)",
    )


def build_parser() -> argparse.ArgumentParser:
    from rig_host import canbus

    p = OneLineParser(
        prog="rig", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    lcm_help = (
        "LCM URL (default: $LCM_DEFAULT_URL or "
        + DEFAULT_LCM_URL.replace("%", "%%")
        + "; tests use memq://)"
    )

    b = sub.add_parser(
        "bridge",
        help="CAN <-> LCM bridge",
        description="Decode CAN frames with the DBC (CRC-8 and alive counter "
        "checked) and publish them on LCM; encode host commands from LCM "
        "HOST_CMD to CAN. Channels: lcm_types/README.md.",
    )
    canbus.add_bus_options(b)
    b.add_argument("--lcm-url", metavar="URL", help=lcm_help)
    b.add_argument("--dbc", metavar="PATH", help="DBC file (default firmware/rig.dbc)")
    b.add_argument("--can-log", metavar="PATH", help="also log every frame (candump .log)")
    b.add_argument(
        "--no-generic",
        dest="generic",
        action="store_false",
        help="publish CAN.<Message> only for frames without a typed channel (one "
        "LCM message per frame either way; halves the work for slow hosts)",
    )
    b.add_argument(
        "--nice",
        type=integer(0, 19),
        default=10,
        metavar="N",
        help="lower the bridge's CPU priority by N (default 10; 0 = unchanged): on "
        "a loaded machine plant and controller must not wait for the monitor",
    )
    b.add_argument(
        "--max-rate-hz",
        type=number(1e-3, 1e5, "Hz"),
        metavar="R",
        help="receive only frames the DBC sends at R Hz or less, and event frames "
        "(kernel filters): on a slow host (the TCG VM) a bridge cannot take the 1 kHz "
        "frames, which candump's CAN log and the plant's PLANT_TRUTH carry anyway; "
        "frames outside the filter are not counted either",
    )
    b.add_argument(
        "--duration-s",
        type=number(1e-3, DURATION_MAX_S, "s"),
        metavar="S",
        help="stop after S seconds (default: until SIGINT/SIGTERM)",
    )
    b.add_argument(
        "--stats-period-s",
        type=number(0.01, 3600.0, "s"),
        default=1.0,
        metavar="S",
        help="BRIDGE_STATS period (default 1 s)",
    )
    renamed(b, "--duration", "--duration-s")
    renamed(b, "--stats-period", "--stats-period-s")
    b.set_defaults(func=cmd_bridge)

    r = sub.add_parser(
        "run",
        help="run a scenario file",
        description="Send a scenario (TOML, scenarios/README.md) as timed host "
        "commands with run markers, logging LCM (and CAN) into OUT/NAME/. "
        "Ctrl-C sends stop and closes the logs.",
    )
    r.add_argument("scenario", metavar="SCENARIO", help="scenario file (.toml)")
    r.add_argument("--lcm-url", metavar="URL", help=lcm_help)
    canbus.add_bus_options(r, "CAN bus to log into can.log (python-can; none: no CAN log)")
    r.add_argument(
        "--out",
        help="output folder (default out/)",
    )
    r.add_argument("--name", help="run name (default <scenario>-<date>-<time>)")
    r.add_argument(
        "--logger",
        choices=("auto", "lcm-logger", "inproc", "none"),
        default="auto",
        help="LCM logging: lcm-logger process, in-process (memq://), or none",
    )
    r.add_argument(
        "--clock",
        choices=("auto", "wall", "plant"),
        default="auto",
        help="scenario time: the plant's simulated time from PLANT_TRUTH (lockstep "
        "HIL), the wall clock, or auto: plant time if PLANT_TRUTH arrives within 3 s "
        "(never for memq://)",
    )
    r.add_argument(
        "--stall-s",
        type=number(0.1, 3600.0, "s"),
        default=10.0,
        metavar="S",
        help="with plant time: abort (stop sent) if it stands still for S seconds",
    )
    r.add_argument("--dry-run", action="store_true", help="print the command schedule, exit")
    r.add_argument("--progress", action="store_true", help="progress bar even without a tty")
    r.set_defaults(func=cmd_run)

    g = sub.add_parser(
        "log",
        help="record LCM (and CAN) until stopped",
        description="Record every LCM channel to OUT/run.lcmlog and, with "
        "a bus (-c CHANNEL), the bus to OUT/can.log (candump format), until Ctrl-C/SIGTERM.",
    )
    g.add_argument("--out", required=True, help="output folder")
    g.add_argument("--lcm-url", metavar="URL", help=lcm_help)
    canbus.add_bus_options(g, "CAN bus to log into can.log (python-can; none: no CAN log)")
    g.add_argument(
        "--logger",
        choices=("auto", "lcm-logger", "inproc"),
        default="auto",
        help="LCM logging backend",
    )
    g.add_argument(
        "--duration-s",
        type=number(1e-3, DURATION_MAX_S, "s"),
        metavar="S",
        help="stop after S seconds (default: until SIGINT/SIGTERM)",
    )
    renamed(g, "--duration", "--duration-s")
    g.set_defaults(func=cmd_log)

    a = sub.add_parser(
        "analyze",
        help="analyse runs: JSON, PNG, HTML",
        description="Analyse LCM logs (.lcmlog or a run folder) or CSV from "
        "build/hil_plant_sim / build/rig_sil: envelopes, resonance peaks, "
        "release-test damping (eq. 39), harmonics vs speed, chamber "
        "regulation, speed tracking.",
    )
    a.add_argument("logs", nargs="+", metavar="LOG", help="run.lcmlog, run folder or .csv")
    a.add_argument("--out", help="output folder (default out/analysis/<label>)")
    _add_run_conditions(a, "the run's", "its metadata, meta.json / X.csv.meta.json")
    a.set_defaults(func=cmd_analyze)

    rp = sub.add_parser(
        "report",
        help="runs beside the paper's figures, pass/fail",
        description="Analyse runs and compare them with the paper (Table 3 "
        "peaks, Fig. 7 ramp-up findings) in a table with pass/fail.",
    )
    rp.add_argument("runs", nargs="+", metavar="RUN", help="run.lcmlog, run folder or .csv")
    rp.add_argument("--out", default="out/report", help="output folder (default out/report)")
    _add_run_conditions(rp, "all runs'", "each run's metadata")
    rp.add_argument("--strict", action="store_true", help="exit 1 when a check fails")
    rp.set_defaults(func=cmd_report)

    d = sub.add_parser(
        "demo",
        help="ramp-ups SMA 30/70 degC and steel -> out/demo/report.html",
        description="Three ramp-ups 0->20 Hz in 25 s (SMA 30 degC, SMA 70 degC, "
        "steel), analysed into out/demo/report.html with the Fig. 7 envelopes "
        "and the peak table.",
    )
    d.add_argument(
        "--source",
        choices=("sim", "sil", "hil", "csv", "cmd"),
        default="sim",
        help="sim: build/hil_plant_sim open loop (default); sil: build/rig_sil closed "
        "loop; hil: HIL rig sessions (SocketCAN, VM if needed); csv: --csv-dir; "
        "cmd: --runner",
    )
    d.add_argument("--csv-dir", help="folder with sma30.csv, sma70.csv, steel.csv")
    d.add_argument(
        "--runner",
        metavar="TEMPLATE",
        help="command per run; placeholders {key} {config} {temp_c} {scenario} "
        "{scenario_rel} {out} {out_rel} {root} {params}; must leave {out}.csv or "
        "{out}/run.lcmlog",
    )
    d.add_argument(
        "--params",
        action="append",
        default=[],
        metavar="FILE",
        help="plant configuration file on top of the builtin set its 'base =' line names "
        "(repeatable; e.g. the rig's twin hil_plant/configs/sma_rig.cfg and steel_rig.cfg)",
    )
    d.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    d.add_argument("--strict", action="store_true", help="exit 1 when a check fails")
    d.set_defaults(func=cmd_demo)

    f = sub.add_parser(
        "faults",
        help="the FMEA matrix in SIL -> out/faults/report.html, faults.json",
        description="Runs every row of the FMEA matrix (rig_host.faults, firmware/SAFETY.md) "
        "and the normal runs in build/rig_sil and judges detection, reaction and the worst "
        "consequence from the plant's ground truth.",
    )
    f.add_argument("--build", default="build", help="build folder with rig_sil (default build)")
    f.add_argument("--out", default="out/faults", help="output folder (default out/faults)")
    f.add_argument(
        "--only", nargs="+", metavar="ROW", help="these rows only ('normal': the normal runs)"
    )
    f.add_argument("--doc", metavar="SAFETY_MD", help="rewrite the generated block of this file")
    f.add_argument("--list", action="store_true", help="list the rows and exit")
    f.add_argument("--strict", action="store_true", help="exit 1 when a row or run fails")
    from rig_host.tasks import add_engine_arguments

    add_engine_arguments(f)
    f.set_defaults(func=cmd_faults)

    x = sub.add_parser(
        "export",
        help="a run's CAN and LCM logs as MF4, MCAP, CSV or Parquet",
        description="Write every CAN message of the run's can.log (decoded with the DBC: "
        "units, value names) and every LCM channel of its run.lcmlog (PLANT_TRUTH, "
        "telemetry, markers, ...) as ASAM MDF 4 (asammdf), MCAP with JSON schemas "
        "(Foxglove, PlotJuggler), one CSV or one Parquet file per series.",
    )
    x.add_argument("run", metavar="RUN_DIR|LOG", help="run folder, run.lcmlog or a CAN log")
    x.add_argument("--to", required=True, choices=("mf4", "mcap", "csv", "parquet"))
    x.add_argument(
        "--out",
        metavar="PATH",
        help="output file (mf4, mcap) or folder (csv, parquet); default beside the logs: "
        "run.mf4, run.mcap, run_csv/, run_parquet/",
    )
    x.add_argument("--dbc", metavar="PATH", help="DBC file (default: the package's rig.dbc)")
    x.set_defaults(func=cmd_export)

    c = sub.add_parser(
        "check-can",
        help="check a CAN log against the DBC and the E2E rules (exit 1 on findings)",
        description="Every frame of a CAN log (candump .log; .asc, .blf through python-can) "
        "against the DBC and the E2E rules: unknown ID, DLC, CRC-8, alive counter "
        "(repeats, skips), cycle time against the DBC's GenMsgCycleTime (late, missing, "
        "bursts) and bus load. Prints the flagged frames, a table per ID and a summary; "
        "exit 0 clean, 1 findings, 2 bad input, 4 a truncated log (findings of the rest).",
    )
    c.add_argument("log", metavar="CAN_LOG", help="candump .log, .asc or .blf")
    c.add_argument("--dbc", metavar="PATH", help="DBC file (default: the package's rig.dbc)")
    c.add_argument(
        "--clock",
        choices=("auto", "plant", "log"),
        default="auto",
        help="cycle times on the plant's tick (PLANT_ENC_PROBE Tick: right for lockstep "
        "runs) or on the log's time stamps; auto: plant when the log has its frames",
    )
    c.add_argument(
        "--cycle-tol",
        type=float,
        default=0.1,
        metavar="F",
        help="cycle-time tolerance, fraction of the cycle (default 0.1)",
    )
    c.add_argument(
        "-b",
        "--bitrate",
        type=int,
        metavar="BIT_S",
        help="bus bitrate for the load (default: the DBC's Baudrate, else 1000000)",
    )
    c.add_argument(
        "--max-load-pct",
        type=float,
        default=50.0,
        metavar="PCT",
        help="bus-load limit per window [%%] (default 50, the DBC's budget)",
    )
    c.add_argument(
        "--load-window-s",
        type=float,
        default=0.1,
        metavar="S",
        help="bus-load window [s] (default 0.1)",
    )
    c.add_argument("--all", action="store_true", help="list every frame, not only flagged ones")
    c.add_argument("--json", metavar="PATH", help="also write the findings as JSON")
    renamed(c, "--max-load", "--max-load-pct")
    renamed(c, "--load-window", "--load-window-s")
    c.set_defaults(func=cmd_check_can)

    from rig_host.identify.cli import add_parser as add_identify

    add_identify(sub)

    from rig_host.hil.cli import add_parser as add_hil_parser

    add_hil_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING, format="%(name)s: %(message)s"
    )
    try:
        rc: int = args.func(args)
    except RigError as exc:
        print(f"rig {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:  # a write that failed (disk full, folder gone): never a traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"rig {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_RUNTIME
    except KeyboardInterrupt:
        print(f"rig {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return rc


if __name__ == "__main__":
    sys.exit(main())
