# ruff: noqa: RUF001  (greek letters, degree signs and dashes in report text)
"""Fig. 14: 50 s ramp, reference switched 30 -> 70 degC at 20 s."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from campaign_runs import Run
from rig_host import plots

from figures.common import (
    Check,
    Context,
    Figure,
    Profile,
    Section,
    analyse_ramp,
    fmt_pct,
    max_envelope_deg,
    mode_amp_deg,
    status,
)

# ---------------------------------------------------------------- Fig. 14 -----

ENVELOPE_TOL = 0.30  # issue 3's SMA amplitude tolerance, used for the lower-envelope claim
# Magnet-temperature lag of the "as the paper" variant [s]: the paper's model has no magnet
# thermal lag (our 30 s, mag_tau_s, is an assumption of MODEL section 2), so its Fig. 14
# magnets are at the air temperature once the air has switched. 0.05 s >> dt = 100 us.
FIG14_MAG_TAU_QUASI_STATIC_S = 0.05


@dataclass(frozen=True)
class Fig14Variant:
    key: str  # run-name infix
    tool: str  # "sim" | "sil"
    label: str
    judged: bool  # pass/fail against the paper (else info: beyond the paper's model)
    plant_set: tuple[str, ...] = ()  # extra --set FIELD=VALUE for the plant


FIG14_VARIANTS = (
    Fig14Variant(
        "simqs",
        "sim",
        "offline plant, air stepped, magnets quasi-static (as the paper)",
        True,
        (f"mag_tau_s={FIG14_MAG_TAU_QUASI_STATIC_S:g}",),
    ),
    Fig14Variant("sim", "sim", "offline plant, air stepped, magnets lag 30 s (our model)", False),
    Fig14Variant("sil", "sil", "SIL, firmware chambers (+2 K/s shaping), magnets lag 30 s", False),
)


class Fig14Switch(Figure):
    key = "fig14"

    def runs(self) -> list[Run]:
        return self._runs(self.setup.profile)

    def analyse(self, ctx: Context) -> list[Section]:
        return [self._analyse(ctx)]

    def _runs(self, p: Profile) -> list[Run]:
        out = []
        d, sw = p.fig14_ramp_s, p.fig14_switch_s
        for v in FIG14_VARIANTS:
            sets = [a for kv in v.plant_set for a in ("--set", kv)]
            for t0, t1 in ((30.0, 30.0), (70.0, 70.0), (30.0, 70.0)):
                name = f"fig14_{v.key}_{t0:g}_{t1:g}"
                start = ["--config", "sma", "--temp-degc", f"{t0:g}", "--rate-hz", "500", *sets]
                if v.tool == "sim":  # air stepped at the switch, speed prescribed
                    timing = ["--temp-switch-degc", f"{t1:g}:{sw:g}", "--ramp-hz", f"0:20:{d:g}"]
                    out.append(Run(name, "sim", [*start, *timing, "--duration-s", f"{d:g}"], d))
                else:  # the firmware's speed ramp and chamber loops, set-point stepped
                    timing = [
                        *("--at", f"0.5:chambers:{t0:g}:{t0:g}", "--at", f"1:run:20:{20.0 / d:g}"),
                        *("--at", f"{1 + sw:g}:chambers:{t1:g}:{t1:g}"),
                    ]
                    out.append(
                        Run(name, "sil", [*start, *timing, "--duration-s", f"{d + 1:g}"], d + 1)
                    )
        return out

    def _analyse(self, ctx: Context) -> Section:
        p = ctx.profile
        sec = Section(
            self.key,
            f"Fig. 14 — {p.fig14_ramp_s:g} s ramp-up, temperature reference switched 30 → 70 °C "
            f"at {p.fig14_switch_s:g} s",
            "Switching the reference from 30 °C to 70 °C at t ≈ 20 s of a 50 s ramp (after "
            "peaks 1–2, before 3–4) gives the lower envelope of the two constant-temperature "
            "runs.",
            "Three ways. (1) As the paper's simulation: offline plant (hil_plant_sim "
            "--temp-switch-degc), the chamber air stepped at the switch, the springs lagging "
            "1.7 s, the magnets at the air temperature (their 30 s lag is our assumption, "
            "not the paper's: mag_tau_s = "
            f"{FIG14_MAG_TAU_QUASI_STATIC_S:g} s here). Judged: per mode, the switched run's "
            "peak against the lower of the two constant runs (tolerance "
            f"+ {100 * ENVELOPE_TOL:.0f} %, issue 3's SMA amplitude tolerance), and its "
            "largest envelope against the better constant run. (2) The same with our 30 s "
            "magnet lag and (3) software in the loop (the firmware's chamber loops follow the "
            "new set-point with their reference shaping, at most +2 K/s, and 450 W heaters) "
            "go beyond the paper's model: reported with the spring and magnet temperatures at "
            "each peak (info), not judged against the paper. A magnet still at ~43 °C at peak "
            "3 keeps the upper bearing stiffer than in the constant 70 °C run, whose magnets "
            "start at 70 °C.",
        )
        for v in FIG14_VARIANTS:
            res = {}
            temps_at_peak: dict[int, tuple[float, float]] = {}
            for name in ("30_30", "70_70", "30_70"):
                path = ctx.csv(f"fig14_{v.key}_{name}")
                key = "sma70" if name == "70_70" else "sma30"
                r, d = analyse_ramp(path, key, name)
                res[name] = r
                if name == "30_70":
                    for m, mp in r.modes.items():
                        if mp is not None:
                            temps_at_peak[m] = (
                                float(np.interp(mp.t_s, d["t_s"], d["spring_neg_x_degc"])),
                                float(np.interp(mp.t_s, d["t_s"], d["magnet_degc"])),
                            )

            def judge(ok: bool, v: Fig14Variant = v) -> str:
                return "info" if p.quick or not v.judged else status(ok)

            for m in (1, 2, 3, 4):
                a30, a70, asw = (mode_amp_deg(res[n], m) for n in ("30_30", "70_70", "30_70"))
                if a30 is None or a70 is None or asw is None:
                    sec.checks.append(
                        Check(
                            "Fig. 14",
                            f"{v.label}: peak {m}",
                            "peak missing",
                            "lower envelope",
                            "–",
                            "–",
                            judge(False),
                        )
                    )
                    continue
                low = min(a30, a70)
                dev = 100.0 * (asw / low - 1.0)
                spring_c, magnet_c = temps_at_peak.get(m, (math.nan, math.nan))
                sec.checks.append(
                    Check(
                        "Fig. 14",
                        f"{v.label}: peak {m}",
                        f"{asw:.3f}° (springs {spring_c:.0f} °C, magnets {magnet_c:.0f} °C)",
                        f"lower envelope {low:.3f}° (30 °C {a30:.3f}°, 70 °C {a70:.3f}°)",
                        fmt_pct(dev),
                        f"≤ +{100 * ENVELOPE_TOL:.0f} %" if v.judged else "info",
                        judge(dev <= 100 * ENVELOPE_TOL),
                    )
                )
            mx = {n: max_envelope_deg(r)[0] for n, r in res.items()}
            best = min(mx["30_30"], mx["70_70"])
            sec.checks.append(
                Check(
                    "Fig. 14",
                    f"{v.label}: largest envelope",
                    f"{mx['30_70']:.3f}° switched",
                    f"best constant {best:.3f}° "
                    f"(30 °C {mx['30_30']:.3f}°, 70 °C {mx['70_70']:.3f}°)",
                    fmt_pct(100 * (mx["30_70"] / best - 1)),
                    "below the better constant run" if v.judged else "info",
                    judge(mx["30_70"] < best),
                )
            )
            keyed = [
                ("sma30", "constant 30 °C", res["30_30"]),
                ("sma70", "constant 70 °C", res["70_70"]),
                ("switch", f"30 → 70 °C at {p.fig14_switch_s:g} s", res["30_70"]),
            ]
            sec.figures.append(plots.envelope_figure(keyed, ctx.out / f"fig14_{v.key}.png"))
            sec.data[v.key] = {
                "label": v.label,
                "judged": v.judged,
                "max_envelope_deg": mx,
                "spring_magnet_degc_at_peaks": temps_at_peak,
            }
        return sec
