"""Access to the generated LCM Python types (package `rig`, from lcm_types/*.lcm).

The types are generated at build time (`make lcm-types`) into build/gen/python/rig and never
committed. When this module finds them missing or older than the .lcm sources it runs the
same lcm-gen itself, so `rig` and the tests work straight from a checkout.

Search order for the generated package:
  1. $RIG_LCM_PYTHON (a directory that contains `rig/`), if set;
  2. <repo>/build/gen/python, where <repo> holds lcm_types/ next to host_tools/.
"""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from types import ModuleType
from typing import Any, Protocol

from rig_host.errors import RigError


class LcmMessage(Protocol):
    """What every lcm-gen Python class provides."""

    def encode(self) -> bytes: ...


def repo_root() -> Path | None:
    """The project checkout this package lives in (editable install), or None."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "lcm_types").is_dir() and (parent / "host_tools").is_dir():
            return parent
    return None


def _lcm_gen() -> str:
    venv_bin = Path(sys.executable).parent / "lcm-gen"
    if venv_bin.exists():
        return str(venv_bin)
    found = shutil.which("lcm-gen")
    if found is None:
        raise RigError(
            "lcm-gen not found (it comes with the `lcm` wheel): run scripts/bootstrap.sh"
        )
    return found


def _generate(sources: list[Path], out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="python.tmp", dir=out_dir.parent))
    try:
        cmd = [_lcm_gen(), "--python", "--ppath", str(tmp), *map(str, sources)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RigError(f"lcm-gen failed: {proc.stderr.strip() or proc.stdout.strip()}")
        target = out_dir / "rig"
        if target.exists():
            shutil.rmtree(target, ignore_errors=True)
        try:
            (tmp / "rig").rename(target)
        except OSError:
            if not (target / "__init__.py").exists():  # lost a race with `make`: fine if done
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _locate() -> Path:
    env = os.environ.get("RIG_LCM_PYTHON")
    if env:
        path = Path(env)
        if not (path / "rig" / "__init__.py").exists():
            raise RigError(f"RIG_LCM_PYTHON={env}: no generated package rig/ there")
        return path
    root = repo_root()
    if root is None:
        raise RigError("generated LCM types not found: set RIG_LCM_PYTHON or run `make lcm-types`")
    out = root / "build" / "gen" / "python"
    sources = sorted((root / "lcm_types").glob("*.lcm"))
    init = out / "rig" / "__init__.py"
    newest = max((s.stat().st_mtime for s in sources), default=0.0)
    if not init.exists() or init.stat().st_mtime < newest:
        _generate(sources, out)
    return out


_rig: ModuleType | None = None


def rig() -> ModuleType:
    """The generated package `rig` (imported once)."""
    global _rig
    if _rig is None:
        path = str(_locate())
        if path not in sys.path:
            sys.path.insert(0, path)
        _rig = importlib.import_module("rig")
    return _rig


TYPE_NAMES = (
    "plant_truth_t",
    "sensor_data_t",
    "actuator_cmd_t",
    "controller_status_t",
    "controller_telemetry_t",
    "host_command_t",
    "run_marker_t",
    "can_signals_t",
    "bridge_stats_t",
)


def by_fingerprint() -> dict[bytes, Any]:
    """Map of the 8-byte packed fingerprint that starts every encoded message -> class."""
    mod = rig()
    table: dict[bytes, Any] = {}
    for name in TYPE_NAMES:
        cls = getattr(mod, name)
        table[cls._get_packed_fingerprint()] = cls
    return table


def decode_any(data: bytes) -> Any | None:
    """Decode an LCM message of any `rig` type; None if its fingerprint is not one of ours.

    Raises ValueError (or struct.error) when the fingerprint is ours but the body is corrupt.
    """
    cls = by_fingerprint().get(bytes(data[:8]))
    if cls is None:
        return None
    return cls.decode(data)


def fields_of(msg: Any) -> list[str]:
    """The field names (slots) of a generated message, in declaration order."""
    return list(type(msg).__slots__)
