"""Compiled pose solver for Type I candidates (numba), used by the fast enumerator.

Same contract as :func:`enumerator.pose.solve_type1`, different method, so the
two check each other: the degree-2 trigonometric consistency polynomial is mapped
to a quartic in ``t = tan(phi / 2)`` on two charts, ``theta = phi`` and
``theta = pi + phi`` with ``phi`` in [-pi/2, pi/2], so ``|t| <= 1`` and no root
hides at infinity (theta = pi is an ordinary point of the second chart). Real
roots in [-1, 1] are isolated by the real roots of the derivative (recursively
down to degree 1), so each monotone piece holds at most one root, found by
safeguarded Newton steps; a critical point where the polynomial vanishes to
rounding is a double root. The kernels' thresholds come from the part's tolerance
as :class:`KernelTols`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from enumerator.pose import type1_coefficients
from enumerator.tolerance import Tolerance

ROOT_ITER = 100  # safeguarded Newton / bisection steps per root (bisection alone: < 64)


class KernelTols(NamedTuple):
    """The kernels' thresholds (fields of :class:`enumerator.tolerance.Tolerance`)."""

    crit_zero_rel: float
    newton_stop: float
    break_same: float
    polish_step_max: float
    root_same: float
    det_min: float

    @classmethod
    def of(cls, tol: Tolerance) -> KernelTols:
        return cls(*(float(getattr(tol, f)) for f in cls._fields))


@nb.njit(cache=True)
def _wrap(th: float) -> float:
    """Angle in (-pi, pi]."""
    w = th - 2 * math.pi * math.floor((th + math.pi) / (2 * math.pi))
    return w + 2 * math.pi if w <= -math.pi else w


@nb.njit(cache=True)
def _horner(p: np.ndarray, deg: int, t: float) -> float:
    v = 0.0
    for i in range(deg, -1, -1):
        v = v * t + p[i]
    return v


@nb.njit(cache=True)
def _root_on(
    p: np.ndarray, dp: np.ndarray, deg: int, lo: float, hi: float, flo: float, stop: float
) -> float:
    """The root of a polynomial monotone on [lo, hi] with a sign change; dp = p'.

    Stops once a step (relative to max(1, |x|)) or the bracket is at most ``stop``.
    """
    x = 0.5 * (lo + hi)
    for _ in range(ROOT_ITER):
        fx = _horner(p, deg, x)
        if fx == 0.0:
            return x
        if (fx < 0.0) == (flo < 0.0):
            lo, flo = x, fx
        else:
            hi = x
        d = _horner(dp, deg - 1, x)
        nx = x - fx / d if d != 0.0 else 0.5 * (lo + hi)
        if not (lo < nx < hi):
            nx = 0.5 * (lo + hi)
        if abs(nx - x) <= stop * max(1.0, abs(x)) or hi - lo <= stop:
            return nx
        x = nx
    return x


@nb.njit(cache=True)
def _roots_between(
    p: np.ndarray,
    dp: np.ndarray,
    deg: int,
    br: np.ndarray,
    nbr: int,
    out: np.ndarray,
    tols: KernelTols,
) -> int:
    """Roots of a polynomial monotone between consecutive sorted breakpoints.

    ``tols.crit_zero_rel`` decides a zero at a breakpoint.
    """
    scale = 0.0
    for i in range(deg + 1):
        scale += abs(p[i])
    if scale == 0.0:
        return 0
    tiny = tols.crit_zero_rel * scale
    n = 0
    fprev = _horner(p, deg, br[0])
    if abs(fprev) <= tiny:
        out[n] = br[0]
        n += 1
    for k in range(1, nbr):
        fk = _horner(p, deg, br[k])
        if abs(fk) <= tiny:
            if n == 0 or abs(out[n - 1] - br[k]) > tols.break_same:
                out[n] = br[k]
                n += 1
        elif abs(fprev) > tiny and (fprev < 0.0) != (fk < 0.0):
            out[n] = _root_on(p, dp, deg, br[k - 1], br[k], fprev, tols.newton_stop)
            n += 1
        fprev = fk
    return n


