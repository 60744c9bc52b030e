"""The one qemu command line of the emulated Cortex-M4F (tests/run_tests.py, make bench-firmware).

QEMU's Arm MPS2 board with the AN386 Cortex-M4 image (firmware/boards/mps2_an386), no display,
no monitor, no serial port, semihosting on (stdio and exit status of the program go to qemu's).
"""

from __future__ import annotations

QEMU = "qemu-system-arm"


def command(elf: str, *, icount: bool = False, args: list[str] | None = None) -> list[str]:
    """Run `elf`; icount: 1 ns of virtual time per instruction; args: its command line."""
    cmd = [QEMU, "-M", "mps2-an386", "-display", "none", "-monitor", "none", "-serial", "none"]
    if icount:
        cmd += ["-icount", "shift=0"]
    cmd += ["-semihosting", "-kernel", elf]
    if args:
        cmd += ["-append", " ".join(args)]
    return cmd
