"""`rig export`: each format read back with its own library (asammdf, mcap, csv, pyarrow)
equals the source logs sample for sample, as decoded independently of rig_host (lcm's
EventLog with the generated types, python-can's reader with cantools)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import can
import cantools
import lcm
import numpy as np
import pytest
from rig_host import lcmtypes, protocol
from rig_host.cli import main
from rig_host.logio import write_lcm_log

T0_US = 1_700_000_000_000_000
DBC_PATH = protocol.default_dbc()


def make_run(folder: Path) -> Path:
    """A small run: PLANT_TRUTH, CTRL_STATUS, a RUN_MARKER (strings), a generic CAN.<Msg>
    channel, and a can.log with plant, controller and host frames (value tables)."""
    rig = lcmtypes.rig()
    events: list[tuple[int, str, bytes]] = []
    for i in range(300):
        m = rig.plant_truth_t()
        m.utime_us = T0_US + 2000 + i * 1000
        m.tick = i
        m.t_s = i * 1e-3
        m.omega_rad_s = 0.1 * i
        m.alpha_rad = 1e-3 * math.sin(0.1 * i)
        m.spring_force_N = [1.0, 2.0, 3.0, float(i)]
        m.chamber_a_air_degc = 30.0 + 1e-3 * i
        m.contact = i == 7
        events.append((m.utime_us, "PLANT_TRUTH", m.encode()))
        if i % 100 == 0:
            s = rig.controller_status_t()
            s.utime_us = m.utime_us + 10
            s.state = 2 if i else 1
            s.fault_bits = 1 << 10 if i == 200 else 0
            events.append((s.utime_us, "CTRL_STATUS", s.encode()))
            g = rig.can_signals_t()
            g.utime_us = m.utime_us + 20
            g.can_id = 0x305
            g.name = "CTRL_TELEM_SCHED"
            g.signal_names = ["On", "Setpoint"]
            g.num_signals = 2
            g.values = [1.0, 40.0 + i]
            events.append((g.utime_us, "CAN.CTRL_TELEM_SCHED", g.encode()))
    mk = rig.run_marker_t()
    mk.utime_us = T0_US + 5000
    mk.event = mk.EVENT_RUN_START
    mk.run_id = "ramp, with a comma"
    mk.scenario = "ramp.toml"
    mk.segment = -1
    mk.label = 'say "ramp"'
    mk.detail_json = json.dumps({"config": "sma", "temp_degc": 30})
    events.append((mk.utime_us, "RUN_MARKER", mk.encode()))
    events.sort()
    folder.mkdir(parents=True, exist_ok=True)
    write_lcm_log(folder / "run.lcmlog", events)
    db = protocol.load_dbc()
    with can.Logger(str(folder / "can.log")) as log:
        for i in range(200):
            frames = [
                ("PLANT_ENC_PROBE", {"Tick": i, "EncoderCount": i, "ProbeX": 0.5 * i - 30}),
                ("CTRL_MOTOR", {"Tick": i, "DriveEnable": 1, "MotorVoltage": 0.01 * i}),
            ]
            if i % 20 == 0:
                frames.append(("CTRL_TELEM_SPEED", {"State": (i // 20) % 6, "SpeedEst": 0.1 * i}))
            if i == 50:
                frames.append(("HOST_CMD", {"Request": 1, "TargetSpeed": 5.0, "RampRate": 1.0}))
            for k, (name, sig) in enumerate(frames):
                can_id, data = protocol.encode(db, name, sig, i % 16 if name != "HOST_CMD" else 0)
                log.on_message_received(
                    can.Message(
                        timestamp=(T0_US + i * 1000 + 100 * k) * 1e-6,
                        arbitration_id=can_id,
                        data=data,
                        is_extended_id=False,
                        channel="vcan0",
                    )
                )
    return folder


def source_series(folder: Path) -> dict[str, dict[str, Any]]:
    """The source logs decoded with lcm and cantools alone: series -> {t_s, column -> values}."""
    rig = lcmtypes.rig()
    by_fp = {
        getattr(rig, n)._get_packed_fingerprint(): getattr(rig, n) for n in lcmtypes.TYPE_NAMES
    }
    events = list(lcm.EventLog(str(folder / "run.lcmlog"), "r"))
    frames = list(can.LogReader(str(folder / "can.log")))
    t0_us = min(min(e.timestamp for e in events), round(frames[0].timestamp * 1e6))
    out: dict[str, dict[str, Any]] = {}
    for e in events:
        msg = by_fp[e.data[:8]].decode(e.data)
        s = out.setdefault(f"lcm/{e.channel}", {"log_time": []})
        s["log_time"].append((e.timestamp - t0_us) * 1e-6)
        if e.channel.startswith("CAN."):
            for n, v in zip(msg.signal_names, msg.values, strict=True):
                s.setdefault(n, []).append(v)
        for name in msg.__slots__:
            if e.channel.startswith("CAN.") and name in ("signal_names", "values"):
                continue
            v = getattr(msg, name)
            if isinstance(v, list | tuple):
                for i, x in enumerate(v):
                    s.setdefault(f"{name}{i}", []).append(float(x))
            else:
                s.setdefault(name, []).append(v if isinstance(v, str) else float(v))
    db = cantools.database.load_file(str(DBC_PATH))
    for f in frames:
        m = db.get_message_by_frame_id(f.arbitration_id)
        s = out.setdefault(f"can/{m.name}", {"log_time": []})
        s["log_time"].append(f.timestamp - t0_us * 1e-6)
        for k, v in m.decode(bytes(f.data), decode_choices=False).items():
            s.setdefault(k, []).append(float(v))
    return out


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, dict[str, Any]]]:
    folder = make_run(tmp_path_factory.mktemp("run"))
    return folder, source_series(folder)


def assert_same(series: str, col: str, got: Any, want: list[Any]) -> None:
    assert len(got) == len(want), (series, col)
    if want and isinstance(want[0], str):
        assert list(got) == want, (series, col)
    else:
        np.testing.assert_array_equal(
            np.asarray(got, dtype=float), np.asarray(want), err_msg=f"{series}.{col}"
        )


def test_mf4_reads_back_in_asammdf(run, tmp_path):
    from asammdf import MDF

    folder, src = run
    out = tmp_path / "run.mf4"
    assert main(["export", str(folder), "--to", "mf4", "--out", str(out)]) == 0
    mdf = MDF(str(out))
    try:
        groups = {g.channel_group.acq_name: i for i, g in enumerate(mdf.groups)}
        assert set(groups) == set(src)
        for series, cols in src.items():
            gi = groups[series]
            for col, want in cols.items():
                if col == "log_time":
                    continue
                sig = mdf.get(col, group=gi, raw=True)
                got = [x.decode() for x in sig.samples] if isinstance(want[0], str) else sig.samples
                assert_same(series, col, got, want)
                assert_same(series, "log_time", sig.timestamps, cols["log_time"])
        # units and value names come along
        assert mdf.get("MotorVoltage", group=groups["can/CTRL_MOTOR"]).unit == "V"
        assert mdf.get("chamber_a_air_degc", group=groups["lcm/PLANT_TRUTH"]).unit == "degC"
        state = mdf.get("State", group=groups["can/CTRL_TELEM_SPEED"], raw=False)
        assert [x.decode() for x in state.samples[:3]] == ["BOOT", "IDLE", "RUN"]
        lcm_state = mdf.get("state", group=groups["lcm/CTRL_STATUS"], raw=False)
        assert lcm_state.samples[0].decode() == "IDLE"
    finally:
        mdf.close()


def test_mcap_reads_back_with_schemas_in_the_mcap_reader(run, tmp_path):
    from mcap.reader import make_reader

    folder, src = run
    out = tmp_path / "run.mcap"
    assert main(["export", str(folder), "--to", "mcap", "--out", str(out)]) == 0
    got: dict[str, dict[str, list[Any]]] = {}
    with out.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        for schema, channel, message in reader.iter_messages():
            assert schema is not None and schema.encoding == "jsonschema"
            assert channel.message_encoding == "json"
            props = json.loads(schema.data)["properties"]
            body = json.loads(message.data)
            assert set(body) == set(props), channel.topic  # every field named in the schema
            s = got.setdefault(channel.topic.lstrip("/"), {})
            for k, v in body.items():
                s.setdefault(k, []).append(v)
            assert abs(message.log_time - (T0_US * 1000 + body["log_time"] * 1e9)) < 1e3
    assert set(got) == set(src)
    for series, cols in src.items():
        for col, want in cols.items():
            assert_same(series, col, got[series][col], want)
    assert got["can/CTRL_TELEM_SPEED"]["State_name"][:3] == ["BOOT", "IDLE", "RUN"]
    assert got["can/HOST_CMD"]["Request_name"] == ["RUN"]


def test_csv_reads_back_with_the_csv_module(run, tmp_path):
    folder, src = run
    out = tmp_path / "csv"
    assert main(["export", str(folder), "--to", "csv", "--out", str(out)]) == 0
    files = {p.stem: p for p in out.glob("*.csv")}
    assert set(files) == {s.replace("/", "_") for s in src}
    for series, cols in src.items():
        lines = [ln for ln in files[series.replace("/", "_")].read_text().splitlines()]
        body = [ln for ln in lines if not ln.startswith("#")]
        rows = list(csv.reader(body))
        header = [h.split(" [")[0] for h in rows[0]]
        table = {h: [r[i] for r in rows[1:]] for i, h in enumerate(header)}
        for col, want in cols.items():
            vals = table[col] if isinstance(want[0], str) else [float(x) for x in table[col]]
            assert_same(series, col, vals, want)
    head = files["can_CTRL_MOTOR"].read_text().splitlines()
    assert "MotorVoltage [V]" in head[4] and head[0] == "# series = can/CTRL_MOTOR"
    speed = files["can_CTRL_TELEM_SPEED"].read_text()
    assert ",RUN," in speed or ",RUN\n" in speed


def test_parquet_reads_back_in_pyarrow(run, tmp_path):
    import pyarrow.parquet as pq

    folder, src = run
    out = tmp_path / "pq"
    assert main(["export", str(folder), "--to", "parquet", "--out", str(out)]) == 0
    for series, cols in src.items():
        table = pq.read_table(out / f"{series.replace('/', '_')}.parquet")
        for col, want in cols.items():
            assert_same(series, col, table.column(col).to_pylist(), want)
    t = pq.read_table(out / "can_CTRL_MOTOR.parquet")
    assert t.schema.field("MotorVoltage").metadata[b"unit"] == b"V"
    names = pq.read_table(out / "can_HOST_CMD.parquet").column("Request_name").to_pylist()
    assert names == ["RUN"]


def test_bad_frames_are_counted_not_exported_and_bad_input_fails(run, tmp_path, capsys):
    folder, _ = run
    bad = tmp_path / "bad"
    bad.mkdir()
    text = (folder / "can.log").read_text().splitlines()
    # corrupt the CRC of the first frame
    head, payload = text[0].rsplit("#", 1)
    text[0] = f"{head}#{int(payload[:2], 16) ^ 1:02X}{payload[2:]}"
    (bad / "can.log").write_text("\n".join(text) + "\n")
    assert main(["export", str(bad / "can.log"), "--to", "csv", "--out", str(tmp_path / "o")]) == 4
    err = capsys.readouterr().err
    assert "1 frame(s) not exported: bad CRC on PLANT_ENC_PROBE" in err
    assert main(["export", str(tmp_path / "none"), "--to", "mf4"]) == 2
    with pytest.raises(SystemExit) as exc:  # argparse: usage and exit status 2
        main(["export", str(folder), "--to", "xls"])
    assert exc.value.code == 2
