"""The demo pipeline (`rig demo`, the body of `make demo`): three ramp-ups 0 -> 20 Hz in 25 s
(SMA springs at 30 degC and at 70 degC, steel springs), analysed and put beside the paper in
out/demo/report.html with the Fig. 7 envelopes and the peak table.

Where the runs come from (`--source`):
  sim   build/hil_plant_sim, the open-loop plant runner (prescribed speed and air temperature,
        as the paper's simulations): seconds, no CAN.
  sil   build/rig_sil, controller firmware + plant in one process, closed loop (the speed
        ramp and the chamber loops are the firmware's): seconds, no CAN.
  hil   the HIL rig over SocketCAN (rig_host.hil: host vcan or the VM), lockstep, one
        session per run (scenario scenarios/demo_ramp_<key>.toml), all three in one VM boot;
        files in <out>/<key>/ (can.log, run.lcmlog, node logs), the VM's in <out>/rig/.
  csv   existing CSVs <dir>/<key>.csv (key = sma30, sma70, steel) from any runner.
  cmd   any command per run, `--runner TEMPLATE`; placeholders {key} {config} {temp_c}
        {scenario} {scenario_rel} {out} {out_rel} {root} {params}. It must leave {out}.csv
        or {out}/run.lcmlog.

The plant (`--params FILE`, repeatable): plant configuration files on top of the builtin
sets, e.g. the rig's twin hil_plant/configs/{sma,steel}_rig.cfg (docs/TWIN.md). Each file's
`base = steel|sma` line says which runs it is for; sim and sil pass it as `--params FILE`,
hil gives it to the plant node as `--params FILE` too, cmd as {params} (empty without one).
"""

from __future__ import annotations

import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from rig_host import analysis, logio, progress, report, runmeta
from rig_host.errors import RigError
from rig_host.hil.session import SessionSpec, run_sessions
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
# The report needs the controller's telemetry (50 Hz) from the bridge, not the 1 kHz sensor
# and actuator frames (the plant's own PLANT_TRUTH and the CAN log have those): kernel filters
# keep the bridge's load, inside a TCG guest beside the rig's real-time nodes, small.
DEMO_BRIDGE_MAX_RATE_HZ = 100.0


def _root() -> Path:
    root = repo_root()
    if root is None:
        raise RigError("rig demo needs the project checkout (build/, scenarios/)")
    return root


def params_by_config(paths: list[Path]) -> dict[str, Path]:
    """Plant configuration files by the builtin set their `base =` line names."""
    out: dict[str, Path] = {}
    for path in paths:
        try:
            text = path.read_text()
        except OSError as exc:
            raise RigError(f"--params {path}: cannot read ({exc.strerror})") from None
        bases = []
        for raw in text.splitlines():
            key, sep, value = raw.split("#", 1)[0].partition("=")
            if sep and key.strip() == "base":
                bases.append(value.strip())
        if len(bases) != 1 or bases[0] not in ("sma", "steel"):
            raise RigError(
                f"--params {path}: needs one 'base = sma' or 'base = steel' line (which runs "
                "it is for)"
            )
        if bases[0] in out:
            raise RigError(f"--params: two files for {bases[0]}: {out[bases[0]]} and {path}")
        out[bases[0]] = path.resolve()
    return out


def _params_args(run: DemoRun, params: dict[str, Path] | None) -> list[str]:
    p = (params or {}).get(run.config)
    return ["--params", str(p)] if p else []


def sim_argv(
    run: DemoRun, root: Path, out: Path, params: dict[str, Path] | None = None
) -> list[str]:
    """build/hil_plant_sim: the paper's open-loop ramp (prescribed speed and air)."""
    return [
        str(root / "build" / "hil_plant_sim"),
        *("--config", run.config, "--temp-degc", f"{run.temp_c:g}"),
        *_params_args(run, params),
        *("--ramp-hz", "0:20:25", "--duration-s", "25", "--seed", "1"),
        *("--out", f"{out}.csv"),
    ]


def sil_argv(
    run: DemoRun, root: Path, out: Path, params: dict[str, Path] | None = None
) -> list[str]:
    """build/rig_sil: the firmware's own ramp and chamber loops, closed loop."""
    t = f"{run.temp_c:g}"
    return [
        str(root / "build" / "rig_sil"),
        *("--config", run.config, "--temp-degc", t),
        *_params_args(run, params),
        *("--at", f"0.5:chambers:{t}:{t}", "--at", "1:run:20:0.8"),
        *("--duration-s", "27", "--rate-hz", "1000", "--seed", "1", "--out", f"{out}.csv"),
    ]


def hil_spec(run: DemoRun, out: Path, params: dict[str, Path] | None = None) -> SessionSpec:
    """One lockstep session over SocketCAN with the run's scenario file."""
    p = (params or {}).get(run.config)
    return SessionSpec(
        out_dir=str(out),
        config=run.config,
        params=str(p) if p else None,
        mode="lockstep",
        seed=1,
        temp_degc=run.temp_c,
        scenario=f"scenarios/demo_ramp_{run.key}.toml",
        bridge_max_rate_hz=DEMO_BRIDGE_MAX_RATE_HZ,
    )


