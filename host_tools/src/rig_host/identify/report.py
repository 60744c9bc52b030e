"""`rig identify`'s report: the fit per target (measured vs twin vs the paper's model), the
parameters with uncertainty and sensitivity, the residuals, plots; one self-contained page."""

from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from rig_host.identify.targets import (
    LOWER_LIMITS,
    PeakTarget,
    ReleaseTarget,
    case_name,
    unit_of,
)

CSS = (
    "body{font-family:sans-serif;margin:2em;max-width:75em}table{border-collapse:collapse;"
    "margin:1em 0}td,th{border:1px solid #bbb;padding:3px 7px;text-align:right}"
    "td.l,th.l{text-align:left}.pass{background:#d8f5d0}.fail{background:#f8d0d0}"
    ".info{background:#eef}img{max-width:100%}"
)


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return f"<img src='data:image/png;base64,{base64.b64encode(buf.getvalue()).decode()}'>"


def _f(v: Any, fmt: str) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def _case_plot(case: tuple[str, float], res: Any, paper: Any) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for ax, key, modes in ((axes[0], "alpha_deg", (1, 4)), (axes[1], "beta_deg", (2, 3))):
        runs = ((res.predictions.get(case), "-", "twin"),
                (paper.get(case) if paper else None, ":", "paper model"))  # fmt: skip
        for pred, style, name in runs:
            if pred is None or not pred.branch:
                continue
            f = np.array(pred.branch["f_hz"])
            a = np.array(pred.branch[key])
            for d, lw in (("up", 1.4), ("down", 0.8)):
                idx = np.array(pred.branch[d], dtype=int)
                ax.plot(f[idx], a[idx], style, lw=lw, color="C0" if name == "twin" else "C7",
                        label=f"{name} ({d}-sweep, HB)")  # fmt: skip
        for t in res.targets:
            if isinstance(t, PeakTarget) and (t.config, t.temp_c) == case and t.mode in modes:
                ax.errorbar(t.f_hz, t.amp_deg, xerr=t.f_tol_hz, yerr=t.amp_deg * t.amp_tol_pct
                            / 100, fmt="o", color="C3", capsize=3)  # fmt: skip
                ax.annotate(f"m{t.mode}", (t.f_hz, t.amp_deg), textcoords="offset points",
                            xytext=(5, 5), fontsize=8)  # fmt: skip
        ax.set_xlabel("speed [Hz]")
        ax.set_ylabel(f"{key.split('_')[0]} amplitude [deg]")
        ax.set_xlim(5.5, 15.0)
        ax.grid(alpha=0.3)
    axes[0].plot([], [], "o", color="C3", label="measured (tolerance)")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{case_name(*case)}: steady imbalance response", fontsize=10)
    fig.tight_layout()
    return _png(fig)


def _release_plot(res: Any, paper: Any) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = [c for c, p in res.predictions.items() if p.release is not None]
    if not cases:
        return ""
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for k, case in enumerate(cases):
        col = f"C{k}"
        runs = ((res.predictions[case], "-", "twin"),
                (paper.get(case) if paper else None, ":", "paper model"))  # fmt: skip
        for pred, style, name in runs:
            tr = pred.release if pred is not None else None
            if tr is None or len(tr.amp_deg) == 0:
                continue
            o = np.argsort(tr.amp_deg)
            axes[0].plot(tr.amp_deg[o], 100 * tr.zeta[o], style, color=col,
                         label=f"{case_name(*case)} {name}")  # fmt: skip
            axes[1].plot(tr.amp_deg[o], tr.f_hz[o], style, color=col)
        for t in res.targets:
            if isinstance(t, ReleaseTarget) and (t.config, t.temp_c) == case:
                if t.quantity == "zeta_pct":
                    axes[0].errorbar(t.amp_deg, t.value, yerr=t.tolerance, fmt="o", color=col,
                                     mfc="none" if not t.fitted else col, capsize=3)  # fmt: skip
    axes[0].set_ylabel("damping ratio [%]")
    axes[1].set_ylabel("frequency [Hz]")
    for ax in axes:
        ax.set_xlabel("rotor amplitude [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("release tests (first mode, standstill): eq. 39 fits of the free decay; "
                 "circles: measured (open: predicted, not fitted)", fontsize=9)  # fmt: skip
    fig.tight_layout()
    return _png(fig)


