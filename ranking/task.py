"""Task wrenches: a user's list of forces at points of the part (SPEC 4, ``F_task``).

Input JSON, in the part frame: ``[{"point": [x, y], "force": [fx, fy], "torque": t}, ...]``
with ``torque`` optional (default 0). Each entry becomes the scaled wrench about the
reference point ``o``: ``(fx, fy, ((p - o) x f + t) / rho)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from enumerator.kernels import cross2
from enumerator.model import check_fields
from fixvise.errors import InputError

TASK_FIELDS = ("point", "force", "torque")


def task_wrenches(
    points: np.ndarray, forces: np.ndarray, torques: np.ndarray, o: np.ndarray, rho: float
) -> np.ndarray:
    """Scaled wrenches about ``o``: points, forces (K, 2), torques (K,) -> (K, 3)."""
    tau = cross2(points - o, forces) + torques
    return np.column_stack([forces, tau / rho])


def _pair(value: Any, what: str) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise InputError(f"{what} must be [x, y], got {value!r}")
    out = []
    for c in value:
        if isinstance(c, bool) or not isinstance(c, int | float) or not math.isfinite(c):
            raise InputError(f"{what} must be two finite numbers, got {value!r}")
        out.append(float(c))
    return out[0], out[1]


def parse_task(data: Any, o: np.ndarray, rho: float, where: str = "task") -> np.ndarray:
    """Validate task wrench JSON and return (K, 3) scaled wrenches about ``o``."""
    if not isinstance(data, list) or not data:
        raise InputError(f"{where}: expected a non-empty list of {{point, force}} objects")
    k_total = len(data)
    points = np.zeros((k_total, 2))
    forces = np.zeros((k_total, 2))
    torques = np.zeros(k_total)
    for k, item in enumerate(data):
        w = f"{where}: entry {k}"
        if not isinstance(item, Mapping):
            raise InputError(f"{w}: expected an object with 'point' and 'force'")
        check_fields(dict(item), TASK_FIELDS, w)
        for name in ("point", "force"):
            if name not in item:
                raise InputError(f"{w}: missing {name!r}")
        points[k] = _pair(item["point"], f"{w}: point")
        forces[k] = _pair(item["force"], f"{w}: force")
        t = item.get("torque", 0.0)
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
            raise InputError(f"{w}: torque must be a finite number, got {t!r}")
        torques[k] = float(t)
    return task_wrenches(points, forces, torques, o, rho)
