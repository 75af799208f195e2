"""Shared fixtures and changeover plans (SPEC 6) on hand-made result dictionaries."""

from __future__ import annotations

import itertools
import math
import random
from typing import Any

import numpy as np
import pandas as pd
import pytest

from enumerator.layout import format_key, parse_key, peg_move_count
from fixvise.errors import InputError
from fixvise.members import family_from_results
from ranking.family import greedy_cover, order_by_moves, solve_cover
from ranking.family.cover import _bottleneck

R = 2_500_000  # radius 2.5 in key units
# wL = wR = 1: the V7 gap equals gap_x
K1 = f"L:0,0,{R};0,1,{R}|R:0,0,{R};0,1,{R}"
# wL = 2 (left pegs at i = 0 and 1): gap = gap_x - lx
K2 = f"L:0,0,{R};1,1,{R}|R:0,0,{R};0,2,{R}"
# Type II, three left
K3 = f"L:0,0,{R};0,1,{R};1,2,{R}|R:0,0,{R}"

KIT: dict[str, Any] = {"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5]}


def pegs_of(key: str) -> list[dict[str, Any]]:
    layout = parse_key(key)
    return [
        {"jaw": p.jaw, "i": p.i, "j": p.j, "radius": p.radius, "edge": 0}
        for p in layout.left + layout.right
    ]


def cfg(key: str, gap_x: float, metric: float | None, theta: float = 0.1) -> dict[str, Any]:
    entry = {"value": metric} if metric is not None else {"unranked": "degenerate"}
    return {
        "key": key,
        "type": "II" if len(parse_key(key).left) == 3 else "I",
        "theta": theta,
        "x": 1.0,
        "y": 2.0,
        "gap_x": gap_x,
        "pegs": pegs_of(key),
        "metrics": {"com": entry, "ball": entry},
    }


def result(name: str, configs: list[dict[str, Any]], kit: dict[str, Any] = KIT) -> dict[str, Any]:
    return {
        "part": name,
        "units": "mm",
        "geometry": {"name": name, "outer": [[0, 0], [20, 0], [20, 20], [0, 20]]},
        "kit": kit,
        "counts": {"configurations": len(configs)},
        "configurations": configs,
    }


# --------------------------------------------------------------------------- ordering


def _brute_order(keys: list[str]) -> int:
    return min(
        sum(peg_move_count(keys[a], keys[b]) for a, b in itertools.pairwise(p))
        for p in itertools.permutations(range(len(keys)))
    )


def _random_key(rng: random.Random) -> str:
    holes = rng.sample([(i, j) for i in range(3) for j in range(3)], 4)
    n_left = rng.choice([2, 3])
    left, right = holes[:n_left], holes[n_left:]
    j0 = min(j for _, j in holes)
    al, ar = min(i for i, _ in left), min(i for i, _ in right)
    return format_key(
        [(i - al, j - j0, R) for i, j in left], [(i - ar, j - j0, R) for i, j in right]
    )


def test_order_by_moves_exact_and_heuristic() -> None:
    a = f"L:0,0,{R};0,1,{R}|R:0,0,{R};0,1,{R}"
    b = f"L:0,0,{R};0,1,{R}|R:0,0,{R};0,2,{R}"
    c = f"L:0,0,{R};0,1,{R}|R:0,2,{R};0,3,{R}"
    # a-b and b-c differ by 2, a-c by 4: given a, c, b the best path runs through b
    o = order_by_moves([a, c, b])
    assert o.exact and o.moves == 4
    assert o.order in ((0, 2, 1), (1, 2, 0))
    rng = random.Random(7)
    for _ in range(5):
        keys = [_random_key(rng) for _ in range(6)]
        best = _brute_order(keys)
        assert order_by_moves(keys).moves == best
        assert order_by_moves(keys, brute_limit=0).moves == best  # the Held-Karp DP
        heur = order_by_moves(keys, brute_limit=0, exact_limit=0)
        assert not heur.exact and heur.moves >= best
        assert sorted(heur.order) == list(range(6))


def test_order_prefers_small_placement_changes_on_ties() -> None:
    o = order_by_moves([K1, K1, K1], shifts=[0, 5, 1])
    assert o.moves == 0
    assert o.order in ((0, 2, 1), (1, 2, 0))


# --------------------------------------------------------------------------- placements


def test_two_parts_share_a_known_layout() -> None:
    a = result("a", [cfg(K1, 25.0, 1.3), cfg(K1, 27.0, 1.2, theta=0.4), cfg(K2, 40.0, 1.0)])
    b = result("b", [cfg(K1, 21.0, 1.5), cfg(K3, 30.0, 1.1)])
    fam = family_from_results([a, b])
    shared = fam.shared()
    assert [(f.key, f.m, f.m_max) for f in shared] == [(K1, 0, 1)]
    f = shared[0]
    assert f.worst == 1.5
    ha, hb = f.held("a"), f.held("b")
    assert ha is not None and hb is not None
    assert (ha.config, ha.theta, ha.sigma, ha.metric) == (1, 0.4, 27.0, 1.2)  # best of two
    assert (hb.sigma, hb.metric) == (21.0, 1.5)
    doc = fam.to_json()
    assert set(doc) == {"shared", "plan"}
    assert doc["shared"][0] == {
        "key": K1,
        "m": 0,
        "worst": 1.5,
        "parts": {
            "a": {"theta": 0.4, "x": 1.0, "y": 2.0, "gap_x": 27.0, "sigma": 27.0, "metric": 1.2},
            "b": {"theta": 0.1, "x": 1.0, "y": 2.0, "gap_x": 21.0, "sigma": 21.0, "metric": 1.5},
        },
    }
    plan = doc["plan"]
    assert set(plan) == {"fixtures", "moves", "unfixturable"}
    assert [(x["key"], x["m"], sorted(x["parts"])) for x in plan["fixtures"]] == [
        (K1, 0, ["a", "b"])
    ]
    assert plan["unfixturable"] == []
    assert plan["moves"][0]["from"] is None and plan["moves"][0]["pegs_moved"] == 4
    # the V7 gap, not gap_x, sets sigma: K2 has wL = 2
    k2 = [x for x in fam.fixtures if x.key == K2]
    assert [(x.m, x.m_max) for x in k2] == [(0, 2)]
    assert k2[0].parts[0].sigma == 30.0


def test_family_that_needs_two_fixtures() -> None:
    a = result("a", [cfg(K1, 25.0, 1.0)])
    b = result("b", [cfg(K2, 40.0, 2.0)])
    c = result("c", [cfg(K1, 25.0, 3.0), cfg(K2, 40.0, 1.5)])
    fam = family_from_results([a, b, c])
    assert fam.shared() == []
    plan = fam.plan()
    assert plan.cover.optimal and plan.cover.quality_optimal
    assert sorted(f.key for f in plan.fixtures) == sorted([K1, K2])
    by_part = {p: plan.fixtures[k].key for p, k in plan.assignment.items()}
    assert by_part == {"a": K1, "b": K2, "c": K2}  # c runs where it is best (1.5 < 3.0)
    assert plan.worst() == 2.0
    assert plan.order.moves == 4 and plan.moves[1].count == 4
    doc = plan.to_dict()
    second = doc["moves"][1]
    assert second["from"]["key"] == doc["fixtures"][0]["key"]
    assert len(second["remove"]) == len(second["insert"]) == 2
    frame = fam.plan_frame()
    assert isinstance(frame, pd.DataFrame)
    assert sorted(frame["part"]) == ["a", "b", "c"]
    assert set(frame.groupby("step")["key"].first()) == {K1, K2}


def test_ties_on_count_are_broken_by_the_worst_part() -> None:
    # both {K1} and {K3} hold a and b alone; K3 is better for both
    a = result("a", [cfg(K1, 25.0, 2.0), cfg(K3, 25.0, 1.2)])
    b = result("b", [cfg(K1, 25.0, 1.0), cfg(K3, 25.0, 1.4)])
    plan = family_from_results([a, b]).plan()
    assert [f.key for f in plan.fixtures] == [K3] and plan.worst() == 1.4


def test_unfixturable_parts_with_reasons() -> None:
    a = result("a", [cfg(K1, 25.0, 1.0)])
    empty = result("empty", [])
    fam = family_from_results([a, empty])
    assert fam.shared() == []
    plan = fam.plan().to_dict()
    assert plan["unfixturable"] == [
        {"part": "empty", "reason": "no valid configuration with this kit (zero fixtures)"}
    ]
    assert [sorted(f["parts"]) for f in plan["fixtures"]] == [["a"]]
    # configurations, but no placement gives a separation in range (bounded plates)
    kit = {**KIT, "nx": 3, "ny": 3, "sigma_max": 30.0}
    far = result("far", [cfg(K1, 100.0, 1.0)], kit)  # 100 - 4 * 10 = 60 > 30
    wide = result("wide", [cfg(f"L:0,0,{R};3,1,{R}|R:0,0,{R};0,1,{R}", 50.0, 1.0)], kit)
    near = result("near", [cfg(K1, 45.0, 1.0)], kit)
    fam = family_from_results([far, wide, near])
    reasons = dict(fam.unfixturable())
    assert "jaw separation in [10, 30]" in reasons["far"]
    assert "wider than the plates" in reasons["wide"]
    assert "near" not in reasons
    assert [(f.key, f.m, f.m_max) for f in fam.fixtures] == [(K1, 2, 3)]
    frame = fam.unfixturable_frame()
    assert list(frame.columns) == ["part", "reason"] and len(frame) == 2


def test_unranked_configuration_holds_but_counts_as_worst() -> None:
    a = result("a", [cfg(K1, 25.0, None)])
    b = result("b", [cfg(K1, 25.0, 1.0)])
    fam = family_from_results([a, b])
    (f,) = fam.shared()
    assert math.isinf(f.worst)
    assert f.to_dict()["worst"] is None and f.to_dict()["parts"]["a"]["metric"] is None


# --------------------------------------------------------------------------- sigma rule


SIGMA_KIT = {**KIT, "sigma_min": 10.0, "sigma_max": 20.0}


def test_sigma_rule_gaps_too_far_apart_for_one_placement() -> None:
    # one layout, gaps 15 and 45: sigma = gap - 10 m must lie in [10, 20]
    a = result("a", [cfg(K1, 15.0, 1.0)], SIGMA_KIT)  # m = 0 only
    b = result("b", [cfg(K1, 45.0, 1.0)], SIGMA_KIT)  # m = 3 only (sigma 15)
    fam = family_from_results([a, b])
    assert fam.shared() == []
    assert sorted((f.m, f.m_max, sorted(f.names)) for f in fam.fixtures) == [
        (0, 0, ["a"]),
        (3, 3, ["b"]),
    ]
    plan = fam.plan()
    assert len(plan.fixtures) == 2 and plan.order.moves == 0
    assert {(f.key, f.m) for f in plan.fixtures} == {(K1, 0), (K1, 3)}
    assert "re-place the patterns" in plan.moves[1].text()
    b_held = plan.fixtures[plan.assignment["b"]].held("b")
    assert b_held is not None and b_held.sigma == 15.0
    # closer gaps: one placement holds both
    c = result("c", [cfg(K1, 19.0, 1.0)], SIGMA_KIT)
    assert [(f.m, sorted(f.names)) for f in family_from_results([a, c]).shared()] == [
        (0, ["a", "c"])
    ]
    # with an open range, m = 0 holds both at their own separations
    open_kit = {**KIT, "sigma_min": 10.0}
    fam = family_from_results(
        [result("a", [cfg(K1, 15.0, 1.0)], open_kit), result("b", [cfg(K1, 45.0, 1.0)], open_kit)]
    )
    ((f, sig),) = [(f, {h.part: h.sigma for h in f.parts}) for f in fam.shared()]
    assert (f.m, f.m_max, sig) == (0, 0, {"a": 15.0, "b": 45.0})


def _brute_fixture(fam: Any, key: str, m: int) -> dict[str, tuple[float, int]]:
    """Held parts of (key, m) straight from the definition: part -> (metric, config)."""
    kit = fam.kit
    big_m = parse_key(key).placements(kit)
    out: dict[str, tuple[float, int]] = {}
    if big_m is not None and not 0 <= m <= big_m:
        return out
    for pc in fam.parts:
        best: tuple[float, int] | None = None
        for q, k in enumerate(pc.key):
            sigma = pc.gap[q] - m * kit.lx
            if k == key and kit.sigma_min - pc.eps <= sigma <= kit.sigma_max + pc.eps:
                cand = (float(pc.metric[q]), q)
                best = cand if best is None or cand < best else best
        if best is not None:
            out[pc.name] = best
    return out


@pytest.mark.parametrize("seed", range(25))
def test_fixture_runs_match_the_definition_at_every_placement(seed: int) -> None:
    rng = random.Random(seed)
    kits = [
        KIT,
        SIGMA_KIT,
        {**KIT, "nx": 4, "ny": 4, "sigma_min": 10.0, "sigma_max": 35.0},
    ]
    kit = kits[seed % 3]
    results = []
    for p in range(rng.randint(1, 4)):
        configs = [
            cfg(rng.choice([K1, K2, K3]), float(rng.choice(range(20, 90, 5))), rng.random())
            for _ in range(rng.randint(0, 6))
        ]
        results.append(result(f"p{p}", configs, kit))
    fam = family_from_results(results)
    for key in (K1, K2, K3):
        runs = [f for f in fam.fixtures if f.key == key]
        for m in range(0, 12):
            want = _brute_fixture(fam, key, m)
            got = [f for f in runs if f.m <= m <= f.m_max]
            assert len(got) <= 1
            have = {} if not got else {h.part: (h.metric, h.config) for h in got[0].parts}
            assert have == want, (key, m)
            if got:
                for h in got[0].parts:
                    assert h.sigma == pytest.approx(h.gap - got[0].m * 10.0)
        # runs are maximal: neighbours differ
        for f, g in itertools.pairwise(sorted(runs, key=lambda f: f.m)):
            if g.m == f.m_max + 1:
                assert {(h.part, h.config) for h in f.parts} != {
                    (h.part, h.config) for h in g.parts
                }


# --------------------------------------------------------------------------- set cover


def _brute_cover(held: np.ndarray, rank: np.ndarray) -> tuple[int, float]:
    n_rows = held.shape[0]
    for k in range(1, n_rows + 1):
        best = math.inf
        for rows in itertools.combinations(range(n_rows), k):
            sub = held[list(rows)]
            if sub.any(axis=0).all():
                best = min(best, float(np.where(sub, rank[list(rows)], np.inf).min(0).max()))
        if math.isfinite(best):
            return k, best
    raise AssertionError("no cover")


@pytest.mark.parametrize("seed", range(60))
def test_set_cover_is_exact_against_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n_rows, n_cols = int(rng.integers(1, 10)), int(rng.integers(1, 7))
    held = rng.random((n_rows, n_cols)) < rng.uniform(0.2, 0.7)
    for p in np.flatnonzero(~held.any(axis=0)):
        held[rng.integers(n_rows), p] = True
    rank = rng.integers(0, 5, size=(n_rows, n_cols)).astype(float)
    count, worst = _brute_cover(held, rank)
    cover = solve_cover(held, rank, time_limit=10)
    assert cover.optimal and cover.quality_optimal
    assert (cover.count, cover.worst) == (count, worst)
    assert held[list(cover.chosen)].any(axis=0).all()
    for p, f in enumerate(cover.assign):
        assert f in cover.chosen and held[f, p]
    # greedy only: a cover, never better than the optimum, with a sound bound
    g = solve_cover(held, rank, time_limit=0)
    assert g.method == "greedy" and g.count >= count and g.lower_bound <= count
    assert held[list(g.chosen)].any(axis=0).all()
    assert not g.optimal or g.count == count
    assert len(greedy_cover(held, rank)) == g.count


@pytest.mark.parametrize("seed", range(40))
def test_one_row_bottleneck_matches_the_milp(seed: int) -> None:
    # k = 1 with a full row is solved without the MILP: the same optimum, the first of
    # the tied rows, and the same row when it is unique
    rng = np.random.default_rng(1000 + seed)
    n_rows, n_cols = int(rng.integers(2, 40)), int(rng.integers(1, 8))
    held = rng.random((n_rows, n_cols)) < 0.6
    held[rng.integers(n_rows)] = True  # some row holds every column
    rank = rng.integers(0, 50, size=(n_rows, n_cols)).astype(float)
    fast = _bottleneck(held, rank, 1, 10.0)
    milp_only = _bottleneck(held, rank, 1, 10.0, closed_form=False)
    assert fast is not None and milp_only is not None
    assert fast[1] and milp_only[1]
    worst = [rank[f].max() for f in (fast[0][0], milp_only[0][0])]
    assert worst[0] == worst[1]
    full = held.all(axis=1)
    tied = np.flatnonzero(full & (rank.max(axis=1) == worst[0]))
    assert fast[0] == [int(tied[0])]
    if len(tied) == 1:
        assert fast == milp_only


def test_greedy_fallback_reports_its_bound() -> None:
    # the classic bad case for greedy: two halves vs. a greedy-bait row
    held = np.array(
        [
            [1, 1, 1, 0, 0, 0],
            [0, 0, 0, 1, 1, 1],
            [1, 1, 0, 1, 1, 0],
            [0, 0, 1, 0, 0, 0],
            [0, 0, 0, 0, 0, 1],
        ],
        dtype=bool,
    )
    rank = np.zeros(held.shape)
    g = solve_cover(held, rank, time_limit=0)
    assert g.count == 3 and not g.optimal and g.lower_bound == 2
    assert "at least 2" in g.status
    exact = solve_cover(held, rank)
    assert exact.count == 2 and exact.optimal and "proven" in exact.status


def test_bad_input() -> None:
    a = result("a", [cfg(K1, 25.0, 1.0)])
    with pytest.raises(InputError, match="distinct"):
        family_from_results([a, a])
    with pytest.raises(InputError, match="one kit"):
        family_from_results([a, result("b", [], {**KIT, "lx": 12.0})])
    with pytest.raises(InputError, match="at least one part"):
        family_from_results([])
    with pytest.raises(InputError, match="unknown metric"):
        family_from_results([a], metric="fast")
    broken = result("c", [cfg(K1, 25.0, 1.0)])
    del broken["configurations"][0]["gap_x"]
    with pytest.raises(InputError, match="gap_x"):
        family_from_results([broken])
    with pytest.raises(InputError, match="key"):
        family_from_results([result("d", [{**cfg(K1, 25.0, 1.0), "key": "nonsense"}])])


def test_frames_have_one_row_per_part_and_fixture() -> None:
    a = result("a", [cfg(K1, 25.0, 1.0), cfg(K2, 30.0, 2.0)])
    b = result("b", [cfg(K1, 35.0, 1.5)])
    fam = family_from_results([a, b])
    frame = fam.fixtures_frame()
    assert len(frame) == sum(len(f.parts) for f in fam.fixtures)
    shared = fam.shared_frame()
    assert set(shared["part"]) == {"a", "b"} and set(shared["key"]) == {K1}
    assert {"key", "m", "worst", "part", "theta", "x", "y", "gap_x", "sigma", "metric"} <= set(
        shared.columns
    )
