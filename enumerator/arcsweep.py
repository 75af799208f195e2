"""Pruned candidates of quartets with arc slots: rules 2-5 of the fast enumerator on curves.

The line rules of :mod:`enumerator.fast` rest on a fixed normal per slot; here every
slot is a *curve* in the part frame, the offset segment of a line or the offset arc
(centre ``c``, radius ``rho = R + s r``, the edge's angular range) of an arc, and
every bound is an inclusion built from two facts:

* A *piece* of a curve (a parameter interval) lies in its bounding disc ``(m, e)``:
  for a segment piece its midpoint and half its length; for an arc piece of angle
  ``delta <= pi`` the chord's midpoint and half the chord (a point at angle ``g`` from
  the piece's mid-direction is at squared distance
  ``rho^2 (1 - 2 cos g cos(delta/2) + cos^2(delta/2)) <= rho^2 sin^2(delta/2)`` from it,
  as ``cos g >= cos(delta/2) >= 0``).
* A curve lies within its *sagitta* of its chord polyline: an arc is cut into chords of
  angle ``delta`` at most CHORD_ANGLE, each within ``rho (1 - cos(delta/2))`` of its
  arc; a segment is its own chord (sagitta 0).

The driver pair ``(s1, s2)`` has peg 1 in left hole (0, 0) and peg 2 in hole ``P``,
pose ``world = R(theta) q + u``, so ``u = -R(theta) q1`` and a part point ``x`` is at
``R(theta) (x - q1)`` in the world.

2. Second peg, on cells. A *cell* is a piece of C1 with disc ``(m1, e1)`` and a piece of
   C2 with disc ``(m2, e2)``; ``d = m2 - m1``, ``E = e1 + e2`` (+ the search slack).
   Contacts ``q1, q2`` in the cell have ``|q2 - q1| = |P|`` and ``q2 - q1 = d + z``
   with ``|z| <= E``; so the cell is *feasible* only if ``| |d| - |P| | <= E``, and then
   ``theta = angle(P) - angle(q2 - q1)`` lies within ``w = asin(E / |d|)`` of
   ``tm = angle(P) - angle(d)`` (the whole circle, ``w = pi``, when ``|d| <= E``).
   Starting from whole curves (arcs in pieces of TOP_ANGLE), a feasible cell is halved
   (its larger piece) until its enclosure error ``e1 + w Rmax`` (``Rmax`` bounds
   ``|x - m1|`` over the slots in use) is at most CELL_FRACTION of the hole spacing;
   the halves cover the cell, so the feasible leaves cover every pose of hole P, and a
   hole without a feasible leaf has no pose. Holes outside the annulus of the slots'
   distance bounds are never generated (as in the reference).
3. Swept regions. On a cell, ``R(theta)(x - q1) - R(tm)(x - m1) =
   (R(theta) - R(tm))(x - m1) + R(theta)(m1 - q1)``, of length at most
   ``w |x - m1| + e1`` (``|R(a) - R(b)| = 2 |sin((a - b)/2)| <= |a - b|``). So a peg
   centre on chord ``[A, B]`` of a curve (within its sagitta ``g``) is in the world
   within ``r = e1 + w (max(|A - m1|, |B - m1|) + g) + g`` (+ slack) of the chord
   ``R(tm)([A, B] - m1)``: its row lies in the chord's y-range widened by ``r``, and on
   row ``Y`` its x lies in the x-range of the chord's part inside ``|y - Y| <= r``,
   widened by ``r`` (a disc of radius ``r`` lies in the square of half-side ``r``).
   Right pegs lie right of ``x_min`` (V7, rules 4-5), so a right curve whose discs
   stay left of it on a leaf, by a bound from one disc around all its chords
   (:func:`_x_reach`), takes no peg there, and a leaf without any other has none.
4. Right pair offsets. Type I right pegs 3, 4 (peg 3 in right column 0) share the jaw
   offset, so only ``X3 - X4 = k lx`` is fixed: for rows ``j3, j4`` and chords of s3, s4,
   ``k`` ranges over the integers in the difference of their row x-ranges, both cut
   at ``x_min`` (V7: right of both left pegs by ``sigma_min``); bounded plates limit row
   and column spans (V7). The right pegs are also a rigid pair: their world centres
   differ by ``o = (k lx, Y3 - Y4)``, so ``q3 - q4 = R(-theta) o`` lies within
   ``w |o|`` of ``R(-tm) o``; pegs on chords ``[A3, B3]``, ``[A4, B4]`` (within
   sagittas g3, g4) have ``q3 - q4`` within ``g3 + g4`` of the parallelogram
   ``[A3, B3] - [A4, B4]``, so a chord pair is kept only if ``R(-tm) o`` is within
   ``w |o| + g3 + g4`` (+ slack) of it. This bound holds whatever ``e1`` is (it never
   places the pair, only turns it), so it prunes where the rows' bounds are wide. A
   candidate ``(P, pair, j3, j4, k)`` is then tested again on
   the four sub-cells of its cell, down to REFINE_DEPTH halvings of both pieces; the
   sub-cells cover the cell and every test is an inclusion, so a candidate dropped
   there has no pose in the cell; one already found for the same hole is kept. The
   sub-cells and their world chords depend on the leaf only, so they are built once
   per leaf, on first use, and every candidate of the leaf is tested on the same ones.
5. Type II third peg. With ``q3 = q1 + R(-theta) P3`` for the third left peg at hole
   ``P3``, on a cell ``|q3 - (m1 + R(-tm) P3)| <= e1 + w |P3|``: the hole is a
   candidate only if ``m1 + R(-tm) P3`` is within that (+ slack) of the exact curve
   C3, tested on the cell and on its sub-cells as in rule 4 (the holes tested are those
   in the swept region of C3's chords, rule 3, which contains every such hole); and
   some right slot the triple takes must reach ``sigma_min`` right of all three left
   pegs in its swept region on the cell (V7), which covers every pose there. After
   the three-contact pose solve the contacts must lie on their curves (V2, loosely),
   and the right peg's row must be crossed by the part of the fourth curve where its
   centre is right of ``x_min`` and its contact pushes towards the left jaw (a single
   right peg preloads only so, V6): for a line that is the sign of the rotated
   normal's x; for an arc, the directions ``beta`` (from the centre, world) with
   ``s cos(beta) >= 0`` and ``c_x + rho cos(beta) >= x_min``.

Every candidate is then pose-solved by the exact solvers and checked against V1-V8,
so pruning only has to be sound: rounding is covered by the search slack
(``Tolerance.search_slack``, far above rounding), added to every radius above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from enumerator.kernels import HALF, PACK, grow, offset_ok, offset_range, pair_key, rows_fit
from enumerator.reference import Slots

CELL_FRACTION = 0.25  # enclosure error of a leaf cell, as a fraction of the hole spacing
CHORD_SAG_FRACTION = 0.05  # chords of an arc slot within this fraction of the hole spacing
CHORD_ANGLE = math.pi / 4  # ... and spanning at most this angle
TOP_ANGLE = math.pi / 2  # driver arcs start in pieces of at most this angle (<= pi)
MAX_CHORDS = 64  # chords per arc slot at most (a larger sagitta is still sound)
REFINE_DEPTH = 4  # halvings of a cell before a candidate is pose-solved
MAX_DEPTH = 48  # halvings of a driver piece at most (a coarser leaf is still sound)
TREE_NODES = (4 ** (REFINE_DEPTH + 1) - 1) // 3  # a leaf and its sub-cells to REFINE_DEPTH
FAILED_KEPT = 64  # failed confirmations remembered per leaf (more are only asked again)


@dataclass(frozen=True)
class Curves:
    """Slots as part-frame curves, for the kernels (S slots, C = MAX_CHORDS).

    kind (S,) 0 line, 1 arc; a, b (S, 2) end points; nrm (S, 2) a line's normal;
    centre (S, 2), rho (S,), start (S,) angle of ``a`` from the centre, phi (S,)
    signed sweep (arcs; zeros for lines); chord (S, C, 2, 2) chord end points,
    nchord (S,), sag (S,) the chords' sagitta bound.
    """

    kind: np.ndarray
    a: np.ndarray
    b: np.ndarray
    nrm: np.ndarray
    centre: np.ndarray
    rho: np.ndarray
    start: np.ndarray
    phi: np.ndarray
    chord: np.ndarray
    nchord: np.ndarray
    sag: np.ndarray

    def kernel_args(self) -> tuple[np.ndarray, ...]:
        return (self.kind, self.a, self.b, self.centre, self.rho, self.start, self.phi)


def make_curves(slots: Slots, phi_edge: np.ndarray, spacing: float) -> Curves:
    """Curves of ``slots``; ``phi_edge`` (S,) the signed sweep of each slot's edge (0 for
    lines), ``spacing`` the smaller hole spacing (chord sagitta target)."""
    S = len(slots)
    kind = slots.arc.astype(np.int64)
    centre = np.where(slots.arc[:, None], np.nan_to_num(slots.centre), 0.0)
    rho = np.where(slots.arc, np.nan_to_num(slots.rho), 0.0)
    phi = np.where(slots.arc, phi_edge, 0.0)
    start = np.where(
        slots.arc, np.arctan2(slots.a[:, 1] - centre[:, 1], slots.a[:, 0] - centre[:, 0]), 0.0
    )
    chord = np.zeros((S, MAX_CHORDS, 2, 2))
    nchord = np.ones(S, dtype=np.int64)
    sag = np.zeros(S)
    target = CHORD_SAG_FRACTION * spacing
    for k in range(S):
        if not slots.arc[k]:
            chord[k, 0, 0], chord[k, 0, 1] = slots.a[k], slots.b[k]
            continue
        # chord angle from the sagitta target: rho (1 - cos(delta / 2)) <= target
        ratio = min(max(1.0 - target / rho[k], -1.0), 1.0)
        by_sag = 2.0 * math.acos(ratio) if ratio < 1.0 else CHORD_ANGLE
        delta = min(CHORD_ANGLE, by_sag)  # > 0: ratio < 1 there
        n = int(min(MAX_CHORDS, max(1, math.ceil(abs(phi[k]) / delta))))
        ang = start[k] + phi[k] * np.arange(n + 1) / n
        pts = centre[k] + rho[k] * np.stack([np.cos(ang), np.sin(ang)], 1)
        chord[k, :n, 0], chord[k, :n, 1] = pts[:-1], pts[1:]
        nchord[k] = n
        sag[k] = rho[k] * (1.0 - math.cos(abs(phi[k]) / n / 2.0))
    return Curves(kind, slots.a.copy(), slots.b.copy(), slots.n.copy(), centre, rho, start,
                  phi, chord, nchord, sag)  # fmt: skip


def reach(curves: Curves, used: np.ndarray) -> float:
    """Rmax: a bound on ``|x - y|`` over points x, y of the curves ``used`` (indices); it
    only sets how far cells are halved, never what is sound."""
    pts = np.concatenate([curves.chord[k, : curves.nchord[k]].reshape(-1, 2) for k in used])
    lo, hi = pts.min(0), pts.max(0)
    return float(np.hypot(*(hi - lo))) + 2.0 * float(curves.sag[used].max())


# ----------------------------------------------------------------------------- kernels


@nb.njit(cache=True)
def _geom(kind, a, b, centre, rho, start, phi, s):
    """Curve s as a tuple of scalars (kind, ax, ay, bx, by, cx, cy, rho, start, phi) for
    the inlined kernels below (array arguments cost reference counting per call)."""
    return (kind[s], a[s, 0], a[s, 1], b[s, 0], b[s, 1], centre[s, 0], centre[s, 1], rho[s],
            start[s], phi[s])  # fmt: skip


@nb.njit(cache=True, inline="always")
def _disc(g, u0, u1):
    """Bounding disc (mx, my, e) of the parameter piece [u0, u1] of curve g
    (:func:`_geom`; an arc piece spans at most pi)."""
    kind, ax, ay, bx, by, cx, cy, rho, start, phi = g
    if kind == 0:
        dx, dy = bx - ax, by - ay
        um = 0.5 * (u0 + u1)
        return ax + um * dx, ay + um * dy, 0.5 * (u1 - u0) * math.hypot(dx, dy)
    half = 0.5 * abs(phi) * (u1 - u0)
    mid = start + phi * 0.5 * (u0 + u1)
    ch = rho * math.cos(half)
    return cx + ch * math.cos(mid), cy + ch * math.sin(mid), rho * math.sin(half)


@nb.njit(cache=True)
def _cell(kind, a, b, centre, rho, start, phi, s1, s2, pc, L, ang, slack, out):
    """Rule 2 on cell pc = (a0, a1, b0, b1): whether it is feasible for a second peg at
    distance L, angle ang; out (8,) <- tm, w, m1x, m1y, e1, e2, cos(tm), sin(tm)."""
    m1x, m1y, e1 = _disc(_geom(kind, a, b, centre, rho, start, phi, s1), pc[0], pc[1])
    m2x, m2y, e2 = _disc(_geom(kind, a, b, centre, rho, start, phi, s2), pc[2], pc[3])
    ok, row = _cell_of(m1x, m1y, e1, m2x, m2y, e2, L, ang, slack, True)
    if ok:
        for q in range(8):
            out[q] = row[q]
    return ok


@nb.njit(cache=True, inline="always")
def _cell_of(m1x, m1y, e1, m2x, m2y, e2, L, ang, slack, turn):
    """:func:`_cell` from the pieces' discs (a halving keeps one piece, and its disc):
    -> (feasible, its row as a tuple, zeros if not); cos(tm), sin(tm) only if turn (the
    rules 3-5 take them, the subdivision does not)."""
    dx, dy = m2x - m1x, m2y - m1y
    dl = math.hypot(dx, dy)
    E = e1 + e2 + slack
    if abs(dl - L) > E:
        return False, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if dl > E:
        tm, w = ang - math.atan2(dy, dx), math.asin(E / dl)
    else:
        tm, w = 0.0, math.pi
    c, sn = (math.cos(tm), math.sin(tm)) if turn else (0.0, 0.0)
    return True, (tm, w, m1x, m1y, e1, e2, c, sn)


@nb.njit(cache=True)
def _world_chords(chord, nchord, sag, s, cell, slack, wc, row):
    """Rule 3: world chords of curve s on a cell, wc[row + k] (N, 5) <- ax, ay, bx, by,
    r of chord k."""
    w, m1x, m1y, e1 = cell[1], cell[2], cell[3], cell[4]
    c, sn = cell[6], cell[7]
    g = sag[s]
    # an arc's chords share end points: the previous chord's end, turned, is reused
    # when it is this one's start (the same inputs give the same values)
    px, py, pd = math.nan, math.nan, 0.0
    for k in range(nchord[s]):
        i = row + k
        if chord[s, k, 0, 0] == px and chord[s, k, 0, 1] == py:
            da = pd
            wc[i, 0], wc[i, 1] = wc[i - 1, 2], wc[i - 1, 3]
        else:
            ax, ay = chord[s, k, 0, 0] - m1x, chord[s, k, 0, 1] - m1y
            da = math.hypot(ax, ay)
            wc[i, 0], wc[i, 1] = c * ax - sn * ay, sn * ax + c * ay
        px, py = chord[s, k, 1, 0], chord[s, k, 1, 1]
        bx, by = px - m1x, py - m1y
        pd = math.hypot(bx, by)
        far = max(da, pd) + g
        wc[i, 2], wc[i, 3] = c * bx - sn * by, sn * bx + c * by
        wc[i, 4] = e1 + w * far + g + slack


@nb.njit(cache=True)
def _chord_discs(chord, nchord):
    """Discs holding each curve's chord end points: (S, 2) centres, (S,) radii."""
    S = nchord.shape[0]
    cen, rad = np.zeros((S, 2)), np.zeros(S)
    for s in range(S):
        lo_x = lo_y = np.inf
        hi_x = hi_y = -np.inf
        for k in range(nchord[s]):
            for e in range(2):
                lo_x, hi_x = min(lo_x, chord[s, k, e, 0]), max(hi_x, chord[s, k, e, 0])
                lo_y, hi_y = min(lo_y, chord[s, k, e, 1]), max(hi_y, chord[s, k, e, 1])
        cen[s, 0], cen[s, 1] = 0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y)
        for k in range(nchord[s]):
            for e in range(2):
                d = math.hypot(chord[s, k, e, 0] - cen[s, 0], chord[s, k, e, 1] - cen[s, 1])
                rad[s] = max(rad[s], d)
    return cen, rad


