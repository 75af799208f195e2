"""Exact circular arcs (SPEC 9): bulge geometry and per-contact kernels.

An edge from ``a`` to ``b`` with bulge ``beta`` is a circular arc of signed included
angle ``phi = 4 atan(beta)`` (counter-clockwise when ``beta > 0``); ``beta = 0`` is a
straight edge. Every function here works for a mix of straight edges and arcs, with
the straight edges taking the SPEC 2 formulas, so callers need no second code path.
"""

from __future__ import annotations

import math

import numpy as np

from enumerator.planar import cross2
from enumerator.tolerance import SAME_CENTRE_REL, SAME_RADIUS_REL, TINY

TWO_PI = 2.0 * math.pi


def bulge_arcs(
    a: np.ndarray, b: np.ndarray, bulge: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre, radius and signed included angle of edges with bulges (SPEC 9).

    a, b (E, 2) end points, bulge (E,) -> centre (E, 2), radius (E,), phi (E,).
    Straight edges (bulge 0) get centre NaN, radius inf, phi 0.
    """
    bulge = np.asarray(bulge, dtype=float)
    d = b - a
    length = np.linalg.norm(d, axis=1)
    arc = bulge != 0
    phi = 4.0 * np.arctan(bulge)
    safe_b = np.where(arc, bulge, 1.0)
    safe_l = np.where(length > 0, length, 1.0)
    radius = np.where(arc, length / (2.0 * np.abs(np.sin(phi / 2.0)) + (~arc)), np.inf)
    left = np.stack([-d[:, 1], d[:, 0]], axis=1) / safe_l[:, None]
    k = (length / 2.0) * (1.0 - safe_b**2) / (2.0 * safe_b)
    centre = 0.5 * (a + b) + k[:, None] * left
    centre = np.where(arc[:, None], centre, np.nan)
    return centre, radius, np.where(arc, phi, 0.0)


def arc_midpoints(a: np.ndarray, b: np.ndarray, bulge: np.ndarray) -> np.ndarray:
    """(E, 2) mid points of edges: the arc's middle (the chord's for straight edges).

    The arc bulges to the right of its chord direction by the sagitta ``bulge L / 2``.
    """
    d = b - a
    return 0.5 * (a + b) + 0.5 * np.asarray(bulge, float)[:, None] * np.stack(
        [d[:, 1], -d[:, 0]], axis=1
    )


def angle_param(
    p: np.ndarray, centre: np.ndarray, start: np.ndarray, phi: np.ndarray
) -> np.ndarray:
    """Angle parameter ``u`` of directions from ``centre`` to ``p`` along arcs (SPEC 9).

    ``u = ((angle(p - c) - angle(start - c)) sign(phi) mod 2 pi) / |phi|``; u in [0, 1]
    means the ray from the centre through ``p`` meets the arc. All broadcastable
    (..., 2) / (...) -> (...). Straight edges (phi 0) give NaN.
    """
    ang = np.arctan2(p[..., 1] - centre[..., 1], p[..., 0] - centre[..., 0])
    a0 = np.arctan2(start[..., 1] - centre[..., 1], start[..., 0] - centre[..., 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.mod((ang - a0) * np.sign(phi), TWO_PI) / np.abs(phi)


def segment_area_moment(
    a: np.ndarray, b: np.ndarray, bulge: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Signed area (E,) and first moment (E, 2) of each arc's circular segment.

    The segment is the region between the chord and the arc; its signed area is
    ``(R^2 / 2)(phi - sin phi)`` (SPEC 9), positive when it adds to a
    counter-clockwise loop, and its centroid lies on the bisector at
    ``4 R sin^3(|phi|/2) / (3 (|phi| - sin|phi|))`` from the centre, towards the arc.
    Straight edges give zeros.
    """
    centre, radius, phi = bulge_arcs(a, b, bulge)
    arc = phi != 0
    r = np.where(arc, radius, 0.0)
    area = 0.5 * r**2 * (phi - np.sin(phi))
    aphi = np.abs(phi)
    denom = np.where(arc, 3.0 * (aphi - np.sin(aphi)), 1.0)
    dist = np.where(arc, 4.0 * r * np.sin(aphi / 2.0) ** 3 / denom, 0.0)
    mid = arc_midpoints(a, b, bulge)
    toward = np.where(arc[:, None], mid - np.nan_to_num(centre), 0.0)
    norm = np.linalg.norm(toward, axis=1)
    unit = toward / np.where(norm > 0, norm, 1.0)[:, None]
    cen = np.nan_to_num(centre) + dist[:, None] * unit
    return area, np.where(arc[:, None], area[:, None] * cen, 0.0)