def _template_argv(
    run: DemoRun, template: str, root: Path, out: Path, params: dict[str, Path] | None = None
) -> list[str]:
    """`--source cmd`: the user's command template for one run."""
    scenario = root / "scenarios" / f"demo_ramp_{run.key}.toml"
    try:
        out_rel = out.relative_to(root / "out")
    except ValueError:
        out_rel = out
    try:
        cmd = template.format(
            key=run.key,
            config=run.config,
            temp_c=f"{run.temp_c:g}",
            scenario=scenario,
            scenario_rel=scenario.relative_to(root),
            out=out,
            out_rel=out_rel,
            root=root,
            params=(params or {}).get(run.config, ""),
        )
    except (KeyError, IndexError, ValueError) as exc:
        raise RigError(f"--runner template {template!r}: bad placeholder {exc}") from None
    return shlex.split(cmd)


def _produced(run: DemoRun, out_base: Path, source: str, command: list[str]) -> Path:
    """The CSV or LCM log a run left, with its sidecar (runmeta) saying what the run is."""
    root = _root()
    scenario = root / "scenarios" / f"demo_ramp_{run.key}.toml"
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
                    command=command,
                ),
            )
            return cand
    raise RigError(
        f"demo: {run.key}: the run left neither {out_base}.csv nor {out_base}/run.lcmlog",
        exit_code=3,
    )


def produce(run: DemoRun, argv: list[str], out_base: Path, log: TextIO, source: str) -> Path:
    """Run one program; return the CSV or LCM log it produced."""
    root = _root()
    log.write(f"demo: {run.key}: {shlex.join(argv)}\n")
    log.flush()
    t0 = time.monotonic()
    try:
        proc = subprocess.run(argv, cwd=root, capture_output=True, text=True)
    except FileNotFoundError as exc:
        raise RigError(
            f"demo: {run.key}: cannot run {exc.filename!r} (build it first: make)"
        ) from None
    if proc.returncode != 0:
        raise RigError(
            f"demo: {run.key}: command failed with status {proc.returncode}:\n"
            f"  {shlex.join(argv)}\n{(proc.stderr or proc.stdout).strip()[-2000:]}",
            exit_code=3,
        )
    log.write(f"demo: {run.key}: done in {time.monotonic() - t0:.1f} s\n")
    return _produced(run, out_base, source, argv)


def produce_hil(out: Path, log: TextIO, params: dict[str, Path] | None = None) -> dict[str, Path]:
    """Every demo run as a HIL session, all in one rig environment (one VM boot)."""
    root = _root()
    out_abs = out if out.is_absolute() else root / out
    specs = [hil_spec(r, out_abs / r.key, params) for r in DEMO_RUNS]
    log.write(f"demo: {len(specs)} HIL sessions, files in {out_abs}/<run>/\n")
    log.flush()
    t0 = time.monotonic()
    statuses = run_sessions(specs, run_dir=out_abs / "rig")
    paths: dict[str, Path] = {}
    for i, r in enumerate(DEMO_RUNS):
        status = statuses[i] if i < len(statuses) else None
        if status != 0:
            what = "did not run" if status is None else f"ended with status {status}"
            raise RigError(
                f"demo: {r.key}: HIL session {what}; logs in {out_abs / r.key}/", exit_code=3
            )
        paths[r.key] = _produced(r, out_abs / r.key, "hil", [])
    log.write(f"demo: HIL sessions done in {time.monotonic() - t0:.1f} s\n")
    return paths


def run_demo(
    source: str,
    out: Path,
    csv_dir: Path | None = None,
    runner: str | None = None,
    log: TextIO = sys.stderr,
    params: list[Path] | None = None,
) -> dict[str, object]:
    plant = params_by_config(params or [])
    if plant and source == "csv":
        raise RigError("--params: the runs of --source csv exist already (no plant to set)")
    out.mkdir(parents=True, exist_ok=True)
    results: list[tuple[analysis.RunAnalysis, logio.RunData | None]] = []
    hil_paths = produce_hil(out, log, plant) if source == "hil" else {}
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
        elif source == "hil":
            path = hil_paths[r.key]
        elif source in ("sim", "sil"):
            argv = (sim_argv if source == "sim" else sil_argv)(r, _root(), out / r.key, plant)
            path = produce(r, argv, out / r.key, log, source)
        else:
            if not runner:
                raise RigError("--source cmd needs --runner TEMPLATE")
            argv = _template_argv(r, runner, _root(), out / r.key, plant)
            path = produce(r, argv, out / r.key, log, source)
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
    plant_note = (
        " (plant: " + ", ".join(f"{c} {p.name}" for c, p in sorted(plant.items())) + ")"
        if plant
        else ""
    )
    return report.write_comparison_report(
        results,
        out,
        title="Demo: ramp-ups 0→20 Hz in 25 s — SMA 30 °C, SMA 70 °C, steel" + plant_note,
    )
