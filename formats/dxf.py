"""DXF profiles to parts (issue 7, SPEC 1.1), with ezdxf.

- The outline is the closed LWPOLYLINE or POLYLINE on the profile layer (default
  ``PROFILE``; several: the largest). A file without that layer uses its largest
  closed loop.
- Closed entities strictly inside the outline, on any layer (CIRCLE, closed
  LWPOLYLINE/POLYLINE), are holes; closed entities outside it are ignored (title
  blocks, other views); one that crosses it rejects the part.
- Arcs are exact (SPEC 9): polyline bulges, ARC entities and CIRCLE entities (two
  half circles) become edges with bulges, accessible by default like straight
  outline edges. Outlines and holes drawn as separate LINE and ARC entities (open
  polylines too) are chained into loops when their end points meet within
  ``join_tol_mm`` (default 1e-3 mm, converted to the file's units), per layer.
- Splines and ellipses stay polygons whose chords deviate from the curve by at most
  the chord tolerance (a length in mm, converted to the file's units); their chords
  are passed to :func:`enumerator.model.build_part` as ``arc_edges``: not accessible
  unless named (SPEC 1.1). ``part.meta["polygonised"]`` names each such entity.
- Accessible edges named by a manifest are the outline's DXF segments: segment ``k``
  runs from polyline vertex ``k`` to ``k + 1`` (in a chain: its k-th entity); a named
  polygonised segment makes all of its chords accessible.
  ``part.meta["dxf_segments"]`` maps segments to input edges.
- Damaged files are read again with ezdxf's recover mode; what it could not repair
  rejects the part.
- Units: ``$INSUNITS`` (1 inches, 4 millimetres; 0 or absent: not given) and the
  manifest's units must agree when both are given; either alone decides; neither
  rejects the part.

Every error is an :class:`~fixvise.errors.InputError` that starts with the file.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import ezdxf
import numpy as np
from ezdxf import recover
from shapely.geometry import Polygon

from enumerator.arcs import densify
from enumerator.model import MM_PER_UNIT, Part, build_part
from enumerator.tolerance import DXF_CHORD_MM, DXF_CLOSE_REL, DXF_JOIN_MM
from fixvise.errors import InputError
from formats import PROFILE_LAYER

INSUNITS = {1: "in", 4: "mm"}
INSUNITS_NAMES = {
    0: "unitless",
    1: "inches",
    2: "feet",
    3: "miles",
    4: "millimeters",
    5: "centimeters",
    6: "meters",
    7: "kilometers",
    8: "microinches",
    9: "mils",
    10: "yards",
    11: "angstroms",
    12: "nanometers",
    13: "microns",
    14: "decimeters",
}


@dataclass
class Loop:
    """A closed loop: vertices with the bulge of the edge leaving each (exact arcs),
    which edges are chords of a polygonised curve, per-segment edges."""

    entity: str  # e.g. "LWPOLYLINE #2F on layer PROFILE"
    layer: str
    points: np.ndarray  # (n, 2)
    arc: list[bool]  # per edge: a chord of a polygonised spline or ellipse
    segments: list[list[int]]  # per source segment: its edges
    bulges: np.ndarray | None = None  # (n,) per edge; None: all straight
    sagitta: float = 0.0  # arcs within this of the chords of ``polygon``
    polygonised: tuple[str, ...] = ()  # splines and ellipses made chords

    def bulge(self) -> np.ndarray:
        return np.zeros(len(self.points)) if self.bulges is None else self.bulges

    def vertices(self) -> np.ndarray:
        """(n, 3) x, y, bulge for :func:`enumerator.model.build_part`."""
        return np.column_stack([self.points, self.bulge()])

    @property
    def polygon(self) -> Polygon:
        b = self.bulge()
        if not b.any():
            return Polygon(self.points)
        pts, _ = densify(self.points, np.roll(self.points, -1, axis=0), b, self.sagitta)
        return Polygon(pts)

    @property
    def area(self) -> float:
        return float(abs(self.polygon.area))


def _label(e: Any) -> str:
    return f"{e.dxftype()} #{e.dxf.handle} on layer {e.dxf.layer}"


def _polyline_vertices(e: Any) -> tuple[list[tuple[float, float, float]], bool]:
    """(x, y, bulge) in the entity's OCS and its closed flag (LWPOLYLINE or 2D POLYLINE)."""
    if e.dxftype() == "LWPOLYLINE":
        pts = [(float(x), float(y), float(b)) for x, y, b in e.get_points("xyb")]
        return pts, bool(e.closed)
    pts = []
    for v in e.vertices:
        loc = v.dxf.location
        pts.append((float(loc[0]), float(loc[1]), float(v.dxf.get("bulge", 0.0))))
    return pts, bool(e.is_closed)


