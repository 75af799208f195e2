"""Typed queries on hand-made parts with known shared keys (SQLite and PostgreSQL)."""

# ruff: noqa: E402  (conftest_db is registered for assertion rewriting before its import)
from __future__ import annotations

import pytest

pytest.register_assert_rewrite("conftest_db")

from conftest_db import K1, K2, K3, K4, K5, K6, configuration, kit, rectangle
from sqlalchemy.orm import Session

from db.ingest import ingest_chunk
from db.queries import (
    FixtureCounts,
    current_revision_id,
    fixture_counts,
    list_fixtures,
    parts_without_fixtures,
    shared_layouts,
)
from db.store import (
    add_family_members,
    create_family,
    finish_run,
    register_kit,
    register_part_revision,
    start_run,
)

pytest_plugins = ["conftest_db"]

# part -> {key: thetas}
FAMILY = {
    "A": {K1: [0.1, 1.1], K2: [0.2], K3: [0.3]},
    "B": {K1: [0.4], K2: [0.5], K4: [0.6]},
    "C": {K1: [-0.7], K4: [0.8, -2.8]},
}


def _plan(db_session: Session, name: str, poses: dict[str, list[float]], width: float) -> int:
    rev = register_part_revision(db_session, rectangle(name, w=width))
    kit_id = register_kit(db_session, kit())
    run = start_run(db_session, rev.id, kit_id)
    configs = [configuration(k, t, x=width) for k, ts in poses.items() for t in ts]
    ingest_chunk(db_session, run, configs)
    assert finish_run(db_session, run).status == "completed"
    return rev.id


@pytest.fixture
def family(db_session: Session) -> dict[str, int]:
    return {
        name: _plan(db_session, name, poses, 100.0 + 10 * k)
        for k, (name, poses) in enumerate(FAMILY.items())
    }


def test_shared_by_all(db_session: Session, family: dict[str, int]) -> None:
    kit_id = register_kit(db_session, kit())
    shared = shared_layouts(db_session, kit_id, list(family.values()))
    assert [(s.key, s.type, s.n_parts) for s in shared] == [(K1, "I", 3)]
    (k1,) = shared
    assert [p.part for p in k1.parts] == ["A", "B", "C"]
    assert [[pose.theta for pose in p.poses] for p in k1.parts] == [[0.1, 1.1], [0.4], [-0.7]]
    a_pose = k1.parts[0].poses[0]
    assert a_pose.x == 100.0 and [peg.jaw for peg in a_pose.pegs] == ["L", "L", "R", "R"]
    assert a_pose.pegs[3].radius == 0.75


def test_shared_by_at_least_two(db_session: Session, family: dict[str, int]) -> None:
    kit_id = register_kit(db_session, kit())
    shared = shared_layouts(db_session, kit_id, list(family.values()), min_parts=2)
    pairs = sorted([K2, K4])  # code-point order among equal counts
    assert [(s.key, s.n_parts) for s in shared] == [(K1, 3), (pairs[0], 2), (pairs[1], 2)]
    by_key = {s.key: s for s in shared}
    assert [p.part for p in by_key[K2].parts] == ["A", "B"]
    assert [p.part for p in by_key[K4].parts] == ["B", "C"]
    assert [len(p.poses) for p in by_key[K4].parts] == [1, 2]
    assert len(shared_layouts(db_session, kit_id, list(family.values()), min_parts=2, limit=1)) == 1
    # a subset of the parts
    ab = shared_layouts(db_session, kit_id, [family["A"], family["B"]])
    assert [s.key for s in ab] == sorted([K1, K2], key=lambda k: (k != K1, k))
    assert shared_layouts(db_session, kit_id, []) == []


def test_fixture_counts_and_pages(db_session: Session) -> None:
    keys = [K1, K2, K3, K5, K6]
    poses = {k: [0.1 * (n + 1), -0.1 * (n + 1)] for n, k in enumerate(keys)}
    rev = _plan(db_session, "P", poses, 50)
    kit_id = register_kit(db_session, kit())
    assert fixture_counts(db_session, rev, kit_id) == FixtureCounts(5, 4, 1, 10)
    seen: list[str] = []
    after = None
    pages = 0
    while True:
        page = list_fixtures(db_session, rev, kit_id, limit=2, after=after)
        pages += 1
        assert page.counts == FixtureCounts(5, 4, 1, 10)
        seen += [f.key for f in page.fixtures]
        assert all(len(f.poses) == 2 for f in page.fixtures)
        assert all(f.poses[0].theta < f.poses[1].theta for f in page.fixtures)
        if page.next_after is None:
            break
        after = page.next_after
    assert pages == 3
    assert seen == sorted(keys)  # code points, not a locale collation
    assert seen.index(K6) < seen.index(K1) < seen.index(K5)
    only_ii = list_fixtures(db_session, rev, kit_id, type_="II")
    assert [f.key for f in only_ii.fixtures] == [K3] and only_ii.next_after is None


def test_current_revision(db_session: Session) -> None:
    first = _plan(db_session, "Q", {K1: [0.1]}, 60)
    assert current_revision_id(db_session, "Q") == first
    second = register_part_revision(db_session, rectangle("Q", w=61)).id
    assert current_revision_id(db_session, "Q") == second
    assert current_revision_id(db_session, "nope") is None


def test_parts_of_a_family_without_fixtures(db_session: Session, family: dict[str, int]) -> None:
    kit_id = register_kit(db_session, kit())
    d = _plan(db_session, "D", {}, 70)  # planned, nothing found
    register_part_revision(db_session, rectangle("E", w=80))  # never planned
    fam = create_family(db_session, "brackets", kit_id)
    add_family_members(db_session, fam, ["A", "B", "D", "E"])
    add_family_members(db_session, fam, ["A"])  # already a member
    none = parts_without_fixtures(db_session, "brackets", kit_id)
    assert [(p.part, p.revision_id) for p in none] == [("D", d)]
    assert none[0].run_id is not None
    both = parts_without_fixtures(db_session, "brackets", kit_id, include_unplanned=True)
    assert [(p.part, p.run_id is None) for p in both] == [("D", False), ("E", True)]
    # D's geometry changes: its new revision is not planned yet
    register_part_revision(db_session, rectangle("D", w=71))
    assert parts_without_fixtures(db_session, "brackets", kit_id) == []
    assert parts_without_fixtures(db_session, "unknown", kit_id) == []
