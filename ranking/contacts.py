"""Contacts of configurations in the part frame, and their scaled wrenches (SPEC 2, 4).

Kernels here are pure: arrays in, arrays out, shapes in the docstrings, validity as
masks. :func:`contacts_from_result` is the one entry point that reads a result
dictionary (SPEC 8, through :func:`formats.spec8.parse_result`); it validates it and
raises :class:`InputError` on bad input. :func:`contacts_of` takes the columnar form.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from enumerator.kernels import cross2, unrotate
from enumerator.keys import Canonical
from enumerator.model import Kit, Part
from enumerator.validity import peg_contacts
from fixvise.errors import InputError
from formats.spec8 import parse_result
from ranking.tolerance import CONTACT_REL, FC_REL, LAMBDA_MIN

N_CONTACTS = 4


@dataclass(frozen=True)
class ContactSet:
    """Four point contacts per configuration, in the part frame.

    ``points`` (N, 4, 2) contact points ``p_k``; ``normals`` (N, 4, 2) unit inward
    normals ``m_k`` (the direction a peg pushes); ``o`` (2,) the reference point;
    ``rho`` the torque scale (SPEC 4); ``theta`` (N,) each configuration's pose angle
    (part frame to vise frame), when known, for metrics that depend on the pose.
    """

    points: np.ndarray
    normals: np.ndarray
    o: np.ndarray
    rho: float
    theta: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.points.ndim != 3 or self.points.shape[1:] != (N_CONTACTS, 2):
            raise ValueError(f"points must be (N, 4, 2), got {self.points.shape}")
        if self.normals.shape != self.points.shape:
            raise ValueError(f"normals must be {self.points.shape}, got {self.normals.shape}")
        if not (self.rho > 0 and math.isfinite(self.rho)):
            raise ValueError(f"rho must be positive and finite, got {self.rho}")
        if self.theta is not None and self.theta.shape != self.points.shape[:1]:
            raise ValueError(f"theta must be ({len(self.points)},), got {self.theta.shape}")

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def take(self, index: np.ndarray | slice) -> ContactSet:
        """The configurations selected by ``index`` (same reference point and scale)."""
        theta = None if self.theta is None else self.theta[index]
        return ContactSet(self.points[index], self.normals[index], self.o, self.rho, theta)

    def wrenches(self) -> np.ndarray:
        """(N, 3, 4) scaled unit wrench matrix ``G`` (see :func:`wrench_matrix`)."""
        return wrench_matrix(self.points, self.normals, self.o, self.rho)


# --------------------------------------------------------------------------- kernels


def wrench_matrix(points: np.ndarray, normals: np.ndarray, o: np.ndarray, rho: float) -> np.ndarray:
    """Scaled unit wrenches ``g_k = (m_x, m_y, ((p_k - o) x m_k) / rho)`` (SPEC 4).

    ``points``, ``normals`` (..., C, 2), ``o`` (2,) -> (..., 3, C).
    """
    torque = cross2(points - o, normals) / rho
    return np.stack([normals[..., 0], normals[..., 1], torque], axis=-2)


def friction_generators(
    points: np.ndarray, normals: np.ndarray, o: np.ndarray, rho: float, mu: float
) -> np.ndarray:
    """Scaled wrenches of the friction cones' edge rays.

    ``points``, ``normals`` (..., 4, 2) -> (..., 3, 8): column ``2k + s`` is the wrench
    of ray ``m_k + (-1)^s mu t_k`` at contact ``k``, ``t_k = (-m_ky, m_kx)``. A
    combination with coefficients ``a >= 0`` has normal component
    ``a_{2k} + a_{2k+1}`` at contact ``k``. With ``mu = 0`` both rays are ``m_k``.
    """
    tangent = np.stack([-normals[..., 1], normals[..., 0]], axis=-1)
    rays = np.stack([normals + mu * tangent, normals - mu * tangent], axis=-2)  # (...,4,2,2)
    shape = (*normals.shape[:-2], 2 * normals.shape[-2], 2)
    rays = rays.reshape(shape)
    pts = np.repeat(points, 2, axis=-2)
    return wrench_matrix(pts, rays, o, rho)


def null_vector(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed minors ``lambda_k = (-1)^k det(G without column k)`` and force closure.

    ``g`` (N, 3, 4) -> ``lam`` (N, 4), ``closure`` (N,) bool. ``G lam = 0``. Force
    closure (SPEC 2 V5, threshold of SPEC 5) holds when all four are non-zero and of
    one sign, and not all round-off (``LAMBDA_MIN``, for the scaled wrenches of SPEC 4);
    there ``lam`` is returned positive and of unit length, elsewhere as is.
    """
    r = np.moveaxis(g, 0, -1)  # (3, 4, N)

    def det3(a: int, b: int, c: int) -> np.ndarray:  # det of columns a, b, c
        cx = r[1, b] * r[2, c] - r[2, b] * r[1, c]
        cy = r[2, b] * r[0, c] - r[0, b] * r[2, c]
        cz = r[0, b] * r[1, c] - r[1, b] * r[0, c]
        return r[0, a] * cx + r[1, a] * cy + r[2, a] * cz

    lam = np.stack([det3(1, 2, 3), -det3(0, 2, 3), det3(0, 1, 3), -det3(0, 1, 2)], axis=-1)
    big = np.abs(lam).max(axis=-1)
    same = np.all(lam > 0, axis=-1) | np.all(lam < 0, axis=-1)
    closure = same & (np.abs(lam).min(axis=-1) > FC_REL * big) & (big > LAMBDA_MIN)
    sign = np.where(lam[:, :1] < 0, -1.0, 1.0)
    norm = np.where(closure, np.linalg.norm(lam, axis=-1), 1.0)
    lam = np.where(closure[:, None], sign * lam / norm[:, None], lam)
    return lam, closure


