"""Canonical layout keys (SPEC 3) and configuration identity.

The key's string form and its parser live in :mod:`enumerator.layout`.
:func:`canonicalise` turns valid candidates (world holes, pose, jaw offset) into
their canonical form: the key string, the pose and ``gap_x`` in the key's frame,
and the pegs as key-pattern holes. :func:`dedupe` keeps one configuration per
``(key, pose)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from enumerator.layout import key_strings, radius_codes
from enumerator.model import Kit, Part
from enumerator.pose import wrap_angle
from enumerator.validity import Candidates

THETA_SPLIT = -1.0  # representative theta lies in [-1, pi - 1) when both keys agree


@dataclass
class Canonical:
    """N canonical configurations as flat arrays; pegs in key order (left, then right).

    key (N,) object str; kind (N,) 1|2; theta, x, y, gap_x (N,);
    jaw (N, 4) bool right; hole (N, 4, 2) key-pattern holes; radius (N, 4);
    edge (N, 4) cleaned edge indices. Optional (``None`` when absent): ``ids`` (N,)
    store row ids; ``u`` (N, 4) contact parameters and ``lam`` (N, 4) force-closure
    null vectors in peg order, NaN rows where a configuration has none.

    This is the one form configurations take between the enumerator, the store,
    ranking and pictures; SPEC 8 dictionaries are made at the edges only
    (:mod:`formats.spec8`).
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
    ids: np.ndarray | None = None
    u: np.ndarray | None = None
    lam: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.key)

    def width_left(self) -> np.ndarray:
        """(N,) the left pattern's column span ``wL`` (its columns start at 0)."""
        return np.where(self.right, -1, self.hole[..., 0]).max(axis=1) + 1

    def take(self, idx: np.ndarray | slice) -> Canonical:
        cols: dict[str, Any] = {f: getattr(self, f)[idx] for f in _CFIELDS}
        for f in _OPTIONAL:
            v = getattr(self, f)
            cols[f] = None if v is None else v[idx]
        return Canonical(**cols)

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
        opt: dict[str, Any] = {}
        for f in _OPTIONAL:  # kept only when every item has it
            parts = [getattr(c, f) for c in items]
            opt[f] = None if any(v is None for v in parts) else np.concatenate(parts)
        return Canonical(
            **{f: np.concatenate([getattr(c, f) for c in items]) for f in _CFIELDS}, **opt
        )


_CFIELDS = ("key", "kind", "theta", "x", "y", "gap_x", "right", "hole", "radius", "edge")
_OPTIONAL = ("ids", "u", "lam")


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


def canonicalise(part: Part, kit: Kit, c: Candidates) -> Canonical:
    """Canonical key, key-frame pose and gap, and key-ordered pegs of each candidate."""
    lx, ly = kit.lx, kit.ly
    right = c.right
    rcode = radius_codes(c.radius)
    pat, a_l, a_r, j0 = _normalise(right, c.hole)
    theta = wrap_angle(c.theta)
    x = c.t[:, 0] - a_l * lx
    y = c.t[:, 1] - j0 * ly
    gap = c.s + (a_r - a_l) * lx
    keys, orders = key_strings(right, pat, rcode)

    # 180-degree image (Type I only): old right pegs become the left jaw
    rot_right = ~right
    rot_pat, ra_l, ra_r, rj0 = _normalise(rot_right, -pat)
    rot_theta = wrap_angle(theta + math.pi)
    rot_x = -x + gap - ra_l * lx
    rot_y = -y - rj0 * ly
    rot_gap = gap + (ra_r - ra_l) * lx
    t1 = c.kind == 1
    rot_keys, rot_orders = keys.copy(), orders.copy()
    if t1.any():
        rot_keys[t1], rot_orders[t1] = key_strings(rot_right[t1], rot_pat[t1], rcode[t1])

    n = len(c)
    # equal keys: the representative theta lies in [-1, pi - 1)
    in_split = ((theta - THETA_SPLIT) % (2 * math.pi)) < math.pi
    use_rot = t1 & np.where(rot_keys != keys, rot_keys < keys, ~in_split)
    order = np.where(use_rot[:, None], rot_orders, orders)
    idx = np.arange(n)[:, None]
    sel_pat = np.where(use_rot[:, None, None], rot_pat, pat)
    sel_right = np.where(use_rot[:, None], rot_right, right)
    return Canonical(
        key=np.where(use_rot, rot_keys, keys),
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
    _, key_rank = np.unique(cc.key, return_inverse=True)
    # by key, then theta, then edges (a stable sort, as sorted() on those tuples)
    order = np.lexsort((edge_rank, cc.theta, np.asarray(key_rank).ravel()))
    ranks = np.asarray(key_rank).ravel()[order]
    starts = np.flatnonzero(np.r_[True, ranks[1:] != ranks[:-1]])
    ends = np.r_[starts[1:], len(order)]
    keep = _merge_groups(
        order.astype(np.int64), starts.astype(np.int64), ends.astype(np.int64),
        np.ascontiguousarray(cc.theta, dtype=np.float64), ox, oy, edge_rank.astype(np.int64),
        tol.pose_theta, tol.pose_pos,
    )  # fmt: skip
    return cc.take(keep)


@nb.njit(cache=True)
def _merge_groups(
    order: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    theta: np.ndarray,
    ox: np.ndarray,
    oy: np.ndarray,
    edge_rank: np.ndarray,
    dtheta: float,
    dpos: float,
) -> np.ndarray:
    """Representatives of each key group (order[starts[g]:ends[g]], theta-sorted).

    Within a group a configuration joins the first representative with an equal
    pose, replacing it when its edge tuple is smaller; representatives come out
    sorted by theta (stable), groups in key order.
    """
    out = np.empty(order.shape[0], dtype=np.int64)
    reps = np.empty(order.shape[0], dtype=np.int64)
    n_out = 0
    two_pi = 2.0 * math.pi
    for g in range(starts.shape[0]):
        nr = 0
        for pos in range(starts[g], ends[g]):
            k = order[pos]
            dup = -1
            for r in range(nr):
                q = reps[r]
                x = theta[k] - theta[q]
                dt = abs(x - two_pi * math.floor(x / two_pi + 0.5))
                if dt <= dtheta and math.hypot(ox[k] - ox[q], oy[k] - oy[q]) <= dpos:
                    dup = r
                    break
            if dup < 0:
                reps[nr] = k
                nr += 1
            elif edge_rank[k] < edge_rank[reps[dup]]:
                reps[dup] = k
        # stable insertion sort by theta
        for i in range(1, nr):
            v = reps[i]
            j = i - 1
            while j >= 0 and theta[reps[j]] > theta[v]:
                reps[j + 1] = reps[j]
                j -= 1
            reps[j + 1] = v
        for i in range(nr):
            out[n_out] = reps[i]
            n_out += 1
    return out[:n_out].copy()
