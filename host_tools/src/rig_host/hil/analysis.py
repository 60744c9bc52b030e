"""Fast readers of a rig session's logs and figures (Python runs ~10x slower in the TCG VM).

- ``read_can``: a candump log as numpy arrays (one C-level regex pass, vectorised fields);
- ``read_truth``: PLANT_TRUTH from an lcm-logger file decoded with numpy, with the record
  layout taken from the lcm-gen Python class (so it follows lcm_types/plant_truth_t.lcm);
- ``ctrl_summary``: rig_ctrl's exit line (counters, states) and histogram lines;
- ``envelope`` / ``peaks``: per-revolution amplitudes and resonance peaks of a ramp-up.
"""

from __future__ import annotations

import itertools
import re
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rig_host import lcmtypes

# One whole candump line: whole bytes, and its newline (a log cut mid-line, as a killed
# candump leaves it, ends in a partial line that is no frame).
_CAN_RE = re.compile(
    rb"^\((\d+\.\d+)\) \S+ ([0-9A-Fa-f]{3,8})#((?:[0-9A-Fa-f]{2})*)\r?\n", re.MULTILINE
)


@dataclass
class CanLog:
    t: np.ndarray  # [s] CLOCK_REALTIME receive time
    can_id: np.ndarray
    dlc: np.ndarray
    payload: np.ndarray  # uint64, little-endian view of the (zero-padded) data bytes
    raw: list[bytes]

    def sel(self, can_id: int) -> np.ndarray:
        return np.flatnonzero(self.can_id == can_id)

    def field(self, idx: np.ndarray, start: int, length: int, signed: bool = False) -> np.ndarray:
        v = (self.payload[idx] >> np.uint64(start)) & np.uint64((1 << length) - 1)
        out = v.astype(np.int64)
        if signed:
            out = np.where(out >= 1 << (length - 1), out - (1 << length), out)
        return out


def read_can(path: Path) -> CanLog:
    rows = _CAN_RE.findall(path.read_bytes())
    t = np.array([float(r[0]) for r in rows])
    ids = np.array([int(r[1], 16) for r in rows], dtype=np.int64)
    raw = [bytes.fromhex(r[2].decode()) for r in rows]
    dlc = np.array([len(d) for d in raw], dtype=np.int64)
    payload = np.array([int.from_bytes(d[:8].ljust(8, b"\0"), "little") for d in raw], np.uint64)
    return CanLog(t, ids, dlc, payload, raw)


def closing_ticks(can: CanLog, idx: np.ndarray) -> np.ndarray:
    """For frames ``idx``, the plant tick of the last PLANT_ENC_PROBE before each of them in
    the log (unwrapped from 16 bits). In lockstep that is the tick the controller computed
    from, exactly: the log order is the bus order, unlike wall-clock stamps of two processes
    whose vCPUs a busy host may preempt between sending a frame and stamping a message."""
    e = can.sel(0x110)
    if len(e) == 0:
        raise AssertionError("no PLANT_ENC_PROBE frames in the CAN log")
    tick = can.field(e, 24, 16)
    tick = tick + 65536 * np.cumsum(np.r_[0, np.diff(tick) < -30000])
    pos = np.searchsorted(e, idx) - 1
    return np.where(pos >= 0, tick[np.maximum(pos, 0)], -1)


def truth_at_ticks(tr: np.ndarray, field: str, ticks: np.ndarray) -> np.ndarray:
    """Truth ``field`` at plant ticks (NaN where that tick was not published)."""
    by_tick = np.full(int(tr["tick"].max()) + 2, np.nan)
    by_tick[tr["tick"]] = tr[field]
    ok = (ticks >= 0) & (ticks < len(by_tick))
    out = np.full(len(ticks), np.nan)
    out[ok] = by_tick[ticks[ok]]
    return out


_LCM_TYPES = {
    "int64_t": ">i8",
    "int32_t": ">i4",
    "int8_t": "i1",
    "double": ">f8",
    "float": ">f4",
    "boolean": "i1",
    "int16_t": ">i2",
}


