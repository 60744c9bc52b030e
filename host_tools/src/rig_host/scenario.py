"""Scenario files: TOML, a list of steps turned into timed host commands.

Format (scenarios/README.md has the full reference and examples):

    name = "Ramp-up 0-20 Hz in 25 s, SMA springs at 30 degC"
    [rig]                      # copied into the run's metadata (RUN_START marker)
    config = "sma"             # steel | sma
    temp_c = 30

    [[step]]
    kind = "setpoint"          # chamber set-points; both given, or `degc` for both
    a_degc = 30.0
    b_degc = 30.0
    [[step]]
    kind = "dwell"             # wait
    duration_s = 60
    [[step]]
    kind = "ramp"              # constant acceleration to to_hz; lasts |dF| / rate_hz_s
    to_hz = 20.0
    rate_hz_s = 0.8
    [[step]]
    kind = "sweep"             # stepped steady-state sweep, up then down if both listed
    from_hz = 5.0
    to_hz = 15.0
    step_hz = 0.1
    dwell_s = 6.0
    directions = ["up", "down"]
    [[step]]
    kind = "release"           # release test (plant-side; CMD_RELEASE)
    alpha_deg = 0.5
    duration_s = 10
    [[step]]
    kind = "fault"             # plant fault injection from now on (hil_plant/README.md)
    spec = "encoder_stuck,duration_s=2"
    [[step]]
    kind = "clear_faults"      # or "stop", "hold"

Errors name the file, the line of the offending step (or TOML syntax error) and the field.
"""

from __future__ import annotations

import math
import re
import subprocess
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rig_host.dbc_enums import bound
from rig_host.errors import RigError
from rig_host.lcmtypes import repo_root

# The frames' ranges (firmware/rig.dbc), the same the firmware checks: a target above the
# highest the controller accepts is refused here, not silently by the controller.
SPEED_MAX_HZ = bound("HOST_CMD", "TargetSpeed").maximum
RAMP_MAX_HZ_S = bound("HOST_CMD", "RampRate").maximum
SETPOINT_RANGE_DEGC = (
    bound("HOST_SETPOINT", "TrefA").minimum,
    bound("HOST_SETPOINT", "TrefA").maximum,
)
SWEEP_RATE_HZ_S = 1.0  # speed change between sweep steps [Hz/s]
RAMP_RESOLUTION_HZ_S = 1e-3  # HOST_CMD.RampRate resolution: the smallest rate the wire carries
MAX_DIRECTIONS = 16  # entries of a sweep's `directions`
MAX_COMMANDS = 100_000  # host commands of one scenario (a sweep makes one per speed)
MAX_FILE_BYTES = 1 << 20  # scenario files are small; a larger one is not a scenario


@dataclass
class Command:
    """One host command at scenario time t_s (fields as in rig.host_command_t)."""

    t_s: float
    command: str  # run | set_speed | setpoint | hold | stop | clear_faults | release
    args: dict[str, float | bool] = field(default_factory=dict)
    segment: int = -1
    label: str = ""


@dataclass
class Segment:
    index: int
    kind: str
    t_start_s: float
    duration_s: float
    detail: dict[str, Any]


@dataclass
class Scenario:
    path: Path
    name: str
    rig: dict[str, Any]
    commands: list[Command]
    segments: list[Segment]

    @property
    def duration_s(self) -> float:
        ends = [s.t_start_s + s.duration_s for s in self.segments]
        return max([0.0, *ends])


KINDS = {"setpoint", "dwell", "ramp", "sweep", "release", "stop", "hold", "clear_faults", "fault"}
FIELDS: dict[str, set[str]] = {
    "setpoint": {"a_degc", "b_degc", "degc", "a_enable", "b_enable"},
    "dwell": {"duration_s"},
    "ramp": {"to_hz", "rate_hz_s", "duration_s"},
    "sweep": {"from_hz", "to_hz", "step_hz", "dwell_s", "directions", "rate_hz_s"},
    "release": {"alpha_deg", "duration_s"},
    "stop": {"duration_s"},
    "hold": {"duration_s"},
    "clear_faults": set(),
    "fault": {"spec"},
}


