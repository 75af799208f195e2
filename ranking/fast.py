"""Exact closed forms for four frictionless contacts, vectorised over configurations.

With force closure the null space of ``G`` (3x4) is spanned by ``lambda > 0``, so the
forces that resist ``w`` form the ray ``f = f_p + alpha lambda`` (``f_p`` the
least-squares solution of ``G f = -w``) cut by ``f >= 0``. ``max_k f_k`` grows with
``alpha``, hence the optimum takes the smallest feasible ``alpha``:

    alpha* = max_k (-f_p,k / lambda_k),   phi(w) = max_k (f_p,k + alpha* lambda_k).

The zonotope ``Z = {G f : 0 <= f <= 1}`` of four generators in general position has
12 facets: for each pair ``(i, j)`` the normal ``a = g_i x g_j`` and its opposite,
with support ``h(a) = sum_k max(0, a . g_k)``. ``phi(w)`` is the gauge of ``Z`` at
``-w``, so ``F_ball = 1 / min h(a)`` (unit normals) attained at ``w = -a``, and
``F_com = max |a_xy| / h(a)`` attained at ``w = (-a_xy / |a_xy|, 0)``.
"""

from __future__ import annotations

import numpy as np

from ranking.tolerance import SUPPORT_MIN
from ranking.worst import REASON_NOT_CLOSURE, WorstCase, empty_reasons

PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
REASON_FLAT = "degenerate: the origin lies on the boundary of the wrench zonotope"


def _rows(g: np.ndarray) -> np.ndarray:
    """(N, 3, 4) -> (3, 4, N) contiguous: per-entry arrays, fast elementwise kernels."""
    return np.ascontiguousarray(np.moveaxis(g, 0, -1))


