"""The protocol's enumerations (Python enums) and signal ranges, generated from the DBC.

`make` writes them (rig_host.dbcgen) to build/gen/python/rig_dbc_enums.py, next to the
generated LCM package; when this module finds that file missing or older than
firmware/rig.dbc it generates it itself, so `rig` and the tests work straight from a checkout.
Names: see rig_host.dbcgen (``CTRL_STATE`` -> `CtrlState`, the bit table ``CTRL_F_BIT`` ->
the flag `CtrlFBit`, whose members are masks).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from enum import IntEnum, IntFlag
from pathlib import Path
from types import ModuleType

from rig_host import dbcgen
from rig_host.errors import RigError
from rig_host.lcmtypes import repo_root

MODULE = "rig_dbc_enums"


def _load() -> ModuleType:
    root = repo_root()
    if root is None:  # an installed rig-host: its build generated the module into the wheel
        try:
            return importlib.import_module(MODULE)
        except ImportError:
            raise RigError(f"{MODULE} not installed: reinstall rig-host") from None
    dbc = root / "firmware" / "rig.dbc"
    out = root / "build" / "gen" / "python" / f"{MODULE}.py"
    gen_src = Path(dbcgen.__file__)
    newest = max(dbc.stat().st_mtime, gen_src.stat().st_mtime)
    if not out.exists() or out.stat().st_mtime < newest:
        try:
            dbcgen.generate(dbc, None, out, [])
        except dbcgen.GenError as exc:
            raise RigError(f"{dbc}: {exc}") from None
    spec = importlib.util.spec_from_file_location(MODULE, out)
    if spec is None or spec.loader is None:
        raise RigError(f"{out}: cannot load the generated enumerations")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[MODULE] = mod
    spec.loader.exec_module(mod)
    return mod


_mod = _load()

CtrlState: type[IntEnum] = _mod.CtrlState
"""HOST_CMD/CTRL_STATUS supervisor states (value table CTRL_STATE)."""
CtrlReq: type[IntEnum] = _mod.CtrlReq
"""HOST_CMD.Request values (value table CTRL_REQ)."""
CtrlFBit: type[IntFlag] = _mod.CtrlFBit
"""CTRL_STATUS.Faults bit masks (value table CTRL_F_BIT)."""
Tsched: type[IntEnum] = _mod.Tsched
TschedOp: type[IntEnum] = _mod.TschedOp
TschedE: type[IntEnum] = _mod.TschedE


def state_name(value: int) -> str:
    """The DBC name of a supervisor state, or ``"?<value>"``."""
    try:
        return CtrlState(value).name
    except ValueError:
        return f"?{value}"


def fault_names(bits: int) -> list[str]:
    """The DBC names of the fault bits set in `bits`, lowest bit first (an unnamed bit n
    appears as ``"BIT<n>"``)."""
    named = {int(f): str(f.name) for f in CtrlFBit}
    return [named.get(1 << n, f"BIT{n}") for n in range(32) if bits >> n & 1]


Bound = dbcgen.Bound


def bound(message: str, signal: str) -> Bound:
    """The DBC range of `message`.`signal`; KeyError names the signal if there is none."""
    try:
        fields = _mod.BOUNDS[(message, signal)]
    except KeyError:
        raise KeyError(f"{message}.{signal}: no such DBC signal") from None
    return Bound(message, signal, *fields)
