"""Canonical layout keys (SPEC 3) and configuration identity.

:func:`canonicalise` turns valid candidates (world holes, pose, jaw offset) into
their canonical form: the key string, the pose and ``gap_x`` in the key's frame,
and the pegs as key-pattern holes. :func:`dedupe` keeps one configuration per
``(key, pose)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from enumerator.model import Kit, Part
from enumerator.pose import wrap_angle
from enumerator.validity import Candidates

THETA_SPLIT = -1.0  # representative theta lies in [-1, pi - 1) when both keys agree


def radius_code(r: float) -> int:
    """``R = round(r * 10^6)``: the radius in millionths of the length unit."""
    return round(r * 1_000_000)


@dataclass
class Canonical:
    """N canonical configurations as flat arrays; pegs in key order (left, then right).

    key (N,) object str; kind (N,) 1|2; theta, x, y, gap_x (N,);
    jaw (N, 4) bool right; hole (N, 4, 2) key-pattern holes; radius (N, 4);
    edge (N, 4) cleaned edge indices.
    """

    key: np.ndarray
    kind: np.ndarray
    theta: np.ndarray
    x: np.ndarray
    y: np.ndarray
    gap_x: np.ndarray
    right: np.ndarray
    hole: np.ndarray
    radius: np.ndarray
    edge: np.ndarray

    def __len__(self) -> int:
        return len(self.key)

    def take(self, idx: np.ndarray) -> Canonical:
        return Canonical(**{f: getattr(self, f)[idx] for f in _CFIELDS})

    @staticmethod
    def concat(items: list[Canonical]) -> Canonical:
        if not items:
            return Canonical(
                np.zeros(0, dtype=object),
                np.zeros(0, dtype=np.int8),
                np.zeros(0),
                np.zeros(0),
                np.zeros(0),
                np.zeros(0),
                np.zeros((0, 4), dtype=bool),
                np.zeros((0, 4, 2), dtype=np.int64),
                np.zeros((0, 4)),
                np.zeros((0, 4), dtype=np.int64),
            )
        return Canonical(**{f: np.concatenate([getattr(c, f) for c in items]) for f in _CFIELDS})


_CFIELDS = ("key", "kind", "theta", "x", "y", "gap_x", "right", "hole", "radius", "edge")


def _normalise(
    right: np.ndarray, hole: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Subtract aL / aR from columns and j0 from rows; -> pattern, aL, aR, j0."""
    big = np.iinfo(np.int64).max
    i, j = hole[..., 0], hole[..., 1]
    a_l = np.where(right, big, i).min(axis=1)
    a_r = np.where(right, i, big).min(axis=1)
    j0 = j.min(axis=1)
    pat = np.stack([i - np.where(right, a_r[:, None], a_l[:, None]), j - j0[:, None]], axis=-1)
    return pat, a_l, a_r, j0


def _key_strings(
    right: np.ndarray, pat: np.ndarray, rcode: np.ndarray
) -> tuple[list[str], np.ndarray]:
    """Key strings and the peg order (left sorted by (i, j, R), then right sorted).

    right (N, 4) bool, pat (N, 4, 2) int, rcode (N, 4) int -> N strings, (N, 4) order.
    """
    n = len(right)
    rows = np.repeat(np.arange(n), 4)
    flat = np.lexsort(
        (rcode.ravel(), pat[..., 1].ravel(), pat[..., 0].ravel(), right.ravel(), rows)
    )
    order = (flat % 4).reshape(n, 4)
    idx = np.arange(n)[:, None]
    i_s, j_s, r_s = pat[idx, order, 0], pat[idx, order, 1], rcode[idx, order]
    n_left = (~right).sum(axis=1)
    pegs = [
        f"{i},{j},{r}"
        for i, j, r in zip(
            i_s.ravel().tolist(), j_s.ravel().tolist(), r_s.ravel().tolist(), strict=True
        )
    ]
    keys = []
    for k in range(n):
        p0, p1, p2, p3 = pegs[4 * k : 4 * k + 4]
        if n_left[k] == 2:
            keys.append(f"L:{p0};{p1}|R:{p2};{p3}")
        elif n_left[k] == 3:
            keys.append(f"L:{p0};{p1};{p2}|R:{p3}")
        elif n_left[k] == 1:
            keys.append(f"L:{p0}|R:{p1};{p2};{p3}")
        else:  # pragma: no cover - every configuration has pegs on both jaws
            raise ValueError("a configuration needs pegs on both jaws")
    return keys, order


