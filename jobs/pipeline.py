"""The planning pipeline, shared by the local runner and the Celery workers.

A job (a PLM drop or one part) moves through steps; each step is a function
``step(ctx, *ids) -> list[Step]`` that loads what it needs by id, calls the pure
code (:mod:`enumerator`, :mod:`ranking`), writes the outcome back and returns the
steps that follow. A runner (:mod:`jobs.local`, :mod:`jobs.celery_app`) runs the
returned steps after the step's transaction has committed.

Steps (all idempotent: state lives in SQL, inserts are upserts on content keys; a
step run twice, or a step whose follow-ups were lost, re-emits what is still due):

- ``start_job(job)``: the job starts; one ``ingest_part`` per waiting part.
- ``ingest_part(part)``: read and validate the geometry (a bad file rejects this
  part only), register the revision, kit and family membership; an unchanged
  revision (same content hash) with a completed run for the kit is *skipped*;
  otherwise start a run and emit one ``enumerate_chunk`` per chunk of the fast
  enumerator's work items.
- ``enumerate_chunk(part, index)``: ``run_chunk`` on its work items and the
  chunk's validation (``prepare_chunk``), then its ingest and a row in
  ``job_chunks``, in one transaction. Completion is
  counted in SQL (under a row lock of the job part), not with a chord: the chunk
  that makes the count whole completes the run in the same transaction (what
  ``finalize_part`` does) and emits ``rank_part``.
- ``finalize_part(part)``: the run is completed with the stored counts (for a part
  with no chunks, and when a job resumes with every chunk stored).
- ``rank_part(part)``: ``F_com`` and ``F_ball`` (the fast path) of every stored
  configuration, stored as metrics.
- ``plan_family(job, family)``: once every part of the family in this job is
  settled, :mod:`ranking.family` on the stored results of the members' current
  revisions; the plan is stored by the hash of the member revisions, so an
  unchanged family is not planned again and a changed member re-plans it.

When the last part and family are settled the job's report is written (see
:mod:`jobs.report`).
"""

from __future__ import annotations

import contextlib
import math
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from db.errors import clean_message, describe
from db.ingest import ingest_prepared, prepare_chunk
from db.models import (
    ConfigurationRow,
    JobChunkRow,
    JobFamilyRow,
    JobPartRow,
    JobRow,
    MetricRow,
    PartRevisionRow,
    RunRow,
)
from db.reads import (
    STORED_METRICS,
    compute_part_metrics,
    family_id,
    family_members,
    members_configs,
    store_plan,
    stored_contacts,
    stored_plan,
    stored_result,
)
from db.store import (
    Store,
    _insert_ignore,
    add_family_members,
    create_family,
    find_completed_run,
    find_kit,
    finish_run,
    kit_of,
    register_kit,
    register_part_revision,
    start_run,
    store_metrics,
)
from enumerator.budget import check_work, estimate_part
from enumerator.fast import WorkItem, enumerate_chunks, run_chunk
from enumerator.model import Kit, Part, parse_part
from enumerator.tolerance import DXF_CHORD_MM
from fixvise.errors import InputError
from fixvise.settings import Limits, Settings
from formats import PROFILE_LAYER
from formats.manifest import Entry
from jobs.drop import Drop, load_part
from ranking.registry import PRIMARY

TERMINAL = ("done", "skipped", "rejected", "failed")
if TYPE_CHECKING:  # ranking is imported where it is used (workers start light)
    from ranking.family import PartConfigs


@dataclass(frozen=True)
class Step:
    name: str
    args: tuple[Any, ...]

    def __str__(self) -> str:
        return f"{self.name}{self.args}"


Steps = list[Step]


def now() -> datetime:
    return datetime.now(UTC)


class Context:
    """What a step runs with: the store, and one transaction at a time.

    Steps read with :meth:`read` and write back with :meth:`write` (committed on
    leaving the block); heavy computation happens between the two, outside any
    transaction (on SQLite a write transaction holds the database's write lock).
    """

    def __init__(self, store: Store) -> None:
        self.store = store

    @contextlib.contextmanager
    def read(self) -> Iterator[Session]:
        with self.store.session() as s, s.begin():
            yield s

    @contextlib.contextmanager
    def write(self) -> Iterator[Session]:
        with self.store.unit_of_work() as s:
            yield s

    def close(self) -> None:
        self.store.close()


# ----------------------------------------------------------------- creating jobs


