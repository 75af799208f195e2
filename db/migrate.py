"""Alembic migrations, run from code: :func:`upgrade` is ``alembic upgrade head``.

The migration scripts ship inside the package (``db/migrations``); ``env.py`` takes
the connection (or URL) passed here, so no ``alembic.ini`` is needed at run time.
``db/alembic.ini`` is for developers writing new revisions
(``alembic -c db/alembic.ini -x url=sqlite:///dev.sqlite3 revision --autogenerate``).
"""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Connection, Engine, inspect, text
from sqlalchemy.engine import URL
from sqlalchemy.pool import NullPool

from db.engine import make_engine, writer
from db.errors import reaching
from fixvise.errors import NotMigratedError

MIGRATIONS = Path(__file__).resolve().parent / "migrations"
#: Key of the PostgreSQL advisory lock that serialises concurrent upgrades.
_LOCK_KEY = 0x66697876  # "fixv"


def alembic_config(connection: Connection | None = None) -> Config:
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    if connection is not None:
        cfg.attributes["connection"] = connection
    return cfg


def head_revision() -> str:
    head = ScriptDirectory.from_config(alembic_config()).get_current_head()
    assert head is not None
    return head


def current_revision(bind: Engine | Connection) -> str | None:
    if isinstance(bind, Engine):
        with bind.connect() as conn:
            return MigrationContext.configure(conn).get_current_revision()
    return MigrationContext.configure(bind).get_current_revision()


def is_empty(bind: Engine | Connection) -> bool:
    """No migration applied and no table but Alembic's own: nobody has used it yet."""
    if isinstance(bind, Engine):
        with bind.connect() as conn:
            return is_empty(conn)
    tables = set(inspect(bind).get_table_names())
    return current_revision(bind) is None and tables <= {"alembic_version"}


def upgrade_connection(conn: Connection, revision: str = "head") -> None:
    """Upgrade through an open connection, in its transaction (which the caller ends)."""
    if conn.dialect.name == "postgresql":
        conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": _LOCK_KEY})
    command.upgrade(alembic_config(conn), revision)


def upgrade(url: str | URL | Engine, revision: str = "head") -> None:
    """``alembic upgrade head`` for the database at ``url``, in one transaction.

    Safe to call from several processes at once: on PostgreSQL an advisory lock
    serialises them, on SQLite the write lock (``BEGIN IMMEDIATE``) does.
    """
    engine = url if isinstance(url, Engine) else make_engine(url, poolclass=NullPool)
    try:
        with reaching(engine.url), writer(engine).begin() as conn:
            upgrade_connection(conn, revision)
    finally:
        if engine is not url:
            engine.dispose()


def check_current(bind: Engine | Connection) -> None:
    """Raise :class:`NotMigratedError` unless the database is at head."""
    current, head = current_revision(bind), head_revision()
    if current == head:
        return
    if current is None:
        raise NotMigratedError(
            f"the database has tables but no fixvise migration, this fixvise needs {head}: "
            "give an empty database or one made by fixvise, or run "
            "'fixvise db upgrade --db URL' to add fixvise's tables to it"
        )
    raise NotMigratedError(
        f"the database is at migration {current}, this fixvise needs {head}: "
        "run 'fixvise db upgrade --db URL'"
    )
