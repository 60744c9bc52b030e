"""Raw SocketCAN sockets that lose nothing silently: sized buffers and the kernel drop count.

A raw CAN socket with the default receive buffer keeps only a few hundred frames; a burst
beyond that is dropped by the kernel without telling the reader, unless the reader asks
for ``SO_RXQ_OVFL``. Then every received message carries, as ancillary data, the number of
frames the kernel dropped on that socket so far. :class:`RawCan` sets both up and keeps the
counter, so a test can assert ``received + dropped == sent``.

Standard library only (usable in the VM before anything else is installed).
"""

from __future__ import annotations

import select
import socket
import struct
import time
from dataclasses import dataclass

SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)
SO_RCVBUFFORCE = getattr(socket, "SO_RCVBUFFORCE", 33)
SO_TIMESTAMP = getattr(socket, "SO_TIMESTAMP", 29)
CAN_FRAME = struct.Struct("=IB3x8s")  # struct can_frame: id, dlc, pad, data[8]
CAN_EFF_FLAG = 0x80000000
CAN_RTR_FLAG = 0x40000000
CAN_ERR_FLAG = 0x20000000
BIG_BUFFER = 16 * 1024 * 1024


@dataclass(frozen=True)
class Frame:
    """One classic CAN frame as read from the socket, with the kernel's receive time."""

    can_id: int  # 11- or 29-bit identifier, flags stripped
    data: bytes  # the first ``dlc`` bytes
    t_s: float  # receive time, CLOCK_REALTIME [s] (SO_TIMESTAMP, like candump)
    extended: bool = False


class RawCan:
    """A raw CAN socket on ``iface``; ``rcvbuf`` bytes of receive buffer (0 = kernel default).

    ``dropped`` is the kernel's cumulative drop count for this socket (``SO_RXQ_OVFL``), as
    of the last received frame. ``actual_rcvbuf`` is what the kernel granted (it doubles the
    request and caps it at ``net.core.rmem_max`` unless ``SO_RCVBUFFORCE`` is allowed).
    """

    def __init__(
        self,
        iface: str = "vcan0",
        rcvbuf: int = BIG_BUFFER,
        loopback: bool = True,
        ids: tuple[int, ...] | None = None,
    ) -> None:
        """``ids``: receive only these 11-bit IDs (kernel filter); None = everything."""
        self.sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        if ids is not None:
            mask = 0x7FF | CAN_EFF_FLAG | CAN_RTR_FLAG
            filters = b"".join(struct.pack("=II", i, mask) for i in ids)
            self.sock.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FILTER, filters)
        if rcvbuf:
            try:
                self.sock.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, rcvbuf)
            except OSError:
                self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.setsockopt(socket.SOL_SOCKET, SO_RXQ_OVFL, 1)
        self.sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMP, 1)
        if not loopback:
            self.sock.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_RECV_OWN_MSGS, 0)
        self.sock.bind((iface,))
        self.actual_rcvbuf = self.sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
        self.dropped = 0
        self.received = 0
        self.sent = 0

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> RawCan:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def send(self, can_id: int, data: bytes, dlc: int | None = None) -> None:
        """Send one frame. ``dlc`` may differ from len(data) to forge wrong-DLC frames."""
        n = len(data) if dlc is None else dlc
        raw_id = can_id | (CAN_EFF_FLAG if can_id > 0x7FF else 0)
        self.sock.send(CAN_FRAME.pack(raw_id, n, data.ljust(8, b"\0")[:8]))
        self.sent += 1

    def recv(self, timeout_s: float | None = None) -> Frame | None:
        """Next frame, or None after ``timeout_s`` without one (None timeout: block)."""
        if timeout_s is not None:
            ready, _, _ = select.select([self.sock], [], [], timeout_s)
            if not ready:
                return None
        anc_size = socket.CMSG_SPACE(4) + socket.CMSG_SPACE(16)
        raw, ancdata, _flags, _addr = self.sock.recvmsg(CAN_FRAME.size, anc_size)
        t_s = time.time()
        for level, kind, value in ancdata:
            if level == socket.SOL_SOCKET and kind == SO_RXQ_OVFL and len(value) >= 4:
                self.dropped = struct.unpack("=I", value[:4])[0]
            elif level == socket.SOL_SOCKET and kind == SO_TIMESTAMP and len(value) >= 16:
                sec, usec = struct.unpack("=qq", value[:16])
                t_s = sec + usec * 1e-6
        raw_id, dlc, data = CAN_FRAME.unpack(raw)
        self.received += 1
        extended = bool(raw_id & CAN_EFF_FLAG)
        can_id = raw_id & (0x1FFFFFFF if extended else 0x7FF)
        return Frame(can_id, data[: min(dlc, 8)], t_s, extended)

    def drain(self, idle_s: float = 0.2) -> list[Frame]:
        """Read until the bus has been quiet for ``idle_s``."""
        frames = []
        while (frame := self.recv(idle_s)) is not None:
            frames.append(frame)
        return frames
