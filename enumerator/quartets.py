"""Edge-quartet pruning (paper 2.5): can four edges hold the part at all?

A contact on edge ``e`` pushes along the inward normal ``m_e`` from a point on the
edge, so its wrench is ``(m_e, tau)`` with the torque ``tau`` (about the centroid)
somewhere in the interval ``[tlo_e, thi_e]`` spanned by the edge's endpoints. V5
holds only if some ``lambda > 0`` has ``sum lambda_k w_k = 0`` (the signed minors
are such a vector). Scale it to ``sum lambda = 1``: it lies in the polygon

    P = {lambda >= 0, sum lambda = 1, sum lambda_k m_k = 0}

and ``sum lambda_k tau_k = 0``, so ``f(lambda) = sum lambda_k tlo_k <= 0 <=
g(lambda) = sum lambda_k thi_k``. Both are linear, so ``min_P f <= 0`` and
``max_P g >= 0`` are necessary, and they are attained at vertices of P. A vertex
has at most three non-zero entries (three equations in four unknowns), so it is
the normalised null vector ``(n_j x n_k, n_k x n_i, n_i x n_j)`` of some triple
whose entries share one sign. Therefore:

- the normals positively span the plane only if some triple gives a vertex
  (an empty P discards the quartet: the forces cannot balance);
- the torque intervals must straddle zero at some vertex, as above.

Conversely the two conditions are also sufficient for a point of P with
``f <= 0 <= g`` (f <= g on P, and the segment between a vertex with f <= 0 and
one with g >= 0 crosses f = 0 where g >= 0), which is why the test is exactly
the paper's "force closure possible with contacts on the four segments" up to
the strictness of ``lambda > 0``. Rounding only widens the test: near-zero
null-vector entries are accepted as zero, a triple of nearly parallel normals
(whose null vector is rounding noise) keeps the quartet, and the torque test has
a margin far above rounding (``Tolerance.search_slack``), so nothing valid is
discarded.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from enumerator.kernels import cross2
from enumerator.model import Part


def edge_wrenches(part: Part) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inward normals (E, 2) and torque ranges tlo, thi (E,) of contacts on each edge."""
    m = -part.edge_normal
    c = part.centroid
    ta = cross2(part.edge_a - c, m)
    tb = cross2(part.edge_b - c, m)
    return (
        np.ascontiguousarray(m),
        np.ascontiguousarray(np.minimum(ta, tb)),
        np.ascontiguousarray(np.maximum(ta, tb)),
    )


@nb.njit(cache=True)
def _triple_fg(
    C: np.ndarray,
    tlo: np.ndarray,
    thi: np.ndarray,
    a: int,
    b: int,
    c: int,
    sign_rel: float,
    degenerate: float,
) -> tuple[float, float]:
    """f and g at the vertex of P on edges (a, b, c): (inf, -inf) when they give none
    (three parallel normals: P's vertices then lie on other triples), (-inf, inf) when
    they are too nearly parallel to decide (the null vector is rounding).

    ``sign_rel`` and ``degenerate`` are ``Tolerance.sign_rel`` and
    ``Tolerance.triple_degenerate``."""
    la, lb, lc = C[b, c], C[c, a], C[a, b]
    tot = abs(la) + abs(lb) + abs(lc)
    if tot == 0.0:
        return np.inf, -np.inf
    if tot <= degenerate:
        return -np.inf, np.inf
    if la + lb + lc < 0.0:
        la, lb, lc = -la, -lb, -lc
    tiny = sign_rel * tot
    if la < -tiny or lb < -tiny or lc < -tiny:
        return np.inf, -np.inf
    la, lb, lc = max(la, 0.0), max(lb, 0.0), max(lc, 0.0)
    s = la + lb + lc
    f = (la * tlo[a] + lb * tlo[b] + lc * tlo[c]) / s
    g = (la * thi[a] + lb * thi[b] + lc * thi[c]) / s
    return f, g