def job_options(settings: Settings) -> dict[str, Any]:
    """What a job records of the settings, so that every worker plans it the same way."""
    jobs, limits = settings.jobs, settings.limits
    return {
        "profile_layer": jobs.profile_layer,
        "chord_tol_mm": jobs.chord_tol_mm,
        "chunk_items": jobs.chunk_items,
        "family_time_limit": limits.family_time_limit,
        "metric": PRIMARY,
        "max_work": limits.max_work,
    }


def _entry_source(e: Entry) -> dict[str, Any]:
    return {
        "geometry": e.geometry,
        "units": e.units,
        "accessible": None if e.accessible is None else list(e.accessible),
        "path": None if e.path is None else str(e.path),
    }


def create_drop_job(
    s: Session, drop: Drop, options: dict[str, Any], backend: str, job_id: str | None = None
) -> str:
    """Insert a queued job for a validated drop, its parts and families; the job id."""
    job_id = job_id or str(uuid.uuid4())
    kit_id = register_kit(s, drop.kit)
    t = now()
    s.add(
        JobRow(
            id=job_id,
            kind="drop",
            backend=backend,
            status="queued",
            drop_dir=str(drop.folder),
            drop_key=drop.content_key,
            kit_id=kit_id,
            kit_source=drop.kit_source,
            options=options,
            created_at=t,
        )
    )
    s.flush()
    families: set[str] = set()
    for e in drop.entries:
        s.add(
            JobPartRow(
                job_id=job_id,
                line=e.line,
                part_number=e.part_number,
                revision=e.revision,
                family=e.family,
                geometry=e.geometry,
                source=_entry_source(e),
                status="rejected" if e.error else "pending",
                reason=e.error,
                updated_at=t,
            )
        )
        if e.family:
            families.add(e.family)
    for f in sorted(families):
        s.add(JobFamilyRow(job_id=job_id, family=f, status="pending"))
    s.flush()
    return job_id


def create_part_job(
    s: Session,
    part: Part,
    kit: Kit,
    options: dict[str, Any],
    backend: str,
    family: str | None = None,
    job_id: str | None = None,
) -> str:
    """Insert a queued job for one validated part; the job id."""
    job_id = job_id or str(uuid.uuid4())
    kit_id = register_kit(s, kit)
    t = now()
    s.add(
        JobRow(
            id=job_id,
            kind="part",
            backend=backend,
            status="queued",
            kit_id=kit_id,
            kit_source="given",
            options=options,
            created_at=t,
        )
    )
    s.flush()
    s.add(
        JobPartRow(
            job_id=job_id,
            line=0,
            part_number=part.name,
            revision=str(part.meta.get("revision", "")),
            family=family,
            source={"part": part.to_dict()},
            status="pending",
            updated_at=t,
        )
    )
    if family:
        s.add(JobFamilyRow(job_id=job_id, family=family, status="pending"))
    s.flush()
    return job_id


def fail_job(s: Session, job_id: str, reason: str) -> None:
    """A job that cannot run at all (its first task could not be sent): the job and
    its unsettled parts and families fail with ``reason``, so nothing is left queued."""
    t = now()
    s.execute(
        update(JobRow)
        .where(JobRow.id == job_id, JobRow.status.in_(("queued", "running")))
        .values(status="failed", error=reason, finished_at=t)
    )
    s.execute(
        update(JobPartRow)
        .where(JobPartRow.job_id == job_id, JobPartRow.status.not_in(TERMINAL))
        .values(status="failed", reason=reason, updated_at=t)
    )
    s.execute(
        update(JobFamilyRow)
        .where(JobFamilyRow.job_id == job_id, JobFamilyRow.status.not_in(("done", "failed")))
        .values(status="failed", error=reason)
    )


def interrupt_job(s: Session, job_id: str, why: str) -> bool:
    """A local job whose runner was stopped: ``interrupted`` (resumable), not left
    ``running``. Its parts keep their state and stored chunks; True if it was marked."""
    done = s.execute(
        update(JobRow)
        .where(JobRow.id == job_id, JobRow.status.in_(("queued", "running")))
        .values(status="interrupted", error=f"interrupted ({why}) at {now():%Y-%m-%d %H:%M:%S} UTC")
    )
    return bool(getattr(done, "rowcount", 0))


