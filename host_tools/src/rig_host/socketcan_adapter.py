"""SocketCAN raw-socket bus for the bridge: the only file here that touches Linux sockets.

python-can's own `socketcan` bus cannot report kernel drops: it asks for exactly one
ancillary item (the timestamp) and asserts on it, so SO_RXQ_OVFL cannot be enabled on its
socket. This bus enables it, sizes the receive buffer for bursts (SO_RCVBUFFORCE when
permitted, else SO_RCVBUF up to net.core.rmem_max), and keeps the kernel's cumulative drop
count in `kernel_drops`. It is a `can.BusABC`, so the bridge code is the same as on the
`virtual` bus used in the unit tests.
"""

from __future__ import annotations

import select
import socket
import struct
import time
from typing import Any

import can

SO_RXQ_OVFL = 40  # <asm-generic/socket.h>
SO_TIMESTAMPNS = 35
SO_RCVBUFFORCE = 33
CAN_RAW = 1
SOL_CAN_RAW = 101
CAN_RAW_FILTER = 1
CAN_RAW_ERR_FILTER = 2
CAN_ERR_MASK = 0x1FFFFFFF
CAN_EFF_FLAG = 0x80000000
CAN_RTR_FLAG = 0x40000000
CAN_ERR_FLAG = 0x20000000
_FRAME = struct.Struct("=IB3x8s")
_ANC_SIZE = socket.CMSG_SPACE(16) + socket.CMSG_SPACE(4)


def parse_ancillary(ancdata: list[tuple[int, int, bytes]]) -> tuple[float | None, int | None]:
    """(timestamp [s] or None, cumulative SO_RXQ_OVFL drop count or None) from recvmsg."""
    ts: float | None = None
    drops: int | None = None
    for level, kind, data in ancdata:
        if level != socket.SOL_SOCKET:
            continue
        if kind == SO_TIMESTAMPNS and len(data) >= 16:
            sec, nsec = struct.unpack_from("=qq", data)
            ts = sec + nsec * 1e-9
        elif kind == SO_RXQ_OVFL and len(data) >= 4:
            (drops,) = struct.unpack_from("=I", data)
    return ts, drops


class RigSocketcanBus(can.BusABC):
    """Classic CAN on a SocketCAN interface with drop counting (see module docstring)."""

    def __init__(self, channel: str, rcvbuf_bytes: int = 16 * 1024 * 1024, **kwargs: Any) -> None:
        """`rcvbuf_bytes`: receive buffer to ask for (0 = the kernel's default)."""
        self.channel = channel
        self.channel_info = f"socketcan (rig) {channel}"
        self.kernel_drops = 0
        self.rcvbuf_bytes = 0
        if not hasattr(socket, "AF_CAN"):
            raise can.CanInterfaceNotImplementedError("this Python has no AF_CAN")
        try:
            self.socket = socket.socket(socket.AF_CAN, socket.SOCK_RAW, CAN_RAW)
        except OSError as exc:
            raise can.CanInterfaceNotImplementedError(
                f"cannot open a CAN socket ({exc.strerror}): the kernel has no SocketCAN"
            ) from exc
        if rcvbuf_bytes:  # 0: the kernel's default size
            try:
                self.socket.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, rcvbuf_bytes)
            except OSError:
                self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf_bytes)
        # The kernel reports twice the usable size; keep what it reports.
        self.rcvbuf_bytes = self.socket.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
        self.socket.setsockopt(socket.SOL_SOCKET, SO_RXQ_OVFL, 1)
        self.socket.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
        self.socket.setsockopt(SOL_CAN_RAW, CAN_RAW_ERR_FILTER, CAN_ERR_MASK)
        try:
            self.socket.bind((channel,))
        except OSError as exc:
            self.socket.close()
            raise can.CanInitializationError(
                f"cannot bind to CAN interface {channel!r}: {exc.strerror}"
            ) from exc
        super().__init__(channel=channel, **kwargs)

    def fileno(self) -> int:
        return self.socket.fileno()

    def _apply_filters(self, filters: can.typechecking.CanFilters | None) -> None:
        """Install `can_filters` as kernel filters (CAN_RAW_FILTER): frames that match none
        never wake this process. python-can still checks them again in software."""
        if not filters:
            return
        packed = b"".join(
            struct.pack(
                "=II",
                f["can_id"] | (CAN_EFF_FLAG if f.get("extended") else 0),
                f["can_mask"] | (CAN_EFF_FLAG if "extended" in f else 0),
            )
            for f in filters
        )
        self.socket.setsockopt(SOL_CAN_RAW, CAN_RAW_FILTER, packed)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        try:
            ready, _, _ = select.select([self.socket], [], [], timeout)
            if not ready:
                return None, False
            frame, anc, _flags, _addr = self.socket.recvmsg(16, _ANC_SIZE)
        except OSError as exc:
            raise can.CanOperationError(f"receive on {self.channel}: {exc.strerror}") from exc
        ts, drops = parse_ancillary(anc)
        if drops is not None:
            self.kernel_drops = drops
        can_id, dlc, data = _FRAME.unpack(frame)
        msg = can.Message(
            timestamp=ts if ts is not None else time.time(),
            arbitration_id=can_id & (0x1FFFFFFF if can_id & CAN_EFF_FLAG else 0x7FF),
            is_extended_id=bool(can_id & CAN_EFF_FLAG),
            is_remote_frame=bool(can_id & CAN_RTR_FLAG),
            is_error_frame=bool(can_id & CAN_ERR_FLAG),
            dlc=dlc,
            data=data[: min(dlc, 8)],
            channel=self.channel,
        )
        return msg, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        can_id = msg.arbitration_id | (CAN_EFF_FLAG if msg.is_extended_id else 0)
        frame = _FRAME.pack(can_id, msg.dlc, bytes(msg.data).ljust(8, b"\0"))
        try:
            if timeout is not None:
                _, ready, _ = select.select([], [self.socket], [], timeout)
                if not ready:
                    raise can.CanOperationError(f"send on {self.channel}: timed out")
            self.socket.send(frame)
        except OSError as exc:
            raise can.CanOperationError(f"send on {self.channel}: {exc.strerror}") from exc

    def shutdown(self) -> None:
        super().shutdown()
        self.socket.close()
