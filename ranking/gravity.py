"""``F_gravity``: the largest contact force that holds the part against its own weight
in a vertical vise.

Gravity points along ``-y`` of the vise frame; in the part frame of a configuration
with pose angle ``theta`` it is ``(-sin theta, -cos theta)``. The part's weight is unit
and acts at its centroid, which is the reference point ``o`` (SPEC 4), so its scaled
wrench has no torque. The value is ``phi`` of that one wrench (SPEC 4), the task metric's
program with a one-wrench list per configuration: closed form on the fast path, an LP
on the conic one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from fixvise.errors import InputError
from ranking import conic, fast
from ranking.contacts import ContactSet

if TYPE_CHECKING:
    from ranking.metrics import MetricInput
    from ranking.worst import WorstCase


def weight(cs: ContactSet) -> np.ndarray:
    """(N, 1, 3) the scaled wrench of a unit weight at ``o``, in each part frame."""
    if cs.theta is None:
        raise InputError("metric 'gravity' needs the configurations' poses")
    t = cs.theta
    return np.stack([-np.sin(t), -np.cos(t), np.zeros_like(t)], axis=-1)[:, None, :]


def fast_gravity(x: MetricInput) -> WorstCase:
    return fast.f_task(x.g, x.lam, x.closure, weight(x.cs))


def conic_gravity(x: MetricInput) -> WorstCase:
    return conic.f_task(x.cs, weight(x.cs), 0.0, x.solver)