def resumable_job(s: Session, drop: Drop) -> tuple[JobRow | None, list[JobRow]]:
    """The interrupted local job of this very drop (same files, same kit) to resume, and
    the interrupted jobs of earlier versions of its folder (superseded by a new job)."""
    kit_id = find_kit(s, drop.kit)
    rows = s.scalars(
        select(JobRow)
        .where(
            JobRow.status == "interrupted",
            JobRow.backend == "local",
            JobRow.drop_dir == str(drop.folder),
        )
        .order_by(JobRow.created_at.desc())
    ).all()
    same = [j for j in rows if j.drop_key == drop.content_key and j.kit_id == kit_id]
    resume = same[0] if same else None
    return resume, [j for j in rows if j is not resume]


# ----------------------------------------------------------------- helpers


def _job_part(s: Session, jp_id: int, lock: bool = False) -> JobPartRow:
    q = select(JobPartRow).where(JobPartRow.id == jp_id)
    if lock:
        q = q.with_for_update()
    row = s.scalar(q)
    if row is None:
        raise LookupError(f"job part {jp_id} does not exist")
    return row


def _job(s: Session, job_id: str, lock: bool = False) -> JobRow:
    q = select(JobRow).where(JobRow.id == job_id)
    if lock:
        q = q.with_for_update()
    row = s.scalar(q)
    if row is None:
        raise LookupError(f"job {job_id} does not exist")
    return row


def _set_part(s: Session, jp: JobPartRow, **values: Any) -> None:
    if values.get("reason") is not None:  # the report is built from these objects
        values["reason"] = clean_message(values["reason"])
    for k, v in values.items():
        setattr(jp, k, v)
    jp.updated_at = now()
    s.flush()


def _planning_elsewhere(s: Session, jp: JobPartRow, revision_id: int, kit_id: int) -> str | None:
    """The id of another job that is enumerating or ranking this revision with this kit."""
    return s.scalar(
        select(JobPartRow.job_id)
        .join(JobRow, JobRow.id == JobPartRow.job_id)
        .where(
            JobPartRow.revision_id == revision_id,
            JobRow.kit_id == kit_id,
            JobPartRow.status.in_(("enumerating", "ranking")),
            JobPartRow.job_id != jp.job_id,
        )
        .limit(1)
    )


def _chunks_done(s: Session, jp_id: int) -> set[int]:
    return set(
        s.scalars(select(JobChunkRow.chunk_index).where(JobChunkRow.job_part_id == jp_id)).all()
    )


def part_resume_steps(s: Session, jp: JobPartRow) -> Steps:
    """What is still due for a job part in its current state (for redelivered steps)."""
    if jp.status == "pending":
        return [Step("ingest_part", (jp.id,))]
    if jp.status == "enumerating":
        assert jp.n_chunks is not None
        done = _chunks_done(s, jp.id)
        todo = [c for c in range(jp.n_chunks) if c not in done]
        if not todo:
            return [Step("finalize_part", (jp.id,))]
        return [Step("enumerate_chunk", (jp.id, c)) for c in todo]
    if jp.status == "ranking":
        return [Step("rank_part", (jp.id,))]
    return []


def resume_steps(s: Session, job_id: str) -> Steps:
    """Every step still due for a job (to restart a job whose runner stopped)."""
    job = _job(s, job_id)
    if job.status == "interrupted":  # its runner was stopped: this one takes it over
        job.status = "running"
        job.error = None
        s.flush()
    if job.status == "queued":
        return [Step("start_job", (job_id,))]
    if job.status in ("done", "failed"):
        return []
    steps: Steps = []
    for jp in s.scalars(select(JobPartRow).where(JobPartRow.job_id == job_id)):
        steps.extend(part_resume_steps(s, jp))
    for jf in s.scalars(
        select(JobFamilyRow).where(JobFamilyRow.job_id == job_id, JobFamilyRow.status == "planning")
    ):
        steps.append(Step("plan_family", (job_id, jf.family)))
    return steps or settle(s, job_id)


def settle(s: Session, job_id: str) -> Steps:
    """After a part or family settled: plan families whose parts are all settled; finish
    the job when everything is. Runs under the job's row lock (one at a time per job)."""
    from jobs.report import build_report

    job = _job(s, job_id, lock=True)
    if job.status in ("done", "failed"):
        return []
    parts = list(s.scalars(select(JobPartRow).where(JobPartRow.job_id == job_id)))
    fams = list(s.scalars(select(JobFamilyRow).where(JobFamilyRow.job_id == job_id)))
    steps: Steps = []
    for jf in fams:
        if jf.status != "pending":
            continue
        if all(p.status in TERMINAL for p in parts if p.family == jf.family):
            jf.status = "planning"
            steps.append(Step("plan_family", (job_id, jf.family)))
    s.flush()
    if all(p.status in TERMINAL for p in parts) and all(
        f.status in ("done", "failed") for f in fams
    ):
        job.status = "done"
        job.finished_at = now()
        s.flush()
        job.report = build_report(s, job)
        s.flush()
    return steps


