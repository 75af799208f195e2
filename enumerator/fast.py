"""The fast enumerator: generate and test, after Wallack & Canny, sound by construction.

A *slot* is an accessible edge with a peg radius; a peg on it has its centre on
the slot's offset segment, rigid with the part. Every rule below only discards
candidates that cannot be valid, so the fast enumerator finds exactly what the
reference does; the differential tests check that key for key.

Work items (:func:`work_items`) are *driver pairs* ``(s1, s2)`` of slots whose
normals are not parallel. The pegs on the driver pair sit on the left jaw, the
first in hole (0, 0) (lattice translations change neither key nor validity).

Rules, and why each is sound:

0. Edge quartets (paper 2.5). Four edges whose contacts cannot be in force
   closure wherever they sit on the edges (their normals do not positively span
   the plane, or no balancing combination lets the torque intervals cancel)
   never reach the generator: :mod:`enumerator.quartets` proves the test exact
   up to rounding, which only widens it. A Type II left triple is kept only if
   some fourth slot passes. Work items are built there in one compiled pass.
1. Driver choice. A Type I configuration and its 180-degree image have the same
   canonical key and pose (SPEC 3) and are valid together; the image swaps the
   jaw pairs. So it suffices to enumerate Type I configurations whose left pair
   is at least as far from parallel as the right pair (``|n1 x n2| >= |n3 x n4|``);
   when the left pair is parallel, so is the right and V8 excludes it. For
   Type II the driver is the most non-parallel pair of the three left slots
   (first in a fixed order on ties); if all three are parallel the left forces
   lie on one line and, with one more contact, cannot positively span the plane
   of forces, so V5 fails.
2. Second peg (paper 4.2.1-4.2.2). Pegs 1 and 2 are at a fixed world distance
   ``L = |P|``. With the part-frame chord direction ``psi`` the contacts on the
   two offset segments are affine in (cos psi, sin psi); requiring both contact
   parameters in [0, 1] (widened by a slack) gives a union of arcs of ``psi``,
   and ``theta = angle(P) - psi``. An empty set discards the hole ``P``: no pose
   keeps both contacts. Holes outside the distance annulus of the two segments
   are never generated (plain distance bounds, as in the reference).
3. Swept regions (4.2.3-4.2.6). For theta in that set the pose is determined:
   ``u(theta)`` solves the two driver contacts, and every part point moves as
   ``R(theta) (q + u(theta))``, a trigonometric polynomial of degree 2. The theta
   set is cut into pieces; on each piece the mean-value bound
   ``f(mid) +- max|f'| * halfwidth`` encloses every coordinate (it is an
   inclusion: sound whatever the width; width only sets tightness). A peg on a
   third slot lies on the slot's world segment, so its row is within the bounded
   y-range of the segment's endpoints, and on a row its x lies within both the
   bounded x-range of the endpoints and the enclosure of the offset line's
   crossing ``(h + n.u - N_y Y) / N_x`` (used when ``N_x`` keeps one sign).
   Before the pieces, the same enclosures over a whole arc of the theta set
   decide which slots can reach any row there (and, for slots used only by
   right pegs, reach ``x_min`` below); pairs and thirds of other slots are not
   visited on that arc. An enclosure of a wider interval contains those of its
   pieces, so this only skips work that would find nothing.
4. Right pair offsets (4.2.7). Both right pegs move with the jaw offset, so only
   ``X3 - X4 = k lx`` is fixed; on each piece ``k`` ranges over the integers in
   the enclosure of ``X3 - X4``, computed from the same piece (both pegs see the
   same theta, which is tighter than the paper's whole-range Minkowski
   difference and still an inclusion). Right pegs must also lie at least
   ``sigma_min`` to the right of both left pegs (V7), and bounded plates limit
   row and column spans (V7). A candidate ``(pair, rows, k)`` is then tested
   again on the halves of its piece, down to REFINE_DEPTH halvings: it survives
   only if some sub-interval still admits both pegs on their rows, right of
   ``x_min``, with ``X3 - X4 = k lx``. The sub-intervals cover the piece and each
   test is an inclusion, so a candidate dropped here has no valid pose in the
   piece; one already found on an earlier piece of the same hole is not tested
   again (it is kept).
5. Type II third peg (4.2.8). The third left peg's hole must lie in the swept
   region of its slot (rule 3, absolute columns), and then, on halves of the
   piece as in rule 4, the hole's signed distance from the moving offset line
   must be able to vanish with its contact parameter in [0, 1] (both are
   trigonometric of degree 1 in theta, enclosed by the same bound). After the
   three-contact pose solve, poses whose three left contacts leave their
   segments (by more than the slack) are dropped (V2), and the right peg's row
   must be crossed by that part of the fourth slot's world segment on which the
   right contact could still give force closure and preload (the three signed
   minors that involve it are linear in its contact parameter, and they must
   share the sign of the fourth; a right contact must push towards the left
   jaw, V6 for a single right peg).

6. Arcs (SPEC 9). Rules 0-5 above rest on fixed edge normals and offset segments,
   which an arc does not have. Quartets with an arc slot keep two quartet-level rules
   (:func:`_arc_items`): 6a, normals in one open half-plane cannot close, and 6b, one
   of each pair of 180-degree images; the rest are grouped by driver pair and searched
   with rules 2-5 restated for curves (offset segments and offset arcs alike) in
   :mod:`enumerator.arcsweep`, whose docstring holds their soundness arguments, and
   pose-solved exactly (:func:`enumerator.arcpose.exact_poses`). Line slots come
   first in the slots, so the line path sees exactly the slots it had before.

Every surviving candidate is pose-solved (all roots), passed through a compiled
and deliberately loose V2/V5 test (:mod:`enumerator.prefilter`, which never
drops a candidate the check accepts), and checked against V1-V8 by
:func:`enumerator.validity.check`, exactly as the reference does.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace

import numba as nb
import numpy as np

from enumerator.arcpose import arc_offset, build_system, solve
from enumerator.arcsweep import CELL_FRACTION, Curves, fourth_rows, generate, make_curves, reach
from enumerator.fastpose import solve_type1_fast
from enumerator.kernels import (
    HALF,
    PACK,
    compact,
    grow,
    grow_rows,
    offset_ok,
    offset_range,
    pair_key,
    rows_fit,
    unrotate,
)
from enumerator.keys import Canonical, canonicalise, dedupe
from enumerator.model import Kit, Part
from enumerator.pose import solve_type2_left, type2_offset
from enumerator.prefilter import loose_mask
from enumerator.quartets import build_items, edge_wrenches, edges_ok_kernel
from enumerator.reference import ItemStats, Slots, make_slots
from enumerator.tolerance import TINY
from enumerator.validity import RIGHT_TYPE1, Candidates, check

# Root finder of quartets with an arc (rule 6): enumerator.arcpose's exact poses (norm
# polynomial roots polished on the original equations); the reference samples.
ARC_FINDER = "exact"
PIECE_FRACTION = 0.125  # enclosure error per piece, as a fraction of the hole spacing
MAX_PIECE = 0.025  # rad
REFINE_DEPTH = 2  # halvings of a piece before a candidate is pose-solved


@dataclass(frozen=True)
class WorkItem:
    """One driver pair with the right pairs (Type I) and third slots (Type II) it owns.

    ``arc`` items hold the quartets with an arc slot (rule 6), searched on curves by
    :mod:`enumerator.arcsweep`; their ``fourths`` (T, S) says which right slots each
    third takes (slot indices of the full slots, lines first).
    """

    s1: int
    s2: int
    right_pairs: np.ndarray  # (R, 2) slot pairs for Type I
    thirds: np.ndarray  # (T,) third left slots for Type II
    arc: bool = False
    fourths: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))


def work_items(part: Part, kit: Kit, slots: Slots | None = None) -> list[WorkItem]:
    """The independent work items of one part; their union is the full result.

    Quartets that fail rule 0 (edge-quartet force closure) or the edge-count rule
    of V2 are left out here, so the generator never sees them.
    """
    slots = slots or make_slots(part, kit)
    arc_items = _arc_items(part, slots)
    slots = slots.lines()
    m, tlo, thi = edge_wrenches(part)
    drivers, pairs, pair_off, thirds, third_off = build_items(
        np.ascontiguousarray(slots.edge, dtype=np.int64),
        np.ascontiguousarray(slots.n),
        m,
        tlo,
        thi,
        part.tol.parallel,
        part.tol.search_slack,
        part.tol.sign_rel,
        part.tol.triple_degenerate,
    )
    return [
        WorkItem(
            int(d[0]),
            int(d[1]),
            pairs[pair_off[i] : pair_off[i + 1]],
            thirds[third_off[i] : third_off[i + 1]],
        )
        for i, d in enumerate(drivers)
    ] + arc_items


def normal_ranges(part: Part, slots: Slots) -> tuple[np.ndarray, np.ndarray]:
    """Outward contact normals a slot can have, as ccw angle ranges: start, length (S,).

    A line has one normal (length 0). On an arc (c, R, s) the normal at p is
    ``s (p - c)/R``: its angle runs with p's from the arc's start over |phi|, turned
    by pi on a concave arc (SPEC 9), so the range is the arc's angular range, exact.
    """
    e = slots.edge
    n = part.edge_normal[e]
    start = np.arctan2(n[:, 1], n[:, 0])
    length = np.zeros(len(e))
    phi = part.arc_phi[e]
    for k in np.flatnonzero(slots.arc):
        c = part.arc_centre[e[k]]
        a0 = math.atan2(part.edge_a[e[k], 1] - c[1], part.edge_a[e[k], 0] - c[0])
        lo = a0 if phi[k] > 0 else a0 + math.pi + phi[k]
        start[k], length[k] = lo, abs(phi[k])
    return np.mod(start, 2 * math.pi), length


@nb.njit(cache=True)
def normals_in_half_plane(
    start: np.ndarray, length: np.ndarray, combo: np.ndarray, margin: float
) -> bool:
    """Rule 6a: the normal ranges of a quartet leave a gap wider than pi + margin.

    start, length (S,) the slots' normal ranges (:func:`normal_ranges`), combo (K,)
    slot indices (repeats allowed: a repeated range changes no gap).

    Soundness: then some unit d has ``d . m_k >= sin(margin / 2) > 0`` for every
    contact force ``m_k = -n_k`` the four slots allow, wherever the contacts sit and
    whatever the pose (a rotation turns all normals alike). Cramer's rule gives
    ``sum_k lambda_k w_k = 0`` for the alternating minors of V5; its force rows dotted
    with d give ``sum_k lambda_k (d . m_k) = 0``, impossible when all lambda_k share
    a sign and are non-zero. So V5 fails for every configuration of the quartet.
    """
    two_pi = 2 * math.pi
    K = combo.shape[0]
    for i in range(K):
        if length[combo[i]] >= math.pi:
            return False
    best = 0.0
    for i in range(K):
        si, li = start[combo[i]], length[combo[i]]
        x = si + li  # the gap after range i
        gap = two_pi - li
        for j in range(K):
            sj, lj = start[combo[j]], length[combo[j]]
            if sj == si and lj == li:
                continue  # range i itself (or a copy of it)
            if (x - sj) % two_pi < lj:
                gap = 0.0  # x lies inside range j
            gap = min(gap, (sj - x) % two_pi)
        best = max(best, gap)
    return best > math.pi + margin


def _arc_items(part: Part, slots: Slots) -> list[WorkItem]:
    """Work items of every quartet with an arc slot, grouped by their driver pair.

    Rule 6 (arcs). Rules 0-5 rest on fixed edge normals and on offset segments,
    which an arc does not have; these sound quartet-level rules are kept:

    6a. A quartet whose contact normals all lie in one open half-plane (by the
        margin ``tol.closure_margin``) cannot be in force closure
        (:func:`normals_in_half_plane`); it is not searched.
    6b. Type I quartets are searched with the left pair not after the right pair
        (in the order of slot pairs). The 180-degree turn of a valid configuration
        swaps its jaw pairs and is valid with the same canonical key and pose
        (SPEC 3), as in rule 1; so a configuration whose left pair comes later is
        found as its image, and canonicalisation makes the two one.

    The other quartets are grouped by driver pair (the left pair; for Type II the
    first two left slots, the third in ``thirds`` with the right slots it takes in
    ``fourths``) and searched on curves by :mod:`enumerator.arcsweep` (rules 2-5 for
    curves). Type II left triples of lines take only arc slots as their fourth here;
    line fourths are the line path's.
    """
    S, arc = len(slots), slots.arc
    if not arc.any():
        return []
    start, length = normal_ranges(part, slots)
    quart, left3, masks = arc_quartets(
        np.ascontiguousarray(slots.edge, dtype=np.int64), arc, start, length,
        part.tol.closure_margin,
    )  # fmt: skip
    # both come sorted by their driver pair (a, b)
    qkey, tkey = quart[:, 0] * S + quart[:, 1], left3[:, 0] * S + left3[:, 1]
    drivers = np.union1d(qkey, tkey)
    q0, q1 = np.searchsorted(qkey, drivers, "left"), np.searchsorted(qkey, drivers, "right")
    t0, t1 = np.searchsorted(tkey, drivers, "left"), np.searchsorted(tkey, drivers, "right")
    return [
        WorkItem(
            int(k // S),
            int(k % S),
            quart[q0[i] : q1[i], 2:].copy(),
            left3[t0[i] : t1[i], 2].copy(),
            arc=True,
            fourths=masks[t0[i] : t1[i]],
        )
        for i, k in enumerate(drivers.tolist())
    ]


@nb.njit(cache=True)
def _closes(edge, start, length, margin, combo4, e4, memo) -> bool:
    """V2's edge count and rule 6a for the quartet combo4 (4,) (sorted in place; e4
    (4,) scratch), memoised by its multiset."""
    combo4.sort()
    S = edge.shape[0]
    key = ((combo4[0] * S + combo4[1]) * S + combo4[2]) * S + combo4[3]
    if key in memo:
        return memo[key]
    for k in range(4):
        e4[k] = edge[combo4[k]]
    ok = edges_ok_kernel(e4) and not normals_in_half_plane(start, length, combo4, margin)
    memo[key] = ok
    return ok


@nb.njit(cache=True)
def arc_quartets(
    edge: np.ndarray, arc: np.ndarray, start: np.ndarray, length: np.ndarray, margin: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The slot quartets of :func:`_arc_items` that rules V2 (edge count) and 6a leave.

    edge (S,) int, arc (S,) bool, start, length (S,) normal ranges
    (:func:`normal_ranges`). Slot pairs in lexicographic order (``a <= b``); ->
    quart (Q, 4) Type I ``(left pair, right pair)`` with an arc among the four and the
    right pair not before the left (6b), left3 (T, 3) Type II left triples
    ``a <= b <= c``, masks (T, S) the fourth slots each takes (an arc, or any slot
    when the triple has an arc). Both tests depend on the multiset of slots only.
    """
    S = edge.shape[0]
    P = S * (S + 1) // 2
    pa, pb = np.empty(P, dtype=np.int64), np.empty(P, dtype=np.int64)
    n = 0
    for a in range(S):
        for b in range(a, S):
            pa[n], pb[n] = a, b
            n += 1
    combo4, e4 = np.empty(4, dtype=np.int64), np.empty(4, dtype=np.int64)
    memo = {np.int64(0): True}  # by sorted multiset: several splits share one
    memo.clear()
    quart = np.empty((16, 4), dtype=np.int64)
    nq = 0
    for li in range(P):
        for ri in range(li, P):
            if not (arc[pa[li]] or arc[pb[li]] or arc[pa[ri]] or arc[pb[ri]]):
                continue
            combo4[0], combo4[1], combo4[2], combo4[3] = pa[li], pb[li], pa[ri], pb[ri]
            if not _closes(edge, start, length, margin, combo4, e4, memo):
                continue
            quart = grow_rows(quart, nq + 1)
            quart[nq, 0], quart[nq, 1] = pa[li], pb[li]
            quart[nq, 2], quart[nq, 3] = pa[ri], pb[ri]
            nq += 1
    left3 = np.empty((16, 3), dtype=np.int64)
    masks = np.zeros((16, S), dtype=np.bool_)
    e3 = np.empty(3, dtype=np.int64)
    nt = 0
    for a in range(S):
        for b in range(a, S):
            for c in range(b, S):
                e3[0], e3[1], e3[2] = edge[a], edge[b], edge[c]
                if not edges_ok_kernel(e3):
                    continue
                line_triple = not (arc[a] or arc[b] or arc[c])
                left3, masks = grow_rows(left3, nt + 1), grow_rows(masks, nt + 1)
                hit = False
                for k in range(S):
                    masks[nt, k] = False
                    if line_triple and not arc[k]:
                        continue
                    combo4[0], combo4[1], combo4[2], combo4[3] = a, b, c, k
                    if _closes(edge, start, length, margin, combo4, e4, memo):
                        masks[nt, k] = True
                        hit = True
                if hit:
                    left3[nt, 0], left3[nt, 1], left3[nt, 2] = a, b, c
                    nt += 1
    return quart[:nq].copy(), left3[:nt].copy(), masks[:nt].copy()


