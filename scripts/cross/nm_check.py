#!/usr/bin/env python3
"""Check the symbols of a cross build with nm (run by `make cross`).

  --forbid GLOB    no symbol of the files may match GLOB (defined or not), e.g. the
                   Cortex-M4F image must not contain software double ('__aeabi_d*'),
                   64-bit division ('__aeabi_*ldivmod') or float->64-bit ('__aeabi_f2*lz')
  --allow NAMES    every undefined symbol of the files together (after resolving the ones
                   they define for each other) must match one of the comma-separated names
                   or globs ('ds_hal_*'): the externals a freestanding board build may call

One line per offending symbol, naming the file that has or needs it; exit 1 if any.
"""

from __future__ import annotations

import argparse
import fnmatch
import subprocess
import sys


def symbols(nm: str, path: str) -> list[tuple[str, str, str]]:
    """(file, type letter, name) for every symbol nm lists ('U' = undefined)."""
    out = subprocess.run([nm, "-A", path], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"nm_check: {nm} {path}: {out.stderr.strip()}")
    rows = []
    for line in out.stdout.splitlines():
        where, _, rest = line.rpartition(":")
        parts = rest.split()
        if len(parts) == 2:
            rows.append((where, parts[0], parts[1]))
        elif len(parts) == 3:
            rows.append((where, parts[1], parts[2]))
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--nm", default="nm")
    ap.add_argument("--forbid", action="append", default=[], metavar="GLOB")
    ap.add_argument("--allow", action="append", default=None, metavar="NAMES")
    ap.add_argument("--what", default="", help="name of the build in the messages")
    a = ap.parse_args()
    rows = [r for f in a.files for r in symbols(a.nm, f)]
    what = a.what or a.files[0]
    bad = 0
    for glob in a.forbid:
        for where, _, name in rows:
            if fnmatch.fnmatchcase(name, glob):
                print(f"{what}: forbidden symbol {name} ({glob}) in {where}")
                bad += 1
    if a.allow is not None:
        allowed = {n for item in a.allow for n in item.split(",") if n}
        defined = {name for _, kind, name in rows if kind not in "Uuvw"}
        for where, kind, name in rows:
            ok = any(fnmatch.fnmatchcase(name, pattern) for pattern in allowed)
            if kind == "U" and name not in defined and not ok:
                print(f"{what}: external {name} needed by {where} is not in the allowed list")
                bad += 1
    if bad:
        return 1
    checks = []
    if a.forbid:
        checks.append(f"none of {' '.join(a.forbid)}")
    if a.allow is not None:
        used = sorted({n for _, k, n in rows if k == "U" and n not in defined})
        checks.append(f"externals {' '.join(used) or '(none)'}")
    print(f"{what}: {'; '.join(checks)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
