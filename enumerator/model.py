"""Parts and kits: parsing, validation and cleaning (SPEC sections 1 and 8).

Everything here is pure: dictionaries in, frozen objects out. Bad input raises
:class:`InputError` whose message names the part or kit, the loop and the vertex or
edge at fault; nothing is returned half-built.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LinearRing, Polygon

from enumerator.arcs import (
    antipodal_on_both,
    bulge_arcs,
    densify,
    farthest_on_arcs,
    segment_area_moment,
)
from enumerator.tolerance import (
    ARC_APPROX_REL,
    COLLINEAR,
    COORD_MAX,
    FLOAT_REL,
    LENGTH_REL,
    QUANTUM_SLACK,
    Tolerance,
)
from fixvise.errors import InputError

UNITS = ("mm", "in")
MM_PER_UNIT = {"mm": 1.0, "in": 25.4}
# radii carry at most 6 decimals (SPEC 3): layout keys store R = round(r * 10^6)
RADIUS_SCALE = 1_000_000
RADIUS_QUANTUM = 1 / RADIUS_SCALE
# Kit sizes beyond any workshop's, refused before any work grows with them: the
# enumeration grows as radii^4, plate pictures and placements as nx and ny.
MAX_RADII = 64
MAX_PLATE_HOLES = 1000  # per side (nx, ny)


def check_fields(data: dict, known: Iterable[str], where: str) -> None:
    """Refuse fields outside ``known``, suggesting the nearest known name for each."""
    known = sorted(known)
    unknown = sorted(set(data) - set(known))
    if not unknown:
        return
    named = []
    for name in unknown:
        close = difflib.get_close_matches(str(name), known, n=1, cutoff=0.7)
        named.append(f"{name} (did you mean {close[0]!r}?)" if close else str(name))
    raise InputError(
        f"{where}: unknown field(s) {', '.join(named)}; known fields: {', '.join(known)}"
    )


# --------------------------------------------------------------------------- kits


@dataclass(frozen=True)
class Kit:
    """A fixture kit (SPEC 1.2) with its defaults filled in."""

    units: str
    lx: float
    ly: float
    radii: tuple[float, ...]
    nx: int | None = None
    ny: int | None = None
    sigma_min: float = 0.0
    sigma_max: float = math.inf

    @property
    def bounded(self) -> bool:
        return self.nx is not None

    def to_dict(self) -> dict[str, Any]:
        """The kit in its JSON form, defaults filled (an infinite sigma_max is null)."""
        return {
            "units": self.units,
            "lx": self.lx,
            "ly": self.ly,
            "radii": list(self.radii),
            "nx": self.nx,
            "ny": self.ny,
            "sigma_min": self.sigma_min,
            "sigma_max": None if math.isinf(self.sigma_max) else self.sigma_max,
        }


def finite_number(value: Any, what: str) -> float:
    """``value`` as a finite float; otherwise :class:`InputError` naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{what} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{what} must be finite, got {value!r}")
    return x


def _count(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value):
        raise InputError(f"{what} must be a whole number, got {value!r}")
    if int(value) < 1:
        raise InputError(f"{what} must be at least 1, got {value!r}")
    return int(value)