def _truth_dtype() -> np.dtype:
    cls = lcmtypes.rig().plant_truth_t
    fields = [("fingerprint", ">u8")]
    for name, typ, dim in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__, strict=True):
        if dim is None:
            fields.append((name, _LCM_TYPES[typ]))
        else:
            fields.append((name, _LCM_TYPES[typ], tuple(dim)))
    return np.dtype(fields)


def read_truth(path: Path) -> np.ndarray:
    """Every PLANT_TRUTH event as one structured array (fields of plant_truth_t + log_us),
    in tick order."""
    dt = _truth_dtype()
    cls = lcmtypes.rig().plant_truth_t
    fp = struct.unpack(">Q", cls._get_packed_fingerprint())[0]
    data = path.read_bytes()
    hdr = struct.Struct(">IqqII")
    chan = b"PLANT_TRUTH"
    blobs: list[bytes] = []
    stamps: list[int] = []
    pos = 0
    n = len(data)
    while pos + hdr.size <= n:
        sync, _num, stamp, clen, dlen = hdr.unpack_from(data, pos)
        if sync != 0xEDA1DA01:
            raise ValueError(f"{path}: bad LCM log sync word at byte {pos}")
        start = pos + hdr.size
        end = start + clen + dlen
        if end > n:
            break  # truncated last event (logger killed): keep what is complete
        if clen == len(chan) and data[start : start + clen] == chan and dlen == dt.itemsize:
            blobs.append(data[start + clen : end])
            stamps.append(stamp)
        pos = end
    arr = np.frombuffer(b"".join(blobs), dtype=dt)
    if len(arr) and not np.all(arr["fingerprint"] == fp):
        raise ValueError(f"{path}: PLANT_TRUTH fingerprint mismatch (stale generated types?)")
    out = np.zeros(
        len(arr), dtype=[*[(k, arr.dtype[k]) for k in arr.dtype.names], ("log_us", "i8")]
    )
    for k in arr.dtype.names or ():
        out[k] = arr[k]
    out["log_us"] = stamps
    # Sorted by tick: the kernel can deliver two loopback datagrams out of order when the
    # sender moved to another CPU between them (per-CPU backlog); that is not a loss.
    return np.sort(out, order="tick", kind="stable")


_SUMMARY = re.compile(
    r"rig_ctrl: (\d+) steps, state (\d+), faults 0x([0-9a-f]+), warnings 0x([0-9a-f]+); "
    r"rx accepted (\d+), wrong DLC (\d+), bad CRC (\d+), repeated (\d+), skipped (\d+) "
    r"\(lost (\d+)\), unknown ID (\d+), stale (\d+), decode (\d+); kernel rx drops "
    r"\(SO_RXQ_OVFL\) (\d+); tx frames (\d+), tx queue full (\d+).*overruns (\d+)"
)
_HIST = re.compile(r"rig_ctrl: ([a-z -]+): n (\d+), p50 (\d+) us, p99 (\d+) us, max (\d+)(\+?) us")


def ctrl_summary(log: Path) -> dict[str, int]:
    """The last exit summary of rig_ctrl in its log (raises if there is none)."""
    found = _SUMMARY.findall(log.read_text(errors="replace"))
    if not found:
        raise AssertionError(f"no rig_ctrl exit summary in {log}:\n{log.read_text()[-2000:]}")
    keys = (
        "steps",
        "state",
        "faults",
        "warnings",
        "accepted",
        "wrong_dlc",
        "bad_crc",
        "repeated",
        "skipped",
        "lost",
        "unknown_id",
        "stale",
        "decode",
        "rxq_drops",
        "tx_frames",
        "tx_full",
        "overruns",
    )
    vals = found[-1]
    return {
        k: int(v, 16) if k in ("faults", "warnings") else int(v)
        for k, v in zip(keys, vals, strict=True)
    }


_FAULT_EVENT = re.compile(
    r"rig_ctrl: FAULT 0x([0-9a-f]+) at step (\d+): plant sensor frames (\d+) us old at this "
    r"step, (\d+) us at the step before \(sensor timeout (\d+) us\)"
)


