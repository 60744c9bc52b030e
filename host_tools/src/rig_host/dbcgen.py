"""Names and bounds generated from the DBC (firmware/rig.dbc), the one source of every
enumeration of the protocol.

The DBC's named value tables (``VAL_TABLE_ <NAME> <value> "<LABEL>" ...``) are the
enumerations. Every table becomes, with its name as the prefix:

- C (``rig_enums.h``): ``enum { <NAME>_<LABEL> = <value>, ... }`` and ``RIG_N_<NAME>``
  (highest value + 1). A table whose name ends in ``_BIT`` lists bit numbers: besides the
  ``<NAME>_<LABEL>`` bit numbers it gives the masks ``<PREFIX>_<LABEL> (1u << n)`` and
  ``<PREFIX>_ALL`` (``<PREFIX>`` is the name without ``_BIT``), e.g. ``CTRL_F_BIT`` ->
  ``CTRL_F_BIT_ESTOP`` = 0 and ``CTRL_F_ESTOP`` = ``(1u << 0)``;
- Python (``rig_dbc_enums.py``): one ``IntEnum`` per table (an ``IntFlag`` of masks for a
  ``_BIT`` table) named in CamelCase (``CTRL_STATE`` -> ``CtrlState``), plus ``TABLES``.

Signal bounds: every signal except the E2E fields (Crc, AliveCounter) gives, with
``<MSG>_<SIG>`` the cantools snake-case names upper-cased (``HOST_CMD.TargetSpeed`` ->
``HOST_CMD_TARGET_SPEED``):

- C (``rig_bounds.h``): ``RIG_<MSG>_<SIG>_MIN``/``_MAX`` (an integer signal: integer
  literals; a scaled one: float literals and ``_RES``, its resolution). A scaled signal also
  gets ``rig_<msg>_<sig>_clamp(v)`` (non-finite -> 0, then into [MIN, MAX]: what a sender
  puts on the wire) and ``rig_<msg>_<sig>_decode(raw)``, which divides by the integer
  1/scale instead of multiplying by the float scale, so a raw value decodes to the float
  nearest its decimal value: full scale (raw 24000 at 0.001 V) decodes to exactly 24.0f,
  never above ``_MAX`` (the cantools decoder gives 24.0000019);
- Python: ``BOUNDS[(message, signal)]`` = the fields of `Bound` after the two names.
A scaled signal must have 1/scale and offset/scale integer and its range on the raw grid.

Checks that fail the build (exit 1, one line per problem on stderr):

- every signal with value names (``VAL_``) carries exactly the entries of one value table;
- every LCM constant that mirrors a table (``STATE_<LABEL>`` -> CTRL_STATE, ``CMD_<LABEL>``
  -> CTRL_REQ, see ``LCM_MIRRORS``) has the table's value.

Usage: ``python -m rig_host.dbcgen DBC [--c OUT.h] [--bounds-c OUT.h] [--py OUT.py]
[--lcm FILE.lcm ...]``.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cantools
from cantools.database.can import Database
from cantools.database.can.c_source import camel_to_snake_case

from rig_host.errors import RigError

#: LCM constant prefix -> the value table the constants mirror.
LCM_MIRRORS = {"STATE": "CTRL_STATE", "CMD": "CTRL_REQ"}

_NAME = re.compile(r"^[A-Z][A-Z0-9_]*$")


@dataclass(frozen=True)
class Table:
    name: str
    entries: tuple[tuple[int, str], ...]  # (value, label), ascending value

    @property
    def is_bits(self) -> bool:
        return self.name.endswith("_BIT")

    @property
    def mask_prefix(self) -> str:
        return self.name[: -len("_BIT")]

    @property
    def camel(self) -> str:
        return "".join(p.capitalize() for p in self.name.split("_"))


class GenError(RigError):
    """A DBC or LCM file that breaks the single-source rules."""


def load(dbc: Path) -> Database:
    try:
        db = cantools.database.load_file(str(dbc))
    except Exception as exc:  # cantools raises several parser error types
        raise GenError(f"{dbc}: cannot parse DBC: {exc}") from None
    if not isinstance(db, Database):
        raise GenError(f"{dbc}: not a CAN database")
    return db


def tables(db: Database) -> list[Table]:
    """The DBC's value tables, checked: upper-case names, unique values and labels; a bit
    table's values are 0..31."""
    spec = db.dbc
    raw = spec.value_tables if spec is not None else {}
    out: list[Table] = []
    problems: list[str] = []
    for name, choices in raw.items():
        entries = tuple(sorted((int(v), str(k)) for v, k in choices.items()))
        if not _NAME.match(name):
            problems.append(f"value table {name}: name must be upper case (C prefix)")
        labels = [lab for _, lab in entries]
        if len(set(labels)) != len(labels):
            problems.append(f"value table {name}: duplicate label")
        for v, lab in entries:
            if not _NAME.match(lab):
                problems.append(f"value table {name}: label {lab!r} is not an upper-case name")
            if v < 0 or (name.endswith("_BIT") and v > 31):
                problems.append(f"value table {name}: value {v} of {lab} out of range")
        out.append(Table(name, entries))
    if problems:
        raise GenError("; ".join(problems))
    return out