def parse_kit(data: Any, where: str = "kit") -> Kit:
    """Validate a kit in the JSON form of SPEC 8 and fill its defaults."""
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a JSON object, got {type(data).__name__}")
    check_fields(
        data, ("units", "lx", "ly", "radii", "nx", "ny", "sigma_min", "sigma_max", "name"), where
    )
    units = data.get("units", "mm")
    if units not in UNITS:
        raise InputError(f"{where}: units must be 'mm' or 'in', got {units!r}")
    spacing = {}
    for name in ("lx", "ly"):
        if name not in data:
            raise InputError(f"{where}: missing hole spacing {name}")
        v = finite_number(data[name], f"{where}: {name}")
        if v <= 0:
            raise InputError(f"{where}: hole spacing {name} must be positive, got {v:g}")
        spacing[name] = v
    radii_in = data.get("radii")
    if not isinstance(radii_in, list) or not radii_in:
        raise InputError(f"{where}: radii must be a non-empty list of positive numbers")
    if len(radii_in) > MAX_RADII:
        raise InputError(
            f"{where}: radii has {len(radii_in)} entries; a kit has at most {MAX_RADII} peg radii"
        )
    radii: list[float] = []
    for k, r in enumerate(radii_in):
        v = finite_number(r, f"{where}: radii[{k}]")
        if v <= 0:
            raise InputError(f"{where}: radii[{k}] must be positive, got {v:g}")
        if abs(v / RADIUS_QUANTUM - round(v / RADIUS_QUANTUM)) > QUANTUM_SLACK:
            raise InputError(f"{where}: radii[{k}] = {v!r} has more than 6 decimals")
        if all(round(v / RADIUS_QUANTUM) != round(q / RADIUS_QUANTUM) for q in radii):
            radii.append(v)
    nx, ny = data.get("nx"), data.get("ny")
    if (nx is None) != (ny is None):
        raise InputError(f"{where}: nx and ny are given together or not at all")
    if nx is not None:
        nx = _count(nx, f"{where}: nx")
        ny = _count(ny, f"{where}: ny")
        for name, v in (("nx", nx), ("ny", ny)):
            if v > MAX_PLATE_HOLES:
                raise InputError(
                    f"{where}: {name} = {v} holes; a plate has at most {MAX_PLATE_HOLES} "
                    "holes per side (omit nx and ny for unbounded plates)"
                )
    lx = spacing["lx"]
    smin_in = data.get("sigma_min")
    sigma_min = lx if smin_in is None else finite_number(smin_in, f"{where}: sigma_min")
    if sigma_min < 0:
        raise InputError(f"{where}: sigma_min must not be negative, got {sigma_min:g}")
    smax_in = data.get("sigma_max")
    sigma_max = math.inf if smax_in is None else finite_number(smax_in, f"{where}: sigma_max")
    if sigma_max < sigma_min + lx:
        raise InputError(
            f"{where}: sigma_max ({sigma_max:g}) must be at least sigma_min + lx "
            f"({sigma_min:g} + {lx:g})"
        )
    return Kit(
        units=units,
        lx=lx,
        ly=spacing["ly"],
        radii=tuple(radii),
        nx=nx,
        ny=ny,
        sigma_min=sigma_min,
        sigma_max=sigma_max,
    )


# --------------------------------------------------------------------------- parts


