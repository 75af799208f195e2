"""Pose equations of four contacts when some edges are arcs (SPEC 9), vectorised.

A peg touching a line puts its centre ``q`` (part frame) on the offset line
``n . q = h``; touching an arc, on the circle ``|q - C| = rho`` with
``rho = R + s r``. Write ``e = R(theta)^T e_x`` and ``H_k`` for the holes (without
the jaw offset). Two pegs on one jaw (the *driver* pair, which has an arc) satisfy
``q2 - q1 = R^T (H2 - H1) = v(theta)``, so for each theta ``q1`` is an intersection
of the first curve with the second moved by ``-v``:

* circle / line: ``q1 = (U + sigma sqrt(D) Y) / W`` with ``W = 1``;
* circle / circle: the same form with ``W = 2 |Delta|^2`` (``Delta = C2 - v - C1``).

``U, Y, W, D`` are trigonometric polynomials in theta and ``sigma = +-1`` picks the
branch. The other pegs follow: on the passenger jaw (Type I) ``q = q1 + R^T (H -
H1) + s_rel e``, and ``s_rel`` is eliminated with one passenger contact (a line's
equation, or the radical line of two circles), which leaves one *residual*
``F_sigma(theta)`` whose zeros are the poses; every division is cleared by
multiplying with a factor (``W``, ``n.e``, ``k``) that is a trig polynomial, so ``F``
is a polynomial in ``cos, sin`` and ``sqrt(D)``. Type II has the third left peg as
the passenger and no offset; the right peg then gives ``s`` (one or two values).

Two root finders use the same residuals:

* :func:`sampled_roots` (the reference): dense sampling of theta on each branch,
  bracketing of sign changes (and, on a finer grid, next to the branch ends, where
  ``D = 0`` and the two branches meet: roots beside a tangency),
  a search for dips of ``|F|`` that touch zero without a sign change (tangent
  poses), then bisection.
* :func:`exact_poses` (the fast enumerator): the *norm* ``g = F_+ F_-`` equals
  ``P^2 - Q^2 D`` when ``F = P + sigma Q sqrt(D)``, a trigonometric polynomial of a
  degree known per pattern (``System.degree``); every real root of either branch is
  a root of ``g``. ``g`` is interpolated exactly from 16 to 64 samples (FFT), and all roots
  of ``z^d g(z)`` (``z = e^{i theta}``) come from a real companion matrix (of g in
  the Cayley coordinate ``x = tan((theta - a) / 2)``: :func:`circle_roots`); those within
  the tolerance's ``root_window`` of the unit circle are carried to poses on both
  branches and polished by Newton on the original contact equations (smooth in the
  pose, unlike ``F`` next to a tangency, where ``F`` moves like ``sqrt(D)``), and a
  pose is kept only when its contact residuals are within ``eps``. Next to a root of
  ``D`` (a tangent driver pair), where ``g``'s values can sink below its coefficients'
  rounding, both branches are also searched by interval subdivision
  (:func:`end_estimates`): a cell is dropped only when an enclosure of ``F`` over it
  excludes zero, so every root there gets a start within a cell's width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np
from numba import types
from numba.extending import overload

from enumerator.pose import wrap_angle
from enumerator.tolerance import (
    FLOAT_REL,
    NEWTON_CONVERGED_REL,
    SAME_CENTRE_REL,
    TINY,
    Tolerance,
)

# Trig degree of the norm g per (kind, driver is circle/circle, passenger pattern);
# counted with sqrt(D) as degree 1 (D has degree 2): see the module docstring.
N_FFT = 64  # > 2 * 16 + 1: every norm below is interpolated exactly
SAMPLES = 2048  # reference: theta samples per full turn
BISECT = 60
NEWTON = 16  # exact: Newton steps on the original equations from each estimate
NULL_ITER = 2  # exact: inverse-iteration steps for the null vector of a deflation's start
NEWTON_MORE = 48  # ... and more on the accepted ones (linear convergence at a double root)
DEFLATE_STEPS = 8  # Gauss-Newton steps on the deflated equations at a double root
END_SAMPLES = 256  # reference: samples between a branch end and its last sample
END_CELLS = 256  # exact: most cells per level in a tangency window (bounds the work)
CHUNK_SAMPLED = 64  # candidates sampled at once (memory: CHUNK x SAMPLES per array)
CHUNK_EXACT = 4096

# passenger patterns
P_LL, P_LC, P_CC, P_VERT, P_L, P_C = range(6)


@dataclass
class System:
    """A batch of M candidates reduced to driver / passenger form (part frame).

    Driver peg 1 is always on a circle (c1, r1); driver peg 2 is a line (n2, h2) or
    a circle (c2, r2) per ``cc``. Passenger pegs 3 (and 4 for Type I) are lines or
    circles per ``pat``. H1..H4 (M, 2) holes (world, without the jaw offset).
    ``kind`` 1 or 2, ``right_driver`` (M,) for Type I: the driver is the right pair.
    For Type II the fourth (right) peg is line ``n4, h4`` or circle ``c4, r4`` per
    ``arc4``.
    """

    kind: np.ndarray
    cc: np.ndarray
    pat: np.ndarray
    right_driver: np.ndarray
    arc4: np.ndarray
    c1: np.ndarray
    r1: np.ndarray
    n2: np.ndarray
    h2: np.ndarray
    c2: np.ndarray
    r2: np.ndarray
    n3: np.ndarray
    h3: np.ndarray
    c3: np.ndarray
    r3: np.ndarray
    n4: np.ndarray
    h4: np.ndarray
    c4: np.ndarray
    r4: np.ndarray
    H1: np.ndarray
    H2: np.ndarray
    H3: np.ndarray
    H4: np.ndarray
    # the pegs as given (M, P, ...), for the original equations (exact finder)
    p_arc: np.ndarray
    p_n: np.ndarray
    p_h: np.ndarray
    p_c: np.ndarray
    p_rho: np.ndarray
    p_hole: np.ndarray

    def __len__(self) -> int:
        return len(self.kind)

    def take(self, idx: np.ndarray) -> System:
        return System(**{f: getattr(self, f)[idx] for f in self.__dataclass_fields__})

    @property
    def degree(self) -> np.ndarray:
        """(M,) trig degree bound of the norm ``F_+ F_-``."""
        w = self.cc.astype(int)
        deg = np.select(
            [self.pat == P_LL, self.pat == P_LC, self.pat == P_CC, self.pat == P_VERT,
             self.pat == P_L],
            [2 * w + 4, 4 * w + 8, 4 * w + 12, 2 * w + 4, 2 * w + 2],
            4 * w + 4,
        )  # fmt: skip
        return deg


def _rt(v: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """R(theta)^T v for v (M, 2) and c, s (M, T) -> (M, T, 2)."""
    x, y = v[:, None, 0], v[:, None, 1]
    return np.stack([c * x + s * y, -s * x + c * y], axis=-1)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _b(v: np.ndarray) -> np.ndarray:
    """(M, ...) per-row constants broadcast against (M, T, ...)."""
    return v[:, None]


def driver(sy: System, theta: np.ndarray) -> tuple[np.ndarray, ...]:
    """W (M, T), U (M, T, 2), Y (M, T, 2), D (M, T) with q1 = (U + sigma sqrt(D) Y) / W."""
    c, s = np.cos(theta), np.sin(theta)
    v = _rt(sy.H2 - sy.H1, c, s)
    c1, r1 = _b(sy.c1), _b(sy.r1)
    parts = []
    if not sy.cc.all() or not len(sy):
        # circle / line: q2 = p2 + lam d2 on the line, |q2 - v - c1| = r1
        n2 = _b(sy.n2)
        d2 = np.stack([-n2[..., 1], n2[..., 0]], -1)
        p2 = _b(sy.h2)[..., None] * n2
        w = p2 - v - c1
        beta = _dot(d2, w)
        D_l = beta**2 - _dot(w, w) + r1**2
        U_l = p2 - v - beta[..., None] * d2
        Y_l = np.broadcast_to(d2, U_l.shape)
        parts.append((np.ones_like(D_l), U_l, Y_l, D_l))
    if sy.cc.any():
        # circle / circle: q on circle (c1, r1) and circle (c2 - v, r2)
        delta = _b(sy.c2) - v - c1
        G = _dot(delta, delta)
        alpha = G + r1**2 - _b(sy.r2) ** 2
        D_c = 4 * r1**2 * G - alpha**2
        U_c = 2 * G[..., None] * c1 + alpha[..., None] * delta
        Y_c = np.stack([-delta[..., 1], delta[..., 0]], -1)
        parts.append((2 * G, U_c, Y_c, D_c))
    if len(parts) == 1:
        return parts[0]
    (Wl, Ul, Yl, Dl), (Wc, Uc, Yc, Dc) = parts
    cc = _b(sy.cc)
    return (
        np.where(cc, Wc, Wl),
        np.where(cc[..., None], Uc, Ul),
        np.where(cc[..., None], Yc, Yl),
        np.where(cc, Dc, Dl),
    )


def _passenger_terms(sy: System, theta: np.ndarray, sigma: float) -> tuple[np.ndarray, ...]:
    c, s = np.cos(theta), np.sin(theta)
    W, U, Y, D = driver(sy, theta)
    root = np.sqrt(D.astype(complex)) if (D < 0).any() else np.sqrt(D)
    num1 = U + sigma * root[..., None] * Y  # W q1
    e = np.stack([c, -s], -1)
    A3 = num1 + W[..., None] * _rt(sy.H3 - sy.H1, c, s)  # W A3
    A4 = num1 + W[..., None] * _rt(sy.H4 - sy.H1, c, s)
    return W, num1, A3, A4, e, c, s


def residual(sy: System, theta: np.ndarray, sigma: float) -> np.ndarray:
    """Branch residual F_sigma (M, T) at angles theta (M, T); complex where D < 0."""
    W, _, A3, A4, e, c, s = _passenger_terms(sy, theta, sigma)
    n3, h3, c3, r3 = _b(sy.n3), _b(sy.h3), _b(sy.c3), _b(sy.r3)
    n4, h4, c4, r4 = _b(sy.n4), _b(sy.h4), _b(sy.c4), _b(sy.r4)
    present = set(np.unique(sy.pat).tolist())
    pat = _b(sy.pat)
    out = np.zeros(np.broadcast_shapes(theta.shape, W.shape), dtype=A3.dtype)

    def put(which: int, value: np.ndarray) -> None:
        nonlocal out
        out = value if len(present) == 1 else np.where(pat == which, value, out)

    if P_LL in present or P_LC in present:
        ne3 = _dot(n3, e)
    if P_LL in present:
        # Type I, two passenger lines: s from line 3, residual of line 4, times W (n3.e)
        ne4 = _dot(n4, e)
        put(P_LL, ne3 * (_dot(n4, A4) - h4 * W) - ne4 * (_dot(n3, A3) - h3 * W))
    if P_LC in present:
        # line 3 and circle 4: s = (h3 W - n3.A3) / (W n3.e)
        X4 = A4 - W[..., None] * c4  # W (A4 - c4)
        V = ne3[..., None] * X4 + (h3 * W - _dot(n3, A3))[..., None] * e
        put(P_LC, _dot(V, V) - r4**2 * (W * ne3) ** 2)
    if P_CC in present or P_VERT in present:
        X3 = A3 - W[..., None] * c3
        X4 = A4 - W[..., None] * c4
        # two circles: s from their radical line, k s 2W = N'
        d34 = _rt(sy.H3 - sy.H4, c, s) - (c3 - c4)  # X3/W - X4/W, no driver in it
        Np = _dot(-d34, X3 + X4) + (r3**2 - r4**2) * W
        if P_CC in present:
            k = _dot(e, d34)
            V = 2 * k[..., None] * X3 + Np[..., None] * e
            put(P_CC, _dot(V, V) - r3**2 * (2 * W * k) ** 2)
        if P_VERT in present:
            # both on one circle, holes in one column: k = 0, the theta equation is N' = 0
            put(P_VERT, Np)
    if P_L in present:
        # Type II: the third left peg on a line or a circle, no offset
        put(P_L, _dot(n3, A3) - h3 * W)
    if P_C in present:
        X3 = A3 - W[..., None] * c3
        put(P_C, _dot(X3, X3) - r3**2 * W**2)
    return out


@nb.njit(cache=True, inline="always")
def _driver_at(
    cc: bool, c1: np.ndarray, r1: float, n2: np.ndarray, h2: float, c2: np.ndarray,
    r2: float, H1: np.ndarray, H2: np.ndarray, c: float, s: float,
) -> tuple[float, float, float, float, float, float]:  # fmt: skip
    """W, U, Y, D of :func:`driver` at one angle (cos c, sin s), compiled."""
    dx, dy = H2[0] - H1[0], H2[1] - H1[1]
    vx, vy = c * dx + s * dy, -s * dx + c * dy
    if cc:
        ex_, ey_ = c2[0] - vx - c1[0], c2[1] - vy - c1[1]
        G = ex_ * ex_ + ey_ * ey_
        alpha = G + r1 * r1 - r2 * r2
        D = 4 * r1 * r1 * G - alpha * alpha
        return 2 * G, 2 * G * c1[0] + alpha * ex_, 2 * G * c1[1] + alpha * ey_, -ey_, ex_, D
    d2x, d2y = -n2[1], n2[0]
    p2x, p2y = h2 * n2[0], h2 * n2[1]
    wx, wy = p2x - vx - c1[0], p2y - vy - c1[1]
    beta = d2x * wx + d2y * wy
    D = beta * beta - (wx * wx + wy * wy) + r1 * r1
    return 1.0, p2x - vx - beta * d2x, p2y - vy - beta * d2y, d2x, d2y, D


@nb.njit(cache=True, inline="always")
def _branch(
    cc: bool, pat: int, c1: np.ndarray, r1: float, n2: np.ndarray, h2: float, c2: np.ndarray,
    r2: float, n3: np.ndarray, h3: float, c3: np.ndarray, r3: float, n4: np.ndarray,
    h4: float, c4: np.ndarray, r4: float, H1: np.ndarray, H2: np.ndarray, H3: np.ndarray,
    H4: np.ndarray, th: float, sigma: float,
) -> tuple[complex, float]:  # fmt: skip
    """F_sigma and D of one candidate at one angle: the compiled twin of
    :func:`residual` and :func:`driver` (same formulas, tested equal)."""
    c, s = math.cos(th), math.sin(th)
    W, Ux, Uy, Yx, Yy, D = _driver_at(cc, c1, r1, n2, h2, c2, r2, H1, H2, c, s)
    root = sigma * (complex(math.sqrt(D)) if D >= 0 else complex(0.0, math.sqrt(-D)))
    nx, ny = Ux + root * Yx, Uy + root * Yy  # W q1
    ex, ey = c, -s
    d3x, d3y = H3[0] - H1[0], H3[1] - H1[1]
    d4x, d4y = H4[0] - H1[0], H4[1] - H1[1]
    A3x = nx + W * (c * d3x + s * d3y)
    A3y = ny + W * (-s * d3x + c * d3y)
    A4x = nx + W * (c * d4x + s * d4y)
    A4y = ny + W * (-s * d4x + c * d4y)
    if pat == 0:  # P_LL
        ne3 = n3[0] * ex + n3[1] * ey
        ne4 = n4[0] * ex + n4[1] * ey
        F = ne3 * (n4[0] * A4x + n4[1] * A4y - h4 * W) - ne4 * (n3[0] * A3x + n3[1] * A3y - h3 * W)
    elif pat == 1:  # P_LC
        ne3 = n3[0] * ex + n3[1] * ey
        X4x, X4y = A4x - W * c4[0], A4y - W * c4[1]
        k = h3 * W - (n3[0] * A3x + n3[1] * A3y)
        Vx, Vy = ne3 * X4x + k * ex, ne3 * X4y + k * ey
        F = Vx * Vx + Vy * Vy - r4 * r4 * (W * ne3) ** 2
    elif pat == 2 or pat == 3:  # P_CC, P_VERT
        X3x, X3y = A3x - W * c3[0], A3y - W * c3[1]
        X4x, X4y = A4x - W * c4[0], A4y - W * c4[1]
        hx, hy = H3[0] - H4[0], H3[1] - H4[1]
        g34x = c * hx + s * hy - (c3[0] - c4[0])
        g34y = -s * hx + c * hy - (c3[1] - c4[1])
        Np = -(g34x * (X3x + X4x) + g34y * (X3y + X4y)) + (r3 * r3 - r4 * r4) * W
        if pat == 2:
            k = ex * g34x + ey * g34y
            Vx, Vy = 2 * k * X3x + Np * ex, 2 * k * X3y + Np * ey
            F = Vx * Vx + Vy * Vy - r3 * r3 * (2 * W * k) ** 2
        else:
            F = Np
    elif pat == 4:  # P_L
        F = n3[0] * A3x + n3[1] * A3y - h3 * W
    else:  # P_C
        X3x, X3y = A3x - W * c3[0], A3y - W * c3[1]
        F = X3x * X3x + X3y * X3y - r3 * r3 * W * W
    return complex(F), D


@nb.njit(cache=True)
def branch_values(
    cc: np.ndarray, pat: np.ndarray, c1: np.ndarray, r1: np.ndarray, n2: np.ndarray,
    h2: np.ndarray, c2: np.ndarray, r2: np.ndarray, n3: np.ndarray, h3: np.ndarray,
    c3: np.ndarray, r3: np.ndarray, n4: np.ndarray, h4: np.ndarray, c4: np.ndarray,
    r4: np.ndarray, H1: np.ndarray, H2: np.ndarray, H3: np.ndarray, H4: np.ndarray,
    rows: np.ndarray, theta: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Both branch residuals and D at angles: rows (K,), theta (K, T) ->
    F_+ (K, T) complex, F_- (K, T) complex, D (K, T)."""
    K, T = theta.shape
    fp = np.empty((K, T), dtype=np.complex128)
    fm = np.empty((K, T), dtype=np.complex128)
    D = np.empty((K, T))
    for i in range(K):
        m = rows[i]
        # one row's views, taken once (not per sample: they dominate the cost)
        c1m, n2m, c2m, n3m, c3m, n4m, c4m = c1[m], n2[m], c2[m], n3[m], c3[m], n4[m], c4[m]
        H1m, H2m, H3m, H4m = H1[m], H2[m], H3[m], H4[m]
        for j in range(T):
            for sv in (1.0, -1.0):
                F, d = _branch(
                    cc[m], pat[m], c1m, r1[m], n2m, h2[m], c2m, r2[m], n3m, h3[m],
                    c3m, r3[m], n4m, h4[m], c4m, r4[m], H1m, H2m, H3m, H4m,
                    theta[i, j], sv,
                )  # fmt: skip
                if sv > 0:
                    fp[i, j] = F
                else:
                    fm[i, j] = F
            D[i, j] = d
    return fp, fm, D


