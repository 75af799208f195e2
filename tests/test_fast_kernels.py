"""Compiled stages of the fast enumerator against their numpy statements."""

from __future__ import annotations

import numpy as np

from enumerator import fast
from enumerator.model import parse_kit, parse_part
from enumerator.pose import solve_type2_left
from enumerator.reference import make_slots

PART = {
    "name": "ell",
    "outer": [[0, 0], [30.5, 0], [30.5, 7.2], [10.4, 9.1], [8.6, 24.8], [0, 24.8]],
    "holes": [[[3, 3], [3, 6], [6, 6], [6, 3]]],
}
KIT = {"units": "mm", "lx": 8.0, "ly": 8.0, "radii": [2.5]}


def _numpy_fourth(part, kit, slots, left, hole3, theta, t):
    """The (pose, slot, row) candidates by the numpy range rule, in the same order."""
    cos, sin = np.cos(theta), np.sin(theta)
    w_left = fast._left_wrenches(part, kit, slots, left, hole3, theta, t)
    edge_ok = (slots.edge[left][:, :, None] == slots.edge[None, None, :]).sum(axis=1) <= 1
    u_lo, u_hi = fast._fourth_contact_range(part, slots, w_left, cos, sin)
    live = edge_ok & (u_lo <= u_hi)
    d = slots.b - slots.a
    a4 = slots.a[None] + u_lo[..., None] * d[None]
    b4 = slots.a[None] + u_hi[..., None] * d[None]
    ya = sin[:, None] * a4[..., 0] + cos[:, None] * a4[..., 1] + t[:, 1:2]
    yb = sin[:, None] * b4[..., 0] + cos[:, None] * b4[..., 1] + t[:, 1:2]
    slack = part.tol.search_slack
    j_lo = np.ceil((np.minimum(ya, yb) - slack) / kit.ly).astype(np.int64)
    j_hi = np.floor((np.maximum(ya, yb) + slack) / kit.ly).astype(np.int64)
    out = []
    S = len(slots)
    for i in range(len(theta)):
        for s in range(S):
            if live[i, s]:
                out += [(i, s, j) for j in range(j_lo[i, s], j_hi[i, s] + 1)]
    return out


def test_fourth_candidates_match_the_numpy_rule() -> None:
    part, kit = parse_part(PART), parse_kit(KIT)
    slots = make_slots(part, kit)
    scale = np.array([kit.lx, kit.ly])
    total = 0
    for item in fast.work_items(part, kit, slots):
        holes = fast._second_holes(kit, slots, item.s1, item.s2)
        if not len(holes) or not len(item.thirds):
            continue
        _, k2 = fast._generate(
            slots.a, slots.b, slots.n, slots.h, item.s1, item.s2, holes, item.right_pairs,
            item.thirds, kit.lx, kit.ly, kit.sigma_min, 0, 0, part.tol.search_slack,
        )  # fmt: skip
        if not len(k2):
            continue
        left, hole3 = fast._decode2(item, holes, k2)
        theta, t, ok = solve_type2_left(slots.n[left], slots.h[left], hole3 * scale)
        r, c = np.nonzero(ok)
        left, hole3, theta, t = left[r], hole3[r], theta[r, c], t[r, c]
        got = fast._fourth_candidates(
            theta, np.ascontiguousarray(t), left, hole3 * scale, slots.edge.astype(np.int64),
            slots.radius, slots.n, slots.a, slots.b, part.edge_a, part.edge_b,
            part.edge_normal, np.asarray(part.centroid, dtype=float), kit.ly,
            part.tol.search_slack,
        )  # fmt: skip
        want = _numpy_fourth(part, kit, slots, left, hole3, theta, t)
        assert list(zip(*(g.tolist() for g in got), strict=True)) == want
        total += len(want)
    assert total > 100
