"""`rig check-can`: every frame of a CAN log against the DBC and the rig's E2E rules.

Per frame, in the receivers' order (firmware/README.md, "E2E protection"): unknown ID,
wrong DLC, bad CRC-8, then the alive counter (a repeat, or skipped counters). Rejected
frames never advance an ID's counter or its cycle, as in the receivers.

Cycle times come from the DBC (`GenMsgCycleTime`). They are judged on one of two clocks:

- ``plant``: the plant's own tick (1 kHz, the Tick of the PLANT_ENC_PROBE frame that
  closes each tick, unwrapped from 16 bits), for the frames of the nodes that step with it
  (its sender and receivers: plant and controller; the host's stay on the log clock).
  Every frame is stamped with the tick closed last before it in the log. A lockstep run
  in a slow VM takes ~10 ms of wall time per 1 ms tick, yet on this clock every frame is
  exactly on time; a restart of the plant (its tick jumps back) starts a new epoch.
  Frames before the first or after the last closing frame cannot be judged on it and are
  counted as such.
- ``log``: the log's receive time stamps (a real-time run on a real bus).

`auto` takes the plant clock when the log carries the closing frame. A gap g between two
accepted frames of an ID with cycle P and tolerance tol (`--cycle-tol`, a fraction of P; at
least one tick on the plant clock for cycles above 1 ms) is: a burst if g < P - tol, late if
P + tol < g < 2P - tol, and round(g/P) - 1 missing frames beyond that.

Bus load: each frame's exact length on the wire (its stuff bits computed from its own bits
and CRC-15) at `--bitrate`, summed over windows of the clock the cycles are judged on; a
window above `--max-load-pct` (the DBC budget: 50 %) is a finding. On the plant clock every
frame (rejected ones too: the wire carried them) is placed on the plant's time by its log
time stamp, interpolated between the closing frames' ticks: the load the run puts on a bus
that carries it at the rig's own pace. A lockstep run faster than the wall clock would read
above its real load on the log clock, a slow one below it. Across a plant restart and
outside the closing frames' span the log clock runs on.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rig_host import protocol
from rig_host.errors import RigError

TICK_CLOSING_FRAME = "PLANT_ENC_PROBE"  # firmware/rig.dbc: "Closes plant tick Tick"
TICK_SIGNAL = "Tick"
TICK_S = 1e-3  # [s] plant tick (1 kHz)
DEFAULT_BITRATE = 1_000_000  # [bit/s] firmware/rig.dbc: classic CAN 1 Mbit/s
DEFAULT_MAX_LOAD_PCT = 50.0  # [%] firmware/README.md bus-load budget
DEFAULT_LOAD_WINDOW_S = 0.1  # [s]
DEFAULT_CYCLE_TOL = 0.1  # [1] of the cycle time

# Findings, one word each (the per-frame table and the JSON use them).
UNKNOWN_ID = "UNKNOWN_ID"
DLC = "DLC"
CRC = "CRC"
REPEAT = "REPEAT"
SKIP = "SKIP"
BURST = "BURST"
LATE = "LATE"
MISSING = "MISSING"
ERROR_FRAME = "ERROR_FRAME"
BUS_LOAD = "BUS_LOAD"
FINDINGS = (UNKNOWN_ID, DLC, CRC, REPEAT, SKIP, BURST, LATE, MISSING, ERROR_FRAME, BUS_LOAD)


@dataclass
class Frame:
    index: int  # [-] 0-based position in the log
    t_s: float  # [s] log time stamp
    can_id: int
    data: bytes
    tick: int | None = None  # [ms] plant tick on the plant clock (None: not on it)
    epoch: int = 0  # [-] plant session (a restart of the plant starts a new one)
    findings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass
class IdStats:
    name: str
    cycle_ms: float | None
    frames: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    gaps_ms: list[float] = field(default_factory=list)  # [ms], or [ticks] on the plant clock
    clock: str = "log"  # the clock its cycle is judged on

    def add(self, finding: str, n: int = 1) -> None:
        self.counts[finding] = self.counts.get(finding, 0) + n


@dataclass
class Report:
    source: Path
    clock: str
    frames: list[Frame]
    per_id: dict[int, IdStats]
    load_pct: np.ndarray  # [%] per window
    load_window_s: float
    max_load_pct: float
    bitrate: int
    not_on_clock: int = 0  # frames outside the plant clock's span (cycle not judged)
    plant_restarts: int = 0
    issues: list[str] = field(default_factory=list)  # the log itself (truncated ...)

    def totals(self) -> dict[str, int]:
        out = {k: 0 for k in FINDINGS}
        for f in self.frames:
            for k in f.findings:
                out[k] += 1
        out[BUS_LOAD] = int(np.count_nonzero(self.load_pct > self.max_load_pct))
        return out

    @property
    def ok(self) -> bool:
        return not any(self.totals().values())

    def as_dict(self) -> dict[str, Any]:
        return {
            "source": str(self.source),
            "clock": self.clock,
            "frames": len(self.frames),
            "findings": self.totals(),
            "frames_not_on_plant_clock": self.not_on_clock,
            "plant_restarts": self.plant_restarts,
            "input_problems": self.issues,
            "bus_load": {
                "bitrate_bit_s": self.bitrate,
                "window_s": self.load_window_s,
                "clock": self.clock,
                "limit_pct": self.max_load_pct,
                "max_pct": float(self.load_pct.max()) if len(self.load_pct) else 0.0,
                "mean_pct": float(self.load_pct.mean()) if len(self.load_pct) else 0.0,
                "windows_over_limit": int(np.count_nonzero(self.load_pct > self.max_load_pct)),
            },
            "ids": {
                f"0x{i:03X}": {
                    "name": s.name,
                    "frames": s.frames,
                    "cycle_ms": s.cycle_ms,
                    "clock": s.clock,
                    "gap_median_ms": float(np.median(s.gaps_ms)) if s.gaps_ms else None,
                    "gap_min_ms": float(min(s.gaps_ms)) if s.gaps_ms else None,
                    "gap_max_ms": float(max(s.gaps_ms)) if s.gaps_ms else None,
                    "findings": s.counts,
                }
                for i, s in sorted(self.per_id.items())
            },
            "flagged_frames": [
                {
                    "index": f.index,
                    "t_s": f.t_s,
                    "id": f"0x{f.can_id:03X}",
                    "data": f.data.hex(),
                    "findings": f.findings,
                    "notes": f.notes,
                }
                for f in self.frames
                if f.findings
            ],
        }


# ---------------------------------------------------------------- frame length on the wire


def _crc15(bits: Iterable[int]) -> int:
    crc = 0
    for b in bits:
        nxt = b ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if nxt:
            crc ^= 0x4599
    return crc


def _bits(value: int, width: int) -> list[int]:
    return [(value >> (width - 1 - i)) & 1 for i in range(width)]


def wire_bits(can_id: int, data: bytes, extended: bool = False, remote: bool = False) -> int:
    """Bits a classic CAN frame takes on the bus: SOF to CRC with its actual stuff bits, then
    CRC delimiter, ACK slot and delimiter, end of frame (7) and intermission (3)."""
    dlc = min(len(data), 8)
    if extended:
        head = [0, *_bits(can_id >> 18, 11), 1, 1, *_bits(can_id & 0x3FFFF, 18), int(remote)]
        head += [0, 0]  # r1, r0
    else:
        head = [0, *_bits(can_id, 11), int(remote), 0, 0]  # SOF, ID, RTR, IDE, r0
    head += _bits(dlc, 4)
    if not remote:
        for byte in data[:8]:
            head += _bits(byte, 8)
    stuffed_region = head + _bits(_crc15(head), 15)
    stuff = 0
    run_bit, run_len = -1, 0
    for b in stuffed_region:
        if b == run_bit:
            run_len += 1
        else:
            run_bit, run_len = b, 1
        if run_len == 5:
            stuff += 1
            run_bit, run_len = 1 - b, 1  # the stuff bit starts the next run
    return len(stuffed_region) + stuff + 1 + 2 + 7 + 3


# ---------------------------------------------------------------- the check


def read_frames(path: Path, issues: list[str]) -> Iterator[tuple[float, int, bytes, bool, bool]]:
    """(time stamp, ID, data, extended, error frame) of every frame, through python-can."""
    from rig_host.export import read_can_frames

    for m in read_can_frames(path, issues):
        yield (
            float(m.timestamp),
            int(m.arbitration_id),
            bytes(m.data),
            bool(m.is_extended_id),
            bool(m.is_error_frame),
        )


def _tick_tol(cycle_ms: float, tol: float) -> float:
    return max(1.0, math.floor(cycle_ms * tol)) if cycle_ms > 1.0 else 0.0


def check(
    path: str | Path,
    dbc_path: str | Path | None = None,
    clock: str = "auto",
    cycle_tol: float = DEFAULT_CYCLE_TOL,
    bitrate: int | None = None,
    max_load_pct: float = DEFAULT_MAX_LOAD_PCT,
    load_window_s: float = DEFAULT_LOAD_WINDOW_S,
) -> Report:
    p = Path(path)
    if clock not in ("auto", "plant", "log"):
        raise RigError(f"--clock {clock}: not one of auto, plant, log")
    for name, v in (("--cycle-tol", cycle_tol), ("--max-load-pct", max_load_pct)):
        if not (math.isfinite(v) and v >= 0):
            raise RigError(f"{name} must be a finite number >= 0, not {v}")
    if not (math.isfinite(load_window_s) and load_window_s > 0):
        raise RigError(f"--load-window-s must be a positive number of seconds, not {load_window_s}")
    db = protocol.load_dbc(dbc_path)
    if bitrate is None:
        bitrate = dbc_bitrate(db)
    if bitrate <= 0:
        raise RigError(f"--bitrate must be positive, not {bitrate}")
    by_id = {m.frame_id: m for m in db.messages}
    issues: list[str] = []
    raw = list(read_frames(p, issues))
    if not raw:
        raise RigError(f"{p}: no CAN frames in it")
    frames = [Frame(i, r[0], r[1], r[2]) for i, r in enumerate(raw)]
    per_id: dict[int, IdStats] = {}
    for f in frames:
        if f.can_id not in per_id:
            m = by_id.get(f.can_id)
            per_id[f.can_id] = IdStats(
                m.name if m else "?", float(m.cycle_time) if m and m.cycle_time else None
            )
        per_id[f.can_id].frames += 1

    # 1. what each receiver checks, in its order
    accepted: list[Frame] = []
    last_alive: dict[int, int] = {}
    for f, r in zip(frames, raw, strict=True):
        st = per_id[f.can_id]
        if r[4]:
            f.findings.append(ERROR_FRAME)
        elif f.can_id not in by_id or r[3]:
            f.findings.append(UNKNOWN_ID)
        elif len(f.data) != by_id[f.can_id].length:
            f.findings.append(DLC)
            f.notes.append(f"DLC {len(f.data)}, DBC {by_id[f.can_id].length}")
        elif not protocol.crc_ok(f.can_id, f.data):
            f.findings.append(CRC)
            f.notes.append(
                f"CRC 0x{f.data[0]:02X}, expected 0x{protocol.frame_crc(f.can_id, f.data):02X}"
            )
        else:
            alive = protocol.alive_of(f.data)
            prev = last_alive.get(f.can_id)
            delta = None if prev is None else (alive - prev) % 16
            if delta == 0:
                f.findings.append(REPEAT)
                f.notes.append(f"alive counter {alive} again")
            else:
                if delta is not None and delta > 1:
                    f.findings.append(SKIP)
                    f.notes.append(f"alive counter {prev} -> {alive}: {delta - 1} skipped")
                last_alive[f.can_id] = alive
                accepted.append(f)
        for k in f.findings:
            st.add(k)

    # 2. the clock
    closing = db.get_message_by_name(TICK_CLOSING_FRAME) if _has(db, TICK_CLOSING_FRAME) else None
    use_plant = clock == "plant" or (
        clock == "auto"
        and closing is not None
        and any(f.can_id == closing.frame_id for f in accepted)
    )
    if clock == "plant" and closing is None:
        raise RigError(f"--clock plant: the DBC has no {TICK_CLOSING_FRAME} frame")
    report = Report(
        p,
        "plant" if use_plant else "log",
        frames,
        per_id,
        np.zeros(0),
        load_window_s,
        max_load_pct,
        bitrate,
        issues=issues,
    )
    if use_plant:
        assert closing is not None
        plant_ids = {m.frame_id for m in db.messages if set(m.senders) & set(closing.senders)}
        _stamp_plant_ticks(accepted, closing, plant_ids, report)

    # 3. cycle times of the accepted frames; on the plant clock only for the nodes that step
    # with it (the closing frame's sender and receivers: plant and controller), the others
    # (the host) send on their own wall clock
    stepping: set[int] = set()
    if use_plant:
        assert closing is not None
        nodes = set(closing.senders) | set(closing.receivers)
        stepping = {m.frame_id for m in db.messages if set(m.senders) & nodes}
    last: dict[int, Frame] = {}
    for f in accepted:
        st = per_id[f.can_id]
        if st.cycle_ms is None:
            continue
        on_plant = use_plant and f.can_id in stepping
        st.clock = "plant" if on_plant else "log"
        if on_plant and f.tick is None:
            report.not_on_clock += 1
            last.pop(f.can_id, None)
            continue
        prev = last.get(f.can_id)
        last[f.can_id] = f
        if prev is None or (on_plant and prev.epoch != f.epoch):
            continue
        if on_plant:
            assert f.tick is not None and prev.tick is not None
            gap = float(f.tick - prev.tick)
            tol = _tick_tol(st.cycle_ms, cycle_tol)
        else:
            gap = (f.t_s - prev.t_s) * 1e3
            tol = st.cycle_ms * cycle_tol
        st.gaps_ms.append(gap)
        cyc = st.cycle_ms
        unit = "ticks" if on_plant else "ms"
        if gap < cyc - tol:
            f.findings.append(BURST)
            f.notes.append(f"{gap:g} {unit} after the previous, cycle {cyc:g} ms")
        elif gap >= 2 * cyc - tol:
            n = max(1, round(gap / cyc) - 1)
            f.findings.append(MISSING)
            f.notes.append(f"{gap:g} {unit} after the previous: {n} frame(s) missing")
        elif gap > cyc + tol:
            f.findings.append(LATE)
            f.notes.append(f"{gap:g} {unit} after the previous, cycle {cyc:g} ms")
        else:
            continue
        st.add(f.findings[-1])

    # 4. bus load on the clock of the cycles
    t = np.asarray([f.t_s for f in frames])
    if use_plant:
        assert closing is not None
        t = _on_plant_time(t, [f for f in accepted if f.can_id == closing.frame_id])
    bits = np.asarray([wire_bits(f.can_id, f.data, r[3]) for f, r in zip(frames, raw, strict=True)])
    span = float(t.max() - t.min())
    n_win = max(1, math.ceil(span / load_window_s))
    idx = np.minimum(((t - t.min()) / load_window_s).astype(int), n_win - 1)
    per_window = np.bincount(idx, weights=bits, minlength=n_win)
    # the last window is partial: judge it on its own length
    lengths = np.full(n_win, load_window_s)
    lengths[-1] = max(span - (n_win - 1) * load_window_s, load_window_s / 10)
    report.load_pct = 100.0 * per_window / (lengths * bitrate)
    return report


def _has(db: Any, name: str) -> bool:
    return any(m.name == name for m in db.messages)


def dbc_bitrate(db: Any) -> int:
    """The DBC's `Baudrate` attribute [bit/s], else the rig's 1 Mbit/s."""
    try:
        attr = db.dbc.attributes.get("Baudrate") if db.dbc is not None else None
    except AttributeError:
        attr = None
    return int(attr.value) if attr is not None else DEFAULT_BITRATE


def _stamp_plant_ticks(
    accepted: list[Frame], closing: Any, plant_ids: set[int], report: Report
) -> None:
    """Each accepted frame gets the plant tick closed last before it (unwrapped), within the
    span of the closing frames; a jump back of the tick is a plant restart (new epoch)."""
    tick_sig = closing.get_signal_by_name(TICK_SIGNAL)
    wrap = 1 << tick_sig.length
    idx = [i for i, f in enumerate(accepted) if f.can_id == closing.frame_id]
    ticks: list[int] = []
    epochs: list[int] = []
    epoch = 0
    base = 0
    prev_raw: int | None = None
    for i in idx:
        raw_tick = int(closing.decode(accepted[i].data, decode_choices=False)[TICK_SIGNAL])
        if prev_raw is not None:
            delta = (raw_tick - prev_raw) % wrap
            if raw_tick < prev_raw and delta < wrap // 2:
                base += wrap  # 16-bit wrap
            elif delta >= wrap // 2:
                epoch += 1  # jumped back: the plant restarted
                base = 0
                report.plant_restarts += 1
        prev_raw = raw_tick
        ticks.append(base + raw_tick)
        epochs.append(epoch)
    if not idx:
        return
    last_of_epoch = [k + 1 == len(idx) or epochs[k + 1] != epochs[k] for k in range(len(idx))]
    k = -1
    for j, f in enumerate(accepted):
        while k + 1 < len(idx) and idx[k + 1] <= j:
            k += 1
        if k < 0:
            # before the first closing frame: the plant's other frames of its first tick are
            # on its clock; what others sent before the plant started is not
            near = j >= idx[0] - _FRAMES_PER_TICK_MAX
            f.tick = ticks[0] - 1 if near and f.can_id in plant_ids else None
            f.epoch = epochs[0]
        elif last_of_epoch[k] and f.t_s > accepted[idx[k]].t_s + _CLOCK_STOPPED_S:
            f.tick = None  # after the plant's last tick (it stopped, or restarts later)
        else:
            f.tick, f.epoch = ticks[k], epochs[k]


def _on_plant_time(t_log_s: np.ndarray, closing_frames: list[Frame]) -> np.ndarray:
    """Log time stamps mapped onto the plant's time: linear between the closing frames'
    ticks within a plant session; across a restart and outside the closing frames' span the
    log clock's own steps."""
    ticked = [f for f in closing_frames if f.tick is not None]
    if not ticked:
        return t_log_s
    knots_log = np.maximum.accumulate(np.asarray([f.t_s for f in ticked]))
    knots_rig = np.empty(len(ticked))
    knots_rig[0] = knots_log[0]
    for k in range(1, len(ticked)):
        prev, cur = ticked[k - 1], ticked[k]
        assert prev.tick is not None and cur.tick is not None
        same_session = cur.epoch == prev.epoch
        step_s = (cur.tick - prev.tick) * TICK_S if same_session else cur.t_s - prev.t_s
        knots_rig[k] = knots_rig[k - 1] + max(step_s, 0.0)
    out = np.interp(t_log_s, knots_log, knots_rig)
    before, after = t_log_s < knots_log[0], t_log_s > knots_log[-1]
    out[before] = knots_rig[0] + (t_log_s[before] - knots_log[0])
    out[after] = knots_rig[-1] + (t_log_s[after] - knots_log[-1])
    return out