def _to_wcs(e: Any, pts: np.ndarray) -> np.ndarray:
    extrusion = e.dxf.get("extrusion", (0.0, 0.0, 1.0))
    if tuple(round(float(c), 12) for c in extrusion) == (0.0, 0.0, 1.0):
        return pts
    ocs = e.ocs()
    elevation = float(e.dxf.get("elevation", 0.0)) if e.dxftype() == "LWPOLYLINE" else 0.0
    out = ocs.points_to_wcs([(float(x), float(y), elevation) for x, y in pts])
    return np.array([[p.x, p.y] for p in out])


def _polyline_loop(e: Any, tol: float, where: str) -> Loop | str:
    """The polygon of a polyline, or why it is not a closed loop."""
    verts, closed = _polyline_vertices(e)
    if len(verts) < 2:
        return f"{_label(e)} has {len(verts)} vertex(es)"
    xy = np.array([(x, y) for x, y, _ in verts])
    size = float(np.ptp(xy, axis=0).max()) or 1.0
    if not closed:
        if len(verts) >= 4 and float(np.hypot(*(xy[0] - xy[-1]))) <= DXF_CLOSE_REL * size:
            verts = verts[:-1]  # the drawing closes it by repeating the first vertex
        else:
            x0, y0 = xy[0]
            x1, y1 = xy[-1]
            return (
                f"{_label(e)} is not closed (it starts at ({x0:.6g}, {y0:.6g}) and ends at "
                f"({x1:.6g}, {y1:.6g}))"
            )
    pts = _to_wcs(e, np.array([(x, y) for x, y, _ in verts]))
    bulges = np.array([b for _, _, b in verts]) * _ocs_sense(e)
    n = len(verts)
    return Loop(_label(e), str(e.dxf.layer), pts, [False] * n, [[k] for k in range(n)],
                bulges, tol)  # fmt: skip


def _ocs_sense(e: Any) -> float:
    """-1 when the entity's OCS mirrors the drawing plane (its arcs turn the other way)."""
    extrusion = e.dxf.get("extrusion", (0.0, 0.0, 1.0))
    return -1.0 if float(extrusion[2]) < 0 else 1.0


def _circle_loop(e: Any, tol: float) -> Loop:
    """A circle as two exact half circles (SPEC 9)."""
    c = e.dxf.center
    r = float(e.dxf.radius)
    pts = np.array([[c[0] + r, c[1]], [c[0] - r, c[1]]])
    b = np.array([1.0, 1.0]) * _ocs_sense(e)
    return Loop(_label(e), str(e.dxf.layer), _to_wcs(e, pts), [False, False], [[0, 1]], b, tol)


@dataclass
class _Piece:
    """An open run of edges (a LINE, an ARC, an open polyline, spline or ellipse)."""

    label: str
    layer: str
    points: np.ndarray  # (k + 1, 2)
    bulges: np.ndarray  # (k,)
    approx: bool  # chords of a spline or ellipse

    def reversed(self) -> _Piece:
        return _Piece(self.label, self.layer, self.points[::-1].copy(), -self.bulges[::-1],
                      self.approx)  # fmt: skip


def _piece(e: Any, tol: float) -> _Piece | None:
    kind = e.dxftype()
    layer = str(e.dxf.get("layer", "0"))
    if kind == "LINE":
        p = np.array([[e.dxf.start[0], e.dxf.start[1]], [e.dxf.end[0], e.dxf.end[1]]])
        return _Piece(_label(e), layer, p, np.zeros(1), False)
    if kind == "ARC":
        c, r = e.dxf.center, float(e.dxf.radius)
        a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
        sweep = (a1 - a0) % (2 * math.pi) or 2 * math.pi
        k = 1 if sweep < 1.5 * math.pi else 2  # a full turn: two arcs (finite bulges)
        ang = a0 + sweep * np.arange(k + 1) / k
        pts = np.stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)], axis=1)
        b = np.full(k, math.tan(sweep / k / 4)) * _ocs_sense(e)
        return _Piece(_label(e), layer, _to_wcs(e, pts), b, False)
    if kind in ("SPLINE", "ELLIPSE"):
        pts = np.array([[v[0], v[1]] for v in e.flattening(tol)])
        return _Piece(_label(e), layer, pts, np.zeros(len(pts) - 1), True)
    return None