def phi(g: np.ndarray, lam: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``phi(w)`` and the resisting forces (see :func:`phi_parts`): ``phi`` (N, K),
    ``f`` (N, K, 4)."""
    value, f = phi_parts(g, lam, w)
    return value, np.stack(f, axis=-1)


def phi_parts(g: np.ndarray, lam: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """``phi(w)`` and the resisting forces for every configuration and wrench.

    ``g`` (N, 3, 4); ``lam`` (N, 4) the positive null vectors (from
    :func:`ranking.contacts.null_vector`); ``w`` (K, 3) shared or (N, K, 3).
    Returns ``phi`` (N, K) and the four contacts' forces, (N, K) each. Meaningful
    only where force closure holds; elsewhere the values are arbitrary (callers mask
    them).

    ``f_p = G^T (G G^T)^{-1} (-w)`` with the 3x3 inverse by cofactors (``det(G G^T) =
    |lambda|^2`` by Cauchy-Binet, non-zero under force closure).
    """
    r = _rows(g)  # (3, 4, N)
    m = np.einsum("akn,bkn->abn", r, r)  # (3, 3, N) G G^T
    c00 = m[1, 1] * m[2, 2] - m[1, 2] ** 2
    c01 = m[0, 2] * m[1, 2] - m[0, 1] * m[2, 2]
    c02 = m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]
    c11 = m[0, 0] * m[2, 2] - m[0, 2] ** 2
    c12 = m[0, 1] * m[0, 2] - m[0, 0] * m[1, 2]
    c22 = m[0, 0] * m[1, 1] - m[0, 1] ** 2
    det = m[0, 0] * c00 + m[0, 1] * c01 + m[0, 2] * c02
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_det = (1.0 / det)[:, None]  # (N, 1)
    if w.ndim == 2:
        wx, wy, wt = (w[None, :, a] for a in range(3))  # (1, K)
    else:
        wx, wy, wt = (w[..., a] for a in range(3))  # (N, K)
    cols = [c[:, None] for c in (c00, c01, c02, c11, c12, c22)]
    y0 = -(cols[0] * wx + cols[1] * wy + cols[2] * wt) * inv_det  # (N, K)
    y1 = -(cols[1] * wx + cols[3] * wy + cols[4] * wt) * inv_det
    y2 = -(cols[2] * wx + cols[4] * wy + cols[5] * wt) * inv_det
    # particular solution per contact, (N, K) each; then the smallest feasible alpha
    fp = [r[0, k][:, None] * y0 + r[1, k][:, None] * y1 + r[2, k][:, None] * y2 for k in range(4)]
    lk = [lam[:, k][:, None] for k in range(4)]
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = -fp[0] / lk[0]
        for k in range(1, 4):
            np.maximum(alpha, -fp[k] / lk[k], out=alpha)
    f = [np.maximum(fp[k] + alpha * lk[k], 0.0) for k in range(4)]
    value = np.maximum(np.maximum(f[0], f[1]), np.maximum(f[2], f[3]))
    return value, f


def facets(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit facet normals and support values of ``Z = {G f : 0 <= f <= 1}``.

    ``g`` (N, 3, 4) -> ``normals`` (N, 12, 3), ``support`` (N, 12). Facet ``p < 6`` has
    normal ``g_i x g_j / |g_i x g_j|`` for ``(i, j) = PAIRS[p]``, facet ``p + 6`` the
    opposite one. Pairs of parallel generators give NaN normals.
    """
    r = _rows(g)  # (3, 4, N)
    n = g.shape[0]
    normals = np.empty((n, 12, 3))
    support = np.empty((n, 12))
    for p, (i, j) in enumerate(PAIRS):
        ax = r[1, i] * r[2, j] - r[2, i] * r[1, j]
        ay = r[2, i] * r[0, j] - r[0, i] * r[2, j]
        az = r[0, i] * r[1, j] - r[1, i] * r[0, j]
        with np.errstate(invalid="ignore", divide="ignore"):
            inv = 1.0 / np.sqrt(ax * ax + ay * ay + az * az)
            ax, ay, az = ax * inv, ay * inv, az * inv
        hp = np.zeros(n)
        hm = np.zeros(n)
        for k in range(4):
            if k in (i, j):
                continue  # a is orthogonal to g_i and g_j
            s = ax * r[0, k] + ay * r[1, k] + az * r[2, k]
            hp += np.maximum(s, 0.0)
            hm += np.maximum(-s, 0.0)
        hp[np.isnan(inv)] = np.nan
        hm[np.isnan(inv)] = np.nan
        normals[:, p, 0], normals[:, p, 1], normals[:, p, 2] = ax, ay, az
        normals[:, p + 6] = -normals[:, p]
        support[:, p], support[:, p + 6] = hp, hm
    return normals, support


def _finish(
    g: np.ndarray,
    lam: np.ndarray,
    closure: np.ndarray,
    value: np.ndarray,
    wrench: np.ndarray,
    index: np.ndarray,
    support_min: np.ndarray,
) -> WorstCase:
    n = g.shape[0]
    ok = closure & np.isfinite(value) & (support_min > SUPPORT_MIN)
    wrench = np.where(ok[:, None], wrench, np.nan)
    g_safe = np.where(ok[:, None, None], g, np.eye(3, 4))
    lam_safe = np.where(ok[:, None], lam, 1.0)
    _, f = phi(g_safe, lam_safe, np.where(ok[:, None], wrench, 0.0)[:, None])
    reason = empty_reasons(n)
    reason[~ok] = REASON_FLAT
    reason[~closure] = REASON_NOT_CLOSURE
    return WorstCase(
        value=np.where(ok, value, np.nan),
        wrench=wrench,
        forces=np.where(ok[:, None], f[:, 0], np.nan),
        tangential=None,
        index=index,
        ok=ok,
        reason=reason,
    )


Facets = tuple[np.ndarray, np.ndarray]


def f_ball(
    g: np.ndarray, lam: np.ndarray, closure: np.ndarray, fac: Facets | None = None
) -> WorstCase:
    """``F_ball`` (SPEC 4) of every configuration: ``g`` (N, 3, 4), ``lam`` (N, 4),
    ``closure`` (N,) from :func:`ranking.contacts.null_vector`; ``fac`` the output
    of :func:`facets` when already computed."""
    normals, support = facets(g) if fac is None else fac
    support = np.where(np.isnan(support), np.inf, support)
    p = np.argmin(support, axis=1)
    rows = np.arange(g.shape[0])
    h = support[rows, p]
    with np.errstate(divide="ignore"):
        value = np.where(np.isfinite(h), 1.0 / h, np.nan)
    return _finish(g, lam, closure, value, -normals[rows, p], p, h)


def f_com(
    g: np.ndarray, lam: np.ndarray, closure: np.ndarray, fac: Facets | None = None
) -> WorstCase:
    """``F_com`` (SPEC 4): the worst unit force through ``o``; shapes as :func:`f_ball`."""
    normals, support = facets(g) if fac is None else fac
    axy = np.linalg.norm(normals[..., :2], axis=-1)  # (N, 12)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(support > 0, axy / support, np.inf)
    ratio = np.where(np.isnan(ratio), np.inf, ratio)
    p = np.argmax(ratio, axis=1)
    rows = np.arange(g.shape[0])
    value = ratio[rows, p]
    n_xy = normals[rows, p, :2]
    with np.errstate(invalid="ignore", divide="ignore"):
        u = -n_xy / np.linalg.norm(n_xy, axis=-1, keepdims=True)
    wrench = np.concatenate([u, np.zeros((g.shape[0], 1))], axis=1)
    smin = np.where(np.isnan(support), 0.0, support).min(axis=1)
    return _finish(g, lam, closure, value, wrench, p, smin)


def f_task(g: np.ndarray, lam: np.ndarray, closure: np.ndarray, w: np.ndarray) -> WorstCase:
    """``F_task(W)`` without friction: ``w`` (K, 3) scaled task wrenches, or (N, K, 3)
    a list for each configuration; other shapes as :func:`f_ball`. ``index`` is the
    worst wrench of the list."""
    n = g.shape[0]
    lam_safe = np.where(closure[:, None], lam, 1.0)
    g_safe = np.where(closure[:, None, None], g, np.eye(3, 4))
    values, parts = phi_parts(g_safe, lam_safe, w)  # (N, K), 4 x (N, K)
    k = np.argmax(values, axis=1)
    rows = np.arange(n)
    value = values[rows, k]
    forces = np.stack([f[rows, k] for f in parts], axis=-1)
    ok = closure & np.isfinite(value)
    reason = empty_reasons(n)
    reason[~ok] = REASON_NOT_CLOSURE
    return WorstCase(
        value=np.where(ok, value, np.nan),
        wrench=np.where(ok[:, None], w[k] if w.ndim == 2 else w[rows, k], np.nan),
        forces=np.where(ok[:, None], forces, np.nan),
        tangential=None,
        index=k,
        ok=ok,
        reason=reason,
    )