@nb.njit(cache=True, inline="always")
def _x_reach(cx, cy, rad, g, cell, slack):
    """A bound, without the chords, on the largest x of the discs of rule 3 around the
    world chords of a curve on a cell (:func:`_world_chords`; the chords' end points
    within rad of (cx, cy), their sagitta g).

    An end point A is at world x ``R(tm)(A - m1)_x <= R(tm)(C - m1)_x + rad``, and a
    chord's radius is ``e1 + w far + g + slack`` with ``far <= |C - m1| + rad + g``
    (``|C - m1|`` taken as the larger L1 norm). Rounding in either computation is far
    below the slack the callers compare with."""
    w, m1x, m1y, e1 = cell[1], cell[2], cell[3], cell[4]
    c, sn = cell[6], cell[7]
    dx, dy = cx - m1x, cy - m1y
    far = abs(dx) + abs(dy) + rad + g
    return c * dx - sn * dy + rad + e1 + w * far + g + slack


@nb.njit(cache=True, inline="always")
def _row_span(ax, ay, bx, by, r, Y):
    """x-range on row Y of the points within r of world chord [(ax, ay), (bx, by)];
    lo > hi if none."""
    ylo, yhi = Y - r, Y + r
    if ay == by:
        if ay < ylo or ay > yhi:
            return 1.0, -1.0
        return min(ax, bx) - r, max(ax, bx) + r
    ta, tb = (ylo - ay) / (by - ay), (yhi - ay) / (by - ay)
    lo_t, hi_t = max(0.0, min(ta, tb)), min(1.0, max(ta, tb))
    if lo_t > hi_t:
        return 1.0, -1.0
    x1, x2 = ax + lo_t * (bx - ax), ax + hi_t * (bx - ax)
    return min(x1, x2) - r, max(x1, x2) + r


