"""The campaign's figures: which runs each needs, how they are analysed, how they are judged.

Each figure of the paper (Enemark & Santos, J. Sound Vib. 369 (2016) 29-49) is a `Figure`
(one module each), made from the campaign's `Setup`, with `runs()` (the simulations it
needs, see campaign_runs.Run) and `analyse(ctx) -> list[Section]` (checks beside the
paper's number or statement, figures, data).
The analysis itself is rig_host's (envelopes, resonance peaks, the eq. 39 release fit,
harmonic tables, chamber regulation, Table 3 rows and Fig. 7 claims); this module chooses
the runs, the windows and the criteria.

Criteria. Steady-state peaks: the plant issue's tolerances (±10 % steel, ±30 % SMA,
±0.3 Hz modes 1-2, ±0.5 Hz modes 3-4; rig_host.paper). Statements the paper makes in kind
(trends, orderings) are judged as stated; where the paper gives a number without a tolerance
the tolerance used is written in the check row.
"""

from __future__ import annotations

from figures.common import (
    DEG,
    Check,
    Context,
    Figure,
    Profile,
    Section,
    Setup,
    all_statuses,
    lowpass_zero_phase,
)
from figures.fig6 import Fig6Release
from figures.fig7 import Fig7Ramps, kinetic_energy
from figures.fig12 import Fig12Temperature
from figures.fig14 import Fig14Switch
from figures.hil import HilRamp
from figures.schedule import Schedule, read_table_rows, schedule_events
from figures.table3 import Table3Sweeps
from figures.twin import TwinAgainstExperiment

FIGURES: tuple[type[Figure], ...] = (
    Fig6Release,
    Fig7Ramps,
    Table3Sweeps,
    TwinAgainstExperiment,
    Fig12Temperature,
    Fig14Switch,
    Schedule,
    HilRamp,
)  # in report order

__all__ = [
    "DEG",
    "FIGURES",
    "Check",
    "Context",
    "Fig6Release",
    "Fig7Ramps",
    "Fig12Temperature",
    "Fig14Switch",
    "Figure",
    "HilRamp",
    "Profile",
    "Schedule",
    "Section",
    "Setup",
    "Table3Sweeps",
    "TwinAgainstExperiment",
    "all_statuses",
    "kinetic_energy",
    "lowpass_zero_phase",
    "read_table_rows",
    "schedule_events",
]
