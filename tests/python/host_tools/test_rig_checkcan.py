"""`rig check-can` on synthetic candump logs: a clean lockstep-like run has no finding, and
each injected fault is found once, on the frame it was injected into, and nothing else."""

from __future__ import annotations

import json
from pathlib import Path

import can
import pytest
from rig_host import checkcan, protocol
from rig_host.cli import main

DB = protocol.load_dbc()


class Traffic:
    """Plant and controller frames of a lockstep run: tick N takes `tick_s` of log time
    (10 ms: a slow VM), frames in the order the nodes send them."""

    def __init__(self, tick_s: float = 0.010) -> None:
        self.tick_s = tick_s
        self.alive: dict[str, int] = {}
        self.frames: list[tuple[float, int, bytes]] = []
        self.t0 = 1_700_000_000.0
        self.next_heartbeat_s: float | None = None

    def send(self, tick: int, name: str, sub_s: float, **signals: float) -> int:
        a = self.alive.get(name, 0)
        self.alive[name] = (a + 1) % 16
        can_id, data = protocol.encode(DB, name, {k: float(v) for k, v in signals.items()}, a)
        # within the tick: sub_s as in a 10 ms tick, scaled to this one
        self.frames.append(
            (self.t0 + tick * self.tick_s + sub_s * self.tick_s / 0.010, can_id, data)
        )
        return len(self.frames) - 1

    def tick(self, n: int, skip: set[str] = frozenset()) -> None:
        t16 = n % 65536
        if n % 10 == 0:
            self.send(n, "PLANT_THERMO", 0.0, Tick=t16, TempA=30.0, TempB=30.0)
        if n % 10 == 5:
            self.send(n, "PLANT_STATUS", 0.0, Tick=t16)
        if "PLANT_ACCEL" not in skip:
            self.send(n, "PLANT_ACCEL", 1e-5, Tick=n % 256)  # the tick's low 8 bits
        else:
            self.alive["PLANT_ACCEL"] = (self.alive["PLANT_ACCEL"] + 1) % 16  # lost on the bus
        self.send(n, "PLANT_ENC_PROBE", 2e-5, Tick=t16, EncoderCount=n % 4096)
        if n % 10 == 0:
            self.send(n, "CTRL_HEATER", 3e-3, Tick=t16)
        self.send(n, "CTRL_MOTOR", 4e-3, Tick=t16, DriveEnable=1, MotorVoltage=1.0)
        if n % 20 == 0:
            self.send(n, "CTRL_TELEM_SPEED", 5e-3, State=2)
        if n % 100 == 3:
            self.send(n, "CTRL_STATUS", 6e-3, State=2, Uptime=n // 1000)
        if self.next_heartbeat_s is None:
            self.next_heartbeat_s = self.tick_s * n
        if self.tick_s * n >= self.next_heartbeat_s - 1e-9:  # the host: 10 Hz of wall time
            self.next_heartbeat_s += 0.1
            self.send(n, "HOST_HEARTBEAT", 7e-3, Session=1234)

    def write(self, path: Path) -> Path:
        with can.Logger(str(path)) as log:
            for t, can_id, data in sorted(self.frames, key=lambda f: f[0]):
                log.on_message_received(
                    can.Message(
                        timestamp=t,
                        arbitration_id=can_id,
                        data=data,
                        is_extended_id=False,
                        channel="vcan0",
                    )
                )
        return path


def clean_run(n_ticks: int = 1200, start: int = 0) -> Traffic:
    tr = Traffic()
    for n in range(start, start + n_ticks):
        tr.tick(n)
    return tr


def findings(report: checkcan.Report) -> list[tuple[int, str]]:
    return [(f.index, k) for f in report.frames for k in f.findings]


def test_a_clean_run_has_no_finding_on_the_plant_clock_and_crosses_the_tick_wrap(tmp_path):
    tr = clean_run(1200, start=65536 - 600)  # the 16-bit Tick wraps in the middle
    rep = checkcan.check(tr.write(tmp_path / "can.log"))
    assert rep.clock == "plant"
    assert findings(rep) == [] and rep.ok
    assert rep.per_id[0x110].gaps_ms and set(rep.per_id[0x110].gaps_ms) == {1.0}
    assert rep.not_on_clock == 0 and rep.plant_restarts == 0
    # the host's heartbeat runs on wall time: judged on the log clock, 10 ticks apart here
    assert rep.per_id[0x040].clock == "log" and rep.per_id[0x040].frames == 120
    assert rep.per_id[0x110].clock == "plant"
    # on the log clock the same run is 10x too slow: every cyclic frame is late or missing
    slow = checkcan.check(tmp_path / "can.log", clock="log")
    assert slow.totals()[checkcan.MISSING] > 1000


def test_every_injected_fault_is_found_on_its_frame(tmp_path):
    tr = Traffic()
    for n in range(600):
        tr.tick(n, skip={"PLANT_ACCEL"} if n in (300, 301) else set())
        if n == 100:  # wrong DLC on a real ID
            can_id, data = protocol.encode(DB, "HOST_CMD", {"Request": 3}, 0)
            tr.frames.append((tr.t0 + n * tr.tick_s + 8e-3, can_id, data[:5]))
        if n == 150:  # bad CRC
            can_id, data = protocol.encode(DB, "HOST_CMD", {"Request": 3}, 1)
            tr.frames.append(
                (tr.t0 + n * tr.tick_s + 8e-3, can_id, bytes([data[0] ^ 1]) + data[1:])
            )
        if n == 200:  # an ID the DBC does not know
            tr.frames.append((tr.t0 + n * tr.tick_s + 8e-3, 0x20F, bytes(8)))
        if n == 250:  # a good command, then its exact replay
            i = tr.send(n, "HOST_CMD", 7e-3, Request=1, TargetSpeed=5.0, RampRate=1.0)
            tr.frames.append((tr.frames[i][0] + 1e-3, tr.frames[i][1], tr.frames[i][2]))
        if n == 403:  # CTRL_STATUS 30 ticks late: sent at 433 instead of 403
            last = tr.frames.pop()
            assert last[1] == 0x020
            tr.frames.append((tr.t0 + 433 * tr.tick_s + 6e-3, last[1], last[2]))
        if n == 440:  # an extra telemetry frame right after the one of tick 440
            tr.send(n, "CTRL_TELEM_SPEED", 5.5e-3, State=2)
    tr.frames.sort(key=lambda f: f[0])
    path = tr.write(tmp_path / "bad.log")
    rep = checkcan.check(path)
    by_key = {}
    for f in rep.frames:
        for k in f.findings:
            by_key.setdefault(k, []).append(f)
    assert [f.can_id for f in by_key[checkcan.DLC]] == [0x200]
    assert [f.can_id for f in by_key[checkcan.CRC]] == [0x200]
    assert [f.can_id for f in by_key[checkcan.UNKNOWN_ID]] == [0x20F]
    assert [f.can_id for f in by_key[checkcan.REPEAT]] == [0x200]
    skip = by_key[checkcan.SKIP]
    assert [(f.can_id, f.tick) for f in skip] == [(0x111, 301)]
    assert "2 skipped" in skip[0].notes[0]
    missing = by_key[checkcan.MISSING]
    assert [(f.can_id, f.tick) for f in missing] == [(0x111, 301)]
    assert "2 frame(s) missing" in missing[0].notes[-1]
    late = by_key[checkcan.LATE]
    assert [(f.can_id, f.tick) for f in late] == [(0x020, 433)]
    burst = by_key[checkcan.BURST]
    # the late status is followed by the regular one 70 ticks later (early), the extra
    # telemetry frame comes 0 ticks after its predecessor
    assert sorted((f.can_id, f.tick) for f in burst) == [(0x020, 503), (0x300, 440)]
    assert set(by_key) == {
        checkcan.DLC,
        checkcan.CRC,
        checkcan.UNKNOWN_ID,
        checkcan.REPEAT,
        checkcan.SKIP,
        checkcan.MISSING,
        checkcan.LATE,
        checkcan.BURST,
    }
    assert rep.totals()[checkcan.BUS_LOAD] == 0


def test_bus_load_windows_over_the_limit_are_found(tmp_path):
    tr = clean_run(300)
    t_flood = tr.t0 + 1.0
    for k in range(5000):  # 5000 frames in 250 ticks: ~ 2.6 Mbit/s at ~130 bit per frame
        tr.frames.append((t_flood + k * 5e-4, 0x20F, bytes(range(8))))
    rep = checkcan.check(tr.write(tmp_path / "flood.log"))
    d = rep.as_dict()
    assert d["bus_load"]["windows_over_limit"] >= 2
    assert d["bus_load"]["max_pct"] > 100.0
    assert rep.totals()[checkcan.UNKNOWN_ID] == 5000
    # the clean part alone is the rig's own load at its pace: ~3.4 frames of ~125 bit per
    # 1 ms tick on the plant clock (the DBC's budget, firmware/README.md: 39.8-48.5 %), ten
    # times less on the log clock of this 10x slow lockstep
    clean = checkcan.check(clean_run(300).write(tmp_path / "clean.log"))
    assert clean.as_dict()["bus_load"]["clock"] == "plant"
    assert 30.0 < clean.as_dict()["bus_load"]["max_pct"] < 50.0
    slow = checkcan.check(tmp_path / "clean.log", clock="log").as_dict()["bus_load"]
    assert slow["clock"] == "log" and slow["max_pct"] < 6.0


def test_bus_load_of_a_lockstep_run_faster_than_the_wall_clock_is_its_load_at_its_pace(
    tmp_path,
):
    # 0.4 ms of log time per 1 ms tick: on the log clock 2.5x the load the run puts on a bus
    # at the rig's pace (a false BUS_LOAD finding in every window), on the plant clock as slow
    tr = Traffic(tick_s=0.0004)
    for n in range(2000):
        tr.tick(n)
    fast = checkcan.check(tr.write(tmp_path / "fast.log"))
    assert fast.ok, fast.totals()
    on_log = checkcan.check(tmp_path / "fast.log", clock="log")
    assert on_log.totals()[checkcan.BUS_LOAD] >= 7
    ratio = on_log.as_dict()["bus_load"]["mean_pct"] / fast.as_dict()["bus_load"]["mean_pct"]
    assert 2.3 < ratio < 2.7, ratio


def test_wire_bits_match_the_can_frame_format():
    # no data, ID 0: 19 header bits + 15 CRC + 10 tail/IFS... with the stuff bits counted
    assert checkcan.wire_bits(0x7FF, b"") >= 44
    # 8 data bytes: between the unstuffed 111 bits and the worst case 135 (firmware/README.md)
    for data in (bytes(8), b"\xff" * 8, bytes(range(8)), b"\x55" * 8):
        bits = checkcan.wire_bits(0x110, data)
        assert 111 <= bits <= 135, (data, bits)
    assert checkcan.wire_bits(0x000, bytes(8)) > checkcan.wire_bits(0x155, b"\x55" * 8)


def test_cli_exit_status_table_and_json(tmp_path, capsys):
    clean = clean_run(300).write(tmp_path / "clean.log")
    assert main(["check-can", str(clean), "--json", str(tmp_path / "c.json")]) == 0
    out = capsys.readouterr().out
    assert "no findings" in out and "CTRL_MOTOR" in out
    assert json.loads((tmp_path / "c.json").read_text())["findings"][checkcan.CRC] == 0
    tr = clean_run(300)
    can_id, data = protocol.encode(DB, "HOST_CMD", {"Request": 3}, 0)
    tr.frames.append((tr.t0 + 1.0, can_id, bytes([data[0] ^ 0xFF]) + data[1:]))
    bad = tr.write(tmp_path / "bad.log")
    assert main(["check-can", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "CRC" in out and "HOST_CMD" in out and "1 CRC" in out
    assert main(["check-can", str(tmp_path / "nope.log")]) == 2
    assert "no such file" in capsys.readouterr().err
    (tmp_path / "junk.log").write_text("this is no CAN log\n")
    assert main(["check-can", str(tmp_path / "junk.log")]) == 2


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_other_python_can_formats_are_read(tmp_path, suffix):
    rep = checkcan.check(clean_run(200).write(tmp_path / f"can{suffix}"))
    assert rep.ok and len(rep.frames) > 600
