"""A compiled, deliberately loose first pass of V7's gap, V2 (contact) and V5 (closure).

:func:`loose_mask` keeps every candidate that :func:`enumerator.validity.check`
could accept and drops most that it would not, at a fraction of the cost; the
check still decides. It is looser than the SPEC on purpose: the contact offset may
miss by ``slack`` (far above ``eps``), the contact parameter may leave [0, 1] by
``slack`` in length, the jaw gap may fall short of ``sigma_min`` by ``slack``, and
force closure is refused only when a signed minor has the wrong sign by more than
``Tolerance.fc_loose`` of the largest, or all minors vanish.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from enumerator.model import Kit, Part
from enumerator.validity import Candidates


@nb.njit(cache=True)
def _det3(w: np.ndarray, a: int, b: int, c: int) -> float:
    return (
        w[0, a] * (w[1, b] * w[2, c] - w[1, c] * w[2, b])
        - w[0, b] * (w[1, a] * w[2, c] - w[1, c] * w[2, a])
        + w[0, c] * (w[1, a] * w[2, b] - w[1, b] * w[2, a])
    )


@nb.njit(cache=True)
def _loose(
    ea: np.ndarray,
    eb: np.ndarray,
    en: np.ndarray,
    o: np.ndarray,
    kind: np.ndarray,
    edge: np.ndarray,
    radius: np.ndarray,
    hole: np.ndarray,
    theta: np.ndarray,
    t: np.ndarray,
    s: np.ndarray,
    lx: float,
    ly: float,
    sigma_min: float,
    slack: float,
    fc_loose: float,
) -> np.ndarray:
    N = kind.shape[0]
    out = np.zeros(N, dtype=np.bool_)
    w = np.empty((3, 4))
    for i in range(N):
        # V7's gap between the jaws' pegs
        max_left, min_right = -np.inf, np.inf
        for k in range(4):
            right = (k >= 2) if kind[i] == 1 else (k == 3)
            if right:
                min_right = min(min_right, hole[i, k, 0] * lx + s[i])
            else:
                max_left = max(max_left, hole[i, k, 0] * lx)
        if min_right - max_left < sigma_min - slack:
            continue
        c, sn = math.cos(theta[i]), math.sin(theta[i])
        ok = True
        for k in range(4):
            right = (k >= 2) if kind[i] == 1 else (k == 3)
            x = hole[i, k, 0] * lx + (s[i] if right else 0.0) - t[i, 0]
            y = hole[i, k, 1] * ly - t[i, 1]
            qx, qy = c * x + sn * y, -sn * x + c * y  # part frame
            e = edge[i, k]
            nx, ny = en[e, 0], en[e, 1]
            dx, dy = qx - ea[e, 0], qy - ea[e, 1]
            if abs(nx * dx + ny * dy - radius[i, k]) > slack:
                ok = False
                break
            bx, by = eb[e, 0] - ea[e, 0], eb[e, 1] - ea[e, 1]
            ln = math.hypot(bx, by)
            u = (dx * bx + dy * by) / ln
            if u < -slack or u > ln + slack:
                ok = False
                break
            px, py = qx - radius[i, k] * nx, qy - radius[i, k] * ny
            w[0, k], w[1, k] = -nx, -ny
            w[2, k] = (px - o[0]) * (-ny) - (py - o[1]) * (-nx)
        if not ok:
            continue
        l0 = -_det3(w, 1, 2, 3)
        l1 = _det3(w, 0, 2, 3)
        l2 = -_det3(w, 0, 1, 3)
        l3 = _det3(w, 0, 1, 2)
        amax = max(max(abs(l0), abs(l1)), max(abs(l2), abs(l3)))
        if amax == 0.0:
            continue
        lo = min(min(l0, l1), min(l2, l3))
        hi = max(max(l0, l1), max(l2, l3))
        out[i] = lo >= -fc_loose * amax or hi <= fc_loose * amax
    return out


def loose_mask(part: Part, kit: Kit, c: Candidates) -> np.ndarray:
    """(N,) bool: False only where :func:`enumerator.validity.check` must fail."""
    if len(c) == 0:
        return np.zeros(0, dtype=bool)
    return np.asarray(
        _loose(
            np.ascontiguousarray(part.edge_a),
            np.ascontiguousarray(part.edge_b),
            np.ascontiguousarray(part.edge_normal),
            np.ascontiguousarray(part.centroid, dtype=float),
            np.ascontiguousarray(c.kind),
            np.ascontiguousarray(c.edge),
            np.ascontiguousarray(c.radius, dtype=float),
            np.ascontiguousarray(c.hole),
            np.ascontiguousarray(c.theta, dtype=float),
            np.ascontiguousarray(c.t, dtype=float),
            np.ascontiguousarray(c.s, dtype=float),
            kit.lx,
            kit.ly,
            kit.sigma_min,
            part.tol.search_slack,
            part.tol.fc_loose,
        )
    )
