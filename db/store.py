"""The store's high-level API.

- :func:`open_store` makes the engine for a URL (``None``: the embedded SQLite file
  in the user's data directory, migrated automatically); other databases must be
  at the migrations' head (``fixvise db upgrade``).
- :func:`register_kit`, :func:`register_part_revision`, :func:`start_run`,
  :func:`finish_run` and the family functions take a session: one unit of work,
  the caller's, which the caller commits.
- :func:`find_completed_run` and :func:`store_result` are what ``fixvise enumerate
  --db`` needs: "already planned?" (no writes) and "store this result" (its own
  transactions: the run, then one per chunk of configurations, then the run's end).

Reading stored configurations back is :mod:`db.reads` (:func:`db.reads.stored_result`).
"""

from __future__ import annotations

import contextlib
import functools
import importlib.metadata
import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import numpy as np
from sqlalchemy import Engine, delete, select, update
from sqlalchemy.dialects.postgresql import insert as pg_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.orm import Session, sessionmaker

from db import migrate
from db.engine import make_engine, normalize_url, writer
from db.errors import describe, reaching
from db.ingest import ingest_chunks, prepare_chunk
from db.keys import content_hash, kit_content, kit_hash, revision_hash
from db.models import (
    Base,
    ConfigurationRow,
    FamilyMemberRow,
    FamilyRow,
    KitRow,
    MetricRow,
    PartRevisionRow,
    PartRow,
    RunRow,
)
from db.queries import FixtureCounts, completed_run_id, fixture_counts
from db.writelock import write_gate
from enumerator.keys import Canonical
from enumerator.model import Kit, Part, parse_kit
from enumerator.result import counts
from fixvise.errors import IngestError, InputError, NotMigratedError, StoreError
from fixvise.settings import default_database_url, ensure_default_directory, is_default_url
from formats.spec8 import from_spec

DEFAULT_CHUNK = 10_000
METRIC_BATCH = 5_000  # metric rows per executemany in store_metrics


def _now() -> datetime:
    return datetime.now(UTC)


@functools.cache  # the code that runs is the version installed when it was imported
def enumerator_version() -> str:
    try:
        return importlib.metadata.version("fixvise")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - not installed
        return "unknown"


# ----------------------------------------------------------------- the store


@dataclass
class Store:
    """An engine and its session factories. Close it (or use ``with``) when done."""

    url: str
    engine: Engine

    def __post_init__(self) -> None:
        self._reader = sessionmaker(self.engine, expire_on_commit=False)
        self._writer = sessionmaker(writer(self.engine), expire_on_commit=False)
        self._gate = write_gate(self.url)

    def session(self) -> Session:
        """A session for reading (a new unit of work)."""
        return self._reader()

    def write_session(self) -> Session:
        """A session for writing: on SQLite its transactions take the write lock at once."""
        return self._writer()

    @contextlib.contextmanager
    def unit_of_work(self) -> Iterator[Session]:
        """``with store.unit_of_work() as s:`` a write session, committed on success.

        On an SQLite file the unit of work first holds the database's write gate
        (:mod:`db.writelock`): writers wait for each other there, woken at once.
        """
        gate = self._gate.hold() if self._gate is not None else contextlib.nullcontext()
        with gate, self.write_session() as s, s.begin():
            yield s

    def close(self) -> None:
        self.engine.dispose()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_store(
    url: str | None = None, *, migrate_schema: bool | None = None, **engine_kwargs: Any
) -> Store:
    """Open the store at ``url`` (``None``: the embedded default).

    ``migrate_schema`` runs the migrations first. By default that happens for the
    embedded default and for an empty database (a new SQLite file, a new PostgreSQL
    database), as users expect of an embedded store; a database at an older migration
    is never upgraded behind its owner's back: :class:`StoreError` says to run
    ``fixvise db upgrade``. ``False`` only checks that the database is at head.
    """
    if url is None:
        url = default_database_url()
    norm = normalize_url(url)
    is_default = is_default_url(url)
    ensure_default_directory(url)
    engine = make_engine(norm, **engine_kwargs)
    try:
        with reaching(norm):
            if migrate_schema is None:
                migrate_schema = is_default or migrate.is_empty(engine)
            if migrate_schema:
                migrate.upgrade(engine)
            else:
                migrate.check_current(engine)
    except NotMigratedError as exc:
        engine.dispose()
        raise StoreError(f"{norm.render_as_string(hide_password=True)}: {exc}") from None
    except BaseException:
        engine.dispose()
        raise
    return Store(norm.render_as_string(hide_password=False), engine)


