"""One writer at a time to an SQLite file, woken as soon as the lock is free.

SQLite lets one transaction write at a time. A writer that finds the lock taken is
retried by SQLite's busy handler, which sleeps between attempts (1, 2, 5, 10, ... up to
100 ms), so under contention a writer often wakes well after the lock was freed: with
two local workers storing chunks, that idle time is a good part of what keeps them
from running twice as fast as one. So the store's write units of work
(:meth:`db.store.Store.unit_of_work`) on an SQLite file first take an exclusive
``flock`` on a lock file beside the database (``<database>-writers``), and the kernel
wakes a waiting writer the moment the holder lets go.

SQLite's own locking still guarantees exclusion; the gate only orders the writers
that go through it (any other writer falls back to the busy handler). It is always
taken before SQLite's lock and released after the commit, so the two cannot deadlock.
Within a process the gate is a reentrant lock (threads queue on it; a nested unit of
work in the same thread does not wait for itself), and a forked child opens its own
lock file descriptor (an inherited one would share the parent's lock). Where
``flock`` or the lock file is not available (another OS, a read-only folder) there is
no gate and SQLite's busy handler does the waiting, as before.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator
from pathlib import Path

from sqlalchemy.engine import make_url

try:
    import fcntl
except ImportError:  # pragma: no cover - not on POSIX
    fcntl = None  # type: ignore[assignment]

SUFFIX = "-writers"


class WriteGate:
    """An exclusive lock on one SQLite database's writers (see the module docstring)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._reset()

    def _reset(self) -> None:
        self._lock = threading.RLock()
        self._depth = 0
        self._fd: int | None = None
        self._failed = False
        self._pid = os.getpid()

    def _descriptor(self) -> int | None:
        if self._fd is None and not self._failed:
            try:
                self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
            except OSError:  # e.g. a read-only folder: no gate, the busy handler waits
                self._failed = True
        return self._fd

    @contextlib.contextmanager
    def hold(self) -> Iterator[None]:
        """Hold the gate for the block (reentrant in a thread)."""
        if self._pid != os.getpid():  # a forked child: nothing of the parent's is ours
            self._reset()
        with self._lock:
            fd = self._descriptor() if self._depth == 0 else None
            if fd is not None:
                fcntl.flock(fd, fcntl.LOCK_EX)
            self._depth += 1
            try:
                yield
            finally:
                self._depth -= 1
                if fd is not None:
                    fcntl.flock(fd, fcntl.LOCK_UN)


_GATES: dict[Path, WriteGate] = {}
_GATES_LOCK = threading.Lock()


def write_gate(url: str) -> WriteGate | None:
    """The process's gate for the SQLite file of ``url``; None for other databases
    (PostgreSQL locks rows, not the database), in-memory SQLite, or without ``flock``."""
    if fcntl is None:  # pragma: no cover - not on POSIX
        return None
    u = make_url(url)
    if u.get_backend_name() != "sqlite" or not u.database or u.database == ":memory:":
        return None
    if u.database.startswith("file:"):  # a URI filename: leave it to SQLite
        return None
    path = Path(os.path.abspath(u.database + SUFFIX))
    with _GATES_LOCK:
        gate = _GATES.get(path)
        if gate is None:
            gate = _GATES[path] = WriteGate(path)
        return gate
