"""A family's members: each part's configurations as arrays with one metric (SPEC 8 in)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from enumerator.layout import parse_key, v7_gap
from enumerator.model import Kit, finite_number, parse_kit, parse_part
from fixvise.errors import InputError
from ranking.contacts import contacts_from_result
from ranking.metrics import compute_metrics
from ranking.registry import METRICS, PRIMARY
from ranking.task import parse_task
from ranking.tolerance import LENGTH_REL


@dataclass(frozen=True)
class PartConfigs:
    """The configurations of one part, as arrays, with one metric (SPEC 8 result).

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


def _diameter(geometry: Any, where: str) -> float:
    if not isinstance(geometry, Mapping) or not isinstance(geometry.get("outer"), list):
        raise InputError(f"{where}: 'geometry' must be a part object with an 'outer' loop")
    loops = [geometry["outer"], *(geometry.get("holes") or [])]
    if any(isinstance(v, list) and len(v) == 3 for lp in loops for v in lp):
        # SPEC 9: D takes the arcs' farthest points too; the part model knows how
        return parse_part(dict(geometry), where=where).diameter
    try:
        pts = np.array([v for lp in loops for v in lp], dtype=float).reshape(-1, 2)
    except (TypeError, ValueError):
        raise InputError(f"{where}: geometry vertices must be [x, y] numbers") from None
    if len(pts) < 3 or not np.isfinite(pts).all():
        raise InputError(f"{where}: geometry needs at least 3 finite vertices")
    d = pts[:, None, :] - pts[None, :, :]
    return float(np.sqrt((d**2).sum(-1)).max())


def _is_ranked(result: Mapping[str, Any], metric: str) -> bool:
    configs = result.get("configurations")
    if not isinstance(configs, list):
        return False
    return all(
        isinstance(c, Mapping)
        and isinstance(c.get("metrics"), Mapping)
        and isinstance(c["metrics"].get(metric), Mapping)
        for c in configs
    )


def part_configs(
    result: Mapping[str, Any], metric: str = PRIMARY, task: Any = None, mu: float = 0.0
) -> PartConfigs:
    """Arrays of one enumeration result with the values of ``metric``.

    A result whose configurations already carry ``metrics[metric]`` (``fixvise rank``
    output, or any ranked result) is used as it is; otherwise the metric is computed
    here (:func:`ranking.metrics.compute_metrics`; ``task`` is the task JSON for the task
    metric). Arrays are in the result's configuration order.
    """
    if metric not in METRICS:
        raise InputError(f"unknown metric {metric!r} (choose from {', '.join(METRICS)})")
    if not isinstance(result, Mapping):
        raise InputError(f"result: expected a JSON object, got {type(result).__name__}")
    name = result.get("part")
    if not isinstance(name, str) or not name:
        raise InputError("result: 'part' must be the part's name")
    where = f"result of part {name!r}"
    for k in ("kit", "geometry", "configurations"):
        if k not in result:
            raise InputError(f"{where}: missing {k!r}")
    kit = parse_kit(result["kit"], where=f"{where}: kit")
    eps = LENGTH_REL * _diameter(result["geometry"], where)
    values: np.ndarray | None = None
    if not _is_ranked(result, metric):
        cs, _ = contacts_from_result(result)
        wrenches = None if task is None else parse_task(task, cs.o, cs.rho)
        res = compute_metrics(cs, [metric], wrenches, mu)[metric]
        values = np.where(res.ok, res.value, np.inf) if len(cs) else np.zeros(0)
    configs = result["configurations"]
    n = len(configs)
    keys: list[str] = []
    arr = np.zeros((6, n))
    for q, cfg in enumerate(configs):
        w = f"{where}: configuration {q}"
        for k in ("key", "theta", "x", "y", "gap_x"):
            if k not in cfg:
                raise InputError(f"{w}: missing {k!r}")
        layout = parse_key(cfg["key"], where=w)
        keys.append(layout.key)
        theta, x, y, gap_x = (
            finite_number(cfg[k], f"{w}: {k}") for k in ("theta", "x", "y", "gap_x")
        )
        gap = v7_gap(gap_x, layout.width_left, kit.lx)
        if values is not None:
            m = float(values[q])
        else:
            value = cfg["metrics"][metric].get("value")
            m = math.inf if value is None else finite_number(value, f"{w}: metric {metric}")
        arr[:, q] = (theta, x, y, gap_x, gap, m)
    ids = [cfg.get("id") for cfg in configs]
    return PartConfigs(
        name,
        tuple(keys),
        theta=arr[0],
        x=arr[1],
        y=arr[2],
        gap_x=arr[3],
        gap=arr[4],
        metric=arr[5],
        eps=eps,
        kit=kit,
        ids=np.array(ids, dtype=np.int64) if all(isinstance(i, int) for i in ids) else None,
    )


def configs_from_arrays(
    name: str,
    kit: Kit,
    geometry: Mapping[str, Any],
    keys: Sequence[str],
    theta: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    gap_x: np.ndarray,
    gap: np.ndarray,
    metric: np.ndarray,
    ids: np.ndarray | None = None,
) -> PartConfigs:
    """:class:`PartConfigs` of arrays already in result order (key, then theta), as a
    store holds them: what :func:`part_configs` builds from a result's dicts."""
    where = f"configurations of part {name!r}"
    eps = LENGTH_REL * _diameter(geometry, where)
    canon = {k: parse_key(k, where=where).key for k in set(keys)}
    return PartConfigs(
        name,
        tuple(canon[k] for k in keys),
        theta=np.asarray(theta, dtype=float),
        x=np.asarray(x, dtype=float),
        y=np.asarray(y, dtype=float),
        gap_x=np.asarray(gap_x, dtype=float),
        gap=np.asarray(gap, dtype=float),
        metric=np.asarray(metric, dtype=float),
        eps=eps,
        kit=kit,
        ids=None if ids is None else np.asarray(ids, dtype=np.int64),
    )


def metrics_of(parts: Sequence[PartConfigs], part: np.ndarray, config: np.ndarray) -> np.ndarray:
    """(H,) the metric of each (part index, configuration index) pair."""
    start = np.zeros(len(parts), dtype=np.int64)
    np.cumsum([len(pc) for pc in parts[:-1]], out=start[1:])
    metric = np.concatenate([np.asarray(pc.metric, dtype=float) for pc in parts] or [np.zeros(0)])
    return metric[start[part] + config]
