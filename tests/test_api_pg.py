"""The read endpoints on the real PostgreSQL: the same answers as on SQLite."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from fastapi.testclient import TestClient

pytest_plugins = ["conftest_db", "conftest_api"]

pytestmark = pytest.mark.integration

MakeClient = Callable[..., TestClient]


def _strip_ids(x: object) -> object:
    if isinstance(x, dict):
        return {
            k: _strip_ids(v)
            for k, v in x.items()
            if k not in ("configuration_id", "best_configuration_id", "configuration_ids", "id")
            and not k.endswith("revision_id")
            and k != "kit_id"
        }
    if isinstance(x, list):
        return [_strip_ids(v) for v in x]
    return x


def test_reads_on_postgresql_match_sqlite(
    pg_api_url: str, sqlite_api_url: str, make_client: MakeClient
) -> None:
    pg, lite = make_client(pg_api_url), make_client(sqlite_api_url)
    for path in (
        "/api/health",
        "/api/families",
        "/api/parts/wedge/fixtures?limit=25",
        "/api/parts/lbracket/fixtures?metric=ball&limit=10&offset=5",
        "/api/parts/plate-with-hole/fixtures?type=I&limit=50",
        "/api/families/trio/shared?limit=5",
        "/api/families/trio/plan",
        "/api/families/examples/plan",
        "/api/families/examples/unfixturable",
        "/api/families/unplanned/unfixturable?include_unplanned=true",
    ):
        a, b = pg.get(path), lite.get(path)
        assert a.status_code == b.status_code == 200, (path, a.text)
        assert _strip_ids(a.json()) == _strip_ids(b.json()), path
    best = pg.get("/api/parts/wedge/fixtures?limit=1").json()["fixtures"][0]
    c = pg.get(f"/api/configurations/{best['best_configuration_id']}").json()
    assert c["metrics"]["com"]["value"] == pytest.approx(best["value"], rel=1e-12)
    pic = pg.get(c["picture"]["svg"])
    assert pic.status_code == 200 and "<svg" in pic.text
    f = pg.get("/api/families/trio/shared?limit=1").json()["fixtures"][0]
    pic = pg.get("/api/families/trio/picture.png", params={"key": f["key"], "m": f["m"]})
    assert pic.content[:4] == b"\x89PNG"
    assert pg.get("/api/parts/wedge/fixtures?limit=0").status_code == 422
    assert pg.get("/api/configurations/0").status_code == 404