@nb.njit(cache=True)
def _fc(
    C: np.ndarray,
    tlo: np.ndarray,
    thi: np.ndarray,
    e0: int,
    e1: int,
    e2: int,
    e3: int,
    margin: float,
    sign_rel: float,
    degenerate: float,
) -> bool:
    """fc_possible with the normals' cross products C (E, E) precomputed."""
    fmin = np.inf
    gmax = -np.inf
    for drop in range(4):
        if drop == 0:
            a, b, c = e1, e2, e3
        elif drop == 1:
            a, b, c = e0, e2, e3
        elif drop == 2:
            a, b, c = e0, e1, e3
        else:
            a, b, c = e0, e1, e2
        f, g = _triple_fg(C, tlo, thi, a, b, c, sign_rel, degenerate)
        fmin = min(fmin, f)
        gmax = max(gmax, g)
    return fmin <= margin and gmax >= -margin


@nb.njit(cache=True)
def _crosses(m: np.ndarray) -> np.ndarray:
    E = m.shape[0]
    C = np.empty((E, E))
    for a in range(E):
        for b in range(E):
            C[a, b] = m[a, 0] * m[b, 1] - m[a, 1] * m[b, 0]
    return C


@nb.njit(cache=True)
def _triple_tables(
    C: np.ndarray, tlo: np.ndarray, thi: np.ndarray, sign_rel: float, degenerate: float
) -> tuple[np.ndarray, np.ndarray]:
    """f and g (module docstring) at the vertex of each edge triple, (E, E, E) each:
    +inf / -inf where the triple gives no vertex, -inf / +inf where it is too
    nearly parallel to decide (so any quartet holding it passes)."""
    E = C.shape[0]
    F = np.empty((E, E, E))
    G = np.empty((E, E, E))
    for a in range(E):
        for b in range(E):
            for c in range(E):
                F[a, b, c], G[a, b, c] = _triple_fg(C, tlo, thi, a, b, c, sign_rel, degenerate)
    return F, G


@nb.njit(cache=True)
def _fc4(F: np.ndarray, G: np.ndarray, e0: int, e1: int, e2: int, e3: int, margin: float) -> bool:
    """The quartet test from the triple tables: min f <= margin and max g >= -margin."""
    f = min(min(F[e1, e2, e3], F[e0, e2, e3]), min(F[e0, e1, e3], F[e0, e1, e2]))
    g = max(max(G[e1, e2, e3], G[e0, e2, e3]), max(G[e0, e1, e3], G[e0, e1, e2]))
    return f <= margin and g >= -margin


@nb.njit(cache=True)
def fc_possible(
    m: np.ndarray,
    tlo: np.ndarray,
    thi: np.ndarray,
    e: np.ndarray,
    margin: float,
    sign_rel: float,
    degenerate: float,
) -> bool:
    """Whether contacts on edges e (4,) can be in force closure (module docstring).

    m (E, 2) inward normals, tlo/thi (E,) torque ranges, margin >= 0 a torque slack;
    sign_rel, degenerate: ``Tolerance.sign_rel``, ``Tolerance.triple_degenerate``.
    """
    return _fc(_crosses(m), tlo, thi, e[0], e[1], e[2], e[3], margin, sign_rel, degenerate)


@nb.njit(cache=True)
def edges_ok_kernel(e: np.ndarray) -> bool:
    """No edge among e (K,) edge indices, one per peg, carries more than two pegs (V2)."""
    K = e.shape[0]
    for i in range(K):
        cnt = 0
        for j in range(K):
            if e[j] == e[i]:
                cnt += 1
        if cnt > 2:
            return False
    return True


@nb.njit(cache=True)
def _cross(n: np.ndarray, a: int, b: int) -> float:
    return abs(n[a, 0] * n[b, 1] - n[a, 1] * n[b, 0])


