"""Bulk ingest of enumeration results, chunk by chunk.

:func:`ingest_chunk` takes a list of SPEC-8 configuration dicts (optionally with
``"u"``, the four contact parameters, and ``"lambda"``, the force-closure null
vector, both in the order of ``"pegs"``) and stores them for the run's part
revision and kit. It is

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
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Connection, Engine, text
from sqlalchemy.exc import DBAPIError
from sqlalchemy.orm import Session

from db.engine import writer
from db.keys import theta_code
from enumerator.layout import RADIUS_SCALE, Layout, LayoutKeyError, parse_key, radius_code
from fixvise.errors import IngestError

_THETA_MAX = math.pi + 1e-9
_JAW_RANK = {"L": 0, "R": 1}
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


def _layout_row(p: Layout) -> tuple[Any, ...]:
    pegs = [v for q in p.slots for v in (q.i, q.j, q.r)]
    return (p.key, p.type, *pegs, p.width_left, p.width_right, p.height)


def _finite(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise IngestError(f"{what} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise IngestError(f"{what} must be finite, got {value!r}")
    return x


def _four(value: Any, what: str) -> list[float | None]:
    if value is None:
        return [None, None, None, None]
    if not isinstance(value, list | tuple) or len(value) != 4:
        raise IngestError(f"{what} must be a list of 4 numbers or null, got {value!r}")
    return [_finite(v, f"{what}[{q}]") for q, v in enumerate(value)]


_NONE4: tuple[None, None, None, None] = (None, None, None, None)


def _prepare_fast(c: Any, patterns: dict[str, Layout]) -> tuple[Any, ...] | None:
    """The common case in few operations; ``None`` sends it to :func:`_prepare_one`.

    Accepts only what :func:`_prepare_one` accepts: well-formed, canonical peg order,
    plain ``int``/``float`` numbers, all finite, theta in range.
    """
    try:
        p = patterns[c["key"]]
        if c["type"] != p.type:
            return None
        theta, x, y, gap_x = c["theta"], c["x"], c["y"], c["gap_x"]
        q0, q1, q2, q3 = c["pegs"]
        slots = [
            (_JAW_RANK[q["jaw"]], q["i"], q["j"], round(q["radius"] * RADIUS_SCALE))
            for q in (q0, q1, q2, q3)
        ]
        edges = (q0["edge"], q1["edge"], q2["edge"], q3["edge"])
        u = c.get("u")
        lam = c.get("lambda")
    except (KeyError, TypeError, ValueError, AttributeError):
        return None
    if slots != _expected_slots(p):
        return None
    nums = [theta, x, y, gap_x]
    if u is not None:
        if type(u) is not list or len(u) != 4:
            return None
        nums += u
    else:
        u = _NONE4
    if lam is not None:
        if type(lam) is not list or len(lam) != 4:
            return None
        nums += lam
    else:
        lam = _NONE4
    for v in nums:
        if type(v) is not float and type(v) is not int:
            return None
    for e in edges:
        if type(e) is not int or e < 0:
            return None
    if not math.isfinite(math.fsum(nums)) or abs(theta) > _THETA_MAX:
        return None
    return (p.key, theta_code(theta), theta, x, y, gap_x, *edges, *u, *lam)


def _prepare_one(c: Any, where: str, patterns: dict[str, Layout]) -> tuple[Any, ...]:
    """Validate one configuration; the error names it and the field."""
    if not isinstance(c, dict):
        raise IngestError(f"{where}: expected an object, got {type(c).__name__}")
    key = c.get("key")
    p = patterns.get(key) if isinstance(key, str) else None
    if p is None:
        try:
            p = parse_key(key)
        except LayoutKeyError as exc:
            raise IngestError(f"{where}: {exc}") from None
        patterns[p.key] = p
    if c.get("type") != p.type:
        raise IngestError(f"{where}: type {c.get('type')!r} does not match key {key!r} ({p.type})")
    theta = _finite(c.get("theta"), f"{where}: theta")
    if abs(theta) > _THETA_MAX:
        raise IngestError(f"{where}: theta {theta!r} is outside (-pi, pi]")
    x = _finite(c.get("x"), f"{where}: x")
    y = _finite(c.get("y"), f"{where}: y")
    gap_x = _finite(c.get("gap_x"), f"{where}: gap_x")
    pegs = c.get("pegs")
    if not isinstance(pegs, list) or len(pegs) != 4:
        raise IngestError(f"{where}: pegs must be a list of 4 pegs")
    try:
        slots = [
            (_JAW_RANK[q["jaw"]], int(q["i"]), int(q["j"]), radius_code(q["radius"])) for q in pegs
        ]
        edges = [q["edge"] for q in pegs]
    except (KeyError, TypeError, ValueError):
        raise IngestError(
            f"{where}: each peg needs jaw 'L'|'R', integers i, j, edge and a radius"
        ) from None
    for e in edges:
        if isinstance(e, bool) or not isinstance(e, int) or e < 0:
            raise IngestError(f"{where}: peg edge {e!r} is not an edge index")
    u = _four(c.get("u"), f"{where}: u")
    lam = _four(c.get("lambda"), f"{where}: lambda")
    expected = _expected_slots(p)
    if slots != expected:
        order = sorted(range(4), key=slots.__getitem__)
        if [slots[q] for q in order] != expected:
            raise IngestError(f"{where}: pegs {pegs!r} do not match key {p.key!r}")
        edges = [edges[q] for q in order]
        u = [u[q] for q in order]
        lam = [lam[q] for q in order]
    return (p.key, theta_code(theta), theta, x, y, gap_x, *edges, *u, *lam)


_EXPECTED: dict[str, list[tuple[int, int, int, int]]] = {}


def _expected_slots(p: Layout) -> list[tuple[int, int, int, int]]:
    e = _EXPECTED.get(p.key)
    if e is None:
        if len(_EXPECTED) > 65536:
            _EXPECTED.clear()
        e = [(_JAW_RANK[jaw], i, j, r) for jaw, i, j, r in p.slots]
        _EXPECTED[p.key] = e
    return e


def prepare_chunk(configurations: Sequence[Any], first_index: int = 0) -> PreparedChunk:
    """Validate a chunk and turn it into staging rows; raises :class:`IngestError`."""
    if not isinstance(configurations, Sequence) or isinstance(configurations, str | bytes):
        raise IngestError("configurations must be a list of configuration objects")
    patterns: dict[str, Layout] = {}
    configs = []
    for k, c in enumerate(configurations):
        if isinstance(c, dict):
            key = c.get("key")
            if isinstance(key, str) and key not in patterns:
                with contextlib.suppress(LayoutKeyError):
                    patterns[key] = parse_key(key)
        row = _prepare_fast(c, patterns)
        if row is None:
            row = _prepare_one(c, f"configuration {first_index + k}", patterns)
        configs.append(row)
    layouts = [_layout_row(patterns[k]) for k in sorted(patterns)]
    return PreparedChunk(layouts, configs)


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
    configurations: Sequence[dict[str, Any]],
    first_index: int = 0,
) -> IngestStats:
    """Store a chunk of SPEC-8 configurations for enumeration run ``run_id``.

    ``target`` is an engine (the chunk is its own transaction, committed here) or a
    session or connection (the chunk runs in a savepoint; the caller commits).
    ``first_index`` only numbers configurations in error messages.
    """
    return ingest_prepared(target, run_id, prepare_chunk(configurations, first_index))


def ingest_chunks(
    engine: Engine,
    run_id: int,
    chunks: Iterable[Sequence[dict[str, Any]] | PreparedChunk],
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