@nb.njit(cache=True, inline="always")
def _rows(ay, by, r, ly):
    """Rows (j_lo, j_hi) a world chord from y ay to by, radius r, can reach."""
    return int(math.ceil((min(ay, by) - r) / ly)), int(math.floor((max(ay, by) + r) / ly))


@nb.njit(cache=True)
def _spans(wch, off, nchord, used, ly, x_min, first, spans):
    """Rule 3's row spans on a leaf, right of x_min, of the used curves' world chords
    (wch (N, 5), curve s's from row off[s]): rows first[s] .. first[s + 1] - 1 of spans
    (M, 4) <- chord, row, x_lo, x_hi for curve s (chord-major, rows ascending; empty
    spans left out). -> the number of spans, or -1 if spans is too short."""
    n = 0
    for s in range(nchord.shape[0]):
        first[s] = n
        if not used[s]:
            continue
        for c in range(nchord[s]):
            i = off[s] + c
            ax, ay, bx, by, r = wch[i, 0], wch[i, 1], wch[i, 2], wch[i, 3], wch[i, 4]
            j_lo, j_hi = _rows(ay, by, r, ly)
            for j in range(j_lo, j_hi + 1):
                xl, xh = _row_span(ax, ay, bx, by, r, j * ly)
                xl = max(xl, x_min)
                if xh < xl:
                    continue
                if n >= spans.shape[0]:
                    return -1
                spans[n, 0], spans[n, 1], spans[n, 2], spans[n, 3] = c, j, xl, xh
                n += 1
    first[nchord.shape[0]] = n
    return n


