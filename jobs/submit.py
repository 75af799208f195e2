"""Submitting jobs and asking about them (the HTTP API calls these; so does the CLI).

- :func:`submit_drop` validates a drop (whole-drop problems raise
  :class:`~fixvise.errors.InputError` before anything is stored), records a queued
  job and starts it: ``backend="local"`` runs it on this machine (in a background
  thread driving a process pool; ``wait=True`` blocks until it is done),
  ``backend="celery"`` sends its first task to the broker.
- :func:`submit_part` does the same for one validated part and a kit.
- :func:`job_status` reads a job's state from the store: ``status`` ("queued",
  "running", "done", "failed"), ``progress`` (0..1), ``error`` (str or None) and
  ``report`` (the run report once done, else None).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.exc import InterfaceError, OperationalError

from db.errors import reason, where
from db.identity import store_id
from db.models import JobChunkRow, JobPartRow, JobRow
from db.store import Store, open_store
from enumerator.budget import check_work, estimate_part, kit_floor
from enumerator.model import Kit, Part, parse_kit
from fixvise.errors import BrokerUnreachable, DatabaseUnreachable, InputError
from fixvise.settings import BACKENDS, Settings, load_settings
from jobs.drop import load_drop
from jobs.local import Stop
from jobs.pipeline import (
    Context,
    Step,
    create_drop_job,
    create_part_job,
    fail_job,
    job_options,
    now,
    resumable_job,
)

_THREADS: dict[str, threading.Thread] = {}
_STOPS: dict[str, Stop] = {}
_STORES: dict[str, Store] = {}
_LOCK = threading.Lock()


def _store(url: str) -> Store:
    """One store per URL for this process (engines are pools: keep them)."""
    with _LOCK:
        st = _STORES.get(url)
        if st is None:
            st = _STORES[url] = open_store(url)
        return st


def _settings(db_url: str | None, settings: Settings | None) -> Settings:
    """``settings`` (default: the process environment's) with ``db_url`` if given."""
    s = settings or load_settings()
    return s.with_(database_url=db_url) if db_url else s


def _check_backend(backend: str) -> None:
    if backend not in BACKENDS:
        use = " or ".join(map(repr, BACKENDS))
        raise InputError(f"unknown backend {backend!r} (use {use})")


def _kit_arg(kit: Kit | str | Path | dict[str, Any] | None) -> Kit | str | Path | None:
    if isinstance(kit, dict):
        return parse_kit(kit, where="kit")
    return kit


def _broker_error(exc: BaseException) -> bool:
    from kombu.exceptions import OperationalError
    from redis.exceptions import ConnectionError as RedisConnectionError
    from redis.exceptions import TimeoutError as RedisTimeoutError

    return isinstance(exc, OperationalError | RedisConnectionError | RedisTimeoutError | OSError)


def broker_reason(exc: BaseException) -> str:
    """``connection refused`` from kombu's ``Error 111 connecting to H:P. Connection refused.``"""
    text = str(exc).strip().rstrip(".")
    last = text.rsplit(". ", 1)[-1].strip() or type(exc).__name__
    return last[:1].lower() + last[1:]


def _broker_where(url: str) -> str:
    from kombu.utils.url import url_to_parts

    parts = url_to_parts(url)
    return f"{parts.hostname or 'localhost'}:{parts.port or 6379}"


def _start(s: Settings, job_id: str, backend: str, wait: bool, workers: int | None) -> None:
    if backend == "celery":
        from jobs.celery_app import dispatch

        store = store_id(_store(s.store.database_url))
        try:
            dispatch([Step("start_job", (job_id,))], store)
        except Exception as exc:
            if not _broker_error(exc):
                raise
            reason = f"cannot reach the broker at {_broker_where(s.jobs.broker_url)}: "
            reason += broker_reason(exc)
            with _store(s.store.database_url).unit_of_work() as sess:
                fail_job(sess, job_id, reason)
            raise BrokerUnreachable(f"{reason} (job {job_id} is marked failed)") from None
        return
    from jobs.local import run_job

    n = workers if workers is not None else (s.jobs.workers or None)
    if wait:
        run_job(s.store.database_url, job_id, n)
        return
    stop = _STOPS[job_id] = Stop()

    def run() -> None:
        try:
            run_job(s.store.database_url, job_id, n, stop=stop)
        except KeyboardInterrupt:  # stopped by stop_local: the job is marked interrupted
            pass

    t = threading.Thread(target=run, name=f"fixvise-job-{job_id}", daemon=True)
    _THREADS[job_id] = t
    t.start()


def stop_local(job_id: str, why: str, timeout: float = 120.0) -> bool:
    """Stop a local background job of this process (its pool's workers are stopped and
    the job is marked interrupted, resumable); True once its runner has ended."""
    stop = _STOPS.get(job_id)
    if stop is None:
        return True
    stop.set(why)
    return wait_local(job_id, timeout)


def submit_drop(
    db_url: str | None,
    drop_dir: str | Path,
    *,
    kit: Kit | str | Path | dict[str, Any] | None = None,
    backend: str = "local",
    settings: Settings | None = None,
    wait: bool = False,
    workers: int | None = None,
    notice: Callable[[str], None] | None = None,
) -> str:
    """Validate and submit a PLM drop; the job id. ``kit`` overrides the drop's kit.json.

    Locally, an interrupted job of the same drop (same files and kit) is resumed rather
    than planned again; ``notice`` is told which (and of interrupted jobs of earlier
    versions of the folder, now superseded).
    """
    _check_backend(backend)
    s = _settings(db_url, settings)
    drop = load_drop(drop_dir, _kit_arg(kit), s.jobs.kit)
    # a kit that no part could be planned with refuses the whole drop
    check_work(kit_floor(drop.kit), drop.kit, s.limits.max_work, f"kit ({drop.kit_source})")
    tell = notice or (lambda _: None)
    with _store(s.store.database_url).unit_of_work() as sess:
        resume, stale = resumable_job(sess, drop) if backend == "local" else (None, [])
        if resume is not None:
            job_id = resume.id
            tell(f"resuming job {job_id} of this drop ({resume.error})")
        else:
            job_id = create_drop_job(sess, drop, job_options(s), backend)
        for old in stale:
            old.status, old.finished_at = "failed", now()
            old.error = f"{old.error}; superseded by job {job_id}"
            tell(
                f"planning afresh in job {job_id}: job {old.id} ({old.error}) was of "
                "other files or another kit"
            )
    _start(s, job_id, backend, wait, workers)
    return job_id


def submit_part(
    db_url: str | None,
    part: Part,
    kit: Kit,
    *,
    backend: str = "local",
    family: str | None = None,
    settings: Settings | None = None,
    wait: bool = False,
    workers: int | None = None,
) -> str:
    """Submit one validated part with a kit; the job id."""
    _check_backend(backend)
    s = _settings(db_url, settings)
    check_work(estimate_part(part, kit), kit, s.limits.max_work, f"part {part.name!r}")
    with _store(s.store.database_url).unit_of_work() as sess:
        job_id = create_part_job(sess, part, kit, job_options(s), backend, family)
    _start(s, job_id, backend, wait, workers)
    return job_id


def job_status(db_url: str | None, job_id: str) -> dict[str, Any]:
    """``{"status", "progress", "error", "report"}`` of a job (LookupError: no such job)."""
    url = db_url or load_settings().store.database_url
    ctx = Context(_store(url))
    with ctx.read() as s:
        job = s.get(JobRow, job_id)
        if job is None:
            raise LookupError(f"job {job_id!r} does not exist")
        progress = 1.0 if job.status == "done" else _progress(s, job_id)
        error = job.error
        if job.status == "done" and job.report:
            failed = [p for p in job.report["parts"] if p["status"] == "failed"]
            if failed:
                error = "; ".join(f"{p['part_number']}: {p['reason']}" for p in failed)
        return {
            "status": job.status,
            "progress": progress,
            "error": error,
            "report": job.report if job.status == "done" else None,
        }


def wait_job(
    db_url: str | None,
    job_id: str,
    timeout: float,
    *,
    poll: float = 0.5,
    outage: float = 60.0,
    on_status: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Wait for a job to be done or failed (at most ``timeout`` s); its last status.

    The job runs elsewhere (Celery), so a database that goes away for a while only
    pauses the wait: each failed poll is retried until the database has been away for
    ``outage`` seconds in a row, then :class:`DatabaseUnreachable` says so.
    """
    deadline = time.monotonic() + timeout
    away_since: float | None = None
    last: dict[str, Any] | None = None
    while True:
        try:
            last = job_status(db_url, job_id)
            away_since = None
            if on_status is not None:
                on_status(last)
        except (DatabaseUnreachable, OperationalError, InterfaceError) as exc:
            now = time.monotonic()
            away_since = away_since if away_since is not None else now
            if now - away_since >= outage:
                if isinstance(exc, DatabaseUnreachable):
                    raise
                url = db_url or load_settings().store.database_url
                raise DatabaseUnreachable(
                    f"cannot reach the database at {where(url)}: {reason(exc)}"
                ) from None
        if last is not None and (last["status"] in ("done", "failed")):
            return last
        if time.monotonic() > deadline:
            if last is None:
                raise DatabaseUnreachable(f"job {job_id}: the database did not answer")
            return last
        time.sleep(poll)


def _progress(s: Any, job_id: str) -> float:
    parts = list(s.scalars(select(JobPartRow).where(JobPartRow.job_id == job_id)))
    if not parts:
        return 0.0
    total = 0.0
    for jp in parts:
        if jp.status in ("done", "skipped", "rejected", "failed"):
            total += 1.0
        elif jp.status == "ranking":
            total += 0.9
        elif jp.status == "enumerating" and jp.n_chunks:
            done = s.scalar(
                select(func.count())
                .select_from(JobChunkRow)
                .where(JobChunkRow.job_part_id == jp.id)
            )
            total += 0.1 + 0.75 * (done or 0) / jp.n_chunks
    return min(0.99, total / len(parts))


def wait_local(job_id: str, timeout: float | None = None) -> bool:
    """Wait for a local background job started by this process; False on timeout."""
    t = _THREADS.get(job_id)
    if t is None:
        return True
    t.join(timeout)
    return not t.is_alive()
