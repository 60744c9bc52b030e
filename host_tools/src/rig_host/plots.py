# ruff: noqa: RUF001  (deliberate typography in figure labels and HTML: greek letters, dashes)
"""Figures (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from rig_host.analysis import RunAnalysis

DEG = 180.0 / math.pi
COLOURS = {"steel": "#444444", "sma30": "#1f77b4", "sma50": "#2ca02c", "sma70": "#d62728"}


def _colour(key: str, i: int) -> str:
    return COLOURS.get(key, f"C{i % 10}")


def envelope_figure(
    runs: list[tuple[str, str, RunAnalysis]], path: Path, x_axis: str = "speed"
) -> Path:
    """Paper Fig. 7 style: upper and lower per-revolution envelopes of alpha (top) and beta
    (bottom) in degrees, one colour per run, against shaft speed (or time)."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True, constrained_layout=True)
    for i, (key, title, res) in enumerate(runs):
        for ax, sig in zip(axes, ("alpha", "beta"), strict=True):
            e = res.envelopes.get(sig)
            if e is None or len(e.t_s) == 0:
                continue
            x = e.speed_hz if x_axis == "speed" else e.t_s
            c = _colour(key, i)
            ax.plot(x, e.upper * DEG, color=c, lw=1.0, label=title)
            ax.plot(x, e.lower * DEG, color=c, lw=1.0)
            ax.fill_between(x, e.lower * DEG, e.upper * DEG, color=c, alpha=0.12, lw=0)
        for mode, m in res.modes.items():
            if m is None:
                continue
            ax = axes[0] if m.signal == "alpha" else axes[1]
            xv = m.speed_hz if x_axis == "speed" else m.t_s
            ax.annotate(
                f"{mode}",
                (xv, m.amplitude_rad * DEG),
                textcoords="offset points",
                xytext=(0, 4),
                ha="center",
                fontsize=8,
                color=_colour(key, i),
            )
    axes[0].set_ylabel("α envelope [deg]")
    axes[1].set_ylabel("β envelope [deg]")
    axes[1].set_xlabel("shaft speed [Hz]" if x_axis == "speed" else "time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=9)
    axes[0].set_title("Rotor tilt, per-revolution envelopes (cf. the paper's Fig. 7)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def peak_bar_figure(rows: list[dict[str, object]], path: Path) -> Path:
    """Measured vs paper peak amplitude per mode and config (grouped bars)."""
    keys = sorted(
        {str(r["config"]) for r in rows},
        key=lambda k: list(COLOURS).index(k) if k in COLOURS else 99,
    )
    fig, ax = plt.subplots(figsize=(9, 3.8), constrained_layout=True)
    width = 0.8 / max(1, len(keys))
    for i, k in enumerate(keys):
        xs, meas, ref = [], [], []
        for r in rows:
            if r["config"] != k:
                continue
            xs.append(int(r["mode"]) - 0.4 + width * (i + 0.5))  # type: ignore[call-overload]
            meas.append(r["measured_deg"] if r["measured_deg"] is not None else np.nan)
            ref.append(r["paper_deg"] if r["paper_deg"] is not None else np.nan)
        ax.bar(xs, meas, width * 0.9, color=_colour(k, i), label=f"{k} measured")
        ax.scatter(xs, ref, marker="_", s=300, color="black", zorder=3)
    ax.scatter([], [], marker="_", s=300, color="black", label="paper, Table 3 (steady state)")
    ax.set_xticks([1, 2, 3, 4], ["mode 1 (α)", "mode 2 (β)", "mode 3 (β)", "mode 4 (α)"])
    ax.set_ylabel("peak amplitude [deg]")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def release_figure(res: RunAnalysis, path: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    for sig, pts in res.release.items():
        if not pts:
            continue
        a = np.array([p.amplitude for p in pts]) * DEG
        axes[0].plot(a, [p.freq_hz for p in pts], "o-", ms=3, label=sig)
        axes[1].plot(a, [100 * p.zeta for p in pts], "o-", ms=3, label=sig)
    axes[0].set_xlabel("amplitude [deg]")
    axes[0].set_ylabel("damped frequency [Hz]")
    axes[1].set_xlabel("amplitude [deg]")
    axes[1].set_ylabel("damping ratio ζ [%]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Release test: frequency and damping vs amplitude (paper eq. 39 fits)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def harmonic_figure(res: RunAnalysis, path: Path) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True, constrained_layout=True)
    for sig, pts in res.harmonics.items():
        for direction, style in (("up", "-"), ("down", "--"), ("", ":")):
            sel = [p for p in pts if p.direction == direction]
            if not sel:
                continue
            f = [p.speed_hz for p in sel]
            lab = f"{sig} {direction or 'first'}"
            axes[0].plot(f, [p.amplitude * DEG for p in sel], style, marker=".", ms=3, label=lab)
            axes[1].plot(
                f, [math.degrees(p.phase_rad) for p in sel], style, marker=".", ms=3, label=lab
            )
    axes[0].set_ylabel("1× amplitude [deg]")
    axes[1].set_ylabel("1× phase [deg]")
    axes[1].set_xlabel("shaft speed [Hz]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, ncol=2)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def chamber_figure(
    t: np.ndarray,
    temps: dict[str, tuple[np.ndarray, np.ndarray]],
    path: Path,
    band_degc: float = 0.3,
) -> Path:
    """Chamber air temperatures with their set-points (top), and the regulation error on an
    axis around zero with the ±band drawn (bottom), so ±0.3 °C regulation can be seen."""
    fig, (ax, ax_err) = plt.subplots(
        2, 1, figsize=(10, 5.6), sharex=True, constrained_layout=True, height_ratios=(1, 1)
    )
    worst = band_degc
    for i, (name, (temp, sp)) in enumerate(temps.items()):
        c = f"C{i}"
        active = sp > 0  # 0: no set-point yet
        ax.plot(t, temp, color=c, lw=1, label=f"chamber {name.upper()} air")
        ax.plot(
            t,
            np.where(active, sp, np.nan),
            color=c,
            lw=0.8,
            ls="--",
            label=f"set-point {name.upper()} (reference)",
        )
        err = np.where(active, temp - sp, np.nan)
        ax_err.plot(t, err, color=c, lw=1, label=f"chamber {name.upper()} − set-point")
        settled = np.abs(err[np.isfinite(err)])
        if len(settled):
            worst = max(worst, float(np.percentile(settled, 90)))
    ax_err.axhspan(
        -band_degc, band_degc, color="#2ca02c", alpha=0.15, lw=0, label=f"±{band_degc:g} °C band"
    )
    ax_err.axhline(0.0, color="k", lw=0.6)
    lim = min(max(3 * band_degc, 1.3 * worst), 10 * band_degc)
    ax_err.set_ylim(-lim, lim)
    ax.set_ylabel("air temperature [°C]")
    ax_err.set_ylabel("error [°C]")
    ax_err.set_xlabel("time [s]")
    for a in (ax, ax_err):
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, loc="best")
    ax.set_title("Chamber regulation")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def speed_figure(
    t: np.ndarray,
    speed: np.ndarray,
    ref: np.ndarray | None,
    path: Path,
    prescribed: bool = False,
) -> Path:
    """Shaft speed; with the controller's reference and the tracking error when there is
    one. An open-loop run's speed is the prescribed input, and is labelled so."""
    fig, axes = plt.subplots(
        2 if ref is not None else 1,
        1,
        figsize=(10, 4.5),
        sharex=True,
        constrained_layout=True,
        squeeze=False,
    )
    label = "prescribed speed (open loop: an input, not measured)" if prescribed else "measured"
    axes[0][0].plot(t, speed, lw=1, label=label)
    if ref is not None:
        axes[0][0].plot(t, ref, lw=0.8, ls="--", label="reference")
        axes[1][0].plot(t, speed - ref, lw=0.8, color="C3")
        axes[1][0].set_ylabel("error [Hz]")
        axes[1][0].grid(True, alpha=0.3)
    axes[0][0].set_ylabel("speed [Hz]")
    axes[0][0].grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=8)
    axes[0][0].set_title("Shaft speed (prescribed)" if prescribed else "Shaft speed")
    axes[-1][0].set_xlabel("time [s]")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
