#!/usr/bin/env python3
"""Deepest stack chain from gcc's -fcallgraph-info=su files (make bench-firmware).

Each object compiled with -fstack-usage -fcallgraph-info=su has a .ci file (VCG graph): one
node per function with its own frame ("N bytes (static)"; "dynamic" when it has a
variable-size frame) and one edge per call. The files of one image are joined by function
name (file-local functions keep their "file:name" titles), and the deepest chain from a root
is the largest sum of frames along any call path. Functions without a .ci file (newlib:
memcpy, memset, roundf, floorf) and indirect calls count 0 bytes; the report names them so a
reader can add the board's transmit function and the library's leaf frames.

    stack_depth.py DIR... --root ctrl_step --root rig_node_step
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"(.*?)\}')
EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
FRAME = re.compile(r"\\n(\d+) bytes \((static|dynamic[^)]*)\)")


@dataclass
class Graph:
    frame: dict[str, int] = field(default_factory=dict)
    dynamic: set[str] = field(default_factory=set)
    calls: dict[str, set[str]] = field(default_factory=dict)


def load(dirs: list[Path]) -> Graph:
    g = Graph()
    for d in dirs:
        for ci in sorted(d.rglob("*.ci")):
            text = ci.read_text()
            for title, label, _ in NODE.findall(text):
                m = FRAME.search(label)
                if m:
                    g.frame[title] = int(m.group(1))
                    if m.group(2) != "static":
                        g.dynamic.add(title)
            for src, dst in EDGE.findall(text):
                g.calls.setdefault(src, set()).add(dst)
    return g


def deepest(g: Graph, fn: str, path: tuple[str, ...] = ()) -> tuple[int, list[str]]:
    """(bytes, chain) of the deepest path from fn; a recursive call ends the path."""
    if fn in path:
        return 0, [fn + " (recursion)"]
    best, chain = 0, []
    for callee in sorted(g.calls.get(fn, ())):
        depth, sub = deepest(g, callee, (*path, fn))
        if depth > best or not chain:
            best, chain = depth, sub
    return g.frame.get(fn, 0) + best, [fn, *chain]


def unmeasured(g: Graph, root: str) -> list[str]:
    """Callees reachable from root that have no frame figure (library, indirect calls)."""
    seen, todo, out = set(), [root], set()
    while todo:
        fn = todo.pop()
        if fn in seen:
            continue
        seen.add(fn)
        if fn not in g.frame:
            out.add(fn)
        todo.extend(g.calls.get(fn, ()))
    return sorted(out)


def short(name: str) -> str:
    return name.rsplit(":", 1)[-1]


def report(g: Graph, roots: list[str]) -> list[tuple[str, int, list[str], list[str]]]:
    rows = []
    for root in roots:
        if root not in g.frame:
            raise SystemExit(f"stack_depth: no .ci entry for {root}")
        depth, chain = deepest(g, root)
        rows.append((root, depth, [short(c) for c in chain], unmeasured(g, root)))
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--root", action="append", required=True)
    a = ap.parse_args()
    g = load(a.dirs)
    for root, depth, chain, extra in report(g, a.root):
        print(f"{root}: {depth} B  {' > '.join(chain)}")
        if extra:
            print(f"    + not measured: {', '.join(short(e) for e in extra)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