def _residual_plot(doc: dict[str, Any]) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels, vals = [], []
    for row in doc["targets"]:
        if row["kind"] == "peak":
            for what, tw, me, tol in (
                ("amp", row["twin_amp_deg"], row["measured_amp_deg"], None),
                ("f", row["twin_f_hz"], row["measured_f_hz"], row["f_tol_hz"]),
            ):
                if tw is None:
                    continue
                r = (tw / me - 1) * 100 / row["amp_tol_pct"] if tol is None else (tw - me) / tol
                labels.append(f"{row['target']} {what}")
                vals.append(r)
        elif row["twin"] is not None:
            labels.append(row["target"])
            vals.append((row["twin"] - row["measured"]) / row["tolerance"])
    fig, ax = plt.subplots(figsize=(11, 0.22 * len(vals) + 1))
    y = np.arange(len(vals))
    ax.barh(y, vals, color=["C2" if abs(v) <= 1 else "C3" for v in vals])
    ax.axvline(-1, color="k", lw=0.6, ls="--")
    ax.axvline(1, color="k", lw=0.6, ls="--")
    ax.set_yticks(y, labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("(twin - measured) / tolerance")
    fig.tight_layout()
    return _png(fig)


def write_report(path: Path, res: Any, paper: Any, doc: dict[str, Any]) -> Path:
    s = doc["summary"]
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>rig identify</title>"
        f"<style>{CSS}</style></head><body><h1>rig identify: the twin against the "
        "measurements</h1>",
        f"<p>{s['within_goal']} of {s['targets']} targets within tolerance; cost "
        f"{s['cost_start']:.4g} &rarr; {s['cost']:.4g} in {s['evaluations']} evaluations "
        f"({s['tasks']} simulation tasks, {s['seconds']:.0f} s); {html.escape(s['message'])}."
        " Peaks by the harmonic balance (steady synchronous response), release trends by the "
        "time-domain plant and the paper's eq. 39 fits. The paper's model is the builtin "
        "parameter set (S. Enemark and I. F. Santos, J. Sound Vib. 369 (2016) 29-49).</p>",
        "<h2>Fit per target</h2><table><tr><th class='l'>target</th><th>measured</th>"
        "<th>twin</th><th>paper model</th><th>tolerance</th><th>twin within</th>"
        "<th class='l'>source</th></tr>",
    ]
    for row in doc["targets"]:
        cls = "pass" if row["within"] else ("fail" if row["fitted"] else "info")
        if row["kind"] == "peak":
            meas = f"{row['measured_amp_deg']:.3f}&deg; @ {row['measured_f_hz']:.2f} Hz"
            twin = f"{_f(row['twin_amp_deg'], '.3f')}&deg; @ {_f(row['twin_f_hz'], '.2f')} Hz"
            pap = f"{_f(row['paper_amp_deg'], '.3f')}&deg; @ {_f(row['paper_f_hz'], '.2f')} Hz"
            tol = f"&plusmn;{row['amp_tol_pct']:g} %, &plusmn;{row['f_tol_hz']:g} Hz"
        else:
            unit = unit_of(row["quantity"])
            limit = row["quantity"] in LOWER_LIMITS
            meas = f"{'&ge; ' if limit else ''}{row['measured']:.3g} {unit}"
            twin = f"{_f(row['twin'], '.3g')} {unit}"
            pap = f"{_f(row['paper'], '.3g')} {unit}"
            tol = f"residual per {row['tolerance']:g} {unit} below" if limit else (
                f"&plusmn;{row['tolerance']:g} {unit}")  # fmt: skip
        parts.append(
            f"<tr class='{cls}'><td class='l'>{html.escape(row['target'])}"
            f"{'' if row['fitted'] else ' (predicted, not fitted)'}</td><td>{meas}</td>"
            f"<td>{twin}</td><td>{pap}</td><td>{tol}</td><td>{'yes' if row['within'] else 'no'}"
            f"</td><td class='l'>{html.escape(row['source'])}</td></tr>"
        )
    parts.append("</table><h2>Parameters</h2><table><tr><th class='l'>parameter</th>"
                 "<th>fitted</th><th>1&sigma;</th><th>sensitivity |dr/du|</th><th>builtin "
                 "(paper)</th><th>bounds</th><th class='l'>unit</th><th class='l'>why these "
                 "bounds</th></tr>")  # fmt: skip
    for p in doc["parameters"]:
        parts.append(
            f"<tr><td class='l'>{p['name']}</td><td>{p['value']:.5g}</td>"
            f"<td>{_f(p['sigma'], '.2g')}</td><td>{p['sensitivity']:.3g}</td>"
            f"<td>{p['builtin']:.5g}</td><td>{p['lo']:g} .. {p['hi']:g}</td>"
            f"<td class='l'>{html.escape(p['unit'])}</td><td class='l'>{html.escape(p['why'])}"
            "</td></tr>"
        )
    parts.append("</table>")
    if doc["notes"]:
        parts.append("<p>Notes: " + html.escape("; ".join(doc["notes"])) + "</p>")
    parts.append("<h2>Steady response</h2>")
    for case in sorted(res.predictions):
        if res.predictions[case].branch:
            parts.append(_case_plot(case, res, paper))
    parts.append("<h2>Release tests</h2>" + _release_plot(res, paper))
    parts.append("<h2>Residuals</h2>" + _residual_plot(doc))
    cfgs = ", ".join(f"<code>{html.escape(c)}</code>" for c in doc.get("configs", []))
    parts.append(f"<p>Plant configurations written: {cfgs}</p></body></html>")
    path.write_text("\n".join(parts))
    return path
