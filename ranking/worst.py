"""The answer of a metric for many configurations: value, worst wrench, forces."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

REASON_NOT_CLOSURE = (
    "not force closure (the signed minors lambda_k are not all non-zero and of one sign)"
)


@dataclass(frozen=True)
class WorstCase:
    """One metric over N configurations; lower is better.

    ``value`` (N,) the metric (NaN where not ``ok``); ``wrench`` (N, 3) the worst
    scaled wrench ``(fx, fy, torque / rho)`` about ``o``; ``forces`` (N, 4) the
    contact normal forces that resist it; ``tangential`` (N, 4) their friction
    components (``None`` without friction); ``index`` (N,) which task wrench is the
    worst (``F_task``) or which zonotope facet bounds the metric (``F_ball``,
    ``F_com``: facet ``p`` of pair ``p % 6`` of :data:`ranking.fast.PAIRS`, sign
    ``+`` for ``p < 6``); ``ok`` (N,) validity; ``reason`` (N,) why not ok, else "".
    """

    value: np.ndarray
    wrench: np.ndarray
    forces: np.ndarray
    tangential: np.ndarray | None
    index: np.ndarray
    ok: np.ndarray
    reason: np.ndarray

    def __len__(self) -> int:
        return int(self.value.shape[0])

    @staticmethod
    def concat(items: list[WorstCase]) -> WorstCase:
        """These one after the other (friction components kept when every one has them)."""

        def cat(f: str) -> np.ndarray:
            return np.concatenate([getattr(w, f) for w in items])

        tang = [w.tangential for w in items if w.tangential is not None]
        t = np.concatenate(tang) if len(tang) == len(items) else None
        return WorstCase(cat("value"), cat("wrench"), cat("forces"), t, cat("index"), cat("ok"),
                         cat("reason"))  # fmt: skip

    def take(self, idx: np.ndarray | slice) -> WorstCase:
        """The configurations ``idx`` of these."""
        t = None if self.tangential is None else self.tangential[idx]
        return WorstCase(
            self.value[idx], self.wrench[idx], self.forces[idx], t, self.index[idx],
            self.ok[idx], self.reason[idx],
        )  # fmt: skip


def best_first(value: np.ndarray, ranked: np.ndarray) -> np.ndarray:
    """The ranking order (SPEC 4), stated once: ``value`` (N,) a metric, lower is
    better, and ``ranked`` (N,) which configurations have every metric; returns (N,)
    indices, the ranked first by ``value`` (stable, so ties keep their input order),
    the unranked after them in input order."""
    return np.argsort(np.where(ranked, value, np.inf), kind="stable")


def rank_numbers(order: np.ndarray, ranked: np.ndarray) -> np.ndarray:
    """(N,) the ranks in ``order`` (:func:`best_first`): 1 = best, 0 for an unranked
    configuration; ``ranked`` (N,) in input order."""
    r = ranked[order]
    return np.where(r, np.cumsum(r), 0)


def empty_reasons(n: int) -> np.ndarray:
    """(n,) object array of empty reasons."""
    out = np.empty(n, dtype=object)
    out[:] = ""
    return out


@dataclass(frozen=True)
class Ranking:
    """Metrics of N configurations and their order (SPEC 4): what ``fixvise rank``
    computes, columnar; :func:`formats.spec8.ranked_result_dict` writes it as SPEC 8.

    ``results`` name -> (N,) arrays in the configurations' order, the first metric
    orders; ``order`` (N,) indices best first, ``ranked`` (N,) every metric ok;
    ``o`` (2,) the reference point and ``rho`` the torque scale of the wrenches;
    ``task_wrenches`` how many task wrenches there were (``None``: no task).
    """

    results: Mapping[str, WorstCase]
    order: np.ndarray
    ranked: np.ndarray
    o: np.ndarray
    rho: float
    method: str = "fast"
    mu: float = 0.0
    task_wrenches: int | None = None

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.results)

    @property
    def order_text(self) -> str:
        """The order in words (SPEC 8 ``ranking.order``, and ``fixvise rank``'s table)."""
        return f"best first by {self.names[0]} (lower is better), unranked last"

    def rank(self) -> np.ndarray:
        """(N,) in ``order``: 1 = best, 0 for an unranked configuration."""
        return rank_numbers(self.order, self.ranked)

    def why_unranked(self, q: int) -> str:
        """Why configuration ``q`` (input order) is unranked: the first failed metric."""
        bad = next(n for n, r in self.results.items() if not r.ok[q])
        return f"{bad}: {self.results[bad].reason[q]}"
