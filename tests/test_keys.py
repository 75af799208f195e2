"""Canonical layout keys (SPEC 3): lattice invariance, the 180-degree rule, string form.

Candidates are built by hand (they need not be valid: keys are pure bookkeeping).
The 180-degree image is built here from the SPEC's definition (turn the world by pi,
shift by the jaw offset), independently of the formula in ``keys.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from enumerator.keys import Canonical, canonicalise, dedupe
from enumerator.layout import radius_code
from enumerator.model import parse_kit, parse_part
from enumerator.result import counts
from enumerator.validity import Candidates

PART = parse_part({"name": "sq", "outer": [[0, 0], [30, 0], [30, 20], [0, 20]]})
KIT = parse_kit({"lx": 10, "ly": 7, "radii": [0.75, 1, 2.5, 3]})
RADII = [0.75, 1.0, 2.5, 3.0]
RIGHT = {1: [False, False, True, True], 2: [False, False, False, True]}
seeds = st.integers(0, 2**32 - 1)


def candidates(kind, hole, radius, edge, theta, t, s) -> Candidates:
    """One candidate per row; arguments are lists (one entry per candidate)."""
    return Candidates(
        kind=np.array(kind, dtype=np.int8),
        edge=np.array(edge, dtype=np.int64).reshape(-1, 4),
        radius=np.array(radius, dtype=float).reshape(-1, 4),
        hole=np.array(hole, dtype=np.int64).reshape(-1, 4, 2),
        theta=np.array(theta, dtype=float),
        t=np.array(t, dtype=float).reshape(-1, 2),
        s=np.array(s, dtype=float),
    )


def random_candidate(rng: np.random.Generator, kind: int, theta: float | None = None):
    n_left = 2 if kind == 1 else 3
    cells = [(i, j) for i in range(-6, 7) for j in range(-6, 7)]
    left = rng.choice(len(cells), n_left, replace=False)
    right = rng.choice(len(cells), 4 - n_left, replace=False)
    hole = [cells[k] for k in left] + [cells[k] for k in right]
    return candidates(
        [kind],
        [hole],
        [rng.choice(RADII, 4)],
        [rng.integers(0, 4, 4)],
        [rng.uniform(-math.pi, math.pi) if theta is None else theta],
        [rng.uniform(-40, 40, 2)],
        [rng.uniform(10, 90)],
    )


def rotate_180(c: Candidates) -> Candidates:
    """Type I: the whole vise turned by pi, then shifted by s along x (SPEC 3).

    World point w -> -w + (s, 0): old right peg (s + i lx, j ly) -> left hole (-i, -j),
    old left peg (i lx, j ly) -> right hole (-i, -j) at the same offset s; the part
    pose (theta, t) -> (theta + pi, (s - t_x, -t_y)). Pegs reordered left first.
    """
    assert (c.kind == 1).all()
    order = [2, 3, 0, 1]
    return Candidates(
        kind=c.kind.copy(),
        edge=c.edge[:, order],
        radius=c.radius[:, order],
        hole=-c.hole[:, order],
        theta=c.theta + math.pi,
        t=np.stack([c.s - c.t[:, 0], -c.t[:, 1]], axis=1),
        s=c.s.copy(),
    )


def translate(c: Candidates, dj: int, di: int, dk: int) -> Candidates:
    """Rows by dj for all pegs (part along); left columns by di (part and right jaw
    along); right columns by dk (offset back, so the right pegs stay in the world)."""
    right = np.array([RIGHT[int(k)] for k in c.kind])
    hole = c.hole.copy()
    hole[..., 1] += dj
    hole[..., 0] += np.where(right, dk, di)
    t = c.t + np.stack([np.full(len(c), di * KIT.lx), np.full(len(c), dj * KIT.ly)], axis=1)
    s = c.s + di * KIT.lx - dk * KIT.lx
    return Candidates(c.kind, c.edge, c.radius, hole, c.theta, t, s)


def angle_diff(a, b):
    return np.abs(np.remainder(np.asarray(a) - b + math.pi, 2 * math.pi) - math.pi)


def assert_same_canonical(a: Canonical, b: Canonical) -> None:
    assert list(a.key) == list(b.key)
    assert (angle_diff(a.theta, b.theta) <= 1e-12).all()
    np.testing.assert_allclose(a.x, b.x, atol=1e-9)
    np.testing.assert_allclose(a.y, b.y, atol=1e-9)
    np.testing.assert_allclose(a.gap_x, b.gap_x, atol=1e-9)
    np.testing.assert_array_equal(a.right, b.right)
    np.testing.assert_array_equal(a.hole, b.hole)
    np.testing.assert_array_equal(a.radius, b.radius)
    np.testing.assert_array_equal(a.edge, b.edge)


def part_frame_pegs(kind, hole, radius, edge, theta, t, s, right) -> list[tuple]:
    """The pegs seen from the part: (edge, radius, centre rounded); invariant under
    every lattice translation and the 180-degree turn, since the part moves along."""
    out = []
    c_, s_ = math.cos(theta), math.sin(theta)
    for q in range(4):
        w = np.array([hole[q][0] * KIT.lx + (s if right[q] else 0.0), hole[q][1] * KIT.ly])
        d = w - t
        p = (c_ * d[0] + s_ * d[1], -s_ * d[0] + c_ * d[1])
        out.append((int(edge[q]), float(radius[q]), round(p[0], 7), round(p[1], 7)))
    return sorted(out)


def key_from_pattern(left: list[tuple], right: list[tuple]) -> str:
    """The SPEC 3 string of normalised patterns [(i, j, r)]."""

    def side(pegs):
        trip = sorted((i, j, round(r * 1e6)) for i, j, r in pegs)
        return ";".join(f"{i},{j},{rr}" for i, j, rr in trip)

    return f"L:{side(left)}|R:{side(right)}"


def check_canonical_form(c: Candidates, cc: Canonical) -> None:
    """Key frame and pattern invariants of one canonical configuration."""
    k = 0
    right = cc.right[k]
    kind = int(cc.kind[k])
    assert right.tolist() == RIGHT[kind]  # left pegs first, three left for Type II
    hole = cc.hole[k]
    assert hole[~right, 0].min() == 0 and hole[right, 0].min() == 0
    assert hole[:, 1].min() == 0
    left = [
        (int(i), int(j), float(r))
        for (i, j), r in zip(hole[~right], cc.radius[k][~right], strict=True)
    ]
    rgt = [
        (int(i), int(j), float(r))
        for (i, j), r in zip(hole[right], cc.radius[k][right], strict=True)
    ]
    assert cc.key[k] == key_from_pattern(left, rgt)
    assert -math.pi < cc.theta[k] <= math.pi
    # the same physical fixture seen from the part
    orig = part_frame_pegs(
        kind, c.hole[0], c.radius[0], c.edge[0], c.theta[0], c.t[0], c.s[0], RIGHT[kind]
    )
    canon = part_frame_pegs(
        kind,
        hole,
        cc.radius[k],
        cc.edge[k],
        cc.theta[k],
        (cc.x[k], cc.y[k]),
        cc.gap_x[k],
        right,
    )
    assert orig == canon


@settings(max_examples=200, deadline=None)
@given(
    seed=seeds,
    kind=st.sampled_from([1, 2]),
    dj=st.integers(-5, 5),
    di=st.integers(-5, 5),
    dk=st.integers(-5, 5),
)
def test_lattice_translations_keep_key_pose_and_gap(seed, kind, dj, di, dk) -> None:
    rng = np.random.default_rng(seed)
    c = random_candidate(rng, kind)
    a = canonicalise(PART, KIT, c)
    b = canonicalise(PART, KIT, translate(c, dj, di, dk))
    assert_same_canonical(a, b)
    check_canonical_form(c, a)


@settings(max_examples=200, deadline=None)
@given(seed=seeds, dj=st.integers(-3, 3), di=st.integers(-3, 3), dk=st.integers(-3, 3))
def test_180_degree_turn_keeps_key_pose_and_gap(seed, dj, di, dk) -> None:
    rng = np.random.default_rng(seed)
    c = random_candidate(rng, 1)
    a = canonicalise(PART, KIT, c)
    rot = rotate_180(c)
    b = canonicalise(PART, KIT, translate(rot, dj, di, dk))
    assert_same_canonical(a, b)
    check_canonical_form(c, a)
    check_canonical_form(rot, b)
    # the canonical key is the smaller of the two forms, as strings
    ka = canonicalise(PART, KIT, c).key[0]
    forms = {_plain_key(c), _plain_key(rot)}
    assert ka == min(forms)


def _plain_key(c: Candidates) -> str:
    """Key of a Type I candidate without the 180-degree rule, from the SPEC text."""
    right = np.array(RIGHT[int(c.kind[0])])
    hole, r = c.hole[0], c.radius[0]
    j0 = hole[:, 1].min()
    a_l, a_r = hole[~right, 0].min(), hole[right, 0].min()
    left = [
        (int(i - a_l), int(j - j0), float(rr))
        for (i, j), rr in zip(hole[~right], r[~right], strict=True)
    ]
    rgt = [
        (int(i - a_r), int(j - j0), float(rr))
        for (i, j), rr in zip(hole[right], r[right], strict=True)
    ]
    return key_from_pattern(left, rgt)


@settings(max_examples=150, deadline=None)
@given(seed=seeds, theta=st.floats(-math.pi, math.pi))
def test_symmetric_key_representative_theta(seed, theta) -> None:
    """When a key equals its rotated key, the representative has theta in [-1, pi - 1)."""
    w = (theta + 1) % (2 * math.pi)
    assume(min(w, abs(w - math.pi), 2 * math.pi - w) > 1e-9)  # not on the split
    rng = np.random.default_rng(seed)
    # left pattern P; right pattern = the 180-degree image of P: the key is symmetric
    cells = [(i, j) for i in range(0, 5) for j in range(0, 5)]
    pick = rng.choice(len(cells), 2, replace=False)
    p = [cells[k] for k in pick]
    r = rng.choice(RADII, 2)
    mi, mj = min(-i for i, _ in p), min(-j for _, j in p)
    q = [(-i - mi, -j - mj) for i, j in p]
    # place the right pattern with rows aligned to make the key symmetric: shift the
    # right pegs so both jaws' rows start at the same j0
    j_shift = min(j for _, j in p) - min(j for _, j in q)
    hole = [p[0], p[1], (q[0][0] + 3, q[0][1] + j_shift), (q[1][0] + 3, q[1][1] + j_shift)]
    c = candidates(
        [1],
        [hole],
        [[r[0], r[1], r[0], r[1]]],
        [[0, 1, 2, 3]],
        [theta],
        [rng.uniform(-20, 20, 2)],
        [rng.uniform(20, 60)],
    )
    assert _plain_key(c) == _plain_key(rotate_180(c))
    a = canonicalise(PART, KIT, c)
    b = canonicalise(PART, KIT, rotate_180(c))
    assert_same_canonical(a, b)
    rep = float(a.theta[0])
    assert ((rep + 1) % (2 * math.pi)) < math.pi
    check_canonical_form(c, a)


def test_type2_keeps_three_left_form() -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        c = random_candidate(rng, 2)
        cc = canonicalise(PART, KIT, c)
        assert cc.right[0].tolist() == [False, False, False, True]
        assert cc.key[0].count(";") == 2 and cc.key[0].split("|R:")[1].count(",") == 2
        assert cc.theta[0] == pytest.approx(math.remainder(c.theta[0], 2 * math.pi))
        assert cc.key[0] == _plain_key(c)


# ------------------------------------------------------------------ string form


def test_key_string_format_and_numeric_sort() -> None:
    # Type II (no rotation rule): left triples sorted by (i, j, R) as numbers: 2 < 10
    hole = [[15, 1], [5, -2], [7, 1], [-3, -1]]  # aL = 5, j0 = -2, aR = -3
    c = candidates([2], [hole], [[1, 1, 1, 0.75]], [[0, 1, 2, 3]], [0.1], [[0, 0]], [40])
    cc = canonicalise(PART, KIT, c)
    assert cc.key[0] == "L:0,0,1000000;2,3,1000000;10,3,1000000|R:0,1,750000"
    assert cc.hole[0].tolist() == [[0, 0], [2, 3], [10, 3], [0, 1]]
    assert cc.edge[0].tolist() == [1, 2, 0, 3]
    # key frame: left hole (aL, j0) = (5, -2) at the origin; gap_x = x of right (aR, j0)
    assert cc.x[0] == pytest.approx(0 - 5 * KIT.lx)
    assert cc.y[0] == pytest.approx(0 + 2 * KIT.ly)
    assert cc.gap_x[0] == pytest.approx(40 + (-3 - 5) * KIT.lx)


def test_spec_example_key_and_its_rotation() -> None:
    # the SPEC's example pattern, shifted (aL = 4, aR = -2, j0 = 3) and shuffled
    left = [(2 + 4, 3 + 3, 1.0), (0 + 4, 0 + 3, 1.0)]
    right = [(1 - 2, 4 + 3, 1.0), (0 - 2, 1 + 3, 0.75)]
    hole = [(i, j) for i, j, _ in left + right]
    radius = [r for *_, r in left + right]
    c = candidates([1], [hole], [radius], [[0, 1, 2, 3]], [0.5], [[1, 2]], [50])
    example = "L:0,0,1000000;2,3,1000000|R:0,1,750000;1,4,1000000"
    assert _plain_key(c) == example
    # its 180-degree image, worked out by hand: rows -j (j0 = -4 over all four pegs)
    rotated = "L:0,0,1000000;1,3,750000|R:0,1,1000000;2,4,1000000"
    assert _plain_key(rotate_180(c)) == rotated
    assert rotated < example
    assert canonicalise(PART, KIT, c).key[0] == rotated
    assert canonicalise(PART, KIT, rotate_180(c)).key[0] == rotated


def test_keys_compare_by_code_points_not_numbers() -> None:
    # left {(0,0), (10,0)}, right {(0,0), (9,0)}: as strings ";10," < ";9,"
    c = candidates(
        [1], [[(0, 0), (10, 0), (0, 0), (9, 0)]], [[1] * 4], [[0, 1, 2, 3]], [0.2], [[0, 0]], [200]
    )
    original = "L:0,0,1000000;10,0,1000000|R:0,0,1000000;9,0,1000000"
    rotated = "L:0,0,1000000;9,0,1000000|R:0,0,1000000;10,0,1000000"
    assert _plain_key(c) == original and _plain_key(rotate_180(c)) == rotated
    assert canonicalise(PART, KIT, c).key[0] == original
    assert canonicalise(PART, KIT, rotate_180(c)).key[0] == original
    # radius codes of different lengths: "750000" > "1000000" as strings
    c = candidates(
        [1],
        [[(0, 0), (1, 0), (0, 0), (1, 0)]],
        [[0.75, 0.75, 1, 1]],
        [[0, 1, 2, 3]],
        [0.2],
        [[0, 0]],
        [200],
    )
    assert canonicalise(PART, KIT, c).key[0] == "L:0,0,1000000;1,0,1000000|R:0,0,750000;1,0,750000"


def test_radius_code() -> None:
    assert radius_code(2.5) == 2_500_000
    assert radius_code(0.1 + 0.2) == 300_000
    assert radius_code(0.125) == 125_000
    assert radius_code(1e-6) == 1
    assert radius_code(12.7) == 12_700_000


# ------------------------------------------------------------------ dedupe and counts


def test_dedupe_merges_equal_poses_and_sorts() -> None:
    base = dict(hole=[(0, 0), (0, 1), (0, 0), (1, 1)], radius=[1] * 4, edge=[0, 1, 2, 3])
    thetas = [0.5, 0.5 + 1e-9, -0.2, math.pi - 1e-12, -math.pi + 1e-12, 0.5 + 1e-3]
    n = len(thetas)
    c = candidates(
        [1] * n,
        [base["hole"]] * n,
        [base["radius"]] * n,
        [base["edge"]] * n,
        thetas,
        [[0, 0]] * n,
        [30] * n,
    )
    cc = canonicalise(PART, KIT, c)
    assert len(set(cc.key)) == 1
    out = dedupe(PART, cc)
    # 0.5 and 0.5 + 1e-9 are one pose; pi - 1e-12 and -pi + 1e-12 are one pose
    assert len(out) == 4
    assert list(out.theta) == sorted(out.theta)
    # the same theta but the part moved by more than 1e-7 D: a different pose
    c2 = candidates(
        [1, 1],
        [base["hole"]] * 2,
        [base["radius"]] * 2,
        [base["edge"]] * 2,
        [0.5, 0.5],
        [[0, 0], [0, 1e-4]],
        [30, 30],
    )
    assert len(dedupe(PART, canonicalise(PART, KIT, c2))) == 2
    c3 = candidates(
        [1, 1],
        [base["hole"]] * 2,
        [base["radius"]] * 2,
        [base["edge"]] * 2,
        [0.5, 0.5],
        [[0, 0], [0, 1e-9]],
        [30, 30],
    )
    assert len(dedupe(PART, canonicalise(PART, KIT, c3))) == 1


def test_dedupe_counts_a_configuration_and_its_rotation_once() -> None:
    rng = np.random.default_rng(9)
    cs = [random_candidate(rng, 1) for _ in range(20)]
    all_c = Candidates.concat(cs + [rotate_180(c) for c in cs] + [translate(cs[0], 1, 2, 3)])
    out = dedupe(PART, canonicalise(PART, KIT, all_c))
    assert len(out) == 20
    keys = [str(k) for k in out.key]
    assert keys == sorted(keys)
    c2 = [random_candidate(rng, 2) for _ in range(5)]
    both = dedupe(PART, canonicalise(PART, KIT, Candidates.concat(cs + c2)))
    got = counts(both)
    assert got["configurations"] == 25
    assert got["type_i"] == len(
        {str(k) for k, t in zip(both.key, both.kind, strict=True) if t == 1}
    )
    assert got["type_ii"] == 5
    assert got["fixtures"] == got["type_i"] + got["type_ii"]
