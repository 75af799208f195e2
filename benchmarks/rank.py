"""Ranking throughput: fast path, conic path and the naive cvxpy baseline (issue 5).

Every path computes the same work per configuration: F_com, F_ball and F_task over
``--tasks`` wrenches (frictionless, so the fast path applies). The conic path solves the
facet support LPs (12) and phi LPs (2 worst wrenches + the task wrenches) in batches
through Clarabel; the naive baseline builds and solves one ``cvxpy.Problem`` per
configuration and LP. Values of all three must agree to 1e-6 relative.

    .venv/bin/python benchmarks/rank.py [--n-fast 200000] [--n-conic 400] [--n-naive 8]

Targets: fast path >= 200,000 configurations/s; conic path >= 20x the naive baseline.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from typing import Any

import cvxpy as cp
import numpy as np

from ranking import conic
from ranking.contacts import ContactSet, null_vector
from ranking.metrics import compute_metrics
from ranking.registry import DEFAULT_METRICS, TASK_METRICS
from ranking.tolerance import AGREE_REL

# the registry's default and task metrics (naive() states each one's LPs by hand)
METRICS = (*DEFAULT_METRICS, *TASK_METRICS)
FAST_TARGET = 200_000.0
RATIO_TARGET = 20.0


def closure_sets(n: int, seed: int) -> ContactSet:
    """``n`` random force-closure contact sets: random contacts, then the normals whose
    lambda sign differs from lambda_0 flipped (flipping one contact flips the others)."""
    rng = np.random.default_rng(seed)
    m = 2 * n + 100
    ang = rng.uniform(0, 2 * np.pi, (m, 4))
    normals = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    points = rng.uniform(-1, 1, (m, 4, 2))
    lam, _ = null_vector(ContactSet(points, normals, np.zeros(2), 1.5).wrenches())
    flip = np.sign(lam) != np.sign(lam[:, :1])
    cs = ContactSet(points, np.where(flip[..., None], -normals, normals), np.zeros(2), 1.5)
    lam, closure = null_vector(cs.wrenches())
    keep = np.flatnonzero(closure & (lam.min(axis=1) >= 1e-3 * lam.max(axis=1)))
    if len(keep) < n:
        raise SystemExit(f"only {len(keep)} well-posed sets of {m}; raise the oversampling")
    return cs.take(keep[:n])


def timed(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def naive(cs: ContactSet, task: np.ndarray) -> dict[str, np.ndarray]:
    """The baseline: one fresh ``cvxpy.Problem(...).solve()`` per configuration and LP."""
    opts = conic.solver_options()
    g_all = cs.wrenches()
    out = {name: np.zeros(len(cs)) for name in METRICS}

    def phi(g: np.ndarray, w: np.ndarray) -> float:
        a = cp.Variable(4, nonneg=True)
        t = cp.Variable()
        prob = cp.Problem(cp.Minimize(t), [g @ a == -w, a <= t])
        prob.solve(solver=cp.CLARABEL, **opts)
        if prob.status != cp.OPTIMAL:
            raise RuntimeError(f"naive phi: {prob.status}")
        return float(prob.value)

    def support(c: np.ndarray) -> float:
        f = cp.Variable(4)
        prob = cp.Problem(cp.Maximize(c @ f), [f >= 0, f <= 1])
        prob.solve(solver=cp.CLARABEL, **opts)
        if prob.status != cp.OPTIMAL:
            raise RuntimeError(f"naive support: {prob.status}")
        return float(prob.value)

    from ranking.fast import facets  # facet normals are geometry (cross products)

    normals_all, _ = facets(g_all)
    for q in range(len(cs)):
        g, normals = g_all[q], normals_all[q]
        h = np.array([support(normals[p] @ g) for p in range(12)])
        pb = int(np.argmin(h))
        ratio = np.linalg.norm(normals[:, :2], axis=1) / h
        pc = int(np.argmax(ratio))
        u = -normals[pc, :2] / np.linalg.norm(normals[pc, :2])
        out["ball"][q] = phi(g, -normals[pb])
        out["com"][q] = phi(g, np.array([u[0], u[1], 0.0]))
        out["task"][q] = max(phi(g, w) for w in task)
    return out


def agree(name: str, got: np.ndarray, ref: np.ndarray) -> float:
    err = float(np.max(np.abs(got - ref) / np.abs(ref)))
    print(f"    {name:5s} max relative difference {err:.2e}")
    return err


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-fast", type=int, default=200_000)
    ap.add_argument("--n-conic", type=int, default=400)
    ap.add_argument("--n-naive", type=int, default=8)
    ap.add_argument("--tasks", type=int, default=8, help="task wrenches per configuration")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)

    cs = closure_sets(args.n_fast, args.seed)
    task = np.random.default_rng(args.seed + 1).normal(size=(args.tasks, 3))
    work = f"F_com + F_ball + F_task({args.tasks} wrenches)"
    print(f"work per configuration: {work}; LPs per configuration: {12 + 2 + args.tasks}")

    t_fast, fast_res = timed(lambda: compute_metrics(cs, METRICS, task, method="fast"), 3)
    assert all(r.ok.all() for r in fast_res.values())
    rate_fast = len(cs) / t_fast

    sub = cs.take(slice(0, args.n_conic))
    t_conic, conic_res = timed(lambda: compute_metrics(sub, METRICS, task, method="conic"), 1)
    rate_conic = len(sub) / t_conic

    few = cs.take(slice(0, args.n_naive))
    t_naive, naive_res = timed(lambda: naive(few, task), 1)
    rate_naive = len(few) / t_naive

    print(f"fast path : {len(cs):>7} configurations in {t_fast:8.3f} s = {rate_fast:12,.0f} /s")
    print(f"conic path: {len(sub):>7} configurations in {t_conic:8.3f} s = {rate_conic:12,.1f} /s")
    print(f"naive     : {len(few):>7} configurations in {t_naive:8.3f} s = {rate_naive:12,.2f} /s")
    print(f"ratios: fast / conic = {rate_fast / rate_conic:,.0f}x, "
          f"conic / naive = {rate_conic / rate_naive:,.1f}x, "
          f"fast / naive = {rate_fast / rate_naive:,.0f}x")  # fmt: skip

    worst = 0.0
    print("agreement, conic vs fast:")
    for name in METRICS:
        assert conic_res[name].ok.all(), set(conic_res[name].reason)
        worst = max(worst, agree(name, conic_res[name].value, fast_res[name].value[: len(sub)]))
    print("agreement, naive vs fast:")
    for name in METRICS:
        worst = max(worst, agree(name, naive_res[name], fast_res[name].value[: len(few)]))

    ok = True
    for label, passed in (
        (f"fast path >= {FAST_TARGET:,.0f} configurations/s", rate_fast >= FAST_TARGET),
        (f"conic path >= {RATIO_TARGET:.0f}x naive", rate_conic >= RATIO_TARGET * rate_naive),
        (f"values agree to {AGREE_REL:g} relative", worst <= AGREE_REL),
    ):
        print(f"[{'ok' if passed else 'MISSED'}] {label}")
        ok &= passed
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
