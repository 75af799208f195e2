"""Fixtures for the store's tests (``pytest_plugins = ["conftest_db"]`` in test modules).

- ``sqlite_engine`` / ``pg_engine`` (session scope): a migrated database each; SQLite
  is a temporary file, PostgreSQL the real server (``FIXVISE_TEST_PG_URL``, default
  ``postgresql+psycopg://postgres@127.0.0.1:5432/test``, user ``root`` tried too; each
  pytest-xdist worker gets a database of its own there).
- ``db_engine``: both of them, by parameter. ``db_session``: a session on it inside a
  connection-level transaction that is rolled back after the test (the session's own
  commits become savepoints), so unit tests leave nothing behind.
- ``fresh_url``: a database of the test's own (PostgreSQL: ``CREATE DATABASE
  fixvise_test_<random>``, dropped afterwards), migrated, for tests that commit or
  use several processes.

PostgreSQL unreachable: with ``CI=true`` the tests that need it fail; otherwise they
are skipped with a loud reason.
"""

from __future__ import annotations

import os
import secrets
import warnings
from collections.abc import Iterator
from typing import Any

import pytest
from sqlalchemy import Engine, create_engine, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session
from sqlalchemy.pool import NullPool

from db.engine import make_engine, writer
from db.migrate import upgrade
from enumerator.model import Kit, Part, parse_kit, parse_part

PG_ENV = "FIXVISE_TEST_PG_URL"
PG_CANDIDATES = (
    "postgresql+psycopg://postgres@127.0.0.1:5432/test",
    "postgresql+psycopg://root@127.0.0.1:5432/test",
)

_pg_probe: dict[str, str | None] = {}


def _probe_pg() -> tuple[str | None, str]:
    """The first PostgreSQL URL that accepts a connection, and why none did."""
    candidates = [os.environ[PG_ENV]] if os.environ.get(PG_ENV) else list(PG_CANDIDATES)
    errors = []
    for url in candidates:
        eng = create_engine(url, poolclass=NullPool, connect_args={"connect_timeout": 3})
        try:
            with eng.connect() as c:
                c.execute(text("SELECT 1"))
            return url, ""
        except Exception as exc:
            errors.append(f"{url}: {type(exc).__name__}: {str(exc).splitlines()[0]}")
        finally:
            eng.dispose()
    return None, "; ".join(errors)


def pg_url_or_skip() -> str:
    if "url" not in _pg_probe:
        _pg_probe["url"], _pg_probe["why"] = _probe_pg()
    url = _pg_probe["url"]
    if url is not None:
        return url
    reason = f"PostgreSQL is unreachable ({_pg_probe['why']})"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true and {reason}", pytrace=False)
    msg = f"!!! SKIPPING POSTGRESQL STORE TESTS: {reason} !!!"
    warnings.warn(msg, stacklevel=2)
    pytest.skip(msg)


BACKENDS = ["sqlite", "postgresql"]


@pytest.fixture(scope="session")
def pg_base_url() -> str:
    return pg_url_or_skip()


@pytest.fixture(scope="session")
def pg_engine(pg_base_url: str) -> Iterator[Engine]:
    """The base database, migrated; under pytest-xdist a database of each worker's own
    (two sessions migrating one database, and writing into it, would meet)."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        url, drop = _create_pg_database(pg_base_url)
    else:
        url, drop = pg_base_url, lambda: None
    try:
        upgrade(url)
        engine = make_engine(url)
        yield engine
        engine.dispose()
    finally:
        drop()


@pytest.fixture(scope="session")
def sqlite_engine(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Engine]:
    url = f"sqlite:///{tmp_path_factory.mktemp('store') / 'unit.sqlite3'}"
    upgrade(url)
    engine = make_engine(url)
    yield engine
    engine.dispose()


@pytest.fixture(params=BACKENDS)
def db_engine(request: pytest.FixtureRequest) -> Engine:
    name = {"sqlite": "sqlite_engine", "postgresql": "pg_engine"}[request.param]
    return request.getfixturevalue(name)  # type: ignore[no-any-return]


@pytest.fixture
def db_session(db_engine: Engine) -> Iterator[Session]:
    """A session inside a transaction that is rolled back after the test."""
    conn = writer(db_engine).connect()
    trans = conn.begin()
    s = Session(bind=conn, join_transaction_mode="create_savepoint")
    try:
        yield s
    finally:
        s.close()
        trans.rollback()
        conn.close()


def _create_pg_database(base_url: str) -> tuple[str, Any]:
    admin = create_engine(make_url(base_url), isolation_level="AUTOCOMMIT", poolclass=NullPool)
    name = f"fixvise_test_{secrets.token_hex(6)}"
    with admin.connect() as c:
        c.execute(text(f'CREATE DATABASE "{name}"'))
    url = make_url(base_url).set(database=name).render_as_string(hide_password=False)

    def drop() -> None:
        with admin.connect() as c:
            c.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()

    return url, drop


@pytest.fixture
def fresh_pg_url(pg_base_url: str) -> Iterator[str]:
    """A migrated PostgreSQL database of the test's own, dropped afterwards."""
    url, drop = _create_pg_database(pg_base_url)
    try:
        upgrade(url)
        yield url
    finally:
        drop()


