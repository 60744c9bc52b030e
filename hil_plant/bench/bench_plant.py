"""`make bench-plant`: speed of the C plant. Prints figures; it is not a test.

- physics steps per second and real-time factor (best of 3) for the open-loop scenario of
  the paper's simulations (prescribed 10 Hz, 30 degC) with steel, SMA and lumped linear
  springs, and for the full SMA model (motor, chambers with delay, noisy sensors);
- where the time goes: differences between those variants and, if valgrind is installed,
  an instruction profile by function (callgrind);
- peak resident memory of build/hil_plant_sim on a 25 s SMA ramp-up with CSV output;
- the speed ratio against hil_plant/bench/numpy_plant.py (plain NumPy, same equations,
  same RK4 step) on the same scenario, after checking both give the same state.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from numpy_plant import NumpyPlant, load_params  # noqa: E402

REAL_TIME_GOAL = 200.0


def c_time(bench: Path, config: str, scenario: str, sim_s: float) -> tuple[float, float, float]:
    """Best of 3: physics steps per CPU second, real-time factor per CPU second and per wall
    second (the wall figure suffers when other processes share the cores)."""
    best = (0.0, 0.0, 0.0)
    for _ in range(3):
        out = subprocess.run(
            [str(bench), "time", config, scenario, str(sim_s)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        steps, rt, rt_wall = float(out[0]), float(out[1]), float(out[3])
        if steps > best[0]:
            best = (steps, rt, rt_wall)
    return best


def peak_rss_kib(cmd: list[str]) -> tuple[int, float, str]:
    """Peak RSS [KiB] and wall time of one run. GNU time measures the program alone; the
    os.wait4 fallback also counts pages the forked Python child held before exec."""
    t0 = time.perf_counter()
    gnu_time = Path("/usr/bin/time")
    if gnu_time.exists():
        proc = subprocess.run(
            [str(gnu_time), "-f", "%M", *cmd], capture_output=True, text=True, check=True
        )
        return int(proc.stderr.strip().splitlines()[-1]), time.perf_counter() - t0, "GNU time"
    child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(child.pid, 0)
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode != 0:
        raise RuntimeError(f"{cmd[0]} exited {child.returncode}")
    return int(usage.ru_maxrss), time.perf_counter() - t0, "wait4, upper bound"


def instructions_per_step(bench: Path, config: str, scenario: str) -> float | None:
    """Instructions per physics step (callgrind; repeatable on a shared machine): the
    difference of a 0.4 s and a 0.2 s run over the 2000 steps between them (10 kHz)."""
    if shutil.which("valgrind") is None:
        return None
    counts = []
    for sim_s in ("0.2", "0.4"):
        err = subprocess.run(
            [
                *("valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null"),
                *(str(bench), "time", config, scenario, sim_s),
            ],
            capture_output=True,
            text=True,
            check=True,
        ).stderr
        m = re.search(r"Collected : (\d+)", err)
        if m is None:
            return None
        counts.append(int(m.group(1)))
    return (counts[1] - counts[0]) / 2000.0


def callgrind_profile(bench: Path) -> list[str]:
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        return ["(valgrind not installed: no instruction profile)"]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cg.out"
        subprocess.run(
            [
                *("valgrind", "--tool=callgrind", f"--callgrind-out-file={out}"),
                *(str(bench), "time", "sma", "open", "0.2"),
            ],
            capture_output=True,
            check=True,
        )
        text = subprocess.run(
            ["callgrind_annotate", "--inclusive=no", str(out)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    rows = []
    pat = re.compile(r"^\s*([\d,]+) \(\s*([\d.]+)%\)\s+(\S+)")
    for line in text.splitlines():
        m = pat.match(line)
        if m and "PROGRAM TOTALS" not in line:
            where = m.group(3).split("/")[-1].replace("[", "").split(" ")[0]
            rows.append(f"  {float(m.group(2)):5.1f} %  {where}")
        if len(rows) >= 10:
            break
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build", help="build folder with the binaries")
    ap.add_argument("--sim-s", type=float, default=5.0, help="simulated seconds per C timing")
    ap.add_argument("--numpy-ms", type=int, default=300, help="simulated ms for NumPy")
    args = ap.parse_args()
    build = Path(args.build)
    bench = build / "hil_plant_bench"
    sim = build / "hil_plant_sim"

    print("== hil_plant benchmark (one core; physics at 10 kHz, RK4)")
    res: dict[tuple[str, str], tuple[float, float, float]] = {}
    load = os.getloadavg()[0]
    print(f"  (per CPU second of one core; load average now {load:.1f} on {os.cpu_count()} CPUs)")
    for config, scenario in (
        ("linear", "open"),
        ("steel", "open"),
        ("sma", "open"),
        ("sma", "full"),
    ):
        res[(config, scenario)] = c_time(bench, config, scenario, args.sim_s)
        steps, rt, rt_wall = res[(config, scenario)]
        print(
            f"  {config:6s} {scenario:4s}: {steps / 1e6:6.3f} M physics steps/s, "
            f"{rt:6.1f} x real time ({rt_wall:.1f} x per wall second)"
        )
    full_rt = res[("sma", "full")][1]
    verdict = "meets" if full_rt >= REAL_TIME_GOAL else "BELOW"
    goal = f"{REAL_TIME_GOAL:.0f} x goal"
    print(f"  full SMA model: {full_rt:.1f} x real time ({verdict} the {goal})")

    print("== where the time goes (time per physics step, differences of the variants)")
    per = {k: 1e9 / v[0] for k, v in res.items()}
    lin, steel, sma, full = (per[(c, s)] for c, s in res)
    parts = [
        ("rotor dynamics, PMB, contact, thermal states, RK4", lin),
        ("exact four-spring geometry (eqs. 16-17)", steel - lin),
        ("SMA law (backbone, Bouc-Wen, T scheduling)", sma - steel),
        ("motor, chambers, delay line, sensors, noise", full - sma),
    ]
    for name, ns in parts:
        print(f"  {ns:7.1f} ns  {name}")
    ipc = [(c, s, instructions_per_step(bench, c, s)) for c, s in res]
    if all(n is not None for _, _, n in ipc):
        print("  instructions per physics step (callgrind): ", end="")
        print(", ".join(f"{c} {s} {n:.0f}" for c, s, n in ipc))
    print("  instruction profile of the SMA open-loop run (callgrind, self cost):")
    for row in callgrind_profile(bench):
        print(row)

    with tempfile.TemporaryDirectory() as tmp:
        csv = str(Path(tmp) / "ramp.csv")
        cmd = [str(sim), "--config", "sma", "--temp-degc", "30", "--ramp-hz", "0:20:25"]
        cmd += ["--duration-s", "25", "--out", csv]
        rss, wall, how = peak_rss_kib(cmd)
        size = Path(csv).stat().st_size
    print("== runner memory")
    print(
        f"  hil_plant_sim, SMA 30 degC ramp 0-20 Hz in 25 s, 1 kHz CSV ({size / 1e6:.1f} MB): "
        f"peak RSS {rss / 1024:.1f} MiB ({how}), {wall:.2f} s wall"
    )

    print("== C vs plain NumPy (same equations, same step; SMA 30 degC, 10 Hz open loop)")
    twin = HERE.parent / "configs" / "sma_rig.cfg"
    worst = 0.0
    for label, params_file in (("the paper's model", None), ("the rig's twin", twin)):
        p = load_params(sim, "sma", params_file)
        npl = NumpyPlant(p, 30.0, 10.0)
        n = round(args.numpy_ms * 1e-3 / npl.dt)
        t0 = time.perf_counter()
        for _ in range(n):
            npl.step()
        np_rate = n / (time.perf_counter() - t0)
        config = "sma" if params_file is None else f"sma:{params_file}"
        out = subprocess.run(
            [str(bench), "state", config, "30", "10", str(args.numpy_ms)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        c_state = np.array([float(v) for v in out])
        np_state = np.concatenate([npl.x[:8], npl.x[10:18]])
        scale = np.maximum(np.abs(c_state), 1e-12)
        agree = float(np.max(np.abs(c_state - np_state) / scale))
        worst = max(worst, agree)
        print(f"  {label}: state after {args.numpy_ms} ms agrees to {agree:.1e} (largest relative")
        print("    difference)")
        if params_file is None:
            c_rate = res[("sma", "open")][0]
            print(f"  NumPy: {np_rate:,.0f} physics steps/s ({np_rate * 1e-4:.3f} x real time)")
            print(f"  C:     {c_rate:,.0f} physics steps/s")
            print(f"  speed ratio C / NumPy: {c_rate / np_rate:,.0f} x")
    if worst > 1e-6:
        print("  WARNING: the NumPy reference and the C plant disagree")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
