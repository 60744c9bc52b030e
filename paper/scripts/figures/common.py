# ruff: noqa: RUF001  (greek letters, degree signs and dashes in report text)
"""The campaign's shared pieces: results (Check, Section), durations (Profile), what a
figure is given (Setup before the runs, Context after), the Figure interface, helpers."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from campaign_runs import CampaignError, Run, RunResult, load
from rig_host import analysis, logio, paper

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


@dataclass(frozen=True)
class Setup:
    """What a figure is given before its runs: durations and the inputs of make paper."""

    profile: Profile
    root: Path  # the project folder
    hb_dir: Path | None = None  # make paper-hb output (its sweeps)
    schedule_dir: Path | None = None  # make paper-schedule output
    sil_has_schedule: bool = True  # rig_sil understands --schedule
    hil_requested: bool = False  # also the ramp over the HIL rig
    hil_run_dir: str = "paper_hil_sma30"
    twin_dir: Path | None = None  # the twin's plant configs (<config>_rig.cfg)


class Figure:
    """One figure of the paper: `runs()` (the simulations it needs) before the campaign runs
    them, `analyse(ctx)` (its sections: checks beside the paper, figures, data) after."""

    key = ""

    def __init__(self, setup: Setup) -> None:
        self.setup = setup

    def runs(self) -> list[Run]:
        raise NotImplementedError

    def analyse(self, ctx: Context) -> list[Section]:
        raise NotImplementedError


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


def rundata(d: dict[str, np.ndarray], source: Path, config: str, temp_c: float) -> Any:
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
        rundata(d, path, config, temp), label=label, reference_hz=reference_hz(key)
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


def all_statuses(sections: Sequence[Section]) -> dict[str, int]:
    out: dict[str, int] = {}
    for s in sections:
        for c in s.checks:
            out[c.status] = out.get(c.status, 0) + 1
    return out
