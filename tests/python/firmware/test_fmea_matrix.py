"""The FMEA matrix (firmware/SAFETY.md, rig_host.faults) in SIL: every plant fault and the
normal runs, as `make faults` runs them. A required row must pass (detection within its bound,
the reaction, the consequence bounds); an open row (its detection is not in the firmware)
must still fail, strictly, so that a row whose detection lands loses its `open` mark and is
guarded from then on. The normal runs must raise no fault and no warning at all."""

from __future__ import annotations

from pathlib import Path

import pytest
from rig_host import faults

ROOT = Path(__file__).resolve().parents[3]
BUILD = ROOT / "build"


@pytest.fixture(scope="module")
def matrix(tmp_path_factory: pytest.TempPathFactory) -> dict[str, faults.Result]:
    if not (BUILD / "rig_sil").exists():
        pytest.fail(f"{BUILD / 'rig_sil'} not built (make all)")
    out = tmp_path_factory.mktemp("faults")
    results = faults.run_matrix(BUILD, out)
    jpath, hpath = faults.write_outputs(out, results, "test")
    assert jpath.stat().st_size > 0 and "<table>" in hpath.read_text(encoding="utf-8")
    return {r.id: r for r in results}


@pytest.mark.parametrize(
    "row",
    [
        pytest.param(r, id=r.id, marks=[pytest.mark.xfail(reason=r.open, strict=True)])
        if r.open
        else pytest.param(r, id=r.id)
        for r in faults.ROWS
    ],
)
def test_row(matrix: dict[str, faults.Result], row: faults.Row) -> None:
    res = matrix[row.id]
    assert res.passed, f"{row.id}: {faults.result_text(res)}"
    assert res.detection_ms is not None and res.detection_ms <= row.bound_ms


def test_normal_runs_raise_nothing(matrix: dict[str, faults.Result]) -> None:
    normal = [r for r in matrix.values() if r.kind == "normal"]
    assert len(normal) == faults.N_NORMAL_SEEDS
    bad = [f"{r.id}: {faults.result_text(r)}" for r in normal if not r.passed]
    assert not bad, bad


def test_judge_catches_each_bound() -> None:
    """The judge itself: a synthetic run that breaks each bound in turn is failed for it."""
    import numpy as np

    n = 200
    t = np.arange(n) * 1e-3
    base = {c: np.zeros(n) for c in faults.COLUMNS}
    base["t_s"] = t
    base["speed_hz"][:] = 10.0
    base["speed_ref_hz"][:] = 10.0
    base["air_a_degc"][:] = base["air_b_degc"][:] = 60.0
    base["tset_a_degc"][:] = base["tset_b_degc"][:] = 60.0
    base["fault_active_bits"][100:] = 1 << 1
    fault_bit = int(faults.CtrlFBit["FOLLOWING"])
    base["faults"][150:] = fault_bit
    base["state"][:] = int(faults.CtrlState["RUN"])
    base["state"][150:] = int(faults.CtrlState["FAULT"])

    def judged(**change: tuple[slice, float]) -> list[str]:
        d = {k: v.copy() for k, v in base.items()}
        for col, (where, value) in change.items():
            d[col][where] = value
        res = faults.Result("x", "fault", "encoder_stuck", "steady", ["FOLLOWING"], 40.0, "")
        faults.judge(res, d, reaction="FAULT", contact_from_fault=False)
        return res.failures

    assert judged() == ["detected after 50 ms > 40 ms"]
    assert any("shaft" in f for f in judged(speed_hz=(slice(120, 121), 11.5)))
    assert any("air A" in f for f in judged(air_a_degc=(slice(120, 121), 65.5)))
    assert any("contact" in f for f in judged(contact_flag=(slice(180, 181), 1.0)))
    assert any("not detected" in f for f in judged(faults=(slice(0, n), 0.0)))
    assert any("no FAULT" in f for f in judged(state=(slice(0, n), 2.0)))
    assert any("motor 0 V" in f for f in judged(motor_voltage_V=(slice(0, n), 3.0)))