def _chain(pieces: list[_Piece], join: float) -> tuple[list[Loop], list[str]]:
    """Loops made of pieces whose ends meet within ``join`` (per layer), and the
    labels of pieces left in open chains."""
    loops: list[Loop] = []
    open_chains: list[str] = []
    for layer in sorted({p.layer for p in pieces}):
        todo = [p for p in pieces if p.layer == layer]
        while todo:
            chain = [todo.pop(0)]
            closed = False
            while True:
                end = chain[-1].points[-1]
                if len(chain) > 1 or len(chain[0].points) > 2 or chain[0].bulges.any():
                    if np.linalg.norm(end - chain[0].points[0]) <= join:
                        closed = True
                        break
                hit = None
                for k, p in enumerate(todo):
                    if np.linalg.norm(p.points[0] - end) <= join:
                        hit = (k, p)
                        break
                    if np.linalg.norm(p.points[-1] - end) <= join:
                        hit = (k, p.reversed())
                        break
                if hit is None:
                    break
                todo.pop(hit[0])
                chain.append(hit[1])
            if not closed:
                open_chains.append(chain[0].label)
                continue
            pts: list[np.ndarray] = []
            bul: list[float] = []
            arc: list[bool] = []
            segments: list[list[int]] = []
            for p in chain:
                first = len(pts)
                pts.extend(p.points[:-1])
                bul.extend(p.bulges)
                arc.extend([p.approx] * len(p.bulges))
                segments.append(list(range(first, len(pts))))
            name = f"chain of {len(chain)} entities from {chain[0].label}"
            poly = tuple(p.label for p in chain if p.approx)
            loops.append(Loop(name, layer, np.array(pts), arc, segments, np.array(bul), join,
                              poly))  # fmt: skip
    return loops, open_chains


def _curve_loop(e: Any, tol: float) -> Loop | None:
    """A closed spline or a full ellipse, polygonised (inaccessible chords)."""
    p = _piece(e, tol)
    if p is None or np.linalg.norm(p.points[0] - p.points[-1]) > DXF_CLOSE_REL * (
        float(np.ptp(p.points, axis=0).max()) or 1.0
    ):
        return None
    pts = p.points[:-1]
    n = len(pts)
    return Loop(_label(e), p.layer, pts, [True] * n, [list(range(n))], None, tol, (p.label,))


