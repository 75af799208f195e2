"""Quality of fixture configurations: worst-case contact forces (SPEC section 4).

Two paths compute the same metrics:

- :mod:`ranking.fast`: exact closed forms for four frictionless contacts, vectorised
  over all configurations at once;
- :mod:`ranking.conic`: linear (with friction, conic) programs solved by Clarabel,
  batched (``tests/dpp.py`` checks them one at a time through cvxpy).

:mod:`ranking.contacts` turns an enumeration result (SPEC 8) into contact arrays,
:mod:`ranking.task` reads task wrenches and :mod:`ranking.metrics` puts it together.
This package reads no store and starts no jobs: arrays and dictionaries in and out.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ranking.options import METRICS

if TYPE_CHECKING:
    from ranking.contacts import ContactSet, contacts_from_result
    from ranking.metrics import MetricResult, compute_metrics, rank_result
    from ranking.task import parse_task

# The solver (Clarabel) loads on first use, not with the package: importing
# ``ranking.options`` for a command line's choices must stay cheap.
_LAZY = {
    "ContactSet": "ranking.contacts",
    "contacts_from_result": "ranking.contacts",
    "MetricResult": "ranking.metrics",
    "compute_metrics": "ranking.metrics",
    "rank_result": "ranking.metrics",
    "parse_task": "ranking.task",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ranking' has no attribute {name!r}")


__all__ = [
    "METRICS",
    "ContactSet",
    "MetricResult",
    "compute_metrics",
    "contacts_from_result",
    "parse_task",
    "rank_result",
]
