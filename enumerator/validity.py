"""Vectorised checks of SPEC V1-V8 over arrays of candidate configurations.

A candidate batch (:class:`Candidates`) holds N configurations as flat arrays:
four pegs each with an edge, a radius and a hole, a pose and a jaw offset.
Type I candidates have pegs 0, 1 on the left jaw and 2, 3 on the right; Type II
candidates have pegs 0, 1, 2 on the left and 3 on the right. Left-jaw pegs sit at
``(i lx, j ly)``, right-jaw pegs at ``(s + i lx, j ly)``.

:func:`check` returns a boolean mask: True where every rule holds, decided by the
tolerances of SPEC 5 alone (the part's :class:`~enumerator.tolerance.Tolerance`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from enumerator.arcs import concave_too_narrow, contact_frames
from enumerator.kernels import cross2, disks_clear, unrotate
from enumerator.model import Kit, Part

RIGHT_TYPE1 = np.array([False, False, True, True])
RIGHT_TYPE2 = np.array([False, False, False, True])
PAIRS = [(a, b) for a in range(4) for b in range(a + 1, 4)]


@dataclass
class Candidates:
    """N candidate configurations as flat arrays (see the module docstring).

    kind (N,) int 1|2; edge (N, 4) int; radius (N, 4) float; hole (N, 4, 2) int;
    theta (N,); t (N, 2) part translation; s (N,) right-jaw offset.
    """

    kind: np.ndarray
    edge: np.ndarray
    radius: np.ndarray
    hole: np.ndarray
    theta: np.ndarray
    t: np.ndarray
    s: np.ndarray

    def __len__(self) -> int:
        return int(self.kind.shape[0])

    @property
    def right(self) -> np.ndarray:
        """(N, 4) bool: which pegs are on the right jaw."""
        return np.where((self.kind == 1)[:, None], RIGHT_TYPE1, RIGHT_TYPE2)

    def take(self, idx: np.ndarray) -> Candidates:
        return Candidates(
            self.kind[idx],
            self.edge[idx],
            self.radius[idx],
            self.hole[idx],
            self.theta[idx],
            self.t[idx],
            self.s[idx],
        )

    @staticmethod
    def concat(parts: list[Candidates]) -> Candidates:
        if not parts:
            return Candidates.empty()
        return Candidates(*(np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS))

    @staticmethod
    def empty() -> Candidates:
        return Candidates(
            np.zeros(0, dtype=np.int8),
            np.zeros((0, 4), dtype=np.int64),
            np.zeros((0, 4)),
            np.zeros((0, 4, 2), dtype=np.int64),
            np.zeros(0),
            np.zeros((0, 2)),
            np.zeros(0),
        )


FIELDS = ("kind", "edge", "radius", "hole", "theta", "t", "s")


def peg_centres(kit: Kit, c: Candidates) -> np.ndarray:
    """World peg centres; -> (N, 4, 2)."""
    x = c.hole[..., 0] * kit.lx + np.where(c.right, c.s[:, None], 0.0)
    y = c.hole[..., 1] * kit.ly
    return np.stack([x, y], axis=-1)


def peg_contacts(
    part: Part, edge: np.ndarray, centres_part: np.ndarray, radius: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Contacts of pegs with their edges, straight or arcs (SPEC 2 V2, SPEC 9).

    edge (...) cleaned edges, centres_part (..., 2) peg centres in the part frame,
    radius (...) -> offset (...), u (...), point (..., 2), outward normal (..., 2); see
    :func:`enumerator.arcs.contact_frames`.
    """
    return contact_frames(
        centres_part,
        radius,
        part.edge_a[edge],
        part.edge_b[edge],
        part.edge_normal[edge],
        part.arc_centre[edge],
        part.arc_radius[edge],
        part.arc_phi[edge],
    )


def wrench_minors(part: Part, c: Candidates, centres_part: np.ndarray) -> np.ndarray:
    """Signed minors ``lambda_k = (-1)^k det(M without column k)`` (SPEC V5).

    Computed in the part frame (a rigid motion maps wrenches by a unimodular
    matrix, so the minors are the same as in the world). centres_part (N, 4, 2)
    -> (N, 4).
    """
    _, _, p, n = peg_contacts(part, c.edge, centres_part, c.radius)
    return contact_minors(p, n, part.centroid)


def contact_minors(points: np.ndarray, normals: np.ndarray, o: np.ndarray) -> np.ndarray:
    """Signed minors of contacts at ``points`` with outward ``normals`` (N, 4, 2) about
    ``o`` (2,) -> (N, 4)."""
    m = -normals
    tau = cross2(points - o, m)
    w = np.stack([m[..., 0], m[..., 1], tau], axis=1)  # (N, 3, 4)
    lam = np.empty(points.shape[:2])
    for k in range(4):
        cols = [q for q in range(4) if q != k]
        lam[:, k] = (-1.0) ** (k + 1) * np.linalg.det(w[:, :, cols])
    return lam


def check(part: Part, kit: Kit, c: Candidates, detail: bool = False) -> np.ndarray:
    """Mask (N,) of candidates that satisfy V1-V8 (with ``detail``: (N, 8) per rule).

    Without ``detail`` the cheap contact rule V2 runs first and the others only on
    its survivors; the answer is the same, only faster.
    """
    if detail or len(c) == 0:
        return _check_all(part, kit, c, detail)
    first = _contact_ok(part, kit, c)
    out = np.zeros(len(c), dtype=bool)
    idx = np.flatnonzero(first)
    if len(idx):
        out[idx] = _check_all(part, kit, c.take(idx), False)
    return out


