"""Metrics of many configurations, and a ranked enumeration result (SPEC 4, 8).

:func:`compute_metrics` works on a :class:`ContactSet` alone, whatever its source; a
result file is one source (:func:`rank_result`), a store can be another: it builds the
contact set from its rows, calls :func:`compute_metrics` and keeps the arrays.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from fixvise.errors import InputError
from ranking import conic, fast
from ranking.contacts import ContactSet, contacts_from_result, null_vector
from ranking.options import DEFAULT_METRICS, METHODS, METRICS
from ranking.task import parse_task
from ranking.worst import WorstCase

MetricResult = WorstCase


def check_options(
    metrics: Sequence[str], task: np.ndarray | None, mu: float, method: str
) -> tuple[str, ...]:
    """Validate metric names and options; returns the metrics without repeats, in order."""
    names = tuple(dict.fromkeys(metrics))
    if not names:
        raise InputError("no metric requested (choose from com, ball, task)")
    for name in names:
        if name not in METRICS:
            raise InputError(f"unknown metric {name!r} (choose from {', '.join(METRICS)})")
    if method not in METHODS:
        raise InputError(f"unknown method {method!r} (choose from {', '.join(METHODS)})")
    if "task" in names and task is None:
        raise InputError("metric 'task' needs task wrenches (--task PATH.json)")
    if isinstance(mu, bool) or not isinstance(mu, int | float) or not math.isfinite(mu) or mu < 0:
        raise InputError(f"friction coefficient mu must be a finite number >= 0, got {mu!r}")
    if mu > 0 and "task" not in names:
        raise InputError("friction (mu > 0) applies to the task metric only (SPEC 4)")
    return names


def compute_metrics(
    cs: ContactSet,
    metrics: Sequence[str] = DEFAULT_METRICS,
    task: np.ndarray | None = None,
    mu: float = 0.0,
    method: str = "fast",
    solver: conic.LpSolver | None = None,
) -> dict[str, WorstCase]:
    """The requested metrics of every configuration of ``cs``.

    ``task`` (K, 3) scaled wrenches about ``cs.o`` (see :func:`ranking.task.parse_task`);
    ``method`` "fast" uses the closed forms, "conic" the LPs. With friction the task
    metric is always computed by the conic path (no closed form).
    """
    names = check_options(metrics, task, mu, method)
    out: dict[str, WorstCase] = {}
    g = cs.wrenches()
    lam, closure = null_vector(g)
    solver = solver or conic.BatchSolver()
    facet_kinds = tuple(name for name in names if name != "task")
    fac: fast.Facets | None = None
    if method == "conic" and facet_kinds:
        out.update(conic.facet_metrics(cs, facet_kinds, solver))
    for name in names:
        if name == "task":
            assert task is not None
            if method == "fast" and mu == 0:
                out[name] = fast.f_task(g, lam, closure, task)
            else:
                out[name] = conic.f_task(cs, task, mu, solver)
        elif method == "fast":
            fac = fac or fast.facets(g)
            out[name] = (fast.f_ball if name == "ball" else fast.f_com)(g, lam, closure, fac)
    return {name: out[name] for name in names}


def metric_json(res: WorstCase, q: int, rho: float, name: str, mu: float) -> dict[str, Any]:
    """One configuration's entry of one metric, in the result JSON form."""
    if not res.ok[q]:
        return {"unranked": str(res.reason[q])}
    w = res.wrench[q]
    entry: dict[str, Any] = {
        "value": float(res.value[q]),
        "wrench": {"force": [float(w[0]), float(w[1])], "torque": float(w[2] * rho)},
        "forces": [float(f) for f in res.forces[q]],
    }
    if name == "task":
        entry["task_index"] = int(res.index[q])
        entry["mu"] = float(mu)
        if res.tangential is not None:
            entry["tangential"] = [float(f) for f in res.tangential[q]]
    return entry


def order(results: Mapping[str, WorstCase], primary: str) -> tuple[np.ndarray, np.ndarray]:
    """Configurations best first: ``order`` (N,) indices and ``ranked`` (N,) mask.

    Ranked means every metric is ok; those come first by the primary metric (stable,
    so ties keep their input order), the unranked after them in input order.
    """
    first = next(iter(results.values()))
    ranked = np.ones(len(first), dtype=bool)
    for res in results.values():
        ranked &= res.ok
    value = np.where(ranked, results[primary].value, np.inf)
    idx = np.argsort(value, kind="stable")
    return idx, ranked


def rank_result(
    result: Any,
    metrics: Sequence[str] = DEFAULT_METRICS,
    task: Any = None,
    mu: float = 0.0,
    method: str = "fast",
) -> dict[str, Any]:
    """A copy of an enumeration result (SPEC 8) with metrics, configurations best first.

    ``task`` is the task JSON (a list of ``{point, force, torque}``) or ``None``. Each
    configuration gains ``"metrics"`` (one entry per metric: value, worst wrench with
    its real torque about ``o``, contact forces; or ``{"unranked": reason}``) and
    ``"rank"`` (1 = best; ``null`` with ``"unranked"``: reason when a metric failed).
    """
    cs, _ = contacts_from_result(result)
    wrenches = None if task is None else parse_task(task, cs.o, cs.rho)
    names = check_options(metrics, wrenches, mu, method)
    results = compute_metrics(cs, names, wrenches, mu, method)
    out = {k: copy.deepcopy(v) for k, v in result.items() if k != "configurations"}
    configs = result["configurations"]
    ranked_list = []
    if len(configs):
        idx, ranked = order(results, names[0])
        rank = 0
        for q in (int(i) for i in idx):
            cfg = dict(configs[q])
            cfg["metrics"] = {
                name: metric_json(res, q, cs.rho, name, mu) for name, res in results.items()
            }
            if ranked[q]:
                rank += 1
                cfg["rank"] = rank
            else:
                cfg["rank"] = None
                bad = next(n for n, r in results.items() if not r.ok[q])
                cfg["unranked"] = f"{bad}: {results[bad].reason[q]}"
            ranked_list.append(cfg)
    out["configurations"] = ranked_list
    out["ranking"] = {
        "metrics": list(names),
        "order": f"best first by {names[0]} (lower is better), unranked last",
        "method": method,
        "mu": float(mu),
        "reference_point": [float(c) for c in cs.o],
        "rho": float(cs.rho),
        "ranked": sum(1 for c in ranked_list if c["rank"] is not None),
        "unranked": sum(1 for c in ranked_list if c["rank"] is None),
    }
    if wrenches is not None:
        out["ranking"]["task_wrenches"] = len(wrenches)
    return out