def canonicalise(part: Part, kit: Kit, c: Candidates) -> Canonical:
    """Canonical key, key-frame pose and gap, and key-ordered pegs of each candidate."""
    lx, ly = kit.lx, kit.ly
    right = c.right
    rcode = np.vectorize(radius_code, otypes=[np.int64])(c.radius) if len(c) else c.edge * 0
    pat, a_l, a_r, j0 = _normalise(right, c.hole)
    theta = wrap_angle(c.theta)
    x = c.t[:, 0] - a_l * lx
    y = c.t[:, 1] - j0 * ly
    gap = c.s + (a_r - a_l) * lx
    keys, orders = _key_strings(right, pat, rcode)

    # 180-degree image (Type I only): old right pegs become the left jaw
    rot_right = ~right
    rot_pat, ra_l, ra_r, rj0 = _normalise(rot_right, -pat)
    rot_theta = wrap_angle(theta + math.pi)
    rot_x = -x + gap - ra_l * lx
    rot_y = -y - rj0 * ly
    rot_gap = gap + (ra_r - ra_l) * lx
    rot_keys, rot_orders = _key_strings(rot_right, rot_pat, rcode)

    n = len(c)
    use_rot = np.zeros(n, dtype=bool)
    for k in range(n):
        if c.kind[k] != 1:
            continue
        if rot_keys[k] != keys[k]:
            use_rot[k] = rot_keys[k] < keys[k]
        else:
            use_rot[k] = not _in_split(float(theta[k]))
    order = np.where(use_rot[:, None], rot_orders, orders)
    idx = np.arange(n)[:, None]
    sel_pat = np.where(use_rot[:, None, None], rot_pat, pat)
    sel_right = np.where(use_rot[:, None], rot_right, right)
    return Canonical(
        key=np.array(
            [rk if u else k_ for k_, rk, u in zip(keys, rot_keys, use_rot, strict=True)],
            dtype=object,
        ),
        kind=c.kind.copy(),
        theta=np.where(use_rot, rot_theta, theta),
        x=np.where(use_rot, rot_x, x),
        y=np.where(use_rot, rot_y, y),
        gap_x=np.where(use_rot, rot_gap, gap),
        right=sel_right[idx, order],
        hole=sel_pat[idx, order],
        radius=c.radius[idx, order],
        edge=c.edge[idx, order],
    )


def _in_split(theta: float) -> bool:
    """Is theta (mod 2 pi) in [-1, pi - 1)?"""
    w = (theta - THETA_SPLIT) % (2 * math.pi)
    return w < math.pi


def dedupe(part: Part, cc: Canonical) -> Canonical:
    """One configuration per (key, pose), sorted by key then theta (SPEC 3).

    Poses are equal when thetas differ by at most 1e-7 rad (mod 2 pi) and the
    world positions of the reference point by at most 1e-7 D. Among equal ones the
    smallest edge tuple is kept, so the choice does not depend on search order.
    """
    if len(cc) == 0:
        return cc
    tol = part.tol
    o = part.centroid
    ox = np.cos(cc.theta) * o[0] - np.sin(cc.theta) * o[1] + cc.x
    oy = np.sin(cc.theta) * o[0] + np.cos(cc.theta) * o[1] + cc.y
    edge_rank = cc.edge @ np.array([1 << 48, 1 << 32, 1 << 16, 1])
    order = sorted(range(len(cc)), key=lambda k: (cc.key[k], float(cc.theta[k]), int(edge_rank[k])))
    keep: list[int] = []
    group: list[int] = []
    current = None
    for k in order:
        if cc.key[k] != current:
            keep.extend(_merge_group(group, cc, ox, oy, edge_rank, tol.pose_theta, tol.pose_pos))
            group, current = [], cc.key[k]
        group.append(k)
    keep.extend(_merge_group(group, cc, ox, oy, edge_rank, tol.pose_theta, tol.pose_pos))
    return cc.take(np.array(keep, dtype=np.int64))


def _merge_group(
    group: list[int],
    cc: Canonical,
    ox: np.ndarray,
    oy: np.ndarray,
    edge_rank: np.ndarray,
    dtheta: float,
    dpos: float,
) -> list[int]:
    reps: list[int] = []
    for k in group:
        dup = None
        for pos, q in enumerate(reps):
            dt = abs(math.remainder(float(cc.theta[k] - cc.theta[q]), 2 * math.pi))
            if dt <= dtheta and math.hypot(ox[k] - ox[q], oy[k] - oy[q]) <= dpos:
                dup = pos
                break
        if dup is None:
            reps.append(k)
        elif edge_rank[k] < edge_rank[reps[dup]]:
            reps[dup] = k
    return sorted(reps, key=lambda k: float(cc.theta[k]))