def check_signals(db: Database, tabs: list[Table]) -> list[str]:
    """Signals whose value names are not exactly one value table."""
    known = {t.entries: t.name for t in tabs}
    problems = []
    for msg in db.messages:
        for sig in msg.signals:
            if not sig.choices:
                continue
            entries = tuple(sorted((int(v), str(k)) for v, k in sig.choices.items()))
            if entries not in known:
                problems.append(
                    f"{msg.name}.{sig.name}: value names match no VAL_TABLE_ of the DBC"
                )
    return problems


_LCM_CONST = re.compile(r"const\s+\w+\s+([A-Z][A-Z0-9_]*)\s*=\s*(-?\d+)\s*;")


def check_lcm(path: Path, tabs: list[Table]) -> list[str]:
    """LCM constants that mirror a value table with another value."""
    by_name = {t.name: dict((lab, v) for v, lab in t.entries) for t in tabs}
    problems = []
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        return [f"{path}: {exc.strerror}"]
    for const, value in _LCM_CONST.findall(text):
        prefix, _, label = const.partition("_")
        table = LCM_MIRRORS.get(prefix)
        if table is None or table not in by_name or label not in by_name[table]:
            continue
        want = by_name[table][label]
        if int(value) != want:
            problems.append(f"{path}: {const} = {value}, but DBC {table} {label} = {want}")
    return problems


E2E_SIGNALS = ("Crc", "AliveCounter")


@dataclass(frozen=True)
class Bound:
    """A signal's physical range [minimum, maximum], its codec and unit, from the DBC."""

    message: str
    signal: str
    minimum: float
    maximum: float
    scale: float  # the resolution
    offset: float
    unit: str
    signed: bool
    raw_type: str  # C type of the raw value in the cantools struct

    def contains(self, value: float) -> bool:
        """`value` lies in the range (NaN never does). Exactly the range: a sender checks
        what it will put on the wire before the codec rounds it."""
        return self.minimum <= value <= self.maximum

    def text(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.minimum:g}..{self.maximum:g}{unit}"

    @property
    def scaled(self) -> bool:
        return self.scale != 1 or self.offset != 0

    @property
    def c_name(self) -> str:
        return f"{camel_to_snake_case(self.message)}_{camel_to_snake_case(self.signal)}"

    @property
    def inv_scale(self) -> int:
        return round(1 / self.scale)

    @property
    def raw_offset(self) -> int:
        return round(self.offset / self.scale)


def _raw_type(length: int, signed: bool) -> str:
    bits = next(b for b in (8, 16, 32, 64) if length <= b)
    return f"{'' if signed else 'u'}int{bits}_t"