# Frames of one tick sent before its closing frame at most (thermo, status, accel, and the
# controller's answers to the previous tick), and how long after the last closing frame of a
# plant session its clock still counts (the answers to that tick, in a slow VM).
_FRAMES_PER_TICK_MAX = 8
_CLOCK_STOPPED_S = 0.05


# ---------------------------------------------------------------- output


def frame_table(report: Report, dbc_names: dict[int, str], every: bool = False) -> str:
    rows = ["    #      t [s]   tick  ID    name               DLC data              finding"]
    t0 = report.frames[0].t_s if report.frames else 0.0
    for f in report.frames:
        if not every and not f.findings:
            continue
        tick = "-" if f.tick is None else str(f.tick)
        verdict = ",".join(f.findings) or "ok"
        note = ("  (" + "; ".join(f.notes) + ")") if f.notes else ""
        rows.append(
            f"{f.index:5d} {f.t_s - t0:10.6f} {tick:>6} 0x{f.can_id:03X} "
            f"{dbc_names.get(f.can_id, '?'):18s} {len(f.data):3d} {f.data.hex():16s}  "
            f"{verdict}{note}"
        )
    return "\n".join(rows)


def id_table(report: Report) -> str:
    cols = [k for k in FINDINGS if k != BUS_LOAD]
    head = (
        f"{'ID':5s} {'name':18s} {'frames':>7s} {'cycle':>6s} {'median':>7s} {'clock':5s} "
        + " ".join(f"{k:>10s}" for k in cols)
    )
    rows = ["cycle [ms] and median gap: [ticks] on the plant clock, [ms] on the log clock", head]
    for i, s in sorted(report.per_id.items()):
        med = f"{np.median(s.gaps_ms):7.2f}" if s.gaps_ms else f"{'-':>7s}"
        cyc = f"{s.cycle_ms:6g}" if s.cycle_ms else f"{'event':>6s}"
        rows.append(
            f"0x{i:03X} {s.name:18s} {s.frames:7d} {cyc} {med} {s.clock:5s} "
            + " ".join(f"{s.counts.get(k, 0):10d}" for k in cols)
        )
    return "\n".join(rows)


def summary_text(report: Report) -> str:
    d = report.as_dict()
    load = d["bus_load"]
    tot = d["findings"]
    found = ", ".join(f"{v} {k}" for k, v in tot.items() if v) or "no findings"
    lines = [
        f"bus load at {report.bitrate} bit/s in {report.load_window_s * 1e3:g} ms windows "
        f"of the {report.clock} clock: "
        f"max {load['max_pct']:.1f} %, mean {load['mean_pct']:.1f} %, "
        f"{load['windows_over_limit']} window(s) over {report.max_load_pct:g} %",
    ]
    if report.clock == "plant":
        lines.append(
            f"plant clock: {report.plant_restarts} plant restart(s); "
            f"{report.not_on_clock} cyclic frame(s) outside its span, cycle not judged"
        )
    lines.append(f"{report.source}: {len(report.frames)} frames: {found}")
    return "\n".join(lines)


def write_json(report: Report, path: Path) -> None:
    try:
        path.write_text(json.dumps(report.as_dict(), indent=1))
    except OSError as exc:
        raise RigError(f"{path}: cannot write: {exc.strerror}", exit_code=3) from None
