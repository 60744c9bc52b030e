"""Helpers shared by the plant validation tests: run build/hil_plant_sim, read its CSV."""

from __future__ import annotations

import io
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
SIM = ROOT / "build" / "hil_plant_sim"
MODULUS = ROOT / "build" / "hil_plant_sma_modulus"

# The paper's Table 3 (simulation column): peak rotor amplitude [deg] and frequency [Hz] of
# the fundamental harmonic; mode 1 in alpha, 2 in beta, 3 in beta, 4 in alpha.
TABLE3 = {
    ("sma", 30.0): [(0.55, 6.1), (0.22, 7.0), (0.91, 12.8), (0.77, 13.3)],
    ("sma", 50.0): [(0.70, 6.6), (0.39, 7.5), (0.77, 12.8), (0.68, 13.3)],
    ("sma", 70.0): [(0.75, 7.1), (0.54, 8.1), (0.56, 12.9), (0.50, 13.4)],
    ("steel", 25.0): [(1.34, 6.9), (0.75, 7.8)],
}


def run(args: list[str], timeout: float = 300.0) -> subprocess.CompletedProcess[str]:
    if not SIM.exists():
        raise FileNotFoundError(f"{SIM} is not built (make build/hil_plant_sim)")
    return subprocess.run(
        [str(SIM), *args], capture_output=True, text=True, timeout=timeout, check=False
    )


def csv(args: list[str]) -> np.ndarray:
    proc = run([*args, "--out", "-"])
    assert proc.returncode == 0, proc.stderr
    return np.genfromtxt(io.StringIO(proc.stdout), delimiter=",", names=True)


def run_many(jobs: list[list[str]]) -> list[np.ndarray]:
    """Run several simulations, two at a time (the machine has two cores)."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(csv, jobs))


def jacobian(config: str, temp_c: float, extra: list[str] | None = None) -> np.ndarray:
    proc = run(["--config", config, "--temp-degc", str(temp_c), "--linearise", *(extra or [])])
    assert proc.returncode == 0, proc.stderr
    return np.loadtxt(io.StringIO(proc.stdout), delimiter=",", skiprows=1)


def linear_modes(config: str, temp_c: float) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies [Hz] and damping ratios of the linearised rotor about its rest
    state: the q, qd block of the plant's own Jacobian (plus both SMA hysteretic states)."""
    J = jacobian(config, temp_c)
    idx = list(range(8)) + ([18, 19, 20, 21, 24, 25, 26, 27] if config == "sma" else [])
    ev = np.linalg.eigvals(J[np.ix_(idx, idx)])
    ev = ev[ev.imag > 1e-6]
    ev = ev[np.argsort(np.abs(ev))]
    return np.abs(ev) / (2 * np.pi), -ev.real / np.abs(ev)


def matrix_pencil(y: np.ndarray, dt: float, order: int) -> np.ndarray:
    """Complex exponents s_k of y[n] = sum c_k exp(s_k n dt) (Hua & Sarkar matrix pencil)."""
    n = len(y)
    L = n // 3
    Y = np.array([y[i : i + L + 1] for i in range(n - L)])
    _, _, vh = np.linalg.svd(Y, full_matrices=False)
    V = vh[:order].conj().T
    z = np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:])
    return np.log(z.astype(complex)) / dt


def harmonic_peak(d: np.ndarray, col: str, lo: float, hi: float) -> tuple[float, float]:
    m = (d["speed_hz"] >= lo) & (d["speed_hz"] <= hi)
    i = int(np.argmax(d[col][m]))
    return float(d[col][m][i]), float(d["speed_hz"][m][i])