# ----------------------------------------------------------------------------- kernels


@nb.njit(cache=True)
def _arc(a: float, b: float, c: float, out: np.ndarray) -> int:
    """psi with a cos + b sin + c >= 0 as intervals in [-pi, pi]; -> count (0..2)."""
    r = math.hypot(a, b)
    if c >= r:
        out[0, 0], out[0, 1] = -math.pi, math.pi
        return 1
    if c < -r:
        return 0
    phi = math.atan2(b, a)
    g = math.acos(-c / r)
    lo, hi = phi - g, phi + g
    if lo < -math.pi:
        out[0, 0], out[0, 1] = lo + 2 * math.pi, math.pi
        out[1, 0], out[1, 1] = -math.pi, hi
        return 2
    if hi > math.pi:
        out[0, 0], out[0, 1] = lo, math.pi
        out[1, 0], out[1, 1] = -math.pi, hi - 2 * math.pi
        return 2
    out[0, 0], out[0, 1] = lo, hi
    return 1


@nb.njit(cache=True)
def _intersect(a: np.ndarray, na: int, b: np.ndarray, nb_: int, out: np.ndarray) -> int:
    n = 0
    for i in range(na):
        for j in range(nb_):
            lo = max(a[i, 0], b[j, 0])
            hi = min(a[i, 1], b[j, 1])
            if lo <= hi:
                out[n, 0], out[n, 1] = lo, hi
                n += 1
    return n