def branches(
    sy: System, rows: np.ndarray, theta: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`branch_values` of a system: rows (K,), theta (K, T) -> F_+, F_-, D (K, T)."""
    return branch_values(  # type: ignore[call-arg]
        *kernel_fields(sy),
        np.ascontiguousarray(rows, dtype=np.int64),
        np.ascontiguousarray(theta, dtype=float),
    )


def kernel_fields(sy: System) -> list[np.ndarray]:
    """The system's arrays as the compiled kernels take them (made once per system:
    the sampled finder calls the kernels many times on one system)."""
    got = sy.__dict__.get("_kernel_fields")
    if got is None:
        got = [np.ascontiguousarray(getattr(sy, k)) for k in _BRANCH_FIELDS]
        got[0] = got[0].astype(np.bool_)
        got[1] = got[1].astype(np.int64)
        sy.__dict__["_kernel_fields"] = got
    return got


_BRANCH_FIELDS = (
    "cc", "pat", "c1", "r1", "n2", "h2", "c2", "r2", "n3", "h3", "c3", "r3", "n4", "h4",
    "c4", "r4", "H1", "H2", "H3", "H4",
)  # fmt: skip


def recover(
    sy: System, rows: np.ndarray, theta: np.ndarray, sigma: np.ndarray, tol: Tolerance
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Translation and offset at roots: rows (K,), theta (K,), sigma (K,) ->
    t (K, 2, 2), s (K, 2), ok (K, 2) (:func:`recover_kernel`)."""
    return recover_kernel(  # type: ignore[call-arg]
        *kernel_fields(sy),  # type: ignore[arg-type]
        sy.kind, sy.right_driver, np.ascontiguousarray(rows, np.int64),
        np.ascontiguousarray(theta, float), np.ascontiguousarray(sigma, float),
        tol.real_slack,
    )  # fmt: skip


@nb.njit(cache=True, error_model="numpy")
def recover_kernel(
    cc: np.ndarray, pat: np.ndarray, c1: np.ndarray, r1: np.ndarray, n2: np.ndarray,
    h2: np.ndarray, c2: np.ndarray, r2: np.ndarray, n3: np.ndarray, h3: np.ndarray,
    c3: np.ndarray, r3: np.ndarray, n4: np.ndarray, h4: np.ndarray, c4: np.ndarray,
    r4: np.ndarray, H1: np.ndarray, H2: np.ndarray, H3: np.ndarray, H4: np.ndarray,
    kind: np.ndarray, right_driver: np.ndarray, rows: np.ndarray, theta: np.ndarray,
    sigma: np.ndarray, real_slack: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """The pose's translation and jaw offset at a root of a branch: rows (K,),
    theta (K,), sigma (K,) -> t (K, 2, 2), s (K, 2), ok (K, 2), two per root where a
    circle gives two offsets (Type I, both passengers on one circle in one column:
    :data:`P_VERT`; a discriminant short of zero by ``real_slack`` of its scale still
    gives them), else the first; not ok where a division is by zero or the result
    not finite. The driver's intersection ``q1 = (U + sigma sqrt(D) Y) / W``, then
    the passenger contact fixes ``s_rel`` (a line's equation, the radical line of two
    circles, or a circle through the passenger); Type II gets 0 (its right peg's
    offset comes from :func:`arc_offset` or :func:`enumerator.pose.type2_offset`); a
    right driver's left jaw sits at ``-s_rel`` and the part moves with the frame."""
    K = rows.shape[0]
    t = np.empty((K, 2, 2))
    s_out = np.empty((K, 2))
    ok = np.zeros((K, 2), dtype=np.bool_)
    for i in range(K):
        m = rows[i]
        c, sn = math.cos(theta[i]), math.sin(theta[i])
        W, Ux, Uy, Yx, Yy, D = _driver_at(
            cc[m], c1[m], r1[m], n2[m], h2[m], c2[m], r2[m], H1[m], H2[m], c, sn
        )
        rt = sigma[i] * math.sqrt(max(D, 0.0))
        q1x, q1y = (Ux + rt * Yx) / W, (Uy + rt * Yy) / W
        tdx = H1[m, 0] - (c * q1x - sn * q1y)  # part translation in the driver's frame
        tdy = H1[m, 1] - (sn * q1x + c * q1y)
        ex, ey = c, -sn
        d3x, d3y = H3[m, 0] - H1[m, 0], H3[m, 1] - H1[m, 1]
        d4x, d4y = H4[m, 0] - H1[m, 0], H4[m, 1] - H1[m, 1]
        A3x, A3y = q1x + (c * d3x + sn * d3y), q1y + (-sn * d3x + c * d3y)
        A4x, A4y = q1x + (c * d4x + sn * d4y), q1y + (-sn * d4x + c * d4y)
        p = pat[m]
        sr0, sr1, ok0, ok1 = 0.0, 0.0, True, False
        if kind[m] == 1:
            if p == P_LL or p == P_LC:
                sr0 = (h3[m] - (n3[m, 0] * A3x + n3[m, 1] * A3y)) / (n3[m, 0] * ex + n3[m, 1] * ey)
                sr1 = sr0
            else:
                X3x, X3y = A3x - c3[m, 0], A3y - c3[m, 1]
                X4x, X4y = A4x - c4[m, 0], A4y - c4[m, 1]
                if p == P_CC:
                    k = ex * (X3x - X4x) + ey * (X3y - X4y)
                    sr0 = (
                        (X4x * X4x + X4y * X4y) - (X3x * X3x + X3y * X3y) - r4[m] ** 2
                        + r3[m] ** 2
                    ) / (2 * k)  # fmt: skip
                    sr1 = sr0
                else:
                    # s on a circle through the passenger (vertical) or the fourth peg
                    Xx, Xy, rr = (X3x, X3y, r3[m]) if p == P_VERT else (X4x, X4y, r4[m])
                    b_ = ex * Xx + ey * Xy
                    disc = b_ * b_ - (Xx * Xx + Xy * Xy) + rr * rr
                    root = math.sqrt(max(disc, 0.0))
                    sr0, sr1 = -b_ + root, -b_ - root
                    if p == P_VERT:
                        ok0 = ok1 = disc >= -real_slack * max(rr * rr, 1.0)
        rd = right_driver[m] and kind[m] == 1
        for j in range(2):
            sr = sr0 if j == 0 else sr1
            so = -sr if rd else sr
            tx = tdx - sr if rd else tdx
            t[i, j, 0], t[i, j, 1], s_out[i, j] = tx, tdy, so
            fin = math.isfinite(so) and math.isfinite(tx) and math.isfinite(tdy)
            ok[i, j] = (ok0 if j == 0 else ok1) and fin
    return t, s_out, ok


# ------------------------------------------------------------- interval enclosures
# Intervals are (lo, hi) pairs of floats. Each operation rounds to nearest, so its
# error is at most 2^-53 of its result: widening both bounds by IV_ROUND of their
# magnitude keeps the exact result inside (underflow aside), and the enclosures below
# contain every real value of the formula over the cell.
#
# A *pair* (value, slope) of two intervals encloses a quantity over the cell and its
# derivative in theta there (forward mode: cos' = -sin, sin' = cos, then the product
# and chain rules). The operations _iadd, _isub, _imul, _isq, _ik, _ineg, _isqrt and
# _iconst take intervals, pairs or one of each (an interval alone is a constant: slope
# 0), so the formulas are written once: on intervals they give the natural enclosure,
# on pairs also an enclosure of the derivative, for the mean-value form
# (:func:`_mean_value`). numba compiles each formula once per kind of argument.
IV_ROUND = 2 * FLOAT_REL  # twice the unit roundoff 2^-53: room for the library's cos and sqrt
Iv = tuple[float, float]


@nb.njit(cache=True, inline="always")
def _iw(lo: float, hi: float) -> Iv:
    return lo - abs(lo) * IV_ROUND, hi + abs(hi) * IV_ROUND


@nb.njit(cache=True, inline="always")
def _ip(x: float) -> Iv:
    return (x, x)


@nb.njit(cache=True, inline="always")
def _v_add(a: Iv, b: Iv) -> Iv:
    return _iw(a[0] + b[0], a[1] + b[1])


@nb.njit(cache=True, inline="always")
def _v_sub(a: Iv, b: Iv) -> Iv:
    return _iw(a[0] - b[1], a[1] - b[0])


@nb.njit(cache=True, inline="always")
def _v_mul(a: Iv, b: Iv) -> Iv:
    p, q, r, s = a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1]
    return _iw(min(min(p, q), min(r, s)), max(max(p, q), max(r, s)))


@nb.njit(cache=True, inline="always")
def _v_sq(a: Iv) -> Iv:
    lo, hi = a[0] * a[0], a[1] * a[1]
    if a[0] <= 0.0 <= a[1]:
        return _iw(0.0, max(lo, hi))
    return _iw(min(lo, hi), max(lo, hi))


@nb.njit(cache=True, inline="always")
def _v_k(k: float, a: Iv) -> Iv:
    return _iw(min(k * a[0], k * a[1]), max(k * a[0], k * a[1]))


@nb.njit(cache=True, inline="always")
def _v_neg(a: Iv) -> Iv:
    return (-a[1], -a[0])


@nb.njit(cache=True, inline="always")
def _v_sqrt(a: Iv) -> Iv:
    """sqrt of the part of a that is >= 0 (a discriminant: below 0 no real point)."""
    return _iw(math.sqrt(max(a[0], 0.0)), math.sqrt(max(a[1], 0.0)))


Pair = tuple[Iv, Iv]


@nb.njit(cache=True, inline="always")
def _p_add(a: Pair, b: Pair) -> Pair:
    return _v_add(a[0], b[0]), _v_add(a[1], b[1])


@nb.njit(cache=True, inline="always")
def _p_sub(a: Pair, b: Pair) -> Pair:
    return _v_sub(a[0], b[0]), _v_sub(a[1], b[1])


@nb.njit(cache=True, inline="always")
def _p_mul(a: Pair, b: Pair) -> Pair:
    return _v_mul(a[0], b[0]), _v_add(_v_mul(a[1], b[0]), _v_mul(a[0], b[1]))


@nb.njit(cache=True, inline="always")
def _p_sq(a: Pair) -> Pair:
    return _v_sq(a[0]), _v_k(2.0, _v_mul(a[0], a[1]))


@nb.njit(cache=True, inline="always")
def _p_k(k: float, a: Pair) -> Pair:
    return _v_k(k, a[0]), _v_k(k, a[1])


