"""The Celery app: Redis as broker, results in the SQL store (no result backend).

Tasks are thin: each takes ids, runs one pipeline step (:mod:`jobs.pipeline`), whose
transactions the base task's :class:`~jobs.pipeline.Context` owns (one store per
worker process), and sends the steps that follow once the step has committed.

- ``acks_late`` with ``task_reject_on_worker_lost``: a task whose worker dies is
  delivered again (Redis: after the broker's visibility timeout,
  ``FIXVISE_VISIBILITY_TIMEOUT``; chunks must finish well inside it). Steps are
  idempotent, so a redelivered chunk neither loses nor duplicates anything.
- ``worker_prefetch_multiplier = 1``: a worker holds one task beyond those it runs.
- Explicit soft and hard time limits; transient database and broker errors are
  retried with exponential backoff (and jitter); any other failure marks the part
  (or family) failed and lets the job go on.
- Beat (``fixvise nightly``) runs :func:`scan_inbox` on ``FIXVISE_SCAN_SCHEDULE``.
- A worker serves one store. Tasks carry row ids only, so each store's tasks go to a
  queue of its own, :func:`store_queue` of the store's id (``store_identity``, read
  once at start-up by :func:`serve_store`), and carry that id; the base task refuses
  a task of another store (it never runs it on its own store's rows).

Settings are those ``fixvise worker`` / ``nightly`` read and hand over
(:func:`fixvise.settings.hand_over`) before importing this module; imported otherwise,
it reads them once (:func:`fixvise.settings.load_settings`).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, ClassVar

from celery import Celery, Task
from celery.schedules import crontab, schedule
from kombu.exceptions import OperationalError as KombuOperationalError
from redis.exceptions import ConnectionError as RedisConnectionError
from redis.exceptions import TimeoutError as RedisTimeoutError
from sqlalchemy.exc import DisconnectionError, InterfaceError
from sqlalchemy.exc import OperationalError as SAOperationalError
from sqlalchemy.exc import TimeoutError as SATimeoutError

from db.identity import store_id
from db.store import open_store
from fixvise.settings import Settings, handed_over, load_settings
from jobs.pipeline import Context, Step, fail_step, run_step

#: errors worth retrying: the database or the broker is briefly away or busy
TRANSIENT: tuple[type[BaseException], ...] = (
    SAOperationalError,
    InterfaceError,
    DisconnectionError,
    SATimeoutError,
    KombuOperationalError,
    RedisConnectionError,
    RedisTimeoutError,
    ConnectionError,
)

#: the default queue, which no worker serves: every task is sent to its store's queue
QUEUE = "fixvise"


def store_queue(store: str) -> str:
    """The queue of one store's tasks: ``fixvise.`` and the first 12 hex digits of its id."""
    return f"{QUEUE}.{store.replace('-', '')[:12]}"


class StoreMismatch(Exception):
    """A task of another store reached this worker: not run here (see PipelineTask)."""


def beat_schedule(spec: str) -> Any:
    """``FIXVISE_SCAN_SCHEDULE``: seconds (``"600"``) or a crontab ``"m h dom mon dow"``."""
    try:
        return schedule(float(spec))
    except ValueError:
        pass
    fields = spec.split()
    if len(fields) != 5:
        raise ValueError(
            f"FIXVISE_SCAN_SCHEDULE={spec!r}: use seconds or five crontab fields (m h dom mon dow)"
        )
    m, h, dom, mon, dow = fields
    return crontab(minute=m, hour=h, day_of_month=dom, month_of_year=mon, day_of_week=dow)


def make_app(settings: Settings) -> Celery:
    app = Celery("fixvise", broker=settings.jobs.broker_url, set_as_current=True)
    app.conf.update(
        result_backend=None,
        task_ignore_result=True,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        task_soft_time_limit=settings.jobs.task_soft_time_limit,
        task_time_limit=settings.jobs.task_time_limit,
        task_default_queue=QUEUE,
        task_serializer="json",
        accept_content=["json"],
        broker_connection_retry_on_startup=True,
        broker_transport_options={
            "visibility_timeout": settings.jobs.visibility_timeout,
        },
        worker_concurrency=settings.jobs.worker_concurrency or None,
        worker_hijack_root_logger=False,
        beat_schedule={
            "scan-inbox": {
                "task": "fixvise.scan_inbox",
                "schedule": beat_schedule(settings.jobs.scan_schedule),
            }
        },
        timezone="UTC",
    )
    app.conf.fixvise_settings = settings
    return app


settings = handed_over() or load_settings()
app = make_app(settings)