def _contact_ok(part: Part, kit: Kit, c: Candidates) -> np.ndarray:
    """V2's contact equation and contact parameter only; (N,) bool."""
    tol = part.tol
    cw = peg_centres(kit, c)
    cos, sin = np.cos(c.theta)[:, None], np.sin(c.theta)[:, None]
    cp = unrotate(cw - c.t[:, None, :], cos, sin)
    off, u, _, _ = peg_contacts(part, c.edge, cp, c.radius)
    return (
        (np.abs(off) <= tol.eps).all(1)
        & (u >= tol.u_margin).all(1)
        & (u <= 1 - tol.u_margin).all(1)
    )


def _check_all(part: Part, kit: Kit, c: Candidates, detail: bool) -> np.ndarray:
    tol = part.tol
    eps = tol.eps
    N = len(c)
    rules = np.ones((N, 8), dtype=bool)
    if N == 0:
        return rules if detail else rules[:, 0]
    right = c.right
    cw = peg_centres(kit, c)
    cos, sin = np.cos(c.theta)[:, None], np.sin(c.theta)[:, None]
    cp = unrotate(cw - c.t[:, None, :], cos, sin)  # (N, 4, 2) part frame
    r = c.radius
    off, u, _, n = peg_contacts(part, c.edge, cp, r)  # n: normal at each contact

    # V1: the type and the jaw split are carried by `kind`
    rules[:, 0] = (c.kind == 1) | (c.kind == 2)

    # V2: contact with an accessible edge, strictly inside it; at most two pegs per edge
    # (an arc alike, SPEC 9; a concave arc needs R > r + eps)
    acc = np.asarray(part.accessible, dtype=bool)[c.edge]
    acc &= ~concave_too_narrow(part.arc_radius[c.edge], part.arc_phi[c.edge], r, eps)
    same = (c.edge[:, :, None] == c.edge[:, None, :]).sum(axis=2)
    rules[:, 1] = (
        (np.abs(off) <= eps).all(1)
        & (u >= tol.u_margin).all(1)
        & (u <= 1 - tol.u_margin).all(1)
        & acc.all(1)
        & (same <= 2).all(1)
    )

    # V3: clearance from every edge of every loop, centre outside the material, keep-outs
    clear = disks_clear(
        cp, r, part.edge_a, part.edge_b, eps, part.arc_tuple() if part.has_arcs else None
    )
    for ko in part.keepouts:
        clear &= disks_clear(cp, r, ko, np.roll(ko, -1, axis=0), eps)
    rules[:, 2] = clear

    # V4: distinct holes per jaw, disjoint disks
    ok4 = np.ones(N, dtype=bool)
    for p_, q_ in PAIRS:
        same_jaw = right[:, p_] == right[:, q_]
        same_hole = (c.hole[:, p_] == c.hole[:, q_]).all(axis=1)
        ok4 &= ~(same_jaw & same_hole)
        gap = np.linalg.norm(cw[:, p_] - cw[:, q_], axis=1)
        ok4 &= gap >= r[:, p_] + r[:, q_] - eps
    rules[:, 3] = ok4

    # V5: force closure by the signed minors
    lam = wrench_minors(part, c, cp)
    amax = np.abs(lam).max(axis=1)
    sgn = np.sign(lam[:, 0])
    rules[:, 4] = (
        (np.abs(lam).min(axis=1) > tol.fc_rel * amax)
        & (amax > 0)
        & (np.sign(lam) == sgn[:, None]).all(axis=1)
    )

    # V6: preload: closing the vise presses the part onto the pegs
    lam_pos = lam * sgn[:, None]
    m_wx = -(cos * n[..., 0] - sin * n[..., 1])  # world x of the inward normal
    push = np.where(right, lam_pos * m_wx, 0.0).sum(axis=1)
    rules[:, 5] = push < -tol.preload_rel * lam_pos.sum(axis=1)

    # V7: plates and jaw separation
    big = np.inf
    max_left = np.where(right, -big, cw[..., 0]).max(axis=1)
    min_right = np.where(right, cw[..., 0], big).min(axis=1)
    gap_x = min_right - max_left
    ok7 = gap_x >= kit.sigma_min - eps
    if kit.bounded:
        assert kit.nx is not None and kit.ny is not None
        j = c.hole[..., 1]
        i = c.hole[..., 0]
        ok7 &= (j.max(1) - j.min(1) + 1) <= kit.ny
        w_l = np.where(right, -big, i).max(1) - np.where(right, big, i).min(1) + 1
        w_r = np.where(right, i, -big).max(1) - np.where(right, i, big).min(1) + 1
        ok7 &= (w_l <= kit.nx) & (w_r <= kit.nx)
        ok7 &= gap_x - ((kit.nx - w_l) + (kit.nx - w_r)) * kit.lx <= kit.sigma_max + eps
    rules[:, 6] = ok7

    # V8: Type I with both jaws' contact normals parallel has no determined separation
    par_l = np.abs(cross2(n[:, 0], n[:, 1])) <= tol.parallel
    par_r = np.abs(cross2(n[:, 2], n[:, 3])) <= tol.parallel
    rules[:, 7] = ~((c.kind == 1) & par_l & par_r)

    finite = np.isfinite(c.theta) & np.isfinite(c.t).all(1) & np.isfinite(c.s)
    rules &= finite[:, None]
    return np.asarray(rules if detail else rules.all(axis=1))


def contact_parameters(part: Part, kit: Kit, c: Candidates) -> np.ndarray:
    """Contact parameter ``u`` of each peg on its edge; -> (N, 4)."""
    cw = peg_centres(kit, c)
    cos, sin = np.cos(c.theta)[:, None], np.sin(c.theta)[:, None]
    cp = unrotate(cw - c.t[:, None, :], cos, sin)
    return peg_contacts(part, c.edge, cp, c.radius)[1]