@nb.njit(cache=True, inline="always")
def _angle_in(ang, start, phi):
    """Whether direction ang lies in the arc from start over signed sweep phi."""
    u = ((ang - start) * (1.0 if phi > 0 else -1.0)) % (2.0 * math.pi)
    return u <= abs(phi)


@nb.njit(cache=True, inline="always")
def _seg_dist(px, py, ax, ay, bx, by):
    """Distance from (px, py) to the segment [(ax, ay), (bx, by)]."""
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    u = ((px - ax) * dx + (py - ay) * dy) / dd if dd > 0 else 0.0
    u = min(max(u, 0.0), 1.0)
    return math.hypot(px - ax - u * dx, py - ay - u * dy)


@nb.njit(cache=True, inline="always")
def _curve_distance(g, x, y):
    """Distance from (x, y) to curve g (:func:`_geom`)."""
    kind, ax, ay, bx, by, cx, cy, rho, start, phi = g
    if kind == 0:
        return _seg_dist(x, y, ax, ay, bx, by)
    vx, vy = x - cx, y - cy
    dc = math.hypot(vx, vy)
    if dc > 0 and _angle_in(math.atan2(vy, vx), start, phi):
        return abs(dc - rho)
    if dc == 0:
        return rho
    return min(math.hypot(x - ax, y - ay), math.hypot(x - bx, y - by))


@nb.njit(cache=True)
def _third_ok(g3, px, py, cell, slack):
    """Rule 5 on a cell: hole (px, py) may carry a left peg on curve g3 (:func:`_geom`)."""
    w, m1x, m1y, e1 = cell[1], cell[2], cell[3], cell[4]
    c, sn = cell[6], cell[7]
    zx, zy = m1x + c * px + sn * py, m1y - sn * px + c * py
    d = _curve_distance(g3, zx, zy)
    return d <= e1 + w * math.hypot(px, py) + slack


@nb.njit(cache=True, inline="always")
def _chord_of(chord, s, c):
    """Chord c of curve s as (ax, ay, bx, by), for :func:`_rigid_ok`."""
    return chord[s, c, 0, 0], chord[s, c, 0, 1], chord[s, c, 1, 0], chord[s, c, 1, 1]


@nb.njit(cache=True, inline="always")
def _rigid_ok(k3, k4, g34, c, sn, w, ox, oy, slack):
    """Rule 4, the right pair as a rigid pair: chords k3, k4 = (ax, ay, bx, by) of s3
    and s4 (their sagittas' sum g34) may hold pegs whose world centres differ by
    (ox, oy) at some theta within w of tm (c, sn = cos(tm), sin(tm)).

    Pegs q3, q4 (part frame) on the curves' pieces of those chords lie within the
    sagittas g3, g4 of the chord segments, so ``q3 - q4`` lies within ``g3 + g4`` of
    their difference set, the parallelogram ``{A3 + u d3 - A4 - v d4 : u, v in [0, 1]}``;
    and ``q3 - q4 = R(-theta) o`` is within ``w |o|`` of ``R(-tm) o``.
    """
    px, py = c * ox + sn * oy, -sn * ox + c * oy  # R(-tm) o
    v0x, v0y = k3[0] - k4[0], k3[1] - k4[1]
    d3x, d3y = k3[2] - k3[0], k3[3] - k3[1]
    d4x, d4y = k4[2] - k4[0], k4[3] - k4[1]
    bound = g34 + w * math.hypot(ox, oy) + slack
    # inside: p - v0 = u d3 - v d4 with u, v in [0, 1]
    det = -d3x * d4y + d3y * d4x
    if det != 0.0:
        rx, ry = px - v0x, py - v0y
        u = (-rx * d4y + ry * d4x) / det
        v = (d3x * ry - d3y * rx) / det
        if 0.0 <= u <= 1.0 and 0.0 <= v <= 1.0:
            return True
    v1x, v1y = v0x + d3x, v0y + d3y
    v2x, v2y = v1x - d4x, v1y - d4y
    v3x, v3y = v0x - d4x, v0y - d4y
    dist = min(
        min(_seg_dist(px, py, v0x, v0y, v1x, v1y), _seg_dist(px, py, v1x, v1y, v2x, v2y)),
        min(_seg_dist(px, py, v2x, v2y, v3x, v3y), _seg_dist(px, py, v3x, v3y, v0x, v0y)),
    )
    return dist <= bound


