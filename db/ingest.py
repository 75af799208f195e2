"""Bulk ingest of enumeration results, chunk by chunk.

:func:`ingest_chunk` takes configurations as the enumerator's arrays
(:class:`~enumerator.keys.Canonical`, optionally with ``u``, the four contact
parameters, and ``lam``, the force-closure null vector) or as SPEC-8 dicts (parsed by
:func:`formats.spec8.from_spec`) and stores them for the run's part revision and kit.
It is

- *validating*: the whole chunk is checked (keys, types, pegs against their key,
  finite numbers) before the database is touched; the error names the
  configuration and the field;
- *idempotent*: layouts and configurations are inserted with
  ``ON CONFLICT DO NOTHING`` on their natural keys, so a chunk ingested twice
  changes nothing;
- *transactional per chunk*: given an engine, a chunk is one transaction (retried
  on a PostgreSQL deadlock); given a session or connection, a savepoint, and the
  caller commits. A chunk that fails half way leaves nothing behind;
- *fast*: the chunk is loaded into temporary staging tables (PostgreSQL:
  ``COPY`` through psycopg 3; SQLite: ``executemany``) and merged into the real
  tables by the same two ``INSERT ... SELECT ... ON CONFLICT DO NOTHING``
  statements on both backends.

Pegs are stored in the key's slot order (left triples sorted by (i, j, R), then
the right ones); a configuration whose pegs come in another order is permuted,
together with its ``u`` and ``lambda``.
"""

from __future__ import annotations

import contextlib
import math
import random
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np
from sqlalchemy import Connection, Engine, text
from sqlalchemy.exc import DBAPIError
from sqlalchemy.orm import Session

from db.engine import writer
from db.keys import theta_code
from enumerator.fixture_types import TYPE_OF_KIND
from enumerator.keys import Canonical
from enumerator.layout import LayoutKeyError, parse_key, radius_codes
from enumerator.tolerance import THETA_SLACK
from fixvise.errors import IngestError, InputError
from formats.spec8 import from_spec, to_spec

_THETA_MAX = math.pi + THETA_SLACK
_RETRY_SQLSTATES = {"40P01", "40001"}  # deadlock detected, serialization failure
_MAX_ATTEMPTS = 5

LAYOUT_COLUMNS = (
    "key",
    "type",
    *(f"p{k}_{c}" for k in range(1, 5) for c in "ijr"),
    "width_left",
    "width_right",
    "height",
)
CONFIG_COLUMNS = (
    "key",
    "theta_urad",
    "theta",
    "x",
    "y",
    "gap_x",
    "e1",
    "e2",
    "e3",
    "e4",
    "u1",
    "u2",
    "u3",
    "u4",
    "lambda1",
    "lambda2",
    "lambda3",
    "lambda4",
)
_INT_COLUMNS = {"theta_urad", "e1", "e2", "e3", "e4", *LAYOUT_COLUMNS[2:]}
_TEXT_COLUMNS = {"key", "type"}

STAGE_LAYOUTS = "fixvise_stage_layouts"
STAGE_CONFIGS = "fixvise_stage_configs"


@dataclass(frozen=True)
class IngestStats:
    received: int  # configurations in the chunk
    inserted: int  # configurations that were new
    layouts_inserted: int  # layouts that were new


@dataclass(frozen=True)
class PreparedChunk:
    """A validated chunk: staging rows for layouts (one per key) and configurations."""

    layouts: list[tuple[Any, ...]]
    configs: list[tuple[Any, ...]]


# ----------------------------------------------------------------- validation


@lru_cache(maxsize=1 << 16)
def _layout(key: str) -> tuple[tuple[Any, ...], list[tuple[int, int, int, int]], int]:
    """A key's staging row, its pegs as ``(right, i, j, R)`` in slot order, and its kind
    (1, 2); raises :class:`LayoutKeyError`. Every pose of a layout carries its key."""
    p = parse_key(key)
    pegs = [v for q in p.slots for v in (q.i, q.j, q.r)]
    row = (p.key, p.type, *pegs, p.width_left, p.width_right, p.height)
    slots = [(int(q.jaw == "R"), q.i, q.j, q.r) for q in p.slots]
    return row, slots, 1 if p.type == "I" else 2


