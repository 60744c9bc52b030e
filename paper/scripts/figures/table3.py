# ruff: noqa: RUF001, RUF002  (greek letters, degree signs and dashes in report text)
"""Table 3, Figs. 9-10: stepped up/down sweeps (the paper-hb sweeps)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from campaign_runs import CampaignError, Run
from rig_host import analysis, logio, paper, plots, report

from figures.common import (
    RUN_KEYS,
    Check,
    Context,
    Figure,
    Profile,
    Section,
    fmt_pct,
    reference_hz,
    status,
)

# ---------------------------------------------------------------- Table 3, Figs. 9-10 -----

SWEEP_CASES = (
    ("sma30", "sma_30C"),
    ("sma50", "sma_50C"),
    ("sma70", "sma_70C"),
    ("steel", "steel_25C"),
    ("sma50_nocubic", "sma_50C_nocubic"),
)
JUMP_WITH, JUMP_WITHOUT = 0.08, 0.04  # of the peak: the plant's acceptance thresholds


class Table3Sweeps(Figure):
    key = "table3"

    def runs(self) -> list[Run]:
        return self._runs(self.setup.profile, self.setup.hb_dir)

    def analyse(self, ctx: Context) -> list[Section]:
        return [self._analyse(ctx)]

    def _runs(self, p: Profile, hb_dir: Path | None) -> list[Run]:
        """Own sweeps only when paper-hb's are not there (the quick pipeline)."""
        if hb_dir is not None and all(
            (hb_dir / f"td_{c}_{d}.csv").exists() for _, c in SWEEP_CASES for d in ("up", "down")
        ):
            return []
        runs = []
        f0, f1, st = p.sweep_spec.split(":")
        for key, case in SWEEP_CASES:
            config = "steel" if key == "steel" else "sma"
            temp = RUN_KEYS.get(key.split("_")[0], ("sma", 50.0))[1]
            extra = ["--set", "kappa1_N_m3=0", "--set", "kappa2_N_m3=0"] if "nocubic" in key else []
            for d, spec in (("up", f"{f0}:{f1}:{st}"), ("down", f"{f1}:{f0}:{st}")):
                runs.append(
                    Run(
                        f"td_{case}_{d}",
                        "sim",
                        [
                            "--config",
                            config,
                            "--temp-degc",
                            f"{temp:g}",
                            "--sweep-hz",
                            spec,
                            "--dwell-s",
                            f"{p.sweep_dwell_s:g}",
                            "--measure-s",
                            f"{p.sweep_measure_s:g}",
                            "--settle-s",
                            "0.5",
                            *extra,
                        ],
                        0.0,
                        {},
                    )
                )
        return runs

    def _analyse(self, ctx: Context) -> Section:
        sec = Section(
            self.key,
            "Figs. 9–10 and Table 3 — steady-state up- and down-sweeps 5–15 Hz",
            "Table 3 (simulation): peak fundamental amplitude of mode 1 (α), 2 (β), 3 (β), "
            "4 (α) for steel and SMA 30/50/70 °C; steel impacts at modes 3–4; modes 3–4 "
            "stiffen (cubic PMB terms) with jumps between up- and down-sweeps, which vanish "
            "without κ1, κ2.",
            "Stepped sweeps of the offline plant (hil_plant_sim --sweep-hz: 6 s dwell, "
            "fundamental harmonic over the last 2 s; 0.05 Hz steps through modes 1–2, 0.02 Hz "
            "through modes 3–4), the same runs as make paper-hb; Table 3 rows and pass/fail "
            "by rig_host (analysis.analyze_sweep_table, report.peak_rows; the larger of the "
            "up and down state per mode).",
        )
        sweeps: dict[str, dict[str, np.ndarray]] = {}
        rows_all: list[dict[str, Any]] = []
        sweep_dir = ctx.out / "sweeps"
        sweep_dir.mkdir(parents=True, exist_ok=True)
        for key, case in SWEEP_CASES:
            up, down = (self._path(ctx, case, d) for d in ("up", "down"))
            both = sweep_dir / f"{case}.csv"
            head = up.read_text().splitlines()
            tail = down.read_text().splitlines()
            if not head or not tail or head[0] != tail[0]:
                raise CampaignError(f"{up}, {down}: sweep CSVs with different headers")
            both.write_text("\n".join([*head, *tail[1:]]) + "\n")
            run = logio.read_csv(both)
            if run.meta.get("table") != "sweep":
                raise CampaignError(f"{both}: not a sweep table")
            cfg_key = key.split("_")[0]
            config, temp = RUN_KEYS[cfg_key]
            run.meta.update({"config": config, "temp_c": f"{temp:g}"})
            res = analysis.analyze_sweep_table(run, label=key, reference_hz=reference_hz(cfg_key))
            sweeps[key] = {
                "up": np.genfromtxt(up, delimiter=",", names=True),
                "down": np.genfromtxt(down, delimiter=",", names=True),
            }
            if key.endswith("nocubic"):
                continue
            rows = report.peak_rows([(cfg_key, res)])
            rows_all.extend(rows)
            for r in rows:
                if r["paper_deg"] is None and r["measured_deg"] is None:
                    continue
                tol = (
                    f"± {100 * paper.amplitude_tolerance(cfg_key):.0f} %, "
                    f"± {paper.speed_tolerance_hz(r['mode']):g} Hz"
                )
                sec.checks.append(
                    Check(
                        "Table 3",
                        f"{cfg_key} mode {r['mode']} ({r['signal']})",
                        "–"
                        if r["measured_deg"] is None
                        else f"{r['measured_deg']:.3f}° at {r['measured_hz']:.2f} Hz",
                        "impacts"
                        if r["paper_deg"] is None
                        else f"{r['paper_deg']:.2f}° at {r['paper_hz']:.1f} Hz",
                        fmt_pct(r["deviation_pct"])
                        + ("" if r["delta_hz"] is None else f", {r['delta_hz']:+.2f} Hz"),
                        tol if r["paper_deg"] is not None else "–",
                        r["status"] if r["status"] != "n/a" else "fail",
                        "steel modes 3–4: see the contact row" if r["paper_deg"] is None else "",
                    )
                )
        sec.data["rows"] = rows_all
        # contact: steel sweeping up through modes 3-4 impacts, SMA must not
        for key in ("steel", "sma30", "sma50", "sma70"):
            n = {d: int(np.sum(sweeps[key][d]["contact_flag"])) for d in ("up", "down")}
            want = key == "steel"
            hit = n["up"] + n["down"] > 0
            sec.checks.append(
                Check(
                    "Table 3",
                    f"{key}: rotor–bearing contact in the sweeps",
                    f"up {n['up']}, down {n['down']} speeds with contact",
                    "impacts at modes 3–4" if want else "no impacts (SMA)",
                    "–",
                    "contact" if want else "none",
                    status(hit == want),
                )
            )
        # jumps
        for key, want in (("sma50", True), ("sma70", True), ("sma50_nocubic", False)):
            h, at = self.hysteresis(sweeps[key]["up"], sweeps[key]["down"])
            ok = h > JUMP_WITH if want else h < JUMP_WITHOUT
            sec.checks.append(
                Check(
                    "Figs. 9–10",
                    f"{key}: up/down difference through modes 3–4",
                    f"{100 * h:.1f} % of the peak at {at:.2f} Hz",
                    "jump (co-existing states)" if want else "no jump without κ1, κ2",
                    "–",
                    f"> {100 * JUMP_WITH:.0f} %" if want else f"< {100 * JUMP_WITHOUT:.0f} %",
                    status(ok),
                    "threshold of the plant's acceptance test (tests/python/plant)",
                )
            )
        sec.figures.append(self.plot(sweeps, ctx.out / "fig9_10_sweeps.png"))
        if ctx.hb_dir is not None:
            for name in ("fig11_sma_50C.png", "fig11_sma_30C.png"):
                if (ctx.hb_dir / name).exists():
                    sec.figures.append(ctx.hb_dir / name)
            md = ctx.hb_dir / "summary.md"
            if md.exists():
                sec.data["hb_summary_md"] = md.read_text()
        return sec

    @staticmethod
    def _path(ctx: Context, case: str, d: str) -> Path:
        name = f"td_{case}_{d}"
        if name in ctx.results:
            return ctx.results[name].path
        if ctx.hb_dir is None:
            raise CampaignError(f"no sweep {name}: give --hb-dir (make paper-hb)")
        p = ctx.hb_dir / f"{name}.csv"
        if not p.exists():
            raise CampaignError(f"{p}: missing (make paper-hb writes it)")
        return p

    @staticmethod
    def hysteresis(up: np.ndarray, down: np.ndarray, above_hz: float = 10.0) -> tuple[float, float]:
        """Largest |up − down| of the α or β amplitude at common speeds above `above_hz`,
        relative to that coordinate's peak (as the plant's acceptance test)."""
        worst, at = 0.0, math.nan
        su, sd = np.round(up["speed_hz"], 4), np.round(down["speed_hz"], 4)
        common = np.intersect1d(su[su > above_hz], sd)
        if common.size == 0:
            return 0.0, math.nan
        for col in ("alpha_amp_deg", "beta_amp_deg"):
            au = np.interp(common, su, up[col])
            o = np.argsort(sd)
            ad = np.interp(common, sd[o], down[col][o])
            peak = max(float(up[col].max()), float(down[col].max()))
            d = np.abs(au - ad) / peak
            j = int(np.argmax(d))
            if d[j] > worst:
                worst, at = float(d[j]), float(common[j])
        return worst, at

    @staticmethod
    def plot(sweeps: dict[str, dict[str, np.ndarray]], path: Path) -> Path:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True, constrained_layout=True)
        for i, key in enumerate(("steel", "sma30", "sma50", "sma70")):
            c = plots.COLOURS.get(key, f"C{i}")
            for d, ls in (("up", "-"), ("down", "--")):
                s = sweeps[key][d]
                o = np.argsort(s["speed_hz"])
                for ax, col in zip(axes, ("alpha_amp_deg", "beta_amp_deg"), strict=True):
                    ax.plot(
                        s["speed_hz"][o],
                        s[col][o],
                        ls,
                        color=c,
                        lw=1,
                        label=f"{key} {d}" if col == "alpha_amp_deg" else None,
                    )
                    hit = s["contact_flag"][o] > 0
                    if np.any(hit):
                        ax.plot(s["speed_hz"][o][hit], s[col][o][hit], "x", color="m", ms=4)
        axes[0].set_ylabel("α 1× amplitude [deg] (Fig. 9)")
        axes[1].set_ylabel("β 1× amplitude [deg] (Fig. 10)")
        axes[1].set_xlabel("shaft speed [Hz]")
        for ax in axes:
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=7, ncol=4)
        axes[0].set_title("Steady-state stepped sweeps, up (solid) and down (dashed); × contact")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path
