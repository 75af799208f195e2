"""The curve generator of arc quartets (enumerator.arcsweep): its enclosures contain the
true positions of constructed poses, and on pure-line quartets it finds what the line
path finds.

Each property test builds a pose that puts pegs exactly on sampled curve points and
asserts that the rule's enclosure contains them; the samples include piece end points,
where the disc and chord bounds are tight, so shrinking an enclosure by a margin makes
them fail.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_fast_differential import CONVEX, HOLED, _kit, _poses

from enumerator.arcsweep import (
    MAX_CHORDS,
    REFINE_DEPTH,
    Curves,
    _cell,
    _chord_discs,
    _chord_of,
    _confirm,
    _geom,
    _new_tree,
    _offsets,
    _rigid_ok,
    _row_span,
    _third_ok,
    _world_chords,
    _x_reach,
    fourth_rows,
)
from enumerator.fast import WorkItem, run_items, work_items
from enumerator.keys import canonicalise, dedupe
from enumerator.model import parse_part
from enumerator.reference import edges_ok, make_slots
from enumerator.validity import Candidates

SLACK = 1e-9
# parameters: piece end points (tight) or anywhere
unit = st.one_of(st.sampled_from([0.0, 1.0, 0.5]), st.floats(0.0, 1.0))


def _curves(specs: list[tuple]) -> Curves:
    """Curves from ("line", ax, ay, bx, by) or ("arc", cx, cy, rho, start, phi) specs,
    with chords as enumerator.arcsweep.make_curves cuts them (8 per arc here)."""
    S = len(specs)
    kind = np.zeros(S, dtype=np.int64)
    a, b, nrm, centre = (np.zeros((S, 2)) for _ in range(4))
    rho, start, phi, sag = (np.zeros(S) for _ in range(4))
    chord = np.zeros((S, MAX_CHORDS, 2, 2))
    nchord = np.ones(S, dtype=np.int64)
    for k, sp in enumerate(specs):
        if sp[0] == "line":
            a[k], b[k] = sp[1:3], sp[3:5]
            d = b[k] - a[k]
            nrm[k] = np.array([d[1], -d[0]]) / np.linalg.norm(d)
            chord[k, 0] = a[k], b[k]
            continue
        _, cx, cy, r, s0, ph = sp
        kind[k], centre[k], rho[k], start[k], phi[k] = 1, (cx, cy), r, s0, ph
        n = 8
        ang = s0 + ph * np.arange(n + 1) / n
        pts = centre[k] + r * np.stack([np.cos(ang), np.sin(ang)], 1)
        a[k], b[k] = pts[0], pts[-1]
        chord[k, :n, 0], chord[k, :n, 1] = pts[:-1], pts[1:]
        nchord[k] = n
        sag[k] = r * (1 - math.cos(abs(ph) / n / 2))
    return Curves(kind, a, b, nrm, centre, rho, start, phi, chord, nchord, sag)


def _point(cv: Curves, s: int, u: float) -> np.ndarray:
    if cv.kind[s] == 0:
        return cv.a[s] + u * (cv.b[s] - cv.a[s])  # type: ignore[no-any-return]
    ang = cv.start[s] + u * cv.phi[s]
    return cv.centre[s] + cv.rho[s] * np.array([math.cos(ang), math.sin(ang)])  # type: ignore[no-any-return]


coord = st.floats(-20, 20)
line = st.tuples(st.just("line"), coord, coord, coord, coord).filter(
    lambda t: math.hypot(t[3] - t[1], t[4] - t[2]) > 0.5
)
arc = st.tuples(
    st.just("arc"),
    coord,
    coord,
    st.floats(0.5, 15),
    st.floats(-math.pi, math.pi),
    st.one_of(st.floats(0.1, 5.5), st.floats(-5.5, -0.1)),
)
curve = st.one_of(line, arc)


def _rot(t: float, v: np.ndarray) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _piece(lo: float, hi: float, u: float) -> tuple[float, float, float]:
    """A piece [p0, p1] of [0, 1] (an arc piece spans at most a quarter of the curve's
    top pieces, as the generator's do) and a parameter in it at fraction u."""
    p0, p1 = min(lo, hi), max(lo, hi)
    return p0, p1, p0 + u * (p1 - p0)


@settings(max_examples=300, deadline=None)
@given(c1=curve, c2=curve, f=st.tuples(unit, unit, unit, unit), u=unit, v=unit, th=st.floats(-4, 4))
def test_cell_contains_the_pose(c1, c2, f, u, v, th) -> None:  # type: ignore[no-untyped-def]
    """Rule 2: contacts q1, q2 in the cell's pieces with R(theta)(q2 - q1) = P make the
    cell feasible for |P|, angle(P), with theta within w of tm."""
    cv = _curves([c1, c2])
    # pieces of at most a quarter turn on arcs (the generator's top pieces are pi / 2)
    top = [1.0 if cv.kind[k] == 0 else min(1.0, (math.pi / 2) / abs(cv.phi[k])) for k in (0, 1)]
    a0, a1, u1 = _piece(f[0] * (1 - top[0]), f[0] * (1 - top[0]) + f[1] * top[0], u)
    b0, b1, u2 = _piece(f[2] * (1 - top[1]), f[2] * (1 - top[1]) + f[3] * top[1], v)
    q1, q2 = _point(cv, 0, u1), _point(cv, 1, u2)
    P = _rot(th, q2 - q1)
    L = float(np.hypot(*P))
    out = np.zeros(8)
    ok = _cell(*cv.kernel_args(), 0, 1, np.array([a0, a1, b0, b1]), L, math.atan2(P[1], P[0]),
               SLACK, out)  # fmt: skip
    assert ok
    assert abs(math.remainder(th - out[0], 2 * math.pi)) <= out[1] + 1e-12
    # the discs hold the contacts
    assert math.hypot(*(q1 - out[2:4])) <= out[4] + 1e-9


cell_st = st.tuples(
    coord, coord, st.floats(0, 3), st.floats(-4, 4), st.floats(0, 0.3), unit, unit, unit
)


def _cell_pose(c: tuple) -> tuple[np.ndarray, np.ndarray, float]:
    """A cell (tm, w, m1, e1, and tm's cos and sin) and a pose inside it: q1 in the disc,
    theta in the interval."""
    mx, my, e1, tm, w, fa, fr, ft = c
    q1 = np.array([mx, my]) + fr * e1 * np.array([math.cos(7 * fa), math.sin(7 * fa)])
    theta = tm + (2 * ft - 1) * w
    return np.array([tm, w, mx, my, e1, 0.0, math.cos(tm), math.sin(tm)]), q1, theta


@settings(max_examples=300, deadline=None)
@given(c3=curve, cl=cell_st, x=unit)
def test_world_chords_contain_the_peg(c3, cl, x) -> None:  # type: ignore[no-untyped-def]
    """Rules 3-4: a peg on curve C3 at a pose of the cell lies on its row inside the row
    span of one of C3's world chords."""
    cv = _curves([c3])
    cell, q1, theta = _cell_pose(cl)
    p = _rot(theta, _point(cv, 0, x) - q1)
    wc = np.zeros((MAX_CHORDS, 5))
    _world_chords(cv.chord, cv.nchord, cv.sag, 0, cell, SLACK, wc, 0)
    spans = [_row_span(*wc[k], p[1]) for k in range(cv.nchord[0])]
    assert any(lo <= p[0] <= hi for lo, hi in spans), (p, spans)


@settings(max_examples=300, deadline=None)
@given(c3=curve, cl=cell_st)
def test_x_reach_bounds_the_world_chords(c3, cl) -> None:  # type: ignore[no-untyped-def]
    """Rule 3's leaf bound: no world chord's disc of a curve reaches past _x_reach
    (from _chord_discs), so a curve it puts left of x_min has no row span right of it.
    Compared exactly (the generator keeps a slack more): any term dropped from the
    bound fails here."""
    cv = _curves([c3])
    cell, _, _ = _cell_pose(cl)
    wc = np.zeros((MAX_CHORDS, 5))
    _world_chords(cv.chord, cv.nchord, cv.sag, 0, cell, SLACK, wc, 0)
    n = cv.nchord[0]
    reach = max(max(wc[k, 0], wc[k, 2]) + wc[k, 4] for k in range(n))
    cen, rad = _chord_discs(cv.chord, cv.nchord)
    bound = _x_reach(cen[0, 0], cen[0, 1], rad[0], cv.sag[0], cell, SLACK)
    assert reach <= bound + 1e-9, (reach, bound)


def _rigid(cv: Curves, c3: int, c4: int, *args: float, s3: int = 0, s4: int = 1) -> bool:
    """_rigid_ok on chord c3 of curve s3 and chord c4 of curve s4 of cv."""
    k3, k4 = _chord_of(cv.chord, s3, c3), _chord_of(cv.chord, s4, c4)
    return bool(_rigid_ok(k3, k4, cv.sag[s3] + cv.sag[s4], *args))


@settings(max_examples=300, deadline=None)
@given(c3=curve, c4=curve, cl=cell_st, x=unit, y=unit)
def test_rigid_pair_test_holds_the_right_pegs(c3, c4, cl, x, y) -> None:  # type: ignore[no-untyped-def]
    """Rule 4, the right pair as a rigid pair: pegs on C3 and C4 at a pose of the cell
    (world centres differing by o) pass the test on some pair of their chords."""
    cv = _curves([c3, c4])
    cell, _, theta = _cell_pose(cl)
    o = _rot(theta, _point(cv, 0, x) - _point(cv, 1, y))
    assert any(
        _rigid(cv, i, j, cell[6], cell[7], cell[1], o[0], o[1], SLACK)
        for i in range(cv.nchord[0])
        for j in range(cv.nchord[1])
    )


def test_rigid_pair_test_rejects_a_wrong_offset() -> None:
    """Two parallel lines 10 apart: their pegs' offset has length >= 10, so an offset of
    length 6 fails within 0.1 rad of any angle; at the cell's angle (w = 0) only
    offsets across the lines pass."""
    cv = _curves([("line", 0, 0, 20, 0), ("line", 0, 10, 20, 10)])
    c, s = math.cos(0.3), math.sin(0.3)
    assert not _rigid(cv, 0, 0, c, s, 0.1, 6.0, 0.0, SLACK)
    assert _rigid(cv, 0, 0, 1.0, 0.0, 0.0, 3.0, -10.0, SLACK)
    assert not _rigid(cv, 0, 0, 1.0, 0.0, 0.0, 3.0, -10.5, SLACK)


@settings(max_examples=300, deadline=None)
@given(c3=curve, cl=cell_st, x=unit)
def test_third_peg_test_holds_the_peg(c3, cl, x) -> None:  # type: ignore[no-untyped-def]
    """Rule 5: the world position of a peg on C3 at a pose of the cell passes the test."""
    cv = _curves([c3])
    cell, q1, theta = _cell_pose(cl)
    P3 = _rot(theta, _point(cv, 0, x) - q1)
    assert _third_ok(_geom(*cv.kernel_args(), 0), P3[0], P3[1], cell, SLACK)


def _pair_on_cell(cv: Curves, cell: np.ndarray, s3: int, s4: int, Y3: float, Y4: float,
                  dx: float, x_min: float) -> bool:  # fmt: skip
    """Rule 4 on a cell, written out plainly: some chord pair of s3, s4 has row spans
    right of x_min on rows Y3, Y4 that allow X3 - X4 = dx and passes the rigid test."""
    w3, w4 = np.zeros((MAX_CHORDS, 5)), np.zeros((MAX_CHORDS, 5))
    _world_chords(cv.chord, cv.nchord, cv.sag, s3, cell, SLACK, w3, 0)
    _world_chords(cv.chord, cv.nchord, cv.sag, s4, cell, SLACK, w4, 0)
    for c3 in range(cv.nchord[s3]):
        x3l, x3h = _row_span(*w3[c3], Y3)
        x3l = max(x3l, x_min)
        for c4 in range(cv.nchord[s4]):
            x4l, x4h = _row_span(*w4[c4], Y4)
            x4l = max(x4l, x_min)
            if x3h < x3l or x4h < x4l or not x3l - x4h <= dx <= x3h - x4l:
                continue
            if _rigid(cv, c3, c4, cell[6], cell[7], cell[1], dx, Y3 - Y4, SLACK, s3=s3, s4=s4):
                return True
    return False


def _confirm_plain(cv: Curves, pc: list[float], L: float, ang: float, key: tuple,
                   depth: int = 0) -> bool:  # fmt: skip
    """The confirmation of rules 4-5 as a plain recursion over the four sub-cells (both
    pieces halved) down to REFINE_DEPTH: key (1, s3, s4, Y3, Y4, dx, x_min) or
    (2, s3, px, py)."""
    am, bm = 0.5 * (pc[0] + pc[1]), 0.5 * (pc[2] + pc[3])
    for sub in ([pc[0], am, pc[2], bm], [pc[0], am, bm, pc[3]], [am, pc[1], pc[2], bm],
                [am, pc[1], bm, pc[3]]):  # fmt: skip
        cell = np.zeros(8)
        if not _cell(*cv.kernel_args(), 0, 1, np.array(sub), L, ang, SLACK, cell):
            continue
        if key[0] == 1:
            ok = _pair_on_cell(cv, cell, *key[1:])
        else:
            ok = _third_ok(_geom(*cv.kernel_args(), key[1]), key[2], key[3], cell, SLACK)
        if ok and (depth + 1 >= REFINE_DEPTH or _confirm_plain(cv, sub, L, ang, key, depth + 1)):
            return True
    return False


def test_confirm_on_the_cached_tree_equals_the_plain_recursion() -> None:
    """_confirm, walking a leaf's sub-cell tree built once per leaf (and its world
    chords cached per node), gives the plain recursion's answer for every key, with
    keys of two leaves interleaved on one tree (each new leaf takes a new stamp)."""
    rng = np.random.default_rng(7)
    outcomes = []
    for _ in range(120):
        specs = []
        for _ in range(4):
            if rng.random() < 0.5:
                specs.append(("line", *rng.uniform(-20, 20, 4)))
            else:
                specs.append(("arc", *rng.uniform(-15, 15, 2), rng.uniform(2, 15),
                              rng.uniform(-math.pi, math.pi), rng.choice([-1, 1]) *
                              rng.uniform(0.5, 5.5)))  # fmt: skip
        cv = _curves(specs)
        tree = _new_tree(cv.nchord)
        g1, g2 = (_geom(*cv.kernel_args(), s) for s in (0, 1))
        leaves = []
        for _ in range(2):
            a0, b0 = rng.uniform(0, 0.85, 2)
            wa, wb = 2.0 ** -rng.integers(3, 7, 2)
            pc = [a0, a0 + wa, b0, b0 + wb]
            q1 = _point(cv, 0, rng.uniform(pc[0], pc[1]))
            q2 = _point(cv, 1, rng.uniform(pc[2], pc[3]))
            theta = rng.uniform(-math.pi, math.pi)
            P = _rot(theta, q2 - q1)
            keys = []
            for _ in range(4):  # keys near a true pose of the leaf, some off it
                s3, s4 = rng.integers(2, 4, 2)
                w3 = _rot(theta, _point(cv, s3, rng.random()) - q1)
                w4 = _rot(theta, _point(cv, s4, rng.random()) - q1)
                Y3, Y4, ddx = (
                    w3[1] + rng.normal(0, 0.3),
                    w4[1] + rng.normal(0, 0.3),
                    rng.normal(0, 0.3),
                )
                x_min = min(w3[0], w4[0]) - rng.uniform(-0.3, 2)
                keys.append((1, s3, s4, Y3, Y4, w3[0] - w4[0] + ddx, x_min))
                keys.append((2, s3, *(w3 + rng.normal(0, 0.3, 2))))
            leaves.append((pc, float(np.hypot(*P)), math.atan2(P[1], P[0]), keys))
        for stamp, leaf in enumerate([0, 1, 0], 1):
            pc, L, ang, keys = leaves[leaf]
            tree[0][0, :4] = pc
            for key in keys:
                if key[0] == 1:
                    args = (1, key[1], key[2], g1, *key[3:], 0.0, 0.0)
                else:
                    g3 = _geom(*cv.kernel_args(), key[1])
                    args = (2, key[1], key[1], g3, 0.0, 0.0, 0.0, 0.0, key[2], key[3])
                off = _offsets(cv.nchord)
                got = _confirm(cv.chord, cv.nchord, cv.sag, g1, g2, L, ang, SLACK, *args,
                               tree, stamp, off[args[1]], off[args[2]], off[-1])  # fmt: skip
                assert got == _confirm_plain(cv, pc, L, ang, key), (specs, pc, key)
                outcomes.append(got)
    assert 0.2 < np.mean(outcomes) < 0.8, np.mean(outcomes)


@settings(max_examples=300, deadline=None)
@given(c4=curve, turn=st.floats(-1.5, 1.5), tx=coord, x=unit, gap=st.floats(0, 30))
def test_fourth_rows_hold_the_right_peg(c4, turn, tx, x, gap) -> None:  # type: ignore[no-untyped-def]
    """Rule 5, the right peg: a peg on C4 right of x_min whose contact pushes towards the
    left jaw sits on one of the rows given. The pose turns the contact's push direction
    to within ``turn`` of +x (so it pushes towards the left jaw) and x_min lies ``gap``
    + sigma left of the peg: every draw is such a peg, none is filtered out."""
    cv = _curves([c4])
    q = _point(cv, 0, x)
    if cv.kind[0] == 0:
        push = cv.nrm[0]  # the rotated normal's x is what pushes
    else:
        push = np.sign(cv.phi[0]) * (q - cv.centre[0])
    th = turn - math.atan2(push[1], push[0])
    w = _rot(th, q)
    j = 3
    t = np.array([tx, j * 2.0 - w[1]])  # the peg exactly on row 3 (ly = 2)
    sigma = 1.0
    xl = w[0] + tx - sigma - gap
    _, _, j4 = fourth_rows(
        np.array([th]), t[None], np.array([xl]), np.ones((1, 1), dtype=bool), cv.kind, cv.a,
        cv.b, cv.nrm, cv.centre, cv.rho, cv.start, cv.phi, 2.0, sigma, SLACK,
    )  # fmt: skip
    assert j in set(j4.tolist())


def _as_curve_items(part, kit, slots):  # type: ignore[no-untyped-def]
    """The line path's work items, run as curve items (every fourth its edges allow)."""
    S = len(slots)
    out = []
    for it in work_items(part, kit, slots):
        fourths = np.array(
            [[edges_ok(slots, (it.s1, it.s2, int(t), k)) for k in range(S)] for t in it.thirds],
            dtype=bool,
        ).reshape(-1, S)
        out.append(WorkItem(it.s1, it.s2, it.right_pairs, it.thirds, arc=True, fourths=fourths))
    return out


def _result(part, kit, slots, items):  # type: ignore[no-untyped-def]
    found = Candidates.concat(list(run_items(part, kit, items, slots)))
    return dedupe(part, canonicalise(part, kit, found))


def test_curve_generator_on_lines_equals_line_path() -> None:
    """Run on pure-line quartets, the curve generator finds the line path's
    configurations: equal key sets and equal poses (both are sound and complete)."""
    for data in (CONVEX, HOLED):
        part, kit = parse_part(data), _kit()
        slots = make_slots(part, kit)
        lines = _result(part, kit, slots, work_items(part, kit, slots))
        curves = _result(part, kit, slots, _as_curve_items(part, kit, slots))
        assert len(lines) > 0
        assert set(curves.key) == set(lines.key)
        a, b = _poses(part, curves), _poses(part, lines)
        for key in b:
            assert len(a[key]) == len(b[key]), key
            for (t1, x1, y1), (t2, x2, y2) in zip(sorted(a[key]), sorted(b[key]), strict=True):
                assert abs(math.remainder(t1 - t2, 2 * math.pi)) <= part.tol.pose_theta
                assert math.hypot(x1 - x2, y1 - y2) <= part.tol.pose_pos
