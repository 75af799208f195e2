"""The DPP cross-check of :mod:`ranking.conic` (tests only): one program at a time.

Parametrised cvxpy problems (DPP), compiled once and re-solved with new parameter
values, give the same ``phi(w)`` and support values as the batched Clarabel path; their
answers are checked by the same :func:`ranking.conic.check_blocks`. No runtime path uses
cvxpy, so it is a development dependency.
"""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np

from ranking.conic import (
    N_CONTACTS,
    LpAnswer,
    check_blocks,
    phi_program,
    selector,
    support_program,
)
from ranking.tolerance import SOLVER_TOL_FEAS, SOLVER_TOL_GAP
from ranking.worst import empty_reasons

#: the statuses accepted, as cvxpy names them (cvxpy.OPTIMAL, cvxpy.OPTIMAL_INACCURATE)
DPP_ACCEPTED = ("optimal", "optimal_inaccurate")


class PhiProblem:
    """``phi(w)`` of one configuration as a parametrised cvxpy problem (DPP).

    Parameters ``gen`` (3, R) and ``w`` (3,); compiled on the first solve, re-solved
    with new values after that.
    """

    def __init__(self, n_rays: int) -> None:
        self.gen = cp.Parameter((3, n_rays), name="gen")
        self.w = cp.Parameter(3, name="w")
        self.a = cp.Variable(n_rays, nonneg=True, name="a")
        self.t = cp.Variable(name="t")
        self.balance = self.gen @ self.a == -self.w
        self.cap = selector(n_rays) @ self.a <= self.t
        self.problem = cp.Problem(cp.Minimize(self.t), [self.balance, self.cap])


class SupportProblem:
    """Facet support ``max c.f, 0 <= f <= 1`` as a parametrised cvxpy problem (DPP)."""

    def __init__(self) -> None:
        self.c = cp.Parameter(N_CONTACTS, name="c")
        self.f = cp.Variable(N_CONTACTS, name="f")
        self.lower = self.f >= 0
        self.upper = self.f <= 1
        self.problem = cp.Problem(cp.Maximize(self.c @ self.f), [self.lower, self.upper])


def solver_options() -> dict[str, float]:
    """Clarabel options passed through cvxpy."""
    return {
        "tol_gap_abs": SOLVER_TOL_GAP,
        "tol_gap_rel": SOLVER_TOL_GAP,
        "tol_feas": SOLVER_TOL_FEAS,
    }


def _solve_quietly(problem: cp.Problem) -> None:
    """Solve with Clarabel; cvxpy's "may be inaccurate" warning is moot: we check."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate")
        problem.solve(solver=cp.CLARABEL, **solver_options())


class DppSolver:
    """One program at a time through compiled DPP problems; answers checked like blocks.

    cvxpy's dual values are mapped onto Clarabel's form so that :func:`check_blocks`
    applies: for ``min t`` the equality dual is ``-y`` and the cap duals are ``eta``.
    """

    def __init__(self) -> None:
        self._phi: dict[int, PhiProblem] = {}
        self._support = SupportProblem()

    def phi_problem(self, n_rays: int) -> PhiProblem:
        if n_rays not in self._phi:
            self._phi[n_rays] = PhiProblem(n_rays)
        return self._phi[n_rays]

    def phi(self, gen: np.ndarray, w: np.ndarray) -> LpAnswer:
        m, _, r = gen.shape
        prob = self.phi_problem(r)
        program = phi_program(gen, w)
        x = np.zeros((m, r + 1))
        z = np.zeros((m, program[0].shape[1]))
        status = empty_reasons(m)
        for k in range(m):
            prob.gen.value = gen[k]
            prob.w.value = w[k]
            _solve_quietly(prob.problem)
            if prob.problem.status not in DPP_ACCEPTED:
                status[k] = f"solver status {prob.problem.status}"
                continue
            a = np.asarray(prob.a.value)
            x[k] = np.r_[a, np.asarray(prob.t.value, dtype=float).item()]
            eta = np.asarray(prob.cap.dual_value)
            y = np.asarray(prob.balance.dual_value)
            # stationarity in a gives the bound duals of a >= 0
            nu = gen[k].T @ y + selector(r).T @ eta
            z[k] = np.r_[y, nu, eta]
        return _checked(program, x, z, status)

    def support(self, c: np.ndarray) -> LpAnswer:
        m = c.shape[0]
        prob = self._support
        program = support_program(c)
        x = np.zeros((m, N_CONTACTS))
        z = np.zeros((m, 2 * N_CONTACTS))
        status = empty_reasons(m)
        for k in range(m):
            prob.c.value = c[k]
            _solve_quietly(prob.problem)
            if prob.problem.status not in DPP_ACCEPTED:
                status[k] = f"solver status {prob.problem.status}"
                continue
            x[k] = np.asarray(prob.f.value)
            z[k] = np.r_[np.asarray(prob.lower.dual_value), np.asarray(prob.upper.dual_value)]
        ans = _checked(program, x, z, status)
        return LpAnswer(-ans.value, ans.x, ans.ok, ans.reason)


def _checked(
    program: tuple[np.ndarray, np.ndarray, np.ndarray, int],
    x: np.ndarray,
    z: np.ndarray,
    status: np.ndarray,
) -> LpAnswer:
    """The answers ``x``, ``z`` of ``program`` (``phi_program``'s or ``support_program``'s
    form) checked by :func:`ranking.conic.check_blocks`; a solver failure is its status."""
    q = program[2]
    solved = status == ""
    ok, reason = check_blocks(*program, x, z)
    ok &= solved
    reason = np.where(solved, reason, status)
    value = np.where(ok, np.einsum("mj,mj->m", q, x), np.nan)
    return LpAnswer(value=value, x=x, ok=ok, reason=reason)