def _entry(jp: JobPartRow) -> Entry:
    src = jp.source or {}
    acc = src.get("accessible")
    path = src.get("path")
    return Entry(
        jp.line,
        jp.part_number,
        jp.revision,
        jp.family,
        jp.geometry or "",
        src.get("units"),
        None if acc is None else tuple(int(a) for a in acc),
        None if path is None else Path(path),
    )


def _load_job_part(jp: JobPartRow, options: dict[str, Any]) -> Part:
    src = jp.source or {}
    if "part" in src:
        data = dict(src["part"])
        return parse_part(data, where=f"part {jp.part_number!r}")
    return load_part(
        _entry(jp),
        profile_layer=options.get("profile_layer", PROFILE_LAYER),
        chord_tol_mm=float(options.get("chord_tol_mm", DXF_CHORD_MM)),
    )


_WORK_CACHE: dict[tuple[str, int, int], tuple[Part, Kit, list[WorkItem]]] = {}


def _planning_inputs(
    ctx: Context, s: Session, revision_id: int, kit_id: int
) -> tuple[Part, Kit, list[WorkItem]]:
    """The revision's part in the kit's units, the kit and its work items (cached per
    process: every chunk of a part needs them)."""
    key = (ctx.store.url, revision_id, kit_id)
    hit = _WORK_CACHE.get(key)
    if hit is not None:
        return hit
    rev = s.get(PartRevisionRow, revision_id)
    if rev is None:
        raise LookupError(f"part revision {revision_id} does not exist")
    kit = kit_of(s, kit_id)
    geometry = dict(rev.geometry)
    part = parse_part(geometry, where=f"stored revision {revision_id}").in_units(kit.units)
    items = enumerate_chunks(part, kit)
    if len(_WORK_CACHE) > 32:
        _WORK_CACHE.clear()
    _WORK_CACHE[key] = (part, kit, items)
    return part, kit, items


# ----------------------------------------------------------------- steps


def start_job(ctx: Context, job_id: str) -> Steps:
    with ctx.write() as s:
        job = _job(s, job_id, lock=True)
        if job.status == "queued":
            job.status = "running"
        if job.status != "running":
            return []
        pending = list(
            s.scalars(
                select(JobPartRow.id).where(
                    JobPartRow.job_id == job_id, JobPartRow.status == "pending"
                )
            )
        )
        if not pending:
            return settle(s, job_id)
        return [Step("ingest_part", (jp,)) for jp in pending]


def ingest_part(ctx: Context, jp_id: int) -> Steps:
    with ctx.read() as s:
        jp = _job_part(s, jp_id)
        if jp.status != "pending":
            return part_resume_steps(s, jp)
        job = _job(s, jp.job_id)
        options = dict(job.options)
        kit_id = job.kit_id
        kit = kit_of(s, kit_id)
    # everything that needs no store is done here, not under the write lock
    items: list[WorkItem] = []
    try:
        part = _load_job_part(jp, options)
        limit = float(options.get("max_work", Limits.max_work))
        check_work(estimate_part(part, kit), kit, limit, f"part {part.name!r}")
        items = enumerate_chunks(part.in_units(kit.units), kit)
        error = None
    except InputError as exc:
        error = str(exc)
    with ctx.write() as s:
        jp = _job_part(s, jp_id, lock=True)
        if jp.status != "pending":
            return part_resume_steps(s, jp)
        if error is not None:
            _set_part(s, jp, status="rejected", reason=error)
            return settle(s, jp.job_id)
        rev = register_part_revision(s, part)
        if jp.family:
            fam_id = create_family(s, jp.family, kit_id)
            add_family_members(s, fam_id, [part.name])
        busy = _planning_elsewhere(s, jp, rev.id, kit_id)
        if busy is not None:  # a concurrent job plans the same revision: not twice
            _set_part(
                s,
                jp,
                status="skipped",
                revision_id=rev.id,
                reason=f"in progress in job {busy}: this revision is being planned there",
            )
            return settle(s, jp.job_id)
        done = find_completed_run(s, rev.id, kit_id)
        if done is not None:
            counts = done.counts
            best = s.scalar(
                select(func.min(MetricRow.value))
                .join(ConfigurationRow, ConfigurationRow.id == MetricRow.configuration_id)
                .where(
                    ConfigurationRow.part_revision_id == rev.id,
                    ConfigurationRow.kit_id == kit_id,
                    MetricRow.name == STORED_METRICS[PRIMARY],
                )
            )
            _set_part(
                s,
                jp,
                status="skipped",
                revision_id=rev.id,
                run_id=done.id,
                reason=f"unchanged: this revision was planned with this kit (run {done.id})",
                n_fixtures=None if counts is None else counts.fixtures,
                n_configurations=None if counts is None else counts.configurations,
                best_metric=None if best is None else float(best),
            )
            return settle(s, jp.job_id)
        per = int(options.get("chunk_items", 8))
        n_chunks = math.ceil(len(items) / per)
        run_id = start_run(s, rev.id, kit_id)
        _set_part(
            s,
            jp,
            status="enumerating",
            revision_id=rev.id,
            run_id=run_id,
            n_chunks=n_chunks,
            chunk_items=per,
        )
        if n_chunks == 0:
            return [Step("finalize_part", (jp_id,))]
        return [Step("enumerate_chunk", (jp_id, c)) for c in range(n_chunks)]


