"""Metrics by linear (with friction, conic) programs, solved by Clarabel (SPEC 4).

Two ways to solve the same small programs:

- :class:`BatchSolver` stacks many of them, block-diagonally, into one sparse Clarabel
  problem (cvxpy's per-call overhead would dominate such tiny programs), then checks
  every block's residuals and duality gap itself;
- ``tests/dpp.py`` solves them one at a time with parametrised cvxpy problems (DPP),
  an independent check of the batched path (tests only: no runtime path needs cvxpy).

Both give ``phi(w)`` (an LP in the ray coefficients of each contact's friction cone)
and facet support values ``h(a) = max {a . G f : 0 <= f <= 1}``. The metric functions
at the bottom turn those into ``F_ball``, ``F_com`` and ``F_task``; anything but a
solved, checked answer marks the configuration unranked with a reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import clarabel
import numpy as np
import scipy.sparse as sp

from ranking import fast
from ranking.contacts import ContactSet, friction_generators, null_vector
from ranking.tolerance import (
    AGREE_REL,
    GAP_REL,
    RESIDUAL_REL,
    SOLVER_TOL_FEAS,
    SOLVER_TOL_GAP,
    SUPPORT_MIN,
)
from ranking.worst import REASON_NOT_CLOSURE, WorstCase, empty_reasons

N_CONTACTS = 4
FACET_KINDS = ("ball", "com")  # the metrics that the zonotope's facets bound
DEFAULT_CHUNK = 64  # blocks per Clarabel problem (measured fastest: benchmarks/rank.py)
# Clarabel's answer is then checked by us; "almost solved" may well pass that check.
ACCEPTED_STATUS = (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved)


@dataclass(frozen=True)
class LpAnswer:
    """Answers of M small programs: objective ``value`` (M,), primal ``x`` (M, n),
    ``ok`` (M,) solved and checked, ``reason`` (M,) why not, else ""."""

    value: np.ndarray
    x: np.ndarray
    ok: np.ndarray
    reason: np.ndarray


class LpSolver(Protocol):
    def phi(self, gen: np.ndarray, w: np.ndarray) -> LpAnswer: ...

    def support(self, c: np.ndarray) -> LpAnswer: ...


# --------------------------------------------------------------------------- programs


def selector(n_rays: int) -> np.ndarray:
    """(4, n_rays) 0/1 matrix summing each contact's ray coefficients (its normal force)."""
    per = n_rays // N_CONTACTS
    return np.kron(np.eye(N_CONTACTS), np.ones((1, per)))


