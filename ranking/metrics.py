"""Metrics of many configurations, and a ranked enumeration result (SPEC 4, 8).

:func:`compute_metrics` works on a :class:`ContactSet` alone, whatever its source; a
store and a result file are sources of the columnar configurations that
:func:`rank_configs` ranks (a :class:`~ranking.worst.Ranking`); a result file's
dictionaries are parsed and written at its edge (:func:`rank_result`,
:mod:`formats.spec8`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from enumerator.keys import Canonical
from enumerator.model import Kit, Part
from fixvise.errors import InputError
from formats.spec8 import metric_to_spec, parse_result, ranked_result_dict
from ranking import conic, fast
from ranking.contacts import ContactSet, contacts_of, null_vector
from ranking.options import METHODS
from ranking.registry import BY_NAME, DEFAULT_METRICS, FRICTION_METRICS, METRICS
from ranking.task import parse_task
from ranking.worst import Ranking, WorstCase, best_first

MetricResult = WorstCase


def check_options(
    metrics: Sequence[str], task: np.ndarray | None, mu: float, method: str
) -> tuple[str, ...]:
    """Validate metric names and options; returns the metrics without repeats, in order."""
    names = tuple(dict.fromkeys(metrics))
    if not names:
        raise InputError(f"no metric requested (choose from {', '.join(METRICS)})")
    for name in names:
        if name not in BY_NAME:
            raise InputError(f"unknown metric {name!r} (choose from {', '.join(METRICS)})")
    if method not in METHODS:
        raise InputError(f"unknown method {method!r} (choose from {', '.join(METHODS)})")
    for name in names:
        if BY_NAME[name].needs_task and task is None:
            raise InputError(f"metric {name!r} needs task wrenches (--task PATH.json)")
    if isinstance(mu, bool) or not isinstance(mu, int | float) or not math.isfinite(mu) or mu < 0:
        raise InputError(f"friction coefficient mu must be a finite number >= 0, got {mu!r}")
    if mu > 0 and not any(BY_NAME[name].friction for name in names):
        raise InputError(
            f"friction (mu > 0) applies to the {' and '.join(FRICTION_METRICS)} metric only "
            "(SPEC 4)"
        )
    return names


@dataclass
class MetricInput:
    """What a metric function (:mod:`ranking.registry`) is given: the contacts, the
    options, and what several metrics share, computed once on first use."""

    cs: ContactSet
    names: tuple[str, ...]  # the metrics of this call
    task: np.ndarray | None  # (K, 3) scaled task wrenches about cs.o
    mu: float
    solver: conic.LpSolver

    @cached_property
    def g(self) -> np.ndarray:
        """(N, 3, 4) the scaled wrench matrices."""
        return self.cs.wrenches()

    @cached_property
    def _null(self) -> tuple[np.ndarray, np.ndarray]:
        return null_vector(self.g)

    @property
    def lam(self) -> np.ndarray:
        """(N, 4) the null vectors."""
        return self._null[0]

    @property
    def closure(self) -> np.ndarray:
        """(N,) force closure."""
        return self._null[1]

    @cached_property
    def facets(self) -> fast.Facets:
        """The zonotope's facets (:func:`ranking.fast.facets`)."""
        return fast.facets(self.g)

    @cached_property
    def conic_facets(self) -> dict[str, WorstCase]:
        """The facet metrics of this call by LPs, solved together."""
        kinds = tuple(n for n in self.names if n in conic.FACET_KINDS)
        return conic.facet_metrics(self.cs, kinds, self.solver)

    def need_task(self) -> np.ndarray:
        assert self.task is not None  # check_options refuses a task metric without one
        return self.task


def fast_com(x: MetricInput) -> WorstCase:
    return fast.f_com(x.g, x.lam, x.closure, x.facets)


def fast_ball(x: MetricInput) -> WorstCase:
    return fast.f_ball(x.g, x.lam, x.closure, x.facets)


