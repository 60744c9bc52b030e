"""firmware/codegen/float_only.py, the step after cantools that makes the codec's encode helper
float -> uint32: it rewrites the form cantools writes and refuses everything else."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
_spec = importlib.util.spec_from_file_location(
    "float_only", ROOT / "firmware" / "codegen" / "float_only.py"
)
assert _spec is not None and _spec.loader is not None
float_only = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(float_only)

HELPER = """static uint64_t cantools_unsigned_from_double(double value)
{
    if (value < 0) {
        return 0;
    }

    return (uint64_t)value;
}
"""
CANTOOLS = (
    HELPER
    + """
uint8_t a_encode(float value)
{
    return (uint8_t)(cantools_unsigned_from_double(roundf(value)));
}

uint32_t b_encode(float value)
{
    return (uint32_t)(cantools_unsigned_from_double(roundf(value)));
}
"""
)


def test_rewrites_the_cantools_helper() -> None:
    out = float_only.rewrite(CANTOOLS)
    assert "static uint32_t cantools_unsigned_from_float(float value)" in out
    assert out.count("cantools_unsigned_from_float(roundf(value))") == 2
    assert not re.search(r"\bdouble\b", out)
    assert "uint64_t" not in out


def test_the_generated_codec_has_no_double() -> None:
    codec = ROOT / "build" / "gen" / "firmware" / "rigcan.c"
    if not codec.exists():
        pytest.fail(f"{codec} not built (make)")
    text = codec.read_text()
    assert "cantools_unsigned_from_float" in text
    assert not re.search(r"\bdouble\b", text)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (CANTOOLS.replace("(uint32_t)(cantools", "(uint64_t)(cantools"), "more than 32 bits"),
        (CANTOOLS.replace("if (value < 0)", "if (value <= 0)"), "found it 0 times"),
        (CANTOOLS + HELPER, "found it 2 times"),
        (CANTOOLS + "double x;\n", "'double' left"),
        (CANTOOLS + "int c = cantools_unsigned_from_double(1.0f);\n", "without a cast"),
    ],
)
def test_refuses_other_cantools_output(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        float_only.rewrite(text)
