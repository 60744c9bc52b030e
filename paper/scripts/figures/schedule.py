# ruff: noqa: RUF001  (greek letters, degree signs and dashes in report text)
"""The speed-scheduled temperature: the planner's tables in rig_sil against constant set-points."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from campaign_runs import Run, load
from rig_host import plots

from figures.common import (
    SMA_TEMPS,
    Check,
    Context,
    Figure,
    Profile,
    Section,
    Setup,
    analyse_ramp,
    fmt_pct,
    max_envelope_deg,
    status,
)
from figures.fig12 import steady_amp

# ---------------------------------------------------------------- speed schedule -----


def read_table_rows(speed_hz: Sequence[float], setpoint_degc: Sequence[float]) -> Any:
    """A planner table through the receiving side's check (ScheduleError, a ValueError)."""
    from rig_host.schedule_planner import validate_schedule

    return validate_schedule(list(speed_hz), list(setpoint_degc))


def read_table(path: Path) -> Any:
    """A planner table (speed_hz,setpoint_degc CSV) through the receiving side's check."""
    rows = np.genfromtxt(path, delimiter=",", names=True, ndmin=1)
    return read_table_rows(
        [float(v) for v in rows["speed_hz"]], [float(v) for v in rows["setpoint_degc"]]
    )


def schedule_events(table: Any, t_ramp: float, rate_hz_s: float) -> list[str]:
    """`--at` set-point events that apply a speed table on a constant ramp starting at
    t_ramp: the speed is rate * (t - t_ramp), so the entry at speed s applies from
    t_ramp + s / rate. (What the firmware table does on its speed estimate.)"""
    ev = []
    for s, tset in zip(table.speed_hz, table.setpoint_degc, strict=True):
        t = 0.5 if s <= 0 else t_ramp + s / rate_hz_s
        ev += ["--at", f"{t:.4f}:chambers:{tset:g}:{tset:g}"]
    return ev