def farthest_on_arcs(
    p: np.ndarray, centre: np.ndarray, radius: np.ndarray, start: np.ndarray, phi: np.ndarray
) -> np.ndarray:
    """Largest distance from points to arcs' interiors, or -inf when not attained inside.

    The farthest point of a circle from ``p`` is ``c + R (c - p)/|c - p|``; on the arc
    it is the arc's farthest point, otherwise an end point is (callers add those).
    p (P, 2); centre, start (A, 2); radius, phi (A,) -> (P, A).
    """
    v = centre[None] - p[:, None]
    dist = np.linalg.norm(v, axis=-1)
    unit = v / np.where(dist > 0, dist, 1.0)[..., None]
    far = centre[None] + radius[None, :, None] * unit
    u = angle_param(far, centre[None], start[None], phi[None])
    on = (u >= 0) & (u <= 1)
    return np.where(on, dist + radius[None], -np.inf)


def antipodal_on_both(
    centre: np.ndarray, radius: np.ndarray, start: np.ndarray, phi: np.ndarray
) -> np.ndarray:
    """Largest distance between interior points of two arcs on opposite sides of the
    line through their centres, per pair; -inf when not attained. (A, ...) -> (A, A).

    For two arcs the farthest pair with both points inside is
    ``c1 + R1 w``, ``c2 - R2 w`` with ``w = (c1 - c2)/|c1 - c2|``; arcs on one circle
    (an arc with itself included) reach ``2 R`` when they hold an antipodal pair,
    checked at the end points' antipodes (one of them is the farthest pair if any is).
    """
    A = len(radius)
    out = np.full((A, A), -np.inf)
    if A == 0:
        return out
    c1, c2 = centre[:, None], centre[None]
    w = c1 - c2
    dist = np.linalg.norm(w, axis=-1)
    concentric = dist <= SAME_CENTRE_REL * np.maximum(radius[:, None], radius[None])
    unit = w / np.where(concentric, 1.0, dist)[..., None]
    p1 = c1 + radius[:, None, None] * unit
    p2 = c2 - radius[None, :, None] * unit
    u1 = angle_param(p1, c1, start[:, None], phi[:, None])
    u2 = angle_param(p2, c2, start[None], phi[None])
    ok = (u1 >= 0) & (u1 <= 1) & (u2 >= 0) & (u2 <= 1) & ~concentric
    out = np.where(ok, dist + radius[:, None] + radius[None], out)
    # concentric (same circle within rounding): antipodes of either arc's end points
    ends = _arc_ends(centre, radius, start, phi)  # (A, 2, 2)
    for i, j in zip(*np.nonzero(concentric), strict=True):
        if abs(radius[i] - radius[j]) > SAME_RADIUS_REL * radius[i]:
            continue
        best = -np.inf
        for src, dst in ((i, j), (j, i)):
            anti = 2 * centre[src] - ends[src]  # (2, 2) antipodes on the same circle
            u = angle_param(anti, centre[dst], start[dst], phi[dst])
            if ((u >= 0) & (u <= 1)).any():
                best = 2 * radius[i]
        out[i, j] = max(out[i, j], best)
    return out


def _arc_ends(
    centre: np.ndarray, radius: np.ndarray, start: np.ndarray, phi: np.ndarray
) -> np.ndarray:
    a0 = np.arctan2(start[:, 1] - centre[:, 1], start[:, 0] - centre[:, 0])
    a1 = a0 + phi
    e0 = centre + radius[:, None] * np.stack([np.cos(a0), np.sin(a0)], 1)
    e1 = centre + radius[:, None] * np.stack([np.cos(a1), np.sin(a1)], 1)
    return np.stack([e0, e1], axis=1)