def _insert_ignore(
    session: Session, model: type[Base], values: dict[str, Any], keys: Sequence[str]
) -> int:
    """INSERT ... ON CONFLICT (keys) DO NOTHING; the number of rows inserted (0 or 1)."""
    dialect = session.get_bind().dialect.name
    ins = pg_insert if dialect == "postgresql" else sqlite_insert
    stmt = (
        ins(model)
        .values(**values)
        .on_conflict_do_nothing(index_elements=list(keys))
        .returning(model.__table__.c[keys[0]])
    )
    return len(session.execute(stmt).all())


# ----------------------------------------------------------------- kits and parts


def find_kit(session: Session, kit: Kit) -> int | None:
    return session.scalar(select(KitRow.id).where(KitRow.content_hash == kit_hash(kit)))


def register_kit(session: Session, kit: Kit) -> int:
    """The kit's id, inserting the kit if it is new (identified by its content)."""
    d = kit.to_dict()
    _insert_ignore(
        session,
        KitRow,
        {
            "content_hash": kit_hash(kit),
            "units": kit.units,
            "lx": kit.lx,
            "ly": kit.ly,
            "radii": kit_content(kit)["radii"],
            "nx": kit.nx,
            "ny": kit.ny,
            "sigma_min": kit.sigma_min,
            "sigma_max": d["sigma_max"],
            "definition": d,
            "created_at": _now(),
        },
        ["content_hash"],
    )
    kit_id = find_kit(session, kit)
    assert kit_id is not None
    return kit_id


def kit_of(session: Session, kit_id: int) -> Kit:
    row = session.get(KitRow, kit_id)
    if row is None:
        raise StoreError(f"kit {kit_id} is not in the store")
    return parse_kit(row.definition, where=f"stored kit {kit_id}")


@dataclass(frozen=True)
class Revision:
    id: int
    part_id: int
    part: str
    content_hash: str
    created: bool  # True when this registration added it


def find_revision(session: Session, part: Part) -> int | None:
    """The id of the revision of ``part`` with its geometry, if it is registered."""
    return session.scalar(
        select(PartRevisionRow.id)
        .join(PartRow, PartRow.id == PartRevisionRow.part_id)
        .where(PartRow.name == part.name, PartRevisionRow.content_hash == revision_hash(part))
    )


def register_part_revision(session: Session, part: Part) -> Revision:
    """Register ``part`` (by name) and its geometry; an unchanged part finds its revision.

    The revision becomes the part's current one.
    """
    now = _now()
    _insert_ignore(session, PartRow, {"name": part.name, "created_at": now}, ["name"])
    part_id = session.scalar(select(PartRow.id).where(PartRow.name == part.name))
    assert part_id is not None
    digest = revision_hash(part)
    created = _insert_ignore(
        session,
        PartRevisionRow,
        {
            "part_id": part_id,
            "content_hash": digest,
            "units": part.units,
            "geometry": part.to_dict(),
            "edge_map": [list(e) for e in part.edge_map],
            "created_at": now,
            "registered_at": now,
        },
        ["part_id", "content_hash"],
    )
    rev_id = session.scalar(
        select(PartRevisionRow.id).where(
            PartRevisionRow.part_id == part_id, PartRevisionRow.content_hash == digest
        )
    )
    assert rev_id is not None
    if not created:
        session.execute(
            update(PartRevisionRow).where(PartRevisionRow.id == rev_id).values(registered_at=now)
        )
    return Revision(rev_id, part_id, part.name, digest, bool(created))