class Schedule(Figure):
    key = "schedule"

    def runs(self) -> list[Run]:
        return self._runs(self.setup.profile)

    def analyse(self, ctx: Context) -> list[Section]:
        return [self._analyse(ctx)]

    T_RAMP = 1.0
    SCHED_COLS = (
        "sched_on",
        "sched_table",
        "sched_setpoint_degc",
        "sched_reject_count",
        "speed_est_hz",
        "speed_ref_hz",
    )

    def __init__(self, setup: Setup) -> None:
        super().__init__(setup)
        self.dir = setup.schedule_dir
        self.native = setup.sil_has_schedule

    def tables(self, ramp_s: float) -> tuple[Any, Any, dict[str, Any]] | None:
        if self.dir is None:
            return None
        d = self.dir / f"ramp{ramp_s:g}"
        if not (d / "schedule.csv").exists():
            return None
        doc = (
            json.loads((d / "schedule.json").read_text()) if (d / "schedule.json").exists() else {}
        )
        steady = (
            read_table(d / "steady_schedule.csv") if (d / "steady_schedule.csv").exists() else None
        )
        return read_table(d / "schedule.csv"), steady, doc

    def table_args(self, ramp_s: float) -> list[str]:
        """rig_sil options that load the planner's tables into the firmware (over the
        node's CAN frames: HOST_SCHED_ENTRY/COMMIT, then ON)."""
        d = self.dir / f"ramp{ramp_s:g}"  # type: ignore[operator]
        args = ["--schedule", str(d / "schedule.csv")]
        if (d / "steady_schedule.csv").exists():
            args += ["--steady-schedule", str(d / "steady_schedule.csv")]
        return args

    def const_speeds(self, p: Profile) -> list[float]:
        t = self.tables(p.sched_ramps_s[0])
        speeds: list[float] = []
        if t is not None:
            for row in t[2].get("constant_speed_checks", {}).get("steady_table", []):
                speeds.append(float(row["speed_hz"]))
        if not speeds:
            speeds = [6.1, 6.6, 7.0, 7.1, 7.5, 8.1, 12.8, 12.9, 13.3, 13.4]
        return speeds[: p.max_const_speeds]

    def _runs(self, p: Profile) -> list[Run]:
        out: list[Run] = []
        for d in p.sched_ramps_s:
            rate = 20.0 / d
            base = [
                "--config",
                "sma",
                "--at",
                f"{self.T_RAMP:g}:run:20:{rate:g}",
                "--duration-s",
                f"{d + self.T_RAMP + 1:g}",
                "--rate-hz",
                "500",
            ]
            for T in p.sched_levels:
                out.append(
                    Run(
                        f"sched{d:g}_const{T:g}",
                        "sil",
                        ["--temp-degc", f"{T:g}", "--at", f"0.5:chambers:{T:g}:{T:g}", *base],
                        d + 2,
                    )
                )
            t = self.tables(d)
            if t is None:
                continue
            t0 = float(t[0].setpoint_degc[0])  # the plan assumes the chambers start there
            events = self.table_args(d) if self.native else schedule_events(t[0], self.T_RAMP, rate)
            out.append(
                Run(f"sched{d:g}_planned", "sil", ["--temp-degc", f"{t0:g}", *events, *base], d + 2)
            )
        # constant speeds: 30/50/70 °C, and the planner's steady choice
        t = self.tables(p.sched_ramps_s[0])
        steady = t[1] if t is not None else None
        for f in self.const_speeds(p):
            temps = set(SMA_TEMPS)
            if steady is not None and not self.native:
                temps.add(float(steady.at(f)))  # emulated: a constant run at the choice
            for T in sorted(temps):
                out.append(
                    self._const_run(
                        f"const_{f:g}Hz_{T:g}C",
                        f,
                        T,
                        p.const_dwell_s,
                        ["--at", f"0.5:chambers:{T:g}:{T:g}"],
                    )
                )
            if steady is not None and self.native:
                # the firmware picks the set-point itself (ramp table while spinning up,
                # steady table on target): long enough for the chambers and magnets to settle
                out.append(
                    self._const_run(
                        f"const_{f:g}Hz_planner",
                        f,
                        float(steady.at(f)),
                        p.sched_dwell_s,
                        self.table_args(p.sched_ramps_s[0]),
                    )
                )
        return out

    @staticmethod
    def _const_run(name: str, f: float, temp: float, dwell: float, extra: list[str]) -> Run:
        return Run(
            name,
            "sil",
            [
                "--config",
                "sma",
                "--temp-degc",
                f"{temp:g}",
                *extra,
                "--at",
                f"1:run:{f:g}:1",
                "--duration-s",
                f"{1 + f + dwell:g}",
                "--rate-hz",
                "250",
            ],
            1 + f + dwell,
        )

    def _followed(self, path: Path, table: Any, phase: str) -> tuple[bool, str]:
        """Did the firmware accept the tables and follow the given one? (while the ramp
        accelerates: its set-point = table.at(estimated speed) on every row)"""
        d = load(path, ("t_s", *self.SCHED_COLS))
        rejects = int(np.max(d["sched_reject_count"]))
        on = d["sched_on"] > 0
        if phase == "ramp":
            sel = on & (d["speed_ref_hz"] > 0.05) & (d["speed_ref_hz"] < 19.95)
        else:
            sel = on & (d["t_s"] >= d["t_s"][-1] - 1.0)
        if not np.any(sel):
            return False, f"schedule never on ({rejects} rejected)"
        want = table.at(d["speed_est_hz"][sel])
        same = np.abs(d["sched_setpoint_degc"][sel] - want) <= 0.01
        # a row on a break may still show the previous entry (one step behind, hysteresis)
        ok = rejects == 0 and float(np.mean(same)) >= 0.995
        return ok, (
            f"on from {d['t_s'][np.argmax(on)]:.2f} s, {rejects} rejected, set-point = "
            f"table at the estimated speed on {np.sum(same)}/{len(same)} rows"
        )

    def _analyse(self, ctx: Context) -> Section:
        p = ctx.profile
        sec = Section(
            self.key,
            "Beyond the paper — speed-scheduled SMA temperature",
            "The paper found the best SMA temperature depends on speed (30 °C through the "
            "first two critical speeds, 70 °C through the third and fourth) and switched it "
            "once by hand (Fig. 14). Here the planner (rig_host.schedule_planner, make "
            "paper-schedule) computes speed → set-point tables and the firmware follows them.",
            "Software in the loop (rig_sil). Ramps 0→20 Hz at constant acceleration: the "
            "planner's ramp table against constant set-points "
            f"{'/'.join(f'{t:g}' for t in p.sched_levels)} °C; the measure is the largest "
            "per-revolution envelope of α or β. "
            + (
                "The tables are sent to the firmware as on CAN (rig_sil --schedule "
                "--steady-schedule: HOST_SCHED_ENTRY/COMMIT frames, validated on receipt); it "
                "follows them by its estimated speed."
                if self.native
                else "rig_sil --schedule is not built: the ramp table is applied as timed "
                "set-point events at the speeds of its entries "
                "(the same set-points on a constant ramp)."
            )
            + f" Constant speeds: spin-up at 1 Hz/s, {p.const_dwell_s:g} s at speed at a "
            "constant 30/50/70 °C (chambers and magnets in equilibrium from the start), "
            + (
                f"and the firmware with the planner's tables ({p.sched_dwell_s:g} s at speed); "
                if self.native
                else "and a constant run at the planner's steady choice; "
            )
            + f"the mean envelope max(α, β) of the last {p.const_measure_s:g} s.",
        )
        if not self.native:
            sec.checks.append(
                Check(
                    "Schedule",
                    "firmware speed → set-point table (rig_sil --schedule)",
                    "not in this build",
                    "firmware/README.md",
                    "–",
                    "–",
                    "pending",
                    "emulated here by timed set-points",
                )
            )
        ramp_figs = []
        for d in p.sched_ramps_s:
            t = self.tables(d)
            const = {}
            for T in p.sched_levels:
                r, _ = analyse_ramp(ctx.csv(f"sched{d:g}_const{T:g}"), f"sma{T:g}", f"{T:g} °C")
                const[T] = (r, *max_envelope_deg(r))
            best_T = min(const, key=lambda k: const[k][1])
            best = const[best_T][1]
            if t is None:
                sec.checks.append(
                    Check(
                        "Schedule",
                        f"{d:g} s ramp: planned table",
                        "no table (make paper-schedule)",
                        "–",
                        "–",
                        "–",
                        "pending",
                    )
                )
                continue
            table, _, doc = t
            path = ctx.csv(f"sched{d:g}_planned")
            if self.native:
                ok, how = self._followed(path, table, "ramp")
                sec.checks.append(
                    Check(
                        "Schedule",
                        f"{d:g} s ramp: firmware accepted and followed the ramp table",
                        how,
                        "firmware/README.md: validated on receipt",
                        "–",
                        "no rejection, ≥ 99.5 % of rows",
                        status(ok),
                    )
                )
            r, _ = analyse_ramp(path, "sma30", "scheduled")
            mx, where = max_envelope_deg(r)
            margin = 100.0 * (1.0 - mx / best)
            pred = doc.get("max_envelope_deg", {})
            p_sched = float(pred.get("scheduled", math.nan))
            p_const = min(
                (v for k, v in pred.items() if k.startswith("constant")), default=math.nan
            )
            table_txt = ", ".join(
                f"{s:g} Hz → {v:g} °C"
                for s, v in zip(table.speed_hz, table.setpoint_degc, strict=True)
            )
            sec.checks.append(
                Check(
                    "Schedule",
                    f"{d:g} s ramp: scheduled vs best constant",
                    f"{mx:.3f}° ({where}) vs {best:.3f}° at {best_T:g} °C: margin {margin:.1f} %",
                    f"below the best constant run (the planner's model: {p_sched:.3f}° vs "
                    f"{p_const:.3f}°)",
                    fmt_pct(-margin),
                    "margin > 0",
                    "info" if p.quick else status(margin > 0.0),
                    f"table {table_txt}; constant: "
                    + ", ".join(f"{T:g} °C {v[1]:.3f}°" for T, v in const.items()),
                )
            )
            keyed = [
                (f"sma{T:g}", f"constant {T:g} °C", const[T][0])
                for T in (30.0, 70.0, best_T)
                if T in const
            ]
            keyed = list({k: (k, n, x) for k, n, x in keyed}.values())
            keyed.append(("scheduled", "planner's table", r))
            ramp_figs.append(plots.envelope_figure(keyed, ctx.out / f"schedule_ramp{d:g}.png"))
            sec.data[f"ramp{d:g}"] = {
                "scheduled_deg": mx,
                "constant_deg": {f"{T:g}": v[1] for T, v in const.items()},
                "margin_pct": margin,
                "table": table_txt,
                "predicted_deg": pred,
            }
        sec.figures.extend(ramp_figs)
        # constant speeds
        t = self.tables(p.sched_ramps_s[0])
        steady = t[1] if t is not None else None
        rows = []
        for f in self.const_speeds(p):
            amps: dict[float, float] = {}
            for T in SMA_TEMPS:
                amps[T] = self._amp(ctx.csv(f"const_{f:g}Hz_{T:g}C"), p.const_measure_s)
            best_T = min(amps, key=lambda k: amps[k])
            row: dict[str, Any] = {
                "speed_hz": f,
                "amps_deg": {f"{k:g}": v for k, v in amps.items()},
                "best_degc": best_T,
            }
            if steady is None:
                rows.append(row)
                continue
            choice = float(steady.at(f))
            if self.native:
                path = ctx.csv(f"const_{f:g}Hz_planner")
                a_choice = self._amp(path, p.const_measure_s)
                ok_fw, how = self._followed(path, steady, "hold")
                how = "firmware: " + how
            else:
                a_choice = (
                    amps[choice]
                    if choice in amps
                    else self._amp(ctx.csv(f"const_{f:g}Hz_{choice:g}C"), p.const_measure_s)
                )
                ok_fw, how = True, "constant set-point at the table's value (emulated)"
            regret = 100.0 * (a_choice / amps[best_T] - 1.0)
            row.update({"choice_degc": choice, "choice_amp_deg": a_choice, "regret_pct": regret})
            rows.append(row)
            sec.checks.append(
                Check(
                    "Schedule",
                    f"{f:g} Hz constant: planner's choice",
                    f"{choice:g} °C: {a_choice:.3f}°",
                    f"best of 30/50/70: {best_T:g} °C {amps[best_T]:.3f}°",
                    fmt_pct(regret),
                    "≤ +5 %",
                    "info" if p.quick else status(regret <= 5.0 and ok_fw),
                    " / ".join(f"{k:g} °C {v:.3f}°" for k, v in sorted(amps.items())) + "; " + how,
                )
            )
        if steady is None:
            sec.checks.append(
                Check(
                    "Schedule",
                    "constant speeds: planner's choice",
                    "no steady table",
                    "–",
                    "–",
                    "–",
                    "pending",
                )
            )
        sec.data["constant_speeds"] = rows
        return sec

    @staticmethod
    def _amp(path: Path, measure_s: float) -> float:
        d = load(path, ("t_s", "speed_hz", "alpha_rad", "beta_rad"))
        t1 = float(d["t_s"][-1])
        return max(steady_amp(d, s, t1 - measure_s, t1) for s in ("alpha", "beta"))
