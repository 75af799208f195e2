"""Migrations: they create exactly the models' schema, run from code, and go both ways."""

# ruff: noqa: E402  (conftest_db is registered for assertion rewriting before its import)
from __future__ import annotations

from pathlib import Path

import pytest

pytest.register_assert_rewrite("conftest_db")

from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect
from sqlalchemy.pool import NullPool

from db import migrate
from db.engine import make_engine
from db.models import Base

pytest_plugins = ["conftest_db"]


def test_models_and_migrations_do_not_drift(fresh_url: str) -> None:
    engine = make_engine(fresh_url, poolclass=NullPool)
    try:
        with engine.connect() as conn:
            ctx = MigrationContext.configure(
                conn, opts={"compare_type": True, "compare_server_default": True}
            )
            diff = compare_metadata(ctx, Base.metadata)
        assert diff == [], f"models and migrations differ: {diff}"
        assert migrate.current_revision(engine) == migrate.head_revision()
        migrate.check_current(engine)
    finally:
        engine.dispose()


def _check_constraints(url: str) -> dict[tuple[str, str | None], str]:
    """(table, name) -> the database's text of each check constraint of the models'
    tables, as the database reports it (each dialect normalises it its own way)."""
    engine = make_engine(url, poolclass=NullPool)
    try:
        insp = inspect(engine)
        return {
            (table, ck["name"]): ck["sqltext"]
            for table in Base.metadata.tables
            for ck in insp.get_check_constraints(table)
        }
    finally:
        engine.dispose()


def test_check_constraints_do_not_drift(
    fresh_url: str, request: pytest.FixtureRequest, tmp_path: Path
) -> None:
    """Alembic's autogenerate does not compare check constraints, so a constraint text
    that changes in the models (a fixture type added to enumerator/fixture_types.py
    changes layouts.type's) without a migration passes the test above. Here the
    migrated database's constraints must equal those of one made from the models
    (``create_all`` on an empty database of the same dialect)."""
    if fresh_url.startswith("sqlite"):
        empty = f"sqlite:///{tmp_path / 'models.sqlite3'}"
    else:
        empty = request.getfixturevalue("empty_pg_url")
    engine = make_engine(empty, poolclass=NullPool)
    try:
        Base.metadata.create_all(engine)
    finally:
        engine.dispose()
    want = _check_constraints(empty)
    assert ("layouts", "ck_layouts_type") in want  # the test sees the constraints
    assert _check_constraints(fresh_url) == want, "check constraints differ; add a migration"


def test_upgrade_is_idempotent_and_reversible(fresh_url: str) -> None:
    migrate.upgrade(fresh_url)  # already at head: nothing to do
    engine = make_engine(fresh_url, poolclass=NullPool)
    try:
        with engine.begin() as conn:
            command.downgrade(migrate.alembic_config(conn), "base")
        assert set(inspect(engine).get_table_names()) <= {"alembic_version"}
        with pytest.raises(migrate.NotMigratedError, match="fixvise db upgrade"):
            migrate.check_current(engine)
        migrate.upgrade(engine)
        expected = set(Base.metadata.tables)
        assert expected <= set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


def test_migrations_ship_in_the_package() -> None:
    """pyproject's package-data for db covers migrations/*.py and migrations/versions/*.py."""
    root = Path(migrate.MIGRATIONS)
    assert (root / "env.py").is_file()
    versions = sorted(p.name for p in (root / "versions").glob("*.py"))
    assert versions and all(p.parent in (root, root / "versions") for p in root.rglob("*.py"))
    assert migrate.head_revision() in {
        p.name.split("_", 1)[0] for p in (root / "versions").glob("*.py")
    }
