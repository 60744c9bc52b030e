# ruff: noqa: RUF001  (greek letters, degree signs and dashes in report text)
"""Fig. 6: release tests, first mode (eq. 39 local fits)."""

from __future__ import annotations

import itertools
from dataclasses import asdict
from pathlib import Path

import numpy as np
from campaign_runs import Run, load
from rig_host import analysis, plots

from figures.common import (
    DEG,
    Check,
    Context,
    Figure,
    Profile,
    Section,
    fmt_pct,
    lowpass_zero_phase,
    status,
)


class Fig6Release(Figure):
    key = "fig6"

    def runs(self) -> list[Run]:
        return self._runs(self.setup.profile)

    def analyse(self, ctx: Context) -> list[Section]:
        return [self._analyse(ctx)]

    cases = (
        ("steel", "steel", 25.0),
        ("sma30", "sma", 30.0),
        ("sma50", "sma", 50.0),
        ("sma70", "sma", 70.0),
    )
    F_PASS, F_STOP, SKIP_S = 9.0, 11.0, 0.6  # mode 1 (6-7 Hz) kept, mode 4 (13 Hz) removed
    A_LO, A_HI, A_REF = 0.02, 0.12, 0.05  # amplitudes [deg] at which trends are compared

    def _runs(self, p: Profile) -> list[Run]:
        return [
            Run(
                f"release_{k}",
                "sim",
                [
                    "--config",
                    c,
                    "--temp-degc",
                    f"{t:g}",
                    "--release-alpha-deg",
                    f"{p.release_amp_deg:g}",
                    "--duration-s",
                    f"{p.release_s:g}",
                    "--rate-hz",
                    "1000",
                ],
                p.release_s,
                {"config": c},
            )
            for k, c, t in self.cases
        ]

    def fits(self, path: Path) -> tuple[list[analysis.ReleasePoint], int]:
        d = load(path, ("t_s", "alpha_rad", "contact_flag"))
        a = lowpass_zero_phase(d["t_s"], d["alpha_rad"], self.F_PASS, self.F_STOP)
        t = d["t_s"]
        sel = (t >= self.SKIP_S) & (t <= t[-1] - self.SKIP_S)  # both filter edges ring
        pts = analysis.release_fit(d["t_s"][sel], a[sel])
        return pts, int(np.sum(d["contact_flag"] > 0))

    @staticmethod
    def at(pts: list[analysis.ReleasePoint], amp_deg: float, attr: str) -> float | None:
        if len(pts) < 2:
            return None
        a = np.array([p.amplitude * DEG for p in pts])
        v = np.array([getattr(p, attr) for p in pts])
        o = np.argsort(a)
        a, v = a[o], v[o]
        if not a[0] <= amp_deg <= a[-1]:
            return None
        return float(np.interp(amp_deg, a, v))

    def _analyse(self, ctx: Context) -> Section:
        sec = Section(
            self.key,
            "Fig. 6 — release tests of the first mode: frequency and damping vs amplitude",
            "Steel springs: ζ ≈ 1 %, independent of amplitude. SMA springs: ζ grows with "
            "amplitude and falls with temperature (model: up to ~3.5 % at 30 °C); the "
            "frequency falls slightly with amplitude and rises with temperature.",
            f"Offline plant (hil_plant_sim), no rotation, released from α = "
            f"{ctx.profile.release_amp_deg:g}° at rest (contact-free). A release in α excites "
            f"modes 1 and 4, so α is low-passed at {self.F_PASS:g}–{self.F_STOP:g} Hz (zero "
            f"phase, first {self.SKIP_S:g} s dropped) before the paper's eq. 39 local fits "
            "(rig_host.analysis.release_fit) through each three successive extrema.",
        )
        fits: dict[str, list[analysis.ReleasePoint]] = {}
        for k, _, _ in self.cases:
            pts, contact = self.fits(ctx.csv(f"release_{k}"))
            fits[k] = pts
            if contact:
                sec.checks.append(
                    Check(
                        "Fig. 6",
                        f"{k}: release free of contact",
                        f"{contact} contact samples",
                        "none",
                        "–",
                        "–",
                        "fail",
                    )
                )
        sec.data["fits"] = {k: [asdict(p) for p in v] for k, v in fits.items()}
        # steel: 1 % and amplitude-independent (issue 3: ring-down zeta 1.0 % +- 0.15 %)
        st = fits["steel"]
        if st:
            z = np.array([p.zeta for p in st]) * 100
            f = np.array([p.freq_hz for p in st])
            ok = bool(np.all(np.abs(z - 1.0) <= 0.15))
            sec.checks.append(
                Check(
                    "Fig. 6",
                    "steel: ζ ≈ 1 %, amplitude-independent",
                    f"ζ {z.min():.2f}–{z.max():.2f} % over {st[-1].amplitude * DEG:.3f}–"
                    f"{st[0].amplitude * DEG:.3f}°",
                    "≈ 1 %",
                    fmt_pct(100 * (np.mean(z) - 1.0)),
                    "every fit 1.0 ± 0.15 % (issue 3)",
                    status(ok),
                )
            )
            fm = float(np.median(f))
            sec.checks.append(
                Check(
                    "Fig. 6",
                    "steel: first-mode frequency",
                    f"{fm:.3f} Hz (median)",
                    "6.79 Hz",
                    f"{fm - 6.79:+.3f} Hz",
                    "± 0.05 Hz (issue 3)",
                    status(abs(fm - 6.79) <= 0.05),
                )
            )
        else:
            sec.checks.append(
                Check("Fig. 6", "steel release fits", "no fits", "≈ 1 %", "–", "–", "fail")
            )
        # SMA: zeta grows with amplitude
        for k in ("sma30", "sma50"):
            lo, hi = self.at(fits[k], self.A_LO, "zeta"), self.at(fits[k], self.A_HI, "zeta")
            ok = lo is not None and hi is not None and hi - lo >= 0.002
            meas = (
                f"ζ {100 * lo:.2f} % at {self.A_LO:g}° → {100 * hi:.2f} % at {self.A_HI:g}°"
                if lo is not None and hi is not None
                else "amplitude range not covered"
            )
            sec.checks.append(
                Check(
                    "Fig. 6",
                    f"{k}: ζ grows with amplitude",
                    meas,
                    "grows with amplitude",
                    "–",
                    "by ≥ 0.2 %-points",
                    status(ok),
                )
            )
        # SMA 30 degC: the largest damping, model ~3.5 %
        if fits["sma30"]:
            zmax = max(p.zeta for p in fits["sma30"]) * 100
            dev = 100 * (zmax / 3.5 - 1)
            sec.checks.append(
                Check(
                    "Fig. 6",
                    "sma30: largest ζ",
                    f"{zmax:.2f} %",
                    "up to ~3.5 % (paper model)",
                    fmt_pct(dev),
                    "± 30 % (issue 3, SMA)",
                    status(abs(dev) <= 30),
                )
            )
        # falls with temperature, frequency rises with temperature
        z_t = [self.at(fits[k], self.A_REF, "zeta") for k in ("sma30", "sma50", "sma70")]
        f_t = [self.at(fits[k], self.A_REF, "freq_hz") for k in ("sma30", "sma50", "sma70")]
        for name, vals, scale, unit, order in (
            ("ζ falls with temperature", z_t, 100.0, "%", -1),
            ("frequency rises with temperature", f_t, 1.0, "Hz", 1),
        ):
            ok = all(v is not None for v in vals) and all(
                order * (b - a) > 0  # type: ignore[operator]
                for a, b in itertools.pairwise(vals)
            )
            meas = " / ".join("–" if v is None else f"{scale * v:.3f}" for v in vals)
            sec.checks.append(
                Check(
                    "Fig. 6",
                    f"SMA: {name}",
                    f"{meas} {unit} at 30/50/70 °C, A = {self.A_REF:g}°",
                    name,
                    "–",
                    "strictly monotonic",
                    status(ok),
                )
            )
        for k in ("sma30", "sma50", "sma70"):
            lo, hi = self.at(fits[k], self.A_LO, "freq_hz"), self.at(fits[k], self.A_HI, "freq_hz")
            ok = lo is not None and hi is not None and hi < lo
            meas = (
                f"{lo:.3f} Hz at {self.A_LO:g}° → {hi:.3f} Hz at {self.A_HI:g}°"
                if lo is not None and hi is not None
                else "amplitude range not covered"
            )
            sec.checks.append(
                Check(
                    "Fig. 6",
                    f"{k}: frequency falls with amplitude",
                    meas,
                    "falls slightly with amplitude",
                    "–",
                    "f(A_hi) < f(A_lo)",
                    status(ok),
                )
            )
        sec.figures.append(self.plot(fits, ctx.out / "fig6_release.png"))
        return sec

    @staticmethod
    def plot(fits: dict[str, list[analysis.ReleasePoint]], path: Path) -> Path:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
        for i, (k, pts) in enumerate(fits.items()):
            if not pts:
                continue
            a = np.array([p.amplitude for p in pts]) * DEG
            c = plots.COLOURS.get(k, f"C{i}")
            axes[0].plot(a, [p.freq_hz for p in pts], ".-", ms=3, color=c, label=k)
            axes[1].plot(a, [100 * p.zeta for p in pts], ".-", ms=3, color=c, label=k)
        for ax, lab in zip(axes, ("damped frequency [Hz]", "damping ratio ζ [%]"), strict=True):
            ax.set_xscale("log")
            ax.set_xlabel("α amplitude of mode 1 [deg]")
            ax.set_ylabel(lab)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        fig.suptitle("Release tests, first mode (cf. the paper's Fig. 6): eq. 39 local fits")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path
