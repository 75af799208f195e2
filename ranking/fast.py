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


def phi(g: np.ndarray, lam: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``phi(w)`` and the resisting forces for every configuration and wrench.

    ``g`` (N, 3, 4); ``lam`` (N, 4) the positive null vectors (from
    :func:`ranking.contacts.null_vector`); ``w`` (K, 3) shared or (N, K, 3).
    Returns ``phi`` (N, K) and ``f`` (N, K, 4). Meaningful only where force closure
    holds; elsewhere the values are arbitrary (callers mask them).
    """
    n = g.shape[0]
    if w.ndim == 2:
        w = np.broadcast_to(w, (n, *w.shape))
    ggt = g @ g.swapaxes(-1, -2)  # (N, 3, 3)
    y = np.linalg.solve(ggt, -w.swapaxes(-1, -2))  # (N, 3, K)
    fp = (g.swapaxes(-1, -2) @ y).swapaxes(-1, -2)  # (N, K, 4)
    lam_b = lam[:, None, :]
    alpha = np.max(-fp / lam_b, axis=-1, keepdims=True)  # (N, K, 1)
    f = np.maximum(fp + alpha * lam_b, 0.0)
    return f.max(axis=-1), f


def facets(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit facet normals and support values of ``Z = {G f : 0 <= f <= 1}``.

    ``g`` (N, 3, 4) -> ``normals`` (N, 12, 3), ``support`` (N, 12). Facet ``p < 6`` has
    normal ``g_i x g_j / |g_i x g_j|`` for ``(i, j) = PAIRS[p]``, facet ``p + 6`` the
    opposite one. Pairs of parallel generators give NaN normals.
    """
    gi = g[:, :, [i for i, _ in PAIRS]].swapaxes(-1, -2)  # (N, 6, 3)
    gj = g[:, :, [j for _, j in PAIRS]].swapaxes(-1, -2)
    a = np.cross(gi, gj)
    with np.errstate(invalid="ignore", divide="ignore"):
        a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    s = a @ g  # (N, 6, 4)
    hp = np.maximum(s, 0.0).sum(axis=-1)
    hm = np.maximum(-s, 0.0).sum(axis=-1)
    return np.concatenate([a, -a], axis=1), np.concatenate([hp, hm], axis=1)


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


def f_ball(g: np.ndarray, lam: np.ndarray, closure: np.ndarray) -> WorstCase:
    """``F_ball`` (SPEC 4) of every configuration: ``g`` (N, 3, 4), ``lam`` (N, 4),
    ``closure`` (N,) from :func:`ranking.contacts.null_vector`."""
    normals, support = facets(g)
    support = np.where(np.isnan(support), np.inf, support)
    p = np.argmin(support, axis=1)
    rows = np.arange(g.shape[0])
    h = support[rows, p]
    with np.errstate(divide="ignore"):
        value = np.where(np.isfinite(h), 1.0 / h, np.nan)
    return _finish(g, lam, closure, value, -normals[rows, p], p, h)


def f_com(g: np.ndarray, lam: np.ndarray, closure: np.ndarray) -> WorstCase:
    """``F_com`` (SPEC 4): the worst unit force through ``o``; shapes as :func:`f_ball`."""
    normals, support = facets(g)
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
    """``F_task(W)`` without friction: ``w`` (K, 3) scaled task wrenches; other shapes
    as :func:`f_ball`. ``index`` is the worst wrench of the list."""
    n = g.shape[0]
    lam_safe = np.where(closure[:, None], lam, 1.0)
    g_safe = np.where(closure[:, None, None], g, np.eye(3, 4))
    values, f = phi(g_safe, lam_safe, w)  # (N, K), (N, K, 4)
    k = np.argmax(values, axis=1)
    rows = np.arange(n)
    value = values[rows, k]
    ok = closure & np.isfinite(value)
    reason = empty_reasons(n)
    reason[~ok] = REASON_NOT_CLOSURE
    return WorstCase(
        value=np.where(ok, value, np.nan),
        wrench=np.where(ok[:, None], w[k], np.nan),
        forces=np.where(ok[:, None], f[rows, k], np.nan),
        tangential=None,
        index=k,
        ok=ok,
        reason=reason,
    )
