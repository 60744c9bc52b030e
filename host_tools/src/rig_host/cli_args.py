"""Checked command-line values for `rig`: numbers with a range, output folders and files that
can be written, and an argparse parser whose errors are one line (exit EXIT_USAGE)."""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from rig_host.errors import EXIT_USAGE, RigError


class OneLineParser(argparse.ArgumentParser):
    """argparse with a one-line error ("rig run: error: argument --x: ...") and exit 2."""

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(EXIT_USAGE)


def number(lo: float, hi: float, unit: str = "") -> Callable[[str], float]:
    """An argparse type: a finite number in [lo, hi] (nan, inf and text are refused)."""
    where = f"{lo:g}..{hi:g}" + (f" {unit}" if unit else "")

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number ({where})") from None
        if not math.isfinite(v) or not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} is outside {where}")
        return v

    return parse


def integer(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: an integer in [lo, hi]."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer ({lo}..{hi})") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} is outside {lo}..{hi}")
        return v

    return parse


def out_dir(path: str | Path, opt: str = "--out") -> Path:
    """An output folder that exists (created) and can be written, else a RigError (exit 2)."""
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise RigError(f"{opt} {p}: exists and is not a folder") from None
    except OSError as exc:
        raise RigError(f"{opt} {p}: cannot create the folder: {exc.strerror}") from None
    if not p.is_dir():
        raise RigError(f"{opt} {p}: not a folder")
    if not os.access(p, os.W_OK | os.X_OK):
        raise RigError(f"{opt} {p}: folder not writable")
    return p


def out_file(path: str | Path, opt: str) -> Path:
    """An output file whose folder exists and can be written, else a RigError (exit 2)."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise RigError(f"{opt} {p}: is a folder, not a file")
    if not parent.is_dir():
        raise RigError(f"{opt} {p}: no such folder {parent}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise RigError(f"{opt} {p}: folder {parent} not writable")
    return p


def renamed(parser: argparse.ArgumentParser, old: str, new: str) -> None:
    """Refuse the option `old`, whose name is now `new` (README.md "Flag names"): one line
    naming the new flag and exit 2, never a silent alias. Registered under its exact name, so
    argparse does not take it as an abbreviation of the new one (`--duration` of
    `--duration-s`)."""

    class Refuse(argparse.Action):
        def __call__(
            self,
            p: argparse.ArgumentParser,
            namespace: argparse.Namespace,
            values: object,
            option_string: str | None = None,
        ) -> None:
            p.error(f"{old} is now {new}")

    parser.add_argument(old, nargs="?", action=Refuse, help=argparse.SUPPRESS)
