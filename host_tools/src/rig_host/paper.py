# ruff: noqa: RUF001  (deliberate typography in figure labels and HTML: greek letters, dashes)
"""The paper's published figures the rig is compared against, and the tolerances.

Enemark & Santos, "Rotor-bearing system integrated with shape memory alloy springs for
ensuring adaptable dynamics and damping enhancement - Theory and experiment", JSV 369 (2016)
29-49, doi:10.1016/j.jsv.2016.01.023. Table 3 (simulation column): peak rotor amplitude of
the fundamental harmonic in steady state, mode 1 in alpha, 2 in beta, 3 in beta, 4 in alpha.
Tolerances are those of the plant's acceptance tests (project issue 3).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PeakRef:
    amplitude_deg: float
    speed_hz: float


# config key -> mode -> reference (None: the paper reports impacts instead of a peak)
TABLE3: dict[str, dict[int, PeakRef | None]] = {
    "steel": {1: PeakRef(1.34, 6.9), 2: PeakRef(0.75, 7.8), 3: None, 4: None},
    "sma30": {
        1: PeakRef(0.55, 6.1),
        2: PeakRef(0.22, 7.0),
        3: PeakRef(0.91, 12.8),
        4: PeakRef(0.77, 13.3),
    },
    "sma50": {
        1: PeakRef(0.70, 6.6),
        2: PeakRef(0.39, 7.5),
        3: PeakRef(0.77, 12.8),
        4: PeakRef(0.68, 13.3),
    },
    "sma70": {
        1: PeakRef(0.75, 7.1),
        2: PeakRef(0.54, 8.1),
        3: PeakRef(0.56, 12.9),
        4: PeakRef(0.50, 13.4),
    },
}

CONFIG_TITLES = {
    "steel": "steel springs, 25 °C",
    "sma30": "SMA springs, 30 °C",
    "sma50": "SMA springs, 50 °C",
    "sma70": "SMA springs, 70 °C",
}


def amplitude_tolerance(config: str) -> float:
    """Relative amplitude tolerance for a steady-state peak (steel 10 %, SMA 30 %)."""
    return 0.10 if config == "steel" else 0.30


def speed_tolerance_hz(mode: int) -> float:
    return 0.3 if mode <= 2 else 0.5


def config_key(config: str, temp_c: float | None) -> str:
    """'sma' + 30 -> 'sma30'; 'steel' -> 'steel'."""
    c = config.strip().lower()
    if c.startswith("sma"):
        if c[3:].isdigit():
            return c
        if temp_c is None:
            return "sma"
        return f"sma{round(temp_c):d}"
    return c


# Claims about the ramp-ups 0 -> 20 Hz in 25 s (paper Fig. 7), checked in kind.
RAMP_CLAIMS = (
    "SMA 30 °C has the lowest peaks 1–2",
    "SMA 70 °C has the lowest peaks 3–4",
    "SMA at its best temperature: peaks 1–2 ~50 % below steel",
    "four resonance peaks in each SMA ramp-up",
)
# How far below steel "~50 %" may be (fraction of steel's peak): 30-70 % below.
RAMP_BELOW_STEEL_BAND = (0.30, 0.70)