def delete_part_revision(session: Session, revision_id: int) -> None:
    """Delete a revision with its runs, configurations and their metrics.

    (``configurations`` has no foreign keys, for ingest speed, so this is explicit.)
    """
    configs = select(ConfigurationRow.id).where(ConfigurationRow.part_revision_id == revision_id)
    session.execute(delete(MetricRow).where(MetricRow.configuration_id.in_(configs)))
    session.execute(
        delete(ConfigurationRow).where(ConfigurationRow.part_revision_id == revision_id)
    )
    session.execute(delete(RunRow).where(RunRow.part_revision_id == revision_id))
    session.execute(delete(PartRevisionRow).where(PartRevisionRow.id == revision_id))


# ----------------------------------------------------------------- metrics


@dataclass(frozen=True)
class Metric:
    """A metric of a configuration (SPEC 4): its name, parameters and value."""

    configuration_id: int
    name: str
    value: float
    params: dict[str, Any] | None = None
    worst_wrench: Sequence[float] | None = None
    contact_forces: Sequence[float] | None = None


@dataclass(frozen=True)
class PreparedMetrics:
    """Metric rows ready to insert: ``(configuration_id, name, params, params_hash,
    value, worst_wrench, contact_forces)`` with the JSON columns already encoded.

    Encoding is most of the cost of storing metrics; a step prepares its rows before
    it takes the write lock (on SQLite one writer at a time) and only inserts under it.
    """

    rows: tuple[tuple[int, str, str, str, float, str | None, str | None], ...]


def _json_or_none(values: Sequence[float] | None, what: str) -> str | None:
    if values is None:
        return None
    try:
        return json.dumps([float(v) for v in values], allow_nan=False, separators=(",", ":"))
    except ValueError:
        raise ValueError(f"{what}: not all finite ({list(values)})") from None


def prepare_metrics(metrics: Sequence[Metric]) -> PreparedMetrics:
    """Validate and encode metrics for :func:`store_metrics` (no database needed)."""
    hashes: dict[str, tuple[str, str]] = {}
    rows = []
    for m in metrics:
        params = dict(m.params or {})
        canon = json.dumps(params, sort_keys=True, separators=(",", ":"))
        enc = hashes.get(canon)
        if enc is None:
            enc = hashes[canon] = (canon, content_hash(params))
        where = f"metric {m.name!r} of configuration {m.configuration_id}"
        value = float(m.value)
        if math.isnan(value):
            raise ValueError(f"{where}: the value is NaN")
        rows.append(
            (
                int(m.configuration_id),
                str(m.name),
                enc[0],
                enc[1],
                value,
                _json_or_none(m.worst_wrench, f"{where}, worst_wrench"),
                _json_or_none(m.contact_forces, f"{where}, contact_forces"),
            )
        )
    return PreparedMetrics(tuple(rows))