@pytest.fixture
def fresh_sqlite_url(tmp_path: Any) -> str:
    url = f"sqlite:///{tmp_path / 'fresh.sqlite3'}"
    upgrade(url)
    return url


@pytest.fixture(params=BACKENDS)
def fresh_url(request: pytest.FixtureRequest) -> str:
    name = {"sqlite": "fresh_sqlite_url", "postgresql": "fresh_pg_url"}[request.param]
    return request.getfixturevalue(name)  # type: ignore[no-any-return]


@pytest.fixture
def empty_pg_url(pg_base_url: str) -> Iterator[str]:
    """A PostgreSQL database of the test's own without migrations."""
    url, drop = _create_pg_database(pg_base_url)
    try:
        yield url
    finally:
        drop()


# ----------------------------------------------------------------- hand-made data

KIT_DICT = {"units": "mm", "lx": 25.0, "ly": 25.0, "radii": [1.0, 0.75]}

# Keys by hand (SPEC 3 form), with the types they encode.
K1 = "L:0,0,1000000;0,1,1000000|R:0,0,1000000;1,1,750000"  # Type I
K2 = "L:0,0,750000;2,1,1000000|R:0,1,1000000;0,2,1000000"  # Type I
K3 = "L:0,0,1000000;1,0,1000000;1,2,750000|R:0,1,1000000"  # Type II
K4 = "L:0,0,1000000;0,3,1000000|R:0,0,750000;0,3,750000"  # Type I
# K6 < K1 < K5 by code points; a collation that ignores punctuation puts K5 first.
K5 = "L:0,0,1000000;0,10,1000000|R:0,0,1000000;0,1,1000000"
K6 = "L:0,0,1000000;0,1,1000000|R:0,0,1000000;0,1,1000000"


def kit() -> Kit:
    return parse_kit(KIT_DICT)


def rectangle(name: str, w: float = 100.0, h: float = 50.0) -> Part:
    return parse_part({"name": name, "outer": [[0, 0], [w, 0], [w, h], [0, h]]})


def pegs_of(key: str, edges: tuple[int, int, int, int] = (0, 1, 2, 3)) -> list[dict[str, Any]]:
    left, right = key[2:].split("|R:")
    out = []
    for jaw, s in (("L", left), ("R", right)):
        for t in s.split(";"):
            i, j, r = (int(v) for v in t.split(","))
            out.append({"jaw": jaw, "i": i, "j": j, "radius": r / 1e6, "edge": 0})
    for p, e in zip(out, edges, strict=True):
        p["edge"] = e
    return out


def configuration(
    key: str, theta: float, x: float = 10.0, y: float = 20.0, gap_x: float = 75.0, **extra: Any
) -> dict[str, Any]:
    typ = "I" if key.split("|")[0].count(";") == 1 else "II"
    c: dict[str, Any] = {
        "key": key,
        "type": typ,
        "theta": theta,
        "x": x,
        "y": y,
        "gap_x": gap_x,
        "pegs": pegs_of(key),
    }
    c.update(extra)
    return c


def result_of(part: Part, k: Kit, configurations: list[dict[str, Any]]) -> dict[str, Any]:
    """A SPEC-8 result dict around hand-made configurations (sorted, counts filled)."""
    from enumerator.result import counts
    from formats.spec8 import from_spec, result_header

    configs = sorted(configurations, key=lambda c: (c["key"], c["theta"]))
    return {
        **result_header(part, k),
        "counts": counts(from_spec(configs)),
        "configurations": configs,
    }


def hand_result(part: Part) -> dict[str, Any]:
    """Five configurations on three layouts, with and without u/lambda."""
    return result_of(
        part,
        kit(),
        [
            configuration(
                K1, 0.25, 12.5, 30.0, 80.0, u=[0.2, 0.4, 0.6, 0.8], **{"lambda": [1, 2, 3, 4.5]}
            ),
            configuration(K1, -2.5, 14.0, 31.5, 81.0, u=[0.1, 0.3, 0.5, 0.7]),
            configuration(K2, 1.0, -3.0, 4.0, 60.0, **{"lambda": [0.5, 0.25, 0.125, 2.0]}),
            configuration(K3, 3.141592653589793, 5.0, 6.0, 90.0),
            configuration(K3, -1.5707963267948966, 7.0, 8.0, 91.0),
        ],
    )