@dataclass(frozen=True)
class Part:
    """A cleaned, validated part (SPEC 1.1), in the length unit ``units``.

    ``loops[0]`` is the outer loop (counter-clockwise), the others are holes
    (clockwise); cleaned edge ``k`` of the part runs from vertex k to k+1 of its
    loop, outer edges first. ``edge_map[k]`` lists the input edges it covers.
    ``bulges[k]`` (one array per loop, empty for a polygon) gives each edge's bulge
    (SPEC 9): a non-zero bulge makes the edge an exact circular arc.
    """

    name: str
    units: str
    loops: tuple[np.ndarray, ...]
    edge_map: tuple[tuple[int, ...], ...]
    accessible: tuple[bool, ...]
    keepouts: tuple[np.ndarray, ...] = ()
    input_edge_count: int = 0
    meta: dict[str, Any] = field(default_factory=dict, compare=False)
    bulges: tuple[np.ndarray, ...] = ()

    # ---- derived geometry, computed once --------------------------------------

    @cached_property
    def edge_a(self) -> np.ndarray:
        """(E, 2) start points of the cleaned edges."""
        return np.concatenate([lp for lp in self.loops])

    @cached_property
    def edge_b(self) -> np.ndarray:
        """(E, 2) end points of the cleaned edges."""
        return np.concatenate([np.roll(lp, -1, axis=0) for lp in self.loops])

    @cached_property
    def edge_bulge(self) -> np.ndarray:
        """(E,) bulge of each cleaned edge (0 for a straight edge)."""
        if not self.bulges:
            return np.zeros(self.n_edges)
        return np.concatenate([np.asarray(b, dtype=float) for b in self.bulges])

    @cached_property
    def is_arc(self) -> np.ndarray:
        """(E,) bool: the edge is an exact circular arc."""
        return self.edge_bulge != 0

    @property
    def has_arcs(self) -> bool:
        return bool(self.is_arc.any())

    @cached_property
    def _arc_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return bulge_arcs(self.edge_a, self.edge_b, self.edge_bulge)

    @property
    def arc_centre(self) -> np.ndarray:
        """(E, 2) arc centres (NaN for straight edges)."""
        return self._arc_geometry[0]

    @property
    def arc_radius(self) -> np.ndarray:
        """(E,) arc radii (inf for straight edges)."""
        return self._arc_geometry[1]

    @property
    def arc_phi(self) -> np.ndarray:
        """(E,) signed included angles (0 for straight edges); ``sign`` is the sense s."""
        return self._arc_geometry[2]

    def arc_tuple(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(phi, centre, radius, mid point) per edge, for :func:`kernels.disks_clear`."""
        from enumerator.arcs import arc_midpoints

        mid = arc_midpoints(self.edge_a, self.edge_b, self.edge_bulge)
        return self.arc_phi, self.arc_centre, self.arc_radius, mid

    def dense_loops(self, sagitta: float | None = None) -> list[np.ndarray]:
        """Each loop as a polygon whose chords lie within ``sagitta`` of the arcs
        (default ``ARC_APPROX_REL * eps``); vertices kept exactly."""
        sag = ARC_APPROX_REL * self.tol.eps if sagitta is None else sagitta
        out, first = [], 0
        for lp in self.loops:
            m = len(lp)
            bl = self.edge_bulge[first : first + m]
            first += m
            if not bl.any():
                out.append(lp)
                continue
            pts, _ = densify(lp, np.roll(lp, -1, axis=0), bl, sag)
            out.append(pts)
        return out

    @cached_property
    def edge_normal(self) -> np.ndarray:
        """(E, 2) unit outward normals ``(d_y, -d_x) / |d|`` (of the chord for an arc;
        contacts on arcs take theirs from :func:`enumerator.arcs.contact_frames`)."""
        d = self.edge_b - self.edge_a
        n = np.stack([d[:, 1], -d[:, 0]], axis=1)
        return n / np.linalg.norm(n, axis=1)[:, None]

    @cached_property
    def edge_loop(self) -> np.ndarray:
        """(E,) index of the loop that carries each edge."""
        return np.concatenate([np.full(len(lp), k) for k, lp in enumerate(self.loops)])

    @property
    def n_edges(self) -> int:
        return int(sum(len(lp) for lp in self.loops))

    @cached_property
    def polygon(self) -> Polygon:
        """The material as a polygon (arcs within ``ARC_APPROX_REL * eps``, SPEC 9)."""
        loops = self.dense_loops() if self.has_arcs else list(self.loops)
        return Polygon(loops[0], loops[1:])

    @cached_property
    def centroid(self) -> np.ndarray:
        """(2,) area centroid of the material: the reference point ``o``.

        Exact with arcs: the polygon's moments plus each arc's circular segment's.
        """
        if not self.has_arcs:
            c = self.polygon.centroid
            return np.array([c.x, c.y])
        a, b = self.edge_a, self.edge_b
        cr = a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]
        area = 0.5 * cr.sum()
        moment = (cr[:, None] * (a + b)).sum(axis=0) / 6.0
        seg_a, seg_m = segment_area_moment(a, b, self.edge_bulge)
        return (moment + seg_m.sum(axis=0)) / (area + seg_a.sum())

    @cached_property
    def vertices(self) -> np.ndarray:
        return self.edge_a

    def _arcs(self) -> tuple[np.ndarray, ...]:
        k = np.flatnonzero(self.is_arc)
        return self.arc_centre[k], self.arc_radius[k], self.edge_a[k], self.arc_phi[k]

    @cached_property
    def diameter(self) -> float:
        """``D``: the largest distance between two boundary points (SPEC 9: arcs too).

        The farthest pair of boundary points is two vertices, a vertex and an arc's
        farthest point from it, or two arc points on the line through both centres.
        """
        v = self.vertices
        d = _diameter(v)
        if not self.has_arcs:
            return d
        c, r, s, phi = self._arcs()
        d = max(d, float(farthest_on_arcs(v, c, r, s, phi).max()))
        return max(d, float(antipodal_on_both(c, r, s, phi).max()))

    @cached_property
    def rho(self) -> float:
        """Torque scale: the largest distance from ``o`` to a boundary point (SPEC 4, 9)."""
        o = self.centroid
        d = float(np.linalg.norm(self.vertices - o, axis=1).max())
        if self.has_arcs:
            c, r, s, phi = self._arcs()
            d = max(d, float(farthest_on_arcs(o[None], c, r, s, phi).max()))
        return d

    @cached_property
    def tol(self) -> Tolerance:
        return Tolerance(self.diameter)

    @cached_property
    def accessible_edges(self) -> np.ndarray:
        return np.flatnonzero(np.asarray(self.accessible, dtype=bool))

    def scaled(self, factor: float, units: str) -> Part:
        """The same part with every length multiplied by ``factor``."""
        return Part(
            name=self.name,
            units=units,
            loops=tuple(lp * factor for lp in self.loops),
            edge_map=self.edge_map,
            accessible=self.accessible,
            keepouts=tuple(k * factor for k in self.keepouts),
            input_edge_count=self.input_edge_count,
            meta=dict(self.meta),
            bulges=self.bulges,
        )

    def in_units(self, units: str) -> Part:
        """The part converted to ``units`` (SPEC 1.2: planning is in the kit's units)."""
        if units == self.units:
            return self
        return self.scaled(MM_PER_UNIT[self.units] / MM_PER_UNIT[units], units)

    def to_dict(self) -> dict[str, Any]:
        """The cleaned part in the part format of SPEC 8."""
        loops = [lp.tolist() for lp in self.loops]
        if self.has_arcs:  # SPEC 9: results carry bulges in geometry
            for lp, bl in zip(loops, self.bulges, strict=True):
                for v, b in zip(lp, bl, strict=True):
                    if b != 0:
                        v.append(float(b))
        return {
            "name": self.name,
            "units": self.units,
            "outer": loops[0],
            "holes": loops[1:],
            "accessible": [int(k) for k in self.accessible_edges],
            "keepout": [k.tolist() for k in self.keepouts],
        }


def _loop_name(k: int) -> str:
    return "outer loop" if k == 0 else f"hole {k - 1}"


def _coords(raw: Any, where: str, bulges: bool = True) -> np.ndarray:
    """(n, 3) vertices ``x, y, bulge`` (bulge 0 when absent); ``bulges=False`` allows
    only ``[x, y]`` (keep-out zones are polygons)."""
    if not isinstance(raw, list):
        raise InputError(f"{where}: expected a list of [x, y] vertices")
    out = np.zeros((len(raw), 3))
    sizes = (2, 3) if bulges else (2,)
    for k, v in enumerate(raw):
        if (
            not isinstance(v, list | tuple)
            or len(v) not in sizes
            or any(isinstance(c, bool) or not isinstance(c, int | float) for c in v)
        ):
            form = " (or [x, y, bulge])" if bulges else ""
            raise InputError(f"{where}: vertex {k} must be [x, y] numbers{form}, got {v!r}")
        if not all(math.isfinite(float(c)) for c in v[:2]):
            raise InputError(f"{where}: vertex {k} has a non-finite coordinate {list(v)!r}")
        if len(v) == 3 and not math.isfinite(float(v[2])):
            raise InputError(f"{where}: input edge {k} has a non-finite bulge {v[2]!r}")
        out[k, : len(v)] = [float(c) for c in v]
    return out


def _signed_area(p: np.ndarray, bulge: np.ndarray | None = None) -> float:
    """Exact signed area of a loop: the shoelace sum plus each arc's segment (SPEC 9)."""
    q = np.roll(p, -1, axis=0)
    area = 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))
    if bulge is not None and np.any(bulge != 0):
        area += float(segment_area_moment(p, q, bulge)[0].sum())
    return area


