"""Speed-scheduled SMA temperature: plan a shaft-speed -> chamber-set-point table.

The paper (Enemark & Santos, J. Sound Vib. 369 (2016) 29-49) shows that the best SMA spring
temperature depends on speed -- cold (30 degC) through the first two critical speeds, hot
(70 degC) through the third and fourth -- and switched it once by hand.  This planner makes
that a table the controller can follow:

1. Frequency responses A(T_spring, T_magnet, f), from the harmonic balance
   (rig_host.harmonic_balance, one continuation per temperature pair).  The amplitude is the
   rotor envelope max(|alpha|, |beta|) [deg] of the quasi-static sweep in the direction of
   travel (up-sweep for ramp-ups: the resonant branch until its jump).  The upper bearing's
   magnets are a second temperature: they follow the mean chamber air with a 30 s lag, and
   their stiffness sets where modes 3-4 are and how hard they stiffen (springs at 70 degC with
   magnets at 30 degC put the mode-3 peak 22 % above the all-70 degC one).
2. Thermal lag, as the firmware really moves the chambers.  While the schedule drives a
   chamber, the firmware's reference follows dr/dt = (T_set - r) / 1 s within 80 % of the
   heater power left above the holding power upward and within free cooling downward (fast
   mode, firmware/core/chamber.h); the model feed-forward inverts the chamber, so the air is
   that reference delayed by the heater's 0.3 s transport delay.  Springs lag the air by
   1.7 s, magnets by 30 s.  `ThermalModel` is that replica (checked against rig_sil).
3. Model search: tables of up to `max_segments` levels (the first entry is also the level the
   rig rests at before the ramp), switch speeds on a grid (including 0.1 Hz, "as soon as the
   ramp starts"), cost = the largest quasi-static envelope at the simulated spring and
   magnet temperatures along the ramp.
4. Simulation check and refinement (optional, `SilRunner`): the quasi-static HB amplitude
   overstates a 0.8 Hz/s passage through a 1 %-damped mode by up to 60 %, so the best model
   tables are run in closed loop in rig_sil (firmware + plant, ~0.3 s per 25 s ramp), and a
   coordinate search on their switch speeds and levels continues on rig_sil's measured
   largest envelope.  Predicted and simulated envelopes are both reported.
5. A steady table for constant speed: at every speed of the grid a level within `regret_tol`
   of the best in steady state (worst of co-existing states), with the fewest entries.

The table format (`Schedule`) is what the controller receives: up to MAX_ENTRIES entries
(speed_hz, setpoint_degc), speeds strictly increasing from 0 Hz at the wire's 1 mHz, each
set-point applying from its speed up to the next entry's; `validate_schedule` applies the
firmware's rules (firmware/README.md: set-points 20..85 degC, speeds 0..50 Hz).

Modules: `table` (the table format and the firmware's rules), `thermal` (ThermalModel),
`responses` (HB responses), `search` (ramps, evaluation, model search, steady table), `sil`
(rig_sil runs as tasks on rig_host.tasks), `plan` (plan_schedule and the refinement), `plots`,
`cli`.

CLI:  python -m rig_host.schedule_planner --ramp-hz 0:20:25 --out DIR
      [--temps-degc 30,40,50,60,70] [--magnet-temps-degc 30,50,70] [--modulus-table CSV |
      --fallback-bands] [--sil auto|none|PATH] [--sil-budget N]
      [--scheduler tcp://HOST:PORT] [--workers N]
      [--check-speeds-hz F,F,...]
writes DIR/schedule.json, schedule.csv, steady_schedule.csv and schedule.png.
"""

from __future__ import annotations

from rig_host.schedule_planner.cli import main
from rig_host.schedule_planner.plan import (
    Plan,
    SilReport,
    constant_speed_regret,
    extrapolate,
    neighbours,
    plan_schedule,
    sil_constant_speed_checks,
    sil_refine,
)
from rig_host.schedule_planner.responses import ResponseSet
from rig_host.schedule_planner.search import (
    Ramp,
    RampEvaluation,
    evaluate_ramp,
    static_choice,
    steady_schedule,
)
from rig_host.schedule_planner.sil import (
    SilProtocol,
    SilResult,
    SilRunner,
    default_rig_sil,
    revolution_envelopes,
)
from rig_host.schedule_planner.table import (
    MAX_ENTRIES,
    RAMP_START_HZ,
    SETPOINT_MAX_DEGC,
    SETPOINT_MIN_DEGC,
    SPEED_MAX_HZ,
    Schedule,
    ScheduleError,
    read_schedule_csv,
    validate_schedule,
)
from rig_host.schedule_planner.thermal import ThermalModel

__all__ = [
    "MAX_ENTRIES",
    "RAMP_START_HZ",
    "SETPOINT_MAX_DEGC",
    "SETPOINT_MIN_DEGC",
    "SPEED_MAX_HZ",
    "Plan",
    "Ramp",
    "RampEvaluation",
    "ResponseSet",
    "Schedule",
    "ScheduleError",
    "SilProtocol",
    "SilReport",
    "SilResult",
    "SilRunner",
    "ThermalModel",
    "constant_speed_regret",
    "default_rig_sil",
    "evaluate_ramp",
    "extrapolate",
    "main",
    "neighbours",
    "plan_schedule",
    "read_schedule_csv",
    "revolution_envelopes",
    "sil_constant_speed_checks",
    "sil_refine",
    "static_choice",
    "steady_schedule",
    "validate_schedule",
]
