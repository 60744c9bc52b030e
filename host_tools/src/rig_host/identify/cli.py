"""`rig identify`: fit plant parameters to measurements, write the twin's plant configs."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from rig_host import cli_args
from rig_host.identify.model import PARAMETERS, REPO_ROOT, FitSpace, IdentifyError, base_params
from rig_host.identify.targets import (
    PeakTarget,
    ReleaseTarget,
    read_peaks,
    read_release,
    tension_limits,
)
from rig_host.tasks import Engine, EngineOptions, add_engine_arguments

GROUPS = {
    "steel": [
        "cm_1_s", "ck_s", "u_imb_kg_m2", "e1_m", "phi1_rad", "e2_m", "phi2_rad",
        "magnet_scale", "steel_Ft0_N",
    ],
    "sma": [f"sma_{law}_{node}_{u}" for law, u in
            (("F0", "N"), ("kb", "N_m"), ("kh", "N_m"), ("zs", "N"), ("zs2", "N"))
            for node in ("lo", "hi")] + ["sma_uy2_m", "sma_bw2_n", "mag_remanence_coef_1_K"],
    # the law's lossless softening (hil_plant/README.md), which the paper's law lacks
    "sma-soft": ["sma_ksoft_lo_N_m", "sma_ksoft_hi_N_m", "sma_usoft_m"],
    # the backbone's knee (an assumption of the paper's law): with the springs' tension
    "sma-knee": ["sma_lambda_m"],
}  # fmt: skip
GROUPS["all"] = GROUPS["steel"] + GROUPS["sma"]


def parse_fit(text: str) -> list[str]:
    names: list[str] = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        group = GROUPS.get(item.lstrip("@")) if item.startswith("@") else None
        new = group if group is not None else [item]
        if item.startswith("@") and group is None:
            known = ", ".join(f"@{g}" for g in GROUPS)
            raise IdentifyError(f"--fit: unknown group {item!r} ({known})")
        names += [n for n in new if n not in names]
    unknown = [n for n in names if n not in PARAMETERS]
    if unknown:
        raise IdentifyError(f"--fit: unknown parameter(s) {unknown}; see `rig identify --list`")
    return names


def start_values(paths: list[str], space: FitSpace) -> dict[str, float]:
    """Parameter values in existing plant configs (the twin so far), as start or fixed."""
    from rig_host.identify.model import parse_config

    fields_: dict[str, float] = {}
    for p in paths:
        try:
            text = Path(p).read_text()
        except OSError as exc:
            raise IdentifyError(f"{p}: cannot read ({exc.strerror})") from None
        fields_.update(parse_config(text, p))
    out: dict[str, float] = {}
    for name, par in PARAMETERS.items():
        if par.scale_fields:
            f = par.scale_fields[0]
            cfg = par.configs[-1]
            if f in fields_:
                out[name] = fields_[f] / space.base[cfg][f]
        elif name in fields_:
            out[name] = fields_[name]
    return out


def add_parser(sub: Any) -> None:
    i = sub.add_parser(
        "identify",
        help="fit plant parameters to measurements -> plant configs (the rig's twin)",
        description="Fit a chosen set of plant parameters to measured steady peaks (Table 3 "
        "style), release trends and/or logs of runs; write one plant configuration per "
        "configuration (<config>_rig.cfg: what every runner takes with --params), fit.json "
        "and report.html. docs/TWIN.md has the method, the bounds and the formats.",
    )
    i.add_argument("--peaks", action="append", default=[], help="peak table CSV (repeatable)")
    i.add_argument("--release", action="append", default=[], help="release trend CSV")
    i.add_argument(
        "--logs", action="append", default=[],
        help="log manifest TOML: runs (LCM log, candump + DBC, CSV) and their conditions",
    )  # fmt: skip
    i.add_argument(
        "--fit", default="@all",
        help="parameters to fit: names and groups @steel, @sma, @sma-soft, @sma-knee, @all "
        "(default @all)",
    )  # fmt: skip
    i.add_argument(
        "--start", action="append", default=[],
        help="plant config(s) whose values start the fit and fix the parameters not fitted",
    )  # fmt: skip
    i.add_argument("--out", default="out/identify", help="output folder")
    i.add_argument("--config-dir", help="where <config>_rig.cfg go (default: --out)")
    i.add_argument("--max-evaluations", type=int, default=25, help="least-squares budget")
    i.add_argument(
        "--goal-norm",
        type=float,
        default=2.0,
        metavar="P",
        help="minimise sum |r|^P of the residuals in units of their tolerance (2..16, "
        "default 2: least squares; larger P pulls the targets furthest outside their "
        "tolerance in first, toward 'every target within its tolerance')",
    )
    i.add_argument("--sim", default=str(REPO_ROOT / "build" / "hil_plant_sim"))
    i.add_argument("--modulus-tool", default=str(REPO_ROOT / "build" / "hil_plant_sma_modulus"))
    i.add_argument("--no-report", action="store_true", help="no report.html (fit.json only)")
    i.add_argument(
        "--markdown", metavar="FILE",
        help="write the target table (twin, experiment, paper model) into FILE between its "
        "'<!-- rig identify --markdown: begin -->' and '... end -->' lines (docs/TWIN.md)",
    )  # fmt: skip
    i.add_argument("--list", action="store_true", help="list the parameters and bounds, exit")
    add_engine_arguments(i)
    i.set_defaults(func=cmd_identify)


def cmd_identify(args: argparse.Namespace) -> int:
    from rig_host.identify.fit import fit
    from rig_host.identify.predict import Tools

    if args.list:
        for name, p in PARAMETERS.items():
            print(f"{name:28s} [{p.lo:g}, {p.hi:g}] {p.unit:7s} {'/'.join(p.configs):9s} {p.why}")
        return 0
    if not 1 <= args.max_evaluations <= 500:
        raise IdentifyError("--max-evaluations must be 1..500")
    if not (math.isfinite(args.goal_norm) and 2.0 <= args.goal_norm <= 16.0):
        raise IdentifyError(f"--goal-norm must be a number in 2..16, not {args.goal_norm}")
    # outputs first: a fit of minutes must not end in a folder that cannot be written
    out = cli_args.out_dir(args.out, "--out")
    cfg_dir = cli_args.out_dir(args.config_dir, "--config-dir") if args.config_dir else out
    if args.markdown:
        from rig_host.identify.markdown import check

        check(Path(args.markdown))
    targets: list[PeakTarget | ReleaseTarget] = []
    for path in args.peaks:
        targets += read_peaks(path)
    for path in args.release:
        targets += read_release(path)
    if args.logs:
        from rig_host.identify.logs import targets_from_manifest

        for path in args.logs:
            targets += targets_from_manifest(Path(path), out / "from_logs")
    if not targets:
        raise IdentifyError("no measurements: give --peaks, --release and/or --logs")
    targets += tension_limits(targets)
    for tool in (args.sim, args.modulus_tool):
        if not Path(tool).is_file():
            raise IdentifyError(f"{tool} is not built (make)")
    base = {c: base_params(c, Path(args.sim)) for c in ("steel", "sma")}
    names = parse_fit(args.fit)
    configs = {t.config for t in targets}
    names = [n for n in names if set(PARAMETERS[n].configs) & configs]
    probe = FitSpace(names, base)
    given = start_values(args.start, probe)
    space = FitSpace(names, base, fixed={k: v for k, v in given.items() if k not in names})
    start = space.start(given)
    tools = Tools(str(Path(args.sim).resolve()), str(Path(args.modulus_tool).resolve()))

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    with Engine(EngineOptions.from_args(args)) as engine:
        res = fit(space, targets, engine, tools, start=start,
                  max_evaluations=args.max_evaluations, norm_p=args.goal_norm,
                  log=log)  # fmt: skip
        paper = None
        if not args.no_report or args.markdown:
            from rig_host.identify.fit import Evaluator

            # the paper's model (builtin sets) on the same targets, for the comparison
            # (the report's and the Markdown table's column)
            ev = Evaluator(FitSpace([], base), targets, engine, tools)
            paper = ev.predict(ev.space.start())
    header = [
        "The rig's twin: fitted by `rig identify` (docs/TWIN.md) to",
        *(f"  {p}" for p in [*args.peaks, *args.release, *args.logs]),
        f"fitted: {', '.join(names) or '(none)'}"
        + (f" (minimising sum |r|^{args.goal_norm:g})" if args.goal_norm != 2.0 else ""),
        "on top of the builtin set named by `base` (the paper's model).",
    ]
    written = []
    for config, text in res.config_files(header).items():
        path = cfg_dir / f"{config}_rig.cfg"
        path.write_text(text)
        written.append(str(path))
    doc = result_json(res, paper)
    doc["configs"] = written
    doc["goal_norm"] = args.goal_norm
    (out / "fit.json").write_text(json.dumps(doc, indent=1, default=_json_default))
    if not args.no_report:
        from rig_host.identify.report import write_report

        page = write_report(out / "report.html", res, paper, doc)
        print(f"rig identify: wrote {page}", file=sys.stderr)
    if args.markdown:
        from rig_host.identify.markdown import write_into

        write_into(Path(args.markdown), doc)
        print(f"rig identify: wrote the target table into {args.markdown}", file=sys.stderr)
    within = doc["summary"]["within_goal"]
    print(
        f"rig identify: cost {res.cost_start:.4g} -> {res.cost:.4g} in {res.evaluations} "
        f"evaluations ({res.tasks} tasks, {res.seconds:.0f} s); {within} of "
        f"{doc['summary']['targets']} targets within tolerance; wrote {', '.join(written)}"
    )
    return 0


def _json_default(o: object) -> object:
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return str(o)


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def result_json(res: Any, paper: Any) -> dict[str, Any]:
    from rig_host.identify.fit import predicted, residuals_of, within_goal
    from rig_host.identify.logs import RampTarget

    rows = []
    within = 0
    for t in res.targets:
        pred = res.predictions[(t.config, t.temp_c)]
        twin = predicted(t, pred)
        model = predicted(t, paper[(t.config, t.temp_c)]) if paper else None
        row: dict[str, Any] = {"target": t.label(), "fitted": t.fitted, "source": t.source}
        ok = within_goal(t, pred)
        if isinstance(t, PeakTarget | RampTarget):
            row.update(
                kind="peak", measured_amp_deg=t.amp_deg, measured_f_hz=t.f_hz,
                twin_amp_deg=_finite(twin[0]), twin_f_hz=_finite(twin[1]),
                amp_tol_pct=t.amp_tol_pct, f_tol_hz=t.f_tol_hz,
                paper_amp_deg=_finite(model[0]) if model else None,
                paper_f_hz=_finite(model[1]) if model else None,
                sweep=getattr(t, "sweep", "ramp"),
            )  # fmt: skip
        else:
            row.update(
                kind="release", quantity=t.quantity, measured=t.value, tolerance=t.tolerance,
                twin=_finite(twin[0]), paper=_finite(model[0]) if model else None,
            )  # fmt: skip
        row["within"] = bool(ok)
        within += int(ok)
        rows.append(row)
    params = []
    for j, name in enumerate(res.space.names):
        p = PARAMETERS[name]
        params.append(
            {
                "name": name, "value": float(res.x[j]), "sigma": _finite(res.sigma[j]),
                "sensitivity": float(res.sensitivity[j]), "lo": p.lo, "hi": p.hi,
                "unit": p.unit, "builtin": res.space.default(name), "why": p.why,
            }
        )  # fmt: skip
    summary: dict[str, Any] = {
        "targets": len(rows),
        "within_goal": within,
        "cost_start": res.cost_start,
        "cost": res.cost,
        "evaluations": res.evaluations,
        "tasks": res.tasks,
        "seconds": res.seconds,
        "message": res.message,
    }
    if paper:  # the paper's model on the same fitted targets, for the comparison
        fitted = [(t, paper[(t.config, t.temp_c)]) for t in res.targets if t.fitted]
        summary["paper_cost"] = 0.5 * sum(r * r for t, p in fitted for r in residuals_of(t, p))
        summary["paper_within_goal"] = sum(within_goal(t, p) for t, p in fitted)
    return {
        "tool": "rig identify",
        "reference": "S. Enemark and I. F. Santos, J. Sound Vib. 369 (2016) 29-49",
        "summary": summary,
        "parameters": params,
        "values": res.values(),
        "targets": rows,
        "residuals": [float(v) for v in res.residuals],
        "notes": [p.note for p in res.predictions.values() if p.note],
    }
