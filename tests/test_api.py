"""The HTTP API on a real SQLite store: every endpoint, bad input, limits, keys, pages."""

from __future__ import annotations

import json
import math
import sys
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest_api import BLANK, READ_KEY, WRITE, WRITE_KEY, example_kit
from fastapi.testclient import TestClient

from fixvise.errors import SettingsError
from fixvise.settings import hash_key, load_settings

pytest_plugins = ["conftest_db", "conftest_api"]

MakeClient = Callable[..., TestClient]


@pytest.fixture
def client(sqlite_api_url: str, make_client: MakeClient) -> TestClient:
    return make_client(sqlite_api_url)


def kit_id(client: TestClient) -> int:
    kits = client.get("/api/kits").json()["kits"]
    return next(int(k["id"]) for k in kits if k["kit"] == example_kit().to_dict())


# ----------------------------------------------------------------- settings


def test_settings_from_env() -> None:
    env = {
        "FIXVISE_DATABASE_URL": "sqlite:///x.db",
        "FIXVISE_API_KEYS_SHA256": f"{hash_key('a')}, {hash_key('b').upper()}",
        "FIXVISE_API_OPEN_READS": "yes",
        "FIXVISE_API_MAX_BODY_BYTES": "1000",
    }
    settings = load_settings(env)
    s = settings.api
    assert settings.store.database_url == "sqlite:///x.db"
    assert s.write_key_hashes == {hash_key("a"), hash_key("b")}
    assert s.open_reads and s.max_body_bytes == 1000 and s.jobs_backend == "local"
    again = load_settings(env, database_url="sqlite:///y.db")
    assert again.store.database_url == "sqlite:///y.db"
    assert not load_settings({}).api.open_reads  # reads are closed unless a setting opens them
    for bad in (
        {"FIXVISE_API_KEYS_SHA256": "plaintext-key"},
        {"FIXVISE_API_OPEN_READS": "maybe"},
        {"FIXVISE_API_MAX_BODY_BYTES": "-3"},
        {"FIXVISE_JOBS_BACKEND": "cron"},
    ):
        with pytest.raises(SettingsError):
            load_settings(bad)


# ----------------------------------------------------------------- schema, viewer, health


def test_openapi_and_viewer(client: TestClient) -> None:
    schema = client.get("/openapi.json").json()
    paths = set(schema["paths"])
    for p in (
        "/api/parts",
        "/api/kits",
        "/api/plan/part",
        "/api/plan/family",
        "/api/plan/drop",
        "/api/jobs/{job_id}",
        "/api/parts/{name}/fixtures",
        "/api/configurations/{configuration_id}",
        "/api/families/{name}/shared",
        "/api/families/{name}/plan",
        "/api/families/{name}/unfixturable",
    ):
        assert p in paths, p
    r = client.get("/viewer")
    assert r.status_code == 200 and "text/html" in r.headers["content-type"]
    assert "/api/families" in r.text
    assert client.get("/", follow_redirects=False).status_code in (302, 307)
    assert client.get("/api/health").json() == {"status": "ok"}


# ----------------------------------------------------------------- auth


def test_writes_need_a_write_key(client: TestClient) -> None:
    part = {"name": "auth-part", "outer": [[0, 0], [10, 0], [0, 10]]}
    r = client.post("/api/parts", json=part)
    assert r.status_code == 401 and "API key" in r.json()["detail"]
    assert "Bearer" in r.headers["www-authenticate"]
    assert client.post("/api/parts", json=part, headers={"X-API-Key": "wrong"}).status_code == 403
    assert client.post("/api/parts", json=part, headers={"X-API-Key": READ_KEY}).status_code == 403
    for path in ("/api/kits", "/api/plan/part", "/api/plan/family", "/api/plan/drop"):
        assert client.post(path, json={}).status_code == 401, path
    r = client.post("/api/parts", json=part, headers={"Authorization": f"Bearer {WRITE_KEY}"})
    assert r.status_code == 201


def test_reads_closed_unless_open(sqlite_api_url: str, make_client: MakeClient) -> None:
    closed = make_client(sqlite_api_url, open_reads=False)
    assert closed.get("/api/families").status_code == 401
    assert closed.get("/api/families", headers={"X-API-Key": "nope"}).status_code == 403
    assert closed.get("/api/families", headers={"X-API-Key": READ_KEY}).status_code == 200
    assert closed.get("/api/families", headers=WRITE).status_code == 200
    # the page and the schema carry no data and stay open
    assert closed.get("/viewer").status_code == 200
    assert closed.get("/openapi.json").status_code == 200


