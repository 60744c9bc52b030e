# ruff: noqa: RUF001  (greek letters and dashes in report text)
"""out/paper/report.html (one self-contained file: figures embedded) and the summary table
as plain text for the terminal. The page layout and style are rig_host.report's."""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from figures import Check, Section, all_statuses
from rig_host import report

STATUS_ORDER = ("fail", "pending", "pass", "info")
EXTRA_CSS = (
    ".pending{background:#fff4d6;color:#7a5a00;font-weight:600} td.d{color:#555;"
    "font-size:.85rem;text-align:left} pre{background:#f6f6f6;padding:.6rem;overflow-x:auto;"
    "font-size:.8rem}"
)


def _cls(st: str) -> str:
    return {"pass": "pass", "fail": "fail", "info": "info", "pending": "pending"}.get(st, "na")


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<p><img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}"></p>'


def check_table_html(checks: Sequence[Check], with_figure: bool = True) -> str:
    head = ("<th class='l'>figure</th>" if with_figure else "") + (
        "<th class='l'>check</th><th class='l'>measured</th><th class='l'>paper / reference</th>"
        "<th>deviation</th><th class='l'>tolerance</th><th class='l'>status</th>"
    )
    rows = [f"<table><tr>{head}</tr>"]
    for c in checks:
        fig = f"<td class='l'>{html.escape(c.figure)}</td>" if with_figure else ""
        title = f" title='{html.escape(c.detail, quote=True)}'" if c.detail else ""
        rows.append(
            f"<tr{title}>{fig}<td class='l'>{html.escape(c.item)}</td>"
            f"<td class='l'>{html.escape(c.measured)}</td>"
            f"<td class='l'>{html.escape(c.reference)}</td><td>{html.escape(c.deviation)}</td>"
            f"<td class='l'>{html.escape(c.tolerance)}</td>"
            f"<td class='l {_cls(c.status)}'>{c.status}</td></tr>"
        )
        if c.detail and not with_figure:
            rows.append(f"<tr><td></td><td class='d' colspan='5'>{html.escape(c.detail)}</td></tr>")
    rows.append("</table>")
    return "\n".join(rows)


def overview(sections: Sequence[Section]) -> list[tuple[str, dict[str, int], list[str]]]:
    """Per section: title, counts by status, the items that failed or are pending."""
    out = []
    for s in sections:
        counts: dict[str, int] = {}
        for c in s.checks:
            counts[c.status] = counts.get(c.status, 0) + 1
        open_items = [f"{c.item} ({c.status})" for c in s.checks if c.status in ("fail", "pending")]
        out.append((s.title.split(" — ")[0], counts, open_items))
    return out


def overview_html(sections: Sequence[Section]) -> str:
    rows = [
        "<table><tr><th class='l'>figure</th><th>pass</th><th>fail</th><th>pending</th>"
        "<th>info</th><th class='l'>failed / pending</th></tr>"
    ]
    for (title, counts, items), s in zip(overview(sections), sections, strict=True):
        cls = "fail" if counts.get("fail") else ("pending" if counts.get("pending") else "pass")
        rows.append(
            f"<tr><td class='l {cls}'><a href='#{s.key}'>{html.escape(title)}</a></td>"
            + "".join(f"<td>{counts.get(k, 0)}</td>" for k in ("pass", "fail", "pending", "info"))
            + f"<td class='l'>{html.escape('; '.join(items)) or '–'}</td></tr>"
        )
    rows.append("</table>")
    return "".join(rows)


def summary_checks(sections: Sequence[Section]) -> list[Check]:
    """The top table: every judged check (pass/fail/pending); info rows stay in sections."""
    return [c for s in sections for c in s.checks if c.status != "info"]


