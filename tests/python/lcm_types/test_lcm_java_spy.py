"""lcm-spy decodes the rig's logs: the Java classes in build/lcm_types/rig_lcm_types.jar read a
log written by the Python tooling (lcm.EventLog) field for field.

The log holds two messages of every type in lcm_types/ (values from a seeded generator over
each type's fields, so a type added later is covered too), liblcm's LCM_SELF_TEST message,
one event with a foreign fingerprint and one of our types with a cut-off body.
`scripts/lcm-spy --check` decodes it in a JVM the way lcm-spy does (lcm.spy.LCMTypeDatabase:
fingerprint lookup over the classpath, the DataInput constructor) with lcm-spy's own
classpath plus our jar, and prints JSON.
"""

from __future__ import annotations

import json
import math
import os
import random
import shutil
import struct
import subprocess
from pathlib import Path
from typing import Any

import lcm
import pytest
from rig_host import lcmtypes

ROOT = Path(__file__).resolve().parents[3]
JAR = ROOT / "build" / "lcm_types" / "rig_lcm_types.jar"
CHECK = ROOT / "build" / "lcm_types" / "check" / "LogDecodeCheck.class"
LAUNCHER = ROOT / "scripts" / "lcm-spy"
SOURCES = sorted((ROOT / "lcm_types").glob("*.lcm"))

CHANNELS = {
    "plant_truth_t": "PLANT_TRUTH",
    "sensor_data_t": "SENSORS",
    "actuator_cmd_t": "ACTUATORS",
    "controller_status_t": "CTRL_STATUS",
    "controller_telemetry_t": "CTRL_TELEMETRY",
    "host_command_t": "HOST_CMD",
    "run_marker_t": "RUN_MARKER",
    "can_signals_t": "CAN.SPEED_FB",
    "bridge_stats_t": "BRIDGE_STATS",
    "plant_fault_t": "PLANT_FAULT",
}
INT_BITS = {"int8_t": 8, "int16_t": 16, "int32_t": 32, "int64_t": 64}
SPECIAL_DOUBLES = (0.0, -0.0, 5e-324, -1.7976931348623157e308, math.inf, -math.inf, math.nan)
TEXTS = ('{"setpoint_degc": 70.0, "rate": [1, 2]}', 'quote " backslash \\ tab \t', "30 °C, \u03b1")