# ----------------------------------------------------------------- submitting


def test_submit_part_and_kit(client: TestClient) -> None:
    part = {"name": "tri-api", "outer": [[0, 0], [20, 0], [0, 15], [0, 15]]}
    r = client.post("/api/parts", json=part, headers=WRITE)
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["name"] == "tri-api" and body["created"] and body["edges"] == 3
    again = client.post("/api/parts", json=part, headers=WRITE).json()
    assert again["revision_id"] == body["revision_id"] and not again["created"]
    got = client.get("/api/parts/tri-api").json()
    assert got["revision_id"] == body["revision_id"] and got["kits"] == []
    kit = {"units": "mm", "lx": 12.5, "ly": 12.5, "radii": [3]}
    k = client.post("/api/kits", json=kit, headers=WRITE)
    assert k.status_code == 201 and k.json()["created"]
    assert not client.post("/api/kits", json=kit, headers=WRITE).json()["created"]
    assert client.get(f"/api/kits/{k.json()['id']}").json()["kit"]["lx"] == 12.5


@pytest.mark.parametrize(
    ("path", "body", "reason"),
    [
        ("/api/parts", {"outer": [[0, 0], [1, 0], [0, 1]]}, "'name' must be a non-empty string"),
        ("/api/parts", {"name": "bow", "outer": [[0, 0], [2, 2], [2, 0], [0, 2]]}, "self-inter"),
        ("/api/parts", {"name": "two", "outer": [[0, 0], [1, 0]]}, "at least 3 vertices"),
        ("/api/parts", {"name": "x", "outer": [[0, 0], [1, 0], [0, 1]], "colour": 1}, "colour"),
        ("/api/parts", [1, 2, 3], "expected a JSON object"),
        ("/api/kits", {"lx": 10, "ly": 10, "radii": []}, "radii must be a non-empty list"),
        ("/api/kits", {"lx": -1, "ly": 10, "radii": [1]}, "lx must be positive"),
        ("/api/kits", {"lx": 10, "ly": 10, "radii": [1], "nx": 3}, "nx and ny"),
    ],
)
def test_bad_input_is_422_with_the_reason(
    client: TestClient, path: str, body: Any, reason: str
) -> None:
    r = client.post(path, json=body, headers=WRITE)
    assert r.status_code == 422, r.text
    assert reason in r.json()["detail"]


def test_not_json_is_422(client: TestClient) -> None:
    r = client.post(
        "/api/parts", content=b"{not json", headers={**WRITE, "content-type": "application/json"}
    )
    assert r.status_code == 422
    assert "JSON" in json.dumps(r.json()["detail"])


def test_oversized_bodies_are_413(client: TestClient) -> None:
    big = {"name": "big", "outer": [[float(k), float(k % 7)] for k in range(20_000)]}
    r = client.post("/api/parts", json=big, headers=WRITE)
    assert r.status_code == 413 and "limit" in r.json()["detail"]

    def stream() -> Any:  # no Content-Length: counted as it arrives
        for _ in range(100):
            yield b" " * 1024

    r = client.post(
        "/api/kits", content=stream(), headers={**WRITE, "content-type": "application/json"}
    )
    assert r.status_code == 413
    # even before the key is checked: the body is refused first
    assert client.post("/api/parts", json=big).status_code == 413


# ----------------------------------------------------------------- reads


def test_parts_list_and_pages(client: TestClient) -> None:
    body = client.get("/api/parts?limit=2").json()
    assert body["limit"] == 2 and len(body["parts"]) == 2 and body["total"] >= 5
    names = [p["name"] for p in client.get("/api/parts?limit=1000").json()["parts"]]
    assert names == sorted(names) and {"wedge", "lbracket", "blank", "loner"} <= set(names)
    assert client.get("/api/parts?limit=0").status_code == 422
    assert client.get("/api/parts?offset=-1").status_code == 422
    assert client.get("/api/parts/nope").status_code == 404


