"""The host-side parameters mirror the C plant's builtin values field by field."""

import math
import re
from dataclasses import fields
from pathlib import Path

import pytest
from rig_host.rig_params import SMA_SPRING, STEEL_SPRING, RigParams

ROOT = Path(__file__).resolve().parents[3]
PARAMS_C = ROOT / "hil_plant" / "src" / "params.c"


def _plant_assignments(function: str) -> dict[str, float]:
    """`p->field = <arithmetic>;` lines of one function of params.c, evaluated."""
    text = PARAMS_C.read_text()
    m = re.search(rf"static void {function}\(plant_params_t \*p\)\s*\{{(.*?)\n\}}", text, re.S)
    assert m, f"{function} not found in {PARAMS_C}"
    out: dict[str, float] = {}
    for field, expr in re.findall(r"p->(\w+)\s*=\s*([^;]+);", m.group(1)):
        if re.fullmatch(r"[0-9eE.+\-*/ ()DEG]+", expr):
            out[field] = float(eval(expr, {"DEG": math.pi / 180.0}))
    return out


@pytest.mark.skipif(not PARAMS_C.exists(), reason="hil_plant/src/params.c not in this tree")
def test_shared_fields_equal_the_plant_builtins():
    plant = _plant_assignments("set_common") | _plant_assignments("set_steel_springs")
    ours = RigParams()
    shared = [f.name for f in fields(RigParams) if f.name in plant]
    assert len(shared) >= 30, shared
    for name in shared:
        assert getattr(ours, name) == pytest.approx(plant[name], rel=1e-12), name


@pytest.mark.skipif(not PARAMS_C.exists(), reason="hil_plant/src/params.c not in this tree")
def test_spring_geometry_equals_the_plant():
    steel = _plant_assignments("set_steel_springs")
    assert STEEL_SPRING.hp_m == pytest.approx(steel["spring_hp_m"])
    assert STEEL_SPRING.h0_m == pytest.approx(steel["spring_h0_m"])
    assert STEEL_SPRING.coil_radius_m == pytest.approx(steel["spring_r_m"])
    assert SMA_SPRING.hp_m == pytest.approx(12e-3)
    assert SMA_SPRING.coil_radius_m == pytest.approx(1.28e-3)