def prepare_metric_arrays(
    name: str,
    configuration_ids: Sequence[int] | np.ndarray,
    values: Sequence[float] | np.ndarray,
    worst_wrench: np.ndarray | None = None,
    contact_forces: np.ndarray | None = None,
    params: dict[str, Any] | None = None,
) -> PreparedMetrics:
    """:func:`prepare_metrics` of one metric for many configurations given as arrays:
    ``configuration_ids`` and ``values`` (N,), ``worst_wrench`` (N, 3) and
    ``contact_forces`` (N, k) or None, one ``params`` for all (the same rows, without a
    :class:`Metric` per configuration)."""
    ids = np.asarray(configuration_ids, dtype=np.int64).reshape(-1)
    vals = np.asarray(values, dtype=float).reshape(-1)
    if len(vals) != len(ids):
        raise ValueError(f"metric {name!r}: {len(ids)} configurations but {len(vals)} values")
    nan = np.flatnonzero(np.isnan(vals))
    if len(nan):
        raise ValueError(f"metric {name!r} of configuration {ids[nan[0]]}: the value is NaN")
    encoded: list[list[str] | None] = []
    for arr, what in ((worst_wrench, "worst_wrench"), (contact_forces, "contact_forces")):
        if arr is None:
            encoded.append(None)
            continue
        a = np.asarray(arr, dtype=float).reshape(len(ids), -1)
        bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
        if len(bad):
            raise ValueError(
                f"metric {name!r} of configuration {ids[bad[0]]}, {what}: not all finite "
                f"({a[bad[0]].tolist()})"
            )
        # the JSON of a list of finite floats (json.dumps writes float.__repr__ too)
        encoded.append(["[" + ",".join(map(repr, row)) + "]" for row in a.tolist()])
    p = dict(params or {})
    canon = json.dumps(p, sort_keys=True, separators=(",", ":"))
    digest = content_hash(p)
    n = len(ids)
    wrench = encoded[0] if encoded[0] is not None else [None] * n
    forces = encoded[1] if encoded[1] is not None else [None] * n
    rows = tuple(
        (cid, name, canon, digest, v, w, f)
        for cid, v, w, f in zip(ids.tolist(), vals.tolist(), wrench, forces, strict=True)
    )
    return PreparedMetrics(rows)


_METRIC_COLUMNS = "configuration_id, name, params, params_hash, value, worst_wrench, contact_forces"


def store_metrics(session: Session, metrics: Sequence[Metric] | PreparedMetrics) -> int:
    """Store metrics; one already stored (same configuration, name, parameters) stays.

    Returns the number of new rows. The rows go in as plain ``executemany`` of one
    ``INSERT ... ON CONFLICT DO NOTHING`` (the driver's own, no ORM), in the order
    given; pass :class:`PreparedMetrics` to have the encoding done beforehand.
    """
    prepared = metrics if isinstance(metrics, PreparedMetrics) else prepare_metrics(metrics)
    if not prepared.rows:
        return 0
    conn = session.connection()
    if conn.dialect.name == "postgresql":
        # the JSON columns get text: an explicit cast, whatever type the driver sends
        values = "%s, %s, CAST(%s AS JSON), %s, %s, CAST(%s AS JSON), CAST(%s AS JSON)"
    else:
        values = "?, ?, ?, ?, ?, ?, ?"
    sql = (
        f"INSERT INTO {MetricRow.__tablename__} ({_METRIC_COLUMNS}) VALUES ({values}) "
        "ON CONFLICT (configuration_id, name, params_hash) DO NOTHING"
    )
    n = 0
    rows = list(prepared.rows)  # a list: exec_driver_sql reads a tuple as one row
    for k in range(0, len(rows), METRIC_BATCH):
        n += max(0, conn.exec_driver_sql(sql, rows[k : k + METRIC_BATCH]).rowcount)
    return n


# ----------------------------------------------------------------- families


def create_family(session: Session, name: str, kit_id: int | None = None) -> int:
    """The family's id, creating it if needed (and setting its kit when given)."""
    found = session.execute(
        select(FamilyRow.id, FamilyRow.kit_id).where(FamilyRow.name == name)
    ).first()
    if found is None:
        _insert_ignore(
            session, FamilyRow, {"name": name, "kit_id": kit_id, "created_at": _now()}, ["name"]
        )
        found = session.execute(
            select(FamilyRow.id, FamilyRow.kit_id).where(FamilyRow.name == name)
        ).first()
    assert found is not None
    fam_id, current = found
    if kit_id is not None and current != kit_id:
        session.execute(update(FamilyRow).where(FamilyRow.id == fam_id).values(kit_id=kit_id))
    return int(fam_id)


