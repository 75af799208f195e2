"""Compiled stages of the fast enumerator against their numpy statements."""

from __future__ import annotations

import numpy as np

from enumerator import fast
from enumerator.kernels import cross2, unrotate
from enumerator.model import Kit, Part, parse_kit, parse_part
from enumerator.pose import solve_type2_left
from enumerator.reference import Slots, make_slots

PART = {
    "name": "ell",
    "outer": [[0, 0], [30.5, 0], [30.5, 7.2], [10.4, 9.1], [8.6, 24.8], [0, 24.8]],
    "holes": [[[3, 3], [3, 6], [6, 6], [6, 3]]],
}
KIT = {"units": "mm", "lx": 8.0, "ly": 8.0, "radii": [2.5]}


def _left_wrenches(
    part: Part,
    kit: Kit,
    slots: Slots,
    left: np.ndarray,
    hole3: np.ndarray,
    theta: np.ndarray,
    t: np.ndarray,
) -> np.ndarray:
    """Part-frame wrenches of the three left contacts; -> (M, 3, 3), w[:, :, k] = w_k."""
    cw = hole3 * np.array([kit.lx, kit.ly])
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    cp = unrotate(cw - t[:, None, :], c, s)
    n = slots.n[left]
    p = cp - slots.radius[left][..., None] * n
    m = -n
    tau = cross2(p - part.centroid, m)
    return np.stack([m[..., 0], m[..., 1], tau], axis=1)


def _fourth_contact_range(
    part: Part, slots: Slots, w_left: np.ndarray, cos: np.ndarray, sin: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Contact parameters of a right peg on each slot that allow closure and preload.

    With ``W = [w1 w2 w3 w4]`` the minors are ``lambda_4 = w1 . (w2 x w3)`` and, for
    k < 4, ``+-w4 . (wi x wj)``: linear in w4, whose torque is linear in the contact
    parameter u. Force closure needs all four of one sign, so u lies where the
    three linear functions share lambda_4's sign (an interval, widened by a
    margin). Preload needs the right contact to push towards the left jaw (world
    x of its inward normal < 0). w_left (M, 3, 3), cos/sin (M,) -> u_lo, u_hi
    (M, S); an empty range has u_lo > u_hi.
    """
    w1, w2, w3 = w_left[:, :, 0], w_left[:, :, 1], w_left[:, :, 2]
    c23, c13, c12 = np.cross(w2, w3), np.cross(w1, w3), np.cross(w1, w2)
    lam4 = np.einsum("ij,ij->i", w1, c23)
    sgn = np.sign(lam4)[:, None]
    e = slots.edge
    m = -part.edge_normal[e]  # (S, 2)
    ea, eb = part.edge_a[e], part.edge_b[e]
    tau0 = cross2(ea - part.centroid, m)
    tau1 = cross2(eb - ea, m)
    u_lo = np.zeros((len(cos), len(e)))
    u_hi = np.ones((len(cos), len(e)))
    margin = part.tol.range_margin
    for cvec, sign in ((c23, -1.0), (c13, 1.0), (c12, -1.0)):
        a = sign * (np.outer(cvec[:, 0], m[:, 0]) + np.outer(cvec[:, 1], m[:, 1]))
        a += sign * np.outer(cvec[:, 2], tau0)
        slope = sign * np.outer(cvec[:, 2], tau1)
        a, slope = a * sgn, slope * sgn  # need a + u slope >= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            root = -a / slope
        u_lo = np.where(slope > 0, np.maximum(u_lo, root - margin), u_lo)
        u_hi = np.where(slope < 0, np.minimum(u_hi, root + margin), u_hi)
        u_hi = np.where((slope == 0) & (a < 0), -1.0, u_hi)
    m_wx = np.outer(cos, m[:, 0]) - np.outer(sin, m[:, 1])
    u_hi = np.where((sgn == 0) | (m_wx >= 0), -1.0, u_hi)
    return np.clip(u_lo - margin, 0.0, 1.0), np.where(u_hi < 0, -1.0, np.clip(u_hi, 0.0, 1.0))


def _numpy_fourth(part, kit, slots, left, hole3, theta, t):
    """The (pose, slot, row) candidates by the numpy range rule, in the same order."""
    cos, sin = np.cos(theta), np.sin(theta)
    w_left = _left_wrenches(part, kit, slots, left, hole3, theta, t)
    edge_ok = (slots.edge[left][:, :, None] == slots.edge[None, None, :]).sum(axis=1) <= 1
    u_lo, u_hi = _fourth_contact_range(part, slots, w_left, cos, sin)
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
        theta, t, ok = solve_type2_left(slots.n[left], slots.h[left], hole3 * scale, part.tol)
        r, c = np.nonzero(ok)
        left, hole3, theta, t = left[r], hole3[r], theta[r, c], t[r, c]
        got = fast._fourth_candidates(
            theta, np.ascontiguousarray(t), left, hole3 * scale, slots.edge.astype(np.int64),
            slots.radius, slots.n, slots.a, slots.b, part.edge_a, part.edge_b,
            part.edge_normal, np.asarray(part.centroid, dtype=float), kit.ly,
            part.tol.search_slack, part.tol.range_margin,
        )  # fmt: skip
        want = _numpy_fourth(part, kit, slots, left, hole3, theta, t)
        assert list(zip(*(g.tolist() for g in got), strict=True)) == want
        total += len(want)
    assert total > 100
