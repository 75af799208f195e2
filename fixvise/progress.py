"""Progress of long work on stderr: a bar on a terminal, heartbeat lines in logs.

On a terminal :func:`progress` draws a tqdm bar. When stderr is not a terminal (a log
file, a CI job, ``2>log``) a bar's carriage returns make no sense, so a
:class:`Heartbeat` writes one plain line at most every ``interval`` seconds instead:
the stage, done / total, the rate and the time left.
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import IO, TypeVar

T = TypeVar("T")

#: Seconds between two heartbeat lines.
HEARTBEAT_SECONDS = 10.0


def _duration(seconds: float) -> str:
    s = round(seconds)
    if s < 60:
        return f"{s} s"
    m, s = divmod(s, 60)
    if m < 60:
        return f"{m} min {s:02d} s"
    h, m = divmod(m, 60)
    return f"{h} h {m:02d} min"


class Heartbeat:
    """Heartbeat lines for one stage of work: call :meth:`update` with the amount done.

    The first line comes ``interval`` seconds after the start (short work says
    nothing), then at most one per ``interval``.
    """

    def __init__(
        self,
        stage: str,
        total: int | None,
        unit: str,
        interval: float | None = None,
        stream: IO[str] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.stage, self.total, self.unit = stage, total, unit
        self.interval = HEARTBEAT_SECONDS if interval is None else interval
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.start = self._last = clock()

    def line(self, done: int, now: float) -> str:
        """``stage: done/total unit (p%), rate unit/s, ETA t``."""
        elapsed = now - self.start
        rate = done / elapsed if elapsed > 0 else math.nan
        if self.total and self.unit == "%":  # already a percentage: say it once
            head = f"{100 * done / self.total:.0f}%"
        elif self.total:
            head = f"{done}/{self.total} {self.unit} ({100 * done / self.total:.0f}%)"
        else:
            head = f"{done} {self.unit}"
        text = f"{self.stage}: {head}, "
        text += f"{rate:.3g} {self.unit}/s" if math.isfinite(rate) else f"? {self.unit}/s"
        if self.total:
            left = self.total - done
            eta = _duration(left / rate) if rate > 0 and math.isfinite(rate) else "unknown"
            text += f", ETA {eta if left > 0 else '0 s'}"
        return f"{text}, {_duration(elapsed)} elapsed"

    def update(self, done: int) -> None:
        now = self.clock()
        if now - self._last < self.interval:
            return
        self._last = now
        print(self.line(done, now), file=self.stream, flush=True)


@contextlib.contextmanager
def ticking(stage: str, show: bool = True, interval: float | None = None) -> Iterator[None]:
    """Heartbeat lines for one step whose progress cannot be counted (a vectorised
    computation): ``stage: running, t elapsed`` every ``interval`` seconds while the
    block runs, in logs only (a terminal shows nothing either)."""
    every = HEARTBEAT_SECONDS if interval is None else interval
    if not show or sys.stderr.isatty() or every <= 0:
        yield
        return
    stop = threading.Event()
    start = time.monotonic()

    def tick() -> None:
        while not stop.wait(every):
            elapsed = _duration(time.monotonic() - start)
            print(f"{stage}: running, {elapsed} elapsed", file=sys.stderr, flush=True)

    t = threading.Thread(target=tick, name="fixvise-heartbeat", daemon=True)
    t.start()
    try:
        yield
    finally:
        stop.set()
        t.join()


def progress(
    items: Iterable[T],
    label: str,
    show: bool = True,
    interval: float | None = None,
    unit: str = "chunks",
) -> Iterator[T]:
    """Iterate ``items`` with a bar (done / total, rate, ETA) when stderr is a TTY, or
    with heartbeat lines when it is not; nothing when ``show`` is false."""
    total = len(items) if hasattr(items, "__len__") else None  # type: ignore[arg-type]
    if not show:
        yield from items
        return
    if sys.stderr.isatty():
        from tqdm import tqdm

        yield from tqdm(items, desc=label, total=total, unit=unit, file=sys.stderr, leave=False)
        return
    beat = Heartbeat(label, total, unit, interval)
    for done, item in enumerate(items, 1):
        yield item
        beat.update(done)


def stages(show: bool) -> Callable[[Iterable[T], str], Iterator[T]]:
    """:func:`progress` with ``show`` fixed: the ``progress`` argument of
    :func:`enumerator.plan.enumerate_part`."""
    return lambda items, label: progress(items, label, show)
