#!/usr/bin/env python3
"""Cost of the controller on its targets (`make bench-firmware`): instructions, stack, memory.

- x86-64: build/firmware/bench/bench_fw under valgrind --tool=callgrind, collecting only
  inside node_ticks() (one controller tick: frame validation + decoding + ctrl_step + packing
  the outgoing frames; the synthetic plant packs its frames outside the measurement) and
  inside core_steps() (ctrl_step alone).
- Cortex-M4F: the same program built for the emulated mps2-an386 board, run under
  `qemu-system-arm -icount shift=0` (the virtual clock advances 1 ns per executed guest
  instruction); the board's hooks read a 25 MHz timer around the same two calls and measure
  the instructions per timer count on a loop of known length.
  Both count N and 2N ticks and take the difference, so the 3310 warm-up ticks drop out.
- Stack: the deepest call chain from gcc's -fstack-usage/-fcallgraph-info of the M4F objects
  (stack_depth.py), for ctrl_step, rig_node_step, rig_node_rx and the image's main loop plus
  its deepest interrupt.
- Flash and static RAM of the M4F image (build/cortex-m4f/rig_fw.elf).

A benchmark: it prints the figures and the goals, it is not a test. With --doc FILE it also
writes the table between the bench-firmware markers of FILE (firmware/README.md).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from fractions import Fraction
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts" / "cross"))

import m4f_size
import qemu_m4f
import stack_depth

GOAL = 5000
FLASH_GOAL = 20480
RAM_GOAL = 4096
M4F_LINE = re.compile(r"bench-m4f node (\d+) core (\d+) calibration (\d+)/(\d+)")
BEGIN = "<!-- bench-firmware:begin (written by make bench-firmware) -->"
END = "<!-- bench-firmware:end -->"


class BenchError(Exception):
    """A measurement that could not be taken (the bench program failed)."""


def callgrind(binary: Path, func: str, ticks: int) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        proc = subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                f"--toggle-collect={func}",
                f"--callgrind-out-file={out}",
                str(binary),
                str(ticks),
            ],
            capture_output=True,
            text=True,
        )
        if proc.returncode != 0:
            last = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
            raise BenchError(f"{binary} {ticks} under callgrind failed: {last}")
        text = out.read_text()
    m = re.search(r"^(?:summary|totals):\s+(\d+)", text, re.MULTILINE)
    if m is None:
        raise BenchError("no totals in the callgrind output")
    return int(m.group(1))


def m4f_run(elf: Path, ticks: int) -> tuple[Fraction, Fraction]:
    """(node, core) instructions of one run of the M4F bench with `ticks` measured ticks."""
    proc = subprocess.run(
        qemu_m4f.command(str(elf), icount=True, args=[str(ticks)]),
        capture_output=True,
        text=True,
        timeout=600,
    )
    m = M4F_LINE.search(proc.stdout)
    if proc.returncode != 0 or m is None:
        last = ((proc.stdout + proc.stderr).strip().splitlines() or ["(no output)"])[-1]
        raise BenchError(f"{elf}: exit {proc.returncode}: {last}")
    # whole under -icount; the timer reads at each end of the calibration loop fall at any
    # phase of a count, so the ratio is within one count of it (1 in 50000)
    measured = Fraction(int(m.group(3)), int(m.group(4)))
    per_count = Fraction(round(measured))
    if per_count == 0 or abs(measured / per_count - 1) > Fraction(1, 10000):
        raise BenchError(f"{elf}: {float(measured):.3f} instructions per timer count (no -icount?)")
    return int(m.group(1)) * per_count, int(m.group(2)) * per_count


def table(rows: list[tuple[str, str, str, str]]) -> str:
    head = ("", "x86-64 (callgrind, -O2)", "Cortex-M4F (qemu -icount, -Os)", "M4F / x86-64")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--ticks", type=int, default=20000)
    ap.add_argument("--doc", type=Path, help="write the table into this Markdown file")
    a = ap.parse_args()
    build = Path(a.build)
    binary = build / "firmware" / "bench" / "bench_fw"
    m4_dir = build / "cortex-m4f"
    n = a.ticks

    host_node = (callgrind(binary, "node_ticks", 2 * n) - callgrind(binary, "node_ticks", n)) / n
    host_core = (callgrind(binary, "core_steps", 2 * n) - callgrind(binary, "core_steps", n)) / n
    if shutil.which(qemu_m4f.QEMU) is None:
        print("bench-firmware: qemu-system-arm not found (scripts/bootstrap.sh installs it)")
        return 1
    n1, c1 = m4f_run(m4_dir / "bench" / "bench_fw.elf", n)
    n2, c2 = m4f_run(m4_dir / "bench" / "bench_fw.elf", 2 * n)
    m4_node = float((n2 - n1) / n)
    m4_core = float((c2 - c1) / n)

    image = m4_dir / "rig_fw.elf"
    sizes = m4f_size.sections(str(image))
    flash = sum(sizes.get(k, 0) for k in m4f_size.FLASH_SECTIONS)
    ram = sum(sizes.get(k, 0) for k in m4f_size.RAM_SECTIONS)
    reserve = sizes.get(".stack", 0)
    fw = m4_dir / "firmware"
    portable = [fw / "core", fw / "node", fw / "protocol", m4_dir / "gen"]
    graph = stack_depth.load([*portable, fw / "boards" / "cortex_m4f"])
    tick_roots = ["ctrl_step", "rig_node_step", "rig_node_rx"]
    stacks = stack_depth.report(graph, [*tick_roots, "main"])
    isr = max(
        (stack_depth.deepest(graph, r)[0] for r in ("SysTick_Handler", "CAN1_RX0_IRQHandler")),
        default=0,
    )
    # an interrupt stacks its 8-word frame (+18 FP words with lazy stacking: 104 B) on top
    exc_frame = 104
    worst = max(d for _, d, _, _ in stacks) + exc_frame + isr

    rows = [
        (
            "instructions per 1 kHz tick (node: rx ~2.2 frames, ctrl_step, tx 1-3)",
            f"{host_node:.0f}",
            f"{m4_node:.0f}",
            f"{m4_node / host_node:.2f}",
        ),
        (
            "instructions per `ctrl_step`",
            f"{host_core:.0f}",
            f"{m4_core:.0f}",
            f"{m4_core / host_core:.2f}",
        ),
    ]
    out = [table(rows), ""]
    out.append(
        f"Cortex-M4F image (`rig_fw.elf`, -Os): flash {flash} B ({flash / FLASH_GOAL:.0%} of the "
        f"{FLASH_GOAL} B goal), static RAM {ram} B ({ram / RAM_GOAL:.0%} of {RAM_GOAL} B), "
        f"stack reserve {reserve} B. At 168 MHz one tick is {m4_node:.0f} instructions, "
        f"{m4_node / 168e6 * 1e6:.1f} us if each took one cycle ({m4_node / 168e3:.1%} of the "
        "1 ms period; loads, branches and float divides take more)."
    )
    out.append("")
    out.append(
        "Stack, deepest chain (M4F frames from -fstack-usage; newlib leaves and the board's "
        "transmit function behind the indirect call count 0 B):"
    )
    out.append("")
    for root, depth, chain, _ in stacks:
        out.append(f"- `{root}`: {depth} B ({' > '.join(chain)})")
    out.append(
        f"- worst case of the image: {worst} B = main's chain + a {exc_frame} B exception frame "
        f"+ the deepest interrupt ({isr} B), {worst / reserve:.0%} of the {reserve} B reserve"
        if reserve
        else f"- worst case of the image: {worst} B"
    )
    text = "\n".join(out)
    verdict = "ok" if max(host_node, m4_node) <= GOAL else "OVER GOAL"
    print(f"bench-firmware (goal <= {GOAL} instructions per tick on both: {verdict})")
    print(text)
    if a.doc:
        doc = a.doc.read_text()
        if BEGIN not in doc or END not in doc:
            print(f"bench-firmware: {a.doc} has no bench-firmware markers", file=sys.stderr)
            return 1
        head, rest = doc.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        a.doc.write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}")
        print(f"bench-firmware: table written to {a.doc}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BenchError as e:
        print(f"bench-firmware: {e}", file=sys.stderr)
        sys.exit(3)