def test_fixtures_sorted_by_metric_and_paginated(
    client: TestClient, planned: list[tuple[Any, dict[str, Any]]]
) -> None:
    wedge = next(r for p, r in planned if p.name == "wedge")
    r = client.get("/api/parts/wedge/fixtures?limit=200")
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["counts"] == wedge["counts"]
    assert body["total"] == wedge["counts"]["fixtures"]
    values = [f["value"] for f in client_all(client, "wedge", "com")]
    ranked = [v for v in values if v is not None]
    assert ranked == sorted(ranked) and len(values) == body["total"]
    assert values[: len(ranked)] == ranked  # unranked last
    # pages are consecutive slices
    p1 = client.get("/api/parts/wedge/fixtures?limit=7").json()["fixtures"]
    p2 = client.get("/api/parts/wedge/fixtures?limit=7&offset=7").json()["fixtures"]
    allf = client.get("/api/parts/wedge/fixtures?limit=14").json()["fixtures"]
    assert [f["key"] for f in p1 + p2] == [f["key"] for f in allf]
    assert [f["position"] for f in p2] == list(range(8, 15))
    beyond = client.get("/api/parts/wedge/fixtures?offset=100000").json()
    assert beyond["fixtures"] == [] and beyond["total"] == body["total"]
    ball = [f["value"] for f in client_all(client, "wedge", "ball") if f["value"] is not None]
    assert ball == sorted(ball)
    only2 = client.get("/api/parts/wedge/fixtures?type=II&limit=200").json()
    assert only2["total"] == wedge["counts"]["type_ii"]
    for bad in ("limit=0", "limit=201", "offset=-1", "metric=speed", "type=III", "kit=999"):
        assert client.get(f"/api/parts/wedge/fixtures?{bad}").status_code in (404, 422), bad
    assert client.get("/api/parts/nope/fixtures").status_code == 404
    r = client.get("/api/parts/loner/fixtures")
    assert r.status_code == 404 and "not been planned" in r.json()["detail"]


def client_all(client: TestClient, part: str, metric: str) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    offset = 0
    while True:
        page = client.get(
            f"/api/parts/{part}/fixtures?metric={metric}&limit=200&offset={offset}"
        ).json()
        out += page["fixtures"]
        offset += 200
        if offset >= page["total"]:
            return out


def test_one_configuration_with_metrics_and_forces(client: TestClient) -> None:
    best = client.get("/api/parts/wedge/fixtures?limit=1").json()["fixtures"][0]
    cid = best["best_configuration_id"]
    c = client.get(f"/api/configurations/{cid}").json()
    assert c["id"] == cid and c["part"] == "wedge" and c["configuration"]["key"] == best["key"]
    assert c["metrics"]["com"]["value"] == pytest.approx(best["value"], rel=1e-9)
    assert c["metrics"]["ball"]["value"] == pytest.approx(best["metrics"]["ball"], rel=1e-9)
    forces = c["metrics"]["com"]["forces"]
    assert len(forces) == 4 and min(forces) >= -1e-9
    assert max(forces) == pytest.approx(c["metrics"]["com"]["value"], rel=1e-6)
    assert [p["forces"]["com"] for p in c["contacts"]] == forces
    kit = example_kit()
    for p in c["contacts"]:
        cx, cy = p["center"]
        assert math.isclose(math.dist(p["center"], p["point"]), p["radius"], rel_tol=1e-9)
        assert math.isclose(math.hypot(*p["normal"]), 1.0, rel_tol=1e-12)
        expect_x = (c["configuration"]["gap_x"] if p["jaw"] == "R" else 0.0) + p["i"] * kit.lx
        assert cx == pytest.approx(expect_x) and cy == pytest.approx(p["j"] * kit.ly)
    assert c["gap"] >= kit.sigma_min - 1e-9
    svg = client.get(c["picture"]["svg"])
    assert svg.status_code == 200 and svg.headers["content-type"].startswith("image/svg+xml")
    assert svg.text.count('class="peg ') == 4 and svg.text.count('class="force"') >= 3
    png = client.get(c["picture"]["png"] + "?metric=ball&m=1")
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert client.get(f"/api/configurations/{cid}/picture.gif").status_code == 422
    assert client.get(f"/api/configurations/{cid}/picture.svg?m=-1").status_code == 422
    assert client.get("/api/configurations/99999999").status_code == 404


