"""Test tiers: every pytest test is unit, `sil` or `hil`, decided here by its path (one place).

  make test-unit   -m "not sil and not hil": fast tests of single parts (minutes)
  make test-sil    -m sil: closed-loop SIL runs, long plant runs, the paper's pipeline
  make test-hil    -m hil: real SocketCAN (the VM where the kernel has no CAN)

A new test file is a unit test unless it is listed below.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]

HIL_PATHS = (
    "tests/hil/",
    "tests/python/hil_environment/",
    "tests/python/firmware/test_rig_ctrl_vcan.py",
)
SIL_PATHS = (
    "tests/python/firmware/test_sil.py",
    "tests/python/firmware/test_sil_schedule.py",
    "tests/python/firmware/test_schedule_closed_loop.py",
    "tests/python/plant/test_plant_validation.py",
    "tests/python/paper/",
    "tests/python/harmonic_balance/",
)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "hil: runs over real SocketCAN (make test-hil)")
    config.addinivalue_line("markers", "sil: a closed-loop or long simulation (make test-sil)")


def tier_of(relpath: str) -> str:
    if relpath.startswith(HIL_PATHS):
        return "hil"
    if relpath.startswith(SIL_PATHS):
        return "sil"
    return "unit"


@pytest.hookimpl(tryfirst=True)  # before -m deselects (tests/hil's proxies copy the marks)
def pytest_collection_modifyitems(session: pytest.Session, config: Any, items: list[Any]) -> None:
    for item in items:
        try:
            rel = str(item.path.resolve().relative_to(ROOT))
        except ValueError:
            continue
        tier = tier_of(rel)
        if tier != "unit":
            item.add_marker(getattr(pytest.mark, tier))
