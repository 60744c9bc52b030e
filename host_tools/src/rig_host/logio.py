"""Reading what a run leaves behind: LCM logs (robustly) and CSV from the C offline runners.

Both end up as a `RunData`: named numpy columns on one time base `t_s` plus the run markers,
so every analysis function works on either source.

LCM log format (lcm's own, big-endian): per event a sync word 0xEDA1DA01, int64 event
number, int64 timestamp [us], int32 channel length, int32 data length, channel, data.
`read_lcm_log` reads it itself rather than through lcm.EventLog, which silently stops at a
truncated or corrupt event: here every readable event is kept, corrupt regions are skipped by
searching for the next sync word, and each problem is reported with its byte offset.
"""

from __future__ import annotations

import json
import math
import re
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rig_host import lcmtypes
from rig_host.errors import RigError

LCM_SYNC = 0xEDA1DA01
_SYNC_BYTES = struct.pack(">I", LCM_SYNC)
_HEADER = struct.Struct(">IqqII")  # sync, event number, timestamp, channel len, data len
MAX_CHANNEL_LEN = 256
MAX_EVENT_BYTES = 64 * 1024 * 1024


@dataclass
class RawEvent:
    eventnum: int
    timestamp_us: int
    channel: str
    data: bytes


@dataclass
class LcmLog:
    path: Path
    events: list[RawEvent] = field(default_factory=list)
    issues: list[str] = field(default_factory=list)

    def channels(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for ev in self.events:
            counts[ev.channel] = counts.get(ev.channel, 0) + 1
        return counts


def read_lcm_log(path: str | Path) -> LcmLog:
    """Every readable event of an LCM log; problems go to `.issues` (never raised).

    Raises RigError only when the file cannot be opened at all.
    """
    p = Path(path)
    try:
        buf = p.read_bytes()
    except FileNotFoundError:
        raise RigError(f"{p}: no such file") from None
    except OSError as exc:
        raise RigError(f"{p}: cannot read: {exc.strerror}") from None
    log = LcmLog(p)
    pos = 0
    n = len(buf)
    while pos < n:
        if n - pos < _HEADER.size:
            log.issues.append(f"{p}: truncated event header at byte {pos} ({n - pos} bytes left)")
            break
        sync, eventnum, ts, chan_len, data_len = _HEADER.unpack_from(buf, pos)
        bad = None
        if sync != LCM_SYNC:
            bad = "bad sync word"
        elif chan_len == 0 or chan_len > MAX_CHANNEL_LEN:
            bad = f"implausible channel length {chan_len}"
        elif data_len > MAX_EVENT_BYTES:
            bad = f"implausible data length {data_len}"
        if bad is None:
            end = pos + _HEADER.size + chan_len + data_len
            if end > n:
                log.issues.append(
                    f"{p}: truncated event #{eventnum} at byte {pos}: needs {end - pos} bytes, "
                    f"{n - pos} left"
                )
                break
            raw_chan = buf[pos + _HEADER.size : pos + _HEADER.size + chan_len]
            try:
                chan = raw_chan.decode("utf-8")
            except UnicodeDecodeError:
                bad = "channel name is not UTF-8"
            else:
                data = buf[pos + _HEADER.size + chan_len : end]
                log.events.append(RawEvent(eventnum, ts, chan, data))
                pos = end
                continue
        nxt = buf.find(_SYNC_BYTES, pos + 1)
        skipped = (nxt if nxt >= 0 else n) - pos
        log.issues.append(f"{p}: corrupt data at byte {pos} ({bad}); skipped {skipped} bytes")
        if nxt < 0:
            break
        pos = nxt
    return log


def write_lcm_log(path: str | Path, events: Iterable[tuple[int, str, bytes]]) -> int:
    """Write (timestamp_us, channel, data) events with lcm.EventLog; returns the count."""
    import lcm

    log = lcm.EventLog(str(path), "w", overwrite=True)
    count = 0
    try:
        for ts, chan, data in events:
            log.write_event(ts, chan, data)
            count += 1
    finally:
        log.close()
    return count


# ---------------------------------------------------------------- decoded channels -----


@dataclass
class Table:
    """Columns of one channel (or a CSV), all of the same length."""

    columns: dict[str, np.ndarray] = field(default_factory=dict)
    text: dict[str, list[str]] = field(default_factory=dict)

    def __len__(self) -> int:
        for v in self.columns.values():
            return len(v)
        for t in self.text.values():
            return len(t)
        return 0

    def has(self, name: str) -> bool:
        return name in self.columns

    def get(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise RigError(
                f"column {name!r} not present (have: {', '.join(self.columns)})"
            ) from None


def decoded_events(log: LcmLog, channel: str | None = None) -> Iterator[tuple[RawEvent, Any]]:
    """(event, message) of every event (on `channel`), the message None where the type is
    not one of ours; corrupt bodies go to log.issues with their event number and are left
    out. Missing or stale generated types are an error (RigError), not corrupt events."""
    lcmtypes.by_fingerprint()
    for ev in log.events:
        if channel is not None and ev.channel != channel:
            continue
        try:
            msg = lcmtypes.decode_any(ev.data)
        except Exception as exc:  # corrupt body: the generated decoders raise several kinds
            log.issues.append(f"{log.path}: event #{ev.eventnum} on {ev.channel}: corrupt ({exc})")
            continue
        yield ev, msg


def decode_channel(log: LcmLog, channel: str) -> tuple[Table, list[Any]]:
    """Decode every event on `channel`; returns the numeric table and the message objects.

    Undecodable events are counted in log.issues (with their event number) and skipped.
    """
    msgs: list[Any] = []
    receipt: list[int] = []
    for ev, msg in decoded_events(log, channel):
        if msg is None:
            log.issues.append(
                f"{log.path}: event #{ev.eventnum} on {channel}: unknown LCM type "
                f"(fingerprint {ev.data[:8].hex()})"
            )
            continue
        msgs.append(msg)
        receipt.append(ev.timestamp_us)
    return _to_table(msgs, receipt), msgs


def _to_table(msgs: list[Any], receipt: list[int]) -> Table:
    table = Table()
    if not msgs:
        return table
    table.columns["log_utime_us"] = np.asarray(receipt, dtype=np.int64)
    for name in lcmtypes.fields_of(msgs[0]):
        first = getattr(msgs[0], name)
        if isinstance(first, bool | int | float):
            table.columns[name] = np.asarray([getattr(m, name) for m in msgs], dtype=float)
        elif isinstance(first, str):
            table.text[name] = [getattr(m, name) for m in msgs]
        elif isinstance(first, list | tuple) and first and isinstance(first[0], int | float):
            if all(len(getattr(m, name)) == len(first) for m in msgs):
                arr = np.asarray([getattr(m, name) for m in msgs], dtype=float)
                for i in range(arr.shape[1]):
                    table.columns[f"{name}{i}"] = arr[:, i]
    return table


# ---------------------------------------------------------------- run data -----

# Canonical analysis columns and the names other producers may use for them.
ALIASES: dict[str, tuple[str, ...]] = {
    "t_s": ("t_s", "time_s", "t"),
    "speed_hz": ("speed_hz", "omega_hz", "shaft_speed_hz", "speed_true_hz"),
    "theta_rad": ("theta_rad", "shaft_angle_rad"),
    "alpha_rad": ("alpha_rad",),
    "beta_rad": ("beta_rad",),
    "x_m": ("x_m",),
    "y_m": ("y_m",),
    "chamber_a_degc": (
        "chamber_a_air_degc",
        "chamber_a_degc",
        "air_a_degc",
        "t_air_a_degc",
        "chamber_a_temp_degc",
        "t_chamber_a_degc",
    ),
    "chamber_b_degc": (
        "chamber_b_air_degc",
        "chamber_b_degc",
        "air_b_degc",
        "t_air_b_degc",
        "chamber_b_temp_degc",
        "t_chamber_b_degc",
    ),
    "setpoint_a_degc": (
        "chamber_a_setpoint_degc",
        "tset_a_degc",
        "setpoint_a_degc",
        "chamber_a_ref_degc",
        "t_ref_a_degc",
        "temp_ref_a_degc",
        "ctrl_setpoint_a_degc",
    ),
    "setpoint_b_degc": (
        "chamber_b_setpoint_degc",
        "tset_b_degc",
        "setpoint_b_degc",
        "chamber_b_ref_degc",
        "t_ref_b_degc",
        "temp_ref_b_degc",
        "ctrl_setpoint_b_degc",
    ),
    "speed_ref_hz": ("speed_ref_hz", "ctrl_speed_ref_hz", "speed_cmd_hz", "speed_setpoint_hz"),
    "speed_est_hz": ("speed_est_hz", "ctrl_speed_est_hz"),
    "contact": ("contact", "contact_flag"),
    # the controller's sticky fault word and state (rig_sil's CSV; CTRL_STATUS in a log)
    "ctrl_faults": ("ctrl_faults", "faults"),
    "ctrl_state": ("ctrl_state", "state"),
}


@dataclass
class Marker:
    t_s: float
    event: int
    segment: int
    label: str
    detail_json: str


@dataclass
class RunData:
    """One run, on one time base. `columns` holds at least t_s when loaded."""

    source: Path
    columns: dict[str, np.ndarray]
    meta: dict[str, str] = field(default_factory=dict)
    markers: list[Marker] = field(default_factory=list)
    issues: list[str] = field(default_factory=list)

    def has(self, name: str) -> bool:
        return name in self.columns

    def get(self, name: str) -> np.ndarray:
        if name not in self.columns:
            raise RigError(
                f"{self.source}: no column {name!r} (have: {', '.join(sorted(self.columns))})"
            )
        return self.columns[name]

    @property
    def t(self) -> np.ndarray:
        return self.get("t_s")


def _canonicalise(raw: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = dict(raw)
    for canon, names in ALIASES.items():
        if canon in out:
            continue
        for n in names:
            if n in raw:
                out[canon] = raw[n]
                break
    # Degrees where radians are expected, and speed from omega.
    for base in ("alpha", "beta"):
        if f"{base}_rad" not in out and f"{base}_deg" in raw:
            out[f"{base}_rad"] = np.deg2rad(raw[f"{base}_deg"])
    if "speed_hz" not in out and "omega_rad_s" in raw:
        out["speed_hz"] = raw["omega_rad_s"] / (2 * math.pi)
    if "theta_rad" not in out and "speed_hz" in out and "t_s" in out and len(out["t_s"]) > 1:
        t, f = out["t_s"], out["speed_hz"]
        theta = np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))))
        out["theta_rad"] = 2 * math.pi * theta
    return out