def _clean_loop(
    pts: np.ndarray, first_edge: int, eps: float, where: str, want_ccw: bool
) -> tuple[np.ndarray, list[tuple[int, ...]], np.ndarray]:
    """Clean one loop in SPEC 1.1 / 9 order; return vertices, per-edge input edges and
    per-edge bulges. ``pts`` is (n, 2) or (n, 3) with the bulge of the edge leaving
    each vertex."""
    n = len(pts)
    bl_in = pts[:, 2] if pts.shape[1] > 2 else np.zeros(n)
    pts = pts[:, :2]
    if n < 3 and not (n == 2 and bl_in.any()):
        raise InputError(f"{where}: needs at least 3 vertices, got {n} (2 if one edge is an arc)")
    # [input vertex index, input edges covered by the edge leaving it, its bulge]
    verts: list[list[Any]] = [[0, [first_edge], bl_in[0]]]
    for k in range(1, n):
        if np.linalg.norm(pts[k] - pts[verts[-1][0]]) <= eps:
            # the zero-length edge and its bulge go; the edge leaving k carries on
            verts[-1][1].append(first_edge + k)
            verts[-1][2] = bl_in[k]
        else:
            verts.append([k, [first_edge + k], bl_in[k]])
    # the closing duplicate: a last vertex equal to the first (its edge has zero length)
    while len(verts) > 1 and np.linalg.norm(pts[verts[-1][0]] - pts[verts[0][0]]) <= eps:
        _, edges, _ = verts.pop()
        verts[-1][1].extend(edges)
    arcs = any(v[2] != 0 for v in verts)
    if len(verts) < 3 and not (len(verts) == 2 and arcs):
        raise InputError(f"{where}: fewer than 3 distinct vertices (2 with an arc)")
    kept = pts[[v[0] for v in verts]]
    kept_b = np.array([v[2] for v in verts])
    if (
        not arcs
        and abs(_signed_area(kept)) <= (LENGTH_REL * _span(pts)) ** 2
        and _collinear(kept, eps)
    ):
        raise InputError(f"{where}: zero area (its vertices are collinear)")
    changed = True
    while changed and len(verts) >= 3:
        changed = False
        for pos in range(len(verts)):
            m = len(verts)
            if verts[pos - 1][2] != 0 or verts[pos][2] != 0:
                continue  # SPEC 9: collinear merging joins two straight edges only
            prev_v = pts[verts[pos - 1][0]]
            here = pts[verts[pos][0]]
            nxt = pts[verts[(pos + 1) % m][0]]
            d1, d2 = here - prev_v, nxt - here
            cross = d1[0] * d2[1] - d1[1] * d2[0]
            if abs(cross) <= COLLINEAR * np.linalg.norm(d1) * np.linalg.norm(d2) and (
                float(np.dot(d1, d2)) > 0
            ):
                _, edges, _ = verts.pop(pos)
                verts[pos - 1][1].extend(edges)
                changed = True
                break
    if len(verts) < 3 and not (len(verts) == 2 and arcs):
        raise InputError(f"{where}: fewer than 3 distinct vertices after merging collinear edges")
    out = pts[[v[0] for v in verts]]
    emap = [tuple(sorted(e)) for _, e, _ in verts]
    bul = np.array([v[2] for v in verts], dtype=float)
    area = _signed_area(out, bul)
    if arcs and abs(area) <= (LENGTH_REL * _span(pts)) ** 2:
        raise InputError(f"{where}: zero area")
    del kept, kept_b
    if (area > 0) != want_ccw:
        m = len(verts)
        order = [0, *range(m - 1, 0, -1)]
        out = out[order]
        # new edge k runs from new vertex k to k+1: old edge (m - k - 1) reversed,
        # so it carries that edge's negated bulge
        emap = [emap[m - k - 1] for k in range(m)]
        bul = np.array([-bul[m - k - 1] for k in range(m)], dtype=float)
    return out, emap, bul