def bounds(db: Database) -> list[Bound]:
    """Every non-E2E signal's range, checked against its codec (see the module text)."""
    out: list[Bound] = []
    problems: list[str] = []
    for msg in db.messages:
        for sig in msg.signals:
            if sig.name in E2E_SIGNALS:
                continue
            where = f"{msg.name}.{sig.name}"
            if sig.minimum is None or sig.maximum is None:
                problems.append(f"{where}: no [min|max] range")
                continue
            b = Bound(
                msg.name,
                sig.name,
                float(sig.minimum),
                float(sig.maximum),
                float(sig.scale),
                float(sig.offset),
                sig.unit or "",
                sig.is_signed,
                _raw_type(sig.length, sig.is_signed),
            )
            if b.scaled:
                inv = 1 / b.scale
                if abs(inv - round(inv)) > 1e-6 * inv:
                    problems.append(f"{where}: scale {b.scale} is not 1/n")
                    continue
                if abs(b.offset / b.scale - b.raw_offset) > 1e-6:
                    problems.append(f"{where}: offset {b.offset} is not a multiple of the scale")
                    continue
            lo_raw = (b.minimum - b.offset) / b.scale
            hi_raw = (b.maximum - b.offset) / b.scale
            raw_lo = -(1 << (sig.length - 1)) if b.signed else 0
            raw_hi = (1 << (sig.length - 1)) - 1 if b.signed else (1 << sig.length) - 1
            for name, r in (("minimum", lo_raw), ("maximum", hi_raw)):
                if abs(r - round(r)) > 1e-6:
                    problems.append(f"{where}: {name} is not on the raw grid of scale {b.scale}")
                elif not raw_lo <= round(r) <= raw_hi:
                    problems.append(f"{where}: {name} does not fit in {sig.length} bits")
            out.append(b)
    if problems:
        raise GenError("\n".join(problems))
    return out


def _c_float(x: float) -> str:
    text = repr(float(x))
    if "e" not in text and "." not in text:
        text += ".0"
    return text + "f"


def _c_int(x: float, signed: bool) -> str:
    v = round(x)
    return f"{v}" if signed else f"{v}u"


def _c_preamble(source: str, guard: str, includes: tuple[str, ...] = ()) -> list[str]:
    lines = [
        f"/* Generated from {source} by rig_host.dbcgen: do not edit. */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
    ]
    if includes:
        lines += [f"#include <{h}>" for h in includes] + [""]
    return lines


def render_bounds_c(bnds: list[Bound], source: str) -> str:
    lines = [
        *_c_preamble(source, "RIG_BOUNDS_H", ("math.h", "stdint.h")),
        "/** Non-finite -> 0, then into [lo, hi]. */",
        "static inline float rig_bound_clampf(float v, float lo, float hi)",
        "{",
        "    if (!isfinite(v)) {",
        "        v = 0.0f;",
        "    }",
        "    return v < lo ? lo : (v > hi ? hi : v);",
        "}",
        "",
    ]
    for b in bnds:
        up = b.c_name.upper()
        unit = f" [{b.unit}]" if b.unit else ""
        if not b.scaled:
            lines.append(f"/* {b.message}.{b.signal}{unit} */")
            lines.append(f"#define RIG_{up}_MIN {_c_int(b.minimum, b.signed)}")
            lines.append(f"#define RIG_{up}_MAX {_c_int(b.maximum, b.signed)}")
            lines.append("")
            continue
        lines.append(f"/* {b.message}.{b.signal}{unit}, resolution {b.scale!r} */")
        lines.append(f"#define RIG_{up}_MIN {_c_float(b.minimum)}")
        lines.append(f"#define RIG_{up}_MAX {_c_float(b.maximum)}")
        lines.append(f"#define RIG_{up}_RES {_c_float(b.scale)}")
        lines.append(f"static inline float rig_{b.c_name}_clamp(float v)")
        lines.append("{")
        lines.append(f"    return rig_bound_clampf(v, RIG_{up}_MIN, RIG_{up}_MAX);")
        lines.append("}")
        lines.append(f"static inline float rig_{b.c_name}_decode({b.raw_type} raw)")
        lines.append("{")
        num = "(float)raw" if b.raw_offset == 0 else f"(float)((int32_t)raw + ({b.raw_offset}))"
        lines.append(f"    return {num} / {_c_float(b.inv_scale)};")
        lines.append("}")
        lines.append("")
    lines.append("#endif /* RIG_BOUNDS_H */")
    return "\n".join(lines) + "\n"