_UNIT_IN_BRACKETS = re.compile(r"^\s*([^\[\(]+?)\s*[\[\(]\s*([^\]\)]*)\s*[\]\)]\s*$")


def _column_name(raw: str) -> str:
    """'alpha [rad]' / 'alpha (rad)' -> 'alpha_rad'; 'alpha_rad' stays."""
    m = _UNIT_IN_BRACKETS.match(raw)
    if m:
        name, unit = m.group(1), m.group(2)
        unit = unit.replace("/", "_").replace("°C", "degc").replace("^", "").replace(" ", "")
        return f"{name.strip().replace(' ', '_')}_{unit}".lower() if unit else name.strip()
    return raw.strip()


def read_csv(path: str | Path) -> RunData:
    """A CSV with a header row naming each column with its unit (`t_s,speed_hz,...` or
    `t [s],...`); lines starting with '#' before it are comments (`# key = value` or
    `# key: value` lines become metadata). Bad rows are reported and skipped."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise RigError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RigError(f"{p}: cannot read as text: {exc}") from None
    meta: dict[str, str] = {}
    issues: list[str] = []
    header: list[str] | None = None
    rows: list[list[float]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            kv = re.match(r"#\s*([\w.\-]+)\s*[:=]\s*(.*)$", s)
            if kv:
                meta[kv.group(1)] = kv.group(2).strip()
            continue
        cells = [c.strip() for c in s.split(",")]
        if header is None:
            header = [_column_name(c) for c in cells]
            if "t_s" not in _canonicalise({h: np.zeros(0) for h in header}):
                if "speed_hz" in header and any(h.startswith("alpha_amp") for h in header):
                    meta["table"] = "sweep"  # one row per speed (hil_plant_sim --sweep-hz)
                else:
                    raise RigError(f"{p}:{lineno}: header has no time column t_s: {s[:120]}")
            continue
        if len(cells) != len(header):
            issues.append(f"{p}:{lineno}: {len(cells)} fields, header has {len(header)}; skipped")
            continue
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            bad = next(h for h, c in zip(header, cells, strict=True) if not _is_float(c))
            issues.append(f"{p}:{lineno}: field {bad!r} is not a number; row skipped")
    if header is None:
        raise RigError(f"{p}: empty CSV (no header row)")
    arr = np.asarray(rows, dtype=float).reshape(len(rows), len(header))
    raw = {h: arr[:, i] for i, h in enumerate(header)}
    if meta.get("table") == "sweep":
        for base in ("alpha", "beta"):
            if f"{base}_amp_rad" not in raw and f"{base}_amp_deg" in raw:
                raw[f"{base}_amp_rad"] = np.deg2rad(raw[f"{base}_amp_deg"])
        raw = _sanitise(p, raw, issues)
        if not np.all(np.isfinite(raw.get("speed_hz", np.zeros(0)))):
            raise RigError(f"{p}: sweep table: speed_hz has values that are not finite")
        raw["t_s"] = np.arange(len(rows), dtype=float)  # row index: the sweep's order
        return RunData(p, raw, meta=meta, issues=issues)
    return RunData(p, _canonicalise(_sanitise(p, raw, issues)), meta=meta, issues=issues)


VALUE_LIMIT = 1e15  # |value| of any column of a run but a utime: beyond it, not a measurement
MIN_SAMPLES = 2  # a time series needs two samples to have a rate, an envelope, a duration


def _sanitise(p: Path, cols: dict[str, np.ndarray], issues: list[str]) -> dict[str, np.ndarray]:
    """Values that are not finite, or beyond VALUE_LIMIT, become NaN (missing) with one issue
    per column; samples without a finite time are dropped. Fewer than MIN_SAMPLES usable
    samples: a RigError (nothing to analyse)."""
    out: dict[str, np.ndarray] = {}
    counts: list[str] = []
    for name, v in cols.items():
        a = np.asarray(v, dtype=float)
        if "utime" in name.split("_"):  # utime, log_utime_us: µs since 1970, ~1.8e15 today
            out[name] = a
            continue
        bad = ~np.isfinite(a) | (np.abs(np.nan_to_num(a, nan=0.0)) > VALUE_LIMIT)
        n = int(np.count_nonzero(bad))
        if n:
            counts.append(f"{name} ({n} of {len(a)})")
            a = np.where(bad, np.nan, a)
        out[name] = a
    if counts:
        shown = ", ".join(counts[:8]) + (f" and {len(counts) - 8} more" if len(counts) > 8 else "")
        issues.append(
            f"{p}: values not finite or beyond {VALUE_LIMIT:g}, treated as missing: {shown}"
        )
    if "t_s" in out:
        keep = np.isfinite(out["t_s"])
        if not np.all(keep):
            out = {k: v[keep] for k, v in out.items()}
        if len(out["t_s"]) < MIN_SAMPLES:
            raise RigError(
                f"{p}: {len(out['t_s'])} usable sample(s) with a finite time; at least "
                f"{MIN_SAMPLES} are needed"
            )
    return out


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _zoh(t_src: np.ndarray, v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Zero-order hold of (t_src, v) sampled at t (before the first sample: first value)."""
    idx = np.searchsorted(t_src, t, side="right") - 1
    return v[np.clip(idx, 0, len(v) - 1)]