class PipelineTask(Task):
    """Base task: owns the worker process's store and each step's transactions."""

    abstract = True
    #: no signature check at send: every task takes ``store=`` besides its ids (__call__)
    typing = False
    acks_late = True
    autoretry_for = TRANSIENT
    retry_backoff = 2
    retry_backoff_max = int(settings.jobs.retry_backoff_max)
    retry_jitter = True
    max_retries = settings.jobs.max_retries
    _ctx: ClassVar[Context | None] = None
    _store: ClassVar[str | None] = None

    @property
    def ctx(self) -> Context:
        if PipelineTask._ctx is None:
            PipelineTask._ctx = Context(
                open_store(settings.store.database_url, migrate_schema=False)
            )
        return PipelineTask._ctx

    @property
    def store(self) -> str:
        """The id of this worker's store (set by :func:`serve_store`, else read once)."""
        if PipelineTask._store is None:
            PipelineTask._store = store_id(self.ctx.store)
        return PipelineTask._store

    def __call__(self, *args: Any, store: str | None = None, **kwargs: Any) -> Any:
        if store != self.store:
            self.refuse(store)
        return super().__call__(*args, **kwargs)

    def refuse(self, store: str | None) -> None:
        """A task of store ``store``: its ids are not this store's rows, so it is never
        run here, nor failed here (that would touch this store's rows of the same ids).
        It goes to its own store's queue, where that store's worker takes it (or it
        waits for one); a task without a store id is dropped. Raises StoreMismatch."""
        mine = store_queue(self.store)
        theirs = store_queue(store) if store else None
        if theirs is not None and theirs != mine:
            self.apply_async(args=self.request.args, kwargs=self.request.kwargs, queue=theirs)
            fate = f"handed on to queue {theirs}"
        else:
            fate = "dropped"
        raise StoreMismatch(
            f"{self.name} is a task of store {store or '(none)'}, and this worker serves "
            f"store {self.store} (queue {mine}): not run here, {fate}"
        )

    def step(self, name: str, *args: Any) -> int:
        """Run a pipeline step; send its follow-ups (after its commit). Their number."""
        nxt = run_step(self.ctx, Step(name, tuple(args)))
        dispatch(nxt, self.store)
        return len(nxt)

    def on_failure(
        self, exc: BaseException, task_id: str, args: Any, kwargs: Any, einfo: Any
    ) -> None:
        name = self.name.removeprefix("fixvise.")
        if name == "scan_inbox" or isinstance(exc, StoreMismatch):
            return
        try:
            dispatch(fail_step(self.ctx, Step(name, tuple(args)), exc), self.store)
        except Exception:  # the store is away too: the job stays where it is (resumable)
            pass


def dispatch(steps: Iterable[Step], store: str) -> None:
    """Send steps of store ``store`` (its id) to the broker as their tasks, on its queue."""
    for st in steps:
        app.tasks[f"fixvise.{st.name}"].apply_async(
            args=list(st.args), kwargs={"store": store}, queue=store_queue(store)
        )


def serve_store() -> str:
    """Bind this process (``fixvise worker`` or ``nightly``, before it starts) to the
    store of its settings; the store's queue, the one the worker consumes.

    The store's id is read once, here; a worker's pool processes inherit it, and
    beat sends the inbox scan to that queue."""
    with open_store(settings.store.database_url, migrate_schema=False) as st:
        PipelineTask._store = sid = store_id(st)
    queue = store_queue(sid)
    app.conf.beat_schedule["scan-inbox"].update(kwargs={"store": sid}, options={"queue": queue})
    return queue


@app.task(base=PipelineTask, bind=True, name="fixvise.start_job")
def start_job(self: PipelineTask, job_id: str) -> int:
    return self.step("start_job", job_id)


@app.task(base=PipelineTask, bind=True, name="fixvise.ingest_part")
def ingest_part(self: PipelineTask, job_part_id: int) -> int:
    return self.step("ingest_part", job_part_id)


@app.task(base=PipelineTask, bind=True, name="fixvise.enumerate_chunk")
def enumerate_chunk(self: PipelineTask, job_part_id: int, index: int) -> int:
    return self.step("enumerate_chunk", job_part_id, index)


@app.task(base=PipelineTask, bind=True, name="fixvise.finalize_part")
def finalize_part(self: PipelineTask, job_part_id: int) -> int:
    return self.step("finalize_part", job_part_id)


@app.task(base=PipelineTask, bind=True, name="fixvise.rank_part")
def rank_part(self: PipelineTask, job_part_id: int) -> int:
    return self.step("rank_part", job_part_id)


@app.task(base=PipelineTask, bind=True, name="fixvise.plan_family")
def plan_family(self: PipelineTask, job_id: str, family: str) -> int:
    return self.step("plan_family", job_id, family)


@app.task(base=PipelineTask, bind=True, name="fixvise.scan_inbox")
def scan_inbox(self: PipelineTask) -> list[str]:
    """Claim and start every new drop in the inbox (each drop once; see jobs.nightly)."""
    from jobs.nightly import scan

    if not settings.jobs.inbox:
        return []
    started, steps = scan(self.ctx, settings, backend="celery")
    dispatch(steps, self.store)
    return started
