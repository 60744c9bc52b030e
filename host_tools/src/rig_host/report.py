# ruff: noqa: RUF001  (deliberate typography in figure labels and HTML: greek letters, dashes)
"""JSON and HTML reports: one run (`rig analyze`) or runs beside the paper (`rig report`,
`rig demo`). The HTML is one self-contained file (figures embedded) that opens anywhere."""

from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rig_host import paper, plots
from rig_host.analysis import RunAnalysis, json_safe
from rig_host.logio import RunData

DEG = 180.0 / math.pi


@dataclass
class Check:
    claim: str
    status: str  # "pass", "fail", "n/a"
    detail: str
    tolerance: str = ""  # what the claim is judged with, shown beside it


def table3_tolerance(key: str, mode: int) -> str:
    """The tolerance a steady-state peak is judged with against Table 3."""
    return (
        f"±{100 * paper.amplitude_tolerance(key):.0f} % amplitude, "
        f"±{paper.speed_tolerance_hz(mode):g} Hz"
    )


def run_key(res: RunAnalysis) -> str:
    """The paper configuration a run belongs to: from its metadata, else its label."""
    cfg = res.meta.get("config", "")
    temp = res.meta.get("temp_c")
    if cfg:
        try:
            return paper.config_key(cfg, float(temp) if temp else None)
        except ValueError:
            return paper.config_key(cfg, None)
    return res.label


def peak_rows(runs: list[tuple[str, RunAnalysis]]) -> list[dict[str, Any]]:
    """One row per (run, mode): measured peak vs Table 3. Ramp-ups are compared for
    information only (Table 3 is steady state; a 0.8 Hz/s ramp lowers and delays peaks);
    steady-state sweeps get pass/fail with the plant's tolerances."""
    rows: list[dict[str, Any]] = []
    for key, res in runs:
        ref = paper.TABLE3.get(key, {})
        for mode in (1, 2, 3, 4):
            m = res.modes.get(mode)
            r = ref.get(mode) if ref else None
            row: dict[str, Any] = {
                "config": key,
                "run": res.label,
                "kind": res.kind,
                "mode": mode,
                "signal": "alpha" if mode in (1, 4) else "beta",
                "measured_deg": round(m.amplitude_rad * DEG, 3) if m else None,
                "measured_hz": round(m.speed_hz, 2) if m else None,
                "paper_deg": r.amplitude_deg if r else None,
                "paper_hz": r.speed_hz if r else None,
                "deviation_pct": None,
                "delta_hz": None,
                "status": "n/a",
                "tolerance": "",
            }
            if m and r:
                row["deviation_pct"] = round(100 * (m.amplitude_rad * DEG / r.amplitude_deg - 1), 1)
                row["delta_hz"] = round(m.speed_hz - r.speed_hz, 2)
                if res.kind == "sweep":
                    ok = abs(row["deviation_pct"]) <= 100 * paper.amplitude_tolerance(key) and abs(
                        row["delta_hz"]
                    ) <= paper.speed_tolerance_hz(mode)
                    row["status"] = "pass" if ok else "fail"
                    row["tolerance"] = table3_tolerance(key, mode)
                else:
                    row["status"] = "info"
                    row["tolerance"] = "not judged: Table 3 is steady state"
            elif r and not m:
                row["status"] = "fail" if res.kind == "sweep" else "n/a"
                if res.kind == "sweep":
                    row["tolerance"] = "peak expected"
            elif m and not r:
                row["status"] = "info"
            rows.append(row)
    return rows