def run_from_lcm(log: LcmLog) -> RunData:
    """Build a RunData from an LCM log: PLANT_TRUTH is the time base when present, else
    SENSORS; controller telemetry (set-points, speed reference) is held onto it."""
    chans = log.channels()
    cols: dict[str, np.ndarray] = {}
    if chans.get("PLANT_TRUTH"):
        truth, _ = decode_channel(log, "PLANT_TRUTH")
        if len(truth):
            utime = truth.get("utime_us")
            cols = {k: v for k, v in truth.columns.items()}
            cols["speed_hz"] = truth.get("omega_rad_s") / (2 * math.pi)
            order = np.argsort(truth.get("t_s"), kind="stable")
            cols = {k: v[order] for k, v in cols.items()}
            utime = utime[order]
    if not cols and chans.get("SENSORS"):
        sens, _ = decode_channel(log, "SENSORS")
        if 0 < len(sens) < MIN_SAMPLES:
            raise RigError(
                f"{log.path}: {len(sens)} SENSORS event(s) and no PLANT_TRUTH; at least "
                f"{MIN_SAMPLES} samples are needed"
            )
        if len(sens):
            utime = sens.get("utime_us")
            t = (utime - utime[0]) * 1e-6
            cols = {
                "t_s": t,
                "alpha_rad": sens.get("probe_alpha_rad"),
                "beta_rad": sens.get("probe_beta_rad"),
                "chamber_a_degc": sens.get("tc_a_degc"),
                "chamber_b_degc": sens.get("tc_b_degc"),
            }
            counts = np.unwrap(sens.get("encoder_count"), period=2.0**32)
            cols["theta_rad"] = counts * (2 * math.pi / 2000.0)
            dt = np.gradient(t) if len(t) > 1 else np.ones_like(t)
            cols["speed_hz"] = np.gradient(cols["theta_rad"]) / dt / (2 * math.pi)
    if not cols:
        raise RigError(
            f"{log.path}: no readable PLANT_TRUTH or SENSORS events "
            f"(channels: {', '.join(f'{k} ({v})' for k, v in chans.items()) or 'none'})"
            + ("; " + "; ".join(log.issues[:3]) if log.issues else "")
        )

    def t_of(u: np.ndarray) -> np.ndarray:
        if len(utime) < 2:
            return np.full(len(u), cols["t_s"][0])
        return np.interp(u, utime, cols["t_s"])

    if chans.get("CTRL_TELEMETRY"):
        tel, _ = decode_channel(log, "CTRL_TELEMETRY")
        if len(tel):
            tt = t_of(tel.get("utime_us"))
            for src, dst in (
                ("chamber_a_setpoint_degc", "ctrl_tref_a_degc"),
                ("chamber_b_setpoint_degc", "ctrl_tref_b_degc"),
                ("speed_ref_hz", "speed_ref_hz"),
                ("speed_est_hz", "speed_est_hz"),
            ):
                cols[dst] = _zoh(tt, tel.get(src), cols["t_s"])
    if chans.get("CTRL_STATUS"):
        st, _ = decode_channel(log, "CTRL_STATUS")
        if len(st):
            ts = t_of(st.get("utime_us"))
            cols["ctrl_faults"] = _zoh(ts, st.get("fault_bits"), cols["t_s"])
            cols["ctrl_state"] = _zoh(ts, st.get("state"), cols["t_s"])
    markers: list[Marker] = []
    meta: dict[str, str] = {}
    if chans.get("RUN_MARKER"):
        _, msgs = decode_channel(log, "RUN_MARKER")
        for m in msgs:
            t_m = float(t_of(np.asarray([m.utime_us], dtype=float))[0])
            markers.append(Marker(t_m, m.event, m.segment, m.label, m.detail_json))
            if m.event == 1 and m.detail_json:  # EVENT_RUN_START carries the run's settings
                try:
                    detail = json.loads(m.detail_json)
                except ValueError:
                    log.issues.append(f"{log.path}: run marker detail is not JSON")
                    continue
                if isinstance(detail, dict):
                    meta.update(
                        {k: str(v) for k, v in detail.items() if isinstance(v, str | int | float)}
                    )
    # Chamber set-points as commanded by the host (HOST_CMD, and the SETPOINT markers in case
    # a command did not reach the log); the controller's telemetry carries its active, ramped
    # reference instead (ctrl_tref_*), which is no set-point to judge regulation against.
    sp_events: dict[int, tuple[float, float]] = {}
    if chans.get("HOST_CMD"):
        _, cmds = decode_channel(log, "HOST_CMD")
        for c in cmds:
            if c.command == 6:  # host_command_t.CMD_SETPOINT
                a = c.chamber_a_setpoint_degc if c.chamber_a_enable else 0.0
                b = c.chamber_b_setpoint_degc if c.chamber_b_enable else 0.0
                sp_events[c.utime_us // 10_000] = (a, b)  # 10 ms buckets merge duplicates
    for m in markers:
        if m.event == 3:  # run_marker_t.EVENT_SETPOINT
            try:
                d = json.loads(m.detail_json)
                if not isinstance(d, dict):
                    raise TypeError("not an object")
                a = float(d["chamber_a_setpoint_degc"]) if d.get("chamber_a_enable", True) else 0.0
                b = float(d["chamber_b_setpoint_degc"]) if d.get("chamber_b_enable", True) else 0.0
                if not (math.isfinite(a) and math.isfinite(b)):
                    raise ValueError("not finite")
            except (ValueError, KeyError, TypeError) as exc:
                log.issues.append(f"{log.path}: SETPOINT marker at {m.t_s:.3f} s: bad detail "
                                  f"({exc}); ignored")  # fmt: skip
                continue
            key = int(np.interp(m.t_s, cols["t_s"], utime)) // 10_000 if len(utime) > 1 else 0
            if not any(abs(k - key) <= 1 for k in sp_events):
                sp_events[key] = (a, b)
    if sp_events:
        keys = sorted(sp_events)
        t_sp = t_of(np.asarray(keys, dtype=float) * 10_000)
        for i, dst in enumerate(("setpoint_a_degc", "setpoint_b_degc")):
            vals = np.asarray([sp_events[k][i] for k in keys])
            held = _zoh(t_sp, vals, cols["t_s"])
            cols[dst] = np.where(cols["t_s"] < t_sp[0], 0.0, held)  # 0 = no set-point yet
    issues = list(log.issues)
    cols = _sanitise(log.path, cols, issues)
    return RunData(log.path, _canonicalise(cols), meta=meta, markers=markers, issues=issues)


def load_run(path: str | Path) -> RunData:
    """A run from an LCM log (any extension but .csv) or a CSV from the offline runners."""
    p = Path(path)
    if p.is_dir():
        cand = p / "run.lcmlog"
        if not cand.exists():
            raise RigError(f"{p}: a directory without run.lcmlog")
        p = cand
    if p.suffix.lower() == ".csv":
        return read_csv(p)
    if _looks_like_can_log(p):
        raise RigError(
            f"{p} is a CAN log, not an LCM log or a CSV: `rig check-can {p}` checks its "
            f"frames, `rig export {p} --to csv` (or mf4, mcap, parquet) decodes them; "
            "`rig analyze` takes the run's run.lcmlog, its folder or a runner's CSV"
        )
    return run_from_lcm(read_lcm_log(p))


_CANDUMP_LINE = re.compile(rb"^\(\d+\.\d+\)\s+\S+\s+[0-9A-Fa-f]{3,8}#")


def _looks_like_can_log(path: Path) -> bool:
    """A candump log, or an .asc / .blf / .trc one (by its name or its first bytes)."""
    try:
        with path.open("rb") as f:
            head = f.read(256)
    except OSError:
        return False
    if head.startswith(_SYNC_BYTES):
        return False
    if path.suffix.lower() in (".asc", ".blf", ".trc") or head.startswith(b"LOGG"):
        return True
    return bool(_CANDUMP_LINE.match(head.lstrip()))