def fast_task(x: MetricInput) -> WorstCase:
    return fast.f_task(x.g, x.lam, x.closure, x.need_task())


def conic_facet(name: str) -> Callable[[MetricInput], WorstCase]:
    """The conic function of facet metric ``name`` (a registry name, one of
    :data:`ranking.conic.FACET_KINDS`): its share of the facet LPs of the call, which
    are solved together for every facet metric asked for."""

    def function(x: MetricInput) -> WorstCase:
        return x.conic_facets[name]

    return function


def conic_task(x: MetricInput) -> WorstCase:
    return conic.f_task(x.cs, x.need_task(), x.mu, x.solver)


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
    ``method`` "fast" uses the closed forms, "conic" the LPs. With friction a metric
    that takes it is always computed by the conic path (no closed form).
    """
    names = check_options(metrics, task, mu, method)
    x = MetricInput(cs, names, task, float(mu), solver or conic.BatchSolver())
    out = {}
    for name in names:
        m = BY_NAME[name]
        out[name] = m.function("conic" if m.friction and mu > 0 else method)(x)
    return out


def entries(
    results: Mapping[str, WorstCase], q: int, rho: float, mu: float = 0.0
) -> dict[str, dict[str, Any]]:
    """Configuration ``q``'s entry of each metric of ``results``
    (:func:`formats.spec8.metric_to_spec`)."""
    return {name: metric_to_spec(res, q, rho, name, mu) for name, res in results.items()}


def order(results: Mapping[str, WorstCase], primary: str) -> tuple[np.ndarray, np.ndarray]:
    """Configurations best first: ``order`` (N,) indices and ``ranked`` (N,) mask.

    Ranked means every metric is ok; the order is :func:`ranking.worst.best_first`'s
    by the primary metric.
    """
    ranked = np.logical_and.reduce([res.ok for res in results.values()])
    return best_first(results[primary].value, ranked), ranked


def ranking_of(
    results: Mapping[str, WorstCase],
    o: np.ndarray,
    rho: float,
    method: str = "fast",
    mu: float = 0.0,
    task_wrenches: int | None = None,
) -> Ranking:
    """The :class:`Ranking` of metrics at hand (name -> arrays in the configurations'
    order; computed, or read from a store); the first metric orders."""
    idx, ranked = order(results, next(iter(results)))
    return Ranking(dict(results), idx, ranked, o, rho, method, float(mu), task_wrenches)


def rank_configs(
    part: Part,
    kit: Kit,
    cc: Canonical,
    metrics: Sequence[str] = DEFAULT_METRICS,
    task: Any = None,
    mu: float = 0.0,
    method: str = "fast",
) -> Ranking:
    """Rank configurations ``cc`` (N,) of ``part`` (in the kit's units) with ``kit``.

    ``task`` is the task JSON (a list of ``{point, force, torque}``) or ``None``.
    """
    cs = contacts_of(part, kit, cc)
    wrenches = None if task is None else parse_task(task, cs.o, cs.rho)
    names = check_options(metrics, wrenches, mu, method)
    results = compute_metrics(cs, names, wrenches, mu, method)
    n_task = None if wrenches is None else len(wrenches)
    return ranking_of(results, cs.o, cs.rho, method, mu, n_task)


def rank_result(
    result: Any,
    metrics: Sequence[str] = DEFAULT_METRICS,
    task: Any = None,
    mu: float = 0.0,
    method: str = "fast",
) -> dict[str, Any]:
    """The edge for a result file: a copy of an enumeration result (SPEC 8) with
    metrics, configurations best first (:func:`rank_configs`, then
    :func:`formats.spec8.ranked_result_dict`)."""
    part, kit, cc = parse_result(result)
    rk = rank_configs(part, kit, cc, metrics, task, mu, method)
    return ranked_result_dict(result, cc, rk, ids=True)  # a store's row ids stay