@nb.njit(cache=True)
def _driver_of(n: np.ndarray, x: int, y: int, z: int) -> tuple[int, int, int]:
    """The Type II driver pair and third slot of a left triple (fast.py rule 1)."""
    a, b, c = x, y, z
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    best = _cross(n, a, b)
    pa, pb, third = a, b, c
    v = _cross(n, a, c)
    if v > best:
        best, pa, pb, third = v, a, c, b
    v = _cross(n, b, c)
    if v > best:
        best, pa, pb, third = v, b, c, a
    return pa, pb, third


@nb.njit(cache=True)
def build_items(
    slot_edge: np.ndarray,
    n: np.ndarray,
    m: np.ndarray,
    tlo: np.ndarray,
    thi: np.ndarray,
    parallel: float,
    margin: float,
    sign_rel: float,
    degenerate: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Driver pairs with their Type I right pairs and Type II third slots.

    slot_edge (S,), n (S, 2) slot normals; m, tlo, thi, sign_rel, degenerate as in
    fc_possible.
    -> drivers (I, 2), pairs (P, 2), pair_off (I + 1,), thirds (T,), third_off (I + 1,)
    in ascending slot order.
    """
    S = slot_edge.shape[0]
    C = _crosses(m)
    F, G = _triple_tables(C, tlo, thi, sign_rel, degenerate)
    X = np.empty((S, S))
    for a in range(S):
        for b in range(S):
            X[a, b] = _cross(n, a, b)
    e = np.empty(4, dtype=np.int64)
    drivers = np.empty((S * (S + 1) // 2, 2), dtype=np.int64)
    pair_off = np.zeros(S * (S + 1) // 2 + 1, dtype=np.int64)
    third_off = np.zeros(S * (S + 1) // 2 + 1, dtype=np.int64)
    pairs = np.empty((1024, 2), dtype=np.int64)
    thirds = np.empty(1024, dtype=np.int64)
    ni = 0
    npairs = 0
    nthirds = 0
    for s1 in range(S):
        for s2 in range(s1, S):
            c12 = X[s1, s2]
            if c12 <= parallel:
                continue
            e[0], e[1] = slot_edge[s1], slot_edge[s2]
            p0 = npairs
            for s3 in range(S):
                for s4 in range(s3, S):
                    if X[s3, s4] > c12:
                        continue
                    e[2], e[3] = slot_edge[s3], slot_edge[s4]
                    if not edges_ok_kernel(e) or not _fc4(F, G, e[0], e[1], e[2], e[3], margin):
                        continue
                    if npairs == pairs.shape[0]:
                        grown = np.empty((2 * npairs, 2), dtype=np.int64)
                        grown[:npairs] = pairs
                        pairs = grown
                    pairs[npairs, 0], pairs[npairs, 1] = s3, s4
                    npairs += 1
            t0 = nthirds
            for x in range(S):
                pa, pb, third = _driver_of(n, s1, s2, x)
                if pa != s1 or pb != s2 or third != x:
                    continue
                e[2] = slot_edge[x]
                # some fourth (right) contact must make force closure possible
                ok = False
                for s4 in range(S):
                    e[3] = slot_edge[s4]
                    if edges_ok_kernel(e) and _fc4(F, G, e[0], e[1], e[2], e[3], margin):
                        ok = True
                        break
                if not ok:
                    continue
                if nthirds == thirds.shape[0]:
                    grown1 = np.empty(2 * nthirds, dtype=np.int64)
                    grown1[:nthirds] = thirds
                    thirds = grown1
                thirds[nthirds] = x
                nthirds += 1
            if npairs == p0 and nthirds == t0:
                continue
            drivers[ni, 0], drivers[ni, 1] = s1, s2
            ni += 1
            pair_off[ni] = npairs
            third_off[ni] = nthirds
    return (
        drivers[:ni].copy(),
        pairs[:npairs].copy(),
        pair_off[: ni + 1].copy(),
        thirds[:nthirds].copy(),
        third_off[: ni + 1].copy(),
    )
