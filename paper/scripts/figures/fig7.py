# ruff: noqa: RUF001, RUF002  (greek letters, degree signs and dashes in report text)
"""Figs. 7-8: ramp-ups 0 -> 20 Hz in 25 s, envelopes and kinetic energy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from campaign_runs import Run, load
from rig_host import analysis, paper, plots, report
from rig_host.rig_params import RigParams

from figures.common import (
    RUN_KEYS,
    Check,
    Context,
    Figure,
    Profile,
    Section,
    analyse_ramp,
    fmt_pct,
    status,
)

# ---------------------------------------------------------------- Figs. 7-8 -----


def kinetic_energy(d: dict[str, np.ndarray], p: RigParams) -> tuple[np.ndarray, np.ndarray]:
    """Vibration kinetic energy [J] of the rotor, ½ It (α̇² + β̇²), and of the housings,
    ½ (m1 + m2) ẋ² + ½ m2 ẏ² (the lower housing moves in x only). The spin energy ½ Ip ω²
    (the drive's, ~0.5 J at 20 Hz) is left out."""
    rotor = 0.5 * p.It_kg_m2 * (d["alpha_dot_rad_s"] ** 2 + d["beta_dot_rad_s"] ** 2)
    housing = 0.5 * (p.m1_kg + p.m2_kg) * d["x_dot_m_s"] ** 2 + 0.5 * p.m2_kg * d["y_dot_m_s"] ** 2
    return rotor, housing


class Fig7Ramps(Figure):
    key = "fig7"

    def runs(self) -> list[Run]:
        return self._runs(self.setup.profile)

    def analyse(self, ctx: Context) -> list[Section]:
        return list(self._analyse(ctx))

    keys = ("steel", "sma30", "sma50", "sma70")

    def _runs(self, p: Profile) -> list[Run]:
        out = []
        for k in self.keys:
            c, t = RUN_KEYS[k]
            out.append(
                Run(
                    f"ramp25_{k}",
                    "sim",
                    [
                        "--config",
                        c,
                        "--temp-degc",
                        f"{t:g}",
                        "--ramp-hz",
                        f"0:20:{p.ramp_s:g}",
                        "--duration-s",
                        f"{p.ramp_s:g}",
                        "--rate-hz",
                        "1000",
                    ],
                    p.ramp_s,
                    {"config": c},
                )
            )
        return out

    def _analyse(self, ctx: Context) -> tuple[Section, Section]:
        ramp_s = ctx.profile.ramp_s
        sec = Section(
            self.key,
            f"Fig. 7 — ramp-ups 0→20 Hz in {ramp_s:g} s: envelopes and the four peaks",
            "Four resonance peaks; SMA 30 °C lowest at peaks 1–2, SMA 70 °C lowest at peaks "
            "3–4; the SMA peaks about 50 % below steel.",
            "Offline plant (hil_plant_sim --ramp-hz 0:20:25, prescribed speed and air "
            "temperature as in the paper's simulations), ground-truth α, β at 1 kHz; "
            "per-revolution envelopes, resonance peaks named after the paper's modes and the "
            "Fig. 7 claims by rig_host (analysis.analyze, report.ramp_checks).",
        )
        runs: list[tuple[str, analysis.RunAnalysis]] = []
        data: dict[str, dict[str, np.ndarray]] = {}
        for k in self.keys:
            path = ctx.csv(f"ramp25_{k}")
            res, _ = analyse_ramp(path, k, k)
            runs.append((k, res))
            data[k] = load(
                path,
                (
                    "t_s",
                    "speed_hz",
                    "alpha_dot_rad_s",
                    "beta_dot_rad_s",
                    "x_dot_m_s",
                    "y_dot_m_s",
                    "contact_flag",
                ),
            )
        for c in report.ramp_checks(runs):
            sec.checks.append(
                Check(
                    "Fig. 7",
                    c.claim,
                    c.detail,
                    "paper Fig. 7",
                    "–",
                    (
                        f"best SMA {100 * paper.RAMP_BELOW_STEEL_BAND[0]:.0f}–"
                        f"{100 * paper.RAMP_BELOW_STEEL_BAND[1]:.0f} % below steel"
                    )
                    if "steel" in c.claim
                    else "as stated",
                    c.status if c.status != "n/a" else "fail",
                )
            )
        rows = report.peak_rows(runs)
        for r in rows:
            if r["measured_deg"] is None:
                continue
            sec.checks.append(
                Check(
                    "Fig. 7",
                    f"{r['config']} ramp peak {r['mode']} ({r['signal']})",
                    f"{r['measured_deg']:.3f}° at {r['measured_hz']:.2f} Hz",
                    "Table 3 (steady) "
                    + (
                        f"{r['paper_deg']:.2f}° at {r['paper_hz']:.1f} Hz"
                        if r["paper_deg"]
                        else "impacts"
                    ),
                    fmt_pct(r["deviation_pct"]),
                    "info: a ramp passes a peak before it builds up",
                    "info",
                )
            )
        contact = {k: int(np.sum(d["contact_flag"] > 0)) for k, d in data.items()}
        sec.checks.append(
            Check(
                "Fig. 7",
                "ramp-ups free of rotor–bearing contact",
                ", ".join(f"{k}: {v}" for k, v in contact.items()),
                "paper: impacts only in steel steady sweeps",
                "–",
                "0 samples",
                status(not any(contact.values())),
            )
        )
        keyed = [(k, paper.CONFIG_TITLES.get(k, k), r) for k, r in runs]
        sec.figures.append(plots.envelope_figure(keyed, ctx.out / "fig7_envelopes.png"))
        sec.data["peaks"] = rows
        fig8 = self.energy(ctx, runs, data)
        return sec, fig8

    def energy(
        self,
        ctx: Context,
        runs: list[tuple[str, analysis.RunAnalysis]],
        data: dict[str, dict[str, np.ndarray]],
    ) -> Section:
        sec = Section(
            "fig8",
            "Fig. 8 — kinetic energy of rotor and housings along the ramp-ups",
            "The paper plots the kinetic energy of the rotor and of the bearing housings "
            "along the Fig. 7 ramp-ups: where each resonance puts its energy.",
            "From the runner's state columns (alpha_dot, beta_dot, x_dot, y_dot; Table 2 "
            "masses): rotor ½It(α̇²+β̇²), housings ½(m1+m2)ẋ² + ½m2ẏ² (spin energy ½Ipω² left "
            "out); the per-revolution maximum against speed, and its value at each of the "
            "four peaks (largest within ±0.4 Hz of the envelope peak). The paper gives no "
            "numbers: the checks are the Fig. 7 orderings in energy terms.",
        )
        p = RigParams()
        table: dict[str, dict[int, tuple[float, float]]] = {}
        curves: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        for k, res in runs:
            d = data[k]
            rot, hou = kinetic_energy(d, p)
            theta = d["theta_rad"]
            er = analysis.revolution_envelope(d["t_s"], theta, rot, d["speed_hz"])
            eh = analysis.revolution_envelope(d["t_s"], theta, hou, d["speed_hz"])
            curves[k] = (er.speed_hz, er.upper, eh.upper)
            table[k] = {}
            for mode in (1, 2, 3, 4):
                m = res.modes.get(mode)
                if m is None:
                    continue
                sel = np.abs(er.speed_hz - m.speed_hz) <= 0.4
                if np.any(sel):
                    table[k][mode] = (float(np.max(er.upper[sel])), float(np.max(eh.upper[sel])))
        rows = [
            "<table><tr><th class='l'>run</th>"
            + "".join(
                f"<th>peak {m}: rotor / housings [mJ] (housing share)</th>" for m in (1, 2, 3, 4)
            )
            + "</tr>"
        ]
        for k, per in table.items():
            cells = []
            for m in (1, 2, 3, 4):
                if m in per:
                    r, h = per[m]
                    cells.append(
                        f"<td>{1e3 * r:.2f} / {1e3 * h:.2f} ({100 * h / (r + h):.0f} %)</td>"
                    )
                else:
                    cells.append("<td>–</td>")
            rows.append(f"<tr><td class='l'>{k}</td>{''.join(cells)}</tr>")
        rows.append("</table>")
        sec.html.append("".join(rows))
        sec.data["energy_mJ"] = {
            k: {m: [1e3 * v[0], 1e3 * v[1]] for m, v in per.items()} for k, per in table.items()
        }
        for best, modes, claim in (
            ("sma30", (1, 2), "SMA 30 °C has the least kinetic energy at peaks 1–2"),
            ("sma70", (3, 4), "SMA 70 °C has the least kinetic energy at peaks 3–4"),
        ):
            bad, parts = [], []
            for m in modes:
                others = [k for k in table if k != best and not (k == "steel" and m >= 3)]
                b = table.get(best, {}).get(m)
                for o in others:
                    ov = table[o].get(m)
                    if b is None or ov is None:
                        bad.append(f"peak {m}: {best if b is None else o} missing")
                        continue
                    parts.append(f"peak {m}: {1e3 * sum(b):.2f} vs {o} {1e3 * sum(ov):.2f} mJ")
                    if sum(b) >= sum(ov):
                        bad.append(
                            f"peak {m}: {best} {1e3 * sum(b):.2f} ≥ {o} {1e3 * sum(ov):.2f} mJ"
                        )
            sec.checks.append(
                Check(
                    "Fig. 8",
                    claim,
                    "; ".join(bad or parts),
                    "Fig. 7 ordering, in energy",
                    "–",
                    "as stated",
                    status(not bad),
                )
            )
        sec.figures.append(self.plot_energy(curves, ctx.out / "fig8_energy.png"))
        return sec

    @staticmethod
    def plot_energy(
        curves: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]], path: Path
    ) -> Path:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True)
        for i, (k, (f, r, h)) in enumerate(curves.items()):
            c = plots.COLOURS.get(k, f"C{i}")
            axes[0].semilogy(f, np.maximum(1e3 * r, 1e-6), color=c, lw=1, label=k)
            axes[1].semilogy(f, np.maximum(1e3 * h, 1e-6), color=c, lw=1, label=k)
        axes[0].set_ylabel("rotor KE [mJ]")
        axes[1].set_ylabel("housings KE [mJ]")
        axes[1].set_xlabel("shaft speed [Hz]")
        for ax in axes:
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
            ax.set_ylim(bottom=1e-4)
        axes[0].set_title(
            "Kinetic energy along the ramp-ups, per-revolution maximum (cf. the paper's Fig. 8)"
        )
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path
