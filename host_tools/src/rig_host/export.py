"""`rig export`: a run's CAN and LCM logs in the formats lab tools read.

A run is read into `Series` (one per DBC message of the CAN log and one per LCM channel),
each with its own time base [s since the run's first logged event], named numeric columns
with units, value names (DBC value tables, LCM `const` enumerations) and text columns. The
writers put the same series into:

- ``mf4``: ASAM MDF 4.10 (asammdf): one channel group per series, units and value-to-text
  conversions for value names (dSPACE ControlDesk, CANape, asammdfgui);
- ``mcap``: MCAP (mcap) with one JSON-schema channel per series and one JSON message per
  sample, so Foxglove and PlotJuggler show named fields; value names as `<field>_name`;
- ``csv``: one CSV per series (header `name [unit]`, `# key = value` metadata lines);
- ``parquet``: one Parquet file per series (pyarrow), units in the field metadata, value
  names as dictionary-encoded `<field>_name` columns.

CAN frames are decoded with the DBC only when they pass its checks (known ID, DLC, E2E
CRC); the others are counted in `Run.issues` (`rig check-can` lists them frame by frame).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rig_host import lcmtypes, logio, protocol
from rig_host.errors import RigError

FORMATS = ("mf4", "mcap", "csv", "parquet")
TIME_COLUMN = "log_time"  # [s] since the run's first logged event (MF4: the master channel)
CAN_LOG_SUFFIXES = (".log", ".asc", ".blf", ".trc")
LCM_LOG_NAME = "run.lcmlog"
CAN_LOG_NAME = "can.log"


@dataclass
class Series:
    """The samples of one CAN message or one LCM channel, on its own time base."""

    name: str  # "can/CTRL_STATUS", "lcm/PLANT_TRUTH"
    type_name: str  # DBC message name or LCM type name (rig.plant_truth_t)
    comment: str
    t_s: np.ndarray  # [s] since the run's first logged event
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    choices: dict[str, dict[int, str]] = field(default_factory=dict)
    text: dict[str, list[str]] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t_s)

    def value_name(self, column: str, value: float) -> str:
        """The value name of `value` in `column` ('' where the table has none)."""
        if not math.isfinite(value):
            return ""
        return self.choices.get(column, {}).get(int(value), "")


@dataclass
class Run:
    source: Path
    start_time_us: int  # log time of the first event [us since the epoch]
    series: list[Series] = field(default_factory=list)
    issues: list[str] = field(default_factory=list)

    def by_name(self) -> dict[str, Series]:
        return {s.name: s for s in self.series}


# ---------------------------------------------------------------- reading


def run_logs(path: str | Path) -> tuple[Path | None, Path | None]:
    """(LCM log, CAN log) of a run folder or a single log file (either may be None)."""
    p = Path(path)
    if p.is_dir():
        lcm = p / LCM_LOG_NAME
        cans = (
            [p / CAN_LOG_NAME] if (p / CAN_LOG_NAME).exists() else sorted(p.glob("candump-*.log"))
        )
        if len(cans) > 1:
            raise RigError(f"{p}: several CAN logs ({', '.join(c.name for c in cans)}): name one")
        found = (lcm if lcm.exists() else None, cans[0] if cans else None)
        if found == (None, None):
            raise RigError(f"{p}: a folder without {LCM_LOG_NAME} or {CAN_LOG_NAME}")
        return found
    if not p.exists():
        raise RigError(f"{p}: no such file or folder")
    if p.suffix.lower() in CAN_LOG_SUFFIXES and not is_lcm_log(p):
        return None, p
    return p, None


def is_lcm_log(path: Path) -> bool:
    """True when the file starts with the LCM log sync word."""
    try:
        with path.open("rb") as f:
            head = f.read(4)
    except OSError as exc:
        raise RigError(f"{path}: cannot read: {exc.strerror}") from None
    return head == logio.LCM_SYNC.to_bytes(4, "big")


CAN_TIME_MAX_S = 1e10  # [s] latest CAN log time stamp taken (Unix time, year 2286)


def read_can_frames(path: Path, issues: list[str] | None = None) -> Iterator[Any]:
    """Every frame of a CAN log (candump .log, .asc, .blf, .trc) through python-can.

    A log that python-can stops reading part way (a truncated last line) keeps the frames
    before that point, and the problem goes to `issues`; with none readable it is an error.
    """
    import can

    if not path.is_file():
        raise RigError(f"{path}: no such file")
    try:
        reader = can.LogReader(str(path))
    except (ValueError, OSError) as exc:
        raise RigError(f"{path}: cannot read as a CAN log: {exc}") from None
    n = 0
    bad_time = 0
    try:
        for frame in reader:
            t = float(frame.timestamp)
            if not (math.isfinite(t) and 0.0 <= t <= CAN_TIME_MAX_S):
                bad_time += 1
                continue
            n += 1
            yield frame
        if bad_time and issues is not None:
            issues.append(
                f"{path}: {bad_time} frame(s) with a time stamp outside 0..{CAN_TIME_MAX_S:g} s "
                "(or not finite) skipped"
            )
    except (ValueError, IndexError, TypeError) as exc:
        if n == 0:
            raise RigError(f"{path}: not a CAN log python-can can parse ({exc})") from None
        if issues is not None:
            issues.append(f"{path}: unreadable after frame {n} ({exc}); the rest is ignored")
    finally:
        stop = getattr(reader, "stop", None)
        if stop is not None:
            stop()


def _can_series(path: Path, dbc: Any, t0_s: float | None, issues: list[str]) -> list[Series]:
    by_id = {m.frame_id: m for m in dbc.messages}
    rows: dict[int, list[tuple[float, dict[str, float]]]] = {}
    rejected: dict[str, int] = {}
    for frame in read_can_frames(path, issues):
        if frame.is_error_frame or frame.is_remote_frame:
            rejected["error/remote frames"] = rejected.get("error/remote frames", 0) + 1
            continue
        msg = by_id.get(frame.arbitration_id)
        data = bytes(frame.data)
        if msg is None:
            why = "unknown ID"
        elif len(data) != msg.length:
            why = f"wrong DLC on {msg.name}"
        elif not protocol.crc_ok(frame.arbitration_id, data):
            why = f"bad CRC on {msg.name}"
        else:
            try:
                values = msg.decode(data, decode_choices=False, scaling=True)
            except Exception as exc:  # cantools raises several decode error types
                why = f"undecodable {msg.name} ({exc})"
            else:
                rows.setdefault(msg.frame_id, []).append((float(frame.timestamp), values))
                continue
        rejected[why] = rejected.get(why, 0) + 1
    for why, n in sorted(rejected.items()):
        issues.append(f"{path}: {n} frame(s) not exported: {why} (rig check-can lists them)")
    if not rows:
        return []
    t0 = t0_s if t0_s is not None else min(r[0][0] for r in rows.values())
    out = []
    for frame_id in sorted(rows):
        msg = by_id[frame_id]
        samples = rows[frame_id]
        s = Series(
            name=f"can/{msg.name}",
            type_name=msg.name,
            comment=f"CAN 0x{frame_id:03X} {msg.name}: {msg.comment or ''}".strip(),
            t_s=np.asarray([r[0] for r in samples]) - t0,
        )
        for sig in msg.signals:
            s.columns[sig.name] = np.asarray([float(r[1][sig.name]) for r in samples])
            s.units[sig.name] = sig.unit or ""
            if sig.choices:
                s.choices[sig.name] = {int(k): str(v) for k, v in sig.choices.items()}
        out.append(s)
    return out


# Units and enumerations of the LCM types, from the .lcm sources' `// [unit]` comments.
_FIELD_RE = re.compile(r"^\s*(\w+)\s+(\w+)\s*(?:\[(\w+)\])?\s*;\s*(?://\s*(.*))?$")
_CONST_RE = re.compile(r"^\s*const\s+\w+\s+(\w+)\s*=\s*(-?\d+)\s*;")
_UNIT_RE = re.compile(r"^\[([^\]]*)\]")
_NO_UNIT = {"-", "1", ""}


@dataclass
class LcmTypeInfo:
    units: dict[str, str]
    enums: dict[str, dict[int, str]]  # field -> value -> const name (without its prefix)
    comment: str


def lcm_type_info() -> dict[str, LcmTypeInfo]:
    """Units and value names of every LCM type (key: type name, e.g. plant_truth_t)."""
    out: dict[str, LcmTypeInfo] = {}
    for path in lcmtypes.lcm_sources():
        text = path.read_text()
        m = re.search(r"struct\s+(\w+)", text)
        if not m:
            continue
        comment = " ".join(
            ln.strip().lstrip("/").strip()
            for ln in text[: m.start()].splitlines()
            if ln.strip().startswith("//")
        )
        units: dict[str, str] = {}
        bitsets: set[str] = set()
        consts: dict[str, int] = {}
        for line in text[m.end() :].splitlines():
            c = _CONST_RE.match(line)
            if c:
                consts[c.group(1)] = int(c.group(2))
                continue
            f = _FIELD_RE.match(line)
            if not f:
                continue
            note = (f.group(4) or "").strip()
            u = _UNIT_RE.match(note)
            unit = u.group(1).strip() if u else ""
            units[f.group(2)] = "" if unit in _NO_UNIT else unit
            if "bit set" in note or "bit flags" in note:
                bitsets.add(f.group(2))
        enums: dict[str, dict[int, str]] = {}
        for fname in units:
            if fname in bitsets:
                continue
            prefix = _ENUM_PREFIX.get(fname, fname.upper()) + "_"
            table = {v: k[len(prefix) :] for k, v in consts.items() if k.startswith(prefix)}
            if table:
                enums[fname] = table
        out[m.group(1)] = LcmTypeInfo(units, enums, comment)
    return out


# Enumerated fields whose constants are not named after the field itself.
_ENUM_PREFIX = {"command": "CMD"}


def _lcm_series(path: Path, t0_us: int, issues: list[str]) -> list[Series]:
    log = logio.read_lcm_log(path)
    info = lcm_type_info()
    per_channel: dict[str, list[tuple[int, Any]]] = {}
    unknown: dict[str, int] = {}
    for ev, msg in logio.decoded_events(log):
        if msg is None:
            unknown[ev.channel] = unknown.get(ev.channel, 0) + 1
            continue
        per_channel.setdefault(ev.channel, []).append((ev.timestamp_us, msg))
    issues.extend(log.issues)
    for chan, n in sorted(unknown.items()):
        issues.append(f"{path}: {n} event(s) on {chan} of a type not in lcm_types/: not exported")
    out = []
    for chan in sorted(per_channel):
        events = per_channel[chan]
        first = events[0][1]
        tname = type(first).__name__
        ti = info.get(tname, LcmTypeInfo({}, {}, ""))
        s = Series(
            name=f"lcm/{chan}",
            type_name=f"rig.{tname}",
            comment=f"LCM channel {chan} (rig.{tname}): {ti.comment}".strip(),
            t_s=(np.asarray([e[0] for e in events], dtype=np.int64) - t0_us) * 1e-6,
        )
        msgs = [e[1] for e in events]
        dims = dict(zip(type(first).__slots__, type(first).__dimensions__, strict=True))
        types = dict(zip(type(first).__slots__, type(first).__typenames__, strict=True))
        if tname == "can_signals_t":
            _expand_can_signals(s, msgs, issues, path, chan)
        for name in type(first).__slots__:
            if tname == "can_signals_t" and name in ("signal_names", "values"):
                continue
            dim = dims[name]
            unit = ti.units.get(name, "")
            if types[name] == "string":
                s.text[name] = [getattr(m, name) for m in msgs]
            elif dim is None:
                s.columns[name] = np.asarray([getattr(m, name) for m in msgs], dtype=float)
                s.units[name] = unit
                if name in ti.enums:
                    s.choices[name] = ti.enums[name]
            elif isinstance(dim[0], int):
                arr = np.asarray([getattr(m, name) for m in msgs], dtype=float)
                for i in range(dim[0]):
                    s.columns[f"{name}{i}"] = arr[:, i]
                    s.units[f"{name}{i}"] = unit
        out.append(s)
    return out


def _expand_can_signals(
    s: Series, msgs: list[Any], issues: list[str], path: Path, chan: str
) -> None:
    """A CAN.<Message> channel (rig.can_signals_t): one column per signal it names."""
    names = list(msgs[0].signal_names)
    if any(list(m.signal_names) != names for m in msgs):
        issues.append(f"{path}: {chan}: signal names change between messages; kept the first")
    for i, n in enumerate(names):
        s.columns[n] = np.asarray(
            [m.values[i] if list(m.signal_names) == names else math.nan for m in msgs]
        )
        s.units[n] = ""


def read_run(path: str | Path, dbc_path: str | Path | None = None) -> Run:
    """Every CAN message (DBC-decoded) and every LCM channel of a run folder or log file."""
    lcm_path, can_path = run_logs(path)
    first_us: list[int] = []
    if lcm_path is not None:
        log = logio.read_lcm_log(lcm_path)
        if log.events:
            first_us.append(min(ev.timestamp_us for ev in log.events))
    first_can: float | None = None
    if can_path is not None:
        for frame in read_can_frames(can_path):
            first_can = float(frame.timestamp)
            break
        if first_can is not None:
            first_us.append(round(first_can * 1e6))
    if not first_us:
        raise RigError(f"{path}: no events in its logs")
    t0_us = min(first_us)
    run = Run(Path(path), t0_us)
    if lcm_path is not None:
        run.series += _lcm_series(lcm_path, t0_us, run.issues)
    if can_path is not None:
        run.series += _can_series(can_path, protocol.load_dbc(dbc_path), t0_us * 1e-6, run.issues)
    if not run.series:
        raise RigError(f"{path}: nothing decodable in its logs ({'; '.join(run.issues[:3])})")
    return run


# ---------------------------------------------------------------- writing


def default_output(path: str | Path, fmt: str) -> Path:
    """Where `rig export PATH --to FMT` writes without --out: beside the logs."""
    p = Path(path)
    folder = p if p.is_dir() else p.parent
    stem = "run" if p.is_dir() else p.stem
    return folder / (f"{stem}.{fmt}" if fmt in ("mf4", "mcap") else f"{stem}_{fmt}")


def _file_stem(series_name: str) -> str:
    return series_name.replace("/", "_")


def write_csv(run: Run, out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for s in run.series:
        header = [f"{TIME_COLUMN} [s]"]
        cols: list[Callable[[int], str]] = [lambda i, s=s: repr(float(s.t_s[i]))]
        for name, values in s.columns.items():
            unit = s.units.get(name, "")
            header.append(f"{name} [{unit}]" if unit else name)
            cols.append(lambda i, v=values: repr(float(v[i])))
            if name in s.choices:
                header.append(f"{name}_name")
                cols.append(lambda i, v=values, n=name, s=s: s.value_name(n, float(v[i])))
        for name, texts in s.text.items():
            header.append(name)
            cols.append(lambda i, v=texts: _csv_text(v[i]))
        path = out_dir / f"{_file_stem(s.name)}.csv"
        lines = [
            f"# series = {s.name}",
            f"# type = {s.type_name}",
            f"# source = {run.source}",
            f"# start_time_us = {run.start_time_us}",
            ",".join(header),
        ]
        lines += [",".join(c(i) for c in cols) for i in range(len(s))]
        _write_text(path, "\n".join(lines) + "\n")
        files.append(path)
    return files


def _csv_text(v: str) -> str:
    return '"' + v.replace('"', '""') + '"' if any(c in v for c in ',"\n') else v


def _write_text(path: Path, text: str) -> None:
    try:
        path.write_text(text)
    except OSError as exc:
        raise RigError(f"{path}: cannot write: {exc.strerror}", exit_code=3) from None


def write_parquet(run: Run, out_dir: Path) -> list[Path]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for s in run.series:
        fields = [pa.field(TIME_COLUMN, pa.float64(), metadata={"unit": "s"})]
        arrays: list[Any] = [pa.array(s.t_s, pa.float64())]
        for name, values in s.columns.items():
            fields.append(pa.field(name, pa.float64(), metadata={"unit": s.units.get(name, "")}))
            arrays.append(pa.array(values, pa.float64()))
            if name in s.choices:
                names = [s.value_name(name, float(v)) for v in values]
                fields.append(pa.field(f"{name}_name", pa.dictionary(pa.int32(), pa.string())))
                arrays.append(pa.array(names, pa.string()).dictionary_encode())
        for name, texts in s.text.items():
            fields.append(pa.field(name, pa.string()))
            arrays.append(pa.array(texts, pa.string()))
        meta = {
            "series": s.name,
            "type": s.type_name,
            "comment": s.comment,
            "source": str(run.source),
            "start_time_us": str(run.start_time_us),
            "choices": json.dumps(s.choices),
        }
        table = pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=meta))
        path = out_dir / f"{_file_stem(s.name)}.parquet"
        try:
            pq.write_table(table, path)
        except OSError as exc:
            raise RigError(f"{path}: cannot write: {exc}", exit_code=3) from None
        files.append(path)
    return files


def _mdf_conversion(table: dict[int, str]) -> dict[str, Any]:
    conv: dict[str, Any] = {}
    for i, (value, text) in enumerate(sorted(table.items())):
        conv[f"val_{i}"] = value
        conv[f"text_{i}"] = text.encode()
    conv["default"] = b""
    return conv


def write_mf4(run: Run, path: Path) -> list[Path]:
    from datetime import UTC, datetime

    from asammdf import MDF, Signal

    mdf = MDF(version="4.10")
    mdf.header.start_time = datetime.fromtimestamp(run.start_time_us * 1e-6, tz=UTC)
    for s in run.series:
        sigs = []
        for name, values in s.columns.items():
            sigs.append(
                Signal(
                    samples=values,
                    timestamps=s.t_s,
                    name=name,
                    unit=s.units.get(name, ""),
                    conversion=_mdf_conversion(s.choices[name]) if name in s.choices else None,
                )
            )
        for name, texts in s.text.items():
            raw = [t.encode() for t in texts]
            width = max([1, *map(len, raw)])
            sigs.append(
                Signal(
                    samples=np.array(raw, dtype=f"S{width}"),
                    timestamps=s.t_s,
                    name=name,
                    encoding="utf-8",
                )
            )
        if sigs:
            mdf.append(sigs, acq_name=s.name, comment=s.comment)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        saved = mdf.save(path, overwrite=True)
    except OSError as exc:
        raise RigError(f"{path}: cannot write: {exc}", exit_code=3) from None
    finally:
        mdf.close()
    # asammdf logs a failed write (a full disk, /dev/full) instead of raising: check the file
    if Path(saved) != path or not path.is_file() or path.stat().st_size == 0:
        raise RigError(f"{path}: write failed (nothing or not all of it was written)", exit_code=3)
    return [path]


def mcap_schema(s: Series) -> dict[str, Any]:
    """The JSON schema of one series' messages (what Foxglove lists as its fields)."""
    props: dict[str, Any] = {
        TIME_COLUMN: {"type": "number", "description": "[s] log time since the run's start"}
    }
    for name in s.columns:
        unit = s.units.get(name, "")
        props[name] = {"type": "number", "description": f"[{unit}]" if unit else ""}
        if name in s.choices:
            props[f"{name}_name"] = {
                "type": "string",
                "enum": ["", *sorted(set(s.choices[name].values()))],
            }
    for name in s.text:
        props[name] = {"type": "string"}
    return {"title": s.type_name, "description": s.comment, "type": "object", "properties": props}