# --------------------------------------------------------------------------- results


def contacts_from_result(result: Any) -> tuple[ContactSet, Part]:
    """Contacts of every configuration of an enumeration result (SPEC 8).

    Returns the contact set (configurations in the result's order) and the part.
    Raises :class:`InputError` naming the configuration and peg for bad input,
    including pegs that do not touch their edges.
    """
    part, kit, cc = parse_result(result)
    return contacts_of(part, kit, cc), part


def contacts_of(
    part: Part, kit: Kit, cc: Canonical, where: str = "result", ids: Sequence[int] | None = None
) -> ContactSet:
    """:func:`contacts_from_pegs` of configurations ``cc`` (N,) of ``part`` (in the kit's
    units) with ``kit``."""
    pose = np.stack([cc.theta, cc.x, cc.y], axis=-1).reshape(len(cc), 3)
    return contacts_from_pegs(
        part, kit, pose, cc.gap_x, cc.right, cc.hole[..., 0], cc.hole[..., 1], cc.radius,
        cc.edge, where, ids,
    )  # fmt: skip


def contacts_from_pegs(
    part: Part,
    kit: Kit,
    pose: np.ndarray,
    gap_x: np.ndarray,
    right: np.ndarray,
    col: np.ndarray,
    row: np.ndarray,
    radii: np.ndarray,
    edges: np.ndarray,
    where: str = "result",
    ids: Sequence[int] | None = None,
) -> ContactSet:
    """Contacts of configurations given as arrays (a store's columns, say).

    ``pose`` (N, 3) ``theta, x, y``; ``gap_x`` (N,); per peg (N, 4): ``right`` (on the
    right jaw), lattice column ``col`` and row ``row``, ``radii`` and the touched
    ``edges`` of ``part`` (in the kit's units). A peg's centre is
    ``((gap_x if right else 0) + col * lx, row * ly)``. Raises :class:`InputError`
    naming the configuration (``ids[q]``, or its index) and peg when an edge does not
    exist or a peg does not touch its edge.
    """
    n = len(pose)

    def name(q: int) -> str:
        return f"configuration {q if ids is None else ids[q]}"

    edges = np.asarray(edges, dtype=np.intp).reshape(n, N_CONTACTS)
    bad_edge = (edges < 0) | (edges >= part.n_edges)
    if bad_edge.any():
        q, k = (int(v) for v in np.argwhere(bad_edge)[0])
        raise InputError(
            f"{where}: {name(q)}: peg {k}: edge {edges[q, k]} does not exist "
            f"(edges are 0..{part.n_edges - 1})"
        )
    centres = np.empty((n, N_CONTACTS, 2))
    centres[..., 0] = np.where(right, np.asarray(gap_x, dtype=float)[:, None], 0.0) + col * kit.lx
    centres[..., 1] = row * kit.ly
    radii = np.asarray(radii, dtype=float)
    cos, sin = np.cos(pose[:, 0])[:, None], np.sin(pose[:, 0])[:, None]
    local = unrotate(centres - pose[:, None, 1:], cos, sin)
    offset, u, points, outward = peg_contacts(part, edges, local, radii)
    normals = -outward
    slack = CONTACT_REL * part.diameter
    a, b = part.edge_a[edges], part.edge_b[edges]
    arc = part.is_arc[edges]
    chord = np.linalg.norm(b - a, axis=-1)
    arc_len = np.where(arc, part.arc_radius[edges], 0.0) * np.abs(part.arc_phi[edges])
    length = np.where(arc, arc_len, chord)
    bad = (np.abs(offset) > slack) | (u * length < -slack) | ((u - 1) * length > slack)
    if bad.any():
        q, k = (int(v) for v in np.argwhere(bad)[0])
        raise InputError(
            f"{where}: {name(q)}: peg {k} does not touch edge {edges[q, k]} "
            f"(distance off by {offset[q, k]:.3g}, contact parameter {u[q, k]:.6g})"
        )
    theta = np.asarray(pose[:, 0], dtype=float).copy()
    return ContactSet(points, normals, part.centroid.copy(), part.rho, theta)
