"""rig_host.tasks: the Dask engine every batch of simulations runs on (embedded 2-worker
LocalCluster on 127.0.0.1; a command task carries its input files and returns its outputs)."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import psutil
import pytest
from rig_host.tasks import CommandTask, Engine, Progress, TaskError, run_command

ROOT = Path(__file__).resolve().parents[3]
MODULUS_TOOL = ROOT / "build" / "hil_plant_sma_modulus"


def _square(x: float) -> float:
    return x * x


def _fails_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three is bad")
    return x


@pytest.fixture(scope="module")
def engine() -> Engine:
    eng = Engine(workers=2, progress=False)
    yield eng
    eng.close()


def test_map_keeps_order_on_two_loopback_workers(engine: Engine) -> None:
    assert engine.map(_square, range(12)) == [float(i * i) for i in range(12)]
    assert engine.workers() == 2
    info = engine.client().scheduler_info(n_workers=-1)
    assert info["address"].startswith("tcp://127.0.0.1:")
    for addr in info["workers"]:
        assert addr.startswith("tcp://127.0.0.1:"), addr
    # nothing of the cluster listens beyond loopback (scheduler in this process, workers and
    # nannies in its children)
    me = psutil.Process()
    listening = [
        c.laddr
        for proc in (me, *me.children(recursive=True))
        for c in proc.net_connections(kind="inet")
        if c.status == psutil.CONN_LISTEN
    ]
    assert listening, "the cluster listens nowhere?"
    assert all(addr.ip == "127.0.0.1" for addr in listening), listening


def test_a_failing_task_names_itself(engine: Engine) -> None:
    with pytest.raises(TaskError, match=r"demo: item 3 failed: ValueError: three is bad"):
        engine.map(_fails_on_three, range(5), label="demo", names=[f"item {i}" for i in range(5)])


def test_command_task_sends_inputs_and_returns_outputs(engine: Engine) -> None:
    reverse = "import sys; open(sys.argv[2], 'w').write(open(sys.argv[1]).read()[::-1])"
    task = CommandTask(
        (sys.executable, "-c", reverse, "@in.txt@", "@out.txt@"),
        inputs={"in.txt": b"abc"},
        outputs=("out.txt",),
    )  # fmt: skip
    (res,) = engine.run_commands([task], label="copy")
    assert res.returncode == 0
    assert res.outputs == {"out.txt": b"cba"}


def test_command_task_runs_a_c_runner_without_shared_files(engine: Engine) -> None:
    if not MODULUS_TOOL.exists():
        pytest.fail(f"{MODULUS_TOOL} not built")
    argv = (str(MODULUS_TOOL), "--temps-degc", "30", "--amps-mm", "1", "--freqs-hz", "10",
            "--out", "@m.csv@")  # fmt: skip
    res = engine.run_commands([CommandTask(argv, outputs=("m.csv",))], label="modulus")[0]
    assert res.returncode == 0, res.stderr
    assert res.outputs["m.csv"].startswith(b"temp_c,amp_mm")


def test_failed_command_returns_status_and_no_outputs() -> None:
    res = run_command(CommandTask((sys.executable, "-c", "raise SystemExit(3)"), outputs=("x",)))
    assert res.returncode == 3 and res.outputs == {}
    with pytest.raises(TaskError, match="cannot start"):
        run_command(CommandTask(("/nonexistent/runner",)))


def test_progress_shows_done_total_and_time_left() -> None:
    buf = io.StringIO()
    p = Progress("runs", 4, buf)
    assert "estimating" in p.line()
    for _ in range(4):
        p.step()
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("runs: 1/4 tasks") and "s left" in lines[0]
    assert lines[-1].startswith("runs: 4/4 tasks") and lines[-1].endswith("done")


def test_bad_scheduler_address_is_a_clear_error() -> None:
    with pytest.raises(TaskError, match="expected tcp://HOST:PORT"):
        Engine(scheduler="localhost:8786")
