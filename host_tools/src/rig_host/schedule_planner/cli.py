"""`python -m rig_host.schedule_planner`: the command line."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

from rig_host.cli_args import renamed
from rig_host.schedule_planner.plan import (
    Plan,
    constant_speed_regret,
    plan_schedule,
    sil_constant_speed_checks,
)
from rig_host.schedule_planner.plots import plot_plan
from rig_host.schedule_planner.responses import ResponseSet
from rig_host.schedule_planner.search import Ramp, evaluate_ramp
from rig_host.schedule_planner.sil import SilRunner, default_rig_sil
from rig_host.schedule_planner.table import MAX_ENTRIES, ScheduleError
from rig_host.tasks import Engine, EngineOptions, TaskError, add_engine_arguments


def sil_doc(plan: Plan) -> dict[str, object]:
    s = plan.sil
    assert s is not None
    bt, bd = s.best_constant
    c357 = {k: v for k, v in s.constant.items() if k in (30.0, 50.0, 70.0)}
    b3 = min(c357, key=lambda k: c357[k].max_deg) if c357 else bt
    return {
        "rig_sil": s.rig_sil,
        "protocol": asdict(s.protocol),
        "runs": s.runs,
        "scheduled": {
            "max_envelope_deg": s.scheduled.max_deg,
            "at_hz": s.scheduled.speed_at_max_hz,
            "signal": s.scheduled.signal,
        },
        "constant": {
            f"{k:g}": {"max_envelope_deg": v.max_deg, "at_hz": v.speed_at_max_hz}
            for k, v in s.constant.items()
        },
        "best_constant_degc": bt,
        "best_constant_deg": bd,
        "margin_pct": s.margin_pct,
        "margin_vs_30_50_70_pct": 100.0 * (1.0 - s.scheduled.max_deg / s.constant[b3].max_deg)
        if c357
        else None,
        "model_table": s.model_table.to_rows(),
        "model_table_simulated_deg": s.model_table_deg,
        "tables_tried": [{"table": t.to_rows(), "max_envelope_deg": d} for t, d in s.tried],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m rig_host.schedule_planner",
        description="Plan a speed -> chamber set-point table from harmonic-balance responses "
        "at several SMA (and magnet) temperatures, the firmware's chamber shaping and the "
        "thermal lags; check and refine it in closed loop with rig_sil.",
    )
    ap.add_argument("--ramp-hz", default="0:20:25", help="F0:F1:SECONDS of the design ramp")
    ap.add_argument("--temps-degc", default="30,40,50,60,70", help="candidate levels [degC]")
    ap.add_argument(
        "--magnet-temps-degc", default="30,50,70",
        help="magnet temperatures of the HB grid ('' = magnets at the spring temperature)",
    )  # fmt: skip
    ap.add_argument("--out", required=True)
    ap.add_argument("--modulus-table", help="SMA complex-modulus CSV (default: plant's tool)")
    ap.add_argument("--fallback-bands", action="store_true", help="spec-band modulus (tests)")
    ap.add_argument("--max-segments", type=int, default=3, help="levels in the ramp table")
    ap.add_argument("--grid-hz", type=float, default=0.1, help="switch-speed search grid")
    ap.add_argument("--check-speeds-hz", default="", help="constant speeds to report (comma)")
    ap.add_argument(
        "--sil", default="auto",
        help="rig_sil for the closed-loop check: auto (build/rig_sil if built), none, or a path",
    )  # fmt: skip
    ap.add_argument("--sil-budget", type=int, default=60, help="rig_sil runs for the refinement")
    add_engine_arguments(ap)
    renamed(ap, "--temps-c", "--temps-degc")
    renamed(ap, "--magnet-temps-c", "--magnet-temps-degc")
    args = ap.parse_args(argv)
    from rig_host.harmonic_balance import find_modulus_table
    from rig_host.sma_modulus import ModulusTable, ModulusTableError

    engine = Engine(EngineOptions.from_args(args))  # started on the first rig_sil batch
    try:
        f0, f1, dur = (float(v) for v in args.ramp_hz.split(":"))
        ramp = Ramp(f0, f1, dur)
        temps = [float(v) for v in args.temps_degc.split(",") if v]
        mags = [float(v) for v in args.magnet_temps_degc.split(",") if v]
        if not temps:
            raise ScheduleError("--temps-degc is empty")
        if not 0.01 <= args.grid_hz <= 2.0 or not 1 <= args.max_segments <= MAX_ENTRIES:
            raise ScheduleError("need 0.01 <= --grid-hz <= 2 and 1 <= --max-segments <= 16")
        if not 0 <= args.sil_budget <= 1000:
            raise ScheduleError("need 0 <= --sil-budget <= 1000")
        checks = [float(v) for v in args.check_speeds_hz.split(",") if v]
        sil: SilRunner | None = None
        sil_note = ""
        if args.sil == "auto":
            exe = default_rig_sil()
            sil = SilRunner(exe, engine=engine) if exe else None
            sil_note = "" if exe else "rig_sil not built (make build/rig_sil): no closed-loop check"
        elif args.sil == "none":
            sil_note = "not run (--sil none)"
        else:
            sil = SilRunner(args.sil, engine=engine)
        if args.sil_budget == 0:
            sil, sil_note = None, "--sil-budget 0: no closed-loop check"
        out = Path(args.out)
        table = (
            ModulusTable.fallback_bands()
            if args.fallback_bands
            else find_modulus_table(args.modulus_table, out)
        )
        hi = max(abs(f0), abs(f1), 5.0)
        grid = np.arange(0.0, hi + 1e-9, 0.02)
        resp = ResponseSet.from_hb(
            temps, ramp.direction, grid, table, 1.0, max(hi, 15.0), magnet_temps_degc=mags
        )
        plan = plan_schedule(
            resp, ramp, temps, max_segments=args.max_segments, grid_hz=args.grid_hz, sil=sil,
            sil_budget=args.sil_budget,
        )  # fmt: skip
        sil_checks = (
            sil_constant_speed_checks(sil, plan.schedule, plan.steady, checks)
            if sil is not None and plan.sil is not None and checks
            else None
        )
    except (ValueError, ModulusTableError) as exc:
        print(f"schedule_planner: error: {exc}", file=sys.stderr)
        return 2
    except TaskError as exc:
        print(f"schedule_planner: error: {exc}", file=sys.stderr)
        return exc.exit_code
    finally:
        engine.close()
    out.mkdir(parents=True, exist_ok=True)
    sim = plan.sil
    doc: dict[str, object] = {
        "tool": "rig_host.schedule_planner",
        "responses": resp.source,
        "ramp": asdict(ramp),
        "thermal": asdict(plan.thermal),
        "levels_degc": plan.levels,
        "magnet_temps_degc": mags,
        "schedule": plan.schedule.to_rows(),
        "steady_schedule": plan.steady.to_rows(),
        "model_schedule": plan.model_schedule.to_rows() if plan.model_schedule else None,
        "candidate_tables_simulated": plan.evaluations,
        # the model's (quasi-static HB) predictions for the table above
        "max_envelope_deg": {
            "scheduled": plan.evaluation.max_envelope_deg,
            "steady_table_on_the_ramp": evaluate_ramp(
                plan.steady, ramp, resp, plan.thermal
            ).max_envelope_deg,
            **{f"constant_{k:g}C": v for k, v in plan.constant.items()},
        },
        "margin_below_best_constant_pct": plan.margin_pct,
        # rig_sil's measurement (closed loop, firmware + plant) when it ran
        "simulated_max_envelope_deg": {
            "scheduled": sim.scheduled.max_deg,
            **{f"constant_{k:g}C": v.max_deg for k, v in sim.constant.items()},
        }
        if sim
        else None,
        "simulated_margin_below_best_constant_pct": sim.margin_pct if sim else None,
        "sil": sil_doc(plan) if sim else {"status": sil_note or "; ".join(plan.notes)},
        "constant_speed_checks": {
            "ramp_table": constant_speed_regret(plan.schedule, resp, checks, temps),
            "steady_table": constant_speed_regret(plan.steady, resp, checks, temps),
            "sil": sil_checks,
        },
    }
    (out / "schedule.json").write_text(json.dumps(doc, indent=1))
    (out / "schedule.csv").write_text(plan.schedule.to_csv())
    (out / "steady_schedule.csv").write_text(plan.steady.to_csv())
    plot_plan(plan, resp, out / "schedule.png")
    best_t, best_a = plan.best_constant
    msg = (
        f"schedule {plan.schedule.describe()}; model: max envelope "
        f"{plan.evaluation.max_envelope_deg:.3f} deg vs best constant {best_a:.3f} deg at "
        f"{best_t:g} degC ({plan.margin_pct:.1f} %)"
    )
    if sim:
        bt, bd = sim.best_constant
        msg += (
            f"; rig_sil: {sim.scheduled.max_deg:.3f} deg vs best constant {bd:.3f} deg at "
            f"{bt:g} degC ({sim.margin_pct:.1f} %, {sim.runs} runs)"
        )
    else:
        msg += f" [{sil_note or '; '.join(plan.notes)}]"
    print(msg)
    if sil_checks:
        worst = max(sil_checks, key=lambda c: float(c["regret_pct"]))  # type: ignore[arg-type]
        print(
            f"constant speeds (rig_sil): worst regret {float(worst['regret_pct']):+.1f} % at "  # type: ignore[arg-type]
            f"{worst['speed_hz']:g} Hz"
        )
    return 0