@nb.njit(cache=True)
def _psi_set(
    lam: np.ndarray, mu: np.ndarray, dl: float, dm: float, out: np.ndarray, buf: np.ndarray
) -> int:
    """psi where lam, mu (affine in cos, sin: [k0, kc, ks]) lie in [-dl, 1+dl], [-dm, 1+dm].

    out (16, 2) the intervals; buf (34, 2) scratch. -> number of intervals.
    """
    cur = buf[:16]
    tmp = buf[16:32]
    arc = buf[32:]
    cur[0, 0], cur[0, 1] = -math.pi, math.pi
    n = 1
    for which in range(4):
        if which == 0:
            m = _arc(lam[1], lam[2], lam[0] + dl, arc)
        elif which == 1:
            m = _arc(-lam[1], -lam[2], 1 + dl - lam[0], arc)
        elif which == 2:
            m = _arc(mu[1], mu[2], mu[0] + dm, arc)
        else:
            m = _arc(-mu[1], -mu[2], 1 + dm - mu[0], arc)
        n = _intersect(cur, n, arc, m, tmp)
        for i in range(n):
            cur[i, 0], cur[i, 1] = tmp[i, 0], tmp[i, 1]
        if n == 0:
            return 0
    for i in range(n):
        out[i, 0], out[i, 1] = cur[i, 0], cur[i, 1]
    return n


@nb.njit(cache=True)
def _trig(lo: float, hi: float, tr: np.ndarray) -> None:
    """tr (5,) <- cos m, sin m, cos 2m, sin 2m, h for the interval [m - h, m + h]."""
    m = 0.5 * (lo + hi)
    tr[0], tr[1] = math.cos(m), math.sin(m)
    tr[2] = tr[0] * tr[0] - tr[1] * tr[1]
    tr[3] = 2.0 * tr[0] * tr[1]
    tr[4] = 0.5 * (hi - lo)


@nb.njit(cache=True)
def _enclose(k: np.ndarray, tr: np.ndarray) -> tuple[float, float]:
    """Sound range of k0 + k1 cos + k2 sin + k3 cos2 + k4 sin2 over the interval of tr
    (the mean-value bound; tr from :func:`_trig`)."""
    v = k[0] + k[1] * tr[0] + k[2] * tr[1] + k[3] * tr[2] + k[4] * tr[3]
    lip = abs(k[1]) + abs(k[2]) + 2 * abs(k[3]) + 2 * abs(k[4])
    return v - lip * tr[4], v + lip * tr[4]


@nb.njit(cache=True)
def _moving_point(
    q: np.ndarray, u0: np.ndarray, u1: np.ndarray, u2: np.ndarray, kx: np.ndarray, ky: np.ndarray
) -> None:
    """Trig coefficients of R(theta) (q + u0 + u1 cos + u2 sin) into kx, ky (5,)."""
    v0x, v0y = q[0] + u0[0], q[1] + u0[1]
    kx[0] = 0.5 * (u1[0] - u2[1])
    kx[1] = v0x
    kx[2] = -v0y
    kx[3] = 0.5 * (u1[0] + u2[1])
    kx[4] = 0.5 * (u2[0] - u1[1])
    ky[0] = 0.5 * (u2[0] + u1[1])
    ky[1] = v0y
    ky[2] = v0x
    ky[3] = 0.5 * (u1[1] - u2[0])
    ky[4] = 0.5 * (u1[0] + u2[1])


@nb.njit(cache=True)
def _row_x(
    co: np.ndarray, N: np.ndarray, s: int, Y: float, tr: np.ndarray, slack: float, knum: np.ndarray
) -> tuple[float, float]:
    """Enclosure of the world x where slot s's offset segment crosses row Y, theta in
    the interval of tr (rule 3); empty (lo > hi) when the segment cannot reach the
    row. co (S, 7, 5): per slot the trig coefficients of x_a, y_a, x_b, y_b, of the
    denominator and of the numerator's constant and Y parts of the crossing."""
    c = co[s]
    ya_lo, ya_hi = _enclose(c[1], tr)
    yb_lo, yb_hi = _enclose(c[3], tr)
    if Y < min(ya_lo, yb_lo) - slack or Y > max(ya_hi, yb_hi) + slack:
        return 1.0, -1.0
    xa_lo, xa_hi = _enclose(c[0], tr)
    xb_lo, xb_hi = _enclose(c[2], tr)
    lo_x, hi_x = min(xa_lo, xb_lo) - slack, max(xa_hi, xb_hi) + slack
    d_lo, d_hi = _enclose(c[4], tr)
    if d_lo > 0.0 or d_hi < 0.0:
        for i in range(5):
            knum[i] = c[5, i] + Y * c[6, i]
        q_lo, q_hi = _enclose(knum, tr)
        c1, c2 = q_lo / d_lo, q_lo / d_hi
        c3, c4 = q_hi / d_lo, q_hi / d_hi
        lo_x = max(lo_x, min(min(c1, c2), min(c3, c4)) - slack)
        hi_x = min(hi_x, max(max(c1, c2), max(c3, c4)) + slack)
    return lo_x, hi_x


@nb.njit(cache=True)
def _coefficients(
    A: np.ndarray,
    B: np.ndarray,
    N: np.ndarray,
    H: np.ndarray,
    u0: np.ndarray,
    u1: np.ndarray,
    u2: np.ndarray,
    used: np.ndarray,
    co: np.ndarray,
) -> None:
    """co (S, 7, 5) for :func:`_row_x` at the driver pose u(theta) = u0 + u1 cos + u2 sin."""
    for s in range(A.shape[0]):
        if not used[s]:
            continue
        _moving_point(A[s], u0, u1, u2, co[s, 0], co[s, 1])
        _moving_point(B[s], u0, u1, u2, co[s, 2], co[s, 3])
        ns = N[s]
        co[s, 4, 0], co[s, 4, 1], co[s, 4, 2], co[s, 4, 3], co[s, 4, 4] = (
            0.0, ns[0], -ns[1], 0.0, 0.0
        )  # fmt: skip
        # crossing of the offset line with row Y: x = (h + n.u - N_y Y) / N_x
        co[s, 5, 0] = H[s] + ns[0] * u0[0] + ns[1] * u0[1]
        co[s, 5, 1] = ns[0] * u1[0] + ns[1] * u1[1]
        co[s, 5, 2] = ns[0] * u2[0] + ns[1] * u2[1]
        co[s, 5, 3], co[s, 5, 4] = 0.0, 0.0
        co[s, 6, 0], co[s, 6, 1], co[s, 6, 2], co[s, 6, 3], co[s, 6, 4] = (
            0.0, -ns[1], -ns[0], 0.0, 0.0
        )  # fmt: skip


