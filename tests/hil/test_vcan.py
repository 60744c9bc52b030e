"""The rig environment itself: vcan0 carries frames, bursts arrive whole, drops are counted."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import canraw

BURST = 1000


def test_cansend_candump_round_trip(run_dir: Path) -> None:
    """can-utils on vcan0: a frame sent with cansend is logged by candump, bytes intact."""
    log = run_dir / "candump.log"
    with log.open("w") as out:
        dump = subprocess.Popen(["candump", "-L", "-n", "1", "vcan0"], stdout=out)
        # candump binds asynchronously: keep sending until it has logged one frame.
        deadline = time.monotonic() + 20.0
        while dump.poll() is None and time.monotonic() < deadline:
            subprocess.run(["cansend", "vcan0", "123#DEADBEEF01"], check=True)
            time.sleep(0.2)
        if dump.poll() is None:
            dump.kill()
    assert dump.wait() == 0, "candump got no frame within 20 s"
    fields = log.read_text().split()
    assert fields[1:] == ["vcan0", "123#DEADBEEF01"], log.read_text()


def test_burst_of_1000_frames_arrives_whole_with_large_buffer() -> None:
    """1000 back-to-back frames: a 16 MiB receiver gets all, in order, and reports 0 drops;
    a default-sized receiver on the same bus loses some and SO_RXQ_OVFL accounts for each."""
    with (
        canraw.RawCan("vcan0", rcvbuf=canraw.BIG_BUFFER) as big,
        canraw.RawCan("vcan0", rcvbuf=0) as small,
        canraw.RawCan("vcan0", rcvbuf=0, loopback=False) as tx,
    ):
        assert big.actual_rcvbuf >= canraw.BIG_BUFFER, big.actual_rcvbuf
        for i in range(BURST):
            tx.send(0x321, i.to_bytes(4, "little") + b"\xa5\x5a\x00\xff")
        got = big.drain(0.5)
        small_got = small.drain(0.5)
        # The drop count rides on each frame as of its enqueueing: one more frame after the
        # burst brings the final count.
        tx.send(0x7FF, b"sync")
        assert big.recv(2.0) is not None and small.recv(2.0) is not None
        seq = [int.from_bytes(f.data[:4], "little") for f in got]
        assert len(got) == BURST, f"{len(got)}/{BURST} arrived, kernel dropped {big.dropped}"
        assert seq == list(range(BURST))
        assert big.dropped == 0

        print(
            f"default buffer ({small.actual_rcvbuf} B): {len(small_got)}/{BURST} arrived, "
            f"SO_RXQ_OVFL reports {small.dropped} dropped"
        )
        assert len(small_got) < BURST, "the default buffer should overflow on this burst"
        assert len(small_got) + small.dropped == BURST