class _Where:
    """Line numbers of each [[step]] and of `key =` lines within it (tomllib has none)."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.lines = text.splitlines()
        self.steps = [
            i + 1 for i, ln in enumerate(self.lines) if re.match(r"\s*\[\[\s*step\s*\]\]", ln)
        ]

    def step_line(self, k: int) -> int:
        return self.steps[k] if k < len(self.steps) else 1

    def field_line(self, k: int, key: str) -> int:
        start = self.step_line(k)
        end = self.steps[k + 1] if k + 1 < len(self.steps) else len(self.lines) + 1
        for i in range(start, end):
            if re.match(rf"\s*{re.escape(key)}\s*=", self.lines[i - 1]):
                return i
        return start

    def error(self, k: int, key: str | None, msg: str) -> RigError:
        line = self.field_line(k, key) if key else self.step_line(k)
        what = f"step {k + 1}" + (f", field {key!r}" if key else "")
        return RigError(f"{self.path}:{line}: {what}: {msg}")


def _num(
    where: _Where,
    k: int,
    step: dict[str, Any],
    key: str,
    lo: float,
    hi: float,
    default: float | None = None,
) -> float:
    if key not in step:
        if default is not None:
            return default
        raise where.error(k, None, f"missing field {key!r}")
    v = step[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
        raise where.error(k, key, f"must be a number, got {v!r}")
    if not lo <= float(v) <= hi:
        raise where.error(k, key, f"{v} outside {lo:g}..{hi:g}")
    return float(v)


def check_fault_spec(where: _Where, k: int, step: dict[str, Any]) -> str:
    """A `fault` step's spec, checked by the plant library's own parser (build/hil_plant_sim
    --check-fault: one grammar for the runners, LCM and scenarios); its canonical form. The
    step's time is the onset, so the spec may not name a start_s."""
    spec = step.get("spec")
    if not isinstance(spec, str) or not spec.strip():
        raise where.error(
            k, "spec" if "spec" in step else None, 'needs spec = "KIND[,key=value...]"'
        )
    if re.search(r"(^|,)\s*start_s\s*=", spec):
        raise where.error(k, "spec", "start_s is the step's time; leave it out of the spec")
    root = repo_root()
    exe = root / "build" / "hil_plant_sim" if root is not None else None
    if exe is None or not exe.exists():
        raise where.error(k, "spec", f"cannot check the fault: {exe} not built (make all)")
    proc = subprocess.run(
        [str(exe), "--check-fault", spec], capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        msg = proc.stderr.strip().removeprefix("hil_plant_sim: --check-fault: ")
        raise where.error(k, "spec", msg or f"hil_plant_sim exit status {proc.returncode}")
    return proc.stdout.strip()


RIG_CONFIGS = ("steel", "sma")
RIG_TEMP_RANGE_DEGC = (-20.0, 120.0)


def _check_rig(p: Path, rig: dict[str, Any]) -> None:
    """[rig] goes into the run's metadata: its known fields must be what readers expect."""
    if "config" in rig and rig["config"] not in RIG_CONFIGS:
        raise RigError(f"{p}: [rig] config must be steel or sma, got {rig['config']!r:.60}")
    if "temp_c" in rig:
        v = rig["temp_c"]
        lo, hi = RIG_TEMP_RANGE_DEGC
        if isinstance(v, bool) or not isinstance(v, int | float) or not lo <= v <= hi:
            raise RigError(f"{p}: [rig] temp_c must be a number in {lo:g}..{hi:g}, got {v!r:.60}")


def _bool(where: _Where, k: int, step: dict[str, Any], key: str, default: bool) -> bool:
    v = step.get(key, default)
    if not isinstance(v, bool):
        raise where.error(k, key, f"must be true or false, got {v!r}")
    return v


def load(path: str | Path) -> Scenario:
    p = Path(path)
    try:
        if p.stat().st_size > MAX_FILE_BYTES:
            raise RigError(f"{p}: larger than {MAX_FILE_BYTES} bytes: not a scenario file")
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise RigError(f"{p}: no such scenario file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RigError(f"{p}: cannot read: {exc}") from None
    return loads(p, text)


def loads(p: Path, text: str) -> Scenario:
    """Parse scenario text (p names it in messages)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        line = f"{m.group(1)}:" if m else ""
        raise RigError(f"{p}:{line} TOML syntax error: {exc}") from None
    except RecursionError:
        raise RigError(f"{p}: TOML nested too deeply (not a scenario file)") from None
    return parse(p, text, doc)


def parse(p: Path, text: str, doc: dict[str, Any]) -> Scenario:
    where = _Where(p, text)
    unknown = set(doc) - {"name", "rig", "step", "description"}
    if unknown:
        raise RigError(f"{p}:1: unknown top-level key(s): {', '.join(sorted(unknown))}")
    steps = doc.get("step")
    if not isinstance(steps, list) or not steps:
        raise RigError(f"{p}:1: no [[step]] entries")
    rig = doc.get("rig", {})
    if not isinstance(rig, dict):
        raise RigError(f"{p}:1: [rig] must be a table")
    _check_rig(p, rig)
    name = doc.get("name", p.stem)
    if not isinstance(name, str):
        raise RigError(f"{p}:1: name must be a string, got {name!r:.60}")
    cmds: list[Command] = []
    segs: list[Segment] = []
    t = 0.0
    speed = 0.0
    running = False
    for k, step in enumerate(steps):
        if not isinstance(step, dict):
            raise where.error(k, None, f"a step must be a [[step]] table, got {step!r:.60}")
        kind = step.get("kind")
        if not isinstance(kind, str) or kind not in KINDS:
            raise where.error(
                k,
                "kind" if "kind" in step else None,
                f"kind must be one of {', '.join(sorted(KINDS))}, got {kind!r:.60}",
            )
        extra = set(step) - FIELDS[kind] - {"kind", "label"}
        if extra:
            key = sorted(extra)[0]
            raise where.error(
                k,
                key,
                f"not a field of a {kind!r} step "
                f"(allowed: {', '.join(sorted(FIELDS[kind])) or 'none'})",
            )
        label = step.get("label", kind)
        if not isinstance(label, str):
            raise where.error(k, "label", f"must be a string, got {label!r:.60}")
        t0 = t
        detail: dict[str, Any] = {"kind": kind}
        if kind == "setpoint":
            lo, hi = SETPOINT_RANGE_DEGC
            both = step.get("degc")
            a = _num(
                where,
                k,
                step,
                "a_degc",
                lo,
                hi,
                default=None if both is None else _num(where, k, step, "degc", lo, hi),
            )
            b = _num(where, k, step, "b_degc", lo, hi, default=a if both is not None else None)
            args: dict[str, float | bool] = {
                "chamber_a_setpoint_degc": a,
                "chamber_b_setpoint_degc": b,
                "chamber_a_enable": _bool(where, k, step, "a_enable", True),
                "chamber_b_enable": _bool(where, k, step, "b_enable", True),
            }
            cmds.append(Command(t, "setpoint", args, k, label))
            detail.update(a_degc=a, b_degc=b)
        elif kind == "dwell":
            t += _num(where, k, step, "duration_s", 0.0, 1e6)
        elif kind == "ramp":
            to = _num(where, k, step, "to_hz", 0.0, SPEED_MAX_HZ)
            if "rate_hz_s" in step and "duration_s" in step:
                raise where.error(k, "duration_s", "give rate_hz_s or duration_s, not both")
            if "rate_hz_s" in step:
                rate = _num(where, k, step, "rate_hz_s", RAMP_RESOLUTION_HZ_S, RAMP_MAX_HZ_S)
                ramp_s = abs(to - speed) / rate
            elif "duration_s" in step:
                ramp_s = _num(where, k, step, "duration_s", 1e-3, 1e6)
                rate = abs(to - speed) / ramp_s
                if rate > RAMP_MAX_HZ_S:
                    raise where.error(k, "duration_s", f"needs {rate:.2f} Hz/s > {RAMP_MAX_HZ_S}")
                # a ramp to the current speed (or slower than the wire resolves) still sends a
                # valid rate: the firmware refuses RUN / SET_SPEED with rate 0; the speed is
                # reached within duration_s and held for the rest of it
                rate = max(rate, RAMP_RESOLUTION_HZ_S)
            else:
                raise where.error(k, None, "give rate_hz_s or duration_s")
            cmds.append(
                Command(
                    t,
                    "set_speed" if running else "run",
                    {"target_speed_hz": to, "ramp_rate_hz_s": rate},
                    k,
                    label,
                )
            )
            running = True
            t += ramp_s
            detail.update(from_hz=speed, to_hz=to, rate_hz_s=rate)
            speed = to
        elif kind == "sweep":
            f0 = _num(where, k, step, "from_hz", 0.0, SPEED_MAX_HZ)
            f1 = _num(where, k, step, "to_hz", 0.0, SPEED_MAX_HZ)
            df = _num(where, k, step, "step_hz", 1e-3, SPEED_MAX_HZ)
            dwell = _num(where, k, step, "dwell_s", 0.1, 1e5)
            rate = _num(where, k, step, "rate_hz_s", 1e-3, RAMP_MAX_HZ_S, SWEEP_RATE_HZ_S)
            dirs = step.get("directions", ["up"])
            if (
                not isinstance(dirs, list)
                or not 1 <= len(dirs) <= MAX_DIRECTIONS
                or any(d not in ("up", "down") for d in dirs)
            ):
                raise where.error(
                    k,
                    "directions",
                    f'must be a list of 1..{MAX_DIRECTIONS} "up"/"down", got {dirs!r:.60}',
                )
            lo_f, hi_f = min(f0, f1), max(f0, f1)
            n = math.floor((hi_f - lo_f) / df + 1e-9)
            if len(cmds) + (n + 1) * len(dirs) > MAX_COMMANDS:
                raise where.error(
                    k, "step_hz", f"the scenario would send more than {MAX_COMMANDS} commands"
                )
            grid = [lo_f + i * df for i in range(n + 1)]
            for d in dirs:
                for f in grid if d == "up" else grid[::-1]:
                    cmds.append(
                        Command(
                            t,
                            "set_speed" if running else "run",
                            {"target_speed_hz": round(f, 6), "ramp_rate_hz_s": rate},
                            k,
                            f"{label} {d}",
                        )
                    )
                    running = True
                    t += abs(f - speed) / rate + dwell
                    speed = f
            detail.update(from_hz=f0, to_hz=f1, step_hz=df, dwell_s=dwell, directions=dirs)
        elif kind == "release":
            a = _num(where, k, step, "alpha_deg", -5.0, 5.0)
            cmds.append(Command(t, "release", {"release_alpha_rad": math.radians(a)}, k, label))
            t += _num(where, k, step, "duration_s", 0.1, 1e5)
            detail.update(alpha_deg=a)
        elif kind in ("stop", "hold"):
            cmds.append(Command(t, kind, {}, k, label))
            if kind == "stop":
                running, speed = False, 0.0
            t += _num(where, k, step, "duration_s", 0.0, 1e6, default=0.0)
        elif kind == "clear_faults":
            cmds.append(Command(t, "clear_faults", {}, k, label))
        elif kind == "fault":
            spec = check_fault_spec(where, k, step)
            cmds.append(Command(t, "fault", {"spec": spec}, k, label))
            detail.update(spec=spec)
        segs.append(Segment(k, kind, t0, t - t0, detail))
    return Scenario(p, name, dict(rig), cmds, segs)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        f = float(v)
        if not math.isfinite(f):
            raise RigError(f"scenario value {v!r} is not finite")
        return repr(v) if isinstance(v, int) else repr(f)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise RigError(f"scenario value {v!r:.60} has no TOML form here")


def dumps(name: str, rig: dict[str, Any], steps: list[dict[str, Any]]) -> str:
    """The scenario file text of (name, [rig], [[step]] tables): what `load` reads back to the
    same document."""
    lines = [f"name = {_toml_value(name)}"]
    if rig:
        lines += ["", "[rig]"] + [f"{k} = {_toml_value(v)}" for k, v in rig.items()]
    for step in steps:
        lines += ["", "[[step]]"] + [f"{k} = {_toml_value(v)}" for k, v in step.items()]
    return "\n".join(lines) + "\n"