@nb.njit(cache=True)
def _push_halves(stack: np.ndarray, top: int, a: float, b: float, depth: float) -> int:
    """Push both halves of [a, b] one level deeper onto the bisection stack; -> new top."""
    m = 0.5 * (a + b)
    stack[top, 0], stack[top, 1], stack[top, 2] = a, m, depth + 1
    stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2] = m, b, depth + 1
    return top + 2


@nb.njit(cache=True)
def _refine1(
    co: np.ndarray,
    N: np.ndarray,
    s3: int,
    s4: int,
    y3: float,
    y4: float,
    dx: float,
    x_min: float,
    lo: float,
    hi: float,
    slack: float,
    work: np.ndarray,
    stack: np.ndarray,
) -> bool:
    """Whether some theta in [lo, hi] may put the right pegs on rows y3, y4 of slots
    s3, s4 with X3 - X4 = dx and both right of x_min (rule 4 on halved pieces).

    Every sub-interval test is an inclusion, so a False is a proof of emptiness.
    """
    tr, knum = work[0], work[1]
    stack[0, 0], stack[0, 1], stack[0, 2] = lo, hi, 0.0
    top = 1
    while top > 0:
        top -= 1
        a, b, depth = stack[top, 0], stack[top, 1], stack[top, 2]
        _trig(a, b, tr)
        x3l, x3h = _row_x(co, N, s3, y3, tr, slack, knum)
        x3l = max(x3l, x_min)
        if x3h < x3l:
            continue
        x4l, x4h = _row_x(co, N, s4, y4, tr, slack, knum)
        x4l = max(x4l, x_min)
        if x4h < x4l or x3l - x4h > dx or x3h - x4l < dx:
            continue
        if depth >= REFINE_DEPTH:
            return True
        top = _push_halves(stack, top, a, b, depth)
    return False


@nb.njit(cache=True)
def _refine2(
    A: np.ndarray,
    B: np.ndarray,
    N: np.ndarray,
    H: np.ndarray,
    s: int,
    px: float,
    py: float,
    u0: np.ndarray,
    u1: np.ndarray,
    u2: np.ndarray,
    lo: float,
    hi: float,
    slack: float,
    work: np.ndarray,
    stack: np.ndarray,
) -> bool:
    """Whether the fixed hole (px, py) may lie on slot s's offset segment for some
    theta in [lo, hi] (rule 5 on halved pieces): its signed distance from the
    moving offset line and its contact parameter are trigonometric of degree 1."""
    ns = N[s]
    d0, d1 = B[s, 0] - A[s, 0], B[s, 1] - A[s, 1]
    dd = d0 * d0 + d1 * d1
    du = slack / math.sqrt(dd)
    kg, ku, tr = work[0], work[1], work[2]
    kg[0] = -(H[s] + ns[0] * u0[0] + ns[1] * u0[1])
    kg[1] = ns[0] * px + ns[1] * py - (ns[0] * u1[0] + ns[1] * u1[1])
    kg[2] = ns[0] * py - ns[1] * px - (ns[0] * u2[0] + ns[1] * u2[1])
    ku[0] = -(u0[0] * d0 + u0[1] * d1 + A[s, 0] * d0 + A[s, 1] * d1) / dd
    ku[1] = (px * d0 + py * d1 - (u1[0] * d0 + u1[1] * d1)) / dd
    ku[2] = (py * d0 - px * d1 - (u2[0] * d0 + u2[1] * d1)) / dd
    kg[3], kg[4], ku[3], ku[4] = 0.0, 0.0, 0.0, 0.0
    stack[0, 0], stack[0, 1], stack[0, 2] = lo, hi, 0.0
    top = 1
    while top > 0:
        top -= 1
        a, b, depth = stack[top, 0], stack[top, 1], stack[top, 2]
        _trig(a, b, tr)
        g_lo, g_hi = _enclose(kg, tr)
        if g_lo > slack or g_hi < -slack:
            continue
        w_lo, w_hi = _enclose(ku, tr)
        if w_lo > 1.0 + du or w_hi < -du:
            continue
        if depth >= REFINE_DEPTH:
            return True
        top = _push_halves(stack, top, a, b, depth)
    return False


