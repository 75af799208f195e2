"""Rule 6a of the fast enumerator (arc quartets whose normals lie in a half-plane)
against the exact margin (the widest gap between the normal arcs)."""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from enumerator.fast import arc_quartets, normal_ranges, normals_in_half_plane
from enumerator.model import parse_kit, parse_part
from enumerator.reference import edges_ok, make_slots

ranges = st.lists(
    st.tuples(st.floats(0, 2 * math.pi - 1e-9), st.sampled_from([0.0, 0.3, 1.0, 2.0, 3.0])),
    min_size=4,
    max_size=4,
)


def best_margin(rs: list[tuple[float, float]]) -> float:
    """max over directions d of min over the ranges' normals of d . m, exactly.

    The normals cover the union of the arcs [a, a + length]; the widest gap G between
    them leaves them in an arc of width W = 2 pi - G, best seen from its middle, so the
    margin is cos(W / 2) (a dense scan of d missed margins below its step)."""
    turn = 2 * math.pi
    pieces = []
    for a, ln in rs:
        a %= turn
        pieces += [(a, a + ln)] if a + ln <= turn else [(a, turn), (0.0, a + ln - turn)]
    pieces.sort()
    union = [list(pieces[0])]
    for lo, hi in pieces[1:]:
        if lo <= union[-1][1]:
            union[-1][1] = max(union[-1][1], hi)
        else:
            union.append([lo, hi])
    gaps = [b[0] - a[1] for a, b in itertools.pairwise(union)]
    widest = max([union[0][0] + turn - union[-1][1], *gaps])
    return math.cos((2 * math.pi - widest) / 2)


@settings(max_examples=100, deadline=None)
@given(rs=ranges)
# normals spanning just under pi: a margin of 2e-4, below a 4000-direction scan's step
@example(rs=[(0.0, 0.0), (0.0, 0.0), (1.8605, 1.0), (6.0025, 0.0)])
def test_half_plane_rule_agrees_with_the_exact_margin(rs: list[tuple[float, float]]) -> None:
    start = np.array([a for a, _ in rs])
    length = np.array([ln for _, ln in rs])
    got = normals_in_half_plane(start, length, np.arange(4), 1e-6)
    best = best_margin(rs)
    if got:
        assert best > 0  # sound: some direction has every normal strictly on one side
    if best > 1e-3:
        assert got  # and it prunes what clearly lies in a half-plane


def test_normal_ranges_of_convex_and_concave_arcs() -> None:
    t8 = math.tan(math.pi / 8)
    part = parse_part(
        {"name": "p", "outer": [[0, 0], [16, 0, t8], [20, 4], [20, 8, -t8], [24, 12], [0, 12]]}
    )
    slots = make_slots(part, parse_kit({"units": "mm", "lx": 9, "ly": 9, "radii": [1.0]}))
    start, length = normal_ranges(part, slots)
    for k in np.flatnonzero(slots.arc):
        e = slots.edge[k]
        # the normal at the arc's start and end lie at the range's ends
        c, R = part.arc_centre[e], part.arc_radius[e]
        sgn = np.sign(part.arc_phi[e])
        na = sgn * (part.edge_a[e] - c) / R
        nb = sgn * (part.edge_b[e] - c) / R
        ends = {round(math.atan2(v[1], v[0]) % (2 * math.pi), 9) for v in (na, nb)}
        got = {round(start[k] % (2 * math.pi), 9), round((start[k] + length[k]) % (2 * math.pi), 9)}
        assert ends == got
        assert math.isclose(length[k], math.pi / 2)


def _quartets_plainly(part, slots):  # type: ignore[no-untyped-def]
    """arc_quartets' sets, stated with itertools: every multiset test on its own."""
    start, length = normal_ranges(part, slots)
    S, arc, margin = len(slots), slots.arc, part.tol.closure_margin

    def closes(combo: tuple[int, ...]) -> bool:
        key = np.array(sorted(combo), dtype=np.int64)
        return edges_ok(slots, combo) and not normals_in_half_plane(start, length, key, margin)

    pairs = list(itertools.combinations_with_replacement(range(S), 2))
    quart = [
        (*pairs[i], *pairs[j])
        for i in range(len(pairs))
        for j in range(i, len(pairs))
        if arc[list(pairs[i] + pairs[j])].any() and closes(pairs[i] + pairs[j])
    ]
    triples = {}
    for t in itertools.combinations_with_replacement(range(S), 3):
        if not edges_ok(slots, t):
            continue
        mask = tuple((arc[k] or arc[list(t)].any()) and closes((*t, k)) for k in range(S))
        if any(mask):
            triples[t] = mask
    return quart, triples


def test_arc_quartets_are_the_plainly_stated_sets() -> None:
    """The kernel (one pass, a memo by multiset) keeps exactly the quartets that V2's
    edge count, rule 6a and rule 6b keep, in the order of slot pairs."""
    parts = [
        {
            "name": "arcs",
            "outer": [[0, 0], [16, 0, 0.4142], [20, 4], [20, 8, -0.4142], [24, 12], [0, 12]],
        },
        {
            "name": "disc",
            "outer": [[0, -10, 1.0], [0, 10], [-2, 10], [-2, -10]],
            "holes": [[[2, -3, 1.0], [6, -3], [6, 3, 1.0], [2, 3]]],
        },
    ]
    for data in parts:
        part = parse_part(data)
        for radii in ([1.0], [1.0, 2.0]):
            slots = make_slots(part, parse_kit({"units": "mm", "lx": 5, "ly": 5, "radii": radii}))
            start, length = normal_ranges(part, slots)
            quart, left3, masks = arc_quartets(
                np.ascontiguousarray(slots.edge, dtype=np.int64), slots.arc, start, length,
                part.tol.closure_margin,
            )  # fmt: skip
            want_q, want_t = _quartets_plainly(part, slots)
            assert [tuple(q) for q in quart.tolist()] == want_q
            assert {
                tuple(t): tuple(m) for t, m in zip(left3.tolist(), masks.tolist(), strict=True)
            } == want_t
            assert len(want_q) > 0 and len(want_t) > 0