def _collinear(pts: np.ndarray, eps: float) -> bool:
    far = np.linalg.norm(pts - pts[0], axis=1).argmax()
    d = pts[far] - pts[0]
    length = float(np.linalg.norm(d))
    if length <= eps:
        return True
    off = np.abs(d[0] * (pts[:, 1] - pts[0, 1]) - d[1] * (pts[:, 0] - pts[0, 0])) / length
    return bool(off.max() <= eps)


_PAIR_BLOCK = 1 << 20  # vertex pairs at a time (about 16 MB of differences)


def _diameter(pts: np.ndarray) -> float:
    """Largest distance between two points (over the convex hull's vertices)."""
    hull = shapely.MultiPoint(pts).convex_hull
    h = np.asarray(shapely.get_coordinates(hull))
    if len(h) < 2:
        return 0.0
    # pairs in blocks: memory stays bounded on parts with many vertices (fine arcs)
    best = 0.0
    rows = max(1, _PAIR_BLOCK // len(h))
    for k in range(0, len(h), rows):
        d2 = ((h[k : k + rows, None, :] - h[None, :, :]) ** 2).sum(-1)
        best = max(best, float(d2.max()))
    return math.sqrt(best)


def _span(pts: np.ndarray) -> float:
    return float(np.max(np.ptp(pts, axis=0))) if len(pts) else 0.0


def _edge_label(emap: list[tuple[int, ...]], k: int) -> str:
    edges = ",".join(str(e) for e in emap[k])
    return f"input edge {edges}"


def _find_crossing(pts: np.ndarray) -> tuple[int, int, tuple[float, float]] | None:
    """First pair of non-adjacent edges of a closed loop that touch or cross."""
    m = len(pts)
    segs = [shapely.LineString([pts[k], pts[(k + 1) % m]]) for k in range(m)]
    for a in range(m):
        for b in range(a + 1, m):
            adjacent = b == a + 1 or (a == 0 and b == m - 1)
            inter = segs[a].intersection(segs[b])
            if inter.is_empty:
                continue
            if adjacent and inter.geom_type == "Point":
                continue  # the shared vertex
            p = inter.representative_point()
            return a, b, (p.x, p.y)
    return None


def _check_simple(
    pts: np.ndarray, emap: list[tuple[int, ...]], where: str, bulge: np.ndarray, sagitta: float
) -> None:
    """Loops must be simple; with arcs judged on chords within ``sagitta`` of them."""
    if not bulge.any():
        if LinearRing(pts).is_simple:
            return
        hit = _find_crossing(pts)
        if hit is None:  # pragma: no cover - shapely and the pairwise check disagree
            raise InputError(f"{where}: self-intersection")
        a, b, (x, y) = hit
    else:
        dense, owner = densify(pts, np.roll(pts, -1, axis=0), bulge, sagitta)
        if LinearRing(dense).is_simple:
            return
        m = len(dense)
        segs = shapely.linestrings(np.stack([dense, np.roll(dense, -1, axis=0)], axis=1))
        left, right = shapely.STRtree(segs).query(segs, predicate="intersects")
        gap = np.abs(left - right)
        keep = (left < right) & (gap != 1) & (gap != m - 1)
        if not keep.any():  # pragma: no cover - shapely's two answers disagree
            raise InputError(f"{where}: self-intersection")
        i, j = int(left[keep][0]), int(right[keep][0])
        p = shapely.intersection(segs[i], segs[j]).representative_point()
        a, b, (x, y) = int(owner[i]), int(owner[j]), (p.x, p.y)
        if a == b:
            raise InputError(f"{where}: {_edge_label(emap, a)} is an arc that crosses itself")
    raise InputError(
        f"{where}: self-intersection: {_edge_label(emap, a)} meets "
        f"{_edge_label(emap, b)} at ({x:.6g}, {y:.6g})"
    )


def _check_magnitude(loops: Sequence[np.ndarray], where: str) -> None:
    for k, lp in enumerate(loops):
        big = np.flatnonzero((np.abs(lp) > COORD_MAX).any(axis=1))
        if len(big):
            x, y = lp[big[0]]
            raise InputError(
                f"{where}: {_loop_name(k)}: vertex {big[0]} ({x:.6g}, {y:.6g}): coordinates "
                f"too large for the tolerance model (at most {COORD_MAX:g} in size)"
            )


def build_part(
    name: str,
    units: str,
    outer: np.ndarray,
    holes: Sequence[np.ndarray] = (),
    accessible: Iterable[int] | None = None,
    keepouts: Sequence[np.ndarray] = (),
    arc_edges: Iterable[int] = (),
    meta: dict[str, Any] | None = None,
) -> Part:
    """Validate and clean a part given as coordinate arrays (SPEC 1.1, 9).

    Loops are (n, 2) or (n, 3) arrays; a third column is the bulge of the edge leaving
    each vertex (SPEC 9: exact arcs, accessible by default like straight outer edges).
    ``accessible`` refers to input edges (outer edges first, then each hole's);
    ``None`` means every outer edge except those in ``arc_edges`` (chords standing in
    for curves, e.g. polygonised splines: inaccessible unless named).
    """
    where = f"part {name!r}"
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        raise InputError(f"{where}: the name must not contain control characters")
    if units not in UNITS:
        raise InputError(f"{where}: units must be 'mm' or 'in', got {units!r}")
    raw_loops = [np.asarray(outer, dtype=float), *(np.asarray(h, dtype=float) for h in holes)]
    for k, lp in enumerate(raw_loops):
        if lp.ndim != 2 or lp.shape[1] not in (2, 3):
            raise InputError(f"{where}: {_loop_name(k)} must be a list of [x, y] vertices")
        bad = np.flatnonzero(~np.isfinite(lp[:, :2]).all(axis=1))
        if len(bad):
            raise InputError(f"{where}: {_loop_name(k)}: vertex {bad[0]} is not finite")
        if lp.shape[1] == 3:
            bad = np.flatnonzero(~np.isfinite(lp[:, 2]))
            if len(bad):
                raise InputError(
                    f"{where}: {_loop_name(k)}: input edge {bad[0]} has a non-finite bulge"
                )
    xy_loops = [lp[:, :2] for lp in raw_loops]
    all_pts = np.concatenate(xy_loops)
    _check_magnitude(xy_loops, where)
    eps = LENGTH_REL * _diameter(all_pts)
    far = float(np.abs(all_pts).max()) if all_pts.size else 0.0
    if far * FLOAT_REL > eps > 0:
        raise InputError(
            f"{where}: coordinates too large for the tolerance model: the part is "
            f"{eps / LENGTH_REL:.6g} across but lies {far:.6g} from the origin, where "
            f"coordinates cannot resolve its tolerance of {eps:.3g}; move it nearer the origin"
        )
    # SPEC 9: simplicity and containment on chords within this of the exact arcs
    sagitta = ARC_APPROX_REL * eps
    loops: list[np.ndarray] = []
    bulges: list[np.ndarray] = []
    dense: list[np.ndarray] = []
    edge_map: list[tuple[int, ...]] = []
    first = 0
    for k, lp in enumerate(raw_loops):
        lw = f"{where}: {_loop_name(k)}"
        cleaned, emap, bul = _clean_loop(lp, first, eps, lw, want_ccw=(k == 0))
        _check_simple(cleaned, emap, lw, bul, sagitta)
        loops.append(cleaned)
        bulges.append(bul)
        dense.append(
            densify(cleaned, np.roll(cleaned, -1, axis=0), bul, sagitta)[0]
            if bul.any()
            else cleaned
        )
        edge_map.extend(emap)
        first += len(lp)
    n_input = first
    outer_poly = Polygon(dense[0])
    shapely.prepare(outer_poly.exterior)
    hole_polys = [Polygon(h) for h in dense[1:]]
    for hp in hole_polys:
        shapely.prepare(hp)
    for k, hp in enumerate(hole_polys):
        lw = f"{where}: hole {k}"
        if not outer_poly.contains(hp) or shapely.dwithin(outer_poly.exterior, hp.exterior, eps):
            raw = raw_loops[k + 1]
            outside = [v for v in range(len(raw)) if not outer_poly.contains(shapely.Point(raw[v]))]
            if outside:
                v = outside[0]
                raise InputError(
                    f"{lw}: vertex {v} ({raw[v][0]:.6g}, {raw[v][1]:.6g}) is not strictly "
                    "inside the outer loop"
                )
            raise InputError(f"{lw}: crosses or touches the outer loop")
        for q in range(k):
            if shapely.dwithin(hp, hole_polys[q], eps):
                # shared boundary points only: touching; a common area: overlapping
                kind = "overlaps" if hp.intersection(hole_polys[q]).area > 0 else "touches"
                if hp.contains(hole_polys[q]) or hole_polys[q].contains(hp):
                    kind = "is nested with"
                raise InputError(f"{lw}: {kind} hole {q}")
    poly = Polygon(dense[0], dense[1:])
    if not poly.is_valid:  # pragma: no cover - the checks above are meant to catch all
        raise InputError(f"{where}: invalid polygon: {shapely.is_valid_reason(poly)}")
    # accessibility, in input edges
    arcs = set(int(e) for e in arc_edges)
    if accessible is None:
        acc_in = set(range(len(raw_loops[0]))) - arcs
    else:
        acc_in = set()
        for e in accessible:
            if isinstance(e, bool) or not isinstance(e, int | np.integer):
                raise InputError(f"{where}: accessible edge {e!r} is not an edge index")
            if not 0 <= int(e) < n_input:
                raise InputError(
                    f"{where}: accessible edge {e} does not exist "
                    f"(input edges are 0..{n_input - 1})"
                )
            acc_in.add(int(e))
    acc = tuple(all(e in acc_in for e in covered) for covered in edge_map)
    kos: list[np.ndarray] = []
    for k, ko in enumerate(keepouts):
        kw = f"{where}: keepout {k}"
        ko = np.asarray(ko, dtype=float)
        if ko.ndim != 2 or ko.shape[1] != 2:
            raise InputError(f"{kw}: must be a list of [x, y] vertices")
        bad = np.flatnonzero(~np.isfinite(ko).all(axis=1))
        if len(bad):
            raise InputError(f"{kw}: vertex {bad[0]} is not finite")
        cleaned, emap, bul = _clean_loop(ko, 0, eps, kw, want_ccw=True)
        _check_simple(cleaned, emap, kw, bul, sagitta)
        kos.append(cleaned)
    return Part(
        name=name,
        units=units,
        loops=tuple(loops),
        edge_map=tuple(edge_map),
        accessible=acc,
        keepouts=tuple(kos),
        input_edge_count=n_input,
        meta=dict(meta or {}),
        bulges=tuple(bulges) if any(b.any() for b in bulges) else (),
    )


def parse_part(data: Any, where: str = "part") -> Part:
    """Validate a part in the JSON form of SPEC 8 and clean it."""
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a JSON object, got {type(data).__name__}")
    check_fields(data, ("name", "units", "outer", "holes", "accessible", "keepout"), where)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"{where}: 'name' must be a non-empty string")
    where = f"part {name!r}"
    if "outer" not in data:
        raise InputError(f"{where}: missing 'outer'")
    outer = _coords(data["outer"], f"{where}: outer loop")
    holes_raw = data.get("holes") or []
    if not isinstance(holes_raw, list):
        raise InputError(f"{where}: 'holes' must be a list of loops")
    holes = [_coords(h, f"{where}: hole {k}") for k, h in enumerate(holes_raw)]
    acc = data.get("accessible")
    if acc is not None and not isinstance(acc, list):
        raise InputError(f"{where}: 'accessible' must be a list of edge indices or null")
    ko_raw = data.get("keepout") or []
    if not isinstance(ko_raw, list):
        raise InputError(f"{where}: 'keepout' must be a list of polygons")
    kos = [_coords(k, f"{where}: keepout {i}", bulges=False)[:, :2] for i, k in enumerate(ko_raw)]
    return build_part(name, data.get("units", "mm"), outer, holes, accessible=acc, keepouts=kos)
