"""Pose solvers for four simultaneous peg/edge contacts, vectorised over candidates.

A peg with centre ``c`` (world) touches edge ``e`` of the part at pose
``(theta, t)`` when ``(R n_e) . (c - t) = h_e`` with ``h_e = n_e . a_e + r`` (the
offset line of SPEC V2). Writing ``u = R^T t`` makes the translation columns
constant::

    -n_e . u + delta (R n_e)_x s = h_e - (R n_e) . c0

where ``c0`` is the peg's hole without the jaw offset and ``delta`` is 1 for a
right-jaw peg. So only the last column(s) depend on theta, linearly in
(cos, sin), and:

* Type I (unknowns u, s; four rows): the 4x4 augmented determinant is a
  trigonometric polynomial of degree 2. Its roots are the unit-circle roots of a
  quartic in ``z = e^{i theta}``: no substitution singular at theta = pi.
* Type II (unknowns u; three left rows): the 3x3 determinant is
  ``A cos + B sin + C``; the right peg's offset ``s`` then follows from its row.

Every root is polished by Newton steps and returned with a mask; the caller checks
the contact residuals (SPEC V2) independently. The solvers' thresholds are fields of
the part's tolerance (``tol``, :class:`enumerator.tolerance.Tolerance`).
"""

from __future__ import annotations

import numpy as np

from enumerator.kernels import cross2
from enumerator.tolerance import TINY, Tolerance

NEWTON_STEPS = 6