@nb.njit(cache=True, inline="always")
def _p_neg(a: Pair) -> Pair:
    return _v_neg(a[0]), _v_neg(a[1])


@nb.njit(cache=True, inline="always")
def _p_sqrt(a: Pair) -> Pair:
    """sqrt(a) and its slope a' / (2 sqrt(a)), for a > 0 over the cell only (the slope
    is unbounded where a reaches 0: :func:`_mean_value` tests it first)."""
    rt = _v_sqrt(a[0])
    return rt, _v_mul(a[1], _iw(0.5 / rt[1], 0.5 / rt[0]))


_IV, _PAIR = 1, 2


def _kind(t: Any) -> int:
    """At typing: _IV for an interval's numba type, _PAIR for a pair's, else 0."""
    if isinstance(t, types.UniTuple) and t.count == 2:
        if isinstance(t.dtype, types.Float):
            return _IV
        if isinstance(t.dtype, types.UniTuple):
            return _PAIR
    return 0


def _binary(a: Any, b: Any, on_iv: Any, on_pair: Any) -> Any:
    """The implementation of a binary operation for these argument types (an interval
    beside a pair is a constant: its slope is 0)."""
    ka, kb = _kind(a), _kind(b)
    if ka == kb == _IV:
        return lambda a, b: on_iv(a, b)
    if ka == kb == _PAIR:
        return lambda a, b: on_pair(a, b)
    if ka == _PAIR and kb == _IV:
        return lambda a, b: on_pair(a, (b, (0.0, 0.0)))
    if ka == _IV and kb == _PAIR:
        return lambda a, b: on_pair((a, (0.0, 0.0)), b)
    return None


def _unary(a: Any, on_iv: Any, on_pair: Any) -> Any:
    ka = _kind(a)
    if ka == _IV:
        return lambda a: on_iv(a)
    if ka == _PAIR:
        return lambda a: on_pair(a)
    return None


def _iadd(a: Any, b: Any) -> Any:
    """a + b; this and the operations below run in compiled code only."""
    raise NotImplementedError


def _isub(a: Any, b: Any) -> Any:
    raise NotImplementedError


def _imul(a: Any, b: Any) -> Any:
    raise NotImplementedError


def _isq(a: Any) -> Any:
    raise NotImplementedError


def _ineg(a: Any) -> Any:
    raise NotImplementedError


def _isqrt(a: Any) -> Any:
    raise NotImplementedError


def _ik(k: float, a: Any) -> Any:
    """k * a for a float k."""
    raise NotImplementedError


def _iconst(x: float, like: Any) -> Any:
    """The constant x as the kind of ``like`` (interval or pair)."""
    raise NotImplementedError


@overload(_iadd)
def _ov_iadd(a, b):
    return _binary(a, b, _v_add, _p_add)


@overload(_isub)
def _ov_isub(a, b):
    return _binary(a, b, _v_sub, _p_sub)


@overload(_imul)
def _ov_imul(a, b):
    return _binary(a, b, _v_mul, _p_mul)


@overload(_isq)
def _ov_isq(a):
    return _unary(a, _v_sq, _p_sq)


@overload(_ineg)
def _ov_ineg(a):
    return _unary(a, _v_neg, _p_neg)


@overload(_isqrt)
def _ov_isqrt(a):
    return _unary(a, _v_sqrt, _p_sqrt)


@overload(_ik)
def _ov_ik(k, a):
    if _kind(a) == _IV:
        return lambda k, a: _v_k(k, a)
    if _kind(a) == _PAIR:
        return lambda k, a: _p_k(k, a)
    return None


@overload(_iconst)
def _ov_iconst(x, like):
    if _kind(like) == _IV:
        return lambda x, like: (x, x)
    if _kind(like) == _PAIR:
        return lambda x, like: ((x, x), (0.0, 0.0))
    return None


@nb.njit(cache=True, inline="always")
def _meet(a: Iv, b: Iv) -> Iv:
    """The intersection of two enclosures of one set of values."""
    return max(a[0], b[0]), min(a[1], b[1])


@nb.njit(cache=True, inline="always")
def _mid_radius(lo: float, hi: float) -> tuple[float, float]:
    """The cell's midpoint m and a bound r >= |theta - m| over it."""
    m = 0.5 * (lo + hi)
    return m, _iw(0.0, max(m - lo, hi - m))[1]


@nb.njit(cache=True)
def _icos(a: float, b: float) -> Iv:
    """cos over [a, b]: the end values, and -1 / 1 where a multiple of pi lies inside."""
    ca, cb = math.cos(a), math.cos(b)
    lo, hi = min(ca, cb), max(ca, cb)
    k = math.ceil(a / math.pi)
    while k * math.pi <= b:
        if k % 2 == 0:
            hi = 1.0
        else:
            lo = -1.0
        k += 1
    return max(lo - 2 * IV_ROUND, -1.0), min(hi + 2 * IV_ROUND, 1.0)


@nb.njit(cache=True)
def _driver_enclosure(
    cc: bool, c1: np.ndarray, r1: float, n2: np.ndarray, h2: float, c2: np.ndarray,
    r2: float, dx: float, dy: float, c: Any, s: Any,
) -> tuple[Any, ...]:  # fmt: skip
    """Enclosures of D, W, U, Y of :func:`_branch` for cos, sin in the intervals c, s
    (holes' offset ``(dx, dy)``): every value of theirs there lies in the result. On
    pairs (c, s with their slopes) the results are pairs."""
    vx = _iadd(_ik(dx, c), _ik(dy, s))
    vy = _iadd(_ik(-dx, s), _ik(dy, c))
    if cc:
        ex_ = _isub(_isub(_ip(c2[0]), _ip(c1[0])), vx)
        ey_ = _isub(_isub(_ip(c2[1]), _ip(c1[1])), vy)
        G = _iadd(_isq(ex_), _isq(ey_))
        alpha = _iadd(G, _isub(_isq(_ip(r1)), _isq(_ip(r2))))
        D = _isub(_imul(_ik(4.0, _isq(_ip(r1))), G), _isq(alpha))
        W = _ik(2.0, G)
        Ux = _iadd(_ik(c1[0], W), _imul(alpha, ex_))
        Uy = _iadd(_ik(c1[1], W), _imul(alpha, ey_))
        return D, W, Ux, Uy, _ineg(ey_), ex_
    d2x, d2y = -n2[1], n2[0]
    wx = _isub(_isub(_ik(h2, _ip(n2[0])), _ip(c1[0])), vx)
    wy = _isub(_isub(_ik(h2, _ip(n2[1])), _ip(c1[1])), vy)
    beta = _iadd(_ik(d2x, wx), _ik(d2y, wy))
    D = _iadd(_isub(_isq(beta), _iadd(_isq(wx), _isq(wy))), _isq(_ip(r1)))
    Ux = _isub(_isub(_ik(h2, _ip(n2[0])), vx), _ik(d2x, beta))
    Uy = _isub(_isub(_ik(h2, _ip(n2[1])), vy), _ik(d2y, beta))
    return D, _iconst(1.0, c), Ux, Uy, _iconst(d2x, c), _iconst(d2y, c)


@nb.njit(cache=True)
def _d_slope(
    cc: bool, c1: np.ndarray, r1: float, n2: np.ndarray, h2: float, c2: np.ndarray,
    r2: float, dx: float, dy: float, c: Iv, s: Iv,
) -> Iv:  # fmt: skip
    """An enclosure of D' for cos, sin in the intervals c, s, written without the
    cancellation of D's own formula (see :func:`_d_enclosure`): ``v`` turns as
    ``dv/dtheta = (v_y, -v_x)``; with ``p = h2 n2 - c1`` (line)
    ``D' = 2 (beta beta' - (p_y v_x - p_x v_y))``, and with ``a = c2 - c1`` (circles)
    ``D' = 2 (4 r1^2 - 2 alpha) (a_y v_x - a_x v_y)``."""
    vx = _iadd(_ik(dx, c), _ik(dy, s))
    vy = _iadd(_ik(-dx, s), _ik(dy, c))
    # constants computed in floats enter as intervals (their rounding enclosed)
    if cc:
        ax, ay = _isub(_ip(c2[0]), _ip(c1[0])), _isub(_ip(c2[1]), _ip(c1[1]))
        G = _iadd(_isq(_isub(ax, vx)), _isq(_isub(ay, vy)))
        alpha = _iadd(G, _isub(_isq(_ip(r1)), _isq(_ip(r2))))
        turn = _isub(_imul(ay, vx), _imul(ax, vy))
        return _ik(2.0, _imul(_isub(_ik(4.0, _isq(_ip(r1))), _ik(2.0, alpha)), turn))
    d2x, d2y = -n2[1], n2[0]
    px = _isub(_ik(h2, _ip(n2[0])), _ip(c1[0]))
    py = _isub(_ik(h2, _ip(n2[1])), _ip(c1[1]))
    beta = _iadd(_ik(d2x, _isub(px, vx)), _ik(d2y, _isub(py, vy)))
    dbeta = _iadd(_ik(-d2x, vy), _ik(d2y, vx))  # d2 . dw, dw = -dv = (-v_y, v_x)
    return _ik(2.0, _isub(_imul(beta, dbeta), _isub(_imul(py, vx), _imul(px, vy))))


@nb.njit(cache=True)
def _d_enclosure(
    cc: bool, c1: np.ndarray, r1: float, n2: np.ndarray, h2: float, c2: np.ndarray,
    r2: float, dx: float, dy: float, lo: float, hi: float, c: Iv, s: Iv,
) -> Iv:  # fmt: skip
    """An enclosure of D over theta in [lo, hi] by the mean value theorem (c, s: cos
    and sin over the cell, as :func:`_icos` gives them).

    ``D(theta) = D(m) + D'(xi) (theta - m)`` for some ``xi`` in the cell, so D lies in
    ``D([m]) + D'([lo, hi]) [-r, r]`` (``m`` the midpoint, ``r`` bounds ``|theta - m|``).
    The plain interval form of D is far wider next to a root of D: D is a small
    difference of squares of lengths (``beta^2 - |w|^2``, ``4 r1^2 G - alpha^2``), each
    square's enclosure as wide as the square's own variation, so the plain form's
    width is the size of those squares' slopes times the cell, not D's. The derivative
    (:func:`_d_slope`) is written without that cancellation.
    """
    m, r = _mid_radius(lo, hi)
    hp = 0.5 * math.pi
    Dm = _driver_enclosure(
        cc, c1, r1, n2, h2, c2, r2, dx, dy, _icos(m, m), _icos(m - hp, m - hp)
    )[0]  # fmt: skip
    dD = _d_slope(cc, c1, r1, n2, h2, c2, r2, dx, dy, c, s)
    return _iadd(Dm, _imul(dD, (-r, r)))


@nb.njit(cache=True)
def _branch_enclosure(
    cc: bool, pat: int, c1: np.ndarray, r1: float, n2: np.ndarray, h2: float, c2: np.ndarray,
    r2: float, n3: np.ndarray, h3: float, c3: np.ndarray, r3: float, n4: np.ndarray,
    h4: float, c4: np.ndarray, r4: float, H1: np.ndarray, H2: np.ndarray, H3: np.ndarray,
    H4: np.ndarray, lo: float, hi: float, sigma: float,
) -> Iv:  # fmt: skip
    """An enclosure of the real branch residual F_sigma over theta in [lo, hi], as
    :func:`end_cells` tests its cells.

    The formulas of :func:`_branch` evaluated in interval arithmetic, with D the
    intersection of its plain enclosure and its mean-value one (:func:`_d_enclosure`;
    both hold every value, so their intersection does) and clipped at 0 (where D < 0
    the branch has no real point, so clipping only widens), intersected with F's
    mean-value form (:func:`_mean_value`, which holds every value too): every value
    F_sigma(theta) with theta in the cell and D(theta) >= 0 lies in the result.
    """
    cell = _driver_cell(cc, c1, r1, n2, h2, c2, r2, H1, H2, lo, hi)
    c, s, D, W, Ux, Uy, Yx, Yy = cell
    f = _passenger_enclosure(
        pat, n3, h3, c3, r3, n4, h4, c4, r4, H1, H3, H4, c, s, D, W, Ux, Uy, Yx, Yy, sigma
    )
    at_m, pairs, r = _cell_pairs(cc, c1, r1, n2, h2, c2, r2, H1, H2, lo, hi, cell)
    g = _mean_value(pat, n3, h3, c3, r3, n4, h4, c4, r4, H1, H3, H4, at_m, pairs, r, sigma)
    return _meet(f, g)


@nb.njit(cache=True)
def _branch_mean_value(
    cc: bool, pat: int, c1: np.ndarray, r1: float, n2: np.ndarray, h2: float, c2: np.ndarray,
    r2: float, n3: np.ndarray, h3: float, c3: np.ndarray, r3: float, n4: np.ndarray,
    h4: float, c4: np.ndarray, r4: float, H1: np.ndarray, H2: np.ndarray, H3: np.ndarray,
    H4: np.ndarray, lo: float, hi: float, sigma: float,
) -> Iv:  # fmt: skip
    """F_sigma's mean-value form alone over [lo, hi] (:func:`_mean_value`; for tests)."""
    cell = _driver_cell(cc, c1, r1, n2, h2, c2, r2, H1, H2, lo, hi)
    at_m, pairs, r = _cell_pairs(cc, c1, r1, n2, h2, c2, r2, H1, H2, lo, hi, cell)
    return _mean_value(pat, n3, h3, c3, r3, n4, h4, c4, r4, H1, H3, H4, at_m, pairs, r, sigma)


@nb.njit(cache=True)
def _driver_cell(
    cc: bool, c1: np.ndarray, r1: float, n2: np.ndarray, h2: float, c2: np.ndarray,
    r2: float, H1: np.ndarray, H2: np.ndarray, lo: float, hi: float,
) -> tuple[Iv, ...]:  # fmt: skip
    """The driver's part of :func:`_branch_enclosure` over [lo, hi] (both branches
    share it): enclosures of cos, sin, D (plain and mean-value, intersected), W, U, Y."""
    c = _icos(lo, hi)
    s = _icos(lo - 0.5 * math.pi, hi - 0.5 * math.pi)  # sin x = cos(x - pi/2)
    dx, dy = H2[0] - H1[0], H2[1] - H1[1]
    D, W, Ux, Uy, Yx, Yy = _driver_enclosure(cc, c1, r1, n2, h2, c2, r2, dx, dy, c, s)
    Dmv = _d_enclosure(cc, c1, r1, n2, h2, c2, r2, dx, dy, lo, hi, c, s)
    return c, s, _meet(D, Dmv), W, Ux, Uy, Yx, Yy


