"""The rig environment itself: vcan0 carries frames, bursts arrive whole, drops are counted."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import can
from rig_host.socketcan_adapter import RigSocketcanBus

BURST = 1000
BIG_BUFFER = 16 * 1024 * 1024


def frame(can_id: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=can_id, is_extended_id=False, data=data)


def drain(bus: RigSocketcanBus, idle_s: float = 0.5) -> list[can.Message]:
    """Read until the bus has been quiet for ``idle_s``."""
    frames = []
    while (msg := bus.recv(idle_s)) is not None:
        frames.append(msg)
    return frames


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
        RigSocketcanBus("vcan0", rcvbuf_bytes=BIG_BUFFER) as big,
        RigSocketcanBus("vcan0", rcvbuf_bytes=0) as small,
        RigSocketcanBus("vcan0", rcvbuf_bytes=0) as tx,
    ):
        assert big.rcvbuf_bytes >= BIG_BUFFER, big.rcvbuf_bytes
        for i in range(BURST):
            tx.send(frame(0x321, i.to_bytes(4, "little") + b"\xa5\x5a\x00\xff"))
        got = drain(big)
        small_got = drain(small)
        # The drop count rides on each frame as of its enqueueing: one more frame after the
        # burst brings the final count.
        tx.send(frame(0x7FF, b"sync"))
        assert big.recv(2.0) is not None and small.recv(2.0) is not None
        seq = [int.from_bytes(f.data[:4], "little") for f in got]
        assert len(got) == BURST, f"{len(got)}/{BURST} arrived, kernel dropped {big.kernel_drops}"
        assert seq == list(range(BURST))
        assert big.kernel_drops == 0

        print(
            f"default buffer ({small.rcvbuf_bytes} B): {len(small_got)}/{BURST} arrived, "
            f"SO_RXQ_OVFL reports {small.kernel_drops} dropped"
        )
        assert len(small_got) < BURST, "the default buffer should overflow on this burst"
        assert len(small_got) + small.kernel_drops == BURST