@nb.njit(cache=True)
def _generate(
    A: np.ndarray,
    B: np.ndarray,
    N: np.ndarray,
    H: np.ndarray,
    s1: int,
    s2: int,
    holes: np.ndarray,
    pairs: np.ndarray,
    thirds: np.ndarray,
    lx: float,
    ly: float,
    sigma_min: float,
    nx: int,
    ny: int,
    slack: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Candidates of one driver pair.

    A, B (S, 2) offset segments, N (S, 2) normals, H (S,) offsets; holes (K, 2)
    int second-peg holes; pairs (R, 2) right slot pairs; thirds (T,) third left
    slots. -> type1 (M1,) packed (p2, pair, j3, j4, k) and type2 (M2,) packed
    (p2, third, i3, j3) keys, each unique.
    """
    S = A.shape[0]
    n1, n2 = N[s1], N[s2]
    det = n1[0] * n2[1] - n1[1] * n2[0]
    d1 = B[s1] - A[s1]
    d2 = B[s2] - A[s2]
    len1, len2 = math.hypot(d1[0], d1[1]), math.hypot(d2[0], d2[1])
    dl, dm = slack / len1, slack / len2
    used = np.zeros(S, dtype=np.bool_)
    as_third = np.zeros(S, dtype=np.bool_)
    for r in range(pairs.shape[0]):
        used[pairs[r, 0]] = True
        used[pairs[r, 1]] = True
    for r in range(thirds.shape[0]):
        used[thirds[r]] = True
        as_third[thirds[r]] = True
    alive = np.zeros(S, dtype=np.bool_)
    arc_pairs = np.empty(pairs.shape[0], dtype=np.int64)
    arc_thirds = np.empty(thirds.shape[0], dtype=np.int64)
    out1 = np.empty(1024, dtype=np.int64)
    out2 = np.empty(1024, dtype=np.int64)
    m1 = 0
    m2 = 0
    psi = np.empty((16, 2))
    psi_buf = np.empty((34, 2))
    seen1 = {np.int64(0)}  # packed candidates already found for the current hole
    seen2 = {np.int64(0)}
    lam = np.empty(3)
    mu = np.empty(3)
    u0, u1, u2 = np.empty(2), np.empty(2), np.empty(2)
    max_rows = 64
    work = np.empty((3, 5))  # scratch rows for the refinements
    co = np.zeros((S, 7, 5))
    tr = np.empty(5)
    stack = np.empty((2 * REFINE_DEPTH + 4, 3))
    row_lo = np.zeros(S, dtype=np.int64)
    row_n = np.zeros(S, dtype=np.int64)
    xlo = np.empty((S, max_rows))
    xhi = np.empty((S, max_rows))
    n1d1 = n2[0] * d1[0] + n2[1] * d1[1]
    for p in range(holes.shape[0]):
        px, py = holes[p, 0] * lx, holes[p, 1] * ly
        L = math.hypot(px, py)
        # rule 2: contact parameters of both driver pegs as functions of psi
        base = H[s2] - (n2[0] * A[s1, 0] + n2[1] * A[s1, 1])
        lam[0] = base / n1d1
        lam[1] = -L * n2[0] / n1d1
        lam[2] = -L * n2[1] / n1d1
        # q2 - A2 = A1 - A2 + lam d1 + L e(psi); mu = (q2 - A2) . d2 / |d2|^2
        dd2 = d2[0] * d2[0] + d2[1] * d2[1]
        off = (A[s1, 0] - A[s2, 0]) * d2[0] + (A[s1, 1] - A[s2, 1]) * d2[1]
        dd = d1[0] * d2[0] + d1[1] * d2[1]
        mu[0] = (off + lam[0] * dd) / dd2
        mu[1] = (lam[1] * dd + L * d2[0]) / dd2
        mu[2] = (lam[2] * dd + L * d2[1]) / dd2
        npsi = _psi_set(lam, mu, dl, dm, psi, psi_buf)
        if npsi == 0:
            continue
        ang = math.atan2(py, px)
        # u(theta) = u0 + u1 cos + u2 sin from n1.u = -h1, n2.u = c (n2.P) + s (n2 x P) - h2
        g1 = -H[s1]
        dp = n2[0] * px + n2[1] * py
        cp = n2[0] * py - n2[1] * px
        u0[0] = (n2[1] * g1 - n1[1] * (-H[s2])) / det
        u0[1] = (-n2[0] * g1 + n1[0] * (-H[s2])) / det
        u1[0] = -n1[1] * dp / det
        u1[1] = n1[0] * dp / det
        u2[0] = -n1[1] * cp / det
        u2[1] = n1[0] * cp / det
        max_left = max(0.0, px)
        _coefficients(A, B, N, H, u0, u1, u2, used, co)
        start1, start2 = m1, m2
        seen1.clear()
        seen2.clear()
        for iv in range(npsi):
            t_lo = ang - psi[iv, 1]
            t_hi = ang - psi[iv, 0]
            # piece width from the largest Lipschitz constant of the used slots
            lip = TINY
            for s in range(S):
                if not used[s]:
                    continue
                for q in range(4):
                    c = co[s, q]
                    lip = max(lip, abs(c[1]) + abs(c[2]) + 2 * abs(c[3]) + 2 * abs(c[4]))
            width = min(MAX_PIECE, 2 * PIECE_FRACTION * min(lx, ly) / lip)
            npieces = max(1, int(math.ceil((t_hi - t_lo) / width)))
            # rule 3 on the whole arc first: the slots that can reach a row at all
            # (and, as right pegs, lie right of x_min), and the pairs and thirds of those
            _trig(t_lo, t_hi, tr)
            x_min = max_left + sigma_min - slack
            for s in range(S):
                alive[s] = False
                if not used[s]:
                    continue
                ya_lo, ya_hi = _enclose(co[s, 1], tr)
                yb_lo, yb_hi = _enclose(co[s, 3], tr)
                if math.floor((max(ya_hi, yb_hi) + slack) / ly) < math.ceil(
                    (min(ya_lo, yb_lo) - slack) / ly
                ):
                    continue
                if not as_third[s]:
                    xa_lo, xa_hi = _enclose(co[s, 0], tr)
                    xb_lo, xb_hi = _enclose(co[s, 2], tr)
                    if max(xa_hi, xb_hi) + slack < x_min:
                        continue
                alive[s] = True
            n_ap = 0
            for r in range(pairs.shape[0]):
                if alive[pairs[r, 0]] and alive[pairs[r, 1]]:
                    arc_pairs[n_ap] = r
                    n_ap += 1
            n_at = 0
            for r in range(thirds.shape[0]):
                if alive[thirds[r]]:
                    arc_thirds[n_at] = r
                    n_at += 1
            if n_ap == 0 and n_at == 0:
                continue
            for pc in range(npieces):
                a = t_lo + (t_hi - t_lo) * pc / npieces
                b = t_lo + (t_hi - t_lo) * (pc + 1) / npieces
                _trig(a, b, tr)
                # rule 3: rows and x ranges swept by each live slot on this piece
                for s in range(S):
                    row_n[s] = 0
                    if not alive[s]:
                        continue
                    ya_lo, ya_hi = _enclose(co[s, 1], tr)
                    yb_lo, yb_hi = _enclose(co[s, 3], tr)
                    j_lo = int(math.ceil((min(ya_lo, yb_lo) - slack) / ly))
                    j_hi = int(math.floor((max(ya_hi, yb_hi) + slack) / ly))
                    if j_hi < j_lo:
                        continue
                    if j_hi - j_lo + 1 > max_rows:
                        j_hi = j_lo + max_rows - 1  # pragma: no cover - absurd sizes
                    row_lo[s] = j_lo
                    row_n[s] = j_hi - j_lo + 1
                    # as _row_x, with the row-independent enclosures hoisted
                    c = co[s]
                    xa_lo, xa_hi = _enclose(c[0], tr)
                    xb_lo, xb_hi = _enclose(c[2], tr)
                    ex_lo, ex_hi = min(xa_lo, xb_lo) - slack, max(xa_hi, xb_hi) + slack
                    d_lo, d_hi = _enclose(c[4], tr)
                    crossing = d_lo > 0.0 or d_hi < 0.0
                    if crossing:
                        v5 = c[5, 0] + c[5, 1] * tr[0] + c[5, 2] * tr[1]
                        v6 = c[6, 0] + c[6, 1] * tr[0] + c[6, 2] * tr[1]
                    for r in range(row_n[s]):
                        Y = (j_lo + r) * ly
                        lo_x, hi_x = ex_lo, ex_hi
                        if crossing:
                            # numerator c5 + Y c6 has no second harmonic (see _coefficients)
                            v = v5 + Y * v6
                            lip = abs(c[5, 1] + Y * c[6, 1]) + abs(c[5, 2] + Y * c[6, 2])
                            q_lo, q_hi = v - lip * tr[4], v + lip * tr[4]
                            c1, c2 = q_lo / d_lo, q_lo / d_hi
                            c3, c4 = q_hi / d_lo, q_hi / d_hi
                            lo_x = max(lo_x, min(min(c1, c2), min(c3, c4)) - slack)
                            hi_x = min(hi_x, max(max(c1, c2), max(c3, c4)) + slack)
                        xlo[s, r], xhi[s, r] = lo_x, hi_x
                # rule 4: Type I right pairs
                for ap in range(n_ap):
                    r = arc_pairs[ap]
                    s3, s4 = pairs[r, 0], pairs[r, 1]
                    for r3 in range(row_n[s3]):
                        j3 = row_lo[s3] + r3
                        x3l = max(xlo[s3, r3], max_left + sigma_min - slack)
                        x3h = xhi[s3, r3]
                        if x3h < x3l:
                            continue
                        for r4 in range(row_n[s4]):
                            j4 = row_lo[s4] + r4
                            if not rows_fit(ny, holes[p, 1], j3, j4):
                                continue
                            x4l = max(xlo[s4, r4], max_left + sigma_min - slack)
                            x4h = xhi[s4, r4]
                            if x4h < x4l:
                                continue
                            k_lo, k_hi = offset_range(x3l, x3h, x4l, x4h, lx)
                            for k in range(k_lo, k_hi + 1):
                                if not offset_ok(nx, k, s3, s4, j3, j4):
                                    continue
                                key = pair_key(r, j3, j4, k)
                                if key in seen1:
                                    continue  # found on an earlier piece of this hole
                                if not _refine1(
                                    co, N, s3, s4, j3 * ly, j4 * ly, k * lx,
                                    max_left + sigma_min - slack, a, b, slack, work, stack,
                                ):  # fmt: skip
                                    continue
                                seen1.add(np.int64(key))
                                out1 = grow(out1, m1 + 1)
                                out1[m1] = key
                                m1 += 1
                # rule 5: Type II third left peg, absolute columns
                for at in range(n_at):
                    r = arc_thirds[at]
                    s3 = thirds[r]
                    for r3 in range(row_n[s3]):
                        j3 = row_lo[s3] + r3
                        i_lo = int(math.ceil(xlo[s3, r3] / lx))
                        i_hi = int(math.floor(xhi[s3, r3] / lx))
                        for i3 in range(i_lo, i_hi + 1):
                            if (i3 == 0 and j3 == 0) or (i3 == holes[p, 0] and j3 == holes[p, 1]):
                                continue
                            key = ((r * PACK + (i3 + HALF)) * PACK) + (j3 + HALF)
                            if key in seen2:
                                continue
                            if not _refine2(
                                A, B, N, H, s3, i3 * lx, j3 * ly, u0, u1, u2, a, b, slack,
                                work, stack,
                            ):  # fmt: skip
                                continue
                            seen2.add(key)
                            out2 = grow(out2, m2 + 1)
                            out2[m2] = key
                            m2 += 1
        # tag with the hole index and drop repeats from overlapping pieces
        m1 = compact(out1, start1, m1)
        m2 = compact(out2, start2, m2)
        for i in range(start1, m1):
            out1[i] = out1[i] * holes.shape[0] + p
        for i in range(start2, m2):
            out2[i] = out2[i] * holes.shape[0] + p
    return out1[:m1].copy(), out2[:m2].copy()


# ----------------------------------------------------------------------------- driver


@nb.njit(cache=True)
def _annulus_holes(lx: float, ly: float, rmin: float, rmax: float, nx: int, ny: int) -> np.ndarray:
    """Holes (i, j) != (0, 0) with rmin <= |(i lx, j ly)| <= rmax, inside bounded
    plates when nx, ny > 0, in the order of lattice_points_in_annulus; -> (K, 2)."""
    if rmax < 0 or rmax < rmin:
        return np.zeros((0, 2), dtype=np.int64)
    ni, nj = int(math.floor(rmax / lx)), int(math.floor(rmax / ly))
    out = np.empty(((2 * ni + 1) * (2 * nj + 1), 2), dtype=np.int64)
    n = 0
    for i in range(-ni, ni + 1):
        for j in range(-nj, nj + 1):
            if i == 0 and j == 0:
                continue
            if nx > 0 and (abs(i) + 1 > nx or abs(j) + 1 > ny):
                continue
            d = math.hypot(i * lx, j * ly)
            if rmin <= d <= rmax:
                out[n, 0], out[n, 1] = i, j
                n += 1
    return out[:n].copy()


def _second_holes(kit: Kit, slots: Slots, s1: int, s2: int) -> np.ndarray:
    bounded = kit.nx is not None and kit.ny is not None
    return _annulus_holes(
        kit.lx,
        kit.ly,
        float(slots.dmin[s1, s2]),
        float(slots.dmax[s1, s2]),
        (kit.nx or 0) if bounded else 0,
        (kit.ny or 0) if bounded else 0,
    )


BATCH = 20_000  # pending candidates that trigger a pose solve and check


def run_items(
    part: Part,
    kit: Kit,
    items: Iterable[WorkItem],
    slots: Slots | None = None,
    stats: ItemStats | None = None,
) -> Iterator[Candidates]:
    """Valid (not yet canonical) configurations of ``items``, in batches.

    Candidates of several items are pose-solved and checked together, so items
    that yield few candidates cost little more than their generation; at most
    about BATCH candidates are held at once.
    """
    full = slots or make_slots(part, kit)
    lines = full.lines()
    # the compiled generator wants contiguous arrays: made once, not per item
    slots = replace(
        lines, **{k: np.ascontiguousarray(getattr(lines, k)) for k in ("a", "b", "n", "h")}
    )
    pend1: list[tuple[np.ndarray, np.ndarray]] = []
    pend2: list[tuple[np.ndarray, np.ndarray]] = []
    arc1: list[tuple[np.ndarray, np.ndarray]] = []
    arc2: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    curves: Curves | None = None
    size = 0
    for item in items:
        if item.arc:
            if curves is None:
                curves = make_curves(full, part.arc_phi[full.edge], min(kit.lx, kit.ly))
            size += _arc_candidates(part, kit, full, curves, item, arc1, arc2)
        else:
            size += _line_candidates(part, kit, slots, item, pend1, pend2)
        if size >= BATCH:
            yield _flush(part, kit, slots, pend1, pend2, stats)
            if curves is not None:
                yield _flush_arcs(part, kit, full, curves, arc1, arc2, stats)
            pend1, pend2, arc1, arc2, size = [], [], [], [], 0
    if size:
        yield _flush(part, kit, slots, pend1, pend2, stats)
        if curves is not None:
            yield _flush_arcs(part, kit, full, curves, arc1, arc2, stats)


def _line_candidates(
    part: Part,
    kit: Kit,
    slots: Slots,
    item: WorkItem,
    pend1: list[tuple[np.ndarray, np.ndarray]],
    pend2: list[tuple[np.ndarray, np.ndarray]],
) -> int:
    """Rules 2-5 on a line item: append its decoded candidates; -> how many."""
    holes = _second_holes(kit, slots, item.s1, item.s2)
    if not len(holes):
        return 0
    k1, k2 = _generate(
        slots.a, slots.b, slots.n, slots.h, item.s1, item.s2, holes, item.right_pairs, item.thirds,
        kit.lx, kit.ly, kit.sigma_min, kit.nx or 0, kit.ny or 0, part.tol.search_slack,
    )  # fmt: skip
    if len(k1):
        pend1.append(_decode1(item, holes, k1))
    if len(k2):
        pend2.append(_decode2(item, holes, k2))
    return len(k1) + len(k2)


def _arc_candidates(
    part: Part,
    kit: Kit,
    slots: Slots,
    curves: Curves,
    item: WorkItem,
    arc1: list[tuple[np.ndarray, np.ndarray]],
    arc2: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> int:
    """Rules 2-5 on curves (:mod:`enumerator.arcsweep`) for an item of any slots
    (``slots`` the full slots): append its decoded candidates; -> how many."""
    holes = _second_holes(kit, slots, item.s1, item.s2)
    if not len(holes):
        return 0
    used = np.unique(np.concatenate([[item.s1, item.s2], item.right_pairs.ravel(), item.thirds]))
    spacing = min(kit.lx, kit.ly)
    k1, k2 = generate(
        curves.kind, curves.a, curves.b, curves.centre, curves.rho, curves.start, curves.phi,
        curves.chord, curves.nchord, curves.sag, item.s1, item.s2, holes,
        np.ascontiguousarray(item.right_pairs), np.ascontiguousarray(item.thirds),
        item.fourths, kit.lx, kit.ly, kit.sigma_min, kit.nx or 0, kit.ny or 0,
        part.tol.search_slack, CELL_FRACTION * spacing, reach(curves, used),
    )  # fmt: skip
    if len(k1):
        arc1.append(_decode1(item, holes, k1))
    if len(k2):
        left, hole3 = _decode2(item, holes, k2)
        third = _unpack(k2, len(holes), 2)[1]
        arc2.append((left, hole3, item.fourths[third]))
    return len(k1) + len(k2)


def _unpack(
    packed: np.ndarray, n_holes: int, n_fields: int
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Keys packed by _generate, ``((r * PACK + f1) * PACK + ... + fn) * n_holes + p``
    with each field offset by HALF -> p, r and [f1, ..., fn]."""
    p = packed % n_holes
    rest = packed // n_holes
    fields = []
    for _ in range(n_fields):
        fields.append(rest % PACK - HALF)
        rest //= PACK
    return p, rest, fields[::-1]


def _decode1(item: WorkItem, holes: np.ndarray, k1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Packed Type I keys -> slot combos (M, 4) and holes (M, 4, 2)."""
    p, r, (j3, j4, k) = _unpack(k1, len(holes), 3)
    combo = np.empty((len(k1), 4), dtype=np.int64)
    combo[:, 0] = item.s1
    combo[:, 1] = item.s2
    combo[:, 2:] = item.right_pairs[r]
    hole = np.zeros((len(k1), 4, 2), dtype=np.int64)
    hole[:, 1] = holes[p]
    hole[:, 2, 1] = j3
    hole[:, 3, 0] = -k
    hole[:, 3, 1] = j4
    return combo, hole


def _decode2(item: WorkItem, holes: np.ndarray, k2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Packed Type II keys -> left slot triples (M, 3) and holes (M, 3, 2)."""
    p, r, (i3, j3) = _unpack(k2, len(holes), 2)
    left = np.empty((len(k2), 3), dtype=np.int64)
    left[:, 0] = item.s1
    left[:, 1] = item.s2
    left[:, 2] = item.thirds[r]
    hole3 = np.zeros((len(k2), 3, 2), dtype=np.int64)
    hole3[:, 1] = holes[p]
    hole3[:, 2, 0] = i3
    hole3[:, 2, 1] = j3
    return left, hole3


def _flush(
    part: Part,
    kit: Kit,
    slots: Slots,
    pend1: list[tuple[np.ndarray, np.ndarray]],
    pend2: list[tuple[np.ndarray, np.ndarray]],
    stats: ItemStats | None,
) -> Candidates:
    out = []
    if pend1:
        combo = np.concatenate([c for c, _ in pend1])
        hole = np.concatenate([h for _, h in pend1])
        cand = _solve1(part, kit, slots, combo, hole)
        if stats is not None:
            stats.candidates += len(combo)
        out.append(_checked(part, kit, cand))
    if pend2:
        left = np.concatenate([c for c, _ in pend2])
        hole3 = np.concatenate([h for _, h in pend2])
        for cand, n in _type2(part, kit, slots, left, hole3):
            if stats is not None:
                stats.candidates += n
            out.append(_checked(part, kit, cand))
    return Candidates.concat(out)


def _flush_arcs(
    part: Part,
    kit: Kit,
    slots: Slots,
    curves: Curves,
    arc1: list[tuple[np.ndarray, np.ndarray]],
    arc2: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    stats: ItemStats | None,
) -> Candidates:
    """Pose-solve and check the candidates of curve items (``slots`` the full slots)."""
    found = []
    if arc1:
        combo = np.concatenate([c for c, _ in arc1])
        hole = np.concatenate([h for _, h in arc1])
        if stats is not None:
            stats.candidates += len(combo)
        found.append(_solve1_curves(part, kit, slots, combo, hole))
    if arc2:
        left = np.concatenate([c for c, _, _ in arc2])
        hole3 = np.concatenate([h for _, h, _ in arc2])
        fourths = np.concatenate([f for _, _, f in arc2])
        for cand, n in _type2_curves(part, kit, slots, curves, left, hole3, fourths):
            if stats is not None:
                stats.candidates += n
            found.append(cand)
    # one check for both types: its cost on a few poses is mostly per call
    cand = Candidates.concat(found)
    return cand.take(np.flatnonzero(check(part, kit, cand)))


def _solve1_curves(
    part: Part, kit: Kit, slots: Slots, combo: np.ndarray, hole: np.ndarray
) -> Candidates:
    """Every pose of Type I candidates (M, 4) of any slots in holes (M, 4, 2): quartets
    with an arc by the exact arc solver, the others by the line solver."""
    has_arc = slots.arc[combo].any(axis=1)
    found = []
    if not has_arc.all():
        found.append(_solve1(part, kit, slots, combo[~has_arc], hole[~has_arc]))
    if has_arc.any():
        c, h = combo[has_arc], hole[has_arc]
        sy = build_system(
            1, slots.arc[c], slots.n[c], slots.h[c], slots.centre[c], slots.rho[c],
            h * np.array([kit.lx, kit.ly]),
        )  # fmt: skip
        rows, theta, t, s = solve(sy, ARC_FINDER, part.tol)
        found.append(
            Candidates(
                kind=np.ones(len(rows), dtype=np.int8),
                edge=slots.edge[c[rows]],
                radius=slots.radius[c[rows]],
                hole=h[rows],
                theta=theta,
                t=t,
                s=s,
            )
        )
    return Candidates.concat(found)


def _on_curves(
    slots: Slots, curves: Curves, sl: np.ndarray, cw: np.ndarray, theta: np.ndarray,
    t: np.ndarray, slack: float,
) -> np.ndarray:  # fmt: skip
    """Whether peg centres cw (M, P, 2) (world) of slots sl (M, P) lie on their curves'
    ranges at poses theta (M,), t (M, 2), loosely (by ``slack``); -> (M,) bool."""
    cos, sin = np.cos(theta)[:, None], np.sin(theta)[:, None]
    cp = unrotate(cw - t[:, None, :], cos, sin)
    d = slots.b[sl] - slots.a[sl]
    ln = np.linalg.norm(d, axis=-1)
    along = np.einsum("mkj,mkj->mk", cp - slots.a[sl], d) / ln
    on_line = (along >= -slack) & (along <= ln + slack)
    v = cp - curves.centre[sl]
    phi = curves.phi[sl]
    u = np.mod((np.arctan2(v[..., 1], v[..., 0]) - curves.start[sl]) * np.sign(phi), 2 * np.pi)
    wide = slack / np.where(curves.rho[sl] > 0, curves.rho[sl], 1.0)
    on_arc = (u <= np.abs(phi) + wide) | (u >= 2 * np.pi - wide)
    return np.where(slots.arc[sl], on_arc, on_line).all(axis=1)


def _type2_curves(
    part: Part,
    kit: Kit,
    slots: Slots,
    curves: Curves,
    left: np.ndarray,
    hole3: np.ndarray,
    fourths: np.ndarray,
) -> Iterator[tuple[Candidates, int]]:
    """Type II candidates of curve items: left triples (M, 3) in holes (M, 3, 2), each
    with its right slots fourths (M, S); the pose of the three left contacts (exact
    arc solver when one is an arc), then the fourth curve's rows at that pose."""
    scale = np.array([kit.lx, kit.ly])
    has_arc = slots.arc[left].any(axis=1)
    idx, theta, t = [], [], []
    li = np.flatnonzero(~has_arc)
    if len(li):
        th, tt, ok = solve_type2_left(
            slots.n[left[li]], slots.h[left[li]], hole3[li] * scale, part.tol
        )
        r, c = np.nonzero(ok)
        idx.append(li[r])
        theta.append(th[r, c])
        t.append(tt[r, c])
    ai = np.flatnonzero(has_arc)
    if len(ai):
        sl = left[ai]
        sy = build_system(
            2, slots.arc[sl], slots.n[sl], slots.h[sl], slots.centre[sl], slots.rho[sl],
            hole3[ai] * scale,
        )  # fmt: skip
        rows, th, tt, _ = solve(sy, ARC_FINDER, part.tol)
        idx.append(ai[rows])
        theta.append(th)
        t.append(tt)
    pose = np.concatenate(idx)
    th, tt = np.concatenate(theta), np.concatenate(t).reshape(-1, 2)
    slack = part.tol.search_slack
    on = _on_curves(slots, curves, left[pose], hole3[pose] * scale, th, tt, slack)
    pose, th, tt = pose[on], th[on], tt[on]
    if not len(pose):
        return
    i4, s4, j4 = fourth_rows(
        np.ascontiguousarray(th), np.ascontiguousarray(tt),
        np.ascontiguousarray(hole3[pose, :, 0].max(axis=1) * kit.lx),
        np.ascontiguousarray(fourths[pose]), curves.kind, curves.a, curves.b, curves.nrm,
        curves.centre, curves.rho, curves.start, curves.phi, kit.ly, kit.sigma_min, slack,
    )  # fmt: skip
    hh = np.zeros((len(i4), 4, 2), dtype=np.int64)
    hh[:, :3] = hole3[pose[i4]]
    hh[:, 3, 1] = j4
    if kit.ny is not None:
        keep = np.ptp(hh[..., 1], axis=1) + 1 <= kit.ny
        i4, s4, hh = i4[keep], s4[keep], hh[keep]
    n4 = len(i4)
    if not n4:
        return
    combo = np.column_stack([left[pose[i4]], s4])
    th4, tt4 = th[i4], tt[i4]
    arc4 = slots.arc[s4]
    s = np.zeros((n4, 2))
    ok = np.zeros((n4, 2), dtype=bool)
    lin = np.flatnonzero(~arc4)
    s[lin, 0], ok[lin, 0] = type2_offset(
        slots.n[s4[lin]], slots.h[s4[lin]], hh[lin, 3] * scale, th4[lin], tt4[lin], part.tol
    )
    arc = np.flatnonzero(arc4)
    s[arc], ok[arc] = arc_offset(
        slots.centre[s4[arc]], slots.rho[s4[arc]], hh[arc, 3] * scale, th4[arc], tt4[arc]
    )
    r, k = np.nonzero(ok)
    yield (
        Candidates(
            kind=np.full(len(r), 2, dtype=np.int8),
            edge=slots.edge[combo[r]],
            radius=slots.radius[combo[r]],
            hole=hh[r],
            theta=th4[r],
            t=tt4[r],
            s=s[r, k],
        ),
        n4,
    )


def _checked(part: Part, kit: Kit, cand: Candidates) -> Candidates:
    """The candidates that pass V1-V8; the loose compiled pass only saves work."""
    cand = cand.take(np.flatnonzero(loose_mask(part, kit, cand)))
    return cand.take(np.flatnonzero(check(part, kit, cand)))


def _solve1(part: Part, kit: Kit, slots: Slots, combo: np.ndarray, hole: np.ndarray) -> Candidates:
    n = slots.n[combo]
    h = slots.h[combo]
    c0 = hole * np.array([kit.lx, kit.ly])
    theta, t, s, ok = solve_type1_fast(n, h, c0, RIGHT_TYPE1.astype(float), part.tol)
    rows, cols = np.nonzero(ok)
    return Candidates(
        kind=np.ones(len(rows), dtype=np.int8),
        edge=slots.edge[combo[rows]],
        radius=slots.radius[combo[rows]],
        hole=hole[rows],
        theta=theta[rows, cols],
        t=t[rows, cols],
        s=s[rows, cols],
    )


def _type2(
    part: Part,
    kit: Kit,
    slots: Slots,
    left: np.ndarray,
    hole3: np.ndarray,
) -> Iterator[tuple[Candidates, int]]:
    """Type II candidates from left triples (M, 3) in holes (M, 3, 2): the pose of
    the three left contacts, then every fourth slot's rows at that pose."""
    scale = np.array([kit.lx, kit.ly])
    theta, t, ok = solve_type2_left(slots.n[left], slots.h[left], hole3 * scale, part.tol)
    rows, cols = np.nonzero(ok)
    if not len(rows):
        return
    left, hole3 = left[rows], hole3[rows]
    theta, t = theta[rows, cols], t[rows, cols]
    cos, sin = np.cos(theta), np.sin(theta)
    # the three left contacts must sit on their segments (V2, loosely)
    cp = unrotate(hole3 * scale - t[:, None, :], cos[:, None], sin[:, None])
    d = slots.b[left] - slots.a[left]
    ln = np.linalg.norm(d, axis=-1)
    along = np.einsum("mkj,mkj->mk", cp - slots.a[left], d) / ln
    slack = part.tol.search_slack
    on = ((along >= -slack) & (along <= ln + slack)).all(axis=1)
    left, hole3, theta, t, cos, sin = left[on], hole3[on], theta[on], t[on], cos[on], sin[on]
    if not len(left):
        return
    # rule 5 and the closure/preload range of the fourth contact, every (pose, slot)
    e = slots.edge
    idx, s4, j4 = _fourth_candidates(
        np.ascontiguousarray(theta), np.ascontiguousarray(t), np.ascontiguousarray(left),
        np.ascontiguousarray(hole3 * scale), np.ascontiguousarray(e, dtype=np.int64),
        np.ascontiguousarray(slots.radius), np.ascontiguousarray(slots.n),
        np.ascontiguousarray(slots.a), np.ascontiguousarray(slots.b),
        np.ascontiguousarray(part.edge_a), np.ascontiguousarray(part.edge_b),
        np.ascontiguousarray(part.edge_normal), np.ascontiguousarray(part.centroid, dtype=float),
        kit.ly, part.tol.search_slack, part.tol.range_margin,
    )  # fmt: skip
    if not len(idx):
        return
    hh = np.zeros((len(idx), 4, 2), dtype=np.int64)
    hh[:, :3] = hole3[idx]
    hh[:, 3, 1] = j4
    if kit.ny is not None:
        keep = np.ptp(hh[..., 1], axis=1) + 1 <= kit.ny
        idx, s4, hh = idx[keep], s4[keep], hh[keep]
    n4 = len(idx)
    if not n4:
        return
    s, ok4 = type2_offset(slots.n[s4], slots.h[s4], hh[:, 3] * scale, theta[idx], t[idx], part.tol)
    combo = np.column_stack([left[idx], s4])[ok4]
    yield (
        Candidates(
            kind=np.full(len(combo), 2, dtype=np.int8),
            edge=slots.edge[combo],
            radius=slots.radius[combo],
            hole=hh[ok4],
            theta=theta[idx][ok4],
            t=t[idx][ok4],
            s=s[ok4],
        ),
        n4,
    )


@nb.njit(cache=True)
def _fourth_candidates(
    theta: np.ndarray,
    t: np.ndarray,
    left: np.ndarray,
    cw: np.ndarray,
    slot_edge: np.ndarray,
    radius: np.ndarray,
    n: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    ea: np.ndarray,
    eb: np.ndarray,
    en: np.ndarray,
    o: np.ndarray,
    ly: float,
    slack: float,
    margin: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pose, fourth slot, row) candidates of Type II poses (rule 5).

    theta (M,), t (M, 2) poses of three left contacts on slots left (M, 3) with
    world centres cw (M, 3, 2). For each slot the right contact's parameter must
    lie where closure and preload are possible, widened by ``margin`` (the tests hold a
    numpy statement of the same rule and check the two equal); the rows crossed by
    that part of the slot's world segment are the candidates. -> idx, s4, j4 (K,) each.
    """
    M, S = theta.shape[0], slot_edge.shape[0]
    out_i = np.empty(max(16, 4 * M), dtype=np.int64)
    out_s, out_j = np.empty_like(out_i), np.empty_like(out_i)
    k = 0
    w = np.empty((3, 3))
    for i in range(M):
        c, sn = math.cos(theta[i]), math.sin(theta[i])
        for q in range(3):
            sl = left[i, q]
            x, y = cw[i, q, 0] - t[i, 0], cw[i, q, 1] - t[i, 1]
            px = c * x + sn * y - radius[sl] * n[sl, 0]
            py = -sn * x + c * y - radius[sl] * n[sl, 1]
            mx, my = -n[sl, 0], -n[sl, 1]
            w[q, 0], w[q, 1] = mx, my
            w[q, 2] = (px - o[0]) * my - (py - o[1]) * mx
        # c23 = w2 x w3, c13 = w1 x w3, c12 = w1 x w2 and lambda_4 = w1 . c23
        c23 = (
            w[1, 1] * w[2, 2] - w[1, 2] * w[2, 1],
            w[1, 2] * w[2, 0] - w[1, 0] * w[2, 2],
            w[1, 0] * w[2, 1] - w[1, 1] * w[2, 0],
        )
        c13 = (
            w[0, 1] * w[2, 2] - w[0, 2] * w[2, 1],
            w[0, 2] * w[2, 0] - w[0, 0] * w[2, 2],
            w[0, 0] * w[2, 1] - w[0, 1] * w[2, 0],
        )
        c12 = (
            w[0, 1] * w[1, 2] - w[0, 2] * w[1, 1],
            w[0, 2] * w[1, 0] - w[0, 0] * w[1, 2],
            w[0, 0] * w[1, 1] - w[0, 1] * w[1, 0],
        )
        lam4 = w[0, 0] * c23[0] + w[0, 1] * c23[1] + w[0, 2] * c23[2]
        sgn = 1.0 if lam4 > 0 else (-1.0 if lam4 < 0 else 0.0)
        if sgn == 0.0:
            continue
        for s4 in range(S):
            e = slot_edge[s4]
            same = 0
            for q in range(3):
                if slot_edge[left[i, q]] == e:
                    same += 1
            if same > 1:
                continue
            mx, my = -en[e, 0], -en[e, 1]
            if c * mx - sn * my >= 0.0:
                continue  # preload: the right contact must push towards the left jaw
            tau0 = (ea[e, 0] - o[0]) * my - (ea[e, 1] - o[1]) * mx
            tau1 = (eb[e, 0] - ea[e, 0]) * my - (eb[e, 1] - ea[e, 1]) * mx
            u_lo, u_hi = 0.0, 1.0
            for which in range(3):
                if which == 0:
                    cv, sign = c23, -1.0
                elif which == 1:
                    cv, sign = c13, 1.0
                else:
                    cv, sign = c12, -1.0
                aa = sign * (cv[0] * mx + cv[1] * my + cv[2] * tau0) * sgn
                slope = sign * cv[2] * tau1 * sgn
                if slope > 0:
                    u_lo = max(u_lo, -aa / slope - margin)
                elif slope < 0:
                    u_hi = min(u_hi, -aa / slope + margin)
                elif aa < 0:
                    u_hi = -1.0
            if u_hi < 0:
                continue
            u_lo = min(max(u_lo - margin, 0.0), 1.0)
            u_hi = min(max(u_hi, 0.0), 1.0)
            if u_lo > u_hi:
                continue
            dx, dy = b[s4, 0] - a[s4, 0], b[s4, 1] - a[s4, 1]
            ax, ay = a[s4, 0] + u_lo * dx, a[s4, 1] + u_lo * dy
            bx, by = a[s4, 0] + u_hi * dx, a[s4, 1] + u_hi * dy
            ya = sn * ax + c * ay + t[i, 1]
            yb = sn * bx + c * by + t[i, 1]
            j_lo = int(math.ceil((min(ya, yb) - slack) / ly))
            j_hi = int(math.floor((max(ya, yb) + slack) / ly))
            for j in range(j_lo, j_hi + 1):
                out_i, out_s = grow(out_i, k + 1), grow(out_s, k + 1)
                out_j = grow(out_j, k + 1)
                out_i[k], out_s[k], out_j[k] = i, s4, j
                k += 1
    return out_i[:k].copy(), out_s[:k].copy(), out_j[:k].copy()


def enumerate_fast(part: Part, kit: Kit, stats: ItemStats | None = None) -> Iterator[Candidates]:
    """Stream valid configurations in batches (not de-duplicated)."""
    slots = make_slots(part, kit)
    yield from run_items(part, kit, work_items(part, kit, slots), slots, stats)


def enumerate_chunks(part: Part, kit: Kit) -> list[WorkItem]:
    """Independent work items of one part (``part`` in the kit's units).

    Their union is the full result; each can run in any process with
    :func:`run_chunk`. Duplicates across chunks (the same (key, pose) reached
    from two items) are removed by :func:`enumerator.keys.dedupe` or by the
    store's unique key.
    """
    return work_items(part, kit)


def run_chunk(part: Part, kit: Kit, item: WorkItem | Sequence[WorkItem]) -> Canonical:
    """Canonical, de-duplicated configurations of one work item or several."""
    items = [item] if isinstance(item, WorkItem) else list(item)
    found = Candidates.concat(list(run_items(part, kit, items)))
    return dedupe(part, canonicalise(part, kit, found))
