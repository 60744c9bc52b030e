"""The `rig` command line end to end: run on memq:// with its log, analyze, report, and bad
inputs (clear message, non-zero exit, readable data kept)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import lcm
import numpy as np
import pytest
from rig_host import lcmtypes, paper, runmeta, scenario
from rig_host.cli import main
from rig_host.errors import RigError
from rig_host.logio import decode_channel, read_lcm_log, write_lcm_log
from rig_host.runner import ScenarioRunner


def with_meta(path: Path, config: str, temp_degc: float, **kw: str) -> Path:
    """The run's sidecar, as the runner that made it writes it."""
    runmeta.write(path, runmeta.RunMeta(config=config, temp_degc=temp_degc, **kw))
    return path


def ramp_csv(
    path: Path,
    modes: dict[str, list[tuple[float, float, float]]],
    meta: tuple[str, float] | None = None,
) -> Path:
    """Quasi-static ramp-up 0->20 Hz in 25 s with SDOF resonances per signal (and its
    sidecar when `meta` gives the configuration and temperature)."""
    t = np.arange(0, 25, 1e-3)
    f = 0.8 * t
    theta = 2 * math.pi * 0.4 * t**2

    def amp(sig: str) -> np.ndarray:
        out = np.zeros_like(f)
        for fn, z, g in modes[sig]:
            r = f / fn
            out += g * r**2 / np.sqrt((1 - r**2) ** 2 + (2 * z * r) ** 2)
        return out

    alpha = amp("alpha") * np.cos(theta)
    beta = amp("beta") * np.sin(theta)
    cols = np.column_stack((t, f, alpha, beta, 0 * t, 0 * t))
    with path.open("w") as fh:
        fh.write("t_s,speed_hz,alpha_rad,beta_rad,x_m,y_m\n")
        np.savetxt(fh, cols, delimiter=",", fmt="%.9g")
    return with_meta(path, *meta) if meta else path


def test_analyze_csv_writes_json_png_html(tmp_path: Path, capsys):
    csv = ramp_csv(
        tmp_path / "sma30.csv",
        {
            "alpha": [(6.1, 0.03, 2e-3), (13.3, 0.02, 1e-3)],
            "beta": [(7.0, 0.03, 1e-3), (12.8, 0.02, 1e-3)],
        },
        meta=("sma", 30.0),
    )
    out = tmp_path / "a"
    assert main(["analyze", str(csv), "--out", str(out)]) == 0
    js = json.loads((out / "analysis.json").read_text())
    assert js["kind"] == "ramp" and js["meta"]["config"] == "sma"
    assert js["modes"]["1"]["speed_hz"] == pytest.approx(6.1, abs=0.15)
    assert (out / "run_envelope.png").stat().st_size > 10_000
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and "Resonance peaks" in html


def test_report_table_passes_and_fails(tmp_path: Path, capsys):
    a = ramp_csv(
        tmp_path / "sma30.csv",
        {
            "alpha": [(6.1, 0.03, 1e-3), (13.3, 0.02, 0.5e-3)],
            "beta": [(7.0, 0.03, 0.5e-3), (12.8, 0.02, 2e-3)],
        },
        meta=("sma", 30.0),
    )
    b = ramp_csv(
        tmp_path / "sma70.csv",
        {
            "alpha": [(7.1, 0.03, 2e-3), (13.4, 0.02, 0.3e-3)],
            "beta": [(8.1, 0.03, 1e-3), (12.9, 0.02, 1e-3)],
        },
        meta=("sma", 70.0),
    )
    out = tmp_path / "r"
    rc = main(["report", str(a), str(b), "--out", str(out), "--strict"])
    text = capsys.readouterr().out
    rep = json.loads((out / "report.json").read_text())
    checks = {c["claim"]: c["status"] for c in rep["checks"]}
    assert checks[paper.RAMP_CLAIMS[0]] == "pass"  # SMA 30 degC lowest at peaks 1-2
    assert checks[paper.RAMP_CLAIMS[1]] == "pass"  # SMA 70 degC lowest at peaks 3-4
    assert checks[paper.RAMP_CLAIMS[2]] == "n/a"  # needs a steel run
    assert rc == 0 and "report:" in text
    # swap the temperatures: the same data now contradicts both findings
    (tmp_path / "x").mkdir()
    a2 = tmp_path / "x" / "run_a.csv"
    a2.write_bytes(a.read_bytes())
    with_meta(a2, "sma", 70.0)
    b2 = tmp_path / "x" / "run_b.csv"
    b2.write_bytes(b.read_bytes())
    with_meta(b2, "sma", 30.0)
    assert main(["report", str(a2), str(b2), "--out", str(out), "--strict"]) == 1
    rep = json.loads((out / "report.json").read_text())
    assert [c["status"] for c in rep["checks"]][:2] == ["fail", "fail"]


