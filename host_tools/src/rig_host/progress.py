"""Progress on long work: N of M done, elapsed and time left, on stderr (tqdm).

Quiet when stderr is not a terminal (CI logs, pipes, `make test`): tqdm's `disable=None`.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")


def bar(total: int, desc: str, unit: str = "run") -> tqdm:
    """A progress bar of `total` steps (`.update()` per step, `.close()` at the end)."""
    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        disable=None,  # None: off when stderr is not a terminal
        dynamic_ncols=True,
        bar_format="{desc}: {n_fmt}/{total_fmt} {unit}s |{bar}| {elapsed}, {remaining} left",
    )


def each(items: Iterable[T], total: int, desc: str, unit: str = "run") -> Iterator[T]:
    """`items`, with a bar that moves on after each one is done."""
    b = bar(total, desc, unit)
    try:
        for item in items:
            yield item
            b.update(1)
    finally:
        b.close()