def enumerate_chunk(ctx: Context, jp_id: int, index: int) -> Steps:
    with ctx.read() as s:
        jp = _job_part(s, jp_id)
        if jp.status != "enumerating":
            return []  # a stale redelivery: the part moved on
        assert jp.revision_id is not None and jp.run_id is not None
        assert jp.n_chunks is not None and jp.chunk_items is not None
        run = s.get(RunRow, jp.run_id)
        assert run is not None
        already = s.get(JobChunkRow, (jp_id, index)) is not None
        if not already:
            part, kit, items = _planning_inputs(ctx, s, jp.revision_id, run.kit_id)
    prepared = None
    if not already:
        mine = items[index * jp.chunk_items : (index + 1) * jp.chunk_items]
        # validated (from the arrays) before the write lock, not under it
        prepared = prepare_chunk(run_chunk(part, kit, mine))
    with ctx.write() as s:
        if prepared is not None:
            ingest_prepared(s, jp.run_id, prepared)
            _insert_ignore(
                s,
                JobChunkRow,
                {
                    "job_part_id": jp_id,
                    "chunk_index": index,
                    "configurations": len(prepared.configs),
                    "finished_at": now(),
                },
                ["job_part_id", "chunk_index"],
            )
        jp = _job_part(s, jp_id, lock=True)  # completion is counted one chunk at a time
        n_done = s.scalar(
            select(func.count()).select_from(JobChunkRow).where(JobChunkRow.job_part_id == jp_id)
        )
        if jp.status == "enumerating" and n_done == jp.n_chunks:
            return _finalize(s, jp)  # the last chunk completes the run, in its transaction
        return []


def _finalize(s: Session, jp: JobPartRow) -> Steps:
    """Complete the run of a job part whose chunks are all stored (under its row lock)."""
    assert jp.run_id is not None
    info = finish_run(s, jp.run_id)
    counts = info.counts
    if info.status != "completed":
        _set_part(s, jp, status="failed", reason=f"run {info.id} failed: {info.error}")
        return settle(s, jp.job_id)
    _set_part(
        s,
        jp,
        status="ranking",
        n_fixtures=None if counts is None else counts.fixtures,
        n_configurations=None if counts is None else counts.configurations,
    )
    return [Step("rank_part", (jp.id,))]


def finalize_part(ctx: Context, jp_id: int) -> Steps:
    with ctx.write() as s:
        jp = _job_part(s, jp_id, lock=True)
        if jp.status != "enumerating":
            return part_resume_steps(s, jp)
        assert jp.run_id is not None and jp.n_chunks is not None
        if len(_chunks_done(s, jp_id)) < jp.n_chunks:
            return part_resume_steps(s, jp)
        return _finalize(s, jp)


