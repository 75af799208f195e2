"""The metrics (SPEC 4): one entry each, and everything that lists metrics derives from it.

An entry names the metric for the command line and the API, the name a store keeps its
values under (``metrics.name``; values, worst wrench and contact forces are generic
columns, so a new metric needs no migration), the fast and the conic function,
whether it needs task wrenches or takes friction, and whether it is a default.

A function is ``f(x: ranking.metrics.MetricInput) -> ranking.worst.WorstCase`` over all
configurations of ``x.cs``. An entry holds a loader that imports its two functions when
called: the command line builds its choices from this module without loading numpy's
solvers (tests/test_cli_startup.py).

Adding a metric: its function (a module of its own, or beside a kernel), its entry
here, its test.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ranking.metrics import MetricInput
    from ranking.worst import WorstCase

MetricFunction = Callable[["MetricInput"], "WorstCase"]
Loader = Callable[[], tuple[MetricFunction, MetricFunction]]  # -> (fast, conic)


@dataclass(frozen=True)
class Metric:
    name: str  # command line and API name
    stored: str  # the store's ``metrics.name``
    functions: Loader  # the closed form and the linear (with friction, conic) programs
    summary: str  # one line for help texts
    needs_task: bool = False  # task wrenches (--task); then stored with them as parameters
    friction: bool = False  # takes Coulomb friction mu > 0 (always by the conic path)
    # computed when no metric is asked for, stored for every configuration by planning,
    # read by the API and shown on the sheets (parameter-free metrics only)
    default: bool = True
    # orders when no metric is named (the API's, the viewer's and planning's default);
    # one entry, a default one
    primary: bool = False

    def function(self, method: str) -> MetricFunction:
        """The fast or the conic function (``method`` ``"fast"`` or ``"conic"``)."""
        fast, conic = self.functions()
        return fast if method == "fast" else conic


def _com() -> tuple[MetricFunction, MetricFunction]:
    from ranking.metrics import conic_facet, fast_com

    return fast_com, conic_facet("com")


def _ball() -> tuple[MetricFunction, MetricFunction]:
    from ranking.metrics import conic_facet, fast_ball

    return fast_ball, conic_facet("ball")


def _task() -> tuple[MetricFunction, MetricFunction]:
    from ranking.metrics import conic_task, fast_task

    return fast_task, conic_task


def _gravity() -> tuple[MetricFunction, MetricFunction]:
    from ranking.gravity import conic_gravity, fast_gravity

    return fast_gravity, conic_gravity


REGISTRY: tuple[Metric, ...] = (
    Metric(
        "com",
        "F_com",
        _com,
        "the worst unit force through the centroid",
        primary=True,
    ),
    Metric(
        "ball",
        "F_ball",
        _ball,
        "the worst unit wrench",
    ),
    Metric(
        "task",
        "F_task",
        _task,
        "the worst of the task wrenches",
        needs_task=True,
        friction=True,
        default=False,
    ),
    Metric(
        "gravity",
        "F_gravity",
        _gravity,
        "the part's unit weight held in a vertical vise (gravity along -y)",
        default=False,  # asked for by name: planning does not store it for every part
    ),
)

BY_NAME = {m.name: m for m in REGISTRY}
METRICS = tuple(BY_NAME)  # every metric, command-line choices
TASK_METRICS = tuple(m.name for m in REGISTRY if m.needs_task)
FRICTION_METRICS = tuple(m.name for m in REGISTRY if m.friction)
STORED_NAMES = {m.name: m.stored for m in REGISTRY}
(PRIMARY,) = (m.name for m in REGISTRY if m.primary)
assert BY_NAME[PRIMARY].default, "the primary metric is stored for every configuration"
# the primary first: rankings order by the first metric they are given
DEFAULT_METRICS = (PRIMARY, *(m.name for m in REGISTRY if m.default and m.name != PRIMARY))
