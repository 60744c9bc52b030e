"""Progress on long work: N of M and time left on a terminal, nothing when not on one."""

from __future__ import annotations

import fcntl
import os
import pty
import select
import struct
import subprocess
import sys
import termios

from rig_host import progress

LOOP = (
    "import time\n"
    "from rig_host import progress\n"
    "for i in progress.each(range(3), 3, 'rig demo'): time.sleep(0.05)\n"
)


def run_on_a_terminal(code: str) -> str:
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    proc = subprocess.Popen([sys.executable, "-c", code], stdin=slave, stdout=slave, stderr=slave)
    os.close(slave)
    out = b""
    while True:
        ready, _, _ = select.select([master], [], [], 1.0)
        if ready:
            try:
                data = os.read(master, 4096)
            except OSError:  # the terminal closed with the process
                break
            if not data:
                break
            out += data
        elif proc.poll() is not None:
            break
    proc.wait(timeout=60)
    os.close(master)
    return out.decode(errors="replace")


def test_a_terminal_sees_n_of_m_and_time_left():
    text = run_on_a_terminal(LOOP)
    assert "rig demo: 0/3 runs" in text and "rig demo: 3/3 runs" in text
    assert "left" in text


def test_quiet_when_not_on_a_terminal():
    got = subprocess.run([sys.executable, "-c", LOOP], capture_output=True, text=True)
    assert got.returncode == 0 and got.stderr == "" and got.stdout == ""


def test_each_yields_every_item_in_order(capsys):
    assert list(progress.each(iter("abc"), 3, "x")) == ["a", "b", "c"]
    assert capsys.readouterr().err == ""  # pytest's stderr is no terminal
