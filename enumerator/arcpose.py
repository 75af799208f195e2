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
* :func:`polynomial_roots` (the fast enumerator): the *norm* ``g = F_+ F_-`` equals
  ``P^2 - Q^2 D`` when ``F = P + sigma Q sqrt(D)``, a trigonometric polynomial of a
  degree known per pattern (``NORM_DEGREE``); every real root of either branch is
  a root of ``g``. ``g`` is interpolated exactly from ``2 d + 1`` or more samples
  (FFT), and all roots of ``z^d g(z)`` (``z = e^{i theta}``) come from its companion
  matrix; those near the unit circle are polished by Newton steps on ``g`` (smooth
  through tangencies) and their neighbourhoods scanned on both branches for sign
  changes (the coefficients carry the rounding of g's largest values, so roots
  where g is small against them are located only roughly by the eigenvalues).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from enumerator.pose import wrap_angle

# Trig degree of the norm g per (kind, driver is circle/circle, passenger pattern);
# counted with sqrt(D) as degree 1 (D has degree 2): see the module docstring.
N_FFT = 64  # > 2 * 16 + 1: every norm below is interpolated exactly
SAMPLES = 2048  # reference: theta samples per full turn
BISECT = 60
NEWTON = 8
ROOT_WINDOW = 0.05  # |z| this far from 1 may still polish onto the unit circle
END_SAMPLES = 256  # reference: samples between a branch end and its last sample
LOCAL_HALF = 0.02  # fast: rad scanned on each side of a root estimate of the norm
LOCAL_SAMPLES = 65
CHUNK_SAMPLED = 64  # candidates sampled at once (memory: CHUNK x SAMPLES per array)
CHUNK_POLY = 4096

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


