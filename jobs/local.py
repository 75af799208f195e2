"""The local runner: the pipeline's steps over a process pool, no Redis, no Celery.

:func:`run_job` runs a job to its end on this machine: each step runs in a worker
process (``concurrent.futures.ProcessPoolExecutor``; the processes are forked from
a fork server that has imported the pipeline and warmed up the enumerator, see
:mod:`jobs.warmup`, and each opens its own store), and the steps it returns are
submitted as soon as it finishes. The default store is the embedded SQLite file.

Starting the pool is serial (the fork server's imports and numba warm-up take a
second or so, once per process); while it starts, this process runs the job's
light serial steps itself (``start_job``, ``ingest_part``: reading the drop and
registering revisions), so the workers find the enumeration chunks waiting.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, as_completed, wait
from contextlib import contextmanager

from db.store import open_store
from jobs.pipeline import (
    Context,
    Step,
    Steps,
    fail_step,
    interrupt_job,
    resume_steps,
    run_step,
)

_CTX: Context | None = None
PRELOAD = ["jobs.warmup"]  # imports the pipeline and warms up the enumerator (numba)
#: steps this process may run itself while the pool is starting (light, I/O and SQL)
INLINE = frozenset({"start_job", "ingest_part"})
#: steps this process runs itself at once, without waiting for the pool
FIRST = frozenset({"start_job"})
INLINE_AFTER = 0.1  # seconds to wait for the pool before running steps here


def _init_worker(url: str) -> None:
    global _CTX
    # Ctrl-C reaches the whole process group: the runner stops the workers itself
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _CTX = Context(open_store(url, migrate_schema=False))


def _run_in_worker(step: Step) -> Steps:
    assert _CTX is not None, "worker not initialised"
    return run_step(_CTX, step)


def _ping() -> None:
    """A no-op task: its answer means a worker is up."""


def _start_pool(pool: ProcessPoolExecutor, n: int) -> threading.Event:
    """Start the pool's ``n`` workers in a thread; the event is set once one answered
    (or the start failed: the next submit then raises).

    The pool forks a worker on a submit that finds none idle: ``n`` pings at once
    fork them all now, instead of the last ones only when the job's first steps
    have fanned out (a twentieth of a second each, lost from the start of the job).
    """
    up = threading.Event()

    def start() -> None:
        try:
            pings = [pool.submit(_ping) for _ in range(n)]
            next(as_completed(pings)).result()
        except BaseException:  # a broken pool: the runner's own submit reports it
            pass
        finally:
            up.set()

    threading.Thread(target=start, name="fixvise-pool-start", daemon=True).start()
    return up


def _run_here(ctx: Context, step: Step) -> Steps:
    try:
        return run_step(ctx, step)
    except Exception as exc:
        return fail_step(ctx, step, exc)


def start_fork_server() -> float:
    """Start this process's fork server (imports and warm-up, :mod:`jobs.warmup`) and
    wait until it forks a worker; the seconds it took (about 0 when it was running).

    Every local job pays this once per process, at its start (its first light steps
    run meanwhile); a long-lived process can call it up front.
    """
    t0 = time.perf_counter()
    with ProcessPoolExecutor(1, mp_context=_context()) as pool:
        pool.submit(_ping).result()
    return time.perf_counter() - t0


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def _context() -> mp.context.BaseContext:
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD)
        return ctx
    return mp.get_context("spawn")  # pragma: no cover - not on Linux


class Stop:
    """Asks a runner in another thread to stop (Ctrl-C reaches the main thread only)."""

    def __init__(self) -> None:
        self.why = ""
        self._event = threading.Event()

    def set(self, why: str) -> None:
        self.why = why
        self._event.set()

    def is_set(self) -> bool:
        return self._event.is_set()


def run_steps(
    url: str, steps: Iterable[Step], workers: int | None = None, stop: Stop | None = None
) -> int:
    """Run ``steps`` and everything they lead to; the number of steps run.

    A step that raises is recorded by :func:`jobs.pipeline.fail_step` (its part or
    family fails, the rest goes on).
    """
    n = workers or default_workers()
    main = Context(open_store(url, migrate_schema=False))
    count = 0
    todo = deque(steps)
    try:
        with (
            ProcessPoolExecutor(
                n, mp_context=_context(), initializer=_init_worker, initargs=(url,)
            ) as pool,
            _stopped_on_interrupt(pool),
        ):
            up = _start_pool(pool, n)
            # the job's start (a few SQL statements) runs here while the workers fork
            while todo and todo[0].name in FIRST:
                st = todo.popleft()
                count += 1
                todo.extend(_run_here(main, st))
            # while the pool starts (a fork server that is already up forks a worker in a
            # few hundredths of a second: then nothing more runs here), the light steps at
            # the front run here
            up.wait(INLINE_AFTER)
            while todo and todo[0].name in INLINE and not up.is_set():
                st = todo.popleft()
                count += 1
                todo.extend(_run_here(main, st))
            pending: dict[Future[Steps], Step] = {}

            def submit(batch: Iterable[Step]) -> None:
                for st in batch:
                    pending[pool.submit(_run_in_worker, st)] = st

            submit(todo)
            while pending:
                done, _ = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                if stop is not None and stop.is_set():
                    raise KeyboardInterrupt(stop.why)
                for f in done:
                    st = pending.pop(f)
                    count += 1
                    try:
                        nxt = f.result()
                    except Exception as exc:
                        nxt = fail_step(main, st, exc)
                    submit(nxt)
    finally:
        main.close()
    return count


def run_job(url: str, job_id: str, workers: int | None = None, stop: Stop | None = None) -> int:
    """Run (or resume) a job to its end; the number of steps run.

    Stopped by Ctrl-C (or SIGTERM, which the CLI turns into the same) or by ``stop``
    (set from another thread: a runner in a background thread), the workers are
    stopped, the job is marked ``interrupted`` and :class:`JobInterrupted` says so; the
    next :func:`run_job` of the job (``fixvise plan`` of the same drop) resumes it.
    """
    with open_store(url, migrate_schema=False) as store:
        ctx = Context(store)
        with ctx.write() as s:
            first = resume_steps(s, job_id)
    try:
        return run_steps(url, first, workers, stop)
    except KeyboardInterrupt as exc:
        why = str(exc) or "Ctrl-C"
        with open_store(url, migrate_schema=False) as store, store.unit_of_work() as s:
            interrupt_job(s, job_id, why)
        raise JobInterrupted(
            f"job {job_id} is interrupted ({why}); the same fixvise plan resumes it"
        ) from None


class JobInterrupted(KeyboardInterrupt):
    """A local job was stopped and marked interrupted; the message says how to resume."""


@contextmanager
def _stopped_on_interrupt(pool: ProcessPoolExecutor) -> Iterator[None]:
    """On any exit by an exception (Ctrl-C above all) the pool's workers are stopped at
    once, their queued steps dropped, and the pool is then shut down cleanly (no
    leaked semaphores, no workers left computing for nobody)."""
    try:
        yield
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        procs = list((getattr(pool, "_processes", None) or {}).values())
        for p in procs:
            p.terminate()
        for p in procs:
            p.join(10)
        raise
