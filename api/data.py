"""What the API reads from the store, as SPEC-8 results and family plans.

Every function takes the request's session. Results carry each configuration's store
id (``"id"``) so that clients can ask for one configuration; rankings and family plans
are computed by :mod:`ranking` from those results and cached by the caller, keyed by
the completed runs they come from (a new run gives a new key).
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from concurrent.futures import CancelledError, Future, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass
from typing import Any, TypeVar

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from db import reads
from db.models import (
    FamilyMemberRow,
    FamilyRow,
    JobFamilyRow,
    JobRow,
    KitRow,
    PartRow,
)
from db.queries import completed_run_id, current_revision_id
from db.store import kit_of
from enumerator.model import Kit
from fixvise.errors import StoreError

T = TypeVar("T")


NotFound = reads.NotStored  # HTTP 404
Unprocessable = reads.Ambiguous  # the request names things that cannot be combined: 422


class Busy(RuntimeError):
    """An expensive read cannot be answered now (HTTP 503 with Retry-After)."""

    def __init__(self, message: str, retry_after: float) -> None:
        super().__init__(message)
        self.retry_after = retry_after


class Gone(RuntimeError):
    """The client went away while its expensive read waited."""


POLL = 0.2  # seconds between checks that a waiting read's client is still there


class Cache:
    """A small thread-safe LRU for rankings and family plans, which computes them on a
    bounded pool of its own.

    :meth:`compute` calls ``release`` (the request's session gives its connection back,
    so no connection waits idle in a transaction while ranking runs) and runs ``load``
    (store reads, in a short session of its own) and the computation on the pool.
    Requests for the same key share one load and one computation. A request waits at most
    ``timeout`` seconds: then :class:`Busy` (the computation goes on and fills the
    cache for the next request); when ``max_pending`` computations are queued or
    running, or ``max_waiting`` requests wait, a new one is :class:`Busy` at once. So
    expensive reads never take all of the server's threads or connections.

    A waiting request whose ``gone()`` turns true (its client disconnected) stops
    waiting (:class:`Gone`); when no other request waits for the same key, a computation
    that has not started yet is cancelled (a running one cannot be stopped: it goes on
    and fills the cache).
    """

    def __init__(
        self,
        size: int = 64,
        *,
        workers: int = 2,
        timeout: float = 30.0,
        max_pending: int = 8,
        max_waiting: int = 16,
    ) -> None:
        self._size = size
        self._data: OrderedDict[Hashable, Any] = OrderedDict()
        self._lock = threading.Lock()
        self._pending: dict[Hashable, Future[Any]] = {}
        self._waiters: dict[Hashable, int] = {}
        self._pool = ThreadPoolExecutor(workers, thread_name_prefix="fixvise-read")
        self.timeout = timeout
        self._max_pending = max_pending
        self._waiting = threading.BoundedSemaphore(max_waiting)

    def get(self, key: Hashable, make: Callable[[], T]) -> T:
        """The cached value, or ``make()`` computed here (cheap values only)."""
        with self._lock:
            if key in self._data:
                self._data.move_to_end(key)
                hit: T = self._data[key]
                return hit
        value = make()
        self._put(key, value)
        return value

    def _put(self, key: Hashable, value: Any) -> None:
        with self._lock:
            self._data[key] = value
            while len(self._data) > self._size:
                self._data.popitem(last=False)

    def compute(
        self,
        key: Hashable,
        load: Callable[[], Any],
        work: Callable[[Any], T],
        release: Callable[[], None] = lambda: None,
        gone: Callable[[], bool] | None = None,
    ) -> T:
        """The cached value of ``key``, else ``work(load())`` on the pool (see above).

        ``load`` runs on the pool too, in a session of its own; ``release`` is called
        before the request waits (its session gives back its connection).
        """
        with self._lock:
            if key in self._data:
                self._data.move_to_end(key)
                hit: T = self._data[key]
                return hit
        if not self._waiting.acquire(blocking=False):
            raise Busy("too many requests wait for expensive reads; ask again shortly", 5.0)
        try:
            with self._lock:
                fut = self._pending.get(key)
                if fut is None:
                    if len(self._pending) >= self._max_pending:
                        raise Busy(
                            f"{len(self._pending)} expensive reads are being computed; ask "
                            "again shortly",
                            self.timeout,
                        )
                    fut = self._pending[key] = self._pool.submit(self._fill, key, load, work)
                self._waiters[key] = self._waiters.get(key, 0) + 1
            try:
                release()
                return self._wait(key, fut, gone)
            finally:
                with self._lock:
                    left = self._waiters.pop(key) - 1
                    if left:
                        self._waiters[key] = left
        finally:
            self._waiting.release()

    def _wait(self, key: Hashable, fut: Future[T], gone: Callable[[], bool] | None) -> T:
        deadline = time.monotonic() + self.timeout
        while True:
            left = deadline - time.monotonic()
            try:
                if left <= 0:
                    raise FutureTimeout
                return fut.result(min(left, POLL) if gone is not None else left)
            except FutureTimeout:
                if left <= POLL or gone is None:
                    raise Busy(
                        f"still computing after {self.timeout:g} s (it goes on): ask again shortly",
                        self.timeout,
                    ) from None
            except CancelledError:  # its last other waiter went away just now
                raise Busy("the computation was cancelled: ask again", 1.0) from None
            if gone():
                with self._lock:
                    if self._waiters.get(key, 0) <= 1 and fut.cancel():
                        self._pending.pop(key, None)  # never started: nothing fills it
                raise Gone(f"the client went away while {key!r} was computed")

    def _fill(self, key: Hashable, load: Callable[[], Any], work: Callable[[Any], T]) -> T:
        try:
            value = work(load())
            self._put(key, value)
            return value
        finally:
            with self._lock:
                self._pending.pop(key, None)

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


# ----------------------------------------------------------------- parts and kits


def revision_of(s: Session, part: str) -> int:
    rev = current_revision_id(s, part)
    if rev is None:
        raise NotFound(f"part {part!r} is not in the store")
    return rev


def kit_row(s: Session, kit_id: int) -> KitRow:
    row = s.get(KitRow, kit_id)
    if row is None:
        raise NotFound(f"kit {kit_id} is not in the store")
    return row


def last_run(s: Session, revision_id: int, kit_id: int) -> int | None:
    return completed_run_id(s, revision_id, kit_id)


planned_kits = reads.planned_kits
resolve_kit = reads.resolve_kit


def stored_result(s: Session, revision_id: int, kit_id: int) -> dict[str, Any]:
    """Every stored configuration of a revision with a kit, each with its ``id``."""
    try:
        return reads.stored_result(s, revision_id, kit_id).to_spec(ids=True)
    except StoreError as exc:
        raise NotFound(str(exc)) from None


def stored_configs(s: Session, revision_id: int, kit_id: int) -> reads.StoredResult:
    """Every stored configuration of a revision with a kit (with row ids), columnar."""
    try:
        return reads.stored_result(s, revision_id, kit_id)
    except StoreError as exc:
        raise NotFound(str(exc)) from None


StoredConfiguration = reads.StoredConfiguration


def configuration(s: Session, configuration_id: int) -> StoredConfiguration:
    try:
        return reads.stored_configuration(s, configuration_id)
    except StoreError as exc:  # its part's header
        raise NotFound(str(exc)) from None


# ----------------------------------------------------------------- families


@dataclass(frozen=True)
class FamilyInfo:
    name: str
    kit_id: int | None
    members: list[str]


def family_info(s: Session, name: str) -> FamilyInfo:
    fam = s.scalar(select(FamilyRow).where(FamilyRow.name == name))
    if fam is None:
        raise NotFound(f"family {name!r} is not in the store")
    members = list(
        s.scalars(
            select(PartRow.name)
            .join(FamilyMemberRow, FamilyMemberRow.part_id == PartRow.id)
            .where(FamilyMemberRow.family_id == fam.id)
            .order_by(PartRow.name)
        )
    )
    return FamilyInfo(fam.name, fam.kit_id, members)


def family_state(s: Session, name: str) -> str:
    """``planning`` (a job is planning it now), ``not planned``, ``partly planned``
    (some members have no completed run with the family's kit) or ``planned``."""
    pending = s.scalar(
        select(func.count())
        .select_from(JobFamilyRow)
        .join(JobRow, JobRow.id == JobFamilyRow.job_id)
        .where(
            JobFamilyRow.family == name,
            JobFamilyRow.status == "pending",
            JobRow.status.in_(("queued", "running")),
        )
    )
    if pending:
        return "planning"
    try:
        fr = family_results(s, name)
    except Unprocessable:
        return "not planned"
    if not fr.planned:
        return "not planned"
    return "partly planned" if fr.unplanned else "planned"


def families(s: Session) -> list[FamilyInfo]:
    names = list(s.scalars(select(FamilyRow.name).order_by(FamilyRow.name)))
    return [family_info(s, n) for n in names]


@dataclass(frozen=True)
class FamilyResults:
    """The family's kit and, per member, its current revision and completed run."""

    name: str
    kit_id: int
    kit: Kit
    members: list[str]
    planned: list[tuple[str, int, int]]  # (part, revision id, run id)
    unplanned: list[str]
    family_id: int = 0
    current: tuple[reads.Member, ...] = ()  # every member, as db.reads.family_members

    @property
    def cache_key(self) -> tuple[Any, ...]:
        return (self.name, self.kit_id, tuple(self.planned))


def family_results(s: Session, name: str, kit_id: int | None = None) -> FamilyResults:
    info = family_info(s, name)
    fam_id = reads.family_id(s, name)
    assert fam_id is not None
    kid = kit_id if kit_id is not None else info.kit_id
    if kid is None:
        revs = [m.revision_id for m in reads.family_members(s, fam_id, -1)]
        kits = sorted({k for r in revs if r is not None for k in planned_kits(s, r)})
        if len(kits) != 1:
            found = ", ".join(map(str, kits)) or "none"
            raise Unprocessable(
                f"family {name!r} has no kit of its own; give kit=ID (kits planned: {found})"
            )
        kid = kits[0]
    kit = kit_of(s, kid)
    members = reads.family_members(s, fam_id, kid)
    planned: list[tuple[str, int, int]] = []
    unplanned: list[str] = []
    for m in members:
        if m.revision_id is None or m.run_id is None:
            unplanned.append(m.part)
        else:
            planned.append((m.part, m.revision_id, m.run_id))
    return FamilyResults(name, kid, kit, info.members, planned, unplanned, fam_id, tuple(members))