def add_family_members(session: Session, family_id: int, part_names: Sequence[str]) -> None:
    """Add parts (which must be registered) to a family; members already in it stay."""
    for name in part_names:
        part_id = session.scalar(select(PartRow.id).where(PartRow.name == name))
        if part_id is None:
            raise StoreError(f"part {name!r} is not in the store")
        _insert_ignore(
            session,
            FamilyMemberRow,
            {"family_id": family_id, "part_id": part_id},
            ["family_id", "part_id"],
        )


# ----------------------------------------------------------------- runs


@dataclass(frozen=True)
class RunInfo:
    id: int
    revision_id: int
    kit_id: int
    status: str
    started_at: datetime
    finished_at: datetime | None
    counts: FixtureCounts | None
    error: str | None
    enumerator_version: str


def _utc(t: datetime | None) -> datetime | None:
    """SQLite hands back naive datetimes; they were stored in UTC."""
    return t.replace(tzinfo=UTC) if t is not None and t.tzinfo is None else t


def _run_info(row: RunRow) -> RunInfo:
    counts = None
    if row.n_configurations is not None:
        counts = FixtureCounts(
            row.n_fixtures or 0, row.n_type_i or 0, row.n_type_ii or 0, row.n_configurations
        )
    return RunInfo(
        row.id,
        row.part_revision_id,
        row.kit_id,
        row.status,
        _utc(row.started_at) or row.started_at,
        _utc(row.finished_at),
        counts,
        row.error,
        row.enumerator_version,
    )


def start_run(session: Session, revision_id: int, kit_id: int, version: str | None = None) -> int:
    """Record a new, running enumeration of a revision with a kit; its id."""
    row = RunRow(
        part_revision_id=revision_id,
        kit_id=kit_id,
        status="running",
        started_at=_now(),
        enumerator_version=version or enumerator_version(),
    )
    session.add(row)
    session.flush()
    return row.id


def finish_run(
    session: Session,
    run_id: int,
    *,
    error: str | None = None,
    expected: FixtureCounts | None = None,
) -> RunInfo:
    """End a run: ``completed`` with the counts of what is stored, or ``failed``.

    With ``expected`` (the result's counts), a stored total that differs fails the
    run: something was lost or merged.
    """
    row = session.get(RunRow, run_id)
    if row is None:
        raise StoreError(f"enumeration run {run_id} does not exist")
    counts = fixture_counts(session, row.part_revision_id, row.kit_id)
    if error is None and expected is not None and expected != counts:
        error = f"stored counts {counts.to_dict()} differ from the result's {expected.to_dict()}"
    row.status = "failed" if error is not None else "completed"
    row.error = error
    row.finished_at = _now()
    row.n_fixtures, row.n_type_i, row.n_type_ii = counts.fixtures, counts.type_i, counts.type_ii
    row.n_configurations = counts.configurations
    session.flush()
    return _run_info(row)


@contextlib.contextmanager
def _session_for(target: Store | Session | str | None) -> Iterator[Session]:
    if isinstance(target, Session):
        yield target
    elif isinstance(target, Store):
        with target.session() as s:
            yield s
    else:
        with open_store(target) as store, store.session() as s:
            yield s


def find_completed_run(
    target: Store | Session | str | None, revision: Part | int, kit: Kit | int
) -> RunInfo | None:
    """The latest completed run of a revision (a :class:`Part` or a revision id) with a
    kit (a :class:`Kit` or a kit id); ``None`` when it was never planned. No writes.

    ``target`` is a store, a session or a URL (``None``: the embedded default).
    """
    with _session_for(target) as s:
        rev_id = find_revision(s, revision) if isinstance(revision, Part) else revision
        kit_id = find_kit(s, kit) if isinstance(kit, Kit) else kit
        if rev_id is None or kit_id is None:
            return None
        run_id = completed_run_id(s, rev_id, kit_id)
        row = None if run_id is None else s.get(RunRow, run_id)
        return None if row is None else _run_info(row)


# ----------------------------------------------------------------- results


