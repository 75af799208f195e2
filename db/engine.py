"""Engines for the two supported backends, chosen by URL.

- SQLite (``sqlite:///path``): WAL journal, a busy timeout, foreign keys on; the
  driver's own transaction handling is replaced by explicit ``BEGIN`` so that
  savepoints work and write units of work can take the write lock up front
  (``BEGIN IMMEDIATE``, see :func:`writer`).
- PostgreSQL (``postgresql://`` or ``postgresql+psycopg://``) through psycopg 3, which
  bulk ingest needs for ``COPY``.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import URL, Connection, make_url

from fixvise.errors import StoreURLError

SQLITE_BUSY_TIMEOUT_MS = 60_000
_BEGIN_OPTION = "fixvise_sqlite_begin"


def normalize_url(url: str | URL) -> URL:
    """Check the URL's backend and pick the psycopg 3 driver for PostgreSQL."""
    u = make_url(url) if isinstance(url, str) else url
    backend, _, driver = u.drivername.partition("+")
    if backend in ("postgresql", "postgres"):
        if driver not in ("", "psycopg"):
            raise StoreURLError(
                f"database URL {u.render_as_string(hide_password=True)!r}: the store needs "
                "the psycopg 3 driver (postgresql+psycopg://...)"
            )
        return u.set(drivername="postgresql+psycopg")
    if backend == "sqlite":
        if driver not in ("", "pysqlite"):
            raise StoreURLError(f"database URL {u!s}: use the standard sqlite driver")
        return u
    raise StoreURLError(
        f"database URL {u.render_as_string(hide_password=True)!r}: unsupported backend "
        f"{backend!r} (use sqlite:///FILE or postgresql+psycopg://...)"
    )


def make_engine(url: str | URL, **kwargs: Any) -> Engine:
    """An engine for ``url`` with the store's connection settings."""
    u = normalize_url(url)
    if u.get_backend_name() == "sqlite":
        connect_args = dict(kwargs.pop("connect_args", {}))
        connect_args.setdefault("timeout", SQLITE_BUSY_TIMEOUT_MS / 1000)
        engine = create_engine(u, connect_args=connect_args, **kwargs)
        _configure_sqlite(engine)
        return engine
    # a pooled connection the server dropped (restart, failover, terminated backend) is
    # replaced at checkout instead of failing the next statement
    kwargs.setdefault("pool_pre_ping", True)
    return create_engine(u, **kwargs)


def _configure_sqlite(engine: Engine) -> None:
    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_conn: Any, _record: Any) -> None:
        dbapi_conn.isolation_level = None  # we emit BEGIN ourselves (see _on_begin)
        cur = dbapi_conn.cursor()
        try:
            cur.execute(f"PRAGMA busy_timeout = {SQLITE_BUSY_TIMEOUT_MS}")
            cur.execute("PRAGMA journal_mode = WAL")
            cur.execute("PRAGMA synchronous = NORMAL")
            cur.execute("PRAGMA foreign_keys = ON")
            cur.execute("PRAGMA temp_store = MEMORY")
        finally:
            cur.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn: Connection) -> None:
        mode = conn.get_execution_options().get(_BEGIN_OPTION, "DEFERRED")
        conn.exec_driver_sql(f"BEGIN {mode}")


def writer(engine: Engine) -> Engine:
    """The engine for write units of work: on SQLite they take the write lock at BEGIN.

    (A deferred transaction that reads first and writes later can fail at once with
    ``SQLITE_BUSY`` when another writer got in between; ``BEGIN IMMEDIATE`` waits for
    the busy timeout instead.) On PostgreSQL this is the engine itself.
    """
    if engine.dialect.name == "sqlite":
        return engine.execution_options(**{_BEGIN_OPTION: "IMMEDIATE"})
    return engine
