"""Run metadata sidecars: what a run is, written by whatever made it, read by the analysis.

Every run folder has `meta.json` and every run CSV `<name>.csv.meta.json` beside it:

    {"format": "rig-run-meta/1", "config": "sma", "temp_degc": 30.0, "seed": 1,
     "scenario": "scenarios/demo_ramp_sma30.toml", "kind": "ramp", "source": "sim",
     "speed": "prescribed", "mode": null, "command": [...], "created_utc": "...",
     "tools": {"rig-host": "0.1.0", "python-can": "4.6.1", ..., "checkout": "<git commit>"}}

`rig analyze` / `rig report` take configuration, temperature and kind from it (command-line
options win); they never guess them from a file name. A run without a sidecar is analysed
without the paper's reference values, and the analysis says so (`missing_warning`).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from rig_host.errors import RigError

FORMAT = "rig-run-meta/1"
CONFIGS = ("steel", "sma")  # the rig's spring configurations (hil_plant builtin sets)
KINDS = ("ramp", "sweep", "release", "constant")
SOURCES = ("sim", "sil", "hil", "csv", "cmd")
FOLDER_NAME = "meta.json"
SUFFIX = ".meta.json"


@dataclass
class RunMeta:
    config: str | None = None
    temp_degc: float | None = None  # [degC] chamber temperature of the run
    seed: int | None = None
    scenario: str | None = None
    kind: str | None = None
    source: str | None = None  # what produced it: sim (open loop), sil, hil, ...
    speed: str | None = None  # "prescribed" (open loop) or "controlled"
    mode: str | None = None  # HIL: lockstep / realtime
    command: list[str] = field(default_factory=list)
    created_utc: str = ""
    tools: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_config(self.config)
        if self.temp_degc is not None and not math.isfinite(self.temp_degc):
            raise RigError(f"temperature {self.temp_degc}: not a finite number")
        if self.kind is not None and self.kind not in KINDS:
            raise RigError(f"kind {self.kind!r}: not one of {', '.join(KINDS)}")

    def analysis_meta(self) -> dict[str, str]:
        """The entries logio.RunData.meta uses (strings, as CSV comments give them)."""
        out: dict[str, str] = {}
        for key in ("config", "kind", "source", "speed", "scenario", "mode"):
            v = getattr(self, key)
            if v:
                out[key] = str(v)
        if self.temp_degc is not None:
            out["temp_c"] = f"{self.temp_degc:g}"
        if self.seed is not None:
            out["seed"] = str(self.seed)
        return out


def check_config(config: str | None) -> None:
    if config is not None and config not in CONFIGS:
        raise RigError(f"configuration {config!r}: not one of {', '.join(CONFIGS)}")


def sidecar_path(run: str | Path) -> Path:
    """Where the sidecar of a run folder or run file is."""
    p = Path(run)
    if p.is_dir():
        return p / FOLDER_NAME
    if p.name == "run.lcmlog":  # a run folder's log: the folder's sidecar
        return p.parent / FOLDER_NAME
    return p.with_name(p.name + SUFFIX)


def tool_versions() -> dict[str, str]:
    from importlib import metadata

    out: dict[str, str] = {"python": sys.version.split()[0]}
    for name in ("rig-host", "python-can", "cantools", "lcm", "numpy"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    from rig_host.lcmtypes import repo_root

    root = repo_root()
    if root is not None:
        try:
            proc = subprocess.run(
                ["git", "-C", str(root), "describe", "--always", "--dirty"],
                capture_output=True,
                text=True,
                timeout=10,
            )
        except (OSError, subprocess.TimeoutExpired):
            proc = None
        if proc is not None and proc.returncode == 0:
            out["checkout"] = proc.stdout.strip()
    return out


def write(run: str | Path, meta: RunMeta) -> Path:
    """Write the sidecar of `run` (a folder or a file); fills in time and tool versions."""
    if not meta.created_utc:
        meta.created_utc = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    if not meta.tools:
        meta.tools = tool_versions()
    path = sidecar_path(run)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"format": FORMAT, **asdict(meta)}, indent=1) + "\n")
    except OSError as exc:
        raise RigError(f"{path}: cannot write the run's metadata: {exc.strerror}", 3) from None
    return path


def read(run: str | Path) -> RunMeta | None:
    """The sidecar of `run`, or None when it has none. A bad sidecar is an error."""
    path = sidecar_path(run)
    if not path.exists():
        return None
    try:
        raw = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise RigError(f"{path}: not a readable run metadata file ({exc})") from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise RigError(f"{path}: not a {FORMAT} file")
    known = set(RunMeta.__dataclass_fields__)
    try:
        return RunMeta(**{k: v for k, v in raw.items() if k in known})
    except TypeError as exc:
        raise RigError(f"{path}: {exc}") from None


def missing_warning(run: str | Path) -> str:
    return (
        f"{run}: no run metadata ({sidecar_path(run).name}): configuration and temperature "
        "unknown, so it is not compared with the paper; give --config and --temp-degc"
    )
