"""The store read model (issue 14): the API serves stored metrics and stored family
plans, computes only what is not stored, and stores that on the way out."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from conftest_api import populate
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from db.migrate import upgrade
from db.models import FamilyPlanRow, MetricRow
from db.store import open_store

pytest_plugins = ["conftest_db", "conftest_api"]

MakeClient = Callable[..., TestClient]

READS = [
    *(f"/api/parts/{p}/fixtures?limit=200" for p in ("wedge", "lbracket", "plate-with-hole")),
    "/api/parts/wedge/fixtures?metric=ball&limit=50&offset=3",
    "/api/parts/lbracket/fixtures?type=II&limit=20",
    "/api/parts/blank/fixtures",
    *(f"/api/families/{f}/shared?limit=200" for f in ("examples", "trio")),
    *(f"/api/families/{f}/plan" for f in ("examples", "trio")),
    "/api/families/trio/plan?metric=ball",
    "/api/families/trio/shared?metric=ball&limit=5",
    "/api/families/examples/unfixturable?include_unplanned=true",
    "/api/families/unplanned/plan",
]


def _no_computing(monkeypatch: pytest.MonkeyPatch, tables: bool = False) -> None:
    """Every function that ranks configurations or plans a family raises; with
    ``tables``, intersecting the members' fixtures (for a fixture that is stored with no
    plan: one that does not hold every part) is allowed."""
    import api.app
    import db.reads
    import ranking.family.members
    import ranking.family.plan
    import ranking.metrics
    import viz.scene

    def refuse(what: str) -> Callable[..., Any]:
        def call(*_: Any, **__: Any) -> Any:
            raise AssertionError(f"{what} was called for a stored part or family")

        return call

    for mod, name in [
        (api.app, "compute_part_metrics"),
        (api.app, "part_configs"),
        (db.reads, "compute_part_metrics"),
        (ranking.metrics, "compute_metrics"),
        (ranking.family.members, "compute_metrics"),
        (viz.scene, "compute_metrics"),  # a picture's or sheet's metrics of a configuration
        (ranking.family.plan, "solve_cover"),
        *(
            []
            if tables
            else [(ranking.family.plan, "fixture_table"), (api.app, "family_from_configs")]
        ),
    ]:
        monkeypatch.setattr(mod, name, refuse(f"{mod.__name__}.{name}"))
    monkeypatch.setattr(ranking.family.Family, "plan", refuse("Family.plan"))


@pytest.fixture(params=["sqlite", "postgresql"])
def fresh_api_url(
    request: pytest.FixtureRequest, tmp_path: Path, planned: list[tuple[Any, dict[str, Any]]]
) -> Iterator[str]:
    """A populated store of its own (parts stored without metrics, families unplanned)."""
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path / 'reads.sqlite3'}"
        upgrade(url)
        populate(url, planned)
        yield url
        return
    from conftest_db import _create_pg_database, pg_url_or_skip

    url, drop = _create_pg_database(pg_url_or_skip())
    try:
        upgrade(url)
        populate(url, planned)
        yield url
    finally:
        drop()


def _counts(url: str) -> tuple[int, int]:
    with open_store(url) as store, store.session() as s:
        return (
            int(s.scalar(select(func.count()).select_from(MetricRow)) or 0),
            int(s.scalar(select(func.count()).select_from(FamilyPlanRow)) or 0),
        )


def test_one_read_gives_configurations_with_their_stored_metrics(
    fresh_api_url: str, make_client: MakeClient
) -> None:
    """db.reads has one read of stored configurations: the columnar configurations with
    row ids, and in the same query the stored values of the metrics asked for (NaN
    where none is stored); what the lean listing had (the left width) derives from it."""
    import numpy as np

    from db import reads
    from db.models import LayoutRow
    from db.queries import current_revision_id

    assert not hasattr(reads, "stored_configs")
    with open_store(fresh_api_url) as store, store.session() as s:
        rev = current_revision_id(s, "wedge")
        assert rev is not None
        (kit_id,) = reads.planned_kits(s, rev)
        before = reads.stored_configurations(s, rev, kit_id, ("com", "ball"))
        assert len(before) and np.isnan(before.metrics["com"]).all()  # none stored yet
    assert make_client(fresh_api_url).get("/api/parts/wedge/fixtures").status_code == 200
    with open_store(fresh_api_url) as store, store.session() as s:
        sc = reads.stored_configurations(s, rev, kit_id, ("com", "ball"))
        cc = sc.configs
        assert cc.ids is not None and sc.has("com") and sc.has("ball")
        assert np.array_equal(cc.ids, before.configs.ids)  # the order of a result
        cs, ids = reads.stored_contacts(s, rev, kit_id)
        computed = reads.compute_part_metrics(cs, ids)
        at = np.searchsorted(computed.ids, cc.ids)
        for m in ("com", "ball"):
            assert np.allclose(sc.metrics[m], computed.values[m][at], rtol=1e-12)
        q = select(LayoutRow.key, LayoutRow.width_left).where(LayoutRow.kit_id == kit_id)
        widths = dict(s.execute(q).tuples().all())
        assert cc.width_left().tolist() == [widths[k] for k in cc.key]


def test_stored_parts_and_families_are_served_without_computing(
    fresh_api_url: str, make_client: MakeClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first reads compute what is not stored and store it; a new server (empty
    cache) then answers the same from the store alone, every ranking and family-planning
    function raising."""
    assert _counts(fresh_api_url) == (0, 0)
    first = make_client(fresh_api_url)
    want = {}
    for path in READS:
        r = first.get(path)
        assert r.status_code == 200, (path, r.text)
        want[path] = r.json()
    shared = want["/api/families/trio/shared?limit=200"]["fixtures"]
    assert shared, "the trio shares a fixture"
    picture = f"/api/families/trio/picture.svg?key={shared[0]['key']}&m={shared[0]['m']}"
    want_svg = first.get(picture)
    assert want_svg.status_code == 200
    n_metrics, n_plans = _counts(fresh_api_url)
    assert n_metrics > 0 and n_plans == 3  # examples, trio (com) and trio (ball)

    _no_computing(monkeypatch)
    second = make_client(fresh_api_url)
    for path in READS:
        r = second.get(path)
        assert r.status_code == 200, (path, r.text)
        assert r.json() == want[path], path
    svg = second.get(picture)
    assert svg.status_code == 200 and svg.content == want_svg.content
    assert _counts(fresh_api_url) == (n_metrics, n_plans)  # nothing stored twice