@nb.njit(cache=True)
def _offsets(nchord):
    """(S + 1,) each curve's first chord row in a block of all curves' chords."""
    off = np.zeros(nchord.shape[0] + 1, dtype=np.int64)
    for s in range(nchord.shape[0]):
        off[s + 1] = off[s] + nchord[s]
    return off


@nb.njit(cache=True)
def _new_tree(nchord):
    """Scratch of one leaf's sub-cell tree (:func:`_confirm`), N = TREE_NODES nodes of a
    complete 4-ary tree (node n's sub-cells 4n + 1 .. 4n + 4, node 0 the leaf) and
    S = nchord.shape[0] curves, W = nchord.sum(): node (N, 13) the pieces a0, a1, b0, b1,
    the :func:`_cell_of` row and 1.0 if feasible; stamp (N, S + 1) the leaf stamp at
    which a node's world chords of curve s (column s) and its sub-cells (column S) were
    built; wch (N W, 5) the world chords (node n's of curve s from row n W + off[s],
    :func:`_offsets`). Three arrays, as each array argument costs reference counting
    per call."""
    S = nchord.shape[0]
    return (
        np.zeros((TREE_NODES, 13)),
        np.full((TREE_NODES, S + 1), -1, dtype=np.int64),
        np.empty((TREE_NODES * max(1, _offsets(nchord)[S]), 5)),
    )


@nb.njit(cache=True)
def _grow_node(g1, g2, L, ang, slack, n, tnode):
    """The four sub-cells of tree node n (both pieces halved; sub-cell 4n + 1 + 2 i + j
    takes half i of the C1 piece, half j of the C2 piece; curves g1, g2 as
    :func:`_geom`): their pieces, :func:`_cell_of` rows and feasibility."""
    p0, p1, p2, p3 = tnode[n, 0], tnode[n, 1], tnode[n, 2], tnode[n, 3]
    am, bm = 0.5 * (p0 + p1), 0.5 * (p2 + p3)
    m2x0, m2y0, e20 = _disc(g2, p2, bm)
    m2x1, m2y1, e21 = _disc(g2, bm, p3)
    for i in range(2):
        u0, u1 = (p0, am) if i == 0 else (am, p1)
        m1x, m1y, e1 = _disc(g1, u0, u1)
        for j in range(2):
            ch = 4 * n + 1 + 2 * i + j
            tnode[ch, 0], tnode[ch, 1] = u0, u1
            if j == 0:
                tnode[ch, 2], tnode[ch, 3] = p2, bm
                ok, cr = _cell_of(m1x, m1y, e1, m2x0, m2y0, e20, L, ang, slack, True)
            else:
                tnode[ch, 2], tnode[ch, 3] = bm, p3
                ok, cr = _cell_of(m1x, m1y, e1, m2x1, m2y1, e21, L, ang, slack, True)
            tnode[ch, 12] = 1.0 if ok else 0.0
            if ok:
                for q in range(8):
                    tnode[ch, 4 + q] = cr[q]


@nb.njit(cache=True)
def _confirm(chord, nchord, sag, g1, g2, L, ang, slack, which, s3, s4, g3, Y3, Y4, dx, x_min,
             px, py, tree, stamp, off3, off4, W):  # fmt: skip
    """Whether a candidate found on the leaf in tree node 0 (tree from :func:`_new_tree`,
    its pieces set) survives on some chain of sub-cells down to REFINE_DEPTH (which 1:
    Type I pair rule 4, curves s3, s4; 2: Type II third rule 5, curve g3; g1, g2, g3 as
    :func:`_geom`). off3, off4, W: the first chord rows of s3 and s4 and the number of
    chords (:func:`_offsets`; ints, as each array argument costs reference counting).

    The sub-cells and their world chords depend on the leaf only, so they are built on
    first use and kept for every confirmation on the leaf (stamp, unique per leaf). The
    walk is depth first in node order, without a stack (a node's next is its first
    sub-cell if it passes, else its next sibling, or its parent's, ...)."""
    tnode, tstamp, wch = tree
    S = nchord.shape[0]
    o3, o4 = off3, off4
    if tstamp[0, S] != stamp:
        _grow_node(g1, g2, L, ang, slack, 0, tnode)
        tstamp[0, S] = stamp
    n, depth = 1, 1
    while n > 0:
        ok = tnode[n, 12] == 1.0
        if ok:
            cur = (tnode[n, 4], tnode[n, 5], tnode[n, 6], tnode[n, 7], tnode[n, 8],
                   tnode[n, 9], tnode[n, 10], tnode[n, 11])  # fmt: skip
            row = n * W
            if which == 1:
                if tstamp[n, s3] != stamp:
                    _world_chords(chord, nchord, sag, s3, cur, slack, wch, row + o3)
                    tstamp[n, s3] = stamp
                if tstamp[n, s4] != stamp:
                    _world_chords(chord, nchord, sag, s4, cur, slack, wch, row + o4)
                    tstamp[n, s4] = stamp
                # rule 4 on the sub-cell: some chord pair's row spans and rigid pair test
                ok = False
                for c3 in range(nchord[s3]):
                    i = row + o3 + c3
                    x3l, x3h = _row_span(wch[i, 0], wch[i, 1], wch[i, 2], wch[i, 3], wch[i, 4],
                                         Y3)  # fmt: skip
                    x3l = max(x3l, x_min)
                    if x3h < x3l:
                        continue
                    for c4 in range(nchord[s4]):
                        i = row + o4 + c4
                        x4l, x4h = _row_span(wch[i, 0], wch[i, 1], wch[i, 2], wch[i, 3],
                                             wch[i, 4], Y4)  # fmt: skip
                        x4l = max(x4l, x_min)
                        if x4h < x4l:
                            continue
                        if x3l - x4h <= dx <= x3h - x4l and _rigid_ok(
                            _chord_of(chord, s3, c3), _chord_of(chord, s4, c4),
                            sag[s3] + sag[s4], cur[6], cur[7], cur[1], dx, Y3 - Y4, slack,
                        ):  # fmt: skip
                            ok = True
                            break
                    if ok:
                        break
            else:
                ok = _third_ok(g3, px, py, cur, slack)
        if ok:
            if depth >= REFINE_DEPTH:
                return True
            if tstamp[n, S] != stamp:
                _grow_node(g1, g2, L, ang, slack, n, tnode)
                tstamp[n, S] = stamp
            n, depth = 4 * n + 1, depth + 1
            continue
        while n > 0 and n % 4 == 0:  # the last sub-cell of its parent
            n, depth = (n - 1) // 4, depth - 1
        if n > 0:
            n += 1
    return False