def ramp_checks(runs: list[tuple[str, RunAnalysis]]) -> list[Check]:
    """The paper's Fig. 7 statements, checked on whichever ramp-up runs are present."""
    ramps = {k: r for k, r in runs if r.kind == "ramp"}

    def amp(key: str, mode: int) -> float | None:
        m = ramps[key].modes.get(mode) if key in ramps else None
        return m.amplitude_rad * DEG if m else None

    checks: list[Check] = []
    smas = [k for k in ramps if k.startswith("sma")]
    for claim, best, modes in (
        (paper.RAMP_CLAIMS[0], "sma30", (1, 2)),
        (paper.RAMP_CLAIMS[1], "sma70", (3, 4)),
    ):
        others = [k for k in ramps if (k != best and k != "steel") or (k == "steel" and best)]
        if best not in ramps or len(others) < 1:
            checks.append(Check(claim, "n/a", f"needs ramp-ups of {best} and another config"))
            continue
        bad, parts = [], []
        for mode in modes:
            b = amp(best, mode)
            for o in others:
                if o == best or (o == "steel" and mode >= 3):  # steel: impacts at 3-4
                    continue
                a = amp(o, mode)
                if b is None or a is None:
                    bad.append(f"mode {mode}: peak missing")
                    continue
                parts.append(f"mode {mode}: {best} {b:.2f}° vs {o} {a:.2f}°")
                if b >= a:
                    bad.append(f"mode {mode}: {best} {b:.2f}° ≥ {o} {a:.2f}°")
        checks.append(
            Check(
                claim,
                "fail" if bad else "pass",
                "; ".join(bad or parts),
                f"{best} strictly lower than each other ramp-up, modes "
                + "–".join(map(str, modes)),
            )
        )
    if "steel" in ramps and smas:
        # The claim is about the adaptive springs at their best temperature for each peak:
        # at a single temperature it cannot hold even in the paper's own steady state
        # (Table 3: SMA 70 degC mode 2 is 0.54 deg against steel's 0.75 deg, 72 %).
        lo, hi = paper.RAMP_BELOW_STEEL_BAND
        bad, parts = [], []
        for mode in (1, 2):
            s = amp("steel", mode)
            amps = {k: amp(k, mode) for k in smas}
            found = {k: a for k, a in amps.items() if a is not None}
            if s is None or not found:
                bad.append(f"mode {mode}: peak missing")
                continue
            best = min(found, key=lambda k: found[k])
            below = 1.0 - found[best] / s
            others = ", ".join(f"{k} {100 * a / s:.0f} %" for k, a in found.items() if k != best)
            parts.append(
                f"mode {mode}: {best} {100 * below:.0f} % below steel"
                + (f" (of steel: {others})" if others else "")
            )
            if not lo <= below <= hi:
                bad.append(
                    f"mode {mode}: {best} {100 * below:.0f} % below steel "
                    f"(outside {100 * lo:.0f}–{100 * hi:.0f} %)"
                )
        checks.append(
            Check(
                paper.RAMP_CLAIMS[2],
                "fail" if bad else "pass",
                "; ".join(bad or parts),
                f"{100 * lo:.0f}–{100 * hi:.0f} % below steel (the paper's “~50 %”)",
            )
        )
    else:
        checks.append(Check(paper.RAMP_CLAIMS[2], "n/a", "needs steel and SMA ramp-ups"))
    if smas:
        missing = [
            f"{k}: mode {m}" for k in smas for m in (1, 2, 3, 4) if ramps[k].modes.get(m) is None
        ]
        checks.append(
            Check(
                paper.RAMP_CLAIMS[3],
                "fail" if missing else "pass",
                ("missing " + ", ".join(missing))
                if missing
                else ", ".join(f"{k}: 4 peaks" for k in smas),
                "each of modes 1–4 found (α 1, 4; β 2, 3; within 1.5 Hz of its reference)",
            )
        )
    else:
        checks.append(Check(paper.RAMP_CLAIMS[3], "n/a", "no SMA ramp-up"))
    return checks