def rank_part(ctx: Context, jp_id: int) -> Steps:
    with ctx.read() as s:
        jp = _job_part(s, jp_id)
        if jp.status != "ranking":
            return part_resume_steps(s, jp)
        assert jp.revision_id is not None and jp.run_id is not None
        run = s.get(RunRow, jp.run_id)
        assert run is not None
        cs, ids = stored_contacts(s, jp.revision_id, run.kit_id)
    computed = compute_part_metrics(cs, ids)
    vals = computed.values[PRIMARY]
    vals = vals[~np.isnan(vals)]
    best = float(vals.min()) if len(vals) else None
    with ctx.write() as s:
        store_metrics(s, computed.prepared)
        jp = _job_part(s, jp_id, lock=True)
        if jp.status != "ranking":
            return []
        _set_part(s, jp, status="done", best_metric=best)
        return settle(s, jp.job_id)


def plan_family(ctx: Context, job_id: str, family: str) -> Steps:
    from ranking.family import family_from_configs, part_configs

    with ctx.read() as s:
        job = _job(s, job_id)
        jf = s.get(JobFamilyRow, (job_id, family))
        if jf is None or jf.status in ("done", "failed"):
            return []
        options = dict(job.options)
        metric = str(options.get("metric", PRIMARY))
        kit_id = job.kit_id
        kit = kit_of(s, kit_id)
        fam_id = family_id(s, family)
        members = [] if fam_id is None else family_members(s, fam_id, kit_id)
        stored = None if fam_id is None else stored_plan(s, fam_id, kit_id, metric, members)
        existing = None if stored is None else stored.id
        parts: list[PartConfigs] = []
        error = None
        if existing is None:
            planned = [rev for _n, rev, run in members if run is not None and rev is not None]
            for rev, pc in zip(planned, members_configs(s, planned, kit_id, metric), strict=True):
                if pc is None:  # not ranked: the metric is computed from the result
                    r = stored_result(s, rev, kit_id)
                    try:
                        pc = part_configs(r.part(), kit, r.configs, metric)
                    except InputError as exc:
                        error = str(exc)
                        break
                parts.append(pc)
    plan: dict[str, Any] | None = None
    t0 = time.perf_counter()
    if existing is None and error is None:
        if not parts:
            error = "no member of the family is planned with this kit"
        else:
            try:
                fam = family_from_configs(parts, metric, kit=kit)
                limit = float(options.get("family_time_limit", Limits.family_time_limit))
                plan = fam.document(limit)
                plan["seconds"] = time.perf_counter() - t0
            except InputError as exc:
                error = str(exc)
    with ctx.write() as s:
        jf = s.get(JobFamilyRow, (job_id, family))
        if jf is None or jf.status in ("done", "failed"):
            return []
        plan_id = existing
        if plan is not None and fam_id is not None:
            plan_id = store_plan(s, fam_id, kit_id, metric, members, plan)
        jf.plan_id = plan_id
        jf.error = error
        jf.status = "done" if plan_id is not None or error is not None else "failed"
        if existing is not None:
            jf.error = "unchanged: no member changed since this plan"
        s.flush()
        return settle(s, job_id)


def fail_step(ctx: Context, step: Step, exc: BaseException) -> Steps:
    """Record a step that failed for good (not bad input: a bug or a lasting outage)."""
    reason = describe(exc)  # a database error's reason without its SQL
    with ctx.write() as s:
        if step.name in ("ingest_part", "enumerate_chunk", "finalize_part", "rank_part"):
            jp = _job_part(s, int(step.args[0]), lock=True)
            if jp.status in TERMINAL:
                return []
            if jp.run_id is not None:
                run = s.get(RunRow, jp.run_id)
                if run is not None and run.status == "running":
                    finish_run(s, jp.run_id, error=reason)
            _set_part(s, jp, status="failed", reason=f"{step.name} failed: {reason}")
            return settle(s, jp.job_id)
        if step.name == "plan_family":
            job_id, family = step.args
            jf = s.get(JobFamilyRow, (job_id, family))
            if jf is not None and jf.status not in ("done", "failed"):
                jf.status = "failed"
                jf.error = reason
                s.flush()
            return settle(s, str(job_id))
        if step.name == "start_job":
            s.execute(
                update(JobRow)
                .where(JobRow.id == step.args[0])
                .values(status="failed", error=reason, finished_at=now())
            )
        return []


STEPS: dict[str, Callable[..., Steps]] = {
    "start_job": start_job,
    "ingest_part": ingest_part,
    "enumerate_chunk": enumerate_chunk,
    "finalize_part": finalize_part,
    "rank_part": rank_part,
    "plan_family": plan_family,
}


def run_step(ctx: Context, step: Step) -> Steps:
    return STEPS[step.name](ctx, *step.args)
