"""The CAN bus options of every `rig` command, in python-can's own convention
(`can.cli.add_bus_arguments`, as `python -m can.logger` / `can.viewer` take them):

  -i/--interface socketcan|virtual|pcan|kvaser|...   -c/--channel vcan0|PCAN_USBBUS1|0|...
  -b/--bitrate 1000000   --fd   --data-bitrate N   --timing ...   --bus-kwargs KEY=VALUE...

Without -i, python-can's configuration (~/.canrc, $CAN_INTERFACE) decides, else
socketcan. On SocketCAN the rig's own `RigSocketcanBus` opens the channel (it counts kernel
drops; socketcan_adapter.py), every other interface goes through `can.Bus`. A bus that
cannot be opened is a `RigError` that names the interface and channel and says what to do
for the error it met (no AF_CAN in this kernel, no such device, link down, a missing
driver, a missing bitrate).
"""

from __future__ import annotations

import argparse
import errno
from dataclasses import dataclass, field
from typing import Any

import can
import can.cli

from rig_host.errors import RigError

DEFAULT_INTERFACE = "socketcan"
BUS_KEYWORDS = ("bitrate", "fd", "data_bitrate", "timing", "bus_kwargs")


@dataclass
class BusSpec:
    interface: str
    channel: str
    config: dict[str, Any] = field(default_factory=dict)  # bitrate, fd, ... for can.Bus

    def __str__(self) -> str:
        extra = "".join(f" {k}={v}" for k, v in self.config.items())
        return f"{self.interface}:{self.channel}{extra}"


def add_bus_options(parser: argparse.ArgumentParser, title: str = "CAN bus (python-can)") -> None:
    """python-can's bus options on `parser`."""
    can.cli.add_bus_arguments(parser, group_title=title)


def _configured_interface() -> str | None:
    try:
        cfg = can.util.load_config()
    except (can.CanInterfaceNotImplementedError, ValueError, OSError):
        return None
    iface = cfg.get("interface")
    return str(iface) if iface else None


def bus_spec(ns: argparse.Namespace) -> BusSpec | None:
    """The bus the options name, or None when no channel was given."""
    channel = getattr(ns, "channel", None)
    if channel is None:
        if hasattr(ns, "interface") and ns.interface != "virtual":
            raise RigError(f"-i {ns.interface} needs -c/--channel CHANNEL")
        if not hasattr(ns, "interface"):
            return None
        channel = "rig"  # a virtual bus is named by its channel: any name will do
    interface = getattr(ns, "interface", None) or _configured_interface() or DEFAULT_INTERFACE
    config: dict[str, Any] = {}
    for key in BUS_KEYWORDS:
        if hasattr(ns, key):
            value = getattr(ns, key)
            if key == "bus_kwargs":
                config.update(value)
            else:
                config[key] = value
    return BusSpec(interface, str(channel), config)


def _hint(spec: BusSpec, exc: BaseException) -> str:
    code = getattr(exc, "errno", None)
    if code is None and isinstance(exc.__cause__, OSError):
        code = exc.__cause__.errno
    if spec.interface == "socketcan":
        if code == errno.EAFNOSUPPORT:
            return (
                "this kernel has no SocketCAN (AF_CAN): run inside the rig VM "
                "(scripts/hil/run), or use another python-can interface (-i virtual -c NAME; "
                "-i pcan -c PCAN_USBBUS1 -b 1000000; -i kvaser -c 0 -b 1000000)"
            )
        if code in (errno.ENODEV, errno.ENXIO):
            return (
                f"no CAN interface {spec.channel}: for a virtual one `sudo modprobe vcan && "
                f"sudo ip link add dev {spec.channel} type vcan && sudo ip link set "
                f"{spec.channel} up`; `ip -brief link` lists the interfaces"
            )
        if code == errno.ENETDOWN:
            return f"{spec.channel} is down: `sudo ip link set {spec.channel} up`"
        if code in (errno.EPERM, errno.EACCES):
            return "not allowed to open a raw CAN socket here (permissions / namespace)"
    text = str(exc).lower()
    if isinstance(exc, can.CanInterfaceNotImplementedError | NameError | ImportError) or any(
        w in text for w in ("library", "unavailable", "not installed", "dll")
    ):
        return (
            f"python-can cannot use interface {spec.interface!r} here: its vendor driver "
            f"library is not installed (python-can's interface docs name it)"
        )
    if "bitrate" in text or (
        spec.interface not in ("socketcan", "virtual") and "bitrate" not in spec.config
    ):
        return "a hardware adapter needs its bitrate: -b 1000000 (the rig's bus)"
    return (
        "check -i/--interface and -c/--channel (python-can's names: socketcan vcan0, "
        "virtual NAME, pcan PCAN_USBBUS1, kvaser 0, ...)"
    )


def open_bus(spec: BusSpec, **kwargs: Any) -> can.BusABC:
    """Open the bus (`kwargs`: can_filters, ... for the bus class)."""
    try:
        if spec.interface == "socketcan":
            from rig_host.socketcan_adapter import RigSocketcanBus

            return RigSocketcanBus(spec.channel, **kwargs)
        return can.Bus(interface=spec.interface, channel=spec.channel, **spec.config, **kwargs)
    except Exception as exc:  # python-can's drivers fail in many ways (even NameError)
        detail = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise RigError(
            f"cannot open CAN bus {spec}: {detail} -- {_hint(spec, exc)}", exit_code=3
        ) from None
