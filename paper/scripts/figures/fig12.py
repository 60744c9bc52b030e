# ruff: noqa: RUF001  (greek letters, degree signs and dashes in report text)
"""Fig. 12: constant speed, chamber temperature changed."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from campaign_runs import CampaignError, Run, load, window
from rig_host import analysis

from figures.common import DEG, Check, Context, Figure, Profile, Section, hb_amplitude, status

# ---------------------------------------------------------------- Fig. 12 -----


@dataclass(frozen=True)
class TempCase:
    name: str
    speed_hz: float
    from_degc: float
    to_degc: float
    signal: str
    why: str
    paper_reduction_pct: float | None  # the paper's number, if it gives one


FIG12_CASES = (
    TempCase(
        "cool_mode2",
        8.2,
        70.0,
        30.0,
        "beta",
        "just below the 2nd critical speed at 70 °C (8.1 Hz): cooling moves mode 2 "
        "below the running speed (the paper's case)",
        95.0,
    ),
    TempCase(
        "heat_mode1",
        6.1,
        30.0,
        70.0,
        "alpha",
        "at the 1st critical speed of the cold springs (6.1 Hz at 30 °C): heating moves "
        "mode 1 above the running speed (to 7.1 Hz)",
        None,
    ),
    TempCase(
        "heat_mode3",
        12.6,
        30.0,
        70.0,
        "beta",
        "just below the 3rd critical speed at 30 °C (12.8 Hz, single-valued below its "
        "12.69 Hz fold): heating, the paper's best temperature for modes 3–4",
        None,
    ),
)


def steady_amp(d: dict[str, np.ndarray], sig: str, t0: float, t1: float) -> float:
    """Mean per-revolution half peak-to-peak [deg] of `sig` over [t0, t1)."""
    sel = window(d, t0, t1)
    env = analysis.revolution_envelope(
        d["t_s"][sel], d["theta_rad"][sel], d[f"{sig}_rad"][sel], d["speed_hz"][sel]
    )
    if len(env.amplitude) == 0:
        raise CampaignError(f"no whole revolution in [{t0:g}, {t1:g}) s")
    return float(np.mean(env.amplitude)) * DEG


class Fig12Temperature(Figure):
    key = "fig12"

    def runs(self) -> list[Run]:
        return self._runs(self.setup.profile)

    def analyse(self, ctx: Context) -> list[Section]:
        return [self._analyse(ctx)]

    ACCEL = 0.8  # spin-up [Hz/s]
    SIL_COLS = (
        "t_s",
        "speed_hz",
        "alpha_rad",
        "beta_rad",
        "air_a_degc",
        "air_b_degc",
        "spring_neg_x_degc",
        "magnet_degc",
        "tset_a_degc",
        "tset_b_degc",
        "faults",
    )

    def _runs(self, p: Profile) -> list[Run]:
        out = []
        for c in FIG12_CASES:
            out.append(
                Run(
                    f"fig12_{c.name}",
                    "sil",
                    [
                        "--config",
                        "sma",
                        "--temp-degc",
                        f"{c.from_degc:g}",
                        "--at",
                        f"0.5:chambers:{c.from_degc:g}:{c.from_degc:g}",
                        "--at",
                        f"1:run:{c.speed_hz:g}:{self.ACCEL:g}",
                        "--at",
                        f"{p.fig12_switch_s:g}:chambers:{c.to_degc:g}:{c.to_degc:g}",
                        "--duration-s",
                        f"{p.fig12_end_s:g}",
                        "--rate-hz",
                        "250",
                    ],
                    p.fig12_end_s,
                )
            )
        return out

    def _analyse(self, ctx: Context) -> Section:
        p = ctx.profile
        sec = Section(
            self.key,
            "Fig. 12 — constant speed, spring temperature changed",
            "At constant speed just below the 2nd critical speed at 70 °C (≈ 8.1–8.3 Hz), "
            "cooling the springs to 30 °C cuts the β vibration by most of it (paper model "
            "≈ 95 %). The paper's logic — the SMA temperature moves modes 1–2 by ~1 Hz, so "
            "the best temperature depends on speed — gives the other two cases chosen here.",
            f"Software in the loop (rig_sil: firmware + plant): spin-up at {self.ACCEL:g} Hz/s "
            f"with both chambers regulated at the start temperature, chamber set-points changed "
            f"at t = {p.fig12_switch_s:g} s (the firmware's reference shaping, the heaters, "
            "passive cooling, the 1.7 s spring lag and the 30 s magnet lag all real); amplitude "
            "= mean per-revolution half peak-to-peak of the ground-truth tilt, 5 s before the "
            f"change vs the last 10 s of {p.fig12_end_s:g} s. Reference for the two cases the "
            "paper gives no number for: the harmonic balance (make paper-hb) at the two "
            "temperatures; tolerance ± 10 %-points of the reduction.",
        )
        traces = {}
        for c in FIG12_CASES:
            d = load(ctx.csv(f"fig12_{c.name}"), self.SIL_COLS)
            traces[c.name] = d
            before = steady_amp(d, c.signal, p.fig12_switch_s - 5.0, p.fig12_switch_s)
            after = steady_amp(d, c.signal, p.fig12_end_s - 10.0, p.fig12_end_s)
            red = 100.0 * (1.0 - after / before)
            hb0 = hb_amplitude(ctx.hb_dir, c.from_degc, c.speed_hz, c.signal)
            hb1 = hb_amplitude(ctx.hb_dir, c.to_degc, c.speed_hz, c.signal)
            hb_red = None if hb0 is None or hb1 is None else 100.0 * (1.0 - hb1 / hb0)
            ref_red = c.paper_reduction_pct if c.paper_reduction_pct is not None else hb_red
            ref_txt = (
                f"≈ {c.paper_reduction_pct:g} % (paper model)"
                if c.paper_reduction_pct
                else ("–" if hb_red is None else f"{hb_red:.0f} % (harmonic balance)")
            )
            if hb_red is not None and c.paper_reduction_pct is not None:
                ref_txt += f"; HB {hb_red:.0f} %"
            faults = int(np.max(d["faults"]))
            if ref_red is None or p.quick:
                st = "info"
            else:
                st = status(abs(red - ref_red) <= 10.0 and faults == 0)
            sec.checks.append(
                Check(
                    "Fig. 12",
                    f"{c.speed_hz:g} Hz, {c.from_degc:g} → {c.to_degc:g} °C: {c.signal} cut",
                    f"{before:.3f}° → {after:.3f}° = {red:.1f} % less",
                    ref_txt,
                    "–" if ref_red is None else f"{red - ref_red:+.1f} %-points",
                    "± 10 %-points",
                    st,
                    c.why,
                )
            )
            sec.data[c.name] = {
                "before_deg": before,
                "after_deg": after,
                "reduction_pct": red,
                "hb_reduction_pct": hb_red,
                "faults": faults,
            }
            # the chamber really followed the set-point (rig_host chamber regulation)
            steps = analysis.chamber_regulation(d["t_s"], d["air_a_degc"], d["tset_a_degc"])
            last = [s for s in steps if abs(s.setpoint_degc - c.to_degc) < 0.01]
            if last:
                s = last[-1]
                ts = s.settling_time_s if s.settling_time_s is not None else math.nan
                sec.checks.append(
                    Check(
                        "Fig. 12",
                        f"{c.name}: chamber A {c.from_degc:g} → {c.to_degc:g} °C",
                        f"in ±0.3 °C after {ts:.1f} s, "
                        f"overshoot {s.overshoot_degc:.2f} °C, min {s.min_degc:.2f} °C",
                        "chamber held within ±0.3 °C (paper)",
                        "–",
                        "reaches and stays in ±0.3 °C",
                        "info" if p.quick else status(bool(s.stays_in_band)),
                        "rig_host.analysis.chamber_regulation",
                    )
                )
        sec.figures.append(self.plot(traces, ctx.out / "fig12_temperature.png", p.fig12_switch_s))
        return sec

    @staticmethod
    def plot(traces: dict[str, dict[str, np.ndarray]], path: Path, t_sw: float) -> Path:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(
            len(FIG12_CASES), 1, figsize=(10, 3.0 * len(FIG12_CASES)), constrained_layout=True
        )
        for ax, c in zip(np.atleast_1d(axes), FIG12_CASES, strict=True):
            d = traces[c.name]
            ax.plot(d["t_s"], d[f"{c.signal}_rad"] * DEG, lw=0.4, color="C0")
            ax.set_ylabel(f"{c.signal} [deg]")
            ax.set_title(
                f"{c.speed_hz:g} Hz, set-point {c.from_degc:g} → {c.to_degc:g} °C at {t_sw:g} s",
                fontsize=9,
            )
            ax.grid(True, alpha=0.3)
            tx = ax.twinx()
            tx.plot(d["t_s"], d["air_a_degc"], color="C3", lw=1, label="chamber A air")
            tx.plot(d["t_s"], d["spring_neg_x_degc"], color="C1", lw=1, ls="--", label="spring")
            tx.plot(d["t_s"], d["magnet_degc"], color="C2", lw=1, ls=":", label="magnet")
            tx.set_ylabel("temperature [°C]")
            tx.legend(fontsize=7, loc="center right")
        np.atleast_1d(axes)[-1].set_xlabel("time [s]")
        fig.suptitle("Constant speed, temperature change (cf. the paper's Fig. 12)")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path
