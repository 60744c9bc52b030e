"""The table the controller receives: entries, the firmware's rules, CSV in and out."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rig_host.errors import RigError

MAX_ENTRIES = 16  # table capacity of the controller [-]
SETPOINT_MIN_DEGC = 20.0  # [degC] the firmware's chamber limits (chamber.tref_min/max_degc)
SETPOINT_MAX_DEGC = 85.0  # [degC]
SPEED_MAX_HZ = 50.0  # [Hz] the firmware's sched_speed_max_hz
SPEED_RES_HZ = 0.001  # [Hz] wire resolution of an entry's speed (HOST_SCHED_ENTRY.SpeedHz)
SETPOINT_RES_DEGC = 0.01  # [degC] wire resolution of a set-point
RAMP_START_HZ = 0.1  # [Hz] "from the start of the ramp": twice the firmware's 0.05 Hz
#                      down-hysteresis above standstill, reached 0.125 s into a 0.8 Hz/s ramp
MIN_INTERVAL_HZ = 0.08  # [Hz] narrowest entry interval the planner writes (> the hysteresis)


class ScheduleError(RigError, ValueError):
    """An invalid schedule table or planner input."""


# ---------------------------------------------------------------- the table -----------------


@dataclass(frozen=True)
class Schedule:
    speed_hz: tuple[float, ...]  # start speed of each entry [Hz], strictly increasing, [0] = 0
    setpoint_degc: tuple[float, ...]  # chamber air set-point from that speed on [degC]

    def at(self, f_hz: float | np.ndarray) -> np.ndarray:
        """Set-point [degC] at shaft speed f_hz (|f| is used: the table is symmetric)."""
        f = np.abs(np.asarray(f_hz, dtype=float))
        idx = np.searchsorted(np.asarray(self.speed_hz), f, side="right") - 1
        return np.asarray(self.setpoint_degc)[np.clip(idx, 0, len(self.speed_hz) - 1)]

    def to_rows(self) -> list[dict[str, float]]:
        return [
            {"speed_hz": s, "setpoint_degc": t}
            for s, t in zip(self.speed_hz, self.setpoint_degc, strict=True)
        ]

    def to_csv(self) -> str:
        """The planner's CSV (what rig_sil --schedule and the campaign read)."""
        lines = ["speed_hz,setpoint_degc"] + [
            f"{s:.3f},{t:.2f}" for s, t in zip(self.speed_hz, self.setpoint_degc, strict=True)
        ]
        return "\n".join(lines) + "\n"

    def describe(self) -> str:
        rows = zip(self.speed_hz, self.setpoint_degc, strict=True)
        return ", ".join(f"{s:g} Hz -> {t:g} degC" for s, t in rows)


def validate_schedule(speed_hz: Sequence[float], setpoint_degc: Sequence[float]) -> Schedule:
    """The receiving side's check (the firmware's rules, firmware/README.md): 1..16 entries,
    finite, speeds 0..50 Hz from 0 Hz strictly increasing at the wire's 1 mHz, set-points
    within the chamber limits 20..85 degC.  Raise ScheduleError naming the first bad entry."""
    if len(speed_hz) != len(setpoint_degc):
        raise ScheduleError(f"{len(speed_hz)} speeds but {len(setpoint_degc)} set-points")
    if not 1 <= len(speed_hz) <= MAX_ENTRIES:
        raise ScheduleError(f"{len(speed_hz)} entries; the table holds 1..{MAX_ENTRIES}")
    for i, (s, t) in enumerate(zip(speed_hz, setpoint_degc, strict=True)):
        if not (math.isfinite(s) and math.isfinite(t)):
            raise ScheduleError(f"entry {i}: non-finite value ({s}, {t})")
        if not 0.0 <= s <= SPEED_MAX_HZ:
            raise ScheduleError(f"entry {i}: speed {s} Hz outside 0..{SPEED_MAX_HZ}")
        if not SETPOINT_MIN_DEGC <= t <= SETPOINT_MAX_DEGC:
            raise ScheduleError(
                f"entry {i}: set-point {t} degC outside {SETPOINT_MIN_DEGC}..{SETPOINT_MAX_DEGC}"
            )
        if i > 0 and not round(s / SPEED_RES_HZ) > round(speed_hz[i - 1] / SPEED_RES_HZ):
            raise ScheduleError(
                f"entry {i}: speed {s} Hz not above {speed_hz[i - 1]} Hz at the wire's 1 mHz"
            )
    if round(speed_hz[0] / SPEED_RES_HZ) != 0:
        raise ScheduleError(f"entry 0 must start at 0 Hz, not {speed_hz[0]}")
    return Schedule(tuple(float(s) for s in speed_hz), tuple(float(t) for t in setpoint_degc))


def read_schedule_csv(path: Path) -> Schedule:
    rows = np.genfromtxt(path, delimiter=",", names=True, ndmin=1)
    return validate_schedule(
        [float(v) for v in rows["speed_hz"]], [float(v) for v in rows["setpoint_degc"]]
    )