@nb.njit(cache=True)
def _real_roots(
    p: np.ndarray,
    deg: int,
    lo: float,
    hi: float,
    out: np.ndarray,
    work: np.ndarray,
    tols: KernelTols,
) -> int:
    """Real roots in [lo, hi] of sum p[i] t^i (formal degree ``deg`` <= 4).

    Bottom-up without recursion: the roots of derivative j+1 split [lo, hi] into
    pieces on which derivative j is monotone.
    """
    ders = work[: deg + 1, : deg + 2]  # row j: derivative j; column deg + 1 unused
    for j in range(deg + 1):
        for i in range(deg + 2):
            ders[j, i] = 0.0
    for i in range(deg + 1):
        ders[0, i] = p[i]
    for j in range(1, deg + 1):
        for i in range(deg - j + 1):
            ders[j, i] = (i + 1) * ders[j - 1, i + 1]
    roots = work[deg + 1]
    br = work[deg + 2]
    nroots = 0  # roots of derivative j+1, starting with the constant (none)
    for j in range(deg - 1, -1, -1):
        nbr = 0
        br[nbr] = lo
        nbr += 1
        for a in range(nroots):
            if lo < roots[a] < hi and roots[a] > br[nbr - 1]:
                br[nbr] = roots[a]
                nbr += 1
        br[nbr] = hi
        nbr += 1
        nroots = _roots_between(ders[j], ders[j + 1], deg - j, br, nbr, roots, tols)
    for a in range(nroots):
        out[a] = roots[a]
    return nroots


@nb.njit(cache=True)
def trig2_roots(k: np.ndarray, out: np.ndarray, work: np.ndarray, tols: KernelTols) -> int:
    """Real roots in (-pi, pi] of k0 + k1c cos + k1s sin + k2c cos2 + k2s sin2.

    k (5,), out (>= 8,), tols -> number of roots written (an identically zero
    polynomial has none: its poses are a continuum, a degenerate case).
    """
    p = work[8]
    t = work[9]
    found = work[10]
    nf = 0
    for chart in range(2):
        sgn = 1.0 if chart == 0 else -1.0  # theta = pi + phi flips the odd terms
        k0, k1c, k1s, k2c, k2s = k[0], sgn * k[1], sgn * k[2], k[3], k[4]
        p[4] = k0 - k1c + k2c
        p[3] = 2 * k1s - 4 * k2s
        p[2] = 2 * k0 - 6 * k2c
        p[1] = 2 * k1s + 4 * k2s
        p[0] = k0 + k1c + k2c
        nr = _real_roots(p, 4, -1.0, 1.0, t, work, tols)
        for r in range(nr):
            th = 2.0 * math.atan(t[r]) + (0.0 if chart == 0 else math.pi)
            found[nf] = th
            nf += 1
    # polish on the trigonometric form, wrap, and drop copies (chart seams, double roots)
    n = 0
    for r in range(nf):
        th = found[r]
        for _ in range(2):
            c, s = math.cos(th), math.sin(th)
            c2, s2 = math.cos(2 * th), math.sin(2 * th)
            f = k[0] + k[1] * c + k[2] * s + k[3] * c2 + k[4] * s2
            df = -k[1] * s + k[2] * c - 2 * k[3] * s2 + 2 * k[4] * c2
            if df != 0.0:
                step = f / df
                if abs(step) < tols.polish_step_max:
                    th -= step
        th = _wrap(th)
        dup = False
        for q in range(n):
            if abs(_wrap(th - out[q])) < tols.root_same:
                dup = True
        if not dup:
            out[n] = th
            n += 1
    return n


