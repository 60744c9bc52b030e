#!/usr/bin/env python3
"""Harmonic balance against time-domain stepped sweeps of the plant (the paper's Fig. 11).

For each case (configuration, temperature, with/without the cubic PMB terms) this runs
  1. the plant's SMA complex-modulus tool once (the table the harmonic balance interpolates),
  2. the harmonic-balance continuation 5-15 Hz (rig_host.harmonic_balance),
  3. stepped steady-state up- and down-sweeps of the C plant (build/hil_plant_sim --sweep-hz),
and writes to --out: per case a figure (fig11_<case>.png), the HB JSON and the two sweep
CSVs as the runner wrote them (td_<case>_up.csv, td_<case>_down.csv), plus summary.json
and summary.md (peaks, saddle-nodes, jumps, deviations, wall times, speed-up).

Reference: Enemark & Santos, J. Sound Vib. 369 (2016) 29-49 (section 5.1, Fig. 11, Table 3).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from hb_common import (
    CampaignError,
    Case,
    Sweep,
    make_modulus_table,
    parse_td_sweep,
    run_hb,
    sweep_spec,
    td_sweep_command,
)
from rig_host.harmonic_balance import HBResult, plot_result, result_to_json
from rig_host.sma_modulus import ModulusTable
from rig_host.tasks import CommandTask, Engine, EngineOptions, TaskError, add_engine_arguments

# The paper's Table 3, simulation column: peak rotor amplitude [deg] and frequency [Hz] of
# modes 1 (alpha), 2 (beta), 3 (beta), 4 (alpha). Steel modes 3-4 ended in impacts.
PAPER_TABLE3 = {
    "steel_25C": {"mode1": (1.34, 6.9), "mode2": (0.75, 7.8)},
    "sma_30C": {"mode1": (0.55, 6.1), "mode2": (0.22, 7.0), "mode3": (0.91, 12.8),
                "mode4": (0.77, 13.3)},
    "sma_50C": {"mode1": (0.70, 6.6), "mode2": (0.39, 7.5), "mode3": (0.77, 12.8),
                "mode4": (0.68, 13.3)},
    "sma_70C": {"mode1": (0.75, 7.1), "mode2": (0.54, 8.1), "mode3": (0.56, 12.9),
                "mode4": (0.50, 13.4)},
}  # fmt: skip
MODES = (("mode1", "alpha_deg", 0.0, 10.0), ("mode2", "beta_deg", 0.0, 10.0),
         ("mode3", "beta_deg", 10.0, 99.0), ("mode4", "alpha_deg", 10.0, 99.0))  # fmt: skip
FOLD_GUARD_HZ = 0.1  # deviations are not scored this close to a saddle-node
MIN_AMP_FRACTION = 0.15  # nor where the HB amplitude is below this fraction of its peak


def td_peaks(sw: Sweep) -> dict[str, dict[str, float]]:
    out = {}
    for mode, key, lo, hi in MODES:
        sel = (sw.speed_hz >= lo) & (sw.speed_hz < hi)
        if not np.any(sel):
            continue
        a = getattr(sw, key)[sel]
        j = int(np.argmax(a))
        out[mode] = {"amp_deg": float(a[j]), "f_hz": float(sw.speed_hz[sel][j])}
    return out


def hb_sweep_curve(res: HBResult, direction: int, key: str) -> tuple[np.ndarray, np.ndarray]:
    idx = res.sweep(direction)
    f = res.f_hz[idx]
    a = res.amplitudes()[key][idx]
    order = np.argsort(f)
    return f[order], a[order]


def deviations(res: HBResult, sw: Sweep) -> dict[str, float]:
    """|TD - HB| at the sweep speeds, as % of the HB peak of that coordinate and region."""
    folds = np.array([float(f.y[8]) for f in res.branch.folds])
    out: dict[str, float] = {}
    for key in ("alpha_deg", "beta_deg"):
        f_hb, a_hb = hb_sweep_curve(res, sw.direction, key)
        hb_at = np.interp(sw.speed_hz, f_hb, a_hb)
        td = getattr(sw, key)
        errs = []
        for lo, hi in ((0.0, 10.0), (10.0, 99.0)):
            sel = (sw.speed_hz >= lo) & (sw.speed_hz < hi) & ~sw.contact
            if folds.size:
                sel &= np.min(np.abs(sw.speed_hz[:, None] - folds[None, :]), axis=1) > FOLD_GUARD_HZ
            region = (f_hb >= lo) & (f_hb < hi)
            if not np.any(sel) or not np.any(region):
                continue
            peak = float(np.max(a_hb[region]))
            sel &= hb_at >= MIN_AMP_FRACTION * peak
            errs.extend((100.0 * np.abs(td[sel] - hb_at[sel]) / peak).tolist())
        if errs:
            out[f"{key}_median_pct"] = float(np.median(errs))
            out[f"{key}_max_pct"] = float(np.max(errs))
            out[f"{key}_points"] = len(errs)
    return out


def up_down_split(up: Sweep, down: Sweep) -> dict[str, float]:
    """Largest up/down amplitude difference at common speeds above 10 Hz (co-existence)."""
    common = np.intersect1d(np.round(up.speed_hz, 4), np.round(down.speed_hz, 4))
    common = common[common > 10.0]
    out = {}
    for key in ("alpha_deg", "beta_deg"):
        au = np.interp(common, up.speed_hz, getattr(up, key))
        ad = np.interp(common, down.speed_hz[::-1], getattr(down, key)[::-1])
        d = np.abs(au - ad)
        j = int(np.argmax(d)) if d.size else 0
        out[key] = float(d[j]) if d.size else 0.0
        out[f"{key}_at_hz"] = float(common[j]) if d.size else math.nan
    return out


def hb_up_down_split(res: HBResult, speeds: np.ndarray) -> dict[str, float]:
    out = {}
    sp = speeds[speeds > 10.0]
    for key in ("alpha_deg", "beta_deg"):
        fu, au = hb_sweep_curve(res, 1, key)
        fd, ad = hb_sweep_curve(res, -1, key)
        d = np.abs(np.interp(sp, fu, au) - np.interp(sp, fd, ad))
        j = int(np.argmax(d)) if d.size else 0
        out[key] = float(d[j]) if d.size else 0.0
        out[f"{key}_at_hz"] = float(sp[j]) if d.size else math.nan
    return out


def plot_case(res: HBResult, up: Sweep, down: Sweep, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    amp = res.amplitudes()
    stable = res.stable
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for ax, key, label in ((axes[0], "alpha_deg", r"$\alpha$"), (axes[1], "beta_deg", r"$\beta$")):
        a = amp[key]
        ax.plot(res.f_hz, np.where(stable, a, np.nan), "k-", lw=1.3, label="HB stable")
        ax.plot(res.f_hz, np.where(~stable, a, np.nan), "r--", lw=1.1, label="HB unstable")
        for fold in res.branch.folds:
            j = 0 if key == "alpha_deg" else 1
            z = fold.y[:8] / np.array([100.0, 100.0, 1000.0, 1000.0] * 2)
            ax.plot(fold.y[8], math.degrees(math.hypot(z[j], z[j + 4])), "ko", ms=5, mfc="w")
        ax.plot(up.speed_hz, getattr(up, key), "^", color="tab:blue", ms=3.5, label="time, up")
        ax.plot(down.speed_hz, getattr(down, key), "v", color="tab:orange", ms=3.5,
                label="time, down")  # fmt: skip
        for sw in (up, down):
            if sw.contact.any():
                ax.plot(sw.speed_hz[sw.contact], getattr(sw, key)[sw.contact], "x", color="m",
                        ms=6, label="contact" if sw is up else None)  # fmt: skip
        ax.set_ylabel(f"{label} amplitude [deg]")
        ax.grid(True, alpha=0.3)
    axes[0].plot([], [], "ko", ms=5, mfc="w", label="saddle-node")
    axes[0].legend(fontsize=7, ncol=3, loc="upper left")
    axes[0].set_title(title, fontsize=10)
    axes[1].set_xlabel("speed [Hz]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fmt_peaks(pk: dict[str, dict[str, float]]) -> str:
    return " / ".join(
        f"{pk[m]['amp_deg']:.2f}@{pk[m]['f_hz']:.2f}" if m in pk else "-"
        for m in ("mode1", "mode2", "mode3", "mode4")
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim", default="build/hil_plant_sim")
    ap.add_argument("--modulus-tool", default="build/hil_plant_sma_modulus")
    ap.add_argument("--modulus-table", help="use this table instead of running the tool")
    ap.add_argument("--out", default="out/paper/hb")
    ap.add_argument(
        "--cases", default="sma:30,sma:50,sma:70,sma:50:nocubic,steel:25", help="comma list"
    )
    ap.add_argument("--dwell-s", type=float, default=6.0)
    ap.add_argument("--measure-s", type=float, default=2.0)
    ap.add_argument("--quick", action="store_true", help="0.1 Hz steps, 3 s dwell (smoke run)")
    add_engine_arguments(ap)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        cases = [Case.parse(c) for c in args.cases.split(",") if c]
        if args.modulus_table:
            table, table_cmd = ModulusTable.from_csv(args.modulus_table), ["(given)"]
        else:
            table, table_cmd = make_modulus_table(Path(args.modulus_tool), out / "sma_modulus.csv")
    except (CampaignError, ValueError) as exc:
        print(f"hb_fig11: error: {exc}", file=sys.stderr)
        return 2
    dwell = 3.0 if args.quick else args.dwell_s
    measure = min(args.measure_s, dwell / 2)
    summary: dict[str, object] = {
        "reference": "Enemark & Santos, J. Sound Vib. 369 (2016) 29-49, Fig. 11 / Table 3",
        "modulus_table": table.source,
        "modulus_command": table_cmd,
        "sweep": {"dwell_s": dwell, "measure_s": measure, "quick": args.quick},
        "cases": {},
    }
    lines = [
        "# Harmonic balance vs time-domain stepped sweeps (paper Fig. 11)",
        "",
        f"SMA complex modulus: `{table.source}` (plant law, tool `{table_cmd[0]}`).",
        f"Stepped sweeps: dwell {dwell:g} s, fundamental over the last {measure:g} s.",
        "Peaks: amplitude [deg] @ speed [Hz] of modes 1 (alpha), 2 (beta), 3 (beta), 4 (alpha).",
        "",
        "| case | HB up-sweep peaks | time up-sweep peaks | paper Table 3 | HB saddle-nodes [Hz]"
        " | up/down split HB / time [deg] | dev. median / max [% of peak] | HB [s] | time [s]"
        " | speed-up |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    # every time-domain sweep of every case as one batch of tasks, the HB solves here
    specs = {d: sweep_spec(d) for d in (1, -1)}
    if args.quick:
        specs = {1: "5:15:0.1", -1: "15:5:0.1"}
    jobs = [(case, d) for case in cases for d in (1, -1)]
    commands = [
        td_sweep_command(
            Path(args.sim).resolve(), c, d, spec=specs[d], dwell_s=dwell, measure_s=measure,
            out="@sweep.csv@",
        )
        for c, d in jobs
    ]  # fmt: skip
    tasks = [
        CommandTask(
            tuple(cmd), outputs=("sweep.csv",), label=f"{c.name} {'up' if d > 0 else 'down'}"
        )
        for (cmd, _), (c, d) in zip(commands, jobs, strict=True)
    ]
    try:
        with Engine(EngineOptions.from_args(args)) as engine:
            done = engine.run_commands(tasks, label="paper-hb sweeps")
        sweeps: dict[tuple[str, int], Sweep] = {}
        for (cmd, simulated), (c, d), res_td in zip(commands, jobs, done, strict=True):
            if res_td.returncode != 0 or "sweep.csv" not in res_td.outputs:
                raise CampaignError(
                    f"{' '.join(cmd)} failed ({res_td.returncode}): {res_td.stderr.strip()}"
                )
            text = res_td.outputs["sweep.csv"].decode()
            sweeps[(c.name, d)] = parse_td_sweep(cmd, text, d, res_td.wall_s, simulated)
    except (CampaignError, TaskError) as exc:
        print(f"hb_fig11: error: {exc}", file=sys.stderr)
        return 2
    for case in cases:
        try:
            res = run_hb(case, table)
            up, down = sweeps[(case.name, 1)], sweeps[(case.name, -1)]
        except (CampaignError, RuntimeError, ValueError) as exc:
            print(f"hb_fig11: {case.name}: error: {exc}", file=sys.stderr)
            return 2
        doc = result_to_json(res)
        (out / f"hb_{case.name}.json").write_text(json.dumps(doc, indent=1))
        # the raw time-domain sweeps, for the campaign's Table 3 / Figs. 9-10 (make paper)
        for sw, tag in ((up, "up"), (down, "down")):
            (out / f"td_{case.name}_{tag}.csv").write_text(sw.csv_text)
        plot_result(res, out / f"hb_{case.name}.png", f"HB {case.name}")
        src = "steel (no table)" if case.config == "steel" else "plant SMA law table"
        plot_case(res, up, down, out / f"fig11_{case.name}.png",
                  f"{case.name}: harmonic balance vs time-domain sweeps ({src})")  # fmt: skip
        dev = {"up": deviations(res, up), "down": deviations(res, down)}
        split_td = up_down_split(up, down)
        split_hb = hb_up_down_split(res, up.speed_hz)
        td_time = up.seconds + down.seconds
        entry = {
            "hb": {
                "seconds": res.seconds,
                "points": len(res.f_hz),
                "folds_hz": [float(f.y[8]) for f in res.branch.folds],
                "peaks": doc["peaks"],
                "linear_modes_hz": doc["linear_modes_hz"],
                "modulus_branch_points_outside_table": doc["modulus_branch_points_outside_table"],
            },
            "td": {
                "seconds": td_time,
                "simulated_s": up.simulated_s + down.simulated_s,
                "points": len(up.speed_hz) + len(down.speed_hz),
                "peaks": {"up": td_peaks(up), "down": td_peaks(down)},
                "contact_points": int(up.contact.sum() + down.contact.sum()),
                "commands": [up.command, down.command],
            },
            "up_down_split_deg": {"hb": split_hb, "td": split_td},
            "deviation": dev,
            "speed_up": td_time / res.seconds,
            "paper_table3": PAPER_TABLE3.get(case.name),
        }
        summary["cases"][case.name] = entry  # type: ignore[index]
        paper = PAPER_TABLE3.get(case.name)
        paper_s = " / ".join(f"{a:.2f}@{f:.1f}" for a, f in paper.values()) if paper else "-"
        dv = dev["up"]
        lines.append(
            f"| {case.name} | {fmt_peaks(doc['peaks']['up'])} | {fmt_peaks(td_peaks(up))} | "
            f"{paper_s} | {', '.join(f'{f:.3f}' for f in entry['hb']['folds_hz']) or 'none'} | "
            f"{max(split_hb['alpha_deg'], split_hb['beta_deg']):.3f} / "
            f"{max(split_td['alpha_deg'], split_td['beta_deg']):.3f} | "
            f"a {dv.get('alpha_deg_median_pct', math.nan):.1f}/"
            f"{dv.get('alpha_deg_max_pct', math.nan):.1f}, "
            f"b {dv.get('beta_deg_median_pct', math.nan):.1f}/"
            f"{dv.get('beta_deg_max_pct', math.nan):.1f} | "
            f"{res.seconds:.2f} | {td_time:.1f} | {td_time / res.seconds:.0f}x |"
        )
        print(lines[-1], flush=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'summary.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