def test_families_shared_plan_unfixturable(client: TestClient) -> None:
    fams = {f["name"]: f for f in client.get("/api/families").json()["families"]}
    assert set(fams) >= {"examples", "unplanned"}
    assert fams["examples"]["parts"] == sorted(["wedge", "lbracket", "plate-with-hole", "blank"])
    assert client.get("/api/families/examples").json()["kit_id"] == kit_id(client)
    shared = client.get("/api/families/examples/shared?limit=5").json()
    # "blank" has no configuration, so no fixture holds all four
    assert shared["total"] == 0 and shared["fixtures"] == []
    plan = client.get("/api/families/examples/plan").json()
    assert plan["status"].startswith("optimal") or plan["status"]
    held = {p for f in plan["fixtures"] for p in f["parts"]}
    assert held == {"wedge", "lbracket", "plate-with-hole"}
    assert [f["step"] for f in plan["fixtures"]] == list(range(1, len(plan["fixtures"]) + 1))
    for f in plan["fixtures"]:
        for name, h in f["parts"].items():
            c = client.get(f"/api/configurations/{h['configuration_id']}").json()
            assert c["part"] == name and c["configuration"]["key"] == f["key"]
            assert c["metrics"]["com"]["value"] == pytest.approx(h["metric"], rel=1e-9)
    assert plan["unfixturable"][0]["part"] == "blank"
    unf = client.get("/api/families/examples/unfixturable").json()
    assert [p["part"] for p in unf["parts"]] == ["blank"]
    assert "zero fixtures" in unf["parts"][0]["reason"]
    un = client.get("/api/families/unplanned/unfixturable?include_unplanned=true").json()
    assert un["parts"] == [
        {"part": "loner", "planned": False, "reason": "not planned with this kit yet"}
    ]
    empty = client.get("/api/families/unplanned/plan").json()
    assert empty["fixtures"] == [] and empty["unplanned"] == ["loner"]
    assert client.get("/api/families/nope/shared").status_code == 404
    assert client.get("/api/families/examples/shared?limit=9999").status_code == 422
    assert client.get("/api/families/examples/plan?metric=speed").status_code == 422


def test_family_shared_and_overlay(
    sqlite_api_url: str, make_client: MakeClient, client: TestClient
) -> None:
    # a family of the three parts that have configurations: shared fixtures exist
    r = client.post("/api/parts", json=BLANK, headers=WRITE)
    assert r.status_code == 201
    from db.store import add_family_members, create_family, open_store

    with open_store(sqlite_api_url) as store, store.unit_of_work() as s:
        fam = create_family(s, "trio", kit_id(client))
        add_family_members(s, fam, ["wedge", "lbracket", "plate-with-hole"])
    shared = client.get("/api/families/trio/shared?limit=3").json()
    assert shared["total"] > 0 and len(shared["fixtures"]) == 3
    worst = [f["worst"] for f in shared["fixtures"]]
    assert worst == sorted(worst)
    f = shared["fixtures"][0]
    assert set(f["parts"]) == {"wedge", "lbracket", "plate-with-hole"}
    assert f["worst"] == pytest.approx(max(h["metric"] for h in f["parts"].values()))
    kit = example_kit()
    for h in f["parts"].values():
        assert kit.sigma_min - 1e-9 <= h["sigma"]
    svg = client.get("/api/families/trio/picture.svg", params={"key": f["key"], "m": f["m"]})
    assert svg.status_code == 200 and svg.text.count('class="part"') == 3
    assert svg.text.count('class="legend"') == 3
    png = client.get("/api/families/trio/picture.png", params={"key": f["key"], "m": f["m"]})
    assert png.content[:4] == b"\x89PNG"
    r = client.get("/api/families/trio/picture.svg", params={"key": "L:0,0,1|R:0,0,1", "m": 0})
    assert r.status_code == 404
    assert client.get("/api/families/trio/picture.svg").status_code == 422  # key required


# ----------------------------------------------------------------- planning jobs


class FakeJobs(list[tuple[Any, ...]]):
    """The calls a stand-in submitter recorded; ``submitter`` goes to ``create_app``."""

    submitter: Any