def _in_slot_order(cc: Canonical) -> Canonical:
    """``cc`` with each configuration's pegs (and ``u``, ``lam``) in the key's slot
    order: left, then right, each by ``(i, j, R)``. The enumerator's already are."""
    n = len(cc)
    rcode = radius_codes(cc.radius)
    flat = np.lexsort(
        (
            rcode.ravel(),
            cc.hole[..., 1].ravel(),
            cc.hole[..., 0].ravel(),
            cc.right.ravel(),
            np.repeat(np.arange(n), 4),
        )
    )
    order = (flat % 4).reshape(n, 4)
    if (order == np.arange(4)).all():
        return cc
    idx = np.arange(n)[:, None]
    return replace(
        cc,
        right=cc.right[idx, order],
        hole=cc.hole[idx, order],
        radius=cc.radius[idx, order],
        edge=cc.edge[idx, order],
        u=None if cc.u is None else cc.u[idx, order],
        lam=None if cc.lam is None else cc.lam[idx, order],
    )


def _nullable(a: np.ndarray | None, n: int) -> list[tuple[float | None, ...]]:
    """Columns of an optional (N, 4) array for the staging rows: NaN -> NULL."""
    if a is None:
        return [(None,) * n] * 4
    obj = a.T.astype(object)
    obj[np.isnan(a.T)] = None
    return [tuple(col) for col in obj.tolist()]


def prepare_chunk(configurations: Canonical | Sequence[Any], first_index: int = 0) -> PreparedChunk:
    """Validate a chunk and turn it into staging rows; raises :class:`IngestError`.

    ``configurations`` are arrays (as the enumerator gives them), or SPEC 8 dicts, which
    :func:`formats.spec8.from_spec` parses first. Each configuration must be in the
    store's range (finite, theta in (-pi, pi], edge indices) and its pegs and type must
    be its key's. The error names the first bad configuration (numbered from
    ``first_index``) and its field.
    """
    if isinstance(configurations, Canonical):
        cc = configurations
    else:
        try:
            cc = from_spec(configurations, first_index)
        except InputError as exc:
            raise IngestError(str(exc)) from None
    cc = _in_slot_order(cc)
    n = len(cc)
    keys = cc.key.tolist()
    layouts: dict[str, tuple[tuple[Any, ...], list[tuple[int, int, int, int]], int]] = {}
    bad_key: dict[str, str] = {}
    for key in dict.fromkeys(keys):
        try:
            layouts[key] = _layout(key)
        except LayoutKeyError as exc:
            bad_key[key] = str(exc)
    row_key = np.array([k in bad_key for k in keys], dtype=bool).reshape(n)
    names = sorted(layouts)
    index = {k: q for q, k in enumerate(names)}
    which = np.array([index.get(k, 0) for k in keys], dtype=np.int64).reshape(n)
    ok_key = ~row_key
    want_kind = np.array([layouts[k][2] for k in names] or [0])[which]
    want = np.array([layouts[k][1] for k in names] or np.zeros((1, 4, 4)), dtype=np.int64)
    got = np.stack(
        [
            cc.right.astype(np.int64),
            cc.hole[..., 0],
            cc.hole[..., 1],
            radius_codes(cc.radius),
        ],
        axis=-1,
    ).reshape(n, 4, 4)
    pose = np.stack([cc.theta, cc.x, cc.y, cc.gap_x], axis=-1).reshape(n, 4)
    finite = np.isfinite(pose)
    # the checks in the order of a configuration's fields: the first failing one is named
    checks: list[tuple[Any, Any]] = [
        (row_key, lambda q: bad_key[keys[q]]),
        (
            ok_key & (cc.kind != want_kind),
            lambda q: (
                f"type {TYPE_OF_KIND[int(cc.kind[q])]!r} does not match key "
                f"{keys[q]!r} ({layouts[keys[q]][0][1]})"
            ),
        ),
        *(
            (~finite[:, c], lambda q, c=c, f=f: f"{f} must be finite, got {float(pose[q, c])!r}")
            for c, f in enumerate(("theta", "x", "y", "gap_x"))
        ),
        (
            finite[:, 0] & (np.abs(cc.theta) > _THETA_MAX),
            lambda q: f"theta {float(cc.theta[q])!r} is outside (-pi, pi]",
        ),
        (
            (cc.edge < 0).any(axis=1),
            lambda q: f"peg edge {int(cc.edge[q].min())} is not an edge index",
        ),
        (
            ok_key & (got != want[which]).any(axis=(1, 2)),
            lambda q: (
                f"pegs {to_spec(cc.take(np.array([q])))[0]['pegs']!r} do not match key {keys[q]!r}"
            ),
        ),
    ]
    firsts = [int(np.argmax(m)) for m, _ in checks if m.any()]
    if firsts:
        q = min(firsts)
        message = next(say for m, say in checks if m[q])
        raise IngestError(f"configuration {first_index + q}: {message(q)}")
    theta = cc.theta.tolist()
    columns = [
        keys,
        [theta_code(t) for t in theta],
        theta,
        cc.x.tolist(),
        cc.y.tolist(),
        cc.gap_x.tolist(),
        *cc.edge.T.tolist(),
        *_nullable(cc.u, n),
        *_nullable(cc.lam, n),
    ]
    configs = list(zip(*columns, strict=True))
    return PreparedChunk([layouts[k][0] for k in names], configs)