def _trig_terms(n: np.ndarray, h: np.ndarray, c0: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per-row coefficients of ``(R n)_x = al c + be s`` and ``(R n).c0 - h = ga c + ze s - h``."""
    al, be = n[..., 0], -n[..., 1]
    ga = n[..., 0] * c0[..., 0] + n[..., 1] * c0[..., 1]
    ze = -n[..., 1] * c0[..., 0] + n[..., 0] * c0[..., 1]
    return al, be, ga, ze


def type1_coefficients(
    n: np.ndarray, h: np.ndarray, c0: np.ndarray, right: np.ndarray
) -> np.ndarray:
    """Trig-polynomial coefficients of the Type I consistency determinant.

    n (N, 4, 2) part-frame outward normals, h (N, 4) offsets, c0 (N, 4, 2) holes
    without the jaw offset, right (4,) 0/1 -> (N, 5) real coefficients
    ``[k0, k1c, k1s, k2c, k2s]`` of ``k0 + k1c cos + k1s sin + k2c cos2 + k2s sin2``.
    """
    al, be, ga, ze = _trig_terms(n, h, c0)
    d = np.asarray(right, dtype=float)
    al, be = al * d, be * d
    # col3_k = al c + be s;  col4_k = ga c + ze s - h
    out = np.zeros((*n.shape[:-2], 5))
    rows = range(4)
    for p in rows:
        for q in rows:
            if q <= p:
                continue
            r, s = [k for k in rows if k not in (p, q)]
            sign = -1.0 if (p + q + 1) % 2 else 1.0
            w = sign * cross2(n[..., p, :], n[..., q, :])
            # col3_r col4_s - col3_s col4_r, expanded in c^2, cs, s^2, c, s
            cc = al[..., r] * ga[..., s] - al[..., s] * ga[..., r]
            ss = be[..., r] * ze[..., s] - be[..., s] * ze[..., r]
            cs = (al[..., r] * ze[..., s] + be[..., r] * ga[..., s]) - (
                al[..., s] * ze[..., r] + be[..., s] * ga[..., r]
            )
            c1 = -(al[..., r] * h[..., s] - al[..., s] * h[..., r])
            s1 = -(be[..., r] * h[..., s] - be[..., s] * h[..., r])
            out[..., 0] += w * 0.5 * (cc + ss)
            out[..., 1] += w * c1
            out[..., 2] += w * s1
            out[..., 3] += w * 0.5 * (cc - ss)
            out[..., 4] += w * 0.5 * cs
    return out


def trig_eval(k: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Value and derivative of degree-2 trig polynomials; k (..., 5), theta (..., m)."""
    c, s = np.cos(theta), np.sin(theta)
    c2, s2 = np.cos(2 * theta), np.sin(2 * theta)
    k = k[..., None, :]
    f = k[..., 0] + k[..., 1] * c + k[..., 2] * s + k[..., 3] * c2 + k[..., 4] * s2
    df = -k[..., 1] * s + k[..., 2] * c - 2 * k[..., 3] * s2 + 2 * k[..., 4] * c2
    return f, df


def trig_roots(k: np.ndarray, tol: Tolerance) -> tuple[np.ndarray, np.ndarray]:
    """Real roots of ``k0 + k1c cos + k1s sin + k2c cos2 + k2s sin2`` in (-pi, pi].

    k (N, 5) -> theta (N, 4), ok (N, 4). Identically-zero polynomials get no roots
    (their poses form a continuum; the caller treats them as degenerate).
    """
    n = k.shape[0]
    scale = np.abs(k).sum(axis=1)
    # z^2 f(z) = c2 z^4 + c1 z^3 + c0 z^2 + conj(c1) z + conj(c2)
    c0 = k[:, 0].astype(complex)
    c1 = 0.5 * (k[:, 1] - 1j * k[:, 2])
    c2 = 0.5 * (k[:, 3] - 1j * k[:, 4])
    theta = np.zeros((n, 4))
    ok = np.zeros((n, 4), dtype=bool)
    live = scale > 0
    # necessary for a real root: |c0| <= 2|c1| + 2|c2|
    live &= np.abs(k[:, 0]) <= 2 * (np.abs(c1) + np.abs(c2)) * (1 + tol.real_slack)
    quartic = live & (np.abs(c2) > tol.quartic_lead_rel * scale)
    quad = live & ~quartic & (np.abs(c1) > tol.coef_zero_rel * scale)
    if quartic.any():
        q = np.flatnonzero(quartic)
        lead = c2[q]
        comp = np.zeros((len(q), 4, 4), dtype=complex)
        comp[:, 0, 0] = -c1[q] / lead
        comp[:, 0, 1] = -c0[q] / lead
        comp[:, 0, 2] = -np.conj(c1[q]) / lead
        comp[:, 0, 3] = -np.conj(c2[q]) / lead
        comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
        z = np.linalg.eigvals(comp)
        theta[q] = np.angle(z)
        ok[q] = np.abs(np.abs(z) - 1.0) < tol.quartic_window
    if quad.any():
        q = np.flatnonzero(quad)
        a, b, c = c1[q], c0[q], np.conj(c1[q])
        disc = np.sqrt(b * b - 4 * a * c)
        z = np.stack([(-b + disc) / (2 * a), (-b - disc) / (2 * a)], axis=1)
        theta[q, :2] = np.angle(z)
        ok[q, :2] = np.abs(np.abs(z) - 1.0) < tol.quartic_window
    for _ in range(NEWTON_STEPS):
        f, df = trig_eval(k, theta)
        step = np.where(np.abs(df) > 0, f / np.where(df == 0, 1.0, df), 0.0)
        theta = theta - np.where(ok, np.clip(step, -0.5, 0.5), 0.0)
    f, _ = trig_eval(k, theta)
    ok &= np.abs(f) <= tol.root_residual_rel * np.maximum(scale, TINY)[:, None]
    theta = wrap_angle(theta)
    # a double root polishes onto one angle twice: keep the first copy
    for r1 in range(4):
        for r0 in range(r1):
            same = (
                ok[:, r1]
                & ok[:, r0]
                & (np.abs(wrap_angle(theta[:, r1] - theta[:, r0])) < tol.root_same)
            )
            ok[:, r1] &= ~same
    return theta, ok


def wrap_angle(theta: np.ndarray) -> np.ndarray:
    """Angles wrapped into (-pi, pi]."""
    w = np.mod(theta + np.pi, 2 * np.pi) - np.pi
    return np.where(w <= -np.pi, w + 2 * np.pi, w)


def _solve_us(
    n: np.ndarray,
    h: np.ndarray,
    c0: np.ndarray,
    right: np.ndarray,
    theta: np.ndarray,
    tol: Tolerance,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Translation and offset for given angles (Type I): the best-conditioned 3 rows.

    n (N, 4, 2), h (N, 4), c0 (N, 4, 2), right (4,), theta (N,) ->
    t (N, 2), s (N,), ok (N,).
    """
    c, s_ = np.cos(theta)[:, None], np.sin(theta)[:, None]
    nx_w = c * n[..., 0] - s_ * n[..., 1]
    ny_w = s_ * n[..., 0] + c * n[..., 1]
    rhs = h - (nx_w * c0[..., 0] + ny_w * c0[..., 1])
    a = np.stack([-n[..., 0], -n[..., 1], np.asarray(right, float) * nx_w], axis=-1)  # (N,4,3)
    best_det = np.zeros(len(theta))
    x = np.zeros((len(theta), 3))
    for drop in range(4):
        keep = [k for k in range(4) if k != drop]
        m = a[:, keep, :]
        det = np.linalg.det(m)
        better = np.abs(det) > np.abs(best_det)
        if better.any():
            safe = np.where(better[:, None, None], m, np.eye(3))
            sol = np.linalg.solve(safe, np.where(better[:, None], rhs[:, keep], 0.0)[..., None])
            x[better] = sol[better, :, 0]
            best_det = np.where(better, det, best_det)
    ok = np.abs(best_det) > tol.det_min
    u = x[:, :2]
    t = np.stack(
        [c[:, 0] * u[:, 0] - s_[:, 0] * u[:, 1], s_[:, 0] * u[:, 0] + c[:, 0] * u[:, 1]], 1
    )
    return t, x[:, 2], ok


def solve_type1(
    n: np.ndarray, h: np.ndarray, c0: np.ndarray, right: np.ndarray, tol: Tolerance
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All poses of Type I candidates (two pegs per jaw).

    n (N, 4, 2), h (N, 4), c0 (N, 4, 2), right (4,) -> theta (N, 4), t (N, 4, 2),
    s (N, 4), ok (N, 4): up to four solutions per candidate.
    """
    k = type1_coefficients(n, h, c0, right)
    theta, ok = trig_roots(k, tol)
    N = n.shape[0]
    t = np.zeros((N, 4, 2))
    s = np.zeros((N, 4))
    rows, cols = np.nonzero(ok)
    if len(rows):
        tt, ss, good = _solve_us(n[rows], h[rows], c0[rows], right, theta[rows, cols], tol)
        t[rows, cols] = tt
        s[rows, cols] = ss
        ok[rows, cols] &= good
    return theta, t, s, ok


def type2_coefficients(n: np.ndarray, h: np.ndarray, c0: np.ndarray) -> np.ndarray:
    """``(A, B, C)`` of the Type II determinant ``A cos + B sin + C``.

    n (N, 3, 2), h (N, 3), c0 (N, 3, 2) for the three left pegs -> (N, 3).
    """
    _, _, ga, ze = _trig_terms(n, h, c0)
    out = np.zeros((*n.shape[:-2], 3))
    for k, (p, q) in enumerate([(1, 2), (0, 2), (0, 1)]):
        w = (1.0 if k % 2 == 0 else -1.0) * cross2(n[..., p, :], n[..., q, :])
        out[..., 0] += w * ga[..., k]
        out[..., 1] += w * ze[..., k]
        out[..., 2] -= w * h[..., k]
    return out


def solve_type2_left(
    n: np.ndarray, h: np.ndarray, c0: np.ndarray, tol: Tolerance
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses putting three left pegs in contact with their edges.

    n (N, 3, 2), h (N, 3), c0 (N, 3, 2) -> theta (N, 2), t (N, 2, 2), ok (N, 2).
    """
    abc = type2_coefficients(n, h, c0)
    a, b, c = abc[:, 0], abc[:, 1], abc[:, 2]
    amp = np.hypot(a, b)
    scale = amp + np.abs(c)
    live = amp > tol.coef_zero_rel * np.maximum(scale, TINY)
    ratio = np.where(live, -c / np.where(live, amp, 1.0), 2.0)
    tangent = np.abs(ratio) <= 1.0 + tol.tangent_slack
    phi = np.arctan2(b, a)
    delta = np.arccos(np.clip(ratio, -1.0, 1.0))
    theta = np.stack([phi + delta, phi - delta], axis=1)
    ok = np.stack([live & tangent, live & tangent & (delta > tol.root_split)], axis=1)
    for _ in range(2):  # polish
        f = a[:, None] * np.cos(theta) + b[:, None] * np.sin(theta) + c[:, None]
        df = -a[:, None] * np.sin(theta) + b[:, None] * np.cos(theta)
        theta = theta - np.where(np.abs(df) > 0, f / np.where(df == 0, 1, df), 0.0)
    theta = wrap_angle(theta)
    # translation from the best-conditioned pair of rows: n_p . u = (R n_p).c0_p - h_p
    pairs = [(0, 1), (0, 2), (1, 2)]
    crosses = np.stack([np.abs(cross2(n[:, p], n[:, q])) for p, q in pairs], axis=1)
    best = crosses.argmax(axis=1)
    ok &= (crosses.max(axis=1) > tol.det_min)[:, None]
    pq = np.array(pairs)[best]  # (N, 2)
    idx = np.arange(len(best))
    n_p, n_q = n[idx, pq[:, 0]], n[idx, pq[:, 1]]
    t = np.zeros((*theta.shape, 2))
    for m in range(2):
        cs, sn = np.cos(theta[:, m]), np.sin(theta[:, m])
        g = []
        for nn, hh, cc in (
            (n_p, h[idx, pq[:, 0]], c0[idx, pq[:, 0]]),
            (n_q, h[idx, pq[:, 1]], c0[idx, pq[:, 1]]),
        ):
            nwx = cs * nn[:, 0] - sn * nn[:, 1]
            nwy = sn * nn[:, 0] + cs * nn[:, 1]
            g.append(nwx * cc[:, 0] + nwy * cc[:, 1] - hh)
        det = cross2(n_p, n_q)
        det = np.where(det == 0, 1.0, det)
        ux = (g[0] * n_q[:, 1] - g[1] * n_p[:, 1]) / det
        uy = (n_p[:, 0] * g[1] - n_q[:, 0] * g[0]) / det
        t[:, m, 0] = cs * ux - sn * uy
        t[:, m, 1] = sn * ux + cs * uy
    return theta, t, ok


def type2_offset(
    n4: np.ndarray,
    h4: np.ndarray,
    c04: np.ndarray,
    theta: np.ndarray,
    t: np.ndarray,
    tol: Tolerance,
) -> tuple[np.ndarray, np.ndarray]:
    """Jaw offset that brings the right peg into contact (Type II).

    n4 (N, 2), h4 (N,), c04 (N, 2) hole without offset, theta (N,), t (N, 2) ->
    s (N,), ok (N,). A right edge with a vertical-free normal (|N_x| at most
    ``tol.offset_normal_min``) fixes no offset; such a peg can never preload the part
    (SPEC V6), so it is masked.
    """
    cs, sn = np.cos(theta), np.sin(theta)
    nwx = cs * n4[:, 0] - sn * n4[:, 1]
    nwy = sn * n4[:, 0] + cs * n4[:, 1]
    ok = np.abs(nwx) > tol.offset_normal_min
    num = h4 - (nwx * (c04[:, 0] - t[:, 0]) + nwy * (c04[:, 1] - t[:, 1]))
    return num / np.where(ok, nwx, 1.0), ok
