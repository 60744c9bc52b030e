"""Shared pieces of the paper's frequency-domain campaign (harmonic balance vs time domain).

* `make_modulus_table`: run the plant's complex-modulus tool (build/hil_plant_sma_modulus) on
  the grid the harmonic balance interpolates, so both use the same SMA law;
* `run_hb`: one continuation 5-15 Hz (rig_host.harmonic_balance) with its wall time;
* `run_td_sweep`: one stepped steady-state sweep of the C plant (build/hil_plant_sim
  --sweep-hz, fundamental harmonic per speed, noise-free truth) with its wall time.
"""

from __future__ import annotations

import csv
import io
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rig_host.errors import CampaignError
from rig_host.harmonic_balance import HBResult, RotorHB, solve_response
from rig_host.rig_params import RigParams
from rig_host.sma_modulus import ModulusTable

# Grid of the modulus table: nodes at the plant law's temperature nodes and the HB cases,
# amplitudes covering the housing motion up to the contact-free maximum (~2 mm).
TABLE_TEMPS_C = "25,30,35,40,45,50,55,60,65,70,75"
TABLE_AMPS_MM = "0.05,0.1,0.2,0.35,0.5,0.75,1,1.25,1.5,1.75,2,2.5,3,4,5"
TABLE_FREQS_HZ = "5,10,15"

# Stepped sweeps: 0.1 Hz steps, 0.05 Hz through modes 1-2 (1 % damped steel peaks are only
# ~0.14 Hz wide) and 0.02 Hz through modes 3-4 where the branches fold.
SWEEP_UP = "5:5.9:0.1,5.95:8.5:0.05,8.6:12.3:0.1,12.32:13.7:0.02,13.8:15:0.1"
SWEEP_DOWN = "15:13.8:0.1,13.7:12.32:0.02,12.3:8.6:0.1,8.5:5.95:0.05,5.9:5:0.1"


@dataclass(frozen=True)
class Case:
    config: str  # steel | sma
    temp_c: float
    cubic: bool = True

    @property
    def name(self) -> str:
        return f"{self.config}_{self.temp_c:g}C" + ("" if self.cubic else "_nocubic")

    @classmethod
    def parse(cls, text: str) -> Case:
        """'sma:50' or 'sma:50:nocubic'."""
        parts = text.split(":")
        if len(parts) not in (2, 3) or parts[0] not in ("steel", "sma"):
            raise CampaignError(f"bad case {text!r} (expected steel|sma:T[:nocubic])")
        if len(parts) == 3 and parts[2] != "nocubic":
            raise CampaignError(f"bad case flag {parts[2]!r} in {text!r}")
        return cls(parts[0], float(parts[1]), len(parts) == 2)


@dataclass
class Sweep:
    direction: int
    speed_hz: np.ndarray
    alpha_deg: np.ndarray
    beta_deg: np.ndarray
    rel_b_max_mm: np.ndarray
    contact: np.ndarray
    seconds: float
    simulated_s: float
    command: list[str]
    csv_text: str = ""  # the runner's sweep CSV as written (one row per speed)


def make_modulus_table(tool: Path, out_csv: Path) -> tuple[ModulusTable, list[str]]:
    cmd = [
        str(tool),
        "--temps-degc",
        TABLE_TEMPS_C,
        "--amps-mm",
        TABLE_AMPS_MM,
        "--freqs-hz",
        TABLE_FREQS_HZ,
        "--out",
        str(out_csv),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CampaignError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return ModulusTable.from_csv(out_csv), cmd


def run_hb(case: Case, table: ModulusTable | None, hill: bool = True) -> HBResult:
    params = RigParams() if case.cubic else RigParams().without_cubic()
    model = RotorHB(params, case.config, case.temp_c, table if case.config == "sma" else None)
    return solve_response(model, 5.0, 15.0, hill=hill)


def sweep_spec(direction: int, lo: float = 5.0, hi: float = 15.0) -> str:
    if (lo, hi) == (5.0, 15.0):
        return SWEEP_UP if direction > 0 else SWEEP_DOWN
    step = 0.1
    return f"{lo:g}:{hi:g}:{step:g}" if direction > 0 else f"{hi:g}:{lo:g}:{step:g}"


def simulated_seconds(spec: str, dwell_s: float, step_ramp_s: float, settle_s: float) -> float:
    n = 0
    for seg in spec.split(","):
        f0, f1, st = (float(v) for v in seg.split(":"))
        n += int(np.floor(abs(f1 - f0) / st + 1e-9)) + 1
    return settle_s + n * (dwell_s + step_ramp_s)


def td_sweep_command(
    sim: Path,
    case: Case,
    direction: int,
    *,
    spec: str | None = None,
    dwell_s: float = 6.0,
    measure_s: float = 2.0,
    step_ramp_s: float = 0.2,
    settle_s: float = 10.0,
    out: str = "-",
) -> tuple[list[str], float]:
    """The stepped-sweep command of the offline plant runner and its simulated time [s]."""
    spec = spec or sweep_spec(direction)
    cmd = [
        str(sim),
        "--config", case.config,
        "--temp-degc", f"{case.temp_c:g}",
        "--sweep-hz", spec,
        "--dwell-s", f"{dwell_s:g}",
        "--measure-s", f"{measure_s:g}",
        "--step-ramp-s", f"{step_ramp_s:g}",
        "--settle-s", f"{settle_s:g}",
        "--out", out,
    ]  # fmt: skip
    if not case.cubic:
        cmd += ["--set", "kappa1_N_m3=0", "--set", "kappa2_N_m3=0"]
    return cmd, simulated_seconds(spec, dwell_s, step_ramp_s, settle_s)


def parse_td_sweep(
    cmd: list[str], text: str, direction: int, seconds: float, simulated_s: float
) -> Sweep:
    """A stepped sweep from the runner's sweep CSV (one row per speed)."""
    rows = list(csv.DictReader(io.StringIO(text)))
    # Column names of the runner's sweep CSV (alternatives: earlier spellings).
    names = {
        "speed": ("speed_hz",),
        "alpha": ("alpha_amp_deg",),
        "beta": ("beta_amp_deg",),
        "rel_b": ("rel_b_max_m",),
        "contact": ("contact_flag", "contact"),
    }
    header = set(rows[0]) if rows else set()
    found = {k: next((n for n in alts if n in header), None) for k, alts in names.items()}
    missing = [names[k][0] for k, v in found.items() if v is None]
    if missing:
        raise CampaignError(f"{' '.join(cmd)}: CSV lacks {missing} (header {sorted(header)})")

    def col(key: str) -> np.ndarray:
        name = found[key]
        assert name is not None
        return np.array([float(r[name]) for r in rows])

    return Sweep(
        direction=direction,
        speed_hz=col("speed"),
        alpha_deg=col("alpha"),
        beta_deg=col("beta"),
        rel_b_max_mm=col("rel_b") * 1e3,
        contact=col("contact").astype(bool),
        seconds=seconds,
        simulated_s=simulated_s,
        command=cmd,
        csv_text=text,
    )


def run_td_sweep(sim: Path, case: Case, direction: int, **kw: Any) -> Sweep:
    """One stepped sweep run here (timed alone: the benchmark's reference)."""
    cmd, simulated = td_sweep_command(sim, case, direction, **kw)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise CampaignError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return parse_td_sweep(cmd, proc.stdout, direction, seconds, simulated)
