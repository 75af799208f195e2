"""The brute-force reference enumerator: simple, obviously sound, slow.

It is the oracle the fast enumerator is tested against, so it uses no clever
pruning. Each peg is a *slot*: an accessible edge with a radius; its centre lies
on the slot's offset segment (the edge moved out by the radius), which is rigid
with the part. Search space, for each multiset of slots:

* Every valid configuration can be translated by whole lattice vectors (rows for
  all pegs; columns for each jaw) without changing its key or validity, so one
  left peg (the one on the lowest slot) sits in hole (0, 0).
* Two pegs on slots S and T are at a distance in [dmin(S, T), dmax(S, T)], the
  plain distance bounds between the two offset segments; so a second peg on the
  same jaw lies in that annulus around the first.
* A right peg's row differs from any other peg's row by at most dmax: the rows
  are bounded across jaws; its column is free because the jaw offset ``s`` is
  solved for (the first right peg is put in right column 0).

Every candidate is pose-solved (all roots) and then checked against V1-V8 by
:func:`enumerator.validity.check`. Results are canonicalised and de-duplicated,
so enumerating the same configuration twice (from equal slots or from both
180-degree images of a Type I configuration) is harmless.

Arcs (SPEC 9). A peg on an arc has its centre on the slot's offset arc (radius
``R + s r``, the same angular range), rigid with the part. The distance bounds
between slots are then taken between chord polylines of the offset arcs, widened
by the chords' sagitta (every arc point lies within it of a chord), so they still
bound every pair of contacts. Quartets with an arc are solved by
:mod:`enumerator.arcpose` with its sampled root finder: theta sampled at
``arcpose.SAMPLES`` points per turn on both branches of the driver intersection,
sign changes and branch ends bracketed and bisected, dips of ``|F|`` searched for
tangent roots. On a generic part the roots of a quartet's residual are simple and
much further apart than 2 pi / SAMPLES, so none is missed.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from enumerator.arcpose import arc_offset, build_system, solve
from enumerator.arcs import concave_too_narrow
from enumerator.kernels import lattice_points_in_annulus, segment_distance_bounds
from enumerator.model import Kit, Part
from enumerator.pose import solve_type1, solve_type2_left, type2_offset
from enumerator.validity import RIGHT_TYPE1, Candidates, check


@dataclass(frozen=True)
class Slots:
    """Accessible edge x radius pairs with their offset curves (part frame).

    edge (S,), radius (S,), a, b (S, 2) offset segment, n (S, 2), h (S,) with the
    offset line ``n . q = h``; dmin, dmax (S, S) distance bounds between slots.
    Arc slots (``arc`` (S,) True, after every line slot) have their offset circle
    ``centre`` (S, 2), ``rho`` (S,) (NaN for lines); their a, b are the offset
    arc's end points and n, h those of its chord (unused).
    """

    edge: np.ndarray
    radius: np.ndarray
    a: np.ndarray
    b: np.ndarray
    n: np.ndarray
    h: np.ndarray
    dmin: np.ndarray
    dmax: np.ndarray
    arc: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    centre: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    rho: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        # slots built without the arc fields are all lines
        S = len(self.edge)
        if len(self.arc) != S:
            object.__setattr__(self, "arc", np.zeros(S, dtype=bool))
            object.__setattr__(self, "centre", np.full((S, 2), np.nan))
            object.__setattr__(self, "rho", np.full(S, np.nan))

    def __len__(self) -> int:
        return len(self.edge)

    @property
    def n_lines(self) -> int:
        """Line slots come first: slots 0 .. n_lines - 1."""
        return int((~self.arc).sum())

    def lines(self) -> Slots:
        """The line slots alone (same indices: they come first)."""
        k = self.n_lines
        if k == len(self):
            return self
        return Slots(
            self.edge[:k], self.radius[:k], self.a[:k], self.b[:k], self.n[:k], self.h[:k],
            self.dmin[:k, :k], self.dmax[:k, :k], self.arc[:k], self.centre[:k], self.rho[:k],
        )  # fmt: skip


@dataclass
class ItemStats:
    """Work counters (benchmarks): candidates = full four-peg candidates pose-solved."""

    candidates: int = 0


ARC_CHORDS = 16  # chords per offset arc in the slot distance bounds (any number is sound)


def _slot_polyline(
    a: np.ndarray, centre: np.ndarray, rho: float, phi: float
) -> tuple[np.ndarray, float]:
    """Chord polyline of an offset arc from ``a`` through angle phi, and its sagitta."""
    k = ARC_CHORDS
    a0 = np.arctan2(a[1] - centre[1], a[0] - centre[0])
    ang = a0 + phi * np.arange(k + 1) / k
    pts = centre + rho * np.stack([np.cos(ang), np.sin(ang)], 1)
    return pts, rho * (1.0 - np.cos(abs(phi) / k / 2.0))


def make_slots(part: Part, kit: Kit) -> Slots:
    edges = part.accessible_edges
    radii = np.asarray(kit.radii, dtype=float)
    arc_e = part.is_arc[edges]
    lines, arcs = edges[~arc_e], edges[arc_e]
    e = np.concatenate([np.repeat(lines, len(radii)), np.repeat(arcs, len(radii))])
    r = np.concatenate([np.tile(radii, len(lines)), np.tile(radii, len(arcs))])
    eps = part.tol.eps
    keep = ~concave_too_narrow(part.arc_radius[e], part.arc_phi[e], r, eps)
    e, r = e[keep], r[keep]
    is_arc = part.is_arc[e]
    n = part.edge_normal[e]
    a = part.edge_a[e] + r[:, None] * n
    b = part.edge_b[e] + r[:, None] * n
    h = np.einsum("ij,ij->i", n, part.edge_a[e]) + r
    centre = np.where(is_arc[:, None], part.arc_centre[e], np.nan)
    sense = np.sign(part.arc_phi[e])
    rho = np.where(is_arc, part.arc_radius[e] + sense * r, np.nan)
    # offset arc end points: the arc's ends moved along their radii
    for k in np.flatnonzero(is_arc):
        for end, src in ((a, part.edge_a), (b, part.edge_b)):
            w = src[e[k]] - centre[k]
            end[k] = centre[k] + rho[k] * w / np.linalg.norm(w)
    if is_arc.any():
        # every chord of every slot (a line is one, an arc ARC_CHORDS) against every
        # other at once, then the extremes per slot pair; an arc's chords widen by
        # its sagitta
        chords, sag = [], np.zeros(len(e))
        for q in range(len(e)):
            if is_arc[q]:
                pts, sag[q] = _slot_polyline(a[q], centre[q], rho[q], part.arc_phi[e[q]])
                chords.append((pts[:-1], pts[1:]))
            else:
                chords.append((a[q : q + 1], b[q : q + 1]))
        ca = np.concatenate([c[0] for c in chords])
        cb = np.concatenate([c[1] for c in chords])
        first = np.cumsum([0] + [len(c[0]) for c in chords[:-1]])
        lo, hi = segment_distance_bounds(ca[:, None], cb[:, None], ca[None], cb[None])
        lo = np.minimum.reduceat(np.minimum.reduceat(lo, first, axis=0), first, axis=1)
        hi = np.maximum.reduceat(np.maximum.reduceat(hi, first, axis=0), first, axis=1)
        dmin = np.maximum(lo - sag[:, None] - sag[None, :], 0.0)
        dmax = hi + sag[:, None] + sag[None, :]
    else:
        dmin, dmax = segment_distance_bounds(a[:, None], b[:, None], a[None], b[None])
    slack = part.tol.search_slack
    return Slots(e, r, a, b, n, h, np.maximum(dmin - slack, 0.0), dmax + slack, is_arc, centre, rho)


def edges_ok(slots: Slots, combo: tuple[int, ...]) -> bool:
    """No edge carries more than two pegs (V2)."""
    edges = [int(slots.edge[s]) for s in combo]
    return max(edges.count(e) for e in edges) <= 2


def _parallel(slots: Slots, s: int, t: int, tol: float) -> bool:
    """Two line slots with parallel normals (an arc's normals vary: never)."""
    if slots.arc[s] or slots.arc[t]:
        return False
    na, nb = slots.n[s], slots.n[t]
    return abs(na[0] * nb[1] - na[1] * nb[0]) <= tol


def _annulus(kit: Kit, slots: Slots, s: int, t: int) -> np.ndarray:
    pts = lattice_points_in_annulus(kit.lx, kit.ly, slots.dmin[s, t], slots.dmax[s, t])
    return pts[(pts != 0).any(axis=1)]


def _rows(kit: Kit, bound: float) -> np.ndarray:
    m = int(np.floor(bound / kit.ly))
    return np.arange(-m, m + 1)


def _type1_candidates(
    part: Part,
    kit: Kit,
    slots: Slots,
    combo: tuple[int, ...],
    finder: str = "sampled",
    stats: ItemStats | None = None,
) -> Candidates:
    s1, s2, s3, s4 = combo
    d = slots.dmax
    p2 = _annulus(kit, slots, s1, s2)  # left peg 2, peg 1 at (0, 0)
    j3 = _rows(kit, d[s1, s3])  # right peg 3 in right column 0
    p4 = _annulus(kit, slots, s3, s4)  # right peg 4 relative to peg 3
    if not (len(p2) and len(j3) and len(p4)):
        return Candidates.empty()
    g2, g3, g4 = (
        g.ravel() for g in np.meshgrid(np.arange(len(p2)), j3, np.arange(len(p4)), indexing="ij")
    )
    hole = np.zeros((len(g2), 4, 2), dtype=np.int64)
    hole[:, 1] = p2[g2]
    hole[:, 2, 1] = g3
    hole[:, 3] = p4[g4]
    hole[:, 3, 1] += g3
    ly = kit.ly
    keep = np.abs((hole[:, 2, 1] - hole[:, 1, 1]) * ly) <= d[s2, s3]
    keep &= np.abs(hole[:, 3, 1] * ly) <= d[s1, s4]
    keep &= np.abs((hole[:, 3, 1] - hole[:, 1, 1]) * ly) <= d[s2, s4]
    hole = hole[keep]
    if stats is not None:
        stats.candidates += len(hole)
    if slots.arc[list(combo)].any():
        return _solve_arcs(part, kit, slots, 1, combo, hole, finder)
    return _solve1(part, kit, slots, combo, hole)


def _curves(slots: Slots, sl: np.ndarray, m: int) -> tuple[np.ndarray, ...]:
    """Per-peg curve data of slots ``sl`` for m candidates: arc, n, h, centre, rho."""
    return tuple(
        np.broadcast_to(x[sl], (m, *x[sl].shape)).copy()
        for x in (slots.arc, slots.n, slots.h, slots.centre, slots.rho)
    )


def _solve_arcs(
    part: Part,
    kit: Kit,
    slots: Slots,
    kind: int,
    combo: tuple[int, ...],
    hole: np.ndarray,
    finder: str,
) -> Candidates:
    """Poses of candidates of one quartet (Type I) or left triple (Type II, with
    ``s`` left 0) that has an arc among the pegs that fix theta."""
    m = len(hole)
    sl = np.array(combo)
    if not m:
        return Candidates.empty()
    arc, n, h, c, rho = _curves(slots, sl, m)
    scale = np.array([kit.lx, kit.ly])
    sy = build_system(kind, arc, n, h, c, rho, hole[:, : len(sl)] * scale)
    rows, theta, t, s = solve(sy, finder, part.tol)
    k = len(rows)
    edge = np.zeros((k, 4), dtype=np.int64)
    radius = np.zeros((k, 4))
    edge[:, : len(sl)] = slots.edge[sl]
    radius[:, : len(sl)] = slots.radius[sl]
    return Candidates(
        kind=np.full(k, kind, dtype=np.int8),
        edge=edge,
        radius=radius,
        hole=hole[rows],
        theta=theta,
        t=t,
        s=s,
    )


def _solve1(
    part: Part, kit: Kit, slots: Slots, combo: tuple[int, ...], hole: np.ndarray
) -> Candidates:
    m = len(hole)
    sl = np.array(combo)
    n = np.broadcast_to(slots.n[sl], (m, 4, 2))
    h = np.broadcast_to(slots.h[sl], (m, 4))
    c0 = hole * np.array([kit.lx, kit.ly])
    theta, t, s, ok = solve_type1(n, h, c0, RIGHT_TYPE1.astype(float), part.tol)
    rows, cols = np.nonzero(ok)
    return Candidates(
        kind=np.ones(len(rows), dtype=np.int8),
        edge=np.broadcast_to(slots.edge[sl], (len(rows), 4)).copy(),
        radius=np.broadcast_to(slots.radius[sl], (len(rows), 4)).copy(),
        hole=hole[rows],
        theta=theta[rows, cols],
        t=t[rows, cols],
        s=s[rows, cols],
    )


def _type2_candidates(
    part: Part,
    kit: Kit,
    slots: Slots,
    left: tuple[int, int, int],
    finder: str = "sampled",
    fourths: tuple[int, ...] | None = None,
    stats: ItemStats | None = None,
) -> Iterator[Candidates]:
    s1, s2, s3 = left
    p2 = _annulus(kit, slots, s1, s2)
    p3 = _annulus(kit, slots, s1, s3)
    if not (len(p2) and len(p3)):
        return
    g2, g3 = (g.ravel() for g in np.meshgrid(np.arange(len(p2)), np.arange(len(p3)), indexing="ij"))
    hole = np.zeros((len(g2), 4, 2), dtype=np.int64)
    hole[:, 1] = p2[g2]
    hole[:, 2] = p3[g3]
    d23 = np.hypot(
        (hole[:, 2, 0] - hole[:, 1, 0]) * kit.lx, (hole[:, 2, 1] - hole[:, 1, 1]) * kit.ly
    )
    keep = (d23 >= slots.dmin[s2, s3]) & (d23 <= slots.dmax[s2, s3])
    keep &= (hole[:, 1] != hole[:, 2]).any(axis=1)
    hole = hole[keep]
    if not len(hole):
        return
    sl = np.array(left)
    m = len(hole)
    if slots.arc[sl].any():
        found = _solve_arcs(part, kit, slots, 2, left, hole, finder)
        hole, theta, t = found.hole, found.theta, found.t
    else:
        c0 = hole[:, :3] * np.array([kit.lx, kit.ly])
        theta, t, ok = solve_type2_left(
            np.broadcast_to(slots.n[sl], (m, 3, 2)),
            np.broadcast_to(slots.h[sl], (m, 3)),
            c0,
            part.tol,
        )
        rows, cols = np.nonzero(ok)
        hole, theta, t = hole[rows], theta[rows, cols], t[rows, cols]
    if not len(hole):
        return
    for s4 in range(len(slots)) if fourths is None else fourths:
        combo = (s1, s2, s3, s4)
        if not edges_ok(slots, combo):
            continue
        bound = slots.dmax[s1, s4]  # rows relative to peg 1; the others filter below
        for j4 in _rows(kit, bound):
            hh = hole.copy()
            hh[:, 3] = (0, j4)
            near = np.ones(len(hh), dtype=bool)
            for k, sk in enumerate(left):
                near &= np.abs((j4 - hh[:, k, 1]) * kit.ly) <= slots.dmax[sk, s4]
            if not near.any():
                continue
            hh = hh[near]
            th, tt = theta[near], t[near]
            m4 = len(hh)
            if stats is not None:
                stats.candidates += m4
            hole4 = hh[:, 3] * np.array([kit.lx, kit.ly])
            if slots.arc[s4]:
                s_two, ok_two = arc_offset(
                    np.broadcast_to(slots.centre[s4], (m4, 2)),
                    np.broadcast_to(slots.rho[s4], (m4,)),
                    hole4,
                    th,
                    tt,
                )
                hh, th, tt = (np.concatenate([x, x]) for x in (hh, th, tt))
                s, ok4 = s_two.T.ravel(), ok_two.T.ravel()
            else:
                s, ok4 = type2_offset(
                    np.broadcast_to(slots.n[s4], (m4, 2)),
                    np.broadcast_to(slots.h[s4], (m4,)),
                    hole4,
                    th,
                    tt,
                    part.tol,
                )
            sl4 = np.array(combo)
            yield Candidates(
                kind=np.full(int(ok4.sum()), 2, dtype=np.int8),
                edge=np.broadcast_to(slots.edge[sl4], (int(ok4.sum()), 4)).copy(),
                radius=np.broadcast_to(slots.radius[sl4], (int(ok4.sum()), 4)).copy(),
                hole=hh[ok4],
                theta=th[ok4],
                t=tt[ok4],
                s=s[ok4],
            )


def reference_work(part: Part, kit: Kit) -> list[tuple]:
    """The independent work items of the reference search, in a fixed order."""
    slots = make_slots(part, kit)
    tol = part.tol.parallel
    S = range(len(slots))
    items: list[tuple] = []
    pairs = list(itertools.combinations_with_replacement(S, 2))
    for left in pairs:
        for rgt in pairs:
            combo = (*left, *rgt)
            if not edges_ok(slots, combo):
                continue
            if _parallel(slots, *left, tol) and _parallel(slots, *rgt, tol):
                continue  # V8 excludes these whatever the pose
            items.append(("I", combo))
    for left3 in itertools.combinations_with_replacement(S, 3):
        if edges_ok(slots, left3):
            items.append(("II", left3))
    return items


def run_reference_item(
    part: Part,
    kit: Kit,
    item: tuple,
    slots: Slots | None = None,
    finder: str = "sampled",
    stats: ItemStats | None = None,
) -> Candidates:
    """Valid (not yet canonical) configurations of one work item.

    ``finder`` picks the root finder of quartets with arcs (:func:`arcpose.solve`):
    the reference samples (``"exact"`` is the fast enumerator's finder).
    """
    slots = slots or make_slots(part, kit)
    kind, combo = item[:2]
    if kind == "I":
        batches = [_type1_candidates(part, kit, slots, combo, finder, stats)]
    else:  # an optional third entry restricts the right peg's slots
        fourths = item[2] if len(item) > 2 else None
        batches = list(_type2_candidates(part, kit, slots, combo, finder, fourths, stats))
    out = []
    for cand in batches:
        if len(cand):
            out.append(cand.take(np.flatnonzero(check(part, kit, cand))))
    return Candidates.concat(out)


def enumerate_reference(part: Part, kit: Kit) -> Iterator[Candidates]:
    """Stream the valid configurations of every work item (not de-duplicated)."""
    slots = make_slots(part, kit)
    for item in reference_work(part, kit):
        yield run_reference_item(part, kit, item, slots)