@nb.njit(cache=True)
def _cell_pairs(
    cc: bool, c1: np.ndarray, r1: float, n2: np.ndarray, h2: float, c2: np.ndarray,
    r2: float, H1: np.ndarray, H2: np.ndarray, lo: float, hi: float, cell: tuple[Iv, ...],
) -> tuple[tuple[Iv, ...], tuple[Pair, ...], float]:  # fmt: skip
    """The driver's part of :func:`_mean_value` over [lo, hi] (both branches share it),
    from the cell's :func:`_driver_cell`: that of the midpoint m ([m, m]), the pairs
    (value, slope) of cos, sin, D, W, U, Y over the cell, and r >= |theta - m|. D's
    pair is the cell's enclosure with :func:`_d_slope` (the formulas' own slope of D
    has the plain form's cancellation)."""
    c, s, D = cell[0], cell[1], cell[2]
    m, r = _mid_radius(lo, hi)
    dx, dy = H2[0] - H1[0], H2[1] - H1[1]
    cm, sm = _icos(m, m), _icos(m - 0.5 * math.pi, m - 0.5 * math.pi)
    # at a point D's plain enclosure is its rounding only: no mean-value form needed
    at_m = (cm, sm, *_driver_enclosure(cc, c1, r1, n2, h2, c2, r2, dx, dy, cm, sm))
    cp, sp = (c, _v_neg(s)), (s, c)
    _, W, Ux, Uy, Yx, Yy = _driver_enclosure(cc, c1, r1, n2, h2, c2, r2, dx, dy, cp, sp)
    Dp = (D, _d_slope(cc, c1, r1, n2, h2, c2, r2, dx, dy, c, s))
    return at_m, (cp, sp, Dp, W, Ux, Uy, Yx, Yy), r


@nb.njit(cache=True)
def _passenger_enclosure(
    pat: int, n3: np.ndarray, h3: float, c3: np.ndarray, r3: float, n4: np.ndarray,
    h4: float, c4: np.ndarray, r4: float, H1: np.ndarray, H3: np.ndarray, H4: np.ndarray,
    c: Any, s: Any, D: Any, W: Any, Ux: Any, Uy: Any, Yx: Any, Yy: Any, sigma: float,
) -> Any:  # fmt: skip
    """The rest of :func:`_branch_enclosure`: F_sigma from the driver's enclosures (on
    the driver's pairs, :func:`_cell_pairs`, F_sigma's pair)."""
    ms = _ineg(s)
    rt = _isqrt(D)
    rt = rt if sigma > 0 else _ineg(rt)
    nx = _iadd(Ux, _imul(rt, Yx))
    ny = _iadd(Uy, _imul(rt, Yy))
    d3x, d3y = H3[0] - H1[0], H3[1] - H1[1]
    d4x, d4y = H4[0] - H1[0], H4[1] - H1[1]
    R3x = _imul(W, _iadd(_ik(d3x, c), _ik(d3y, s)))  # W R^T (H3 - H1)
    R3y = _imul(W, _iadd(_ik(-d3x, s), _ik(d3y, c)))
    R4x = _imul(W, _iadd(_ik(d4x, c), _ik(d4y, s)))
    R4y = _imul(W, _iadd(_ik(-d4x, s), _ik(d4y, c)))
    A3x, A3y = _iadd(nx, R3x), _iadd(ny, R3y)
    A4x, A4y = _iadd(nx, R4x), _iadd(ny, R4y)
    ex, ey = c, ms
    if pat == 0:  # P_LL
        # W q1 (which carries sqrt(D)) enters both lines' terms; collected, its
        # coefficient ne3 n4 - ne4 n3 is (n3 x n4) (sin, cos): one occurrence, so the
        # square root's width is not counted twice (and not at all for parallel lines)
        ne3 = _iadd(_ik(n3[0], ex), _ik(n3[1], ey))
        ne4 = _iadd(_ik(n4[0], ex), _ik(n4[1], ey))
        p, q = n3[0] * n4[1], n3[1] * n4[0]
        cr = _isub(_iw(p, p), _iw(q, q))
        l4 = _isub(_iadd(_ik(n4[0], R4x), _ik(n4[1], R4y)), _ik(h4, W))
        l3 = _isub(_iadd(_ik(n3[0], R3x), _ik(n3[1], R3y)), _ik(h3, W))
        q1n = _imul(cr, _iadd(_imul(s, nx), _imul(c, ny)))
        return _iadd(q1n, _isub(_imul(ne3, l4), _imul(ne4, l3)))
    if pat == 1:  # P_LC
        ne3 = _iadd(_ik(n3[0], ex), _ik(n3[1], ey))
        X4x, X4y = _isub(A4x, _ik(c4[0], W)), _isub(A4y, _ik(c4[1], W))
        k = _isub(_ik(h3, W), _iadd(_ik(n3[0], A3x), _ik(n3[1], A3y)))
        Vx = _iadd(_imul(ne3, X4x), _imul(k, ex))
        Vy = _iadd(_imul(ne3, X4y), _imul(k, ey))
        return _isub(_iadd(_isq(Vx), _isq(Vy)), _ik(r4 * r4, _isq(_imul(W, ne3))))
    if pat == 2 or pat == 3:  # P_CC, P_VERT
        X3x, X3y = _isub(A3x, _ik(c3[0], W)), _isub(A3y, _ik(c3[1], W))
        X4x, X4y = _isub(A4x, _ik(c4[0], W)), _isub(A4y, _ik(c4[1], W))
        hx, hy = H3[0] - H4[0], H3[1] - H4[1]
        g34x = _isub(_iadd(_ik(hx, c), _ik(hy, s)), _isub(_ip(c3[0]), _ip(c4[0])))
        g34y = _isub(_iadd(_ik(-hx, s), _ik(hy, c)), _isub(_ip(c3[1]), _ip(c4[1])))
        dot = _iadd(_imul(g34x, _iadd(X3x, X4x)), _imul(g34y, _iadd(X3y, X4y)))
        Np = _isub(_imul(_isub(_isq(_ip(r3)), _isq(_ip(r4))), W), dot)
        if pat == 3:
            return Np
        k = _iadd(_imul(ex, g34x), _imul(ey, g34y))
        Vx = _iadd(_ik(2.0, _imul(k, X3x)), _imul(Np, ex))
        Vy = _iadd(_ik(2.0, _imul(k, X3y)), _imul(Np, ey))
        return _isub(_iadd(_isq(Vx), _isq(Vy)), _ik(r3 * r3, _isq(_ik(2.0, _imul(W, k)))))
    if pat == 4:  # P_L
        return _isub(_iadd(_ik(n3[0], A3x), _ik(n3[1], A3y)), _ik(h3, W))
    X3x, X3y = _isub(A3x, _ik(c3[0], W)), _isub(A3y, _ik(c3[1], W))  # P_C
    return _isub(_iadd(_isq(X3x), _isq(X3y)), _ik(r3 * r3, _isq(W)))


@nb.njit(cache=True)
def _mean_value(
    pat: int, n3: np.ndarray, h3: float, c3: np.ndarray, r3: float, n4: np.ndarray,
    h4: float, c4: np.ndarray, r4: float, H1: np.ndarray, H3: np.ndarray, H4: np.ndarray,
    at_m: tuple[Iv, ...], pairs: tuple[Pair, ...], r: float, sigma: float,
) -> Iv:  # fmt: skip
    """An enclosure of F_sigma over a cell by the mean value theorem, from the
    driver's :func:`_cell_pairs`.

    Where D > 0 over the cell (its enclosure's lower bound), F_sigma is smooth there,
    so ``F(theta) = F(m) + F'(xi) (theta - m)`` for some xi in the cell: F lies in
    ``F([m]) + F'(cell) [-r, r]``, with F' enclosed by the formulas on pairs. Its width
    is about |F'| times the cell, where the natural form's is the size of the terms F
    is a difference of times the cell, so cells next to a simple root are dropped from
    about one cell's width off (not tens of widths). Where D's
    enclosure reaches 0, d sqrt(D) = D' / (2 sqrt(D)) is unbounded: the whole line
    (also where the slope overflowed).
    """
    pc, ps, pD, pW, pUx, pUy, pYx, pYy = pairs
    if not pD[0][0] > 0.0:
        return -math.inf, math.inf
    df = _passenger_enclosure(
        pat, n3, h3, c3, r3, n4, h4, c4, r4, H1, H3, H4, pc, ps, pD, pW, pUx, pUy, pYx, pYy,
        sigma,
    )[1]  # fmt: skip
    if not (abs(df[0]) < math.inf and abs(df[1]) < math.inf):
        return -math.inf, math.inf
    c, s, D, W, Ux, Uy, Yx, Yy = at_m
    fm = _passenger_enclosure(
        pat, n3, h3, c3, r3, n4, h4, c4, r4, H1, H3, H4, c, s, D, W, Ux, Uy, Yx, Yy, sigma
    )
    return _iadd(fm, _imul(df, (-r, r)))