@dataclass(frozen=True)
class StoreOutcome:
    run: RunInfo
    revision_id: int
    kit_id: int
    already_planned: bool  # True: a completed run existed and nothing was done
    inserted: int  # configurations new to the store


def _expected_counts(result: dict[str, Any]) -> FixtureCounts | None:
    c = result.get("counts")
    if not isinstance(c, dict):
        return None
    try:
        return FixtureCounts(
            int(c["fixtures"]), int(c["type_i"]), int(c["type_ii"]), int(c["configurations"])
        )
    except (KeyError, TypeError, ValueError):
        raise IngestError(
            "result 'counts' needs fixtures, type_i, type_ii, configurations"
        ) from None


def _from_result(part: Part, kit: Kit, result: Any) -> tuple[Canonical, FixtureCounts | None]:
    """The configurations and counts of a SPEC 8 result of ``part`` with ``kit``."""
    if not isinstance(result, dict) or not isinstance(result.get("configurations"), list):
        raise IngestError("result: expected an object with a 'configurations' list")
    if "kit" in result:
        try:
            same = kit_hash(parse_kit(result["kit"], where="result kit")) == kit_hash(kit)
        except InputError as exc:
            raise IngestError(str(exc)) from None
        if not same:
            raise IngestError("result: its 'kit' is not the kit given")
    if result.get("part", part.name) != part.name:
        raise IngestError(f"result is for part {result.get('part')!r}, not {part.name!r}")
    expected = _expected_counts(result)
    try:
        return from_spec(result["configurations"]), expected
    except InputError as exc:
        raise IngestError(str(exc)) from None


def store_result(
    url_or_store: Store | str | None,
    part: Part,
    kit: Kit,
    result: Canonical | dict[str, Any],
    *,
    chunk_size: int = DEFAULT_CHUNK,
    version: str | None = None,
    force: bool = False,
) -> StoreOutcome:
    """Store the configurations of ``part`` with ``kit``: arrays, or a SPEC 8 result
    dictionary (a file's; its counts, when given, must be what is stored).

    The whole result is validated first (nothing is stored if it is bad). If the
    part's revision already has a completed run with the kit, nothing is done
    (``already_planned``) unless ``force``. Otherwise: a run is started, the
    configurations are ingested chunk by chunk (each chunk its own transaction,
    idempotent, so an interrupted store can simply be repeated) and the run is
    completed with the stored counts (or failed, with the reason, if a chunk failed
    or the counts do not match the result's).
    """
    if isinstance(result, Canonical):
        configs = result
        c = counts(configs)
        expected: FixtureCounts | None = FixtureCounts(
            c["fixtures"], c["type_i"], c["type_ii"], c["configurations"]
        )
    else:
        configs, expected = _from_result(part, kit, result)
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be at least 1, got {chunk_size}")
    chunks = [
        prepare_chunk(configs.take(slice(k, k + chunk_size)), k)
        for k in range(0, len(configs), chunk_size)
    ]
    owned = not isinstance(url_or_store, Store)
    store = open_store(url_or_store) if not isinstance(url_or_store, Store) else url_or_store
    try:
        with store.unit_of_work() as s:
            rev = register_part_revision(s, part)
            kit_id = register_kit(s, kit)
            done = None if force else find_completed_run(s, rev.id, kit_id)
            if done is not None:
                return StoreOutcome(done, rev.id, kit_id, True, 0)
            run_id = start_run(s, rev.id, kit_id, version)
        try:
            inserted = ingest_chunks(store.engine, run_id, chunks).inserted
        except BaseException as exc:
            with store.unit_of_work() as s:
                finish_run(s, run_id, error=describe(exc))
            raise
        with store.unit_of_work() as s:
            info = finish_run(s, run_id, expected=expected)
        if info.status != "completed":
            raise StoreError(f"run {run_id} failed: {info.error}")
        return StoreOutcome(info, rev.id, kit_id, False, inserted)
    finally:
        if owned:
            store.close()