@nb.njit(cache=True)
def _solve_rows(
    n: np.ndarray,
    h: np.ndarray,
    c0: np.ndarray,
    right: np.ndarray,
    th: float,
    res: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    det_min: float,
) -> bool:
    """(t_x, t_y, s) at angle ``th`` from the best-conditioned three of four rows;
    False when their |det| is at most ``det_min``."""
    c, s = math.cos(th), math.sin(th)
    for k in range(4):
        nwx = c * n[k, 0] - s * n[k, 1]
        nwy = s * n[k, 0] + c * n[k, 1]
        a[k, 0] = -n[k, 0]
        a[k, 1] = -n[k, 1]
        a[k, 2] = right[k] * nwx
        b[k] = h[k] - (nwx * c0[k, 0] + nwy * c0[k, 1])
    best = 0.0
    drop_best = -1
    for drop in range(4):
        r0, r1, r2 = (
            (1, 2, 3)
            if drop == 0
            else (0, 2, 3)
            if drop == 1
            else ((0, 1, 3) if drop == 2 else (0, 1, 2))
        )
        det = (
            a[r0, 0] * (a[r1, 1] * a[r2, 2] - a[r1, 2] * a[r2, 1])
            - a[r0, 1] * (a[r1, 0] * a[r2, 2] - a[r1, 2] * a[r2, 0])
            + a[r0, 2] * (a[r1, 0] * a[r2, 1] - a[r1, 1] * a[r2, 0])
        )
        if abs(det) > abs(best):
            best = det
            drop_best = drop
    if drop_best < 0 or abs(best) <= det_min:
        return False
    drop = drop_best
    r0, r1, r2 = (
        (1, 2, 3)
        if drop == 0
        else (0, 2, 3)
        if drop == 1
        else ((0, 1, 3) if drop == 2 else (0, 1, 2))
    )
    # Cramer's rule on the chosen rows, without allocating
    p0, p1, p2 = a[r0], a[r1], a[r2]
    q0, q1, q2 = b[r0], b[r1], b[r2]
    x0 = (
        q0 * (p1[1] * p2[2] - p1[2] * p2[1])
        - p0[1] * (q1 * p2[2] - p1[2] * q2)
        + p0[2] * (q1 * p2[1] - p1[1] * q2)
    ) / best
    x1 = (
        p0[0] * (q1 * p2[2] - p1[2] * q2)
        - q0 * (p1[0] * p2[2] - p1[2] * p2[0])
        + p0[2] * (p1[0] * q2 - q1 * p2[0])
    ) / best
    x2 = (
        p0[0] * (p1[1] * q2 - q1 * p2[1])
        - p0[1] * (p1[0] * q2 - q1 * p2[0])
        + q0 * (p1[0] * p2[1] - p1[1] * p2[0])
    ) / best
    res[0] = c * x0 - s * x1
    res[1] = s * x0 + c * x1
    res[2] = x2
    return True


@nb.njit(cache=True)
def _solve_all(
    k: np.ndarray,
    n: np.ndarray,
    h: np.ndarray,
    c0: np.ndarray,
    right: np.ndarray,
    tols: KernelTols,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    N = k.shape[0]
    theta = np.zeros((N, 4))
    t = np.zeros((N, 4, 2))
    s = np.zeros((N, 4))
    ok = np.zeros((N, 4), dtype=np.bool_)
    roots = np.empty(8)
    res = np.empty(3)
    work = np.zeros((11, 8))
    a = np.empty((4, 3))
    b = np.empty(4)
    for i in range(N):
        nr = trig2_roots(k[i], roots, work, tols)
        m = 0
        for r in range(nr):
            if m >= 4:
                break
            if _solve_rows(n[i], h[i], c0[i], right, roots[r], res, a, b, tols.det_min):
                theta[i, m] = roots[r]
                t[i, m, 0] = res[0]
                t[i, m, 1] = res[1]
                s[i, m] = res[2]
                ok[i, m] = True
                m += 1
    return theta, t, s, ok


def solve_type1_fast(
    n: np.ndarray, h: np.ndarray, c0: np.ndarray, right: np.ndarray, tol: Tolerance
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All poses of Type I candidates; shapes as :func:`enumerator.pose.solve_type1`."""
    n = np.ascontiguousarray(n, dtype=np.float64)
    h = np.ascontiguousarray(h, dtype=np.float64)
    c0 = np.ascontiguousarray(c0, dtype=np.float64)
    k = np.ascontiguousarray(type1_coefficients(n, h, c0, right))
    return _solve_all(k, n, h, c0, np.asarray(right, dtype=np.float64), KernelTols.of(tol))
