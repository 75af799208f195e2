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
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from enumerator.kernels import lattice_points_in_annulus, segment_distance_bounds
from enumerator.model import Kit, Part
from enumerator.pose import solve_type1, solve_type2_left, type2_offset
from enumerator.validity import RIGHT_TYPE1, Candidates, check


@dataclass(frozen=True)
class Slots:
    """Accessible edge x radius pairs with their offset segments (part frame).

    edge (S,), radius (S,), a, b (S, 2) offset segment, n (S, 2), h (S,) with the
    offset line ``n . q = h``; dmin, dmax (S, S) distance bounds between slots.
    """

    edge: np.ndarray
    radius: np.ndarray
    a: np.ndarray
    b: np.ndarray
    n: np.ndarray
    h: np.ndarray
    dmin: np.ndarray
    dmax: np.ndarray

    def __len__(self) -> int:
        return len(self.edge)


def make_slots(part: Part, kit: Kit) -> Slots:
    edges = part.accessible_edges
    e = np.repeat(edges, len(kit.radii))
    r = np.tile(np.asarray(kit.radii, dtype=float), len(edges))
    n = part.edge_normal[e]
    a = part.edge_a[e] + r[:, None] * n
    b = part.edge_b[e] + r[:, None] * n
    h = np.einsum("ij,ij->i", n, part.edge_a[e]) + r
    dmin, dmax = segment_distance_bounds(a[:, None], b[:, None], a[None], b[None])
    slack = part.tol.search_slack
    return Slots(e, r, a, b, n, h, np.maximum(dmin - slack, 0.0), dmax + slack)


def edges_ok(slots: Slots, combo: tuple[int, ...]) -> bool:
    """No edge carries more than two pegs (V2)."""
    edges = [int(slots.edge[s]) for s in combo]
    return max(edges.count(e) for e in edges) <= 2


def _parallel(slots: Slots, s: int, t: int, tol: float) -> bool:
    na, nb = slots.n[s], slots.n[t]
    return abs(na[0] * nb[1] - na[1] * nb[0]) <= tol


def _annulus(kit: Kit, slots: Slots, s: int, t: int) -> np.ndarray:
    pts = lattice_points_in_annulus(kit.lx, kit.ly, slots.dmin[s, t], slots.dmax[s, t])
    return pts[(pts != 0).any(axis=1)]


def _rows(kit: Kit, bound: float) -> np.ndarray:
    m = int(np.floor(bound / kit.ly))
    return np.arange(-m, m + 1)


def _type1_candidates(part: Part, kit: Kit, slots: Slots, combo: tuple[int, ...]) -> Candidates:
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
    return _solve1(part, kit, slots, combo, hole)


def _solve1(
    part: Part, kit: Kit, slots: Slots, combo: tuple[int, ...], hole: np.ndarray
) -> Candidates:
    m = len(hole)
    sl = np.array(combo)
    n = np.broadcast_to(slots.n[sl], (m, 4, 2))
    h = np.broadcast_to(slots.h[sl], (m, 4))
    c0 = hole * np.array([kit.lx, kit.ly])
    theta, t, s, ok = solve_type1(n, h, c0, RIGHT_TYPE1.astype(float))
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
    part: Part, kit: Kit, slots: Slots, left: tuple[int, int, int]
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
    c0 = hole[:, :3] * np.array([kit.lx, kit.ly])
    theta, t, ok = solve_type2_left(
        np.broadcast_to(slots.n[sl], (m, 3, 2)), np.broadcast_to(slots.h[sl], (m, 3)), c0
    )
    rows, cols = np.nonzero(ok)
    if not len(rows):
        return
    hole, theta, t = hole[rows], theta[rows, cols], t[rows, cols]
    for s4 in range(len(slots)):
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
            s, ok4 = type2_offset(
                np.broadcast_to(slots.n[s4], (m4, 2)),
                np.broadcast_to(slots.h[s4], (m4,)),
                hh[:, 3] * np.array([kit.lx, kit.ly]),
                th,
                tt,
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


def run_reference_item(part: Part, kit: Kit, item: tuple, slots: Slots | None = None) -> Candidates:
    """Valid (not yet canonical) configurations of one work item."""
    slots = slots or make_slots(part, kit)
    kind, combo = item
    if kind == "I":
        batches = [_type1_candidates(part, kit, slots, combo)]
    else:
        batches = list(_type2_candidates(part, kit, slots, combo))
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