def recover(
    sy: System, theta: np.ndarray, sigma: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Translation and offset at roots: theta, sigma (M, K) ->
    t (M, K, 2, 2), s (M, K, 2), ok (M, K, 2) (two offsets where a circle gives them).
    """
    c, s = np.cos(theta), np.sin(theta)
    W, U, Y, D = driver(sy, theta)
    q1 = (U + (sigma * np.sqrt(np.maximum(D, 0.0)))[..., None] * Y) / W[..., None]
    e = np.stack([c, -s], -1)
    R_q1 = np.stack([c * q1[..., 0] - s * q1[..., 1], s * q1[..., 0] + c * q1[..., 1]], -1)
    t_d = _b(sy.H1) - R_q1  # part translation in the driver jaw's frame
    A3 = q1 + _rt(sy.H3 - sy.H1, c, s)
    A4 = q1 + _rt(sy.H4 - sy.H1, c, s)
    n3, h3, c3 = _b(sy.n3), _b(sy.h3), _b(sy.c3)
    n4, h4, c4, r4 = _b(sy.n4), _b(sy.h4), _b(sy.c4), _b(sy.r4)
    r3 = _b(sy.r3)
    pat = _b(sy.pat)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_line3 = (h3 - _dot(n3, A3)) / _dot(n3, e)
        X3, X4 = A3 - c3, A4 - c4
        d34 = X3 - X4
        k = _dot(e, d34)
        s_cc = (_dot(X4, X4) - _dot(X3, X3) - r4**2 + r3**2) / (2 * k)
        # s on a circle through the passenger (Type I vertical) or the fourth peg
        circ_X = np.where((pat == P_VERT)[..., None], X3, X4)[..., None, :]
        circ_r = np.where(pat == P_VERT, r3, r4)[..., None]
        b_ = _dot(e[..., None, :], circ_X)
        disc = b_**2 - _dot(circ_X, circ_X) + circ_r**2
        two = np.array([1.0, -1.0])
        s_circ = -b_ + two * np.sqrt(np.maximum(disc, 0.0))
        circ_ok = disc >= -1e-9 * np.maximum(circ_r**2, 1.0)
        s_line4 = (h4 - _dot(n4, A4)) / _dot(n4, e)
    one = np.stack([np.ones_like(theta, dtype=bool), np.zeros_like(theta, dtype=bool)], -1)
    s_rel = np.where(
        (pat == P_LL)[..., None] | (pat == P_LC)[..., None],
        s_line3[..., None],
        np.where((pat == P_CC)[..., None], s_cc[..., None], s_circ),
    )
    ok = np.where((pat == P_VERT)[..., None], circ_ok, one)
    # Type II: the right peg's offset comes later (arc_offset / type2_offset)
    t2 = _b(sy.kind == 2)
    s_rel = np.where(t2[..., None], 0.0, s_rel)
    ok = np.where(t2[..., None], one, ok)
    del s_line4
    # a right driver: the left jaw sits at -s_rel and the part moves with the frame
    rd = _b(sy.right_driver & (sy.kind == 1))[..., None]
    s_out = np.where(rd, -s_rel, s_rel)
    ex = np.array([1.0, 0.0])
    with np.errstate(invalid="ignore"):
        t = t_d[..., None, :] - np.where(rd[..., None], s_rel[..., None] * ex, 0.0)
    ok &= np.isfinite(s_out) & np.isfinite(t).all(-1)
    return t, s_out, ok


# ----------------------------------------------------------------------------- roots


def _real_branch(sy: System, theta: np.ndarray, sigma: float) -> np.ndarray:
    """F_sigma where the branch exists (D >= 0), NaN elsewhere; (M, T)."""
    D = driver(sy, theta)[3]
    f = residual(sy, theta, sigma)
    return np.where(D >= 0, np.real(f), np.nan)


def _scale(sy: System, theta: np.ndarray) -> np.ndarray:
    """(M,) a magnitude of F for relative tests (its largest sampled value)."""
    f = np.abs(residual(sy, theta, 1.0))
    return np.maximum(np.nanmax(np.where(np.isfinite(f), f, 0.0), axis=1), 1e-300)


def _bisect(sy: System, rows: np.ndarray, lo: np.ndarray, hi: np.ndarray, sig: np.ndarray,
            flo: np.ndarray) -> np.ndarray:  # fmt: skip
    """Sign-change bisection on F_sig between lo and hi, per bracket (K,)."""
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        fm = np.empty(len(rows))
        for sv in (1.0, -1.0):
            pick = sig == sv
            if pick.any():
                fm[pick] = _real_branch(sy.take(rows[pick]), mid[pick, None], sv)[:, 0]
        fm = np.where(np.isnan(fm), flo, fm)  # left the domain: keep the lower half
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
        d = driver(sy.take(rows), mid[:, None])[3][:, 0]
        ins = d >= 0
        inside = np.where(ins, mid, inside)
        outside = np.where(ins, outside, mid)
    return inside


def sampled_roots(sy: System, samples: int = SAMPLES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All roots of both branches by dense sampling (the reference's root finder).

    Returns flat arrays row (K,), theta (K,), sigma (K,). A root is missed only when
    two roots of one branch fall between neighbouring samples (2 pi / samples apart)
    without a dip of |F| that the tangent search catches; on a generic part roots
    are simple and far further apart, so none is missed.
    """
    M = len(sy)
    if M == 0:
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    grid = np.linspace(-np.pi, np.pi, samples, endpoint=False) + np.pi / samples
    theta = np.broadcast_to(grid, (M, samples))
    D = driver(sy, theta)[3]
    inside = D >= 0
    scale = _scale(sy, theta)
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
    r, k = np.nonzero(dmin)
    if len(r):
        lo, hi = th0[r, k], th1[r, k]
        at = _golden_min_d(sy, r, lo.copy(), hi.copy())
        gap = driver(sy.take(r), at[:, None])[3][:, 0] < 0
        if gap.any():
            r, lo, hi, at = r[gap], lo[gap], hi[gap], at[gap]
            ends += [(r, lo, at), (r, hi, at)]
    for sv in (1.0, -1.0):
        f = np.where(inside, np.real(residual(sy, theta, sv)), np.nan)
        other = np.where(inside, np.real(residual(sy, theta, -sv)), np.nan)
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
            got = _end_scan(sy, r, ins, out_, sv)
            rows_o.append(got[0])
            th_o.append(got[1])
            sg_o.append(got[2])
        del other
        # tangent poses: a local minimum of |F| with no sign change may touch zero
        fa = np.abs(f)
        dip = both & inside[:, prv] & (fa <= fa[:, prv]) & (fa < fa[:, nxt])
        dip &= np.sign(f[:, prv]) == np.sign(f)
        dip &= np.sign(f1) == np.sign(f)
        dip &= fa < 1e-3 * scale[:, None]
        r, k = np.nonzero(dip)
        if len(r):
            th_d = _golden_min(sy, r, theta[r, k] - 2 * np.pi / samples,
                               theta[r, k] + 2 * np.pi / samples, sv, np.sign(f[r, k]))  # fmt: skip
            fd = np.real(residual(sy.take(r), th_d[:, None], sv))[:, 0]
            hit = np.abs(fd) <= 1e-9 * scale[r]
            rows_o.append(r[hit])
            th_o.append(th_d[hit])
            sg_o.append(np.full(int(hit.sum()), sv))
            # two close roots: the minimum crosses zero, bracket each side
            cross = ~hit & (np.sign(fd) != np.sign(f[r, k]))
            for lo, hi in (
                (theta[r, k] - 2 * np.pi / samples, th_d),
                (th_d, theta[r, k] + 2 * np.pi / samples),
            ):
                rr = r[cross]
                if len(rr):
                    flo = np.real(residual(sy.take(rr), lo[cross][:, None], sv))[:, 0]
                    rows_o.append(rr)
                    th_o.append(_bisect(sy, rr, lo[cross], hi[cross], np.full(len(rr), sv), flo))
                    sg_o.append(np.full(len(rr), sv))
    if not rows_o:
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    return np.concatenate(rows_o), wrap_angle(np.concatenate(th_o)), np.concatenate(sg_o)


def _end_scan(
    sy: System, r: np.ndarray, ins: np.ndarray, out_: np.ndarray, sv: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roots of branch sv between ``ins`` (D >= 0) and the domain end before ``out_``.

    Near a branch end F moves like a square root: it is sampled towards the end on a
    quadratic grid, so close roots next to a tangency are separated; at the end itself
    sqrt(D) is rounding, so the branches' mean (F without it) stands for F there, and
    a root at the tangency is a sign change next to the end too.
    """
    end = _domain_end(sy, r, ins.copy(), out_.copy())
    frac = (np.arange(END_SAMPLES + 1) / END_SAMPLES) ** 2
    grid = end[:, None] + (ins - end)[:, None] * frac
    sub = sy.take(r)
    fs = np.real(residual(sub, grid, sv))
    fs[:, 0] = 0.5 * (fs[:, 0] + np.real(residual(sub, grid[:, :1], -sv))[:, 0])
    ch = np.sign(fs[:, 1:]) != np.sign(fs[:, :-1])
    rr, kk = np.nonzero(ch)
    if not len(rr):
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    lo, hi = grid[rr, kk + 1], grid[rr, kk]
    sig = np.full(len(rr), sv)
    return r[rr], _bisect(sy, r[rr], lo, hi, sig, fs[rr, kk + 1]), sig


def _golden_min_d(sy: System, rows: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """theta minimising D on [lo, hi] per row (golden section)."""
    g = (np.sqrt(5) - 1) / 2
    sub = sy.take(rows)
    for _ in range(BISECT):
        a = hi - g * (hi - lo)
        b = lo + g * (hi - lo)
        left = driver(sub, a[:, None])[3][:, 0] < driver(sub, b[:, None])[3][:, 0]
        hi = np.where(left, b, hi)
        lo = np.where(left, lo, a)
    return 0.5 * (lo + hi)


def _golden_min(
    sy: System, rows: np.ndarray, lo: np.ndarray, hi: np.ndarray, sv: float, sign: np.ndarray
) -> np.ndarray:
    """theta minimising ``sign F_sv`` on [lo, hi] per row (golden section): the extremum
    towards zero of a residual that keeps ``sign`` at the samples."""
    g = (np.sqrt(5) - 1) / 2
    sub = sy.take(rows)
    for _ in range(BISECT):
        a = hi - g * (hi - lo)
        b = lo + g * (hi - lo)
        fa = sign * np.real(residual(sub, a[:, None], sv))[:, 0]
        fb = sign * np.real(residual(sub, b[:, None], sv))[:, 0]
        left = fa < fb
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


def polynomial_roots(sy: System) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All real roots of both branches from the norm polynomial (the fast root finder).

    Every root of F_+ or F_- is a root of g; all roots of the degree-2d polynomial
    ``z^d g(z)`` come from its companion matrix (numpy's eigenvalues). Roots with
    ``| |z| - 1 | < ROOT_WINDOW`` are polished by Newton steps on g and returned
    with both branches (``D`` clipped at 0: a tangency); the validity check decides.
    -> row (K,), theta (K,), sigma (K,).
    """
    M = len(sy)
    if M == 0:
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    coef = norm_coefficients(sy)
    deg = sy.degree
    rows_o, th_o = [], []
    scale_all = np.abs(coef).max(axis=1)
    for d in np.unique(deg):
        sel = np.flatnonzero((deg == d) & (scale_all > 0))
        if not len(sel):
            continue
        # z^d g(z) = sum_{k=-d..d} c_k z^{k+d}; highest power first
        idx = np.arange(d, -d - 1, -1) % N_FFT
        p = coef[sel][:, idx]
        sc = scale_all[sel]
        # trailing degrees that vanish (the pattern's bound is not always reached)
        top = np.zeros(len(sel), dtype=int)
        for q in range(d):
            small = np.abs(p[np.arange(len(sel)), top]) <= 1e-13 * sc
            top = np.where(small & (top == q), q + 1, top)
        for lead in np.unique(top):
            rr = sel[top == lead]
            pp = p[top == lead][:, lead : 2 * d + 1 - lead]
            n = pp.shape[1] - 1
            if n < 1:
                continue
            comp = np.zeros((len(rr), n, n), dtype=complex)
            comp[:, 0, :] = -pp[:, 1:] / pp[:, :1]
            if n > 1:
                comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
            z = np.linalg.eigvals(comp)
            near = np.abs(np.abs(z) - 1.0) < ROOT_WINDOW
            r, k = np.nonzero(near)
            rows_o.append(rr[r])
            th_o.append(np.angle(z[r, k]))
    if not rows_o:
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    rows = np.concatenate(rows_o)
    est = np.concatenate(th_o)
    th = _newton(sy.take(rows), est)
    rows2 = np.concatenate([rows, rows])
    th2 = np.concatenate([th, th])
    sig = np.concatenate([np.ones(len(th)), -np.ones(len(th))])
    # the norm's coefficients carry rounding of its largest values, so a root where
    # g is small against them (two close roots, say) is only located roughly: each
    # estimate's neighbourhood is scanned on both branches and sign changes bisected
    lr, lt, ls = _local_roots(sy, rows, est)
    # roots beside a tangency sit where g is smallest against its coefficients:
    # the branch ends (roots of D, a well-conditioned quartic) are scanned as in the
    # reference, over LOCAL_HALF on their inside
    er, et, es = _end_roots(sy)
    return (
        np.concatenate([rows2, lr, er]),
        wrap_angle(np.concatenate([th2, lt, et])),
        np.concatenate([sig, ls, es]),
    )


def _end_roots(sy: System) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roots of both branches within LOCAL_HALF inside every end of their domain."""
    grid = 2 * np.pi * np.arange(8) / 8
    D = driver(sy, np.broadcast_to(grid, (len(sy), 8)))[3]
    c = np.fft.fft(D, axis=1) / 8  # degree 2: exact
    p = c[:, [2, 1, 0, 7, 6]]  # z^2 D(z), highest power first
    sc = np.abs(p).max(axis=1)
    ok = np.abs(p[:, 0]) > 1e-12 * np.where(sc > 0, sc, 1.0)
    rows_o, th_o, sg_o = [], [], []
    idx = np.flatnonzero(ok)
    if len(idx):
        comp = np.zeros((len(idx), 4, 4), dtype=complex)
        comp[:, 0, :] = -p[idx, 1:] / p[idx, :1]
        comp[:, [1, 2, 3], [0, 1, 2]] = 1.0
        z = np.linalg.eigvals(comp)
        r, k = np.nonzero(np.abs(np.abs(z) - 1.0) < ROOT_WINDOW)
        rows, th = idx[r], np.angle(z[r, k])
        probe = 1e-6  # the end sits this close to the estimate: which side is inside
        for side in (1.0, -1.0):
            d_in = driver(sy.take(rows), (th + side * probe)[:, None])[3][:, 0]
            d_out = driver(sy.take(rows), (th - side * probe)[:, None])[3][:, 0]
            use = (d_in >= 0) & (d_out < 0)
            ins = th + side * np.where(use, LOCAL_HALF, probe)
            out_ = th - side * probe
            for sv in (1.0, -1.0):
                if use.any():
                    got = _end_scan(sy, rows[use], ins[use], out_[use], sv)
                    rows_o.append(got[0])
                    th_o.append(got[1])
                    sg_o.append(got[2])
    if not rows_o:
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    return np.concatenate(rows_o), np.concatenate(th_o), np.concatenate(sg_o)


def _local_roots(
    sy: System, rows: np.ndarray, centre: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sign changes of both branch residuals within LOCAL_HALF of each estimate."""
    grid = centre[:, None] + np.linspace(-LOCAL_HALF, LOCAL_HALF, LOCAL_SAMPLES)
    sub = sy.take(rows)
    inside = driver(sub, grid)[3] >= 0
    out_r, out_t, out_s = [], [], []
    for sv in (1.0, -1.0):
        f = np.where(inside, np.real(residual(sub, grid, sv)), np.nan)
        ch = inside[:, 1:] & inside[:, :-1] & (np.sign(f[:, 1:]) != np.sign(f[:, :-1]))
        r, k = np.nonzero(ch)
        if len(r):
            out_r.append(rows[r])
            sig = np.full(len(r), sv)
            out_t.append(_bisect(sub, r, grid[r, k], grid[r, k + 1], sig, f[r, k]))
            out_s.append(sig)
    if not out_r:
        return np.zeros(0, int), np.zeros(0), np.zeros(0)
    return np.concatenate(out_r), np.concatenate(out_t), np.concatenate(out_s)


def _newton(sy: System, theta: np.ndarray) -> np.ndarray:
    """Newton steps on the norm g = F_+ F_- (smooth through the branch ends, where a
    branch residual is not), central differences, steps clipped; theta (M,)."""
    h = 1e-7
    for _ in range(NEWTON):
        tt = theta[:, None] + np.array([0.0, -h, h])
        g = np.real(residual(sy, tt, 1.0) * residual(sy, tt, -1.0))
        dg = (g[:, 2] - g[:, 1]) / (2 * h)
        ok = np.isfinite(g[:, 0]) & np.isfinite(dg) & (dg != 0)
        step = np.where(ok, g[:, 0] / np.where(ok, dg, 1.0), 0.0)
        theta = theta - np.clip(step, -0.05, 0.05)
    return theta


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
        same_circle = np.linalg.norm(c[rows, i3] - c[rows, i4], axis=1) <= 1e-12 * (
            np.abs(c[rows, i3]).sum(1) + rho[rows, i3]
        )
        vertical = hole[rows, i3, 0] == hole[rows, i4, 0]
        pat = np.select([~a3 & ~a4, ~a3 & a4, same_circle & vertical], [P_LL, P_LC, P_VERT], P_CC)
    else:
        pat = np.where(a3, P_C, P_L)

    def g(x: np.ndarray, i: np.ndarray) -> np.ndarray:
        return np.nan_to_num(x[rows, i])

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
    )  # fmt: skip


def solve(sy: System, finder: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every pose of a system: -> row (K,), theta (K,), t (K, 2), s (K,).

    ``finder`` is ``"sampled"`` (the reference) or ``"polynomial"`` (the fast path).
    Type II rows get ``s = 0``: the right peg's offset comes from :func:`arc_offset`
    or :func:`enumerator.pose.type2_offset`.
    """
    find = sampled_roots if finder == "sampled" else polynomial_roots
    step = CHUNK_SAMPLED if finder == "sampled" else CHUNK_POLY
    found = []
    group = sy.pat.astype(np.int64) * 2 + sy.cc
    for gv in np.unique(group):
        members = np.flatnonzero(group == gv)
        for lo in range(0, len(members), step):
            idx = members[lo : lo + step]
            r, th, sg = find(sy.take(idx))
            found.append((idx[r], th, sg))
    if not found:
        return np.zeros(0, int), np.zeros(0), np.zeros((0, 2)), np.zeros(0)
    rows, theta, sig = (np.concatenate([f[i] for f in found]) for i in range(3))
    if not len(rows):
        return rows, theta, np.zeros((0, 2)), np.zeros(0)
    sub = sy.take(rows)
    t, s, ok = recover(sub, theta[:, None], sig[:, None])
    t, s, ok = t[:, 0], s[:, 0], ok[:, 0]  # (K, 2, 2), (K, 2), (K, 2)
    ok[:, 1] &= (sub.kind == 1) & (sub.pat == P_VERT)  # one circle: two offsets per pose
    ok[:, 0] |= sub.kind == 2
    r, k = np.nonzero(ok)
    return rows[r], theta[r], t[r, k], np.where(sub.kind[r] == 2, 0.0, s[r, k])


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