def render_c(tabs: list[Table], source: str) -> str:
    lines = _c_preamble(source, "RIG_ENUMS_H")
    for t in tabs:
        lines.append(f"/* DBC value table {t.name} */")
        lines.append("enum {")
        lines += [f"    {t.name}_{lab} = {v}," for v, lab in t.entries]
        lines.append("};")
        count = max((v for v, _ in t.entries), default=-1) + 1
        lines.append(f"#define RIG_N_{t.name} {count}u")
        if t.is_bits:
            mask = 0
            for v, lab in t.entries:
                lines.append(f"#define {t.mask_prefix}_{lab} (1u << {v})")
                mask |= 1 << v
            lines.append(f"#define {t.mask_prefix}_ALL 0x{mask:08X}u")
        lines.append("")
    lines.append("#endif /* RIG_ENUMS_H */")
    return "\n".join(lines) + "\n"


def render_py(tabs: list[Table], bnds: list[Bound], source: str) -> str:
    lines = [
        f'"""Generated from {source} by rig_host.dbcgen: do not edit."""',
        "",
        "from enum import IntEnum, IntFlag",
        "",
    ]
    for t in tabs:
        base = "IntFlag" if t.is_bits else "IntEnum"
        lines += ["", f"class {t.camel}({base}):"]
        if t.is_bits:
            lines += [f"    {lab} = 1 << {v}" for v, lab in t.entries]
        else:
            lines += [f"    {lab} = {v}" for v, lab in t.entries]
        lines.append("")
    lines += ["", "TABLES = {"]
    lines += [f'    "{t.name}": {t.camel},' for t in tabs]
    lines.append("}")
    lines += [
        "",
        "# (message, signal) -> (minimum, maximum, scale, offset, unit, signed, C raw type)",
        "BOUNDS = {",
    ]
    lines += [
        f'    ("{b.message}", "{b.signal}"): ({b.minimum!r}, {b.maximum!r}, {b.scale!r}, '
        f'{b.offset!r}, "{b.unit}", {b.signed!r}, "{b.raw_type}"),'
        for b in bnds
    ]
    lines.append("}")
    return "\n".join(lines) + "\n"


def _write(path: Path, text: str) -> None:
    """Write atomically (a unique temporary file renamed over `path`), so concurrent
    generators never leave a half-written file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def generate(
    dbc: Path,
    c_out: Path | None,
    py_out: Path | None,
    lcm: list[Path],
    bounds_out: Path | None = None,
) -> None:
    db = load(dbc)
    tabs = tables(db)
    bnds = bounds(db)
    problems = check_signals(db, tabs)
    for p in lcm:
        problems += check_lcm(p, tabs)
    if problems:
        raise GenError("\n".join(problems))
    if c_out is not None:
        _write(c_out, render_c(tabs, dbc.name))
    if bounds_out is not None:
        _write(bounds_out, render_bounds_c(bnds, dbc.name))
    if py_out is not None:
        _write(py_out, render_py(tabs, bnds, dbc.name))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rig_host.dbcgen", description=__doc__)
    ap.add_argument("dbc", type=Path)
    ap.add_argument("--c", type=Path, help="write the C header here")
    ap.add_argument("--bounds-c", type=Path, help="write the C signal-bounds header here")
    ap.add_argument("--py", type=Path, help="write the Python module here")
    ap.add_argument("--lcm", type=Path, nargs="*", default=[], help="LCM files to check")
    a = ap.parse_args(argv)
    try:
        generate(a.dbc, a.c, a.py, a.lcm, a.bounds_c)
    except (GenError, OSError) as exc:
        for line in str(exc).splitlines():
            print(f"dbcgen: {line}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
