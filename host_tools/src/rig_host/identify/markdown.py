"""The fit's target table as Markdown, written into a document between two markers
(`rig identify --markdown FILE`): the table docs/TWIN.md shows is the one the fit measured."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from rig_host.identify.model import IdentifyError
from rig_host.identify.targets import LOWER_LIMITS, unit_of

BEGIN = "<!-- rig identify --markdown: begin -->"
END = "<!-- rig identify --markdown: end -->"
MINUS = "\u2212"


def _num(v: float | None, fmt: str) -> str:
    if v is None or not math.isfinite(v):
        return "no value"
    s = format(v, fmt)
    return MINUS + s[1:] if s.startswith("-") else s


def _signed(v: float, fmt: str) -> str:
    s = format(v, "+" + fmt)
    return MINUS + s[1:] if s.startswith("-") else s


def _peak(amp: float | None, f: float | None, amp_fmt: str = ".3f", f_fmt: str = ".2f") -> str:
    if amp is None or f is None or not (math.isfinite(amp) and math.isfinite(f)):
        return "no peak"
    return f"{_num(amp, amp_fmt)}° @ {_num(f, f_fmt)} Hz"


def _value(v: float | None, fmt: str, unit: str) -> str:
    return "no value" if v is None or not math.isfinite(v) else f"{_num(v, fmt)} {unit}"


def _verdict(row: dict[str, Any]) -> str:
    if row["within"]:
        return "yes"
    if row["kind"] != "peak":
        return "no"
    twin_amp, twin_f = row["twin_amp_deg"], row["twin_f_hz"]
    if twin_amp is None or twin_f is None:
        return "no (no peak)"
    parts = []
    da = (twin_amp / row["measured_amp_deg"] - 1.0) * 100.0
    if abs(da) > row["amp_tol_pct"]:
        parts.append(f"{_signed(da, '.1f')} %")
    df = twin_f - row["measured_f_hz"]
    if abs(df) > row["f_tol_hz"]:
        parts.append(f"{_signed(df, '.2f')} Hz")
    return f"no ({', '.join(parts)})"


def table(doc: dict[str, Any]) -> str:
    """fit.json's targets as a Markdown table, and a line on how many are within the goal."""
    lines = [
        "| target | experiment | twin | paper model | twin within goal |",
        "|---|---|---|---|---|",
    ]
    for row in doc["targets"]:
        label = row["target"] + ("" if row["fitted"] else " (predicted)")
        if row["kind"] == "peak":
            cells = [
                _peak(row["measured_amp_deg"], row["measured_f_hz"], "g", "g"),
                _peak(row["twin_amp_deg"], row["twin_f_hz"]),
                _peak(row["paper_amp_deg"], row["paper_f_hz"]),
            ]
        else:
            u = unit_of(row["quantity"])
            limit = "≥ " if row["quantity"] in LOWER_LIMITS else ""
            cells = [limit + _value(row["measured"], "g", u), _value(row["twin"], ".2f", u)]
            cells.append(_value(row["paper"], ".2f", u))
        lines.append(f"| {label} | {' | '.join(cells)} | {_verdict(row)} |")
    s = doc["summary"]
    fitted = [r for r in doc["targets"] if r["fitted"]]
    twin_in = sum(r["within"] for r in fitted)
    line = f"\n\nWithin the goal: the twin at {twin_in} of the {len(fitted)} fitted targets"
    if "paper_within_goal" in s:
        line += f" (the paper's model at {s['paper_within_goal']})"
    line += f"; cost ½ Σ r² {s['cost']:.3g}"
    if "paper_cost" in s:
        line += f" (the paper's model {s['paper_cost']:.3g})"
    return "\n".join(lines) + line + ".\n"


def check(path: Path) -> tuple[str, int, int]:
    """path's text and where the table goes (before a fit: its minutes must not end in a
    document that cannot take the table)."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        why = e.strerror if isinstance(e, OSError) else "not UTF-8 text"
        raise IdentifyError(f"--markdown {path}: cannot read: {why}") from None
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        raise IdentifyError(f"--markdown {path}: no '{BEGIN}' ... '{END}' pair to write between")
    return text, i, j


def write_into(path: Path, doc: dict[str, Any]) -> None:
    """Replace what stands between BEGIN and END in path with table(doc)."""
    text, i, j = check(path)
    new = text[: i + len(BEGIN)] + "\n" + table(doc) + text[j:]
    try:
        path.write_text(new)
    except OSError as e:
        raise IdentifyError(f"--markdown {path}: cannot write: {e.strerror}") from None