@nb.njit(cache=True)
def _emit(
    out_r: np.ndarray, out_t: np.ndarray, out_s: np.ndarray, n_out: int, m: int, t: float,
    sv: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:  # fmt: skip
    if n_out == out_r.shape[0]:
        out_r = np.concatenate((out_r, out_r))
        out_t = np.concatenate((out_t, out_t))
        out_s = np.concatenate((out_s, out_s))
    out_r[n_out], out_t[n_out], out_s[n_out] = m, t, sv
    return out_r, out_t, out_s, n_out + 1


@nb.njit(cache=True)
def end_cells(
    cc: np.ndarray, pat: np.ndarray, c1: np.ndarray, r1: np.ndarray, n2: np.ndarray,
    h2: np.ndarray, c2: np.ndarray, r2: np.ndarray, n3: np.ndarray, h3: np.ndarray,
    c3: np.ndarray, r3: np.ndarray, n4: np.ndarray, h4: np.ndarray, c4: np.ndarray,
    r4: np.ndarray, H1: np.ndarray, H2: np.ndarray, H3: np.ndarray, H4: np.ndarray,
    rows: np.ndarray, centre: np.ndarray, half: float, cell: float, max_cells: int,
    d_floor: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Interval subdivision of both branches over [centre - half, centre + half].

    rows (K,), centre (K,), d_floor (K,) -> row (L,), theta (L,), sigma (L,): the
    midpoints of the cells whose enclosure (:func:`_branch_enclosure`) holds 0 when
    the halving stops, the + branch's before the - branch's. All cells of a level are
    halved together; a cell is dropped only when its enclosure excludes 0, or when
    its enclosure of D lies below ``-d_floor`` (no pose within eps there:
    :func:`d_floor`), so at every level the kept cells cover every root of the
    branch in the window. Halving stops at width ``cell``, or earlier when the next
    level would hold more than ``max_cells`` cells (F within rounding of 0 over a
    stretch: the starts are then as far apart as the cells, and still cover every
    root). The branches share their cells' driver enclosures: one list of cells,
    each with the branches still live on it, each branch stopping on its own.
    """
    n_out = 0
    out_r = np.empty(64, dtype=np.int64)
    out_t = np.empty(64)
    out_s = np.empty(64)
    n_neg = 0  # the - branch's starts of the current row, emitted after the + branch's
    neg_t = np.empty(64)
    lo_c = np.empty(4 * max_cells)
    keep = np.empty((4 * max_cells, 2), dtype=np.bool_)
    sign = (1.0, -1.0)
    for i in range(rows.shape[0]):
        m = rows[i]
        a1, b2, a2, b3, a3, b4, a4 = c1[m], n2[m], c2[m], n3[m], c3[m], n4[m], c4[m]
        g1, g2, g3, g4 = H1[m], H2[m], H3[m], H4[m]
        n = 1
        lo_c[0] = centre[i] - half
        keep[0, 0] = keep[0, 1] = True  # live on the cell (before its test)
        w = 2 * half
        active = [True, True]
        n_neg = 0
        while n > 0:
            kept = [0, 0]
            for q in range(n):
                lo, hi = lo_c[q], lo_c[q] + w
                drv = _driver_cell(cc[m], a1, r1[m], b2, h2[m], a2, r2[m], g1, g2, lo, hi)
                c, sn, D, W, Ux, Uy, Yx, Yy = drv
                low = D[1] < -d_floor[i]
                paired = False  # the mean-value form's driver part: made once, if needed
                for b in range(2):
                    if not keep[q, b]:
                        continue
                    if low:
                        keep[q, b] = False
                        continue
                    f = _passenger_enclosure(
                        pat[m], b3, h3[m], a3, r3[m], b4, h4[m], a4, r4[m], g1, g3, g4, c, sn,
                        D, W, Ux, Uy, Yx, Yy, sign[b],
                    )  # fmt: skip
                    if f[0] <= 0.0 <= f[1] and D[0] > 0.0:
                        if not paired:
                            at_m, pairs, r = _cell_pairs(
                                cc[m], a1, r1[m], b2, h2[m], a2, r2[m], g1, g2, lo, hi, drv
                            )  # fmt: skip
                            paired = True
                        f = _meet(f, _mean_value(
                            pat[m], b3, h3[m], a3, r3[m], b4, h4[m], a4, r4[m], g1, g3, g4,
                            at_m, pairs, r, sign[b],
                        ))  # fmt: skip
                    keep[q, b] = f[0] <= 0.0 <= f[1]
                    kept[b] += keep[q, b]
            for b in range(2):
                if active[b] and (w <= cell or 2 * kept[b] > max_cells):
                    active[b] = False
                    for q in range(n):
                        if not keep[q, b]:
                            continue
                        t = lo_c[q] + 0.5 * w
                        if b == 0:
                            out_r, out_t, out_s, n_out = _emit(out_r, out_t, out_s, n_out, m,
                                                               t, 1.0)  # fmt: skip
                        else:
                            if n_neg == neg_t.shape[0]:
                                neg_t = np.concatenate((neg_t, neg_t))
                            neg_t[n_neg] = t
                            n_neg += 1
                        keep[q, b] = False
            if not (active[0] or active[1]):
                break
            w = 0.5 * w
            k = 0
            for q in range(n):
                if keep[q, 0] or keep[q, 1]:
                    lo_c[k] = lo_c[q]  # k <= q: in place
                    keep[k, 0], keep[k, 1] = keep[q, 0], keep[q, 1]
                    k += 1
            for q in range(k - 1, -1, -1):
                lo_c[2 * q + 1] = lo_c[q] + w
                lo_c[2 * q] = lo_c[q]
                keep[2 * q + 1, 0] = keep[2 * q, 0] = keep[q, 0]
                keep[2 * q + 1, 1] = keep[2 * q, 1] = keep[q, 1]
            n = 2 * k
        for q in range(n_neg):
            out_r, out_t, out_s, n_out = _emit(out_r, out_t, out_s, n_out, m, neg_t[q], -1.0)
    return out_r[:n_out], out_t[:n_out], out_s[:n_out]


# ----------------------------------------------------------------------------- roots


def _branch_at(sy: System, rows: np.ndarray, theta: np.ndarray, sigma: np.ndarray | float
               ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Real part of F_sigma and D of rows (K,) at angles theta (K, T), compiled
    (:func:`branches`); sigma (K,) or a scalar -> F (K, T), D (K, T)."""
    fp, fm, D = branches(sy, rows, theta)
    sig = np.broadcast_to(np.asarray(sigma, dtype=float), (len(rows),))[:, None]
    return np.where(sig > 0, np.real(fp), np.real(fm)), D


def _bisect(sy: System, rows: np.ndarray, lo: np.ndarray, hi: np.ndarray, sig: np.ndarray,
            flo: np.ndarray) -> np.ndarray:  # fmt: skip
    """Sign-change bisection on F_sig between lo and hi, per bracket (K,)."""
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        f, D = _branch_at(sy, rows, mid[:, None], sig)
        fm = np.where(D[:, 0] >= 0, f[:, 0], flo)  # left the domain: keep the lower half
        same = np.sign(fm) == np.sign(flo)
        lo = np.where(same, mid, lo)
        flo = np.where(same, fm, flo)
        hi = np.where(same, hi, mid)
    return 0.5 * (lo + hi)


def _domain_end(
    sy: System, rows: np.ndarray, inside: np.ndarray, outside: np.ndarray
) -> np.ndarray:
    """theta where D crosses zero between an inside (D >= 0) and an outside sample."""
    for _ in range(BISECT):
        mid = 0.5 * (inside + outside)
        ins = _branch_at(sy, rows, mid[:, None], 1.0)[1][:, 0] >= 0
        inside = np.where(ins, mid, inside)
        outside = np.where(ins, outside, mid)
    return inside


def sampled_roots(
    sy: System, tol: Tolerance, samples: int = SAMPLES
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All roots of both branches by dense sampling (the reference's root finder).

    Returns flat arrays row (K,), theta (K,), sigma (K,). A root is missed only when
    two roots of one branch fall between neighbouring samples (2 pi / samples apart)
    without a dip of |F| that the tangent search catches; on a generic part roots
    are simple and far further apart, so none is missed. A branch's domain (D >= 0)
    or a gap in it narrower than the sampling is found from the sampled extrema of D
    that its slope bound puts within reach of zero, and its ends are scanned like the
    others. The residuals are evaluated by the compiled twin of :func:`residual`
    (:func:`branches`, tested equal to it).
    """
    M = len(sy)
    if M == 0:
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    grid = np.linspace(-np.pi, np.pi, samples, endpoint=False) + np.pi / samples
    theta = np.broadcast_to(grid, (M, samples))
    all_rows = np.arange(M)
    fp_all, fm_all, D = branches(sy, all_rows, theta)
    inside = D >= 0
    scale = np.maximum(np.abs(fp_all).max(axis=1), TINY)  # a magnitude of F
    rows_o, th_o, sg_o = [], [], []
    nxt = np.roll(np.arange(samples), -1)
    prv = np.roll(np.arange(samples), 1)
    th1 = theta[:, nxt] + np.where(nxt == 0, 2 * np.pi, 0.0)
    th0 = theta[:, prv] - np.where(prv == samples - 1, 2 * np.pi, 0.0)
    # (rows, inside theta, outside theta) around every end of a branch's domain. Near an
    # end F moves like sqrt(D), so two roots can crowd into the last sample step before
    # it: the end scan starts one sample further in, and the sign-change test below
    # leaves that step to it.
    step = 2 * np.pi / samples
    nxt2 = np.roll(np.arange(samples), -2)
    ends = []
    for enter in (False, True):
        edge = (inside & ~inside[:, nxt]) if not enter else (~inside & inside[:, nxt])
        r, k = np.nonzero(edge)
        if len(r):
            if enter:
                deeper = inside[r, nxt2[k]]
                ends.append((r, th1[r, k] + np.where(deeper, step, 0.0), theta[r, k]))
            else:
                deeper = inside[r, prv[k]]
                ends.append((r, theta[r, k] - np.where(deeper, step, 0.0), th1[r, k]))
    by_end = (inside[:, nxt] & ~inside[:, nxt2]) | (~inside[:, prv] & inside[:, nxt])
    # a gap narrower than the sampling: D dips below zero between inside samples
    dmin = inside & inside[:, prv] & inside[:, nxt] & (D <= D[:, prv]) & (D < D[:, nxt])
    # ... which it can only where D is within its largest slope times the bracket
    # (one step each side) of zero: D has trig degree 2, so |D'| <= sum |k| |d_k| over its
    # coefficients d_k (8 samples give them exactly)
    d_coef = np.fft.fft(driver(sy, np.broadcast_to(2 * np.pi * np.arange(8) / 8, (M, 8)))[3])
    slope = (np.abs(d_coef[:, [1, 7]]).sum(1) + 2 * np.abs(d_coef[:, [2, 6]]).sum(1)) / 8
    dmin &= D <= 2 * step * slope[:, None]  # needs < step * slope; 2: room for rounding
    r, k = np.nonzero(dmin)
    if len(r):
        lo, hi = th0[r, k], th1[r, k]
        at = _golden_min_d(sy, r, lo.copy(), hi.copy(), 1.0)
        gap = _branch_at(sy, r, at[:, None], 1.0)[1][:, 0] < 0
        if gap.any():
            r, lo, hi, at = r[gap], lo[gap], hi[gap], at[gap]
            ends += [(r, lo, at), (r, hi, at)]
    # an island narrower than the sampling: D rises above zero between outside samples
    # (by the same slope bound, only next to a sampled maximum within reach of zero;
    # the island's top lies within a step of it, as D has at most two maxima a turn)
    dmax = ~inside & ~inside[:, prv] & ~inside[:, nxt] & (D >= D[:, prv]) & (D > D[:, nxt])
    dmax &= -D <= 2 * step * slope[:, None]
    r, k = np.nonzero(dmax)
    if len(r):
        lo, hi = th0[r, k], th1[r, k]
        at = _golden_min_d(sy, r, lo.copy(), hi.copy(), -1.0)
        island = _branch_at(sy, r, at[:, None], 1.0)[1][:, 0] >= 0
        if island.any():
            r, lo, hi, at = r[island], lo[island], hi[island], at[island]
            ends += [(r, at, lo), (r, at, hi)]
    for sv, fs in ((1.0, fp_all), (-1.0, fm_all)):
        f = np.where(inside, np.real(fs), np.nan)
        f1 = f[:, nxt]
        # sign changes inside the branch's domain
        both = inside & inside[:, nxt]
        ch = both & ~by_end & (np.sign(f) != np.sign(f1))
        r, k = np.nonzero(ch)
        if len(r):
            rows_o.append(r)
            th_o.append(_bisect(sy, r, theta[r, k], th1[r, k], np.full(len(r), sv), f[r, k]))
            sg_o.append(np.full(len(r), sv))
        # the domain's ends: the branches meet at D = 0, bracket against that value
        for r, ins, out_ in ends:
            got = _end_scan(sy, r, ins, out_, sv, scale[r], tol)
            rows_o.append(got[0])
            th_o.append(got[1])
            sg_o.append(got[2])
        # tangent poses: a local minimum of |F| with no sign change may touch zero
        fa = np.abs(f)
        dip = both & inside[:, prv] & (fa <= fa[:, prv]) & (fa < fa[:, nxt])
        dip &= np.sign(f[:, prv]) == np.sign(f)
        dip &= np.sign(f1) == np.sign(f)
        dip &= fa < tol.dip_rel * scale[:, None]
        r, k = np.nonzero(dip)
        got = _dip_roots(sy, r, th0[r, k], th1[r, k], np.sign(f[r, k]), sv, scale[r], tol)
        rows_o.append(got[0])
        th_o.append(got[1])
        sg_o.append(got[2])
    if not rows_o:
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    return np.concatenate(rows_o), wrap_angle(np.concatenate(th_o)), np.concatenate(sg_o)


def _dip_roots(
    sy: System, r: np.ndarray, lo: np.ndarray, hi: np.ndarray, sign: np.ndarray, sv: float,
    scale: np.ndarray, tol: Tolerance,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Roots of branch sv at dips of |F|: rows r (K,) whose F keeps ``sign`` (K,) at
    samples lo, hi (K,) and is smaller between them -> row, theta, sigma. The minimum
    (golden section) either crosses zero (two close roots: each side is bisected; tested
    first, as a crossing with a small |F| is two roots, not one tangent root) or touches
    it within ``root_residual_rel`` of ``scale`` (K,) (a tangent root)."""
    if not len(r):
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    th_d = _golden_min(sy, r, lo, hi, sv, sign)
    fd = _branch_at(sy, r, th_d[:, None], sv)[0][:, 0]
    cross = np.sign(fd) != sign
    hit = ~cross & (np.abs(fd) <= tol.root_residual_rel * scale)
    rows_o, th_o = [r[hit]], [th_d[hit]]
    rr = r[cross]
    if len(rr):
        for a, b in ((lo[cross], th_d[cross]), (th_d[cross], hi[cross])):
            fa = _branch_at(sy, rr, a[:, None], sv)[0][:, 0]
            rows_o.append(rr)
            th_o.append(_bisect(sy, rr, a, b, np.full(len(rr), sv), fa))
    rows, th = np.concatenate(rows_o), np.concatenate(th_o)
    return rows, th, np.full(len(rows), sv)


def _end_scan(
    sy: System, r: np.ndarray, ins: np.ndarray, out_: np.ndarray, sv: float,
    scale: np.ndarray, tol: Tolerance,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Roots of branch sv between ``ins`` (D >= 0) and the domain end before ``out_``.

    Near a branch end F moves like a square root: it is sampled towards the end on a
    cubic grid (its first step 1 / END_SAMPLES^3 of the stretch: a root pair 5e-8 rad
    from the end of a 1e-4 rad near-tangency fell into one step of a quadratic grid),
    so close roots next to a tangency are separated, and two that still share a step
    show as a dip of |F| between its neighbours (:func:`_dip_roots`, as between the
    main samples); at the end itself sqrt(D) is rounding, so the branches' mean (F
    without it) stands for F there, and a root at the tangency is a sign change next
    to the end too.
    """
    end = _domain_end(sy, r, ins.copy(), out_.copy())
    frac = (np.arange(END_SAMPLES + 1) / END_SAMPLES) ** 3
    grid = end[:, None] + (ins - end)[:, None] * frac
    fp, fm, _ = branches(sy, r, grid)
    fs = np.real(fp if sv > 0 else fm)
    fs[:, 0] = 0.5 * np.real(fp[:, 0] + fm[:, 0])
    ch = np.sign(fs[:, 1:]) != np.sign(fs[:, :-1])
    rr, kk = np.nonzero(ch)
    lo, hi = grid[rr, kk + 1], grid[rr, kk]
    sig = np.full(len(rr), sv)
    found = [(r[rr], _bisect(sy, r[rr], lo, hi, sig, fs[rr, kk + 1]), sig)]
    # two roots within one step of the grid: a dip of |F| between its neighbours
    fa = np.abs(fs)
    same = np.sign(fs[:, :-2]) == np.sign(fs[:, 1:-1])
    same &= np.sign(fs[:, 2:]) == np.sign(fs[:, 1:-1])
    dip = same & (fa[:, 1:-1] <= fa[:, :-2]) & (fa[:, 1:-1] < fa[:, 2:])
    dip &= fa[:, 1:-1] < tol.dip_rel * scale[:, None]
    rr, kk = np.nonzero(dip)
    lo, hi, sign = grid[rr, kk], grid[rr, kk + 2], np.sign(fs[rr, kk + 1])
    found.append(_dip_roots(sy, r[rr], lo, hi, sign, sv, scale[rr], tol))
    return tuple(np.concatenate([f[i] for f in found]) for i in range(3))  # type: ignore[return-value]


def _golden_min_d(
    sy: System, rows: np.ndarray, lo: np.ndarray, hi: np.ndarray, sign: float
) -> np.ndarray:
    """theta minimising ``sign D`` on [lo, hi] per row (golden section)."""
    g = (np.sqrt(5) - 1) / 2
    for _ in range(BISECT):
        a = hi - g * (hi - lo)
        b = lo + g * (hi - lo)
        d = sign * _branch_at(sy, rows, np.stack([a, b], 1), 1.0)[1]
        left = d[:, 0] < d[:, 1]
        hi = np.where(left, b, hi)
        lo = np.where(left, lo, a)
    return 0.5 * (lo + hi)


def _golden_min(
    sy: System, rows: np.ndarray, lo: np.ndarray, hi: np.ndarray, sv: float, sign: np.ndarray
) -> np.ndarray:
    """theta minimising ``sign F_sv`` on [lo, hi] per row (golden section): the extremum
    towards zero of a residual that keeps ``sign`` at the samples."""
    g = (np.sqrt(5) - 1) / 2
    for _ in range(BISECT):
        a = hi - g * (hi - lo)
        b = lo + g * (hi - lo)
        f = sign[:, None] * _branch_at(sy, rows, np.stack([a, b], 1), sv)[0]
        left = f[:, 0] < f[:, 1]
        hi = np.where(left, b, hi)
        lo = np.where(left, lo, a)
    return 0.5 * (lo + hi)


def norm_coefficients(sy: System) -> np.ndarray:
    """(M, N_FFT) complex Fourier coefficients of g = F_+ F_- (index k: e^{i k theta}).

    g is a trig polynomial of degree ``sy.degree`` <= 16 < N_FFT / 2, so the FFT of
    its samples gives its coefficients exactly (up to rounding).
    """
    grid = 2 * np.pi * np.arange(N_FFT) / N_FFT
    theta = np.broadcast_to(grid, (len(sy), N_FFT))
    g = residual(sy, theta, 1.0) * residual(sy, theta, -1.0)
    return np.fft.fft(np.real(g), axis=1) / N_FFT


def norm_estimates(sy: System, tol: Tolerance) -> tuple[np.ndarray, np.ndarray]:
    """Angles of every root of the norm g = F_+ F_- near the unit circle: row (K,), theta (K,).

    Why no real root is missed: every real root of either branch residual is a root of
    g, and g is a trigonometric polynomial of degree d = ``sy.degree`` <= 16, so
    ``z^d g(z)`` (``z = e^{i theta}``) is an algebraic polynomial of degree 2d whose
    coefficients the FFT of N samples gives exactly (up to rounding): N is the
    least power of two above 2d, at least 16 (at most N_FFT = 64). All 2d of its
    roots come from :func:`circle_roots` (the eigenvalues of a companion matrix, of
    g in a Cayley coordinate), and a real root (``|z| = 1``) moves off the
    circle by rounding times its condition number, or by its square root at a double
    root (a tangent pose). Every root with ``| |z| - 1 | <= tol.root_window`` is kept, so
    near-real (near-double) roots are kept too; spurious ones (complex roots, zeros of
    the cleared denominators W, n.e, k) are removed later by the residual of the
    original contact equations, never by a test on g.
    """
    M = len(sy)
    if M == 0:
        return np.zeros(0, int), np.zeros(0)
    deg_all = sy.degree
    rows_o, th_o = [], []
    # the fewest samples (a power of two above 2 d) that interpolate g exactly
    n_of = np.maximum(16, 2 ** np.ceil(np.log2(2 * deg_all + 1)).astype(int))
    for N in np.unique(n_of).tolist():
        sel = np.flatnonzero(n_of == N)
        grid = 2 * np.pi * np.arange(N) / N
        fp, fm, _ = branches(sy, sel, np.broadcast_to(grid, (len(sel), N)))
        g = np.real(fp * fm)  # its FFT is norm_coefficients(sy)
        deg = deg_all[sel]
        # Where the branches agree on every sample (Q sqrt(D) = 0: the passenger's
        # equation does not tell the driver's two intersections apart) g = P^2 with
        # P = F_+ = F_- (real) of degree d / 2: P has g's roots once, and simple where
        # g's are double (which an eigensolver finds only to the square root of
        # rounding, and twice).
        scale = np.maximum(np.abs(fp).max(axis=1), np.abs(fm).max(axis=1))
        one = (np.abs(fp - fm).max(axis=1) <= tol.branch_same_rel * scale) & (deg % 2 == 0)
        g = np.where(one[:, None], np.real(fp), g)
        deg = np.where(one, deg // 2, deg)
        coef = np.fft.fft(g, axis=1) / N
        r, th = circle_roots(coef, deg, _pole_angle(g), tol.norm_coef_zero_rel, tol.root_window)
        rows_o.append(sel[r])
        th_o.append(th)
    return np.concatenate(rows_o), np.concatenate(th_o)


def d_roots(sy: System, tol: Tolerance) -> tuple[np.ndarray, np.ndarray]:
    """Angles of the roots of D within ``tol.root_window`` of the unit circle (in ``|z|``):
    row (K,), theta (K,), where the driver pair is (nearly) tangent.

    D is a trig polynomial of degree 2 (degree 1 where its top coefficient vanishes,
    e.g. a line whose normal is parallel to the holes' offset): its 8-sample FFT is
    exact and :func:`circle_roots` gives all roots of ``z^2 D(z)`` (or ``z D(z)``).
    """
    D = d_values(*kernel_fields(sy), 8)  # type: ignore[call-arg, arg-type]
    c = np.fft.fft(D, axis=1) / 8  # degree 2: exact
    return circle_roots(c, np.full(len(D), 2), _pole_angle(D), tol.coef_zero_rel, tol.root_window)


@nb.njit(cache=True)
def d_values(
    cc: np.ndarray, pat: np.ndarray, c1: np.ndarray, r1: np.ndarray, n2: np.ndarray,
    h2: np.ndarray, c2: np.ndarray, r2: np.ndarray, n3: np.ndarray, h3: np.ndarray,
    c3: np.ndarray, r3: np.ndarray, n4: np.ndarray, h4: np.ndarray, c4: np.ndarray,
    r4: np.ndarray, H1: np.ndarray, H2: np.ndarray, H3: np.ndarray, H4: np.ndarray, N: int,
) -> np.ndarray:  # fmt: skip
    """D (M, N) of every row at the angles 2 pi k / N (:func:`_driver_at`); the
    system's :func:`kernel_fields` (the driver's only are read) and N."""
    M = cc.shape[0]
    out = np.empty((M, N))
    for k in range(N):
        th = 2 * math.pi * k / N
        c, s = math.cos(th), math.sin(th)
        for m in range(M):
            out[m, k] = _driver_at(
                cc[m], c1[m], r1[m], n2[m], h2[m], c2[m], r2[m], H1[m], H2[m], c, s
            )[5]
    return out


def _pole_angle(g: np.ndarray) -> np.ndarray:
    """(M,) the sample angle of largest |g| for samples g (M, N) on the grid 2 pi k / N:
    far from every root of g (|g| there is the samples' largest)."""
    N = g.shape[1]
    return 2 * np.pi * np.argmax(np.abs(g), axis=1) / N


def circle_roots(
    coef: np.ndarray, deg: np.ndarray, pole: np.ndarray, zero_rel: float, window: float
) -> tuple[np.ndarray, np.ndarray]:
    """Roots of real trigonometric polynomials near the unit circle, from their Fourier
    coefficients: coef (M, N) (``c_k`` at column ``k mod N``, ``N > 2 deg``), deg (M,)
    degree bounds, pole (M,) an angle where each is far from zero -> row (K,),
    theta (K,): every root ``z`` of ``z^d g(z)`` with ``| |z| - 1 | <= window``.

    Leading coefficients below ``zero_rel`` of the largest are dropped (the bound is
    not always reached; only roots at 0 and infinity go, far from the circle), which
    leaves the effective degree d. The Cayley map ``z = e^{i a} (1 + i x) / (1 - i x)``
    (``a = pole - pi``) takes the unit circle to the real line and
    ``(1 + x^2)^d g`` to a polynomial q in x of degree 2d with *real* coefficients
    (``c_{-k} = conj(c_k)``), whose leading coefficient is ``+-g(pole)``, far from
    zero, so no root is lost at infinity. All 2d roots of q are the eigenvalues of its
    real companion matrix (real arithmetic: about 2.7 times cheaper than the complex
    companion of ``z^d g(z)`` at the same size). The QR algorithm is backward stable,
    so each eigenvalue is an exact root of a polynomial within rounding of q; the
    map's coefficients are Gaussian integers below ``2^(2d)`` (exact in floats), and
    q's rounding, mapped back, is at most that factor of g's, far below ``window``
    for d <= 16: a real root of g stays within ``window`` of the circle, a double
    root (a tangent pose) within the square root of that.
    """
    M = len(coef)
    if M == 0:
        return np.zeros(0, int), np.zeros(0)
    N = coef.shape[1]
    scale = np.abs(coef).max(axis=1)
    top = int(deg.max(initial=0))
    big = (np.abs(coef[:, 1 : top + 1]) > zero_rel * scale[:, None]) & (
        np.arange(1, top + 1) <= deg[:, None]
    )
    # the highest k with a coefficient kept (0 where none is)
    eff = np.where(big.any(axis=1), top - np.argmax(big[:, ::-1], axis=1), 0)
    alpha = pole - np.pi
    rows_o, th_o = [], []
    for d in np.unique(eff[scale > 0]).tolist():
        if d < 1:
            continue
        sel = np.flatnonzero((eff == d) & (scale > 0))
        ks = np.arange(-d, d + 1)
        gam = coef[sel][:, ks % N] * np.exp(1j * np.outer(alpha[sel], ks))
        q = np.real(gam @ _cayley(d).T)  # (len(sel), 2d + 1), highest power first
        q = q / np.abs(q).max(axis=1, keepdims=True)
        n = 2 * d
        comp = np.zeros((len(sel), n, n))
        comp[:, 0, :] = -q[:, 1:] / q[:, :1]
        comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
        x = np.linalg.eigvals(comp)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.exp(1j * alpha[sel])[:, None] * (1 + 1j * x) / (1 - 1j * x)
        r, j = np.nonzero(np.abs(np.abs(z) - 1.0) <= window)
        rows_o.append(sel[r])
        th_o.append(np.angle(z[r, j]))
    if not rows_o:
        return np.zeros(0, int), np.zeros(0)
    return np.concatenate(rows_o), np.concatenate(th_o)


_CAYLEY: dict[int, np.ndarray] = {}


def _cayley(d: int) -> np.ndarray:
    """(2d + 1, 2d + 1) complex: column ``k + d`` holds the coefficients (highest power
    first) of ``(1 + i x)^(d + k) (1 - i x)^(d - k) = (1 + x^2)^d e^{i k phi}`` for
    ``x = tan(phi / 2)``, k = -d..d. Gaussian integers, exact in floats for d <= 16."""
    got = _CAYLEY.get(d)
    if got is None:
        n = 2 * d
        got = np.zeros((n + 1, n + 1), dtype=complex)
        for k in range(-d, d + 1):
            p = np.array([1.0 + 0j])
            for _ in range(d + k):
                p = np.convolve(p, [1.0, 1j])  # low power first
            for _ in range(d - k):
                p = np.convolve(p, [1.0, -1j])
            got[:, k + d] = p[::-1]
        _CAYLEY[d] = got
    return got


def end_estimates(sy: System, tol: Tolerance) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Starts next to the ends of the driver's branches: row (K,), theta (K,), sigma (K,).

    Next to a root of D (where the two branches meet: the driver pair is tangent
    there) g = F_+ F_- can be far below its coefficients' rounding, so the norm's
    eigenvalues locate roots there only roughly or not at all. So within ``tol.end_half`` rad
    of every root of D near the unit circle (:func:`d_roots`: a real end, or a
    near-tangency where the branches almost meet), both branches are searched by
    interval subdivision (:func:`end_cells`): a cell is dropped only when an interval
    enclosure of F_sigma over it (its formulas in interval arithmetic, every operation
    widened by its rounding bound, D also bounded by the mean value theorem and
    clipped at 0, and where D > 0 over the cell intersected with F's own mean-value
    form, which is about |F'| times the cell wide where the former is the size of the
    terms F is a difference of: :func:`_branch_enclosure`) excludes zero, or when its enclosure of
    D lies below ``-d_floor`` (no pose with driver contacts within eps has such a D:
    :func:`d_floor`), else halved down to
    width ``tol.end_cell``. This needs no regular parametrisation (F moves like sqrt(D) at
    the tangency: an enclosure holds whatever the slope), and it is complete: every
    real root of either branch in the window lies in a cell that is never dropped, so
    a start is returned within half a final cell of it (``end_cell``, or wider where
    more than END_CELLS cells would survive: F within the enclosures' overestimate of
    0 over a stretch), and every pose within eps likewise. The residual of the original
    equations rejects starts from the clipped region (D < 0) and from cells that held
    no root.
    """
    rows, th = d_roots(sy, tol)
    half, cell = tol.end_half, tol.end_cell
    if not len(rows):
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    r, t, s = end_cells(  # type: ignore[call-arg]
        *kernel_fields(sy), np.ascontiguousarray(rows, dtype=np.int64),  # type: ignore[arg-type]
        np.ascontiguousarray(th, dtype=float), half, cell, END_CELLS,
        d_floor(sy, tol.eps)[rows],
    )  # fmt: skip
    return r, t, s


def d_floor(sy: System, eps: float) -> np.ndarray:
    """tau (M,): D(theta) >= -tau at every pose whose driver contacts are within eps.

    Contacts within eps put the driver pegs exactly on curves of radii (offsets) moved
    by at most eps, where the discriminant is >= 0 at that theta. Circle / line:
    ``D = r1^2 - delta^2`` (delta the line's offset from the circle's centre after the
    move), and an intersection with moved curves needs ``|delta| <= r1 + 2 eps``, so
    ``D >= -4 eps (r1 + eps)``. Circle / circle: ``D = (S^2 - G)(G - T^2)`` with
    ``S = r1 + r2``, ``T = r1 - r2``, ``G`` the squared centre distance; moved circles
    meet only for ``(|T| - 2 eps)^2 <= G <= (S + 2 eps)^2``, so one factor is at least
    ``-4 eps (S + eps)`` while the other is at most ``4 (r1 + eps)(r2 + eps)``, or one
    is at least ``-4 eps |T|`` while the other is at most ``S^2``. Doubled, for the
    rounding of these bounds.
    """
    r1, r2 = np.abs(sy.r1), np.abs(sy.r2)
    line = 4 * eps * (r1 + eps)
    S, T = r1 + r2, np.abs(sy.r1 - sy.r2)
    circle = np.maximum(16 * eps * (S + eps) * (r1 + eps) * (r2 + eps), 4 * eps * T * S**2)
    return 2 * np.where(sy.cc, circle, line)


@nb.njit(cache=True)
def _contacts(
    arc: np.ndarray, n: np.ndarray, h: np.ndarray, c0: np.ndarray, rho: np.ndarray,
    hole: np.ndarray, th: float, tx: float, ty: float, s: float, f: np.ndarray, J: np.ndarray,
) -> None:  # fmt: skip
    """The original contact equations of one candidate and their Jacobian.

    arc (P,), n (P, 2), h (P,), c0 (P, 2), rho (P,), hole (P, 2) (world, without the
    jaw offset); pose theta, t, s -> f (P,) in lengths (``n . q - h`` on a line,
    ``|q - C| - rho`` on a circle, ``q`` the peg centre in the part frame) and J (P, U)
    with respect to (theta, t_x, t_y[, s]): U = P = 4 for Type I (pegs 2, 3 right),
    U = P = 3 for Type II (the three left pegs).
    """
    P = arc.shape[0]
    cs, sn = math.cos(th), math.sin(th)
    for k in range(P):
        wx = hole[k, 0] - tx + (s if (P == 4 and k >= 2) else 0.0)
        wy = hole[k, 1] - ty
        qx, qy = cs * wx + sn * wy, -sn * wx + cs * wy
        if arc[k]:
            vx, vy = qx - c0[k, 0], qy - c0[k, 1]
            d = math.hypot(vx, vy)
            gx, gy = (vx / d, vy / d) if d > 0 else (0.0, 0.0)
            f[k] = d - rho[k]
        else:
            gx, gy = n[k, 0], n[k, 1]
            f[k] = gx * qx + gy * qy - h[k]
        J[k, 0] = gx * qy - gy * qx  # dq/dtheta = (q_y, -q_x)
        J[k, 1] = -(gx * cs - gy * sn)  # dq/dt = -R^T
        J[k, 2] = -(gx * sn + gy * cs)
        if P == 4:
            J[k, 3] = (gx * cs - gy * sn) if k >= 2 else 0.0  # dq/ds = R^T e_x (right)


@nb.njit(cache=True)
def _gauss(J: np.ndarray, f: np.ndarray, out: np.ndarray) -> bool:
    """out <- -J^-1 f by elimination with partial pivoting (J, f overwritten: J by U);
    False when J is singular."""
    n = f.shape[0]
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(J[r, col]) > abs(J[piv, col]):
                piv = r
        if not J[piv, col] != 0.0:
            return False
        if piv != col:
            for k in range(n):
                J[col, k], J[piv, k] = J[piv, k], J[col, k]
            f[col], f[piv] = f[piv], f[col]
        for r in range(col + 1, n):
            m = J[r, col] / J[col, col]
            for k in range(col, n):
                J[r, k] -= m * J[col, k]
            f[r] -= m * f[col]
    for r in range(n - 1, -1, -1):
        acc = f[r]
        for k in range(r + 1, n):
            acc -= J[r, k] * out[k]
        out[r] = acc / J[r, r]
    for r in range(n):
        out[r] = -out[r]
    return True


@nb.njit(cache=True)
def polish_kernel(
    arc: np.ndarray, n: np.ndarray, h: np.ndarray, c0: np.ndarray, rho: np.ndarray,
    hole: np.ndarray, rows: np.ndarray, theta: np.ndarray, t: np.ndarray, s: np.ndarray,
    steps: int, max_turn: float, tiny: float, conv: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Newton on the original contact equations (:func:`_contacts`), in place.

    Per-candidate pegs arc (M, P), n (M, P, 2), h (M, P), c0 (M, P, 2), rho (M, P),
    hole (M, P, 2); starts rows (K,) into them, theta (K,), t (K, 2), s (K,) (updated)
    -> the final largest |contact residual| (K,) (inf where the Jacobian is singular
    or the pose not finite). Steps are clipped to ``max_turn`` rad in theta; a row
    stops once its step no longer changes the pose, or once a step returns the pose
    of two steps before (rounding flips it between two neighbours): the step map is
    deterministic, so the rest of the ``steps`` alternates and the pose they would
    end on is the one of matching parity, taken without running them (same result).
    With ``tiny > 0`` a row also stops after a step within ``tiny`` of the pose (relative,
    per coordinate); conv (K,) <- whether the row stopped so (or at a fixed point)
    rather than after all its steps, at a singular Jacobian or at a 2-cycle of larger
    steps.
    """
    K, P = rows.shape[0], arc.shape[1]
    res = np.empty(K)
    f = np.empty(P)
    J = np.empty((P, P))
    step = np.empty(P)
    for i in range(K):
        m = rows[i]
        th, tx, ty, sv = theta[i], t[i, 0], t[i, 1], s[i]
        # the pose before the current one (NaN: none yet, never equal)
        pth, ptx, pty, psv = math.nan, math.nan, math.nan, math.nan
        good = True
        conv[i] = False
        for it in range(steps):
            _contacts(arc[m], n[m], h[m], c0[m], rho[m], hole[m], th, tx, ty, sv, f, J)
            if not _gauss(J, f, step):
                good = False
                break
            scale = max(abs(step[0]) / max_turn, 1.0)
            th2 = th + step[0] / scale
            tx2, ty2 = tx + step[1] / scale, ty + step[2] / scale
            sv2 = sv + step[3] / scale if P == 4 else sv
            # at a simple root a step this small leaves an error of its square: the pose
            # is as good as rounding lets it be
            done = (
                abs(th2 - th) <= tiny * max(abs(th), 1.0)
                and abs(tx2 - tx) <= tiny * max(abs(tx), 1.0)
                and abs(ty2 - ty) <= tiny * max(abs(ty), 1.0)
                and abs(sv2 - sv) <= tiny * max(abs(sv), 1.0)
            )
            if th2 == pth and tx2 == ptx and ty2 == pty and sv2 == psv:
                # a 2-cycle from step it + 1 on: after all steps the pose is the new
                # one when the steps left are even, else the current one
                if (steps - it - 1) % 2 == 0:
                    th, tx, ty, sv = th2, tx2, ty2, sv2
                # converged only if within tiny: next to a double root rounding sets in
                # ~sqrt(ulp) from it (the deflation is for those)
                conv[i] = done
                break
            pth, ptx, pty, psv = th, tx, ty, sv
            th, tx, ty, sv = th2, tx2, ty2, sv2
            if done:
                conv[i] = True
                break
        _contacts(arc[m], n[m], h[m], c0[m], rho[m], hole[m], th, tx, ty, sv, f, J)
        worst = 0.0
        for k in range(P):
            worst = max(worst, abs(f[k]))
        ok = good and math.isfinite(th) and math.isfinite(worst)
        res[i] = worst if ok else math.inf
        theta[i], t[i, 0], t[i, 1], s[i] = th, tx, ty, sv
    return res


@nb.njit(cache=True)
def pivot_ratio(
    arc: np.ndarray, n: np.ndarray, h: np.ndarray, c0: np.ndarray, rho: np.ndarray,
    hole: np.ndarray, rows: np.ndarray, theta: np.ndarray, t: np.ndarray, s: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Smallest over largest pivot of the contact Jacobian's elimination (partial
    pivoting) at poses rows (K,), theta (K,), t (K, 2), s (K,) -> (K,): small next to a
    double root, where J is singular (0 where J is)."""
    K, P = rows.shape[0], arc.shape[1]
    out = np.empty(K)
    f = np.empty(P)
    J = np.empty((P, P))
    step = np.empty(P)
    for i in range(K):
        m = rows[i]
        _contacts(
            arc[m], n[m], h[m], c0[m], rho[m], hole[m], theta[i], t[i, 0], t[i, 1], s[i], f, J
        )
        if not _gauss(J, f, step):  # J is left as the elimination's U: its pivots
            out[i] = 0.0
            continue
        lo, hi = math.inf, 0.0
        for k in range(P):
            lo, hi = min(lo, abs(J[k, k])), max(hi, abs(J[k, k]))
        out[i] = lo / hi
    return out


@nb.njit(cache=True)
def deflate_kernel(
    arc: np.ndarray, n: np.ndarray, h: np.ndarray, c0: np.ndarray, rho: np.ndarray,
    hole: np.ndarray, rows: np.ndarray, theta: np.ndarray, t: np.ndarray, s: np.ndarray,
    steps: int, fd_rel: float, tiny: float, conv: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Gauss-Newton on the deflated contact equations of poses next to a double root.

    At a double root (a tangent contact) the Jacobian J of the contact equations f is
    singular and Newton on f only halves the error per step, down to the square root
    of rounding; but the root is a simple solution of ``f(x) = 0, J(x) v = 0,
    v0 . v = 1`` in (x, v) (v0 the null vector at the start), which Gauss-Newton finds to
    rounding. Its Jacobian ``[[J, 0], [d(J v)/dx, J], [0, v0]]`` takes d(J v)/dx by
    differences of J (steps ``fd_rel`` per coordinate, at least fd_rel): an approximate
    Jacobian only slows the convergence, the residuals are exact.
    Per-candidate pegs as :func:`polish_kernel`; starts rows (K,), theta (K,), t (K, 2),
    s (K,) (updated) -> the final largest |f| (K,) (inf where a step failed: the pose
    is then left as it was); conv (K,) <- whether a step within ``tiny`` of the pose
    (relative, per coordinate) came within ``steps``: the convergence is fast (the
    differenced Jacobian errs by ~fd_rel), so the error left is far below the step.
    """
    K, P = rows.shape[0], arc.shape[1]
    N = 2 * P
    res = np.empty(K)
    f = np.empty(P)
    J = np.empty((P, P))
    Jd = np.empty((P, P))
    fd = np.empty(P)
    A = np.empty((N + 1, N))
    G = np.empty(N + 1)
    M_ = np.empty((N, N))
    b = np.empty(N)
    step = np.empty(N)
    x = np.empty(4)
    v = np.empty(P)
    for i in range(K):
        m = rows[i]
        x[0], x[1], x[2], x[3] = theta[i], t[i, 0], t[i, 1], s[i]
        _contacts(arc[m], n[m], h[m], c0[m], rho[m], hole[m], x[0], x[1], x[2], x[3], f, J)
        _null_vector(J, v, M_, b, step)
        v0 = v.copy()
        good = True
        conv[i] = False
        for _ in range(steps):
            _contacts(arc[m], n[m], h[m], c0[m], rho[m], hole[m], x[0], x[1], x[2], x[3], f, J)
            for r in range(P):
                G[r] = f[r]
                acc = 0.0
                for k in range(P):
                    acc += J[r, k] * v[k]
                G[P + r] = acc
            acc = -1.0
            for k in range(P):
                acc += v0[k] * v[k]
            G[N] = acc
            A[:] = 0.0
            for r in range(P):
                for k in range(P):
                    A[r, k] = J[r, k]
                    A[P + r, P + k] = J[r, k]
            for k in range(P):
                A[N, P + k] = v0[k]
            for col in range(P):
                dh = fd_rel * max(abs(x[col]), 1.0)
                x[col] += dh
                _contacts(
                    arc[m], n[m], h[m], c0[m], rho[m], hole[m], x[0], x[1], x[2], x[3], fd, Jd
                )
                x[col] -= dh
                for r in range(P):
                    acc = 0.0
                    for k in range(P):
                        acc += (Jd[r, k] - J[r, k]) * v[k]
                    A[P + r, col] = acc / dh
            # normal equations of the (N + 1) x N least-squares step
            for r in range(N):
                acc = 0.0
                for q in range(N + 1):
                    acc += A[q, r] * G[q]
                b[r] = acc
                for k in range(N):
                    acc = 0.0
                    for q in range(N + 1):
                        acc += A[q, r] * A[q, k]
                    M_[r, k] = acc
            if not _gauss(M_, b, step):
                good = False
                break
            small = True
            for k in range(P):
                x[k] += step[k]
                v[k] += step[P + k]
                small = small and abs(step[k]) <= tiny * max(abs(x[k]), 1.0)
            if small:
                conv[i] = True
                break
        _contacts(arc[m], n[m], h[m], c0[m], rho[m], hole[m], x[0], x[1], x[2], x[3], f, J)
        worst = 0.0
        for k in range(P):
            worst = max(worst, abs(f[k]))
        if good and math.isfinite(worst) and math.isfinite(x[0]):
            res[i] = worst
            theta[i], t[i, 0], t[i, 1] = x[0], x[1], x[2]
            if P == 4:
                s[i] = x[3]
        else:
            res[i] = math.inf
    return res


@nb.njit(cache=True)
def _null_vector(J: np.ndarray, v: np.ndarray, A: np.ndarray, b: np.ndarray, w: np.ndarray) -> None:
    """v (P,) <- J's (P, P) right singular vector of its smallest singular value, J next
    to singular: NULL_ITER steps of inverse iteration on J^T J (two eliminations each;
    each step multiplies the error by the squared ratio of the two smallest singular
    values, 1e-10 or less where the pivots span 1e5), an SVD where J is exactly
    singular. A (>= P, >= P), b, w (>= P) scratch."""
    P = v.shape[0]
    for k in range(P):
        v[k] = 1.0 / (k + 2.0)  # a start with no structure of its own
    for _ in range(NULL_ITER):
        for tr in range(2):  # w = J^-T v, then v = J^-1 w
            for r in range(P):
                b[r] = v[r]
                for k in range(P):
                    A[r, k] = J[k, r] if tr == 0 else J[r, k]
            norm = 0.0
            if _gauss(A[:P, :P], b[:P], w[:P]):
                for k in range(P):
                    norm += w[k] * w[k]
                norm = math.sqrt(norm)
            if not (norm > 0.0 and math.isfinite(norm)):  # J singular
                _, _, vt = np.linalg.svd(J.copy())
                v[:] = vt[P - 1]
                return
            for k in range(P):
                v[k] = w[k] / norm


def _deflate_into(
    sy: System, rows: np.ndarray, theta: np.ndarray, t: np.ndarray, s: np.ndarray,
    res: np.ndarray, unsettled: np.ndarray, tol: Tolerance,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Poses of rows (K,), theta (K,), t (K, 2), s (K,), res (K,) next to a double root
    taken to it (:func:`deflate_kernel`), in place: those ``unsettled`` (K,) and those
    whose Jacobian's pivots span more than 1 / ``tol.deflate_pivot`` (with f at rounding
    a step is noise there, so a small one proves nothing), where the deflation
    converges within ``tol.deflate_move`` with contact residuals within
    ``tol.double_root_res``. -> pick (J,) the poses tried, fine (J,) bool where it did
    (the others are left as they were)."""
    flat = pivot_ratio(sy.p_arc, sy.p_n, sy.p_h, sy.p_c, sy.p_rho, sy.p_hole, rows, theta, t, s)
    pick = np.flatnonzero(unsettled | (flat <= tol.deflate_pivot))
    if not len(pick):
        return pick, np.zeros(0, dtype=bool)
    th2, t2, s2 = theta[pick], t[pick], s[pick]
    done = np.empty(len(pick), dtype=bool)
    res2 = deflate_kernel(
        sy.p_arc, sy.p_n, sy.p_h, sy.p_c, sy.p_rho, sy.p_hole, rows[pick], th2, t2, s2,
        DEFLATE_STEPS, tol.deflate_fd, NEWTON_CONVERGED_REL, done,
    )  # fmt: skip
    fine = done & (res2 <= tol.double_root_res) & (np.abs(th2 - theta[pick]) <= tol.deflate_move)
    upd = pick[fine]
    theta[upd], t[upd], s[upd], res[upd] = th2[fine], t2[fine], s2[fine], res2[fine]
    return pick, fine


def exact_poses(
    sy: System, tol: Tolerance
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every pose of a system, exactly: -> row (K,), theta (K,), t (K, 2), s (K,).

    The roots of the norm (:func:`norm_estimates`, all of them near the unit circle)
    give theta; each is carried to a pose on both branches (D clipped at 0 next to a
    tangency) and with both offsets where one circle gives two, and polished by
    Newton on the original equations (:func:`polish_kernel`). Unlike a branch
    residual F_sigma (which moves like sqrt(D) next to a driver tangency), those are
    smooth in (theta, t, s) and their Jacobian is regular at a generic pose, tangent
    driver or not, so Newton converges quadratically from the norm's estimate and the
    pose comes out to rounding. A pose is returned only when
    every contact residual is within ``eps`` (the V2 bound, so nothing the check would
    accept is dropped); poses of one row equal within ``pose_theta`` (and 10 eps in
    t and s) are returned once. Type II rows get ``s = 0`` as in :func:`solve`.
    """
    eps, pose_theta = tol.eps, tol.pose_theta
    rows, est = norm_estimates(sy, tol)
    er, et, es = end_estimates(sy, tol)
    sig = np.concatenate([np.ones(len(est)), -np.ones(len(est)), es])
    rows = np.concatenate([rows, rows, er])
    est = np.concatenate([est, est, et])
    if not len(rows):
        return np.zeros(0, int), np.zeros(0), np.zeros((0, 2)), np.zeros(0)
    t, s, ok = recover(sy, rows, est, sig, tol)
    ok[:, 0] = True  # a non-finite start is caught by the residual below
    r, k = np.nonzero(ok)
    rows, theta = rows[r], est[r]
    t, s = np.ascontiguousarray(np.nan_to_num(t[r, k])), np.nan_to_num(s[r, k])
    conv = np.empty(len(rows), dtype=bool)
    res = polish_kernel(
        sy.p_arc, sy.p_n, sy.p_h, sy.p_c, sy.p_rho, sy.p_hole, rows, theta, t, s, NEWTON, 0.1,
        NEWTON_CONVERGED_REL, conv,
    )  # fmt: skip
    keep = res <= eps
    rows, theta, t, s, res, conv = (x[keep] for x in (rows, theta, t, s, res, conv))
    # Next to a double root (a tangent contact, e.g. a peg where a fillet meets its
    # line) Newton only halves the error per step, so after NEWTON steps poses from
    # different starts still lie up to ~1e-4 apart, all within eps, and would count as
    # several configurations; and a pose known only to ~sqrt(ulp) decides a tangent
    # configuration that sits exactly on a boundary (a peg at the end of a fillet,
    # u = 0 or 1; a vanishing force-closure minor) by its error, not by the rules
    # (SPEC 5). So an accepted pose that has not converged to rounding (a simple root
    # has, quadratically), or sits where J is nearly singular, is taken to the double
    # root itself by the deflated equations (:func:`_deflate_into`); the unconverged
    # ones they do not settle (a slow start, a near-double root) take up to NEWTON_MORE
    # Newton steps more, stopping only at a fixed point or a 2-cycle: a small step is
    # no sign of convergence next to a double root.
    more, fine = _deflate_into(sy, rows, theta, t, s, res, ~conv, tol)
    more = more[~fine & ~conv[more]]
    if len(more):
        th2, t2, s2 = theta[more], t[more], s[more]
        res2 = polish_kernel(
            sy.p_arc, sy.p_n, sy.p_h, sy.p_c, sy.p_rho, sy.p_hole, rows[more], th2, t2, s2,
            NEWTON_MORE, 0.1, 0.0, np.empty(len(more), dtype=bool),
        )  # fmt: skip
        # a pose the further steps pushed out keeps its first form
        fine = res2 <= eps
        upd = more[fine]
        theta[upd], t[upd], s[upd], res[upd] = th2[fine], t2[fine], s2[fine], res2[fine]
    theta = wrap_angle(theta)
    return one_per_pose(rows, theta, t, s, res, pose_theta, 10 * eps)


def one_per_pose(
    rows: np.ndarray,
    theta: np.ndarray,
    t: np.ndarray,
    s: np.ndarray,
    res: np.ndarray,
    d_theta: float,
    d_pos: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Poses rows (K,), theta (K,), t (K, 2), s (K,) with residuals res (K,) -> one
    of each run of equal ones (same row, theta within d_theta, t and s within d_pos):
    the best polished (next to a tangency a start from a coarse cell can stop within
    eps but short of the pose), in order of row and pose."""
    # by pose, not by angle only: distinct poses at one angle (the two branches, two
    # offsets) would otherwise part copies of one pose, which the neighbour test misses
    order = np.lexsort((s, t[:, 1], t[:, 0], theta, rows))
    rows, theta, t, s, res = rows[order], theta[order], t[order], s[order], res[order]
    same = np.zeros(len(rows), dtype=bool)
    same[1:] = (
        (rows[1:] == rows[:-1])
        & (np.abs(theta[1:] - theta[:-1]) <= d_theta)
        & (np.abs(t[1:] - t[:-1]).max(axis=1) <= d_pos)
        & (np.abs(s[1:] - s[:-1]) <= d_pos)
    )
    run = np.cumsum(~same)
    best = np.lexsort((res, run))
    pick = best[np.r_[True, run[best][1:] != run[best][:-1]]] if len(run) else best
    return rows[pick], theta[pick], t[pick], s[pick]


# ----------------------------------------------------------------------------- building


def build_system(
    kind: int, arc: np.ndarray, n: np.ndarray, h: np.ndarray, c: np.ndarray, rho: np.ndarray,
    hole: np.ndarray,
) -> System:  # fmt: skip
    """Driver / passenger form of M candidates of one kind with at least one arc among
    the pegs that fix theta (Type I: all four; Type II: the three left pegs).

    arc (M, P) bool, n (M, P, 2), h (M, P), c (M, P, 2), rho (M, P), hole (M, P, 2)
    per peg (P = 4 for Type I, 3 for Type II: pegs 0, 1 left, the rest right for
    Type I). The driver pair holds an arc, its circle first; a mixed passenger pair
    has its line first.
    """
    M = len(arc)
    rows = np.arange(M)
    if kind == 1:
        left_arc = arc[:, 0] | arc[:, 1]
        dr = np.where(left_arc[:, None], [0, 1], [2, 3])
        ps = np.where(left_arc[:, None], [2, 3], [0, 1])
        right_driver = ~left_arc
    else:
        first = np.argmax(arc[:, :3], axis=1)  # an arc among the left pegs
        others = np.array([[1, 2], [0, 2], [0, 1]])[first]
        dr = np.stack([first, others[:, 0]], 1)
        ps = np.stack([others[:, 1], others[:, 1]], 1)
        right_driver = np.zeros(M, dtype=bool)
    # driver: circle first
    swap = ~arc[rows, dr[:, 0]]
    dr = np.where(swap[:, None], dr[:, ::-1], dr)
    # passenger: line first when mixed
    swap = arc[rows, ps[:, 0]] & ~arc[rows, ps[:, 1]]
    ps = np.where(swap[:, None], ps[:, ::-1], ps)
    i1, i2, i3, i4 = dr[:, 0], dr[:, 1], ps[:, 0], ps[:, 1]
    a3, a4 = arc[rows, i3], arc[rows, i4]
    if kind == 1:
        same_circle = np.linalg.norm(c[rows, i3] - c[rows, i4], axis=1) <= SAME_CENTRE_REL * (
            np.abs(c[rows, i3]).sum(1) + rho[rows, i3]
        )
        vertical = hole[rows, i3, 0] == hole[rows, i4, 0]
        pat = np.select([~a3 & ~a4, ~a3 & a4, same_circle & vertical], [P_LL, P_LC, P_VERT], P_CC)
    else:
        pat = np.where(a3, P_C, P_L)

    n, h, c, rho = (np.nan_to_num(x) for x in (n, h, c, rho))

    def g(x: np.ndarray, i: np.ndarray) -> np.ndarray:
        return x[rows, i]

    c4 = g(c, i4)
    if kind == 1:
        c4 = np.where((pat == P_VERT)[:, None], g(c, i3), c4)  # one circle, exactly
    return System(
        kind=np.full(M, kind, dtype=np.int8),
        cc=arc[rows, i2],
        pat=pat,
        right_driver=right_driver,
        arc4=np.zeros(M, dtype=bool),
        c1=g(c, i1), r1=g(rho, i1),
        n2=g(n, i2), h2=g(h, i2), c2=g(c, i2), r2=g(rho, i2),
        n3=g(n, i3), h3=g(h, i3), c3=g(c, i3), r3=g(rho, i3),
        n4=g(n, i4), h4=g(h, i4), c4=c4, r4=g(rho, i4),
        H1=hole[rows, i1], H2=hole[rows, i2], H3=hole[rows, i3], H4=hole[rows, i4],
        p_arc=arc, p_n=n, p_h=h, p_c=c, p_rho=rho, p_hole=hole.astype(float),
    )  # fmt: skip


def equivalent_rows(sy: System) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows with the same contact equations up to a translation: -> rep (U,) one row per
    class, of (M,) each row's class (index into rep), shift (M, 2) its holes minus its
    representative's (world).

    A row's equations are its pegs (line ``n, h`` or circle ``c, rho``, and hole), the
    same whatever their order on a jaw (Type I: pegs 0, 1 left, 2, 3 right; Type II: all
    three left), and moving every hole by ``d`` moves every pose's ``t`` by ``d`` (the
    part-frame peg centres ``R^T (hole + s e_x - t)`` do not change). So a class's poses
    are its representative's, with ``t + shift``. Candidates of different work items
    often meet so (pegs given in another order, or with another peg in hole (0, 0)).
    """
    M, P = sy.p_arc.shape
    if not M:
        return np.zeros(0, int), np.zeros(0, int), np.zeros((0, 2))
    arc = sy.p_arc
    left = 2 if P == 4 else P
    hole = sy.p_hole
    # the lexicographically first left hole is the class's origin
    lh = hole[:, :left]
    o = np.lexsort((lh[..., 1], lh[..., 0]), axis=1)[:, 0]
    origin = lh[np.arange(M), o]
    rel = hole - origin[:, None, :]
    feat = np.concatenate(
        [
            arc[..., None].astype(float),
            np.where(arc[..., None], 0.0, sy.p_n),
            np.where(arc, 0.0, sy.p_h)[..., None],
            np.where(arc[..., None], sy.p_c, 0.0),
            np.where(arc, sy.p_rho, 0.0)[..., None],
            rel,
        ],
        axis=-1,
    )  # (M, P, 9)
    groups = [(0, left)] + ([(left, P)] if left < P else [])
    keys = []
    for lo, hi in groups:
        g = feat[:, lo:hi]
        order = np.lexsort(tuple(g[..., f] for f in range(g.shape[-1] - 1, -1, -1)), axis=1)
        keys.append(np.take_along_axis(g, order[..., None], axis=1).reshape(M, -1))
    # rows as byte strings (+ 0.0 makes -0.0 equal 0.0): a 1-d unique, far cheaper
    # for few rows than np.unique(axis=0)
    key = np.ascontiguousarray(np.concatenate(keys, axis=1) + 0.0)
    flat = key.view(np.dtype((np.void, key.dtype.itemsize * key.shape[1]))).ravel()
    _, rep, of = np.unique(flat, return_index=True, return_inverse=True)
    of = of.ravel()
    return rep, of, origin - origin[rep[of]]


def _chunks(sy: System, step: int) -> list[np.ndarray]:
    """Row indices by pattern (one residual form per batch), at most ``step`` at once."""
    out = []
    group = sy.pat.astype(np.int64) * 2 + sy.cc
    for gv in np.unique(group):
        members = np.flatnonzero(group == gv)
        out += [members[lo : lo + step] for lo in range(0, len(members), step)]
    return out


def solve(
    sy: System, finder: str, tol: Tolerance
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every pose of a system: -> row (K,), theta (K,), t (K, 2), s (K,).

    ``finder`` is ``"sampled"`` (the reference) or ``"exact"`` (the fast path,
    :func:`exact_poses`, once per class of :func:`equivalent_rows`); ``tol`` is the
    part's tolerance.
    Type II rows get ``s = 0``: the right peg's offset comes from :func:`arc_offset`
    or :func:`enumerator.pose.type2_offset`.
    """
    if finder == "exact":
        rep, of, shift = equivalent_rows(sy)
        reps = sy.take(rep)
        found_e = []
        # the exact kernels take mixed patterns (per-row forms): fewer, larger batches
        for lo in range(0, len(reps), CHUNK_EXACT):
            idx = np.arange(lo, min(lo + CHUNK_EXACT, len(reps)))
            r, th, t, s = exact_poses(reps.take(idx), tol)
            found_e.append((idx[r], th, t, s))
        if not found_e:
            return np.zeros(0, int), np.zeros(0), np.zeros((0, 2)), np.zeros(0)
        cls, th, t, s = (np.concatenate([f[i] for f in found_e]) for i in range(4))
        # every member of a class takes its representative's poses, moved with its holes
        members = np.argsort(of, kind="stable")
        count = np.bincount(of, minlength=len(rep))
        first = np.cumsum(count) - count
        each = count[cls]
        pose = np.repeat(np.arange(len(cls)), each)
        within = np.arange(len(pose)) - np.repeat(np.cumsum(each) - each, each)
        rows = members[first[cls[pose]] + within]
        order = np.lexsort((th[pose], rows))
        rows, pose = rows[order], pose[order]
        return rows, th[pose], t[pose] + shift[rows], s[pose]
    found = []
    for idx in _chunks(sy, CHUNK_SAMPLED):
        r, th, sg = sampled_roots(sy.take(idx), tol)
        found.append((idx[r], th, sg))
    if not found:
        return np.zeros(0, int), np.zeros(0), np.zeros((0, 2)), np.zeros(0)
    rows, theta, sig = (np.concatenate([f[i] for f in found]) for i in range(3))
    if not len(rows):
        return rows, theta, np.zeros((0, 2)), np.zeros(0)
    t, s, ok = recover(sy, rows, theta, sig, tol)  # (K, 2, 2), (K, 2), (K, 2)
    ok[:, 0] |= sy.kind[rows] == 2
    r, k = np.nonzero(ok)
    rows, theta = rows[r], theta[r]
    t, s = np.ascontiguousarray(t[r, k]), s[r, k]
    # a tangent root is bisected or minimised only to ~sqrt(ulp): the pose is taken to
    # the double root as the exact finder's are, so that a configuration exactly on a
    # boundary is decided by the rules (SPEC 5), not by that error
    none = np.zeros(len(rows), dtype=bool)
    _deflate_into(sy, rows, theta, t, s, np.empty(len(rows)), none, tol)
    return rows, wrap_angle(theta), t, s


def arc_offset(
    c4: np.ndarray, r4: np.ndarray, hole4: np.ndarray, theta: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Jaw offsets that put a right peg on an arc's offset circle (Type II).

    c4 (N, 2), r4 (N,) offset circle, hole4 (N, 2) hole without offset, pose theta
    (N,), t (N, 2) -> s (N, 2) both roots of ``|R^T(hole + s e_x - t) - c| = rho``,
    ok (N, 2) where they are real.
    """
    c, s = np.cos(theta), np.sin(theta)
    w = hole4 - t
    X = np.stack([c * w[:, 0] + s * w[:, 1], -s * w[:, 0] + c * w[:, 1]], 1) - c4
    b = c * X[:, 0] - s * X[:, 1]
    disc = b**2 - (X**2).sum(1) + r4**2
    root = np.sqrt(np.maximum(disc, 0.0))
    out = np.stack([-b + root, -b - root], 1)
    ok = np.stack([disc >= 0, disc > 0], 1)
    return out, ok