def chord_count(radius: np.ndarray, phi: np.ndarray, sagitta: float) -> np.ndarray:
    """Chords per arc so that each chord deviates from its arc by at most ``sagitta``.

    A chord of angle ``delta`` deviates by ``R (1 - cos(delta / 2))``. (E,) -> (E,) int,
    1 for straight edges.
    """
    arc = phi != 0
    r = np.where(arc, radius, 1.0)
    ratio = np.clip(1.0 - sagitta / r, -1.0, 1.0)
    delta = 2.0 * np.arccos(ratio)
    n = np.ceil(np.abs(phi) / np.where(delta > 0, delta, TINY))
    return np.where(arc, np.maximum(n, 2), 1).astype(np.int64)


def densify(
    a: np.ndarray, b: np.ndarray, bulge: np.ndarray, sagitta: float
) -> tuple[np.ndarray, np.ndarray]:
    """A closed loop's edges as a polyline whose chords lie within ``sagitta`` of the arcs.

    a, b (E, 2), bulge (E,) -> points (M, 2) (the loop, not closed) and edge (M,): the
    edge each chord (from point k to k+1) belongs to. Vertices are kept exactly.
    """
    centre, radius, phi = bulge_arcs(a, b, bulge)
    counts = chord_count(radius, phi, sagitta)
    pts, owner = [], []
    for e in range(len(a)):
        if phi[e] == 0:
            pts.append(a[e][None])
        else:
            a0 = math.atan2(a[e, 1] - centre[e, 1], a[e, 0] - centre[e, 0])
            ang = a0 + phi[e] * np.arange(counts[e]) / counts[e]
            ring = centre[e] + radius[e] * np.stack([np.cos(ang), np.sin(ang)], 1)
            ring[0] = a[e]
            pts.append(ring)
        owner.append(np.full(len(pts[-1]), e))
    return np.concatenate(pts), np.concatenate(owner)


def contact_frames(
    cp: np.ndarray,
    r: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    nrm: np.ndarray,
    centre: np.ndarray,
    radius: np.ndarray,
    phi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Contact of peg disks with their edges, lines and arcs alike (SPEC 2 V2, SPEC 9).

    cp (..., 2) peg centres in the part frame, r (...) radii; per peg its edge's
    end points a, b (..., 2), chord normal nrm (..., 2), arc centre (..., 2), radius
    and signed angle phi (...) (0 for a straight edge) ->

    - ``offset`` (...): ``n . (c - a) - r`` for a line; ``|c - C| - (R + s r)`` for an arc;
    - ``u`` (...): the contact parameter (along the line, or the angle parameter);
    - ``point`` (..., 2): ``c - r n`` for a line, ``C + R (c - C)/|c - C|`` for an arc;
    - ``normal`` (..., 2): unit outward normal at the contact (``s (p - C)/R`` on an arc).
    """
    arc = phi != 0
    d = b - a
    q = cp - a
    off_l = np.einsum("...j,...j->...", nrm, q) - r
    dd = np.einsum("...j,...j->...", d, d)
    u_l = np.einsum("...j,...j->...", q, d) / np.where(dd > 0, dd, 1.0)
    cc = np.where(arc[..., None], centre, 0.0)
    v = cp - cc
    dist = np.linalg.norm(v, axis=-1)
    w = v / np.where(dist > 0, dist, 1.0)[..., None]
    sense = np.sign(phi)
    rr = np.where(arc, radius, 0.0)
    off_a = dist - (rr + sense * r)
    u_a = angle_param(cp, cc, a, np.where(arc, phi, 1.0))
    p_a = cc + rr[..., None] * w
    n_a = sense[..., None] * w
    offset = np.where(arc, off_a, off_l)
    u = np.where(arc, u_a, u_l)
    point = np.where(arc[..., None], p_a, cp - r[..., None] * nrm)
    normal = np.where(arc[..., None], n_a, nrm)
    return offset, u, point, normal


def concave_too_narrow(
    radius: np.ndarray, phi: np.ndarray, r: np.ndarray, eps: float
) -> np.ndarray:
    """A concave arc holds a peg only when ``R > r + eps`` (SPEC 9); (...) -> (...) bool."""
    return (phi < 0) & ~(radius > r + eps)


def wrench_columns(point: np.ndarray, normal: np.ndarray, o: np.ndarray) -> np.ndarray:
    """Contact wrenches ``(m, (p - o) x m)`` with ``m = -n``; (..., K, 2) -> (..., 3, K)."""
    m = -normal
    tau = cross2(point - o, m)
    return np.stack([m[..., 0], m[..., 1], tau], axis=-2)
