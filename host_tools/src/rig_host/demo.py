"""The demo pipeline (`rig demo`, the body of `make demo`): three ramp-ups 0 -> 20 Hz in 25 s
(SMA springs at 30 degC and at 70 degC, steel springs), analysed and put beside the paper in
out/demo/report.html with the Fig. 7 envelopes and the peak table.

Where the runs come from (`--source`):
  sim   build/hil_plant_sim, the open-loop plant runner (prescribed speed and air temperature,
        as the paper's simulations): seconds, no CAN.
  sil   build/rig_sil, controller firmware + plant in one process, closed loop (the speed
        ramp and the chamber loops are the firmware's): seconds, no CAN.
  hil   the HIL rig over SocketCAN (scripts/hil/run --rig: host vcan or the VM), lockstep,
        one session per run, scenario scenarios/demo_ramp_<key>.toml.
  csv   existing CSVs <dir>/<key>.csv (key = sma30, sma70, steel) from any runner.
  cmd   any command per run, `--runner TEMPLATE`, e.g. the HIL harness running the scenarios
        scenarios/demo_ramp_<key>.toml; placeholders {key} {config} {temp_c} {scenario}
        {out} {root}. It must leave {out}.csv or {out}/run.lcmlog.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from rig_host import analysis, logio, progress, report, runmeta
from rig_host.errors import RigError
from rig_host.lcmtypes import repo_root


@dataclass(frozen=True)
class DemoRun:
    key: str
    config: str
    temp_c: float


DEMO_RUNS = (
    DemoRun("sma30", "sma", 30.0),
    DemoRun("sma70", "sma", 70.0),
    DemoRun("steel", "steel", 25.0),
)
SIM_TEMPLATE = (
    "{root}/build/hil_plant_sim --config {config} --temp-c {temp_c} "
    "--ramp-hz 0:20:25 --duration-s 25 --seed 1 --out {out}.csv"
)


SIL_TEMPLATE = (
    "{root}/build/rig_sil --config {config} --temp-c {temp_c} "
    "--at 0.5:chambers:{temp_c}:{temp_c} --at 1:run:20:0.8 --duration-s 27 "
    "--rate-hz 1000 --seed 1 --out {out}.csv"
)


HIL_TEMPLATE = (
    "{root}/scripts/hil/run --rig --quiet --run {out_rel} --config {config} "
    "--temp-degc {temp_c} --mode lockstep --scenario {scenario_rel} "
    "--bridge-max-rate-hz {bridge_max_rate_hz:g}"
)
# Already inside the rig environment (scripts/hil/run sets HIL_INSIDE): start the rig session
# directly, so `scripts/hil/run -- rig demo --source hil` boots the VM once for all three runs.
HIL_INSIDE_TEMPLATE = (
    "{root}/.venv/bin/python {root}/scripts/hil/rigsession.py --out out/{out_rel} "
    "--config {config} --temp-degc {temp_c} --mode lockstep --seed 1 --scenario {scenario_rel} "
    "--bridge-max-rate-hz {bridge_max_rate_hz:g}"
)
# The report needs the controller's telemetry (50 Hz) from the bridge, not the 1 kHz sensor
# and actuator frames (the plant's own PLANT_TRUTH and the CAN log have those): kernel filters
# keep the bridge's load, inside a TCG guest beside the rig's real-time nodes, small.
DEMO_BRIDGE_MAX_RATE_HZ = 100.0


def hil_template() -> str:
    return HIL_INSIDE_TEMPLATE if os.environ.get("HIL_INSIDE") else HIL_TEMPLATE


def _root() -> Path:
    root = repo_root()
    if root is None:
        raise RigError("rig demo needs the project checkout (build/, scenarios/)")
    return root


def produce(run: DemoRun, template: str, out_base: Path, log: TextIO, source: str = "cmd") -> Path:
    """Run one template command; return the CSV or LCM log it produced, with its sidecar
    (runmeta) saying what the run is."""
    root = _root()
    scenario = root / "scenarios" / f"demo_ramp_{run.key}.toml"
    out_abs = out_base if out_base.is_absolute() else root / out_base
    try:
        out_rel = out_abs.relative_to(root / "out")  # scripts/hil/run --run is under out/
    except ValueError:
        out_rel = out_abs
    try:
        cmd = template.format(
            key=run.key,
            config=run.config,
            temp_c=f"{run.temp_c:g}",
            scenario=scenario,
            scenario_rel=scenario.relative_to(root),
            out=out_base,
            out_rel=out_rel,
            root=root,
            bridge_max_rate_hz=DEMO_BRIDGE_MAX_RATE_HZ,
        )
    except (KeyError, IndexError, ValueError) as exc:
        raise RigError(f"--runner template {template!r}: bad placeholder {exc}") from None
    log.write(f"demo: {run.key}: {cmd}\n")
    log.flush()
    t0 = time.monotonic()
    try:
        proc = subprocess.run(shlex.split(cmd), cwd=root, capture_output=True, text=True)
    except FileNotFoundError as exc:
        raise RigError(
            f"demo: {run.key}: cannot run {exc.filename!r} (build it first: make)"
        ) from None
    if proc.returncode != 0:
        raise RigError(
            f"demo: {run.key}: command failed with status {proc.returncode}:\n"
            f"  {cmd}\n{(proc.stderr or proc.stdout).strip()[-2000:]}",
            exit_code=3,
        )
    log.write(f"demo: {run.key}: done in {time.monotonic() - t0:.1f} s\n")
    for cand in (Path(f"{out_base}.csv"), out_base / "run.lcmlog"):
        if cand.exists():
            runmeta.write(
                cand,
                runmeta.RunMeta(
                    config=run.config,
                    temp_degc=run.temp_c,
                    seed=1,
                    scenario=str(scenario.relative_to(root)),
                    kind="ramp",
                    source=source,
                    speed="prescribed" if source == "sim" else "controlled",
                    command=shlex.split(cmd),
                ),
            )
            return cand
    raise RigError(
        f"demo: {run.key}: the command left neither {out_base}.csv nor {out_base}/run.lcmlog",
        exit_code=3,
    )


def run_demo(
    source: str,
    out: Path,
    csv_dir: Path | None = None,
    runner: str | None = None,
    log: TextIO = sys.stderr,
) -> dict[str, object]:
    out.mkdir(parents=True, exist_ok=True)
    results: list[tuple[analysis.RunAnalysis, logio.RunData | None]] = []
    for r in progress.each(DEMO_RUNS, len(DEMO_RUNS), f"rig demo ({source})"):
        if source == "csv":
            if csv_dir is None:
                raise RigError("--source csv needs --csv-dir")
            path = csv_dir / f"{r.key}.csv"
            if not path.exists():
                raise RigError(
                    f"{path}: no such file (expected one CSV per run: "
                    f"{', '.join(d.key + '.csv' for d in DEMO_RUNS)})"
                )
        else:
            template = {"sim": SIM_TEMPLATE, "sil": SIL_TEMPLATE, "hil": hil_template()}.get(
                source, runner
            )
            if not template:
                raise RigError("--source cmd needs --runner TEMPLATE")
            path = produce(r, template, out / r.key, log, source)
        data = logio.load_run(path)
        side = runmeta.read(path)
        if side is not None:
            data.meta.update(side.analysis_meta())
        data.meta.setdefault("config", r.config)
        data.meta.setdefault("temp_c", f"{r.temp_c:g}")
        res = analysis.analyze(data, label=r.key, kind="ramp")
        for issue in res.issues:
            log.write(f"demo: {issue}\n")
        results.append((res, data))
    return report.write_comparison_report(
        results, out, title="Demo: ramp-ups 0→20 Hz in 25 s — SMA 30 °C, SMA 70 °C, steel"
    )
