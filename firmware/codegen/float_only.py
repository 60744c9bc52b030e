#!/usr/bin/env python3
"""Make the generated CAN codec single-precision and 32-bit (run by make after cantools).

`cantools generate_c_source --use-float` computes every signal in float, but every encode
function still hands its rounded float to one helper,

    static uint64_t cantools_unsigned_from_double(double value)

so on a Cortex-M4F (single-precision FPU) each encode pulls in software double (float->double,
double->uint64: __aeabi_f2d, __aeabi_d2ulz and their callees) and on any 32-bit target a
64-bit conversion. No signal of rig.dbc has more than 32 raw bits, so this rewrites the
helper as float -> uint32_t: negative and NaN give 0 (as before for negative values; NaN
was undefined behaviour), values at or above 2^32 saturate at UINT32_MAX (before: undefined
or wrapped), everything in range is bit-identical (the same truncation of a value that
roundf already made whole).

The rewrite is checked, not hoped for: the helper must appear exactly once in the cantools
form, every call must be cast to a type of at most 32 bits, and no `double` may remain.
Any other cantools output stops the build with a one-line error naming the file.

    float_only.py build/gen/firmware/rigcan.c
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

HELPER = re.compile(
    r"static uint64_t cantools_unsigned_from_double\(double value\)\s*\{\s*"
    r"if \(value < 0\) \{\s*return 0;\s*\}\s*return \(uint64_t\)value;\s*\}"
)
REPLACEMENT = """/* firmware/codegen/float_only.py: float -> uint32_t, single precision, 32 bits
 * (every raw signal of rig.dbc fits 32 bits; negative and NaN -> 0, >= 2^32 saturates) */
static uint32_t cantools_unsigned_from_float(float value)
{
    if (!(value >= 0.0f)) {
        return 0u;
    }
    if (value >= 4294967296.0f) {
        return UINT32_MAX;
    }

    return (uint32_t)value;
}"""
CALL = re.compile(r"\((\w+)\)\(cantools_unsigned_from_double\(")
NARROW = {"uint8_t", "uint16_t", "uint32_t"}


def rewrite(text: str) -> str:
    found = HELPER.findall(text)
    if len(found) != 1:
        raise ValueError(f"expected the cantools helper once, found it {len(found)} times")
    wide = sorted({t for t in CALL.findall(text) if t not in NARROW})
    if wide:
        raise ValueError(f"a signal is encoded as {', '.join(wide)} (more than 32 bits)")
    text = HELPER.sub(REPLACEMENT, text)
    if "cantools_unsigned_from_double(" in text.replace("(cantools_unsigned_from_double(", ""):
        raise ValueError("a call of the helper without a cast to its signal's type")
    text = text.replace("cantools_unsigned_from_double(", "cantools_unsigned_from_float(")
    left = [n + 1 for n, line in enumerate(text.splitlines()) if re.search(r"\bdouble\b", line)]
    if left:
        raise ValueError(f"'double' left on line {left[0]}")
    return text


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: float_only.py GENERATED.c", file=sys.stderr)
        return 2
    path = Path(sys.argv[1])
    try:
        text = path.read_text()
        path.write_text(rewrite(text))
    except (OSError, ValueError) as err:
        print(f"float_only.py: {path}: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