@nb.njit(cache=True, inline="always")
def _listed(buf, n, key):
    """Whether key is among buf[:n]."""
    for i in range(n):
        if buf[i] == key:
            return True
    return False


@nb.njit(cache=True)
def _top_pieces(kind, phi, s):
    if kind[s] == 0:
        return 1
    return max(1, int(math.ceil(abs(phi[s]) / TOP_ANGLE)))


@nb.njit(cache=True)
def generate(
    kind: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    centre: np.ndarray,
    rho: np.ndarray,
    start: np.ndarray,
    phi: np.ndarray,
    chord: np.ndarray,
    nchord: np.ndarray,
    sag: np.ndarray,
    s1: int,
    s2: int,
    holes: np.ndarray,
    pairs: np.ndarray,
    thirds: np.ndarray,
    fourths: np.ndarray,
    lx: float,
    ly: float,
    sigma_min: float,
    nx: int,
    ny: int,
    slack: float,
    target: float,
    rmax: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Candidates of one driver pair of curves (rules 2-5 of the module docstring).

    Curves as in :class:`Curves`; holes (K, 2) int second-peg holes; pairs (R, 2) right
    slot pairs; thirds (T,) third left slots, fourths (T, S) bool their right slots;
    target the leaf enclosure error, rmax Rmax. -> type1 (M1,) packed
    (p2, pair, j3, j4, k) and type2 (M2,) packed (p2, third, i3, j3) keys as
    :func:`enumerator.fast._unpack` reads them, each unique.
    """
    n_top1, n_top2 = _top_pieces(kind, phi, s1), _top_pieces(kind, phi, s2)
    g1 = _geom(kind, a, b, centre, rho, start, phi, s1)
    g2 = _geom(kind, a, b, centre, rho, start, phi, s2)
    # rows a0, a1, b0, b1, depth, then the discs (mx, my, e) of the C1 and the C2 piece
    stack = np.empty((MAX_DEPTH + n_top1 * n_top2 + 4, 11))
    in_pair = np.zeros(kind.shape[0], dtype=np.bool_)
    for r in range(pairs.shape[0]):
        in_pair[pairs[r, 0]] = in_pair[pairs[r, 1]] = True
    first = np.empty(kind.shape[0] + 1, dtype=np.int64)
    spans = np.empty((64, 4))
    xmax = np.empty(kind.shape[0])
    xmax4 = np.empty(thirds.shape[0])
    right = in_pair.copy()  # the curves of right pegs
    for r in range(thirds.shape[0]):
        for s in range(kind.shape[0]):
            right[s] = right[s] or fourths[r, s]
    reach = np.zeros(kind.shape[0], dtype=np.bool_)  # right curves that may pass x_min
    spanned = np.zeros(kind.shape[0], dtype=np.bool_)  # ... and are in a pair
    wleaf = np.full(kind.shape[0], -1)  # the leaf whose world chords wch holds, by curve
    cen, rad = _chord_discs(chord, nchord)
    geo3 = [_geom(kind, a, b, centre, rho, start, phi, thirds[r]) for r in range(thirds.shape[0])]
    tree = _new_tree(nchord)
    tnode, off = tree[0], _offsets(nchord)
    wch = np.empty((max(1, off[-1]), 5))  # the leaf's world chords, rows as in the tree
    leaf = 0  # the tree's stamp
    out1 = np.empty(1024, dtype=np.int64)
    out2 = np.empty(1024, dtype=np.int64)
    m1 = 0
    m2 = 0
    seen1 = {np.int64(0)}
    seen2 = {np.int64(0)}
    # keys whose confirmation failed on the current leaf, failed1[:f1], failed2[:f2]
    # (a key comes from every chord that reaches it, and the confirmation depends on
    # the cell and key only); a few a leaf, so a list beats a set emptied per leaf. It
    # only saves work: a key left out when a list is full is confirmed again, alike
    failed1 = np.empty(FAILED_KEPT, dtype=np.int64)
    failed2 = np.empty(FAILED_KEPT, dtype=np.int64)
    f1 = f2 = 0
    K = holes.shape[0]
    for p in range(K):
        hx, hy = holes[p, 0], holes[p, 1]
        px, py = hx * lx, hy * ly
        L, ang = math.hypot(px, py), math.atan2(py, px)
        x_min = max(0.0, px) + sigma_min - slack
        seen1.clear()
        seen2.clear()
        top = 0
        for i in range(n_top1):
            for j in range(n_top2):
                stack[top, 0], stack[top, 1] = i / n_top1, (i + 1) / n_top1
                stack[top, 2], stack[top, 3] = j / n_top2, (j + 1) / n_top2
                stack[top, 4] = 0.0
                stack[top, 5], stack[top, 6], stack[top, 7] = _disc(
                    g1, stack[top, 0], stack[top, 1]
                )
                stack[top, 8], stack[top, 9], stack[top, 10] = _disc(
                    g2, stack[top, 2], stack[top, 3]
                )
                top += 1
        while top > 0:
            top -= 1
            p0, p1, p2, p3 = stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3]
            depth = stack[top, 4]
            ok, cr = _cell_of(stack[top, 5], stack[top, 6], stack[top, 7], stack[top, 8],
                              stack[top, 9], stack[top, 10], L, ang, slack, False)  # fmt: skip
            if not ok:
                continue
            if cr[4] + cr[1] * rmax > target and depth < MAX_DEPTH:
                # halve the larger piece; the other keeps its disc
                for q in range(11):
                    stack[top + 1, q] = stack[top, q]
                if cr[4] >= cr[5]:
                    mid = 0.5 * (p0 + p1)
                    stack[top, 1] = stack[top + 1, 0] = mid
                    stack[top, 5], stack[top, 6], stack[top, 7] = _disc(g1, p0, mid)
                    stack[top + 1, 5], stack[top + 1, 6], stack[top + 1, 7] = _disc(g1, mid, p1)
                else:
                    mid = 0.5 * (p2 + p3)
                    stack[top, 3] = stack[top + 1, 2] = mid
                    stack[top, 8], stack[top, 9], stack[top, 10] = _disc(g2, p2, mid)
                    stack[top + 1, 8], stack[top + 1, 9], stack[top + 1, 10] = _disc(g2, mid, p3)
                stack[top, 4] = stack[top + 1, 4] = depth + 1
                top += 2
                continue
            # a leaf: rules 3-5
            cell = (cr[0], cr[1], cr[2], cr[3], cr[4], cr[5], math.cos(cr[0]), math.sin(cr[0]))
            leaf += 1
            tnode[0, 0], tnode[0, 1], tnode[0, 2], tnode[0, 3] = p0, p1, p2, p3
            f1 = f2 = 0
            # A right curve whose discs stay left of x_min (by the slack, above rounding)
            # has no row span right of it (a span's x_hi is at most its chord's largest
            # x plus its radius), so none of its pairs; as a fourth it fails V7 below
            # at every hole, as -inf does. Its world chords are not needed, and a leaf
            # without a right curve that may pass x_min has no candidate.
            any_right = False
            for s in range(kind.shape[0]):
                xmax[s] = -np.inf
                reach[s] = right[s] and not (
                    _x_reach(cen[s, 0], cen[s, 1], rad[s], sag[s], cell, slack) < x_min - slack
                )
                spanned[s] = reach[s] and in_pair[s]
                if reach[s]:
                    any_right = True
                    _world_chords(chord, nchord, sag, s, cell, slack, wch, off[s])
                    wleaf[s] = leaf
                    for c in range(off[s], off[s] + nchord[s]):
                        xmax[s] = max(xmax[s], max(wch[c, 0], wch[c, 2]) + wch[c, 4])
            if not any_right:
                continue
            for r in range(thirds.shape[0]):
                # V7 for a third peg: the reach of the triple's farthest right slot
                xmax4[r] = -np.inf
                for s in range(kind.shape[0]):
                    if fourths[r, s] and xmax[s] > xmax4[r]:
                        xmax4[r] = xmax[s]
            while _spans(wch, off, nchord, spanned, ly, x_min, first, spans) < 0:
                spans = np.empty((2 * spans.shape[0], 4))
            for r in range(pairs.shape[0]):
                s3, s4 = pairs[r, 0], pairs[r, 1]
                for e3 in range(first[s3], first[s3 + 1]):
                    c3, j3 = int(spans[e3, 0]), int(spans[e3, 1])
                    for e4 in range(first[s4], first[s4 + 1]):
                        c4, j4 = int(spans[e4, 0]), int(spans[e4, 1])
                        if not rows_fit(ny, hy, j3, j4):
                            continue
                        k_lo, k_hi = offset_range(spans[e3, 2], spans[e3, 3], spans[e4, 2],
                                                  spans[e4, 3], lx)  # fmt: skip
                        for k in range(k_lo, k_hi + 1):
                            if not offset_ok(nx, k, s3, s4, j3, j4):
                                continue
                            if not _rigid_ok(
                                _chord_of(chord, s3, c3), _chord_of(chord, s4, c4),
                                sag[s3] + sag[s4], cell[6], cell[7], cell[1], k * lx,
                                (j3 - j4) * ly, slack,
                            ):  # fmt: skip
                                continue
                            key = pair_key(r, j3, j4, k)
                            if key in seen1 or _listed(failed1, f1, key):
                                continue
                            if not _confirm(
                                chord, nchord, sag, g1, g2, L, ang, slack, 1, s3, s4, g1,
                                j3 * ly, j4 * ly, k * lx, x_min, 0.0, 0.0, tree, leaf,
                                off[s3], off[s4], off[-1],
                            ):  # fmt: skip
                                if f1 < FAILED_KEPT:
                                    failed1[f1] = key
                                    f1 += 1
                                continue
                            seen1.add(np.int64(key))
            for r in range(thirds.shape[0]):
                if xmax4[r] < x_min:
                    continue  # V7 fails below at every hole
                s3 = thirds[r]
                g3 = geo3[r]
                if wleaf[s3] != leaf:
                    _world_chords(chord, nchord, sag, s3, cell, slack, wch, off[s3])
                    wleaf[s3] = leaf
                for c3 in range(off[s3], off[s3] + nchord[s3]):
                    rr = wch[c3, 4]
                    i_lo = int(math.ceil((min(wch[c3, 0], wch[c3, 2]) - rr) / lx))
                    i_hi = int(math.floor((max(wch[c3, 0], wch[c3, 2]) + rr) / lx))
                    j_lo, j_hi = _rows(wch[c3, 1], wch[c3, 3], rr, ly)
                    for i3 in range(i_lo, i_hi + 1):
                        if nx > 0 and max(max(0, hx), i3) - min(min(0, hx), i3) + 1 > nx:
                            continue
                        qx = i3 * lx
                        # V7: some right slot must reach sigma_min right of all three
                        if not xmax4[r] >= max(x_min, qx + sigma_min - slack):
                            continue
                        for j3 in range(j_lo, j_hi + 1):
                            if (i3 == 0 and j3 == 0) or (i3 == hx and j3 == hy):
                                continue
                            if ny > 0 and max(max(0, hy), j3) - min(min(0, hy), j3) + 1 > ny:
                                continue
                            qy = j3 * ly
                            # pure and cheap, so asked again from every chord
                            if not _third_ok(g3, qx, qy, cell, slack):
                                continue
                            key = ((r * PACK + (i3 + HALF)) * PACK) + (j3 + HALF)
                            if key in seen2 or _listed(failed2, f2, key):
                                continue
                            if not _confirm(
                                chord, nchord, sag, g1, g2, L, ang, slack, 2, s3, s3, g3, 0.0,
                                0.0, 0.0, 0.0, qx, qy, tree, leaf, off[s3], off[s3], off[-1],
                            ):  # fmt: skip
                                if f2 < FAILED_KEPT:
                                    failed2[f2] = key
                                    f2 += 1
                                continue
                            seen2.add(np.int64(key))
        for found in seen1:
            out1 = grow(out1, m1 + 1)
            out1[m1] = found * K + p
            m1 += 1
        for found in seen2:
            out2 = grow(out2, m2 + 1)
            out2[m2] = found * K + p
            m2 += 1
    return np.sort(out1[:m1]), np.sort(out2[:m2])


@nb.njit(cache=True)
def _y_range_of_angles(cy, r, lo, length):
    """y-range of cy + r sin(beta) for beta in [lo, lo + length]."""
    y1, y2 = cy + r * math.sin(lo), cy + r * math.sin(lo + length)
    ymin, ymax = min(y1, y2), max(y1, y2)
    if ((0.5 * math.pi - lo) % (2.0 * math.pi)) <= length:
        ymax = cy + r
    if ((-0.5 * math.pi - lo) % (2.0 * math.pi)) <= length:
        ymin = cy - r
    return ymin, ymax


@nb.njit(cache=True)
def fourth_rows(
    theta: np.ndarray,
    t: np.ndarray,
    x_left: np.ndarray,
    fourths: np.ndarray,
    kind: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    nrm: np.ndarray,
    centre: np.ndarray,
    rho: np.ndarray,
    start: np.ndarray,
    phi: np.ndarray,
    ly: float,
    sigma_min: float,
    slack: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pose, fourth slot, row) candidates of Type II poses (rule 5, the right peg).

    theta (M,), t (M, 2) poses of three left contacts, x_left (M,) their largest world
    x, fourths (M, S) bool the right slots each pose may take. A line slot needs its
    rotated inward normal to point to the left jaw, and its rows are those of the part
    of its world segment right of x_min; an arc's rows are those of its directions beta
    with ``s cos(beta) >= 0`` and centre x ``+ rho cos(beta) >= x_min``. -> idx, s4, j4
    (K,) each.
    """
    M, S = theta.shape[0], kind.shape[0]
    out_i = np.empty(max(16, 4 * M), dtype=np.int64)
    out_s, out_j = np.empty_like(out_i), np.empty_like(out_i)
    n = 0
    ylo = np.empty(2)
    yhi = np.empty(2)
    for i in range(M):
        c, sn = math.cos(theta[i]), math.sin(theta[i])
        x_min = x_left[i] + sigma_min - slack
        for s4 in range(S):
            if not fourths[i, s4]:
                continue
            nr = 0
            if kind[s4] == 0:
                if c * nrm[s4, 0] - sn * nrm[s4, 1] <= 0.0:
                    continue  # the contact would pull the part away from the left jaw
                ax = c * a[s4, 0] - sn * a[s4, 1] + t[i, 0]
                ay = sn * a[s4, 0] + c * a[s4, 1] + t[i, 1]
                bx = c * b[s4, 0] - sn * b[s4, 1] + t[i, 0]
                by = sn * b[s4, 0] + c * b[s4, 1] + t[i, 1]
                if max(ax, bx) < x_min:
                    continue
                if min(ax, bx) < x_min:  # keep the part right of x_min
                    u = (x_min - ax) / (bx - ax)
                    cy = ay + u * (by - ay)
                    if ax < x_min:
                        ax, ay = x_min, cy
                    else:
                        bx, by = x_min, cy
                ylo[0], yhi[0] = min(ay, by), max(ay, by)
                nr = 1
            else:
                cx = c * centre[s4, 0] - sn * centre[s4, 1] + t[i, 0]
                cy = sn * centre[s4, 0] + c * centre[s4, 1] + t[i, 1]
                r = rho[s4]
                # directions with cos(beta) in [lo_c, hi_c]
                q = (x_min - cx) / r if r > 0 else -1.0
                if phi[s4] > 0:
                    lo_c, hi_c = max(0.0, q), 1.0
                else:
                    lo_c, hi_c = max(-1.0, q), 0.0
                if lo_c > hi_c:
                    continue
                g_hi = math.acos(min(max(lo_c, -1.0), 1.0))
                g_lo = math.acos(min(max(hi_c, -1.0), 1.0))
                # the arc's world directions [lo, lo + |phi|]
                lo = start[s4] + theta[i] + (phi[s4] if phi[s4] < 0 else 0.0)
                length = abs(phi[s4])
                widen = slack / r if r > 0 else math.pi
                for side in range(2):  # beta in [g_lo, g_hi] or [-g_hi, -g_lo]
                    w_lo = (g_lo if side == 0 else -g_hi) - widen
                    w_len = g_hi - g_lo + 2 * widen
                    # intersect two circular intervals: shift the window to start >= lo
                    off = (w_lo - lo) % (2.0 * math.pi)
                    for shift in range(2):
                        s_lo = lo + off - (2.0 * math.pi if shift == 1 else 0.0)
                        i_lo = max(lo, s_lo)
                        i_hi = min(lo + length, s_lo + w_len)
                        if i_lo <= i_hi and nr < 2:
                            y1, y2 = _y_range_of_angles(cy, r, i_lo, i_hi - i_lo)
                            if nr == 1:  # merge: one hull per arc is enough
                                ylo[0], yhi[0] = min(ylo[0], y1), max(yhi[0], y2)
                            else:
                                ylo[0], yhi[0] = y1, y2
                                nr = 1
            for q4 in range(nr):
                j_lo = int(math.ceil((ylo[q4] - slack) / ly))
                j_hi = int(math.floor((yhi[q4] + slack) / ly))
                for j in range(j_lo, j_hi + 1):
                    out_i, out_s = grow(out_i, n + 1), grow(out_s, n + 1)
                    out_j = grow(out_j, n + 1)
                    out_i[n], out_s[n], out_j[n] = i, s4, j
                    n += 1
    return out_i[:n].copy(), out_s[:n].copy(), out_j[:n].copy()
