#!/usr/bin/env python3
"""The paper's campaign on the rig (`make paper`): every figure of Enemark & Santos, J. Sound
Vib. 369 (2016) 29-49 that the rig model must reproduce, run in software in the loop or on
the offline plant, judged against the paper, written to OUT/report.html (+ campaign.json)
and summarised on stdout.

  Fig. 6   release tests of the first mode (steel, SMA 30/50/70 degC), eq. 39 fits
  Fig. 7-8 ramp-ups 0->20 Hz in 25 s: envelopes, the four peaks, kinetic energy
  Table 3, Figs. 9-10  steady-state up/down sweeps (make paper-hb's sweeps, --hb-dir)
  Fig. 12  constant speed, chamber set-point changed (three cases, rig_sil)
  Fig. 14  50 s ramp, reference switched 30 -> 70 degC at 20 s (offline and rig_sil)
  schedule the planner's speed -> set-point table (make paper-schedule, --schedule-dir) on
           25/50 s ramps and at the critical speeds
  HIL      one ramp-up over SocketCAN (--hil; otherwise reported as pending)

Exit status: 0 report written (1 with --strict if a check failed), 2 bad arguments,
3 a runner failed or wrote unusable output.
"""

from __future__ import annotations

import argparse
import html
import json
import platform
import shlex
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path

import campaign_report
from campaign_runs import CampaignError, Run, RunResult, Tools, execute
from figures import FIGURES, Context, Profile, Section, Setup, all_statuses
from rig_host import progress
from rig_host.tasks import Engine, EngineOptions, TaskError, add_engine_arguments

ROOT = Path(__file__).resolve().parents[2]


def _git() -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=False,
        )
        return out.stdout.strip()
    except OSError:
        return "?"


def runs_table(results: dict[str, RunResult]) -> str:
    rows = [
        "<table><tr><th class='l'>run</th><th>simulated</th><th>wall</th>"
        "<th class='l'>command</th></tr>"
    ]
    for r in results.values():
        cmd = shlex.join(r.command).replace(str(ROOT) + "/", "")
        rows.append(
            f"<tr><td class='l'>{html.escape(r.run.name)}</td>"
            f"<td>{r.run.simulated_s:g} s</td><td>{r.wall_s:.1f} s</td>"
            f"<td class='l'><code>{html.escape(cmd)}</code></td></tr>"
        )
    rows.append("</table>")
    return "".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="\n".join(__doc__.splitlines()[1:]),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--sim", default="build/hil_plant_sim", help="offline plant runner")
    ap.add_argument("--sil", default="build/rig_sil", help="software-in-the-loop runner")
    ap.add_argument("--hb-dir", default=None, help="make paper-hb output (its sweeps)")
    ap.add_argument("--schedule-dir", default=None, help="make paper-schedule output")
    ap.add_argument("--twin-dir", default=None, help="the twin's <config>_rig.cfg folder")
    ap.add_argument("--out", default="out/paper", help="report directory")
    add_engine_arguments(ap)
    ap.add_argument("--quick", action="store_true", help="tiny durations (pipeline test)")
    ap.add_argument("--hil", action="store_true", help="also one ramp-up over HIL")
    ap.add_argument("--strict", action="store_true", help="exit 1 if a check failed")
    keys = [f.key for f in FIGURES]
    ap.add_argument(
        "--only",
        action="append",
        choices=keys,
        metavar="KEY",
        help=f"run and judge only these sections (repeatable): {', '.join(keys)}",
    )
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    out = Path(args.out)
    fig_dir, run_dir = out / "figures", out / "runs"
    fig_dir.mkdir(parents=True, exist_ok=True)
    tools = Tools(Path(args.sim).resolve(), Path(args.sil).resolve(), ROOT)
    for p in (tools.sim, tools.sil):
        if not p.exists():
            print(f"paper: error: {p} is not built (make it first)", file=sys.stderr)
            return 2
    hb_dir = Path(args.hb_dir) if args.hb_dir else None
    sched_dir = Path(args.schedule_dir) if args.schedule_dir else None
    for name, d in (("--hb-dir", hb_dir), ("--schedule-dir", sched_dir)):
        if d is not None and not d.is_dir():
            print(f"paper: error: {name} {d}: no such directory", file=sys.stderr)
            return 2
    profile = Profile.quick_() if args.quick else Profile.full()
    sil_has_schedule = "--schedule" in tools.sil_help()
    hil_run_dir = "paper_hil_sma30" if not args.quick else "paper_hil_quick"

    setup = Setup(profile, ROOT, hb_dir, sched_dir, sil_has_schedule, args.hil, hil_run_dir,
                  Path(args.twin_dir) if args.twin_dir else None)  # fmt: skip
    figures = [fig(setup) for fig in FIGURES if not args.only or fig.key in args.only]
    planned = [r for f in figures for r in f.runs()]
    hil_runs = [r for r in planned if r.tool == "cmd"]
    runs: list[Run] = [r for r in planned if r.tool != "cmd"]
    # longest first, so the two workers finish together
    runs.sort(key=lambda r: -r.simulated_s)
    print(
        f"paper: {len(runs)} runs ({sum(r.simulated_s for r in runs):.0f} s simulated), "
        f"on {args.scheduler or f'{args.workers} local workers'}; rig_sil --schedule: "
        f"{'yes' if sil_has_schedule else 'not built (emulated)'}",
        file=sys.stderr,
    )
    try:
        with Engine(EngineOptions.from_args(args)) as engine:
            results = execute(runs, tools, run_dir, engine)
        # the HIL run needs the whole machine (the VM): alone, after the rest
        hil_cmd = [r for r in hil_runs if r.tool == "cmd"]
        if hil_cmd:
            results.update(execute(hil_cmd, tools, run_dir, engine))
        ctx = Context(results, fig_dir, profile, hb_dir, sched_dir, sil_has_schedule, args.hil)
        judged = progress.each(figures, len(figures), "paper: figures", "figure")
        sections: list[Section] = [s for f in judged for s in f.analyse(ctx)]
    except (CampaignError, TaskError) as exc:
        print(f"paper: error: {exc}", file=sys.stderr)
        return 3
    wall = time.perf_counter() - t_start
    meta = {
        "command": shlex.join(sys.argv),
        "profile": "quick" if args.quick else "full",
        "host": f"{platform.node()} ({platform.machine()})",
        "git": _git(),
        "wall_s": wall,
        "rig_sil_schedule": sil_has_schedule,
    }
    page = campaign_report.write(out / "report.html", sections, runs_table(results), meta)
    doc = {
        "meta": meta,
        "counts": all_statuses(sections),
        "sections": [
            {
                "key": s.key,
                "title": s.title,
                "checks": [asdict(c) for c in s.checks],
                "figures": [str(f) for f in s.figures],
                "data": s.data,
            }
            for s in sections
        ],
        "runs": {
            n: {"command": r.command, "wall_s": r.wall_s, "simulated_s": r.run.simulated_s}
            for n, r in results.items()
        },
    }
    (out / "campaign.json").write_text(json.dumps(doc, indent=1, default=str))
    print(campaign_report.summary_text(sections))
    print(f"paper: wrote {page} in {wall:.0f} s", file=sys.stderr)
    if args.strict and all_statuses(sections).get("fail", 0):
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