def _scalar(rng: random.Random, typename: str) -> Any:
    if typename in INT_BITS:
        bits = INT_BITS[typename]
        return rng.randint(-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
    if typename == "double":
        if rng.random() < 0.2:
            return rng.choice(SPECIAL_DOUBLES)
        return rng.uniform(-1.0, 1.0) * 10.0 ** rng.randint(-9, 6)
    if typename == "boolean":
        return rng.random() < 0.5
    if typename == "string":
        return rng.choice((*TEXTS, "", f"run-{rng.randint(0, 999)}"))
    raise AssertionError(f"LCM type {typename!r}: teach this test (and LogDecodeCheck) about it")


def fill(cls: Any, rng: random.Random) -> Any:
    """An instance of the lcm-gen Python class `cls` with every field set from `rng`."""
    msg = cls()
    fields = list(zip(cls.__slots__, cls.__typenames__, cls.__dimensions__, strict=True))
    sizes: dict[str, int] = {}
    for _, _, dims in fields:
        for d in dims or ():
            if isinstance(d, str):
                sizes.setdefault(d, rng.randint(1, 4))
    for name, typename, dims in fields:
        if name in sizes:
            setattr(msg, name, sizes[name])
        elif not dims:
            setattr(msg, name, _scalar(rng, typename))
        else:
            assert len(dims) == 1, f"{cls.__name__}.{name}: multi-dimensional arrays untested"
            n = dims[0] if isinstance(dims[0], int) else sizes[dims[0]]
            setattr(msg, name, [_scalar(rng, typename) for _ in range(n)])
    return msg


def same(expected: Any, typename: str, got: Any) -> bool:
    """Java's decoded value equals what Python encoded (doubles bit for bit)."""
    if isinstance(expected, list):
        return (
            isinstance(got, list)
            and len(got) == len(expected)
            and all(same(e, typename, g) for e, g in zip(expected, got, strict=True))
        )
    if typename == "double":
        return isinstance(got, float) and struct.pack(">d", got) == struct.pack(">d", expected)
    if typename == "string":
        # lcm-gen's Java (1.5.3) maps each byte of the UTF-8 encoding to one char, so
        # non-ASCII text shows up Latin-1-decoded in lcm-spy; the bytes are all there.
        return got == expected.encode("utf-8").decode("latin-1")
    return type(got) is type(expected) and got == expected


def write_log(path: Path) -> list[tuple[str, Any]]:
    rig = lcmtypes.rig()
    rng = random.Random(20160123)
    written: list[tuple[str, Any]] = []
    log = lcm.EventLog(str(path), "w", overwrite=True)
    utime = 1_700_000_000_000_000
    for _ in range(2):
        for type_name in lcmtypes.TYPE_NAMES:
            msg = fill(getattr(rig, type_name), rng)
            log.write_event(utime, CHANNELS[type_name], msg.encode())
            written.append((CHANNELS[type_name], msg))
            utime += 1000
    log.write_event(utime - 1, "LCM_SELF_TEST", b"lcm self test")  # as lcm-logger records it
    log.write_event(utime, "FOREIGN", b"\x01\x02\x03\x04\x05\x06\x07\x08payload")
    cut = rig.plant_truth_t().encode()[:40]
    log.write_event(utime + 1, "PLANT_TRUTH", cut)
    last = fill(rig.run_marker_t, rng)
    log.write_event(utime + 2, "RUN_MARKER", last.encode())
    written.append(("RUN_MARKER", last))
    log.close()
    return written


def _require_built() -> None:
    for tool in ("java", "javac"):
        assert shutil.which(tool), (
            f"{tool} not found: the JDK is needed for lcm-spy's types "
            "(scripts/bootstrap.sh installs default-jdk-headless)"
        )
    newest = max(s.stat().st_mtime for s in SOURCES)
    for built in (JAR, CHECK):
        target = built.relative_to(ROOT)
        assert built.exists(), f"{target} not built: make {target}"
    assert JAR.stat().st_mtime >= newest, f"{JAR.relative_to(ROOT)} older than lcm_types/*.lcm"


def run_check(log: Path) -> tuple[int, list[dict[str, Any]], str]:
    env = {**os.environ, "LCM_SPY_NO_MAKE": "1"}
    env.pop("CLASSPATH", None)
    proc = subprocess.run(
        [str(LAUNCHER), "--check", str(log)], capture_output=True, text=True, env=env, timeout=60
    )
    lines = [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]
    return proc.returncode, lines, proc.stderr


def test_java_classes_decode_a_python_written_log(tmp_path: Path) -> None:
    _require_built()
    log = tmp_path / "run.lcmlog"
    written = write_log(log)
    rc, lines, stderr = run_check(log)
    assert lines, f"no output from LogDecodeCheck (exit {rc}): {stderr}"

    assert lines[0] == {"types": len(SOURCES)}, stderr
    events, summary = lines[1:-1], lines[-1]
    assert summary == {
        "events": len(written) + 3,
        "decoded": len(written),
        "self_test": 1,
        "unknown": 1,
        "errors": 1,
        "truncated_bytes": 0,
    }, stderr
    assert rc == 1  # not every event decoded: the foreign and the cut-off one

    foreign = [e for e in events if e["channel"] == "FOREIGN"]
    assert foreign and foreign[0]["class"] is None
    bad = [e for e in events if "error" in e and e["class"] is not None]
    assert len(bad) == 1 and bad[0]["class"] == "rig.plant_truth_t", bad

    decoded = [e for e in events if "fields" in e]
    assert [e["channel"] for e in decoded] == [ch for ch, _ in written]
    for event, (_, msg) in zip(decoded, written, strict=True):
        cls = type(msg)
        assert event["class"] == f"rig.{cls.__name__}"
        assert event["fingerprint"] == cls._get_packed_fingerprint().hex()
        fields = event["fields"]
        assert set(fields) == set(cls.__slots__), f"{cls.__name__}: Java fields differ"
        for name, typename in zip(cls.__slots__, cls.__typenames__, strict=True):
            want = getattr(msg, name)
            assert same(want, typename, fields[name]), (
                f"{cls.__name__}.{name}: wrote {want!r}, Java read {fields[name]!r}"
            )


def test_truncated_log_is_reported(tmp_path: Path) -> None:
    _require_built()
    log = tmp_path / "run.lcmlog"
    written = write_log(log)
    data = log.read_bytes()
    log.write_bytes(data[:-7])  # cut into the last event
    rc, lines, stderr = run_check(log)
    assert lines, f"no output from LogDecodeCheck (exit {rc}): {stderr}"
    summary = lines[-1]
    assert rc == 1
    assert summary["decoded"] == len(written) - 1  # everything before the cut is kept
    assert summary["truncated_bytes"] > 0


@pytest.mark.parametrize("args", [["--check"], ["--check", "/nonexistent/run.lcmlog"]])
def test_check_bad_arguments(args: list[str]) -> None:
    _require_built()
    env = {**os.environ, "LCM_SPY_NO_MAKE": "1"}
    proc = subprocess.run([str(LAUNCHER), *args], capture_output=True, text=True, env=env)
    assert proc.returncode == 2
    assert proc.stderr.strip()