# ---------------------------------------------------------------- HTML -----

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2rem auto;
max-width:1100px;color:#222;padding:0 1rem}
h1{font-size:1.6rem;margin-bottom:.2rem} h2{font-size:1.2rem;margin-top:2rem;
border-bottom:1px solid #ddd;padding-bottom:.2rem}
.sub{color:#666;margin-top:0} img{max-width:100%;border:1px solid #eee;border-radius:4px}
table{border-collapse:collapse;margin:.6rem 0;font-size:.92rem}
th,td{padding:.25rem .6rem;border-bottom:1px solid #eee;text-align:right}
th{background:#f6f6f6} td.l,th.l{text-align:left}
.pass{background:#dff5e1;color:#14622a;font-weight:600}
.fail{background:#fde2e1;color:#9b1c1c;font-weight:600}
.info{color:#555} .na{color:#aaa}
.cards{display:flex;gap:1rem;flex-wrap:wrap;margin:1rem 0}
.card{border:1px solid #e4e4e4;border-radius:8px;padding:.6rem 1rem;min-width:10rem}
.card b{display:block;font-size:1.4rem}
.issues{color:#9b1c1c;font-size:.9rem} code{background:#f3f3f3;padding:0 .2rem}
"""


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}">'


def _cls(status: str) -> str:
    return {"pass": "pass", "fail": "fail", "info": "info"}.get(status, "na")


def _fmt(v: Any, unit: str = "") -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.3g}{unit}" if abs(v) < 1000 else f"{v:.0f}{unit}"
    return f"{v}{unit}"


def peak_table_html(rows: list[dict[str, Any]]) -> str:
    out = [
        '<table><tr><th class="l">config</th><th class="l">run</th><th>mode</th>'
        '<th class="l">signal</th><th>measured</th><th>at</th><th>paper (Table 3)</th>'
        '<th>at</th><th>deviation</th><th>Δf</th><th class="l">judged with</th>'
        '<th class="l">status</th></tr>'
    ]
    for r in rows:
        dev = "–" if r["deviation_pct"] is None else f"{r['deviation_pct']:+.0f} %"
        dhz = "–" if r["delta_hz"] is None else f"{r['delta_hz']:+.2f} Hz"
        paper_cell = (
            "impacts"
            if r["paper_deg"] is None and r["config"] == "steel" and r["mode"] >= 3
            else _fmt(r["paper_deg"], "°")
        )
        out.append(
            f'<tr><td class="l">{html.escape(str(r["config"]))}</td>'
            f'<td class="l">{html.escape(str(r["run"]))}</td><td>{r["mode"]}</td>'
            f'<td class="l">{r["signal"]}</td><td>{_fmt(r["measured_deg"], "°")}</td>'
            f"<td>{_fmt(r['measured_hz'], ' Hz')}</td><td>{paper_cell}</td>"
            f"<td>{_fmt(r['paper_hz'], ' Hz')}</td><td>{dev}</td><td>{dhz}</td>"
            f'<td class="l">{html.escape(r.get("tolerance", ""))}</td>'
            f'<td class="l {_cls(r["status"])}">{r["status"]}</td></tr>'
        )
    out.append("</table>")
    return "\n".join(out)


def peak_table_text(rows: list[dict[str, Any]]) -> str:
    """The peak table as plain text for the terminal."""
    head = (
        f"{'config':7s} {'mode':>4s} {'sig':5s} {'measured':>9s} {'at Hz':>6s} "
        f"{'paper':>7s} {'at Hz':>6s} {'dev':>6s} {'status':6s} judged with"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        meas = "-" if r["measured_deg"] is None else f"{r['measured_deg']:.3f}°"
        at = "-" if r["measured_hz"] is None else f"{r['measured_hz']:.2f}"
        pp = "-" if r["paper_deg"] is None else f"{r['paper_deg']:.2f}°"
        ph = "-" if r["paper_hz"] is None else f"{r['paper_hz']:.1f}"
        dev = "-" if r["deviation_pct"] is None else f"{r['deviation_pct']:+.0f}%"
        lines.append(
            f"{r['config']:7s} {r['mode']:4d} {r['signal']:5s} {meas:>9s} {at:>6s} "
            f"{pp:>7s} {ph:>6s} {dev:>6s} {r['status']:6s} {r.get('tolerance', '')}"
        )
    return "\n".join(lines)


def _run_section(res: RunAnalysis, figs: list[Path]) -> str:
    parts = [
        f"<h2>{html.escape(res.label)} <small class='sub'>({res.kind}, "
        f"<code>{html.escape(res.source)}</code>)</small></h2>"
    ]
    cfg = res.meta.get("config")
    temp = res.meta.get("temp_c")
    cards = [
        ("configuration", f"{cfg} {temp} °C" if cfg and temp else (cfg or "unknown")),
        ("kind", res.kind),
        ("duration", f"{res.summary.get('duration_s', 0):.1f} s"),
        ("max speed", f"{res.summary.get('max_speed_hz', 0):.2f} Hz"),
    ]
    for sig in ("alpha", "beta"):
        v = res.summary.get(f"{sig}_max_amplitude_rad")
        if v is not None:
            cards.append((f"max {sig}", f"{v * DEG:.3f}°"))
    if res.tracking:
        cards.append(("speed error RMS", f"{res.tracking.rms_err_hz:.3f} Hz"))
    parts.append(
        '<div class="cards">'
        + "".join(
            f'<div class="card">{html.escape(k)}<b>{html.escape(v)}</b></div>' for k, v in cards
        )
        + "</div>"
    )
    for f in figs:
        parts.append(_img(f))
    for sig, pts in res.release.items():
        if pts:
            z = np.array([p.zeta for p in pts])
            fr = np.array([p.freq_hz for p in pts])
            parts.append(
                f"<p>Release fit ({sig}): {len(pts)} local fits, ζ {100 * z.min():.2f}–"
                f"{100 * z.max():.2f} %, f<sub>d</sub> {fr.min():.3f}–{fr.max():.3f} Hz."
                "</p>"
            )
    for ch, steps in res.chambers.items():
        parts.append(
            f"<p><b>Chamber {ch.upper()}</b></p><table><tr><th>from</th><th>to</th>"
            "<th>at</th><th>overshoot</th><th>settling (±0.3 °C)</th>"
            "<th>max |err| after</th><th>RMS after</th><th>stays in band</th></tr>"
        )
        for s in steps:
            parts.append(
                f"<tr><td>{s.setpoint_from_degc:.2f} °C</td><td>{s.setpoint_degc:.2f} °C</td>"
                f"<td>{s.t_start_s:.1f} s</td><td>{s.overshoot_degc:.2f} °C</td>"
                f"<td>{_fmt(s.settling_time_s, ' s')}</td>"
                f"<td>{_fmt(s.max_abs_err_after_settling_degc, ' °C')}</td>"
                f"<td>{_fmt(s.rms_err_after_settling_degc, ' °C')}</td>"
                f"<td class='{'pass' if s.stays_in_band else 'fail'}'>"
                f"{'yes' if s.stays_in_band else 'no'}</td></tr>"
            )
        parts.append("</table>")
    if res.faults:
        parts.append(
            "<p><b>Controller faults</b> (CTRL_STATUS, sticky until cleared)</p>"
            "<table><tr><th>at</th><th>new</th><th>fault word</th></tr>"
            + "".join(
                f"<tr><td>{e.t_s:.3f} s</td><td class='{'fail' if e.new else ''}'>"
                f"{html.escape(', '.join(e.new) or '(cleared)')}</td>"
                f"<td>0x{e.bits:08x} {html.escape(' '.join(e.names))}</td></tr>"
                for e in res.faults[:50]
            )
            + "</table>"
        )
    if res.tracking:
        tr = res.tracking
        parts.append(
            f"<p>Speed tracking (after the first second): RMS {tr.rms_err_hz:.4f} Hz, "
            f"max {tr.max_abs_err_hz:.4f} Hz, mean {tr.mean_err_hz:+.4f} Hz.</p>"
        )
    if res.issues:
        parts.append(
            '<p class="issues">Input problems (counted, readable data kept):</p><ul '
            'class="issues">'
            + "".join(f"<li>{html.escape(i)}</li>" for i in res.issues[:50])
            + "</ul>"
        )
    return "\n".join(parts)


def run_figures(res: RunAnalysis, run: RunData | None, out: Path, stem: str) -> list[Path]:
    figs: list[Path] = []
    if res.envelopes and res.kind != "release":
        figs.append(
            plots.envelope_figure([(run_key(res), res.label, res)], out / f"{stem}_envelope.png")
        )
    if res.release and any(res.release.values()):
        figs.append(plots.release_figure(res, out / f"{stem}_release.png"))
    if res.kind == "sweep" and any(res.harmonics.values()):
        figs.append(plots.harmonic_figure(res, out / f"{stem}_harmonic.png"))
    if run is not None:
        temps = {
            ch: (run.columns[f"chamber_{ch}_degc"], run.columns[f"setpoint_{ch}_degc"])
            for ch in ("a", "b")
            if f"chamber_{ch}_degc" in run.columns and f"setpoint_{ch}_degc" in run.columns
        }
        if temps:
            figs.append(plots.chamber_figure(run.t, temps, out / f"{stem}_chambers.png"))
        if "speed_hz" in run.columns and res.kind != "release":
            figs.append(
                plots.speed_figure(
                    run.t,
                    run.columns["speed_hz"],
                    run.columns.get("speed_ref_hz"),
                    out / f"{stem}_speed.png",
                    prescribed=res.meta.get("speed") == "prescribed",
                )
            )
    return figs


def write_html(path: Path, title: str, subtitle: str, body: list[str]) -> Path:
    doc = (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
        f"</title><style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>"
        f"<p class='sub'>{subtitle}</p>{''.join(body)}</body></html>"
    )
    path.write_text(doc, encoding="utf-8")
    return path


PAPER_CITE = (
    "Reference: S. Enemark, I. F. Santos, <i>Rotor-bearing system integrated with "
    "shape memory alloy springs …</i>, J. Sound Vib. 369 (2016) 29–49, "
    "doi:10.1016/j.jsv.2016.01.023."
)


def write_run_report(res: RunAnalysis, run: RunData | None, out: Path) -> dict[str, Path]:
    """`rig analyze`: analysis.json, figures and report.html for one run in `out`."""
    out.mkdir(parents=True, exist_ok=True)
    stem = "run"
    js = out / "analysis.json"
    js.write_text(json.dumps(res.to_json(), indent=1, allow_nan=False))
    figs = run_figures(res, run, out, stem)
    body = [_run_section(res, figs)]
    if res.modes:
        body.append("<h2>Resonance peaks</h2>" + peak_table_html(peak_rows([(run_key(res), res)])))
    rep = write_html(out / "report.html", f"Run {res.label}", PAPER_CITE, body)
    return {"json": js, "html": rep, **{f.stem: f for f in figs}}


def write_comparison_report(
    runs: list[tuple[RunAnalysis, RunData | None]],
    out: Path,
    title: str = "Rig runs beside the paper",
) -> dict[str, Any]:
    """`rig report` / `rig demo`: the Fig. 7 envelopes of all runs, the peak table against
    Table 3, the Fig. 7 claims, then one section per run. Writes report.json + report.html."""
    out.mkdir(parents=True, exist_ok=True)
    keyed = [(run_key(r), r) for r, _ in runs]
    rows = peak_rows(keyed)
    checks = ramp_checks(keyed)
    body: list[str] = []
    ramps = [
        (k, paper.CONFIG_TITLES.get(k, r.label), r)
        for k, r in keyed
        if r.kind in ("ramp", "sweep") and r.envelopes
    ]
    n_pass = sum(1 for r in rows if r["status"] == "pass") + sum(
        1 for c in checks if c.status == "pass"
    )
    n_fail = sum(1 for r in rows if r["status"] == "fail") + sum(
        1 for c in checks if c.status == "fail"
    )
    body.append(
        '<div class="cards">'
        f'<div class="card">runs<b>{len(runs)}</b></div>'
        f'<div class="card">checks passed<b>{n_pass}</b></div>'
        f'<div class="card">checks failed<b>{n_fail}</b></div></div>'
    )
    if n_pass + n_fail == 0:
        body.append(
            "<p class='issues'>Nothing was judged: no steady-state sweep with a Table 3 "
            "configuration and no ramp-ups of the configurations the claims compare "
            "(see each run's configuration and kind below).</p>"
        )
    if ramps:
        fig = plots.envelope_figure(ramps, out / "envelopes.png")
        body.append("<h2>Envelopes (as the paper's Fig. 7)</h2>" + _img(fig))
    body.append(
        "<h2>Resonance peaks against Table 3</h2>"
        "<p class='sub'>Table 3 is the paper's steady-state simulation; a ramp-up "
        "(0→20 Hz in 25 s) passes the resonances before they build up fully and "
        "later, so ramp rows are shown for information and judged by the claims "
        "below; steady-state sweeps are judged against Table 3 (±10 % steel, ±30 % "
        "SMA, ±0.3 Hz modes 1–2, ±0.5 Hz modes 3–4).</p>"
    )
    body.append(peak_table_html(rows))
    if any(r["measured_deg"] is not None for r in rows):
        body.append(_img(plots.peak_bar_figure(rows, out / "peaks.png")))
    body.append(
        "<h2>The paper's ramp-up findings</h2><table><tr><th class='l'>claim</th>"
        "<th class='l'>judged with</th><th class='l'>status</th><th class='l'>detail</th></tr>"
        + "".join(
            f"<tr><td class='l'>{html.escape(c.claim)}</td>"
            f"<td class='l'>{html.escape(c.tolerance)}</td><td class='l "
            f"{_cls(c.status)}'>{c.status}</td><td class='l'>{html.escape(c.detail)}"
            "</td></tr>"
            for c in checks
        )
        + "</table>"
    )
    for i, (res, run) in enumerate(runs):
        figs = [
            f for f in run_figures(res, run, out, f"run{i}") if not f.name.endswith("_envelope.png")
        ]
        body.append(_run_section(res, figs))
    rep = write_html(out / "report.html", title, PAPER_CITE, body)
    summary = {
        "rows": rows,
        "checks": [c.__dict__ for c in checks],
        "runs": [r.to_json() for r, _ in runs],
        "passed": n_pass,
        "failed": n_fail,
    }
    (out / "report.json").write_text(json.dumps(json_safe(summary), indent=1, allow_nan=False))
    return {"html": rep, "rows": rows, "checks": checks, "passed": n_pass, "failed": n_fail}
