"""A progress bar on stderr for long work; silent when stderr is not a terminal."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")


def progress(items: Iterable[T], label: str, show: bool = True) -> Iterator[T]:
    """Iterate ``items`` with a bar (done / total, rate, ETA) when stderr is a TTY."""
    enabled = show and sys.stderr.isatty()
    total = len(items) if hasattr(items, "__len__") else None  # type: ignore[arg-type]
    yield from tqdm(
        items,
        desc=label,
        total=total,
        disable=not enabled,
        unit="chunk",
        file=sys.stderr,
        leave=False,
    )