def ctrl_fault_events(log: Path) -> list[dict[str, int]]:
    """Every entry into FAULT that rig_ctrl logged, in its own clock and steps: faults, step,
    age_us (the age of the older 1 kHz sensor frame at that step, what the sensor timeout
    judges), before_us (at the step before), timeout_us."""
    keys = ("faults", "step", "age_us", "before_us", "timeout_us")
    return [
        {k: int(v, 16) if k == "faults" else int(v) for k, v in zip(keys, m, strict=True)}
        for m in _FAULT_EVENT.findall(log.read_text(errors="replace"))
    ]


_PLANT_LOST = re.compile(
    r"hil_plant: controller lost at tick (\d+) \(wall (\d+\.\d+)\): safe state, motor 0 V, "
    r"heaters off; (\d+) us after the last accepted command \((\d+) us at the tick before\), "
    r"the wait that found the miss woke (-?\d+) us late, the last command waited (-?\d+) us "
    r"unread"
)


def plant_lost_events(log: Path) -> list[dict[str, float]]:
    """Every time the plant node declared the controller lost, in its own terms: tick, wall_s
    (the wall clock when it applied the safe state), since_us (since the last accepted
    command, its clock, at the deciding tick) and before_us (at the tick before), late_us (how
    late the wake-up that found the miss came), unread_us (how long the last accepted command
    waited in the socket before the plant read it; -1 unknown)."""
    keys = ("tick", "wall_s", "since_us", "before_us", "late_us", "unread_us")
    return [
        {k: float(v) if k == "wall_s" else int(v) for k, v in zip(keys, m, strict=True)}
        for m in _PLANT_LOST.findall(log.read_text(errors="replace"))
    ]


_CLEAR_REFUSED = re.compile(
    r"rig_ctrl: CLEAR_FAULTS refused at step (\d+): causes 0x([0-9a-f]+) present \(fault mask "
    r"0x([0-9a-f]+)\); plant sensor frames (\d+) us old"
)


def ctrl_refused_clears(log: Path) -> list[dict[str, int]]:
    """Every CLEAR_FAULTS that rig_ctrl refused: step, causes (the masked causes present at
    that step, which refused it), mask, age_us (the older 1 kHz sensor frame's age)."""
    keys = ("step", "causes", "mask", "age_us")
    return [
        {k: int(v, 16) if k in ("causes", "mask") else int(v) for k, v in zip(keys, m, strict=True)}
        for m in _CLEAR_REFUSED.findall(log.read_text(errors="replace"))
    ]


def ctrl_histograms(log: Path) -> dict[str, dict[str, int | bool]]:
    out: dict[str, dict[str, int | bool]] = {}
    for name, n, p50, p99, mx, plus in _HIST.findall(log.read_text(errors="replace")):
        out[name] = {
            "n": int(n),
            "p50": int(p50),
            "p99": int(p99),
            "max": int(mx),
            "max_is_lower_bound": plus == "+",
        }
    return out


def envelope(tr: np.ndarray) -> dict[str, np.ndarray]:
    """Per-revolution half peak-to-peak of alpha and beta [deg] against the mean speed [Hz]."""
    rev = np.floor(tr["theta_rad"] / (2 * np.pi)).astype(np.int64)
    edges = np.flatnonzero(np.diff(rev)) + 1
    hz, amp_a, amp_b = [], [], []
    for lo, hi in itertools.pairwise(edges):
        if hi - lo < 3:
            continue
        a = np.degrees(tr["alpha_rad"][lo:hi])
        b = np.degrees(tr["beta_rad"][lo:hi])
        hz.append(np.mean(tr["omega_rad_s"][lo:hi]) / (2 * np.pi))
        amp_a.append((a.max() - a.min()) / 2)
        amp_b.append((b.max() - b.min()) / 2)
    return {"hz": np.array(hz), "alpha_deg": np.array(amp_a), "beta_deg": np.array(amp_b)}


def band_peak(hz: np.ndarray, amp: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """(frequency, amplitude) of the largest amplitude with lo <= hz <= hi."""
    m = (hz >= lo) & (hz <= hi)
    if not np.any(m):
        raise AssertionError(f"no revolutions between {lo} and {hi} Hz")
    i = np.flatnonzero(m)[np.argmax(amp[m])]
    return float(hz[i]), float(amp[i])