def write(path: Path, sections: Sequence[Section], runs_html: str, meta: dict[str, Any]) -> Path:
    counts = all_statuses(sections)
    cards = "".join(f'<div class="card">{k}<b>{counts.get(k, 0)}</b></div>' for k in STATUS_ORDER)
    body = [
        f"<style>{EXTRA_CSS}</style>",
        "<p>Every result of the campaign beside the paper's figure or number, with the "
        "deviation and pass/fail. Steady-state peaks are judged with the plant issue's "
        "tolerances (±10 % steel, ±30 % SMA, ±0.3 Hz modes 1–2, ±0.5 Hz modes 3–4); "
        "statements the paper makes in kind are judged as stated; each row names its "
        "tolerance. <i>info</i> rows are shown for comparison only; <i>pending</i> rows wait "
        "for a part another engineer is building.</p>",
        (
            "<p class='fail'>Quick profile: durations and grids are far too short for the "
            "verdicts; this page checks the pipeline only (make paper runs the real one).</p>"
            if meta.get("profile") == "quick"
            else ""
        ),
        f'<div class="cards">{cards}<div class="card">campaign time<b>'
        f"{meta.get('wall_s', 0):.0f} s</b></div></div>",
        "<h2>Summary</h2>",
        overview_html(sections),
        "<p>Every judged check (hover a row for its detail; the sections below give the "
        "method, the information rows and the figures):</p>",
        check_table_html(summary_checks(sections)),
        "<p class='sub'>Contents: "
        + " · ".join(
            f"<a href='#{s.key}'>{html.escape(s.title.split(' — ')[0])}</a>" for s in sections
        )
        + "</p>",
    ]
    for s in sections:
        body.append(f"<h2 id='{s.key}'>{html.escape(s.title)}</h2>")
        body.append(f"<p><b>Paper.</b> {html.escape(s.paper)}</p>")
        body.append(f"<p><b>Here.</b> {html.escape(s.method)}</p>")
        body.append(check_table_html(s.checks, with_figure=False))
        body.extend(s.html)
        for f in s.figures:
            if f.exists():
                body.append(_img(f))
        md = s.data.get("hb_summary_md")
        if md:
            body.append("<p><b>make paper-hb summary</b> (harmonic balance vs these sweeps):</p>")
            body.append(f"<pre>{html.escape(md)}</pre>")
    body.append("<h2 id='runs'>Runs</h2>" + runs_html)
    body.append(
        "<p class='sub'>"
        + html.escape(
            f"make paper: {meta.get('command', '')}; profile {meta.get('profile', '')}; "
            f"host {meta.get('host', '')}; git {meta.get('git', '')}"
        )
        + "</p>"
    )
    return report.write_html(
        path,
        "The paper on the rig: reproduction campaign",
        report.PAPER_CITE,
        body,
    )


def summary_text(sections: Sequence[Section]) -> str:
    """The summary table for the terminal (judged rows, then the counts)."""
    checks = summary_checks(sections)
    w_fig = max([len(c.figure) for c in checks] + [6])
    w_item = min(60, max([len(c.item) for c in checks] + [5]))
    w_meas = min(58, max([len(c.measured) for c in checks] + [8]))
    w_dev = max([len(c.deviation) for c in checks] + [9])
    head = (
        f"{'figure':{w_fig}s}  {'check':{w_item}s}  {'measured':{w_meas}s}  "
        f"{'deviation':>{w_dev}s}  status"
    )
    lines = [head, "-" * len(head)]
    for c in checks:
        item = c.item if len(c.item) <= w_item else c.item[: w_item - 1] + "…"
        meas = c.measured if len(c.measured) <= w_meas else c.measured[: w_meas - 1] + "…"
        lines.append(
            f"{c.figure:{w_fig}s}  {item:{w_item}s}  {meas:{w_meas}s}  "
            f"{c.deviation:>{w_dev}s}  {c.status}"
        )
    lines.append("-" * len(head))
    for title, counts, items in overview(sections):
        c = ", ".join(f"{counts[k]} {k}" for k in STATUS_ORDER if counts.get(k))
        lines.append(f"{title}: {c}" + (f" — open: {'; '.join(items)}" if items else ""))
    counts = all_statuses(sections)
    lines.append("-" * len(head))
    lines.append(", ".join(f"{counts.get(k, 0)} {k}" for k in STATUS_ORDER))
    return "\n".join(lines)
