"""Family members from SPEC 8 result files: the file edge of :mod:`ranking.family`.

A result (ranked or not) is parsed by :func:`formats.spec8.parse_result` and, when its
configurations carry the metric, :func:`formats.spec8.metrics_from_spec`; the family
layer itself takes the columnar form only (:func:`ranking.family.part_configs`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from enumerator.model import Kit
from fixvise.errors import InputError
from formats.spec8 import metrics_from_spec, parse_result
from ranking.family import Family, PartConfigs, family_from_configs, metric_values, part_configs
from ranking.registry import PRIMARY


def member_of_result(
    result: Any, metric: str = PRIMARY, task: Any = None, mu: float = 0.0
) -> PartConfigs:
    """A member's arrays from one result: the values of ``metric`` its configurations
    carry (``fixvise rank`` output), else computed (``task`` the task JSON). Raises
    :class:`InputError` naming the part and the fault."""
    named = result.get("part") if isinstance(result, Mapping) else None
    try:
        part, kit, cc = parse_result(result)
        worst = metrics_from_spec(result["configurations"], [metric], part.rho)
    except InputError as exc:
        if isinstance(named, str) and named:
            raise InputError(f"part {named!r}: {exc}") from None
        raise
    values = None if worst is None else metric_values(worst[metric])
    return part_configs(part, kit, cc, metric, values, task, mu)


def family_from_results(
    results: Sequence[Mapping[str, Any]],
    metric: str = PRIMARY,
    task: Any = None,
    mu: float = 0.0,
    kit: Kit | None = None,
) -> Family:
    """A :class:`~ranking.family.Family` from enumeration results (ranked or not) of
    one kit (``kit``, when given, too); part names must be distinct."""
    if not results:
        raise InputError("a family needs at least one part")
    members = [member_of_result(r, metric, task, mu) for r in results]
    return family_from_configs(members, metric, kit)
