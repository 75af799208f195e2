"""Fixtures for the HTTP API's tests (``pytest_plugins = ["conftest_db", "conftest_api"]``).

- ``planned``: enumeration results (fast enumerator) of three example parts and a part
  with no accessible edge (zero fixtures) with ``examples/kits/metric-10.json``; once per
  session.
- ``populate(url)``: stores them, with the family ``examples`` (all four parts, the kit)
  and the family ``unplanned`` (one part never planned).
- ``sqlite_api_url`` / ``pg_api_url`` (module scope): a populated store each.
- ``make_client(url, submitter=None, **settings)``: a TestClient (lifespan run) on
  ``create_app`` (``submitter`` stands in for ``jobs.submit``).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from api.app import create_app
from db.migrate import upgrade
from db.store import add_family_members, create_family, open_store, register_kit, store_result
from enumerator.model import Kit, Part, parse_kit, parse_part
from enumerator.plan import enumerate_part
from fixvise.settings import Settings, hash_key
from formats.spec8 import build_result

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
WRITE_KEY = "write-key-for-tests"
READ_KEY = "read-key-for-tests"
PARTS = ("wedge", "lbracket", "plate-with-hole")
BLANK = {"name": "blank", "outer": [[0, 0], [30, 0], [30, 20], [0, 20]], "accessible": []}
LONER = {"name": "loner", "outer": [[0, 0], [40, 0], [40, 25], [0, 25]]}


def example_kit() -> Kit:
    return parse_kit(json.loads((EXAMPLES / "kits" / "metric-10.json").read_text()))


def example_part(name: str) -> Part:
    return parse_part(json.loads((EXAMPLES / "parts" / f"{name}.json").read_text()))


@pytest.fixture(scope="session")
def planned() -> list[tuple[Part, dict[str, Any]]]:
    kit = example_kit()
    parts = [example_part(n) for n in PARTS] + [parse_part(BLANK)]
    return [(p, build_result(p, kit, enumerate_part(p, kit, "fast"))) for p in parts]


def populate(url: str, planned: list[tuple[Part, dict[str, Any]]]) -> None:
    kit = example_kit()
    with open_store(url) as store:
        for part, result in planned:
            store_result(store, part, kit, result)
        with store.unit_of_work() as s:
            kit_id = register_kit(s, kit)
            from db.store import register_part_revision

            register_part_revision(s, parse_part(LONER))
            fam = create_family(s, "examples", kit_id)
            add_family_members(s, fam, [p.name for p, _ in planned])
            trio = create_family(s, "trio", kit_id)
            add_family_members(s, trio, list(PARTS))
            lone = create_family(s, "unplanned", kit_id)
            add_family_members(s, lone, ["loner"])


@pytest.fixture(scope="module")
def sqlite_api_url(
    tmp_path_factory: pytest.TempPathFactory, planned: list[tuple[Part, dict[str, Any]]]
) -> str:
    url = f"sqlite:///{tmp_path_factory.mktemp('api') / 'api.sqlite3'}"
    upgrade(url)
    populate(url, planned)
    return url


@pytest.fixture(scope="module")
def pg_api_url(planned: list[tuple[Part, dict[str, Any]]]) -> Iterator[str]:
    from conftest_db import _create_pg_database, pg_url_or_skip

    url, drop = _create_pg_database(pg_url_or_skip())
    try:
        upgrade(url)
        populate(url, planned)
        yield url
    finally:
        drop()


def settings_for(url: str, **overrides: Any) -> Settings:
    base: dict[str, Any] = {
        "database_url": url,
        "write_key_hashes": frozenset({hash_key(WRITE_KEY)}),
        "read_key_hashes": frozenset({hash_key(READ_KEY)}),
        "open_reads": True,
        "max_body_bytes": 64 * 1024,
        "max_upload_bytes": 256 * 1024,
    }
    base.update(overrides)
    return Settings().with_(**base)


@pytest.fixture
def make_client() -> Iterator[Callable[..., TestClient]]:
    clients: list[TestClient] = []

    def make(url: str, submitter: Any = None, **overrides: Any) -> TestClient:
        c = TestClient(create_app(settings_for(url, **overrides), submitter=submitter))
        c.__enter__()
        clients.append(c)
        return c

    yield make
    for c in clients:
        c.__exit__(None, None, None)


WRITE = {"X-API-Key": WRITE_KEY}
