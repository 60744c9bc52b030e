"""Read the rig's LCM logs (lcm-logger files) with the types generated from lcm_types/.

The Python types are generated at build time into build/gen/python/rig (lcm_types/module.mk);
this module puts that folder on sys.path. ``truth(path)`` returns the plant's ground truth
(channel PLANT_TRUTH) as numpy arrays, one entry per published tick.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import lcm
import numpy as np

ROOT = Path(__file__).resolve().parent.parent.parent
GEN = ROOT / "build" / "gen" / "python"


def types() -> Any:
    """The generated LCM package `rig` (raises with a clear message when not generated)."""
    if not (GEN / "rig" / "__init__.py").exists():
        raise RuntimeError(f"LCM Python types missing in {GEN}: run `make lcm-types`")
    if str(GEN) not in sys.path:
        sys.path.insert(0, str(GEN))
    import rig as rig_types  # type: ignore[import-not-found]

    return rig_types


def events(path: Path, channel: str) -> list[tuple[int, bytes]]:
    """(receive time [us], raw message) of every event on ``channel``."""
    out = []
    log = lcm.EventLog(str(path), "r")
    try:
        for ev in log:
            if ev.channel == channel:
                out.append((ev.timestamp, ev.data))
    finally:
        log.close()
    return out


TRUTH_FIELDS = (
    "utime_us",
    "tick",
    "t_s",
    "theta_rad",
    "omega_rad_s",
    "alpha_rad",
    "beta_rad",
    "x_m",
    "y_m",
    "motor_voltage_V",
    "motor_current_A",
    "heater_duty_a",
    "heater_duty_b",
    "chamber_a_air_degc",
    "chamber_b_air_degc",
    "contact",
    "lockstep_misses",
    "rx_rejected",
)


def truth(path: Path) -> dict[str, np.ndarray]:
    """PLANT_TRUTH as arrays (fields TRUTH_FIELDS plus ``log_us``, the logger's time)."""
    t = types().plant_truth_t
    cols: dict[str, list[Any]] = {k: [] for k in (*TRUTH_FIELDS, "log_us")}
    for stamp, data in events(path, "PLANT_TRUTH"):
        m = t.decode(data)
        for k in TRUTH_FIELDS:
            cols[k].append(getattr(m, k))
        cols["log_us"].append(stamp)
    return {k: np.asarray(v) for k, v in cols.items()}
