"""The exact set cover of a family's parts by fixtures: fewest, then best worst case."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, linprog, milp
from scipy.sparse import coo_matrix, csr_matrix

from ranking.options import DEFAULT_TIME_LIMIT
from ranking.tolerance import COVER_BOUND_SLACK, COVER_ROUND_SLACK


@dataclass(frozen=True)
class Cover:
    """A set cover of the columns of ``held`` by rows (fixtures).

    ``assign[p]`` is the chosen row that column ``p`` uses (its best chosen row by
    rank); ``worst`` the largest rank so used. ``optimal``: the count is proven minimal;
    ``quality_optimal``: ``worst`` is proven minimal among covers of that count.
    ``lower_bound`` is a proven lower bound on the minimal count.
    """

    chosen: tuple[int, ...]
    assign: tuple[int, ...]
    worst: float
    method: str
    optimal: bool
    quality_optimal: bool
    lower_bound: int
    seconds: float

    @property
    def count(self) -> int:
        return len(self.chosen)

    @property
    def status(self) -> str:
        if self.optimal:
            tie = "worst case optimal" if self.quality_optimal else "worst case not proven"
            return f"minimum {self.count} fixture(s), proven ({self.method}); {tie}"
        return (
            f"{self.count} fixture(s) by {self.method}, not proven minimal: "
            f"the minimum is at least {self.lower_bound}"
        )


def _assign(held: np.ndarray, rank: np.ndarray, chosen: Sequence[int]) -> tuple[list[int], float]:
    sub = np.where(held[list(chosen)], rank[list(chosen)], np.inf)
    best = sub.argmin(axis=0)
    assign = [int(chosen[b]) for b in best]
    worst = float(sub.min(axis=0).max()) if held.shape[1] else 0.0
    return assign, worst


def greedy_cover(held: np.ndarray, rank: np.ndarray) -> list[int]:
    """Greedy set cover: most new columns first, then the best worst rank among them."""
    _n_rows, n_cols = held.shape
    uncovered = np.ones(n_cols, dtype=bool)
    chosen: list[int] = []
    while uncovered.any():
        gain = (held & uncovered).sum(axis=1)
        top = int(gain.max())
        if top == 0:
            raise ValueError("some column is held by no row")
        cand = np.flatnonzero(gain == top)
        worst_new = np.where(held[cand] & uncovered, rank[cand], -np.inf).max(axis=1)
        pick = int(cand[np.argmin(worst_new)])
        chosen.append(pick)
        uncovered &= ~held[pick]
    return chosen


def _harmonic(n: int) -> float:
    return sum(1.0 / k for k in range(1, n + 1))


def _lp_bound(a: csr_matrix, n_rows: int) -> float:
    res = linprog(
        np.ones(n_rows), A_ub=-a, b_ub=-np.ones(a.shape[0]), bounds=(0, 1), method="highs"
    )
    return float(res.fun) if res.status == 0 else 0.0


def solve_cover(
    held: np.ndarray, rank: np.ndarray, time_limit: float = DEFAULT_TIME_LIMIT
) -> Cover:
    """Fewest rows covering every column, then the smallest worst rank (exact MILPs).

    ``held`` (F, P) bool: row ``f`` covers column ``p``; ``rank`` (F, P) quality of that
    pair, lower is better (only where held). Every column must be covered by some row.
    Stage 1 minimises the count (no MILP when the greedy cover is one row: nothing is
    fewer); stage 2 fixes the count and minimises the largest rank
    each column gets from its best chosen row (bottleneck MILP with assignment
    variables). ``time_limit`` (seconds) is shared by both; ``time_limit <= 0`` skips
    the MILPs (greedy only). Without a proof the result is the better of the MILP's
    incumbent and the greedy cover, with the best lower bound known (MILP dual bound,
    LP relaxation, and greedy count / H(largest row)).
    """
    t0 = time.monotonic()
    held = np.asarray(held, dtype=bool)
    rank = np.asarray(rank, dtype=float)
    n_rows, n_cols = held.shape
    if n_cols == 0:
        return Cover((), (), 0.0, "trivial", True, True, 0, 0.0)
    if not held.any(axis=0).all():
        raise ValueError("some column is held by no row")
    greedy = greedy_cover(held, rank)
    a = csr_matrix(held.T.astype(float))
    best: list[int] = greedy
    method, optimal, bound = "greedy", False, 1
    if len(greedy) == 1:  # one row covers everything: nothing beats it
        optimal = True
    elif time_limit > 0:
        res = milp(
            np.ones(n_rows),
            constraints=LinearConstraint(a, lb=np.ones(n_cols), ub=np.inf),
            integrality=np.ones(n_rows),
            bounds=Bounds(0, 1),
            options={"time_limit": max(time_limit, 0.01), "disp": False},
        )
        if res.x is not None:
            cand = [int(f) for f in np.flatnonzero(res.x > 0.5)]
            if len(cand) <= len(best) and held[cand].any(axis=0).all():
                best, method = cand, "MILP (HiGHS)"
        if res.status == 0:
            optimal, bound = True, len(best)
        else:
            dual = getattr(res, "mip_dual_bound", None)
            if dual is not None and math.isfinite(dual):
                bound = max(bound, math.ceil(dual - COVER_BOUND_SLACK))
            method += " (time limit)" if method != "greedy" else ""
    if not optimal:
        bound = max(bound, math.ceil(_lp_bound(a, n_rows) - COVER_BOUND_SLACK))
        bound = max(
            bound,
            math.ceil(len(greedy) / _harmonic(int(held.sum(axis=1).max())) - COVER_ROUND_SLACK),
        )
        if bound >= len(best):
            optimal, bound = True, len(best)
    k = len(best)
    quality_optimal = False
    remaining = time_limit - (time.monotonic() - t0)
    if optimal and remaining > 0:
        stage2 = _bottleneck(held, rank, k, remaining)
        if stage2 is not None:
            best, quality_optimal = stage2
    assign, worst = _assign(held, rank, best)
    used = sorted(set(assign))  # a row no column uses can only be a tie; drop it
    if len(used) < len(best):  # pragma: no cover - impossible at the minimum count
        best = used
    return Cover(
        tuple(sorted(best)),
        tuple(assign),
        worst,
        method,
        optimal,
        quality_optimal and optimal,
        bound,
        time.monotonic() - t0,
    )


def _bottleneck(
    held: np.ndarray, rank: np.ndarray, k: int, time_limit: float, closed_form: bool = True
) -> tuple[list[int], bool] | None:
    """Rows (exactly ``k``) minimising the largest rank each column gets; None if no answer.

    Variables: x_f (row chosen), y_e (pair e = (f, p) used), z. Constraints: sum x = k;
    each column uses one pair; y_e <= x_f; rank_e y_e <= z. Minimise z.
    ``k = 1`` with a full row needs no MILP (``closed_form=False`` forces it, for
    tests).
    """
    n_rows, n_cols = held.shape
    if k == 1 and closed_form:
        # One row holds every column: its bottleneck is its own worst rank, so the
        # optimum is the full row with the smallest worst rank, which is what the
        # MILP proves optimal (and the MILP, with a variable for every held pair,
        # takes seconds on a family with a thousand distinct fixtures). Among tied
        # rows the first one is taken: rows come in the family's fixture order.
        full = np.flatnonzero(held.all(axis=1))
        if len(full):
            worst = rank[full].max(axis=1)
            return [int(full[int(np.argmin(worst))])], True
    pf, pp = np.nonzero(held)
    n_pairs = len(pf)
    n_var = n_rows + n_pairs + 1
    iz = n_var - 1
    ranks = rank[pf, pp]
    ye = n_rows + np.arange(n_pairs)  # variable index of y_e
    # row 0: sum x = k; rows 1..P: each column uses one pair;
    # then y_e - x_f <= 0 and rank_e y_e - z <= 0 for every pair
    link = 1 + n_cols + np.arange(n_pairs)
    bott = 1 + n_cols + n_pairs + np.arange(n_pairs)
    rows = np.concatenate([np.zeros(n_rows), 1 + pp, link, link, bott, bott])
    cols = np.concatenate([np.arange(n_rows), ye, ye, pf, ye, np.full(n_pairs, iz)])
    vals = np.concatenate(
        [
            np.ones(n_rows),
            np.ones(n_pairs),
            np.ones(n_pairs),
            -np.ones(n_pairs),
            ranks,
            -np.ones(n_pairs),
        ]
    )
    r = 1 + n_cols + 2 * n_pairs
    lb = np.concatenate([[k], np.ones(n_cols), np.full(2 * n_pairs, -np.inf)])
    ub = np.concatenate([[k], np.ones(n_cols), np.zeros(2 * n_pairs)])
    a = coo_matrix((vals, (rows, cols)), shape=(r, n_var)).tocsr()
    c = np.zeros(n_var)
    c[iz] = 1.0
    integrality = np.ones(n_var)
    integrality[iz] = 0
    upper = np.ones(n_var)
    upper[iz] = np.inf
    res = milp(
        c,
        constraints=LinearConstraint(a, lb=lb, ub=ub),
        integrality=integrality,
        bounds=Bounds(np.zeros(n_var), upper),
        options={"time_limit": max(time_limit, 0.01), "disp": False},
    )
    if res.x is None:
        return None
    chosen = [int(f) for f in np.flatnonzero(res.x[:n_rows] > 0.5)]
    if len(chosen) != k or not held[chosen].any(axis=0).all():
        return None
    return chosen, res.status == 0
