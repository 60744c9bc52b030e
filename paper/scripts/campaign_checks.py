# ruff: noqa: RUF001, RUF002  (greek letters, degree signs and dashes in report text)
"""The campaign's figures: which runs each needs, how they are analysed, how they are judged.

Each figure of the paper (Enemark & Santos, J. Sound Vib. 369 (2016) 29-49) is a `Figure`
with `runs(profile)` (the simulations it needs, see campaign_runs.Run) and
`analyse(ctx) -> Section` (checks beside the paper's number or statement, figures, data).
The analysis itself is rig_host's (envelopes, resonance peaks, the eq. 39 release fit,
harmonic tables, chamber regulation, Table 3 rows and Fig. 7 claims); this module chooses
the runs, the windows and the criteria.

Criteria. Steady-state peaks: the plant issue's tolerances (±10 % steel, ±30 % SMA,
±0.3 Hz modes 1-2, ±0.5 Hz modes 3-4; rig_host.paper). Statements the paper makes in kind
(trends, orderings) are judged as stated; where the paper gives a number without a tolerance
the tolerance used is written in the check row.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from campaign_runs import CampaignError, Run, RunResult, load, window
from rig_host import analysis, demo, logio, paper, plots, report
from rig_host.rig_params import RigParams

DEG = 180.0 / math.pi
SMA_TEMPS = (30.0, 50.0, 70.0)
RUN_KEYS = {
    "steel": ("steel", 25.0),
    "sma30": ("sma", 30.0),
    "sma50": ("sma", 50.0),
    "sma70": ("sma", 70.0),
}


# ---------------------------------------------------------------- results -----


@dataclass
class Check:
    figure: str  # "Fig. 6", "Table 3", ...
    item: str  # what is checked
    measured: str
    reference: str  # the paper's number/statement or the criterion's reference
    deviation: str
    tolerance: str
    status: str  # pass | fail | info | pending
    detail: str = ""


@dataclass
class Section:
    key: str
    title: str
    paper: str  # what the paper shows
    method: str  # how it is reproduced here
    checks: list[Check] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    html: list[str] = field(default_factory=list)  # extra tables (already HTML)
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Profile:
    """Durations and grids: `full()` for make paper, `quick()` for the pipeline test."""

    quick: bool
    release_amp_deg: float  # initial alpha of the release tests [deg] (contact-free)
    release_s: float
    ramp_s: float  # Fig. 7/8 ramp 0 -> 20 Hz [s]
    fig12_switch_s: float  # set-point change [s]
    fig12_end_s: float
    fig14_ramp_s: float
    fig14_switch_s: float  # after the ramp start [s]
    sched_ramps_s: tuple[float, ...]
    sched_levels: tuple[float, ...]  # constant-temperature comparison runs [degC]
    const_dwell_s: float  # constant-speed runs: time at speed [s]
    const_measure_s: float
    sched_dwell_s: float  # constant speed with the firmware's schedule: time at speed [s]
    max_const_speeds: int
    sweep_spec: str  # own sweeps when no paper-hb sweeps are given
    sweep_dwell_s: float
    sweep_measure_s: float

    @classmethod
    def full(cls) -> Profile:
        return cls(
            quick=False,
            release_amp_deg=1.2,
            release_s=12.0,
            ramp_s=25.0,
            fig12_switch_s=40.0,
            fig12_end_s=170.0,
            fig14_ramp_s=50.0,
            fig14_switch_s=20.0,
            sched_ramps_s=(25.0, 50.0),
            sched_levels=(30.0, 40.0, 50.0, 60.0, 70.0),
            const_dwell_s=20.0,
            const_measure_s=5.0,
            sched_dwell_s=90.0,
            max_const_speeds=99,
            sweep_spec="5:15:0.1",
            sweep_dwell_s=6.0,
            sweep_measure_s=2.0,
        )

    @classmethod
    def quick_(cls) -> Profile:
        return cls(
            quick=True,
            release_amp_deg=1.2,
            release_s=3.0,
            ramp_s=6.0,
            fig12_switch_s=7.0,
            fig12_end_s=14.0,
            fig14_ramp_s=6.0,
            fig14_switch_s=3.0,
            sched_ramps_s=(6.0,),
            sched_levels=(30.0, 70.0),
            const_dwell_s=3.0,
            const_measure_s=1.5,
            sched_dwell_s=3.0,
            max_const_speeds=1,
            sweep_spec="6.0:6.3:0.3",
            sweep_dwell_s=1.0,
            sweep_measure_s=0.4,
        )


@dataclass
class Context:
    """What analyse() gets: the finished runs and where to write figures."""

    results: dict[str, RunResult]
    out: Path  # figure directory
    profile: Profile
    hb_dir: Path | None
    schedule_dir: Path | None
    sil_has_schedule: bool
    hil_requested: bool

    def csv(self, name: str) -> Path:
        if name not in self.results:
            raise CampaignError(f"run {name!r} did not run")
        return self.results[name].path


def fmt_pct(v: float | None, signed: bool = True) -> str:
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:+.1f} %" if signed else f"{v:.1f} %"


def status(ok: bool) -> str:
    return "pass" if ok else "fail"


def _rundata(d: dict[str, np.ndarray], source: Path, config: str, temp_c: float) -> Any:
    cols = dict(d)
    for src, dst in (
        ("air_a_degc", "chamber_a_degc"),
        ("air_b_degc", "chamber_b_degc"),
        ("tset_a_degc", "setpoint_a_degc"),
        ("tset_b_degc", "setpoint_b_degc"),
    ):
        if src in cols and dst not in cols:
            cols[dst] = cols[src]
    return logio.RunData(source, cols, meta={"config": config, "temp_c": f"{temp_c:g}"})


RAMP_COLS = ("t_s", "speed_hz", "alpha_rad", "beta_rad")


def analyse_ramp(path: Path, key: str, label: str) -> tuple[analysis.RunAnalysis, dict]:
    config, temp = RUN_KEYS.get(key, ("sma", 0.0))
    optional = ("air_a_degc", "tset_a_degc", "spring_neg_x_degc", "magnet_degc")
    d = load(path, RAMP_COLS, optional=optional)
    res = analysis.analyze(
        _rundata(d, path, config, temp), label=label, reference_hz=reference_hz(key)
    )
    return res, d


def reference_hz(key: str) -> dict[int, float]:
    ref = paper.TABLE3.get(key, {})
    out = dict(analysis.NOMINAL_MODES_HZ)
    for m, r in ref.items():
        if r is not None:
            out[m] = r.speed_hz
    return out


def max_envelope_deg(res: analysis.RunAnalysis, min_speed_hz: float = 1.0) -> tuple[float, str]:
    """Largest per-revolution half peak-to-peak of alpha or beta [deg] and where."""
    best, where = 0.0, ""
    for sig, e in res.envelopes.items():
        sel = e.speed_hz >= min_speed_hz
        if not np.any(sel):
            continue
        j = int(np.argmax(np.where(sel, e.amplitude, -1.0)))
        if e.amplitude[j] * DEG > best:
            best, where = float(e.amplitude[j] * DEG), f"{sig} at {e.speed_hz[j]:.2f} Hz"
    return best, where


def mode_amp_deg(res: analysis.RunAnalysis, mode: int) -> float | None:
    m = res.modes.get(mode)
    return m.amplitude_rad * DEG if m else None


# ---------------------------------------------------------------- Fig. 6 -----


def lowpass_zero_phase(t: np.ndarray, x: np.ndarray, f_pass: float, f_stop: float) -> np.ndarray:
    """Zero-phase low-pass by FFT with a raised-cosine edge between f_pass and f_stop,
    the record zero-padded to twice its length about its final value (no wrap-around
    into the decay); the first ~1/(f_stop - f_pass) s ring and must be discarded."""
    dt = float(np.median(np.diff(t)))
    n = len(x)
    off = float(np.median(x[int(0.8 * n) :]))
    y = np.concatenate((x - off, np.zeros(n)))
    f = np.fft.rfftfreq(2 * n, dt)
    w = np.clip((f_stop - f) / (f_stop - f_pass), 0.0, 1.0)
    w = 0.5 - 0.5 * np.cos(math.pi * w)
    return np.fft.irfft(np.fft.rfft(y) * w, 2 * n)[:n] + off


class Fig6Release:
    key = "fig6"
    cases = (
        ("steel", "steel", 25.0),
        ("sma30", "sma", 30.0),
        ("sma50", "sma", 50.0),
        ("sma70", "sma", 70.0),
    )
    F_PASS, F_STOP, SKIP_S = 9.0, 11.0, 0.6  # mode 1 (6-7 Hz) kept, mode 4 (13 Hz) removed
    A_LO, A_HI, A_REF = 0.02, 0.12, 0.05  # amplitudes [deg] at which trends are compared

    def runs(self, p: Profile) -> list[Run]:
        return [
            Run(
                f"release_{k}",
                "sim",
                [
                    "--config",
                    c,
                    "--temp-c",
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

    def analyse(self, ctx: Context) -> Section:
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


# ---------------------------------------------------------------- Figs. 7-8 -----


def kinetic_energy(d: dict[str, np.ndarray], p: RigParams) -> tuple[np.ndarray, np.ndarray]:
    """Vibration kinetic energy [J] of the rotor, ½ It (α̇² + β̇²), and of the housings,
    ½ (m1 + m2) ẋ² + ½ m2 ẏ² (the lower housing moves in x only). The spin energy ½ Ip ω²
    (the drive's, ~0.5 J at 20 Hz) is left out."""
    rotor = 0.5 * p.It_kg_m2 * (d["alpha_dot_rad_s"] ** 2 + d["beta_dot_rad_s"] ** 2)
    housing = 0.5 * (p.m1_kg + p.m2_kg) * d["x_dot_m_s"] ** 2 + 0.5 * p.m2_kg * d["y_dot_m_s"] ** 2
    return rotor, housing


class Fig7Ramps:
    key = "fig7"
    keys = ("steel", "sma30", "sma50", "sma70")

    def runs(self, p: Profile) -> list[Run]:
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
                        "--temp-c",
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

    def analyse(self, ctx: Context) -> tuple[Section, Section]:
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


# ---------------------------------------------------------------- Table 3, Figs. 9-10 -----

SWEEP_CASES = (
    ("sma30", "sma_30C"),
    ("sma50", "sma_50C"),
    ("sma70", "sma_70C"),
    ("steel", "steel_25C"),
    ("sma50_nocubic", "sma_50C_nocubic"),
)
JUMP_WITH, JUMP_WITHOUT = 0.08, 0.04  # of the peak: the plant's acceptance thresholds


class Table3Sweeps:
    key = "table3"

    def runs(self, p: Profile, hb_dir: Path | None) -> list[Run]:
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
                            "--temp-c",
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

    def analyse(self, ctx: Context) -> Section:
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


# ---------------------------------------------------------------- HB look-up -----


def hb_amplitude(hb_dir: Path | None, temp_c: float, f_hz: float, signal: str) -> float | None:
    """Up-sweep amplitude [deg] of the harmonic balance at (T, f) from make paper-hb."""
    if hb_dir is None:
        return None
    p = hb_dir / f"hb_sma_{temp_c:g}C.json"
    if not p.exists():
        return None
    doc = json.loads(p.read_text())
    b = doc["branch"]
    i = np.asarray(doc["sweep_up_index"], dtype=int)
    f = np.asarray(b["f_hz"])[i]
    a = np.asarray(b[f"{signal}_deg"])[i]
    o = np.argsort(f)
    return float(np.interp(f_hz, f[o], a[o]))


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


class Fig12Temperature:
    key = "fig12"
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

    def runs(self, p: Profile) -> list[Run]:
        out = []
        for c in FIG12_CASES:
            out.append(
                Run(
                    f"fig12_{c.name}",
                    "sil",
                    [
                        "--config",
                        "sma",
                        "--temp-c",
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

    def analyse(self, ctx: Context) -> Section:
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


class Fig14Switch:
    key = "fig14"

    def runs(self, p: Profile) -> list[Run]:
        out = []
        d, sw = p.fig14_ramp_s, p.fig14_switch_s
        for v in FIG14_VARIANTS:
            sets = [a for kv in v.plant_set for a in ("--set", kv)]
            for t0, t1 in ((30.0, 30.0), (70.0, 70.0), (30.0, 70.0)):
                name = f"fig14_{v.key}_{t0:g}_{t1:g}"
                start = ["--config", "sma", "--temp-c", f"{t0:g}", "--rate-hz", "500", *sets]
                if v.tool == "sim":  # air stepped at the switch, speed prescribed
                    timing = ["--temp-switch-c", f"{t1:g}:{sw:g}", "--ramp-hz", f"0:20:{d:g}"]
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

    def analyse(self, ctx: Context) -> Section:
        p = ctx.profile
        sec = Section(
            self.key,
            f"Fig. 14 — {p.fig14_ramp_s:g} s ramp-up, temperature reference switched 30 → 70 °C "
            f"at {p.fig14_switch_s:g} s",
            "Switching the reference from 30 °C to 70 °C at t ≈ 20 s of a 50 s ramp (after "
            "peaks 1–2, before 3–4) gives the lower envelope of the two constant-temperature "
            "runs.",
            "Three ways. (1) As the paper's simulation: offline plant (hil_plant_sim "
            "--temp-switch-c), the chamber air stepped at the switch, the springs lagging "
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


class Schedule:
    key = "schedule"
    T_RAMP = 1.0
    SCHED_COLS = (
        "sched_on",
        "sched_table",
        "sched_setpoint_degc",
        "sched_reject_count",
        "speed_est_hz",
        "speed_ref_hz",
    )

    def __init__(self, sched_dir: Path | None, sil_has_schedule: bool) -> None:
        self.dir = sched_dir
        self.native = sil_has_schedule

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

    def runs(self, p: Profile) -> list[Run]:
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
                        ["--temp-c", f"{T:g}", "--at", f"0.5:chambers:{T:g}:{T:g}", *base],
                        d + 2,
                    )
                )
            t = self.tables(d)
            if t is None:
                continue
            t0 = float(t[0].setpoint_degc[0])  # the plan assumes the chambers start there
            events = self.table_args(d) if self.native else schedule_events(t[0], self.T_RAMP, rate)
            out.append(
                Run(f"sched{d:g}_planned", "sil", ["--temp-c", f"{t0:g}", *events, *base], d + 2)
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
                "--temp-c",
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

    def analyse(self, ctx: Context) -> Section:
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
                    "issue 7",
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
                        "issue 7: validated on receipt",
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


# ---------------------------------------------------------------- HIL -----


class HilRamp:
    """One ramp-up over the HIL rig (scripts/hil/run --rig: plant node, controller on
    SocketCAN, bridge, loggers), against the same scenario in rig_sil."""

    key = "hil"
    SCENARIO = "scenarios/demo_ramp_sma30.toml"

    def runs(self, p: Profile, root: Path, requested: bool, run_dir: str) -> list[Run]:
        # the scenario: clear faults, set-point 30 degC, dwell 2 s, ramp 0->20 Hz in 25 s
        out = [
            Run(
                "hil_sil_twin",
                "sil",
                [
                    "--config",
                    "sma",
                    "--temp-c",
                    "30",
                    "--at",
                    "0:chambers:30:30",
                    "--at",
                    "2:run:20:0.8",
                    "--duration-s",
                    "28",
                    "--rate-hz",
                    "1000",
                ],
                28,
            )
        ]
        if p.quick and not requested:
            return []
        if requested:
            out.append(
                Run(
                    "hil_sma30",
                    "cmd",
                    [
                        str(root / "scripts/hil/run"),
                        "--rig",
                        "--quiet",
                        "--run",
                        run_dir,
                        "--config",
                        "sma",
                        "--temp-degc",
                        "30",
                        "--mode",
                        "lockstep",
                        "--scenario",
                        self.SCENARIO,
                        "--bridge-max-rate-hz",  # as the demo: the ramp's figures come
                        f"{demo.DEMO_BRIDGE_MAX_RATE_HZ:g}",  # from PLANT_TRUTH
                    ],
                    28,
                )
            )
        return out

    def analyse(self, ctx: Context, root: Path, run_dir: str) -> Section:
        sec = Section(
            self.key,
            "Over HIL — ramp-up 0→20 Hz in 25 s, SMA 30 °C, on SocketCAN",
            "(A representative subset of the campaign over the real bus.)",
            f"scripts/hil/run --rig with {self.SCENARIO} (plant node, controller firmware "
            "rig_ctrl, bridge and loggers on vcan, lockstep), analysed from its LCM log, "
            "against the same scenario in rig_sil; tolerance 5 % per peak.",
        )
        if not ctx.hil_requested:
            sec.checks.append(
                Check(
                    "HIL",
                    "ramp-up over HIL",
                    "not run (make paper runs it unless PAPER_HIL=0; campaign.py --hil)",
                    "SIL twin",
                    "–",
                    "± 5 %",
                    "pending",
                    "about 3 min in the TCG VM at 0.16× real time",
                )
            )
            return sec
        log = root / "out" / run_dir / "run.lcmlog"
        if not log.exists():
            sec.checks.append(
                Check("HIL", "ramp-up over HIL", f"{log} missing", "–", "–", "–", "fail")
            )
            return sec
        twin, _ = analyse_ramp(ctx.csv("hil_sil_twin"), "sma30", "SIL")
        data = logio.load_run(log)
        data.meta.setdefault("config", "sma")
        data.meta.setdefault("temp_c", "30")
        hil = analysis.analyze(data, label="HIL", reference_hz=reference_hz("sma30"))
        for m in (1, 2, 3, 4):
            a, b = mode_amp_deg(hil, m), mode_amp_deg(twin, m)
            if a is None or b is None:
                sec.checks.append(
                    Check("HIL", f"peak {m}", "missing", "SIL twin", "–", "–", "fail")
                )
                continue
            dev = 100 * (a / b - 1)
            sec.checks.append(
                Check(
                    "HIL",
                    f"peak {m} over CAN vs SIL",
                    f"{a:.3f}°",
                    f"{b:.3f}° (SIL)",
                    fmt_pct(dev),
                    "± 5 %",
                    status(abs(dev) <= 5.0),
                )
            )
        sec.figures.append(
            plots.envelope_figure(
                [("sma30", "HIL", hil), ("sil", "SIL", twin)], ctx.out / "hil_ramp.png"
            )
        )
        if data.issues:
            sec.html.append("<p class='issues'>" + "; ".join(data.issues[:10]) + "</p>")
        return sec


FigureFn = Callable[[Context], Section]


def all_statuses(sections: Sequence[Section]) -> dict[str, int]:
    out: dict[str, int] = {}
    for s in sections:
        for c in s.checks:
            out[c.status] = out.get(c.status, 0) + 1
    return out
