"""HIL tests: real SocketCAN, run in the rig environment of rig_host.hil.environment.

Outside the rig (``HIL_INSIDE`` unset: the host pytest of ``make test``), every collected
test under tests/hil is replaced by a proxy. The first proxy to run starts ONE rig session
(the VM, or host vcan when the kernel has it) that runs the selected HIL tests with pytest
inside and writes their outcomes to a JSON file; each proxy then reports its own test's
outcome from that file. So the VM boots once per pytest session, and every HIL test is
still its own pass/fail line. A test that skips inside the rig is reported as a failure
(HIL tests must not skip silently), and a VM that cannot boot fails every HIL test with the
harness's message.

Inside the rig (``HIL_INSIDE`` set), the tests run normally; ``HIL_RESULTS`` names the
JSON file to write.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import hil_drivers
import pytest
from rig_host.hil import environment as harness

ROOT = Path(__file__).resolve().parent.parent.parent
HIL_DIR = Path(__file__).resolve().parent

INSIDE = harness.inside_rig()
SESSION_TIMEOUT_S = float(os.environ.get("HIL_SESSION_TIMEOUT_S", "3600"))


def _key(path: Path, name: str) -> str:
    return f"{path.resolve().relative_to(ROOT)}::{name}"


# --- inside the rig: record outcomes -------------------------------------------------------

_outcomes: dict[str, dict[str, Any]] = {}
_RANK = {"passed": 0, "skipped": 1, "failed": 2}


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Any:
    report = yield
    if INSIDE and item.path.is_relative_to(HIL_DIR):
        key = _key(item.path, item.name)
        old = _outcomes.get(key, {"outcome": "passed", "text": "", "duration_s": 0.0})
        outcome = report.outcome
        text = old["text"]
        if outcome != "passed":
            text += f"[{report.when}] " + (report.longreprtext or "") + "\n"
        if _RANK[outcome] > _RANK[old["outcome"]]:
            old["outcome"] = outcome
        old["text"] = text
        old["duration_s"] += report.duration
        old["stdout"] = report.capstdout[-4000:]
        _outcomes[key] = old
    return report


def pytest_sessionfinish(session: pytest.Session) -> None:
    target = os.environ.get("HIL_RESULTS")
    if INSIDE and target:
        Path(target).write_text(json.dumps(_outcomes, indent=1))


# --- outside the rig: one session for all, proxies report ----------------------------------


class _Session:
    """The single rig session that runs every selected HIL test."""

    def __init__(self, keys: list[str]) -> None:
        self.keys = keys
        self.results: dict[str, dict[str, Any]] | None = None
        self.error: str | None = None
        self.summary = ""

    def ensure(self) -> None:
        if self.results is not None or self.error is not None:
            return
        run_dir = harness.new_run_dir(time.strftime("hil-tests-%Y%m%d-%H%M%S"))
        results = run_dir / "results.json"
        junit = run_dir / "junit.xml"
        cmd = [
            str(ROOT / ".venv" / "bin" / "python"),
            "-m",
            "pytest",
            "-p",
            "no:cacheprovider",
            "-q",
            "-rfEs",
            "--color=no",
            f"--junitxml={junit}",
            *[str(ROOT / k) for k in self.keys],
        ]
        try:
            res = harness.run(
                cmd,
                run_dir=run_dir,
                env={"HIL_RESULTS": str(results), "HIL_RUN_DIR": str(run_dir)},
                timeout_s=SESSION_TIMEOUT_S,
            )
        except harness.HarnessError as exc:
            self.error = f"HIL rig could not run: {exc}"
            return
        boot = f"boot {res.boot_s:.1f} s, " if res.boot_s is not None else ""
        load = "/".join(f"{x:.1f}" for x in os.getloadavg())
        self.summary = (
            f"HIL session on backend {res.backend}: {boot}wall {res.wall_s:.1f} s, "
            f"inner pytest exit {res.returncode}, host load {load}, logs in {run_dir}"
        )
        print(self.summary)
        if not results.exists():
            tail = res.console_log.read_text(errors="replace")[-4000:]
            self.error = f"inner pytest wrote no results ({self.summary}):\n{tail}"
            return
        self.results = json.loads(results.read_text())


class HilFailure(Exception):
    pass


class RemoteHilItem(pytest.Item):
    """Stands for one HIL test run inside the rig session; reports its outcome."""

    session_runner: _Session

    def runtest(self) -> None:
        runner = self.session_runner
        runner.ensure()
        if runner.error is not None:
            raise HilFailure(runner.error)
        assert runner.results is not None
        key = _key(self.path, self.name)
        got = runner.results.get(key)
        if got is None:
            raise HilFailure(f"{key} did not run inside the rig ({runner.summary})")
        if got.get("stdout"):
            print(got["stdout"])
        if got["outcome"] == "skipped":
            raise HilFailure(f"skipped inside the rig — HIL tests must not skip:\n{got['text']}")
        if got["outcome"] != "passed":
            raise HilFailure(f"failed inside the rig ({runner.summary}):\n{got['text']}")

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException], style: Any = None) -> str:
        if isinstance(excinfo.value, HilFailure):
            return str(excinfo.value)
        return str(super().repr_failure(excinfo))

    def reportinfo(self) -> tuple[Path, int | None, str]:
        return self.path, None, f"[hil] {self.name}"


def pytest_collection_modifyitems(session: pytest.Session, config: Any, items: list[Any]) -> None:
    if INSIDE:
        return
    hil = [i for i in items if i.path.is_relative_to(HIL_DIR)]
    if not hil:
        return
    runner = _Session([_key(i.path, i.name) for i in hil])
    proxies = {}
    for item in hil:
        proxy = RemoteHilItem.from_parent(item.parent, name=item.name)
        proxy.own_markers.extend(item.iter_markers())  # the tier (tests/conftest.py) and more
        proxy.session_runner = runner
        proxies[id(item)] = proxy
    items[:] = [proxies.get(id(i), i) for i in items]


# --- fixtures used by the HIL tests (inside the rig) ---------------------------------------


@pytest.fixture
def run_dir(request: pytest.FixtureRequest) -> Iterator[Path]:
    """out/<session>/<test name>/ for this test's logs."""
    yield hil_drivers.out_dir_for(request.node.name)


@pytest.fixture(autouse=True)
def hosts_closed(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """A test that fails inside its rig never reaches its host.close(): that Host would go on
    sending HOST_HEARTBEAT with its own session on vcan0 into every later test, a second live
    host for each of them (HOST_SESSION, counter errors on the heartbeat channel). Every Host
    the test's own thread opened is closed when the test ends, however it ended (the chamber
    step's Host lives in its own thread across tests and closes itself)."""
    from rig_host.hil import session

    opened: list[session.Host] = []
    init = session.Host.__init__
    test_thread = threading.current_thread()

    def tracked_init(self: session.Host, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        if threading.current_thread() is test_thread:
            opened.append(self)

    monkeypatch.setattr(session.Host, "__init__", tracked_init)
    yield
    for host in opened:
        host.close()