def mcap_message(s: Series, i: int) -> dict[str, Any]:
    msg: dict[str, Any] = {TIME_COLUMN: float(s.t_s[i])}
    for name, values in s.columns.items():
        v = float(values[i])
        msg[name] = v if math.isfinite(v) else None  # JSON has no NaN
        if name in s.choices:
            msg[f"{name}_name"] = s.value_name(name, v)
    for name, texts in s.text.items():
        msg[name] = texts[i]
    return msg


def write_mcap(run: Run, path: Path) -> list[Path]:
    from mcap.writer import Writer

    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        f = path.open("wb")
    except OSError as exc:
        raise RigError(f"{path}: cannot write: {exc.strerror}", exit_code=3) from None
    try:
        with f:
            _mcap_write(run, Writer(f))
    except OSError as exc:
        raise RigError(f"{path}: write failed: {exc.strerror or exc}", exit_code=3) from None
    return [path]


def _mcap_write(run: Run, writer: Any) -> None:
    writer.start(profile="", library="rig_host")
    ids = []
    for s in run.series:
        schema_id = writer.register_schema(
            name=s.type_name, encoding="jsonschema", data=json.dumps(mcap_schema(s)).encode()
        )
        ids.append(
            writer.register_channel(
                topic=f"/{s.name}",
                message_encoding="json",
                schema_id=schema_id,
                metadata={"units": json.dumps(s.units)},
            )
        )
    # Messages in log-time order across channels, as a recorder would have written them.
    order = sorted(
        (
            (round(float(t) * 1e9), k, i)
            for k, s in enumerate(run.series)
            for i, t in enumerate(s.t_s)
        )
    )
    base_ns = run.start_time_us * 1000
    for t_ns, k, i in order:
        writer.add_message(
            channel_id=ids[k],
            log_time=base_ns + t_ns,
            publish_time=base_ns + t_ns,
            sequence=i,
            data=json.dumps(mcap_message(run.series[k], i)).encode(),
        )
    writer.add_metadata("run", {"source": str(run.source), "start_time_us": str(run.start_time_us)})
    writer.finish()


WRITERS: dict[str, Callable[[Run, Path], list[Path]]] = {
    "mf4": write_mf4,
    "mcap": write_mcap,
    "csv": write_csv,
    "parquet": write_parquet,
}


def export(run: Run, fmt: str, out: Path) -> list[Path]:
    if fmt not in WRITERS:
        raise RigError(f"--to {fmt}: not one of {', '.join(FORMATS)}")
    return WRITERS[fmt](run, out)