def phi_program(gen: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """``phi`` LPs in Clarabel's form ``min q.x, A x + s = b, s in K``.

    ``gen`` (M, 3, R) ray wrenches (R = 4 or 8), ``w`` (M, 3) -> ``A`` (M, 3+R+4, R+1),
    ``b`` (M, 3+R+4), ``q`` (M, R+1) and the number of equality rows (3). Variables
    ``x = (a, t)``; rows: ``G a = -w``; ``a >= 0``; ``t - S a >= 0``.
    """
    m, _, r = gen.shape
    s = selector(r)
    a_mat = np.zeros((m, 3 + r + N_CONTACTS, r + 1))
    a_mat[:, :3, :r] = gen
    a_mat[:, 3 : 3 + r, :r] = -np.eye(r)
    a_mat[:, 3 + r :, :r] = s
    a_mat[:, 3 + r :, r] = -1.0
    b = np.zeros((m, 3 + r + N_CONTACTS))
    b[:, :3] = -w
    q = np.zeros((m, r + 1))
    q[:, r] = 1.0
    return a_mat, b, q, 3


def support_program(c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Support LPs ``max c.f, 0 <= f <= 1`` as ``min -c.f``: ``c`` (M, 4) -> A (M, 8, 4),
    b (M, 8), q (M, 4), 0 equality rows."""
    m = c.shape[0]
    a_mat = np.zeros((m, 2 * N_CONTACTS, N_CONTACTS))
    a_mat[:, :N_CONTACTS] = -np.eye(N_CONTACTS)
    a_mat[:, N_CONTACTS:] = np.eye(N_CONTACTS)
    b = np.concatenate([np.zeros((m, N_CONTACTS)), np.ones((m, N_CONTACTS))], axis=1)
    return a_mat, b, -c, 0


def check_blocks(
    a_mat: np.ndarray,
    b: np.ndarray,
    q: np.ndarray,
    n_eq: int,
    x: np.ndarray,
    z: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Our own acceptance test of each block's primal-dual answer.

    Shapes as :func:`phi_program`, ``x`` (M, n), ``z`` (M, m) -> ``ok`` (M,), reason.
    Primal: equality residual and cone violation of ``s = b - A x``; dual:
    ``A^T z + q = 0`` and ``z >= 0`` on the inequality rows; gap ``q.x + b.z``.
    """
    m = a_mat.shape[0]
    ax = np.einsum("mij,mj->mi", a_mat, x)
    scale_a = np.abs(a_mat).max(axis=(1, 2))
    scale_p = np.maximum(1.0, np.maximum(scale_a * np.abs(x).max(axis=1), np.abs(b).max(axis=1)))
    scale_d = np.maximum(1.0, np.maximum(scale_a * np.abs(z).max(axis=1), np.abs(q).max(axis=1)))
    slack = b - ax
    r_eq = np.abs(slack[:, :n_eq]).max(axis=1, initial=0.0)
    r_cone = np.maximum(0.0, -slack[:, n_eq:]).max(axis=1, initial=0.0)
    d_res = np.abs(np.einsum("mij,mi->mj", a_mat, z) + q).max(axis=1)
    d_cone = np.maximum(0.0, -z[:, n_eq:]).max(axis=1, initial=0.0)
    pobj = np.einsum("mj,mj->m", q, x)
    dobj = -np.einsum("mi,mi->m", b, z)
    gap = np.abs(pobj - dobj)
    reason = empty_reasons(m)
    checks = (
        (np.maximum(r_eq, r_cone) <= RESIDUAL_REL * scale_p, "primal residual too large"),
        (np.maximum(d_res, d_cone) <= RESIDUAL_REL * scale_d, "dual residual too large"),
        (gap <= GAP_REL * np.maximum(1.0, np.abs(pobj)), "duality gap too large"),
    )
    ok = np.ones(m, dtype=bool)
    for passed, why in checks:
        passed = passed & np.isfinite(pobj) & np.isfinite(dobj)
        reason[ok & ~passed] = why
        ok &= passed
    return ok, reason


# --------------------------------------------------------------------------- Clarabel


def _settings() -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = SOLVER_TOL_GAP
    s.tol_gap_rel = SOLVER_TOL_GAP
    s.tol_feas = SOLVER_TOL_FEAS
    return s


def _stack(
    a_mat: np.ndarray, b: np.ndarray, q: np.ndarray, n_eq: int
) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray, list[object], np.ndarray]:
    """Block-diagonal sparse problem with every block's equality rows first.

    Returns ``A``, ``b``, ``q`` flattened, the cone list and the row permutation
    ``perm`` (M, m): block ``i``'s row ``r`` is stacked row ``perm[i, r]``.
    """
    m, rows, cols = a_mat.shape
    n_in = rows - n_eq
    blk = np.arange(m)[:, None]
    r_idx = np.arange(rows)[None, :]
    perm = np.where(r_idx < n_eq, blk * n_eq + r_idx, m * n_eq + blk * n_in + (r_idx - n_eq))
    pattern = np.any(a_mat != 0, axis=0)  # (rows, cols)
    pr, pc = np.nonzero(pattern)
    data = a_mat[:, pr, pc].ravel()
    row = perm[:, pr].ravel()
    col = (blk * cols + pc[None, :]).ravel()
    a_sp = sp.csc_matrix((data, (row, col)), shape=(m * rows, m * cols))
    b_flat = np.empty(m * rows)
    b_flat[perm.ravel()] = b.ravel()
    cones: list[object] = []
    if n_eq:
        cones.append(clarabel.ZeroConeT(m * n_eq))
    cones.append(clarabel.NonnegativeConeT(m * n_in))
    return a_sp, b_flat, q.ravel(), cones, perm


def solve_blocks(
    a_mat: np.ndarray,
    b: np.ndarray,
    q: np.ndarray,
    n_eq: int,
    chunk: int = DEFAULT_CHUNK,
) -> LpAnswer:
    """Solve M independent LP blocks, ``chunk`` at a time, each chunk one Clarabel call.

    Shapes as :func:`phi_program`. Every block must pass :func:`check_blocks`; the
    blocks of a chunk that fail it (or of a chunk Clarabel did not solve) are solved
    again one by one, so one hard block cannot spoil the others. A block that fails
    alone keeps its reason.
    """
    m, _, cols = a_mat.shape
    x = np.full((m, cols), np.nan)
    ok = np.zeros(m, dtype=bool)
    reason = empty_reasons(m)
    settings = _settings()
    todo = [np.arange(lo, min(lo + chunk, m)) for lo in range(0, m, chunk)]
    while todo:
        sel = todo.pop()
        a_c, b_c, q_c = a_mat[sel], b[sel], q[sel]
        a_sp, b_flat, q_flat, cones, perm = _stack(a_c, b_c, q_c, n_eq)
        p_sp = sp.csc_matrix((a_sp.shape[1], a_sp.shape[1]))
        sol = clarabel.DefaultSolver(p_sp, q_flat, a_sp, b_flat, cones, settings).solve()
        if sol.status in ACCEPTED_STATUS:
            x_c = np.asarray(sol.x).reshape(len(sel), cols)
            z_c = np.asarray(sol.z)[perm]
            ok_c, why = check_blocks(a_c, b_c, q_c, n_eq, x_c, z_c)
        else:
            x_c = np.full((len(sel), cols), np.nan)
            ok_c = np.zeros(len(sel), dtype=bool)
            why = np.full(len(sel), f"solver status {sol.status}", dtype=object)
        if len(sel) > 1 and not ok_c.all():
            todo.extend(sel[~ok_c, None])
            sel, x_c, ok_c, why = sel[ok_c], x_c[ok_c], ok_c[ok_c], why[ok_c]
        x[sel], ok[sel], reason[sel] = x_c, ok_c, why
    value = np.where(ok, np.einsum("mj,mj->m", q, np.where(ok[:, None], x, 0.0)), np.nan)
    return LpAnswer(value=value, x=x, ok=ok, reason=reason)


class BatchSolver:
    """Many small programs per Clarabel call (block-diagonal), checked per block."""

    def __init__(self, chunk: int = DEFAULT_CHUNK) -> None:
        self.chunk = chunk

    def phi(self, gen: np.ndarray, w: np.ndarray) -> LpAnswer:
        """``phi`` LPs: ``gen`` (M, 3, R), ``w`` (M, 3); ``x`` = (ray coefficients, t)."""
        return solve_blocks(*phi_program(gen, w), chunk=self.chunk)

    def support(self, c: np.ndarray) -> LpAnswer:
        """Support LPs ``max c.f, 0 <= f <= 1``: ``c`` (M, 4); value is the maximum."""
        ans = solve_blocks(*support_program(c), chunk=self.chunk)
        return LpAnswer(-ans.value, ans.x, ans.ok, ans.reason)


# --------------------------------------------------------------------------- metrics


def _unit_rows(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of ``w`` (M, 3) scaled to unit length (zero rows kept) and their norms."""
    norm = np.linalg.norm(w, axis=-1)
    return w / np.where(norm > 0, norm, 1.0)[:, None], norm


def phi_many(
    solver: LpSolver, gen: np.ndarray, w: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``phi`` of M (configuration, wrench) pairs: ``gen`` (M, 3, R), ``w`` (M, 3).

    Returns value (M,), ray coefficients (M, R), ok (M,), reason (M,). Wrenches are
    solved at unit length (``phi`` is positively homogeneous) and scaled back.
    """
    unit, norm = _unit_rows(w)
    ans = solver.phi(gen, unit)
    r = gen.shape[-1]
    return ans.value * norm, ans.x[:, :r] * norm[:, None], ans.ok, ans.reason


def _forces(coef: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Normal and tangential forces (..., 4) from ray coefficients (..., R)."""
    if coef.shape[-1] == N_CONTACTS:
        return coef, None
    pair = coef.reshape(*coef.shape[:-1], N_CONTACTS, 2)
    return pair.sum(axis=-1), mu * (pair[..., 0] - pair[..., 1])


def f_task(
    cs: ContactSet, w: np.ndarray, mu: float = 0.0, solver: LpSolver | None = None
) -> WorstCase:
    """``F_task(W)`` with Coulomb friction ``mu``: ``w`` (K, 3) scaled task wrenches, or
    (N, K, 3) a list for each configuration."""
    solver = solver or BatchSolver()
    n, k_count = len(cs), w.shape[-2]
    g = cs.wrenches()
    _, closure = null_vector(g)
    gen = friction_generators(cs.points, cs.normals, cs.o, cs.rho, mu) if mu > 0 else g
    idx = np.flatnonzero(closure)
    r = gen.shape[-1]
    gen_rep = np.repeat(gen[idx], k_count, axis=0)
    w_rep = np.tile(w, (len(idx), 1)) if w.ndim == 2 else w[idx].reshape(-1, 3)
    value, coef, ok, reason = phi_many(solver, gen_rep, w_rep)
    value = value.reshape(len(idx), k_count)
    ok = ok.reshape(len(idx), k_count)
    reason = reason.reshape(len(idx), k_count)
    coef = coef.reshape(len(idx), k_count, r)
    out = _blank(n, mu > 0)
    out.reason[:] = REASON_NOT_CLOSURE
    worst = np.argmax(np.where(ok, value, -np.inf), axis=1)
    rows = np.arange(len(idx))
    all_ok = ok.all(axis=1)
    first_bad = np.argmax(~ok, axis=1)
    normal, tangential = _forces(coef[rows, worst], mu)
    out.value[idx] = np.where(all_ok, value[rows, worst], np.nan)
    out.wrench[idx] = w[worst] if w.ndim == 2 else w[idx][rows, worst]
    out.forces[idx] = normal
    if tangential is not None and out.tangential is not None:
        out.tangential[idx] = tangential
    out.index[idx] = worst
    out.ok[idx] = all_ok
    out.reason[idx] = np.where(
        all_ok,
        "",
        [f"task wrench {int(b)}: {reason[q, b]}" for q, b in enumerate(first_bad)],
    )
    return _masked(out)


def _blank(n: int, friction: bool) -> WorstCase:
    return WorstCase(
        value=np.full(n, np.nan),
        wrench=np.full((n, 3), np.nan),
        forces=np.full((n, N_CONTACTS), np.nan),
        tangential=np.full((n, N_CONTACTS), np.nan) if friction else None,
        index=np.zeros(n, dtype=np.intp),
        ok=np.zeros(n, dtype=bool),
        reason=empty_reasons(n),
    )


def _masked(out: WorstCase) -> WorstCase:
    bad = ~out.ok
    out.value[bad] = np.nan
    out.wrench[bad] = np.nan
    out.forces[bad] = np.nan
    if out.tangential is not None:
        out.tangential[bad] = np.nan
    return out


def facet_supports(
    g: np.ndarray, solver: LpSolver
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Facet normals (N, 12, 3) of :func:`ranking.fast.facets` with support values
    (N, 12) from LPs, ok (N,), reason (N,)."""
    normals, _ = fast.facets(g)
    n = g.shape[0]
    c = np.einsum("npi,nik->npk", np.nan_to_num(normals), g).reshape(n * 12, N_CONTACTS)
    ans = solver.support(c)
    ok = ans.ok.reshape(n, 12)
    reason = ans.reason.reshape(n, 12)
    first_bad = np.argmax(~ok, axis=1)
    why = np.array([f"facet {int(p)} support: {reason[q, p]}" for q, p in enumerate(first_bad)])
    return normals, ans.value.reshape(n, 12), np.asarray(ok.all(axis=1)), why


def _worst_of_facets(
    normals: np.ndarray, support: np.ndarray, ok: np.ndarray, kind: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Metric value (M,), worst wrench (M, 3) and facet index (M,) from facets."""
    rows = np.arange(normals.shape[0])
    if kind == "ball":
        p = np.argmin(np.where(ok[:, None], support, np.inf), axis=1)
        with np.errstate(divide="ignore"):
            value = 1.0 / support[rows, p]
        return value, -normals[rows, p], p
    axy = np.linalg.norm(normals[..., :2], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(ok[:, None] & (support > 0), axy / support, -np.inf)
    p = np.argmax(ratio, axis=1)
    n_xy = normals[rows, p, :2]
    with np.errstate(invalid="ignore", divide="ignore"):
        u = -n_xy / np.linalg.norm(n_xy, axis=-1, keepdims=True)
    return ratio[rows, p], np.concatenate([u, np.zeros((len(rows), 1))], axis=1), p


def facet_metrics(
    cs: ContactSet, kinds: tuple[str, ...] = ("ball", "com"), solver: LpSolver | None = None
) -> dict[str, WorstCase]:
    """``F_ball`` and/or ``F_com`` (:data:`FACET_KINDS`) from facet support LPs (solved
    once for both).

    The worst wrench is the facet's; a ``phi`` LP at it gives the resisting forces and
    must agree with the facet value to ``AGREE_REL`` (a cross-check of the two LPs).
    """
    solver = solver or BatchSolver()
    n = len(cs)
    g = cs.wrenches()
    _, closure = null_vector(g)
    idx = np.flatnonzero(closure)
    gi = g[idx]
    normals, support, ok, why = facet_supports(gi, solver)
    flat = ~(np.where(ok[:, None], support, np.inf).min(axis=1, initial=np.inf) > SUPPORT_MIN)
    picks = {kind: _worst_of_facets(normals, support, ok, kind) for kind in kinds}
    # one batch of phi LPs for the worst wrenches of every metric
    wrench_all = np.concatenate([picks[k][1] for k in kinds]) if kinds else np.zeros((0, 3))
    gen_all = np.concatenate([gi] * len(kinds)) if kinds else np.zeros((0, 3, 4))
    value_all, coef_all, phi_ok_all, phi_why_all = phi_many(
        solver, gen_all, np.nan_to_num(wrench_all)
    )
    out: dict[str, WorstCase] = {}
    for j, kind in enumerate(kinds):
        sl = slice(j * len(idx), (j + 1) * len(idx))
        facet_value, wrench, p = picks[kind]
        value, coef, phi_ok, phi_why = value_all[sl], coef_all[sl], phi_ok_all[sl], phi_why_all[sl]
        with np.errstate(invalid="ignore"):
            agree = np.abs(value - facet_value) <= AGREE_REL * np.abs(facet_value)
        reason = np.where(ok, "", why)
        reason = np.where((reason == "") & flat, fast.REASON_FLAT, reason)
        reason = np.where(
            (reason == "") & ~phi_ok, np.array([f"worst wrench: {s}" for s in phi_why]), reason
        )
        reason = np.where(
            (reason == "") & ~agree, "facet support and phi of the worst wrench disagree", reason
        )
        good = reason == ""
        res = _blank(n, friction=False)
        res.reason[:] = REASON_NOT_CLOSURE
        res.value[idx] = facet_value
        res.wrench[idx] = wrench
        res.forces[idx] = coef
        res.index[idx] = p
        res.ok[idx] = good
        res.reason[idx] = reason
        out[kind] = _masked(res)
    return out


def f_ball(cs: ContactSet, solver: LpSolver | None = None) -> WorstCase:
    """``F_ball`` from facet support LPs; the worst wrench's forces from a ``phi`` LP."""
    return facet_metrics(cs, ("ball",), solver)["ball"]


def f_com(cs: ContactSet, solver: LpSolver | None = None) -> WorstCase:
    """``F_com`` from facet support LPs; the worst force's contact forces from a ``phi`` LP."""
    return facet_metrics(cs, ("com",), solver)["com"]
