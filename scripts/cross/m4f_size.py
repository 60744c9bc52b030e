#!/usr/bin/env python3
"""Flash and static-RAM use of the Cortex-M4F image (`make cross-m4f`), against the goals."""

from __future__ import annotations

import argparse
import subprocess
import sys

FLASH_SECTIONS = (".isr_vector", ".text", ".rodata", ".ARM.exidx", ".data")
RAM_SECTIONS = (".data", ".bss")


def sections(elf: str) -> dict[str, int]:
    out = subprocess.run(
        ["arm-none-eabi-size", "-A", "-d", elf], capture_output=True, text=True, check=True
    ).stdout
    sizes: dict[str, int] = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    return sizes


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("elf")
    ap.add_argument("--flash-goal", type=int, default=20480)
    ap.add_argument("--ram-goal", type=int, default=4096)
    a = ap.parse_args()
    s = sections(a.elf)
    flash = sum(s.get(k, 0) for k in FLASH_SECTIONS)
    ram = sum(s.get(k, 0) for k in RAM_SECTIONS)
    stack = s.get(".stack", 0)
    ok_f = "ok" if flash <= a.flash_goal else "OVER GOAL"
    ok_r = "ok" if ram <= a.ram_goal else "OVER GOAL"
    print(f"cortex-m4f: flash {flash} B (goal <= {a.flash_goal} B: {ok_f}); static RAM {ram} B ")
    print(f"            (.data + .bss, goal <= {a.ram_goal} B: {ok_r}); stack reserve {stack} B")
    return 0


if __name__ == "__main__":
    sys.exit(main())
