"""Small geometric kernels: array in, array out, shapes in the docstrings."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from enumerator.planar import cross2 as cross2  # re-exported: its home is planar


def rotate(p: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """``R(theta) p``; p (..., 2), cos/sin broadcastable to p[..., 0]."""
    return np.stack([cos * p[..., 0] - sin * p[..., 1], sin * p[..., 0] + cos * p[..., 1]], -1)


def unrotate(p: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """``R(theta)^T p``; p (..., 2), cos/sin broadcastable to p[..., 0]."""
    return np.stack([cos * p[..., 0] + sin * p[..., 1], -sin * p[..., 0] + cos * p[..., 1]], -1)


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points to segments.

    p (..., 2); a, b (E, 2) -> (..., E). Zero-length segments are points.
    """
    d = b - a  # (E, 2)
    dd = np.einsum("ij,ij->i", d, d)
    dd = np.where(dd > 0, dd, 1.0)
    q = p[..., None, :] - a  # (..., E, 2)
    u = np.clip(np.einsum("...ej,ej->...e", q, d) / dd, 0.0, 1.0)
    r = q - u[..., None] * d
    return np.sqrt(np.einsum("...j,...j->...", r, r))


def points_inside(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Even-odd point-in-region test against closed loops given as edges.

    p (..., 2); a, b (E, 2) the edges of every loop of the region -> (...) bool.
    Points on the boundary are decided arbitrarily; callers exclude them by distance.
    """
    px = p[..., 0][..., None]
    py = p[..., 1][..., None]
    ay, by = a[:, 1], b[:, 1]
    straddle = (ay > py) != (by > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = a[:, 0] + (py - ay) * (b[:, 0] - a[:, 0]) / (by - ay)
    crossings = np.count_nonzero(straddle & (px < x_at), axis=-1)
    return (crossings % 2) == 1


@nb.njit(cache=True)
def _disks_clear(
    p: np.ndarray,
    r: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    eps: float,
    phi: np.ndarray,
    ac: np.ndarray,
    ar: np.ndarray,
    mid: np.ndarray,
) -> np.ndarray:
    N, K, E = p.shape[0], p.shape[1], a.shape[0]
    out = np.ones(N, dtype=np.bool_)
    for i in range(N):
        for k in range(K):
            px, py = p[i, k, 0], p[i, k, 1]
            need = r[i, k] - eps
            crossings = 0
            for e in range(E):
                dx, dy = b[e, 0] - a[e, 0], b[e, 1] - a[e, 1]
                if phi[e] != 0.0:
                    # SPEC 9: |d - R| when the ray from the centre meets the arc,
                    # else the nearer end point
                    vx, vy = px - ac[e, 0], py - ac[e, 1]
                    dc = math.sqrt(vx * vx + vy * vy)
                    ang = math.atan2(vy, vx) - math.atan2(a[e, 1] - ac[e, 1], a[e, 0] - ac[e, 0])
                    sgn = 1.0 if phi[e] > 0 else -1.0
                    u = (ang * sgn) % (2 * math.pi) / abs(phi[e])
                    if dc == 0.0:
                        dist = ar[e]
                    elif u <= 1.0:
                        dist = abs(dc - ar[e])
                    else:
                        da = math.hypot(px - a[e, 0], py - a[e, 1])
                        db = math.hypot(px - b[e, 0], py - b[e, 1])
                        dist = min(da, db)
                    if dist < need:
                        out[i] = False
                        break
                    # parity: the circular segment between chord and arc is a closed
                    # cycle of its own (disk side of the chord that holds the arc)
                    side_m = dx * (mid[e, 1] - a[e, 1]) - dy * (mid[e, 0] - a[e, 0])
                    side_p = dx * (py - a[e, 1]) - dy * (px - a[e, 0])
                    if dc < ar[e] and side_m * side_p > 0.0:
                        crossings += 1
                else:
                    dd = dx * dx + dy * dy
                    if dd <= 0.0:
                        dd = 1.0
                    qx, qy = px - a[e, 0], py - a[e, 1]
                    u = min(max((qx * dx + qy * dy) / dd, 0.0), 1.0)
                    rx, ry = qx - u * dx, qy - u * dy
                    if math.sqrt(rx * rx + ry * ry) < need:
                        out[i] = False
                        break
                if (a[e, 1] > py) != (b[e, 1] > py):
                    x_at = a[e, 0] + (py - a[e, 1]) * dx / (b[e, 1] - a[e, 1])
                    if px < x_at:
                        crossings += 1
            if not out[i] or crossings % 2 == 1:
                out[i] = False
                break
    return out


def disks_clear(
    p: np.ndarray,
    r: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    eps: float,
    arcs: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Compiled ``(point_segment_distance(p, a, b) >= r - eps).all`` and not
    ``points_inside(p, a, b)`` for every disk of a row, without the (N, K, E) array.

    p (N, K, 2) centres, r (N, K) radii, a, b (E, 2) edges of closed loops -> (N,) bool.
    ``arcs`` = (phi (E,), centre (E, 2), radius (E,), mid (E, 2)) makes the edges with
    ``phi != 0`` exact arcs (SPEC 9): distances to the arc, and inside-ness by the
    chord polygon's parity plus that of each arc's circular segment.
    """
    E = a.shape[0]
    if arcs is None:
        arcs = (np.zeros(E), np.zeros((E, 2)), np.zeros(E), np.zeros((E, 2)))
    phi, ac, ar, mid = arcs
    f64 = np.float64
    return np.asarray(
        _disks_clear(
            np.ascontiguousarray(p, dtype=f64),
            np.ascontiguousarray(r, dtype=f64),
            np.ascontiguousarray(a, dtype=f64),
            np.ascontiguousarray(b, dtype=f64),
            float(eps),
            np.ascontiguousarray(phi, dtype=f64),
            np.ascontiguousarray(np.nan_to_num(ac), dtype=f64),
            np.ascontiguousarray(np.where(np.isfinite(ar), ar, 0.0), dtype=f64),
            np.ascontiguousarray(mid, dtype=f64),
        )
    )


def segment_distance_bounds(
    a1: np.ndarray, b1: np.ndarray, a2: np.ndarray, b2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest distance between points of two closed segments.

    All (..., 2) -> two (...) arrays. The largest is attained at endpoints; the
    smallest is zero when the segments cross, else attained at an endpoint.
    """
    dmax = np.maximum.reduce(
        [
            np.linalg.norm(a1 - a2, axis=-1),
            np.linalg.norm(a1 - b2, axis=-1),
            np.linalg.norm(b1 - a2, axis=-1),
            np.linalg.norm(b1 - b2, axis=-1),
        ]
    )

    def pt_seg(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = b - a
        dd = np.einsum("...j,...j->...", d, d)
        u = np.clip(np.einsum("...j,...j->...", p - a, d) / np.where(dd > 0, dd, 1.0), 0, 1)
        return np.linalg.norm(p - a - u[..., None] * d, axis=-1)

    dmin = np.minimum.reduce(
        [pt_seg(a1, a2, b2), pt_seg(b1, a2, b2), pt_seg(a2, a1, b1), pt_seg(b2, a1, b1)]
    )
    d1, d2 = b1 - a1, b2 - a2
    s1 = cross2(d1, a2 - a1), cross2(d1, b2 - a1)
    s2 = cross2(d2, a1 - a2), cross2(d2, b1 - a2)
    crossing = (s1[0] * s1[1] < 0) & (s2[0] * s2[1] < 0)
    return np.where(crossing, 0.0, dmin), dmax


def lattice_points_in_annulus(lx: float, ly: float, rmin: float, rmax: float) -> np.ndarray:
    """Integer (i, j) with ``rmin <= |(i lx, j ly)| <= rmax``; -> (K, 2) int64."""
    if rmax < 0 or rmax < rmin:
        return np.zeros((0, 2), dtype=np.int64)
    ni, nj = int(np.floor(rmax / lx)), int(np.floor(rmax / ly))
    i, j = np.meshgrid(np.arange(-ni, ni + 1), np.arange(-nj, nj + 1), indexing="ij")
    d = np.hypot(i * lx, j * ly)
    keep = (d <= rmax) & (d >= rmin)
    return np.stack([i[keep], j[keep]], axis=1).astype(np.int64)


# packed candidate keys of the generators (enumerator.fast, enumerator.arcsweep)
PACK = 1 << 12  # field width
HALF = PACK // 2  # offset of signed fields


@nb.njit(cache=True)
def pair_key(r: int, j3: int, j4: int, k: int) -> int:
    """Rule 4's candidate of right pair ``r``: rows j3, j4 and column offset k, packed."""
    return (((r * PACK + (j3 + HALF)) * PACK + (j4 + HALF)) * PACK) + (k + HALF)


@nb.njit(cache=True)
def offset_range(x3l: float, x3h: float, x4l: float, x4h: float, lx: float) -> tuple[int, int]:
    """The integers k with ``X3 - X4 = k lx`` possible for X3 in [x3l, x3h] and X4 in
    [x4l, x4h] (rule 4: both right pegs move with the jaw): (k_lo, k_hi), empty if lo > hi."""
    return int(math.ceil((x3l - x4h) / lx)), int(math.floor((x3h - x4l) / lx))


@nb.njit(cache=True)
def offset_ok(nx: int, k: int, s3: int, s4: int, j3: int, j4: int) -> bool:
    """A right pair at rows j3, j4 and column offset k: within ``nx`` columns (V7,
    ``nx = 0``: unbounded), and two pegs of one slot not in one hole."""
    if nx > 0 and abs(k) + 1 > nx:
        return False
    return not (s3 == s4 and k == 0 and j3 == j4)


@nb.njit(cache=True)
def rows_fit(ny: int, h1: int, j3: int, j4: int) -> bool:
    """Bounded plates (V7): rows 0 (peg 1), h1 (peg 2), j3 and j4 fit in ``ny`` rows
    (``ny = 0``: unbounded)."""
    if ny <= 0:
        return True
    return max(max(0, h1), max(j3, j4)) - min(min(0, h1), min(j3, j4)) + 1 <= ny


@nb.njit(cache=True)
def grow(buf: np.ndarray, need: int) -> np.ndarray:
    """buf, or a copy at least twice as long when it cannot hold ``need`` entries."""
    if need <= buf.shape[0]:
        return buf
    new = np.empty(max(need, 2 * buf.shape[0]), dtype=buf.dtype)
    new[: buf.shape[0]] = buf
    return new


@nb.njit(cache=True)
def grow_rows(buf: np.ndarray, need: int) -> np.ndarray:
    """buf (N, C), or a copy with at least twice the rows when it cannot hold ``need``."""
    if need <= buf.shape[0]:
        return buf
    new = np.empty((max(need, 2 * buf.shape[0]), buf.shape[1]), dtype=buf.dtype)
    new[: buf.shape[0]] = buf
    return new


@nb.njit(cache=True)
def compact(buf: np.ndarray, start: int, end: int) -> int:
    """Sort buf[start:end] and drop repeats in place; -> new end."""
    if end - start <= 1:
        return end
    seg = np.sort(buf[start:end])
    n = start
    for i in range(seg.shape[0]):
        if i == 0 or seg[i] != seg[i - 1]:
            buf[n] = seg[i]
            n += 1
    return n