# ----------------------------------------------------------------- database


def _pg_type(name: str) -> str:
    if name in _TEXT_COLUMNS:
        return "text"
    return "int4" if name in _INT_COLUMNS else "float8"


def _stage_ddl(dialect: str) -> list[str]:
    def col(name: str) -> str:
        if name in _TEXT_COLUMNS:
            return f'{name} TEXT COLLATE "C"' if dialect == "postgresql" else f"{name} TEXT"
        if name in _INT_COLUMNS:
            return f"{name} INTEGER"
        return f"{name} DOUBLE PRECISION" if dialect == "postgresql" else f"{name} REAL"

    suffix = " ON COMMIT DROP" if dialect == "postgresql" else ""
    out = []
    for table, cols in ((STAGE_LAYOUTS, LAYOUT_COLUMNS), (STAGE_CONFIGS, CONFIG_COLUMNS)):
        body = ", ".join(col(c) for c in cols)
        out.append(f"CREATE TEMPORARY TABLE IF NOT EXISTS {table} ({body}){suffix}")
    return out


_LAYOUT_LIST = ", ".join(LAYOUT_COLUMNS)
_CONFIG_VALUES = ", ".join(f"s.{c}" for c in CONFIG_COLUMNS[1:])
MERGE_LAYOUTS = text(
    f"INSERT INTO layouts (kit_id, {_LAYOUT_LIST}) "
    f"SELECT :kit_id, {_LAYOUT_LIST} FROM {STAGE_LAYOUTS} WHERE true ORDER BY key "
    "ON CONFLICT (kit_id, key) DO NOTHING"
)
MERGE_CONFIGS = text(
    "INSERT INTO configurations (part_revision_id, kit_id, layout_id, "
    f"{', '.join(CONFIG_COLUMNS[1:])}) "
    f"SELECT :revision_id, :kit_id, l.id, {_CONFIG_VALUES} "
    f"FROM {STAGE_CONFIGS} AS s JOIN layouts AS l ON l.kit_id = :kit_id AND l.key = s.key "
    "WHERE true ORDER BY l.id, s.theta_urad "
    "ON CONFLICT (part_revision_id, kit_id, layout_id, theta_urad) DO NOTHING"
)


def _load_staging(conn: Connection, chunk: PreparedChunk) -> None:
    dialect = conn.dialect.name
    for ddl in _stage_ddl(dialect):
        conn.exec_driver_sql(ddl)
    raw: Any = conn.connection.driver_connection
    if dialect == "postgresql":
        with raw.cursor() as cur:
            cur.execute(f"TRUNCATE {STAGE_LAYOUTS}, {STAGE_CONFIGS}")
            for table, cols, rows in (
                (STAGE_LAYOUTS, LAYOUT_COLUMNS, chunk.layouts),
                (STAGE_CONFIGS, CONFIG_COLUMNS, chunk.configs),
            ):
                sql = f"COPY {table} ({', '.join(cols)}) FROM STDIN (FORMAT BINARY)"
                with cur.copy(sql) as copy:
                    copy.set_types([_pg_type(c) for c in cols])
                    for row in rows:
                        copy.write_row(row)
    else:
        cur = raw.cursor()
        try:
            for table, cols, rows in (
                (STAGE_LAYOUTS, LAYOUT_COLUMNS, chunk.layouts),
                (STAGE_CONFIGS, CONFIG_COLUMNS, chunk.configs),
            ):
                cur.execute(f"DELETE FROM temp.{table}")
                marks = ", ".join("?" * len(cols))
                cur.executemany(f"INSERT INTO temp.{table} VALUES ({marks})", rows)
        finally:
            cur.close()