@pytest.fixture
def fake_jobs() -> FakeJobs:
    """A stand-in for ``jobs.submit`` with the agreed names, recording its calls."""
    calls = FakeJobs()
    mod = types.SimpleNamespace()

    def submit_part(
        db_url: str,
        part: Any,
        kit: Any,
        *,
        backend: str = "local",
        family: Any = None,
        settings: Any = None,
    ) -> str:
        calls.append(("part", db_url, part.name, kit, backend))
        return f"job-{len(calls)}"

    def submit_drop(
        db_url: str, drop_dir: str, *, kit: Any = None, backend: str = "local", settings: Any = None
    ) -> str:
        calls.append(("drop", db_url, drop_dir, kit, backend))
        return f"job-{len(calls)}"

    def job_status(db_url: str, job_id: str) -> dict[str, Any]:
        if not job_id.startswith("job-"):
            raise KeyError(job_id)
        return {"status": "running", "progress": 0.5, "error": None, "report": None}

    mod.submit_part = submit_part
    mod.submit_drop = submit_drop
    mod.job_status = job_status
    calls.submitter = mod
    return calls


def test_trigger_planning_with_the_jobs_contract(
    sqlite_api_url: str,
    make_client: MakeClient,
    fake_jobs: FakeJobs,
    tmp_path: Path,
) -> None:
    (tmp_path / "drop1").mkdir()
    client = make_client(
        sqlite_api_url, submitter=fake_jobs.submitter, drop_root=tmp_path.resolve()
    )
    kit = example_kit()
    kid = kit_id(client)
    r = client.post("/api/plan/part", json={"part": "wedge", "kit": kid}, headers=WRITE)
    assert r.status_code == 202, r.text
    body = r.json()
    assert body["job_id"] == "job-1" and body["status_url"].endswith("/api/jobs/job-1")
    assert fake_jobs[0] == ("part", sqlite_api_url, "wedge", kit, "local")
    part = {"name": "new-tri", "outer": [[0, 0], [30, 0], [0, 20]]}
    r = client.post("/api/plan/part", json={"part": part, "kit": kit.to_dict()}, headers=WRITE)
    assert r.status_code == 202 and fake_jobs[-1][2] == "new-tri"
    r = client.post("/api/plan/family", json={"family": "examples"}, headers=WRITE)
    assert r.status_code == 202
    assert sorted(j["part"] for j in r.json()["jobs"]) == sorted(
        ["wedge", "lbracket", "plate-with-hole", "blank"]
    )
    r = client.post("/api/plan/drop", json={"drop_dir": "drop1"}, headers=WRITE)
    assert r.status_code == 202 and fake_jobs[-1][:3] == (
        "drop",
        sqlite_api_url,
        str(tmp_path.resolve() / "drop1"),
    )
    st = client.get("/api/jobs/job-1").json()
    assert st == {
        "job_id": "job-1",
        "status": "running",
        "progress": 0.5,
        "error": None,
        "report": None,
    }
    assert client.get("/api/jobs/unknown").status_code == 404
    # bad input: named reasons, nothing submitted
    n = len(fake_jobs)
    for path, body2, code, reason in (
        ("/api/plan/part", {"part": "nope", "kit": kid}, 404, "not in the store"),
        ("/api/plan/part", {"part": "wedge", "kit": 9999}, 404, "kit 9999"),
        ("/api/plan/part", {"part": {"name": "z", "outer": []}, "kit": kid}, 422, "vertices"),
        ("/api/plan/part", {"part": "wedge", "kit": {"lx": 1}}, 422, "ly"),
        ("/api/plan/part", {"kit": kid}, 422, "part"),
        ("/api/plan/family", {"family": "nope"}, 404, "family"),
        ("/api/plan/drop", {"drop_dir": "../.."}, 422, "outside"),
        ("/api/plan/drop", {"drop_dir": "missing"}, 422, "not a folder"),
    ):
        r = client.post(path, json=body2, headers=WRITE)
        assert r.status_code == code, (path, body2, r.text)
        assert reason in json.dumps(r.json()["detail"]), r.text
    assert len(fake_jobs) == n
    off = make_client(sqlite_api_url, submitter=fake_jobs.submitter)  # no drop root
    r = off.post("/api/plan/drop", json={"drop_dir": "drop1"}, headers=WRITE)
    assert r.status_code == 403


def test_trigger_without_jobs_is_503(
    sqlite_api_url: str, make_client: MakeClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "jobs.submit", None)  # import fails
    client = make_client(sqlite_api_url)
    r = client.post("/api/plan/part", json={"part": "wedge", "kit": 1}, headers=WRITE)
    assert r.status_code == 503
    assert client.get("/api/jobs/x").status_code == 503