def test_missing_file_and_bad_scenario_exit_2(tmp_path: Path, capsys):
    assert main(["analyze", str(tmp_path / "none.lcmlog")]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('[[step]]\nkind = "ramp"\nto_hz = 99\nrate_hz_s = 1\n')
    assert main(["run", str(bad), "--lcm-url", "memq://"]) == 2
    err = capsys.readouterr().err
    assert "bad.toml:3: step 1, field 'to_hz'" in err


def test_truncated_log_analyzed_from_readable_part_exit_4(tmp_path: Path, capsys):
    rig = lcmtypes.rig()

    def events():
        for i in range(3000):
            m = rig.plant_truth_t()
            m.utime_us, m.t_s = 10**15 + i * 1000, i * 1e-3
            m.omega_rad_s = 2 * math.pi * 8.0
            m.theta_rad = m.omega_rad_s * m.t_s
            m.alpha_rad = 1e-3 * math.cos(m.theta_rad)
            yield m.utime_us, "PLANT_TRUTH", m.encode()

    path = tmp_path / "run.lcmlog"
    write_lcm_log(path, events())
    path.write_bytes(path.read_bytes()[:-100])
    out = tmp_path / "o"
    assert main(["analyze", str(path), "--out", str(out)]) == 4
    err = capsys.readouterr().err
    assert "truncated event" in err and "readable part" in err
    js = json.loads((out / "analysis.json").read_text())
    assert js["kind"] == "constant" and js["summary"]["duration_s"] == pytest.approx(2.998)
    assert js["summary"]["alpha_max_amplitude_rad"] == pytest.approx(1e-3, rel=1e-3)


def test_run_on_memq_logs_commands_and_markers(tmp_path: Path, capsys):
    sc_path = tmp_path / "quick.toml"
    sc_path.write_text(
        'name = "quick"\n[rig]\nconfig = "sma"\ntemp_c = 30\n'
        '[[step]]\nkind = "setpoint"\ndegc = 30\n'
        '[[step]]\nkind = "ramp"\nto_hz = 1\nrate_hz_s = 5\n'
        '[[step]]\nkind = "stop"\nduration_s = 0.1\n'
    )
    rc = main(["run", str(sc_path), "--lcm-url", "memq://", "--out", str(tmp_path), "--name", "r1"])
    assert rc == 0
    log = read_lcm_log(tmp_path / "r1" / "run.lcmlog")
    assert not log.issues
    _, cmds = decode_channel(log, "HOST_CMD")
    H = lcmtypes.rig().host_command_t
    assert [c.command for c in cmds] == [H.CMD_SETPOINT, H.CMD_RUN, H.CMD_STOP]
    assert [c.seq for c in cmds] == [0, 1, 2]
    _, marks = decode_channel(log, "RUN_MARKER")
    R = lcmtypes.rig().run_marker_t
    assert marks[0].event == R.EVENT_RUN_START and marks[-1].event == R.EVENT_RUN_STOP
    assert json.loads(marks[0].detail_json)["config"] == "sma"
    assert [m.label for m in marks if m.event == R.EVENT_SEGMENT_START] == [
        "setpoint",
        "ramp",
        "stop",
    ]
    meta = json.loads((tmp_path / "r1" / "run.json").read_text())
    assert meta["completed"] is True and (tmp_path / "r1" / "scenario.toml").exists()


def test_ctrl_c_sends_stop_and_leaves_a_closed_log(tmp_path: Path):
    sc_path = tmp_path / "long.toml"
    sc_path.write_text('[[step]]\nkind = "ramp"\nto_hz = 10\nrate_hz_s = 0.1\n')
    sc = scenario.load(sc_path)
    lc = lcm.LCM("memq://")
    from rig_host.runner import Recorder

    rec = Recorder(tmp_path / "r", "memq://", lc)
    rec.start()
    now = [0.0]
    pressed = [False]

    def clock() -> float:  # simulated time; "Ctrl-C" arrives once, at t = 3 s
        now[0] += 0.5
        if now[0] > 3.0 and not pressed[0]:
            pressed[0] = True
            raise KeyboardInterrupt
        return now[0]

    runner = ScenarioRunner(sc, lc, "r", clock=clock)
    result = runner.run()
    rec.stop()
    assert not result.completed
    log = read_lcm_log(tmp_path / "r" / "run.lcmlog")
    assert not log.issues
    _, cmds = decode_channel(log, "HOST_CMD")
    H = lcmtypes.rig().host_command_t
    assert [c.command for c in cmds] == [H.CMD_RUN, H.CMD_STOP]
    _, marks = decode_channel(log, "RUN_MARKER")
    assert marks[-1].event == lcmtypes.rig().run_marker_t.EVENT_RUN_ABORT


def sweep_table(path: Path, scale: float = 1.0) -> Path:
    """A stepped up/down sweep table (hil_plant_sim --sweep-hz format) with Table 3's SMA
    30 degC peaks: narrow resonances whose grid maxima are the paper's numbers."""
    ref = paper.TABLE3["sma30"]
    grid = np.round(np.arange(5.0, 15.0001, 0.1), 6)
    speeds = np.concatenate((grid, grid[::-1]))

    def curve(modes: tuple[int, int]) -> np.ndarray:
        out = np.zeros_like(speeds)
        for m in modes:
            r = ref[m]
            assert r is not None
            out += scale * r.amplitude_deg / (1 + ((speeds - r.speed_hz) / 0.15) ** 2)
        return out

    with path.open("w") as fh:
        fh.write("speed_hz,alpha_amp_deg,beta_amp_deg\n")
        for row in zip(speeds, curve((1, 4)), curve((2, 3)), strict=True):
            fh.write(",".join(f"{v:.6f}" for v in row) + "\n")
    return with_meta(path, "sma", 30.0, kind="sweep")


def test_sweep_table_judged_against_table3(tmp_path: Path, capsys):
    good = sweep_table(tmp_path / "sma30.csv")
    out = tmp_path / "rep"
    assert main(["report", str(good), "--out", str(out), "--strict"]) == 0
    rows = json.loads((out / "report.json").read_text())["rows"]
    assert [r["status"] for r in rows] == ["pass"] * 4
    for r in rows:
        assert r["measured_hz"] == pytest.approx(r["paper_hz"], abs=0.05)
        assert abs(r["deviation_pct"]) < 5
    bad = sweep_table(tmp_path / "x_sma30.csv", scale=1.5)  # 50 % too large everywhere
    assert main(["report", str(bad), "--out", str(out), "--strict"]) == 1
    rows = json.loads((out / "report.json").read_text())["rows"]
    assert [r["status"] for r in rows] == ["fail"] * 4
    assert "fail" in capsys.readouterr().out


def test_bridge_command_runs_and_reports_counters(capsys):
    assert (
        main(
            [
                "bridge",
                "-i",
                "virtual",
                "-c",
                "rig-cli-test",
                "--lcm-url",
                "memq://",
                "--duration-s",
                "0.2",
                "--stats-period-s",
                "0.05",
            ]
        )
        == 0
    )
    stats = json.loads(capsys.readouterr().err.strip().splitlines()[-1])
    assert stats["can_rx_frames"] == 0 and stats["bus_errors"] == 0


def test_bridge_bad_dbc_and_bad_interface(tmp_path: Path, capsys):
    assert (
        main(
            [
                "bridge",
                "-i",
                "virtual",
                "-c",
                "x",
                "--lcm-url",
                "memq://",
                "--dbc",
                str(tmp_path / "none.dbc"),
            ]
        )
        == 2
    )
    assert "none.dbc: no such DBC file" in capsys.readouterr().err
    bad = tmp_path / "bad.dbc"
    bad.write_text("BO_ this is not a dbc\n")
    bridge = ["bridge", "-i", "virtual", "-c", "x", "--lcm-url", "memq://"]
    assert main([*bridge, "--dbc", str(bad)]) == 2
    assert "cannot parse DBC" in capsys.readouterr().err
    # an adapter whose driver is missing: one line naming it and what to do, no traceback
    assert main(["bridge", "-i", "pcan", "-c", "PCAN_USBBUS1", "--lcm-url", "memq://"]) == 3
    err = capsys.readouterr().err
    assert "cannot open CAN bus pcan:PCAN_USBBUS1" in err and "driver" in err
    assert "Traceback" not in err
    # python-can's own check of the interface name, with its list of choices
    with pytest.raises(SystemExit) as exc:
        main(["bridge", "-i", "nosuchbus", "-c", "0", "--lcm-url", "memq://"])
    assert exc.value.code == 2 and "socketcan" in capsys.readouterr().err
    # no bus given at all
    assert main(["bridge", "--lcm-url", "memq://", "--duration-s", "0.1"]) == 2
    assert "-c/--channel" in capsys.readouterr().err


def test_socketcan_failures_carry_the_interface_hints(capsys):
    import socket

    from rig_host import canbus

    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError:
        kernel_has_can = False
    else:
        s.close()
        kernel_has_can = True
    channel = "rigtest9"  # no such interface on any machine
    with pytest.raises(RigError) as exc:
        canbus.open_bus(canbus.BusSpec("socketcan", channel))
    msg = str(exc.value)
    assert f"cannot open CAN bus socketcan:{channel}" in msg
    if kernel_has_can:
        assert "ip link add dev rigtest9 type vcan" in msg
    else:
        assert "no SocketCAN (AF_CAN)" in msg and "-i virtual -c NAME" in msg
    assert main(["bridge", "-i", "socketcan", "-c", channel, "--lcm-url", "memq://"]) == 3
    assert "cannot open CAN bus socketcan:rigtest9" in capsys.readouterr().err


def test_rig_run_process_interrupted_by_sigint(tmp_path: Path):
    import signal
    import subprocess
    import sys
    import time

    sc_path = tmp_path / "long.toml"
    sc_path.write_text('[[step]]\nkind = "ramp"\nto_hz = 10\nrate_hz_s = 0.1\n')
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rig_host.cli",
            "run",
            str(sc_path),
            "--lcm-url",
            "memq://",
            "--out",
            str(tmp_path),
            "--name",
            "cc",
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    log_path = tmp_path / "cc" / "run.lcmlog"
    deadline = time.monotonic() + 60.0  # Python's start on a busy 2-core machine: seconds
    while time.monotonic() < deadline:  # wait until the run has started writing
        if log_path.exists() and log_path.stat().st_size > 0:
            break
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 130, err
    assert "ABORTED: interrupted (stop sent)" in err
    log = read_lcm_log(log_path)
    assert not log.issues  # closed cleanly: no truncated event
    _, cmds = decode_channel(log, "HOST_CMD")
    H = lcmtypes.rig().host_command_t
    assert [c.command for c in cmds] == [H.CMD_RUN, H.CMD_STOP]
    _, marks = decode_channel(log, "RUN_MARKER")
    assert marks[-1].event == lcmtypes.rig().run_marker_t.EVENT_RUN_ABORT
    assert json.loads((tmp_path / "cc" / "run.json").read_text())["completed"] is False


def test_run_with_logger_none_leaves_logging_to_the_caller(tmp_path: Path):
    """A HIL rig session's own candump and LCM logger write can.log and run.lcmlog; the
    scenario run adds only scenario.toml and run.json beside them."""
    session = tmp_path / "out" / "session"
    session.mkdir(parents=True)
    (session / "can.log").write_text("(candump's)\n")
    sc_path = tmp_path / "q.toml"
    sc_path.write_text(
        '[[step]]\nkind = "clear_faults"\n[[step]]\nkind = "dwell"\nduration_s = 0.05\n'
    )
    argv = ["run", str(sc_path), "--lcm-url", "memq://", "--logger", "none"]
    assert main([*argv, "--out", str(tmp_path / "out"), "--name", "session"]) == 0
    assert (session / "can.log").read_text() == "(candump's)\n"  # not overwritten
    assert not (session / "run.lcmlog").exists()
    assert json.loads((session / "run.json").read_text())["completed"] is True


def test_run_scenario_calls_on_listening_before_it_waits_for_the_plant(tmp_path: Path):
    """A rig session starts its plant from on_listening: by then the scenario must listen."""
    from rig_host import scenario
    from rig_host.runner import open_lcm, run_scenario

    sc_path = tmp_path / "q.toml"
    sc_path.write_text('[[step]]\nkind = "dwell"\nduration_s = 0.05\n')
    lc = open_lcm("memq://")
    calls: list[bool] = []
    res = run_scenario(
        scenario.load(sc_path),
        lc,
        "memq://",
        tmp_path / "r",
        "r",
        scenario_path=sc_path,
        clock="wall",
        on_listening=lambda: calls.append(True),
    )
    assert calls == [True] and res.completed
    assert json.loads((tmp_path / "r" / "run.json").read_text())["run_id"] == "r"


def test_plant_clock_drives_the_scenario_and_a_stalled_plant_aborts(tmp_path: Path):
    import threading
    import time

    from rig_host.runner import PlantClock

    sc_path = tmp_path / "p.toml"
    sc_path.write_text(
        '[[step]]\nkind = "dwell"\nduration_s = 0.3\n[[step]]\nkind = "stop"\nduration_s = 5.0\n'
    )
    sc = scenario.load(sc_path)
    lc = lcm.LCM("memq://")
    rig = lcmtypes.rig()
    stop_at = 0.5  # the "plant" dies at t = 0.5 s of simulated time

    def plant() -> None:  # simulated time runs at 4x the wall clock, then stops
        t = 100.0
        while t < 100.0 + stop_at:
            m = rig.plant_truth_t()
            m.t_s = t
            lc.publish("PLANT_TRUTH", m.encode())
            t += 0.004
            time.sleep(0.001)

    clock = PlantClock(lc, stall_s=0.3)
    th = threading.Thread(target=plant)
    th.start()
    assert clock.wait_first(2.0)
    got: list[tuple[float, int]] = []
    readings: list[float] = []

    class Runner(ScenarioRunner):  # records the scenario time at which each command goes out
        def command(self, name, args=None):
            got.append((readings[-1], {"stop": rig.host_command_t.CMD_STOP}.get(name, -1)))
            return super().command(name, args)

    def recording_clock() -> float:
        readings.append(clock())
        return readings[-1]

    t_wall = time.monotonic()
    result = Runner(sc, lc, "p", clock=recording_clock).run()
    th.join()
    assert not result.completed and "not advanced" in result.reason
    H = rig.host_command_t
    assert [c for _, c in got] == [H.CMD_STOP, H.CMD_STOP]  # scenario's stop, then abort's
    # the scenario's stop went out at 0.3 s of plant time (0.075 s of wall time at 4x)
    assert got[0][0] - readings[0] == pytest.approx(0.3, abs=0.02)
    assert time.monotonic() - t_wall < 2.0