def _read(path: Path, where: str) -> tuple[Any, bool]:
    """The document and whether recover mode was needed."""
    try:
        return ezdxf.readfile(str(path)), False
    except FileNotFoundError:
        raise InputError(f"{where}: file does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        if not path.is_file():
            raise InputError(f"{where}: cannot be read ({exc})") from None
    except ezdxf.DXFError:
        pass
    except Exception:  # ezdxf raises assorted errors on malformed tags
        pass
    try:
        doc, auditor = recover.readfile(str(path))
    except OSError as exc:
        raise InputError(f"{where}: cannot be read ({exc})") from None
    except ezdxf.DXFStructureError as exc:
        raise InputError(f"{where}: not a DXF file that ezdxf can recover ({exc})") from None
    except Exception as exc:
        raise InputError(
            f"{where}: not a readable DXF file ({type(exc).__name__}: {exc})"
        ) from None
    if auditor.has_errors:
        first = auditor.errors[0].message if auditor.errors else "unknown error"
        raise InputError(
            f"{where}: damaged DXF: recover mode left {len(auditor.errors)} error(s), "
            f"first: {first}"
        )
    return doc, True


def dxf_units(doc: Any) -> int:
    return int(doc.header.get("$INSUNITS", 0) or 0)


def decide_units(insunits: int, manifest: str | None, where: str) -> str:
    """The part's units from ``$INSUNITS`` and the manifest's column (issue 7)."""
    name = INSUNITS_NAMES.get(insunits, "unknown")
    if insunits and insunits not in INSUNITS:
        if manifest:
            raise InputError(
                f"{where}: units disagree: the manifest says {manifest!r}, the DXF's "
                f"$INSUNITS is {insunits} ({name})"
            )
        raise InputError(
            f"{where}: $INSUNITS {insunits} ({name}) is not supported (use 4, millimeters, "
            "or 1, inches)"
        )
    from_dxf = INSUNITS.get(insunits)
    if manifest and from_dxf and manifest != from_dxf:
        raise InputError(
            f"{where}: units disagree: the manifest says {manifest!r}, the DXF's $INSUNITS "
            f"is {insunits} ({name}, {from_dxf!r})"
        )
    units = manifest or from_dxf
    if not units:
        raise InputError(
            f"{where}: no units: the manifest's units column is empty and the DXF's "
            "$INSUNITS is 0 (unitless) or absent"
        )
    return units


def _outline(
    loops: list[Loop], open_on_layer: list[str], others_on_layer: list[str], layer: str, where: str
) -> Loop:
    on_layer = [lp for lp in loops if lp.layer.lower() == layer.lower()]
    if on_layer:
        return max(on_layer, key=lambda lp: lp.area)
    if open_on_layer:
        raise InputError(f"{where}: profile on layer {layer} is not closed: {open_on_layer[0]}")
    if others_on_layer:
        kinds = sorted(set(others_on_layer))
        raise InputError(
            f"{where}: layer {layer} has no closed LWPOLYLINE or POLYLINE (it has "
            f"{', '.join(kinds)})"
        )
    if not loops:
        raise InputError(
            f"{where}: no outline: no layer {layer} and no closed LWPOLYLINE, POLYLINE or CIRCLE"
        )
    return max(loops, key=lambda lp: lp.area)


def _bad_input_on_dxf_errors(read: Callable[..., Part]) -> Callable[..., Part]:
    """ezdxf's own errors on a damaged file (after recovery) are bad input, not a crash."""

    @functools.wraps(read)
    def guarded(path: str | Path, *args: Any, where: str | None = None, **kw: Any) -> Part:
        try:
            return read(path, *args, where=where, **kw)
        except ezdxf.DXFError as exc:
            raise InputError(
                f"{where or path}: not a readable DXF file ({type(exc).__name__}: {exc})"
            ) from None

    return guarded


@_bad_input_on_dxf_errors
def read_dxf(
    path: str | Path,
    name: str,
    *,
    units: str | None = None,
    accessible: Sequence[int] | None = None,
    profile_layer: str = PROFILE_LAYER,
    chord_tol_mm: float = DXF_CHORD_MM,
    join_tol_mm: float = DXF_JOIN_MM,
    where: str | None = None,
) -> Part:
    """The part drawn in the DXF file ``path`` (see the module's docstring).

    ``units`` is the manifest's units column (``None``: not given); ``accessible`` the
    manifest's accessible outline segments (``None``: every straight outline edge).
    """
    p = Path(path)
    where = where or str(p)
    if units is not None and units not in MM_PER_UNIT:
        raise InputError(f"{where}: units must be 'mm' or 'in', got {units!r}")
    doc, recovered = _read(p, where)
    insunits = dxf_units(doc)
    part_units = decide_units(insunits, units, where)
    tol = chord_tol_mm / MM_PER_UNIT[part_units]
    join = join_tol_mm / MM_PER_UNIT[part_units]
    loops: list[Loop] = []
    open_on_layer: list[str] = []
    others_on_layer: list[str] = []
    pieces: list[_Piece] = []
    open_polylines: dict[str, str] = {}
    for e in doc.modelspace():
        kind = e.dxftype()
        on_layer = str(e.dxf.get("layer", "0")).lower() == profile_layer.lower()
        if kind == "LWPOLYLINE" or (kind == "POLYLINE" and e.is_2d_polyline):
            got = _polyline_loop(e, tol, where)
            if isinstance(got, Loop):
                loops.append(got)
            else:
                verts, _ = _polyline_vertices(e)
                if len(verts) >= 2:  # an open polyline may be part of a chain
                    xy = _to_wcs(e, np.array([(x, y) for x, y, _ in verts]))
                    b = np.array([b for _, _, b in verts[:-1]]) * _ocs_sense(e)
                    pieces.append(_Piece(_label(e), str(e.dxf.layer), xy, b, False))
                    open_polylines[_label(e)] = got
                elif on_layer:
                    open_on_layer.append(got)
        elif kind == "CIRCLE":
            if float(e.dxf.radius) > 0:
                loops.append(_circle_loop(e, tol))
        elif kind in ("SPLINE", "ELLIPSE") and (closed := _curve_loop(e, tol)) is not None:
            loops.append(closed)
        elif kind in ("LINE", "ARC", "SPLINE", "ELLIPSE"):
            got_piece = _piece(e, tol)
            if got_piece is not None:
                pieces.append(got_piece)
        elif on_layer:
            others_on_layer.append(kind)
    chained, open_chains = _chain(pieces, join)
    loops.extend(chained)
    for label in open_chains:
        if label.endswith(f"on layer {profile_layer}") or label.lower().endswith(
            f"on layer {profile_layer.lower()}"
        ):
            open_on_layer.append(
                open_polylines.get(label, f"{label} is not part of a closed chain")
            )
    outline = _outline(loops, open_on_layer, others_on_layer, profile_layer, where)
    outer_poly = outline.polygon
    if not outer_poly.is_valid:
        raise InputError(f"{where}: the outline ({outline.entity}) crosses itself")
    holes: list[Loop] = []
    for lp in loops:
        if lp is outline:
            continue
        hp = lp.polygon
        if outer_poly.contains(hp):
            holes.append(lp)
        elif outer_poly.intersects(hp):
            raise InputError(f"{where}: {lp.entity} crosses the outline ({outline.entity})")
    n_outer = len(outline.points)
    arc_edges: list[int] = [k for k, a in enumerate(outline.arc) if a]
    polygonised = [*outline.polygonised, *(x for h in holes for x in h.polygonised)]
    offset = n_outer
    for h in holes:
        arc_edges.extend(offset + k for k, a in enumerate(h.arc) if a)
        offset += len(h.points)
    acc_input: list[int] | None = None
    if accessible is not None:
        n_seg = len(outline.segments)
        acc_input = []
        for s in accessible:
            if not 0 <= int(s) < n_seg:
                raise InputError(
                    f"{where}: accessible edge {s} does not exist (the outline has {n_seg} "
                    f"edges, 0..{n_seg - 1})"
                )
            acc_input.extend(outline.segments[int(s)])
    meta: dict[str, Any] = {
        "source": p.name,
        "format": "dxf",
        "recovered": recovered,
        "insunits": insunits,
        "outline": outline.entity,
        "holes": [h.entity for h in holes],
        "arc_edges": len(arc_edges),
        "polygonised": polygonised,
        "dxf_segments": outline.segments,
    }
    try:
        return build_part(
            name,
            part_units,
            outline.vertices(),
            [h.vertices() for h in holes],
            accessible=acc_input,
            arc_edges=arc_edges,
            meta=meta,
        )
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def write_profile(
    path: str | Path,
    outline: Iterable[Sequence[float]],
    *,
    circles: Iterable[tuple[float, float, float]] = (),
    holes: Iterable[Iterable[Sequence[float]]] = (),
    closed: bool = True,
    insunits: int = 4,
    profile_layer: str = PROFILE_LAYER,
) -> None:
    """Write a DXF profile: ``outline`` vertices ``(x, y)`` or ``(x, y, bulge)`` as an
    LWPOLYLINE on the profile layer, ``circles`` ``(x, y, r)`` and polyline ``holes`` on
    layer HOLES. (For examples, tests and benchmarks.)"""
    doc = ezdxf.new("R2013")
    doc.header["$INSUNITS"] = insunits
    msp = doc.modelspace()
    pts = [tuple(float(c) for c in v) for v in outline]
    fmt = "xyb" if any(len(v) == 3 for v in pts) else "xy"
    if fmt == "xyb":
        pts = [(*v, 0.0) if len(v) == 2 else v for v in pts]
    msp.add_lwpolyline(pts, format=fmt, close=closed, dxfattribs={"layer": profile_layer})
    for x, y, r in circles:
        msp.add_circle((x, y), r, dxfattribs={"layer": "HOLES"})
    for h in holes:
        msp.add_lwpolyline([tuple(v) for v in h], close=True, dxfattribs={"layer": "HOLES"})
    doc.saveas(str(path))