def _clear_staging(conn: Connection) -> None:
    if conn.dialect.name == "sqlite":
        conn.exec_driver_sql(f"DELETE FROM temp.{STAGE_LAYOUTS}")
        conn.exec_driver_sql(f"DELETE FROM temp.{STAGE_CONFIGS}")


def _run_target(conn: Connection, run_id: int) -> tuple[int, int]:
    row = conn.execute(
        text("SELECT part_revision_id, kit_id FROM enumeration_runs WHERE id = :id"),
        {"id": run_id},
    ).first()
    if row is None:
        raise IngestError(f"enumeration run {run_id} does not exist")
    return int(row[0]), int(row[1])


def _merge(conn: Connection, run_id: int, chunk: PreparedChunk) -> IngestStats:
    revision_id, kit_id = _run_target(conn, run_id)
    _load_staging(conn, chunk)
    n_layouts = conn.execute(MERGE_LAYOUTS, {"kit_id": kit_id}).rowcount
    n_configs = conn.execute(MERGE_CONFIGS, {"revision_id": revision_id, "kit_id": kit_id}).rowcount
    _clear_staging(conn)
    return IngestStats(len(chunk.configs), n_configs, n_layouts)


def _retryable(exc: DBAPIError) -> bool:
    return getattr(exc.orig, "sqlstate", None) in _RETRY_SQLSTATES


def ingest_prepared(
    target: Session | Engine | Connection, run_id: int, chunk: PreparedChunk
) -> IngestStats:
    """Store a chunk that :func:`prepare_chunk` validated (see :func:`ingest_chunk`)."""
    if not chunk.configs:
        return IngestStats(0, 0, 0)
    if isinstance(target, Engine):
        engine = writer(target)
        for attempt in range(1, _MAX_ATTEMPTS + 1):
            try:
                with engine.begin() as conn:
                    return _merge(conn, run_id, chunk)
            except DBAPIError as exc:
                if attempt == _MAX_ATTEMPTS or not _retryable(exc):
                    raise
                time.sleep(random.uniform(0.01, 0.05) * attempt)
        raise AssertionError("unreachable")  # pragma: no cover
    if isinstance(target, Session):
        with target.begin_nested():
            return _merge(target.connection(), run_id, chunk)
    with target.begin_nested():
        return _merge(target, run_id, chunk)


def ingest_chunk(
    target: Session | Engine | Connection,
    run_id: int,
    configurations: Canonical | Sequence[dict[str, Any]],
    first_index: int = 0,
) -> IngestStats:
    """Store a chunk of configurations (arrays, or SPEC-8 dicts) for run ``run_id``.

    ``target`` is an engine (the chunk is its own transaction, committed here) or a
    session or connection (the chunk runs in a savepoint; the caller commits).
    ``first_index`` only numbers configurations in error messages.
    """
    return ingest_prepared(target, run_id, prepare_chunk(configurations, first_index))


def ingest_chunks(
    engine: Engine,
    run_id: int,
    chunks: Iterable[Canonical | Sequence[dict[str, Any]] | PreparedChunk],
) -> IngestStats:
    """Ingest many chunks, each in its own transaction, in order.

    Pipelined: the next chunk is validated (Python) while the database stores the
    previous one (a worker thread; the driver releases the GIL while it waits). A
    failure stops at its chunk: earlier chunks stay stored (re-ingesting them later
    changes nothing), the failing one leaves nothing behind.
    """
    received = inserted = layouts = 0
    offset = 0
    pending: Future[IngestStats] | None = None

    def collect(f: Future[IngestStats]) -> None:
        nonlocal received, inserted, layouts
        st = f.result()
        received, inserted, layouts = (
            received + st.received,
            inserted + st.inserted,
            layouts + st.layouts_inserted,
        )

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="fixvise-ingest") as pool:
        try:
            for chunk in chunks:
                prepared = (
                    chunk if isinstance(chunk, PreparedChunk) else prepare_chunk(chunk, offset)
                )
                offset += len(prepared.configs)
                if pending is not None:
                    collect(pending)
                pending = pool.submit(ingest_prepared, engine, run_id, prepared)
            if pending is not None:
                collect(pending)
                pending = None
        finally:
            if pending is not None and not pending.done():
                pending.cancel()
                with contextlib.suppress(Exception):
                    pending.result()
    return IngestStats(received, inserted, layouts)
