"""A family's members: each part's configurations as arrays with one metric.

Columnar in: a part, its kit and its :class:`~enumerator.keys.Canonical`. Result files
are parsed at their edge (:func:`fixvise.members.member_of_result`, through
:mod:`formats.spec8`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from enumerator.keys import Canonical
from enumerator.layout import parse_key, v7_gap
from enumerator.model import Kit, Part
from fixvise.errors import InputError
from ranking.contacts import contacts_of
from ranking.metrics import compute_metrics
from ranking.registry import METRICS, PRIMARY
from ranking.task import parse_task
from ranking.tolerance import LENGTH_REL
from ranking.worst import WorstCase


@dataclass(frozen=True)
class PartConfigs:
    """The configurations of one part, as arrays, with one metric.

    ``metric`` is ``inf`` where the metric could not rank a configuration. ``gap`` is
    the V7 gap from the pegs (not ``gap_x``). ``eps`` is the part's length tolerance.
    """

    name: str
    key: tuple[str, ...]
    theta: np.ndarray
    x: np.ndarray
    y: np.ndarray
    gap_x: np.ndarray
    gap: np.ndarray
    metric: np.ndarray
    eps: float
    kit: Kit
    ids: np.ndarray | None = None  # (N,) store row ids, when the arrays come from a store

    def __len__(self) -> int:
        return len(self.key)

    def id_of(self, q: int) -> int | None:
        return None if self.ids is None else int(self.ids[q])


def metric_values(worst: WorstCase) -> np.ndarray:
    """(N,) a metric's values for ordering: ``inf`` where it could not rank."""
    return np.where(worst.ok, worst.value, np.inf)


def part_configs(
    part: Part,
    kit: Kit,
    cc: Canonical,
    metric: str = PRIMARY,
    values: np.ndarray | None = None,
    task: Any = None,
    mu: float = 0.0,
) -> PartConfigs:
    """A member's arrays: configurations ``cc`` (N,) of ``part`` (in the kit's units)
    with ``kit``, in their order (row ids kept), and the values of ``metric``.

    ``values`` (N,) are the metric's values at hand (stored, or read from a ranked
    result: :func:`metric_values`; ``inf`` unranked); without them the metric is
    computed here (:func:`ranking.metrics.compute_metrics`; ``task`` is the task JSON
    for the task metric). Raises :class:`InputError` naming the part and what is wrong.
    """
    if metric not in METRICS:
        raise InputError(f"unknown metric {metric!r} (choose from {', '.join(METRICS)})")
    where = f"configurations of part {part.name!r}"
    n = len(cc)
    if values is None:
        values = np.zeros(0)
        if n:
            cs = contacts_of(part, kit, cc, where, None if cc.ids is None else cc.ids.tolist())
            wrenches = None if task is None else parse_task(task, cs.o, cs.rho)
            values = metric_values(compute_metrics(cs, [metric], wrenches, mu)[metric])
    values = np.asarray(values, dtype=float)
    if values.shape != (n,):
        raise InputError(f"{where}: {len(values)} values of {metric} for {n} configurations")
    keys = cc.key.tolist()
    canon = {k: parse_key(k, where=f"{where}: layout key").key for k in set(keys)}
    return PartConfigs(
        part.name,
        tuple(canon[k] for k in keys),
        theta=np.asarray(cc.theta, dtype=float),
        x=np.asarray(cc.x, dtype=float),
        y=np.asarray(cc.y, dtype=float),
        gap_x=np.asarray(cc.gap_x, dtype=float),
        gap=np.asarray(v7_gap(cc.gap_x, cc.width_left(), kit.lx), dtype=float),
        metric=values,
        eps=LENGTH_REL * part.diameter,
        kit=kit,
        ids=None if cc.ids is None else np.asarray(cc.ids, dtype=np.int64),
    )


def metrics_of(parts: Sequence[PartConfigs], part: np.ndarray, config: np.ndarray) -> np.ndarray:
    """(H,) the metric of each (part index, configuration index) pair."""
    start = np.zeros(len(parts), dtype=np.int64)
    np.cumsum([len(pc) for pc in parts[:-1]], out=start[1:])
    metric = np.concatenate([np.asarray(pc.metric, dtype=float) for pc in parts] or [np.zeros(0)])
    return metric[start[part] + config]