def _printed(text: str) -> str:
    return re.sub(r"Printed [0-9: -]+UTC", "Printed -", text)


def test_sheets_tables_and_pictures_read_stored_metrics_and_plans(
    fresh_api_url: str, make_client: MakeClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Setup sheets, CSV tables and family pictures of stored parts and plans: once the
    metrics and plans are stored (by the first reads), a new server answers them the
    same with every ranking and planning function raising; a fixture that holds only
    some parts, and a part's sheet, need the members' fixtures intersected, and no metric
    or plan either."""
    first = make_client(fresh_api_url)
    plan = first.get("/api/families/trio/plan").json()
    fixtures = first.get("/api/parts/lbracket/fixtures?limit=200").json()["fixtures"]
    shared_keys = {
        f["key"] for f in first.get("/api/families/trio/shared?limit=200").json()["fixtures"]
    }
    one = plan["fixtures"][0]
    paths = [
        "/api/families/trio/sheet.html",
        f"/api/families/trio/sheet.html?key={one['key']}&m={one['m']}",
        "/api/families/trio/plan.csv",
        "/api/parts/lbracket/configurations.csv",
        "/api/parts/wedge/configurations.csv?metric=ball",
    ]
    want = {p: first.get(p) for p in paths}
    for p, r in want.items():
        assert r.status_code == 200, (p, r.text)
    assert "Changeover plan" in want[paths[0]].text and "F-" in want[paths[0]].text
    assert want[paths[2]].text.count("\n") == 1 + sum(len(f["parts"]) for f in plan["fixtures"])
    # a fixture of one part only (not shared, not in the plan's document)
    lone = next(f for f in fixtures if f["key"] not in shared_keys)
    lone_paths = [  # and a part's sheet: the fixtures of a family of one
        f"/api/families/trio/picture.svg?key={lone['key']}&m=0",
        f"/api/families/trio/sheet.html?key={lone['key']}&m=0",
        "/api/parts/wedge/sheet.html",
        f"/api/parts/lbracket/sheet.html?key={fixtures[3]['key']}",
    ]
    want_lone = {p: first.get(p) for p in lone_paths}
    for p, r in want_lone.items():
        assert r.status_code == 200, (p, r.text)
    counts = _counts(fresh_api_url)

    _no_computing(monkeypatch)
    second = make_client(fresh_api_url)
    for p in paths:
        r = second.get(p)
        assert r.status_code == 200, (p, r.text)
        assert _printed(r.text) == _printed(want[p].text), p
    monkeypatch.undo()
    _no_computing(monkeypatch, tables=True)
    third = make_client(fresh_api_url)
    for p in lone_paths:
        r = third.get(p)
        assert r.status_code == 200, (p, r.text)
        assert _printed(r.text) == _printed(want_lone[p].text), p
    assert _counts(fresh_api_url) == counts


def test_reads_of_a_job_planned_drop_equal_the_recomputed_answers(
    tmp_path: Path, make_client: MakeClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A drop planned by the jobs pipeline (metrics and plan stored by its steps): the
    API's stored answers equal those computed from the stored results by ranking."""
    import math

    from api import data
    from fixvise.members import family_from_results
    from jobs.demo import write_demo_drop
    from jobs.submit import submit_drop
    from ranking.ids import fixture_id
    from ranking.metrics import rank_result

    url = f"sqlite:///{tmp_path / 'drop.sqlite3'}"
    upgrade(url)
    submit_drop(url, write_demo_drop(tmp_path / "demo"), wait=True, workers=1)
    with open_store(url) as store, store.session() as s:
        fr = data.family_results(s, "DEMO")
        results = {n: data.stored_result(s, rev, fr.kit_id) for n, rev, _ in fr.planned}
    assert len(results) >= 3

    monkeypatch.setattr("ranking.family.Family.plan", None)  # nothing plans: all stored
    client = make_client(url)
    for name, result in results.items():
        ranked = rank_result(result, metrics=("com", "ball"))
        want: dict[str, dict[str, Any]] = {}
        for cfg in ranked["configurations"]:
            f = want.setdefault(
                cfg["key"],
                {
                    "key": cfg["key"],
                    "fixture_id": fixture_id(ranked["kit"], cfg["key"]),
                    "rank": cfg["rank"],
                    "com": cfg["metrics"]["com"].get("value"),
                    "ids": [],
                },
            )
            f["ids"].append(cfg["id"])
        got = client.get(f"/api/parts/{name}/fixtures?limit=200").json()
        assert got["total"] == len(want) and got["counts"] == result["counts"]
        for g, w in zip(got["fixtures"], list(want.values())[:200], strict=True):
            assert (g["key"], g["fixture_id"], g["rank"]) == (w["key"], w["fixture_id"], w["rank"])
            assert sorted(g["configuration_ids"]) == sorted(w["ids"])
            assert math.isclose(g["value"], w["com"], rel_tol=1e-9, abs_tol=1e-12)

    # the family plan stored by the job equals the one ranking computes from the results
    from ranking.family import Family

    monkeypatch.undo()
    doc = family_from_results(list(results.values()), "com", kit=fr.kit).document(20.0)
    monkeypatch.setattr(Family, "plan", None)
    plan = client.get("/api/families/DEMO/plan").json()
    shared = client.get("/api/families/DEMO/shared?limit=200").json()
    assert [f["key"] for f in shared["fixtures"]] == [f["key"] for f in doc["shared"]]
    assert shared["fixtures"][0]["parts"].keys() == doc["shared"][0]["parts"].keys()
    assert [(f["key"], f["m"]) for f in plan["fixtures"]] == [
        (f["key"], f["m"]) for f in doc["plan"]["fixtures"]
    ]
    for f, g in zip(plan["fixtures"], doc["plan"]["fixtures"], strict=True):
        for part, held in f["parts"].items():
            assert held["configuration_id"] == g["parts"][part]["configuration_id"]
    assert (plan["status"], plan["peg_moves"]) == (doc["plan"]["status"], doc["plan"]["peg_moves"])


def test_the_cli_family_of_a_job_planned_drop_uses_the_stored_metrics(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``fixvise family --db``: members ranked by a job are not ranked again, and the
    family equals the one from the recomputed results."""
    import numpy as np

    import ranking.family.members
    from fixvise.commands.family_cmd import family_of_store
    from fixvise.members import family_from_results
    from jobs.demo import write_demo_drop
    from jobs.submit import submit_drop

    url = f"sqlite:///{tmp_path / 'cli.sqlite3'}"
    upgrade(url)
    submit_drop(url, write_demo_drop(tmp_path / "demo"), wait=True, workers=1)
    real = ranking.family.members.compute_metrics

    def refuse(*_: Any, **__: Any) -> Any:
        raise AssertionError("a stored metric was computed again")

    monkeypatch.setattr(ranking.family.members, "compute_metrics", refuse)
    with open_store(url) as store:
        fast, _ = family_of_store(store, "DEMO", metric="ball")  # F_ball is stored too
    monkeypatch.setattr(ranking.family.members, "compute_metrics", real)
    slow = family_from_results(list(fast.results), "ball", kit=fast.family.kit)
    assert [pc.name for pc in fast.family.parts] == [pc.name for pc in slow.parts]
    for a, b in zip(fast.family.parts, slow.parts, strict=True):
        assert a.key == b.key
        np.testing.assert_allclose(a.metric, b.metric, rtol=1e-9)
    assert [(f.key, f.m) for f in fast.shared()] == [(f.key, f.m) for f in slow.shared()]


def test_cli_sheet_and_rank_of_a_job_planned_drop_read_what_is_stored(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``fixvise sheet plan --db --family`` prints the stored plan, and ``fixvise rank
    --db`` the stored metrics, with every ranking and planning function raising; the
    ranked result equals the one computed from the stored result."""
    import json

    from fixvise.cli import main
    from jobs.demo import write_demo_drop
    from jobs.submit import submit_drop
    from ranking.metrics import rank_result

    url = f"sqlite:///{tmp_path / 'cli.sqlite3'}"
    upgrade(url)
    submit_drop(url, write_demo_drop(tmp_path / "demo"), wait=True, workers=1)
    with open_store(url) as store, store.session() as s:
        from db.queries import current_revision_id
        from db.reads import stored_result

        rev = current_revision_id(s, "DEMO-120")
        assert rev is not None
        want = rank_result(stored_result(s, rev, 1).to_spec(), metrics=("ball", "com"))
    capsys.readouterr()
    _no_computing(monkeypatch)
    out = tmp_path / "plan.html"
    argv = ["sheet", "plan", "--db", url, "--family", "DEMO", "--out", str(out)]
    assert main(argv) == 0
    assert "the stored plan" in capsys.readouterr().err
    html = out.read_text()
    assert "Changeover plan" in html and "Order of fixtures and peg moves" in html
    assert "DEMO-120" in html and "<svg" in html
    ranked = tmp_path / "ranked.json"
    argv = ["rank", "--db", url, "--part", "DEMO-120", "--metric", "ball", "--metric", "com"]
    assert main([*argv, "--out", str(ranked)]) == 0
    got = json.loads(ranked.read_text())
    assert [c["key"] for c in got["configurations"]] == [c["key"] for c in want["configurations"]]
    assert [c["rank"] for c in got["configurations"]] == [c["rank"] for c in want["configurations"]]
    for g, w in zip(got["configurations"], want["configurations"], strict=True):
        for m in ("ball", "com"):
            assert g["metrics"][m]["value"] == pytest.approx(w["metrics"][m]["value"], rel=1e-9)
            assert g["metrics"][m]["forces"] == pytest.approx(w["metrics"][m]["forces"], abs=1e-9)
            for k in ("force", "torque"):
                assert g["metrics"][m]["wrench"][k] == pytest.approx(
                    w["metrics"][m]["wrench"][k], abs=1e-9
                )


def test_configurations_with_metrics_reads_each_part_once(sqlite_api_url: str) -> None:
    """A sheet's stored configurations: as many queries for 30 configurations of two
    parts as for 2 (one read per revision and kit, not per configuration), and each the
    same as its own stored_configuration read."""
    import numpy as np
    from sqlalchemy import event

    from db import reads
    from db.models import ConfigurationRow

    with open_store(sqlite_api_url) as store:
        queries: list[str] = []
        event.listen(store.engine, "before_cursor_execute", lambda *a: queries.append(a[2]))
        with store.session() as s:
            c = ConfigurationRow
            by_rev: dict[int, list[int]] = {}
            for cid, rev in s.execute(select(c.id, c.part_revision_id).order_by(c.id)):
                by_rev.setdefault(int(rev), []).append(int(cid))
            a, b = list(by_rev.values())[:2]
            few, many = [a[0], b[0]], [*a[1:16][::-1], *b[:15], a[0]]
            counts = []
            for ids in (few, many):
                queries.clear()
                got = reads.configurations_with_metrics(s, ids)
                counts.append(len(queries))
                assert list(got) == list(dict.fromkeys(ids))
            assert counts[0] == counts[1]
            for cid, sc in got.items():
                one = reads.stored_configuration(s, cid)
                assert (sc.id, sc.revision_id, sc.kit_id) == (one.id, one.revision_id, one.kit_id)
                assert sc.result == one.result and sc.part.name == one.part.name
                assert np.array_equal(sc.configs.ids, one.configs.ids)
