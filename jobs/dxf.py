"""DXF profiles to parts (issue 7, SPEC 1.1), with ezdxf.

- The outline is the closed LWPOLYLINE or POLYLINE on the profile layer (default
  ``PROFILE``; several: the largest). A file without that layer uses its largest
  closed loop.
- Closed entities strictly inside the outline, on any layer (CIRCLE, closed
  LWPOLYLINE/POLYLINE), are holes; closed entities outside it are ignored (title
  blocks, other views); one that crosses it rejects the part.
- Arcs (polyline bulges) and circles become polygons whose chords deviate from the
  arc by at most the chord tolerance (a length in mm, converted to the file's units).
  Their chords are passed to :func:`enumerator.model.build_part` as ``arc_edges``:
  not accessible unless named (SPEC 1.1).
- Accessible edges named by a manifest are the outline's DXF segments: segment ``k``
  runs from polyline vertex ``k`` to ``k + 1``; a named arc segment makes all of its
  chords accessible. ``part.meta["dxf_segments"]`` maps segments to input edges.
- Damaged files are read again with ezdxf's recover mode; what it could not repair
  rejects the part.
- Units: ``$INSUNITS`` (1 inches, 4 millimetres; 0 or absent: not given) and the
  manifest's units must agree when both are given; either alone decides; neither
  rejects the part.

Every error is an :class:`~enumerator.model.InputError` that starts with the file.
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

from enumerator.model import MM_PER_UNIT, InputError, Part, build_part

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
CLOSE_REL = 1e-9  # an open polyline whose ends meet within this (times its size) is closed
MIN_CIRCLE_SEGMENTS = 8


@dataclass
class Loop:
    """A closed loop made polygon: vertices, which edges are chords, per-segment edges."""

    entity: str  # e.g. "LWPOLYLINE #2F on layer PROFILE"
    layer: str
    points: np.ndarray  # (n, 2)
    arc: list[bool]  # per polygon edge: a chord of an arc
    segments: list[list[int]]  # per source segment: its polygon edges

    @property
    def polygon(self) -> Polygon:
        return Polygon(self.points)

    @property
    def area(self) -> float:
        return float(abs(self.polygon.area))


def _label(e: Any) -> str:
    return f"{e.dxftype()} #{e.dxf.handle} on layer {e.dxf.layer}"


def _arc_steps(radius: float, sweep: float, tol: float) -> int:
    """Chords needed for an arc of ``sweep`` radians so the sagitta stays within ``tol``."""
    if radius <= tol:
        step = math.pi / 2
    else:
        step = min(2.0 * math.acos(1.0 - tol / radius), math.pi / 2)
    return max(1, math.ceil(abs(sweep) / step - 1e-12))


def _bulge_points(p0: np.ndarray, p1: np.ndarray, bulge: float, tol: float) -> list[np.ndarray]:
    """Interior points of the arc from ``p0`` to ``p1`` with ``bulge`` (``p0``, ``p1`` excluded)."""
    d = p1 - p0
    c = float(np.hypot(*d))
    if c == 0.0:
        return []
    theta = 4.0 * math.atan(bulge)  # signed included angle (positive: counter-clockwise)
    left = np.array([-d[1], d[0]]) / c
    centre = (p0 + p1) / 2 + left * (c / (2.0 * math.tan(theta / 2)))
    r = float(np.hypot(*(p0 - centre)))
    a0 = math.atan2(p0[1] - centre[1], p0[0] - centre[0])
    n = _arc_steps(r, theta, tol)
    return [
        centre + r * np.array([math.cos(a0 + theta * k / n), math.sin(a0 + theta * k / n)])
        for k in range(1, n)
    ]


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
        if len(verts) >= 4 and float(np.hypot(*(xy[0] - xy[-1]))) <= CLOSE_REL * size:
            verts = verts[:-1]  # the drawing closes it by repeating the first vertex
        else:
            x0, y0 = xy[0]
            x1, y1 = xy[-1]
            return (
                f"{_label(e)} is not closed (it starts at ({x0:.6g}, {y0:.6g}) and ends at "
                f"({x1:.6g}, {y1:.6g}))"
            )
    pts: list[np.ndarray] = []
    arc: list[bool] = []
    segments: list[list[int]] = []
    n = len(verts)
    for k in range(n):
        x, y, b = verts[k]
        p0 = np.array([x, y])
        nx, ny, _ = verts[(k + 1) % n]
        p1 = np.array([nx, ny])
        pts.append(p0)
        inner = _bulge_points(p0, p1, b, tol) if b != 0.0 else []
        first = len(arc)
        pts.extend(inner)
        arc.extend([b != 0.0] * (len(inner) + 1))
        segments.append(list(range(first, len(arc))))
    return Loop(_label(e), str(e.dxf.layer), _to_wcs(e, np.array(pts)), arc, segments)


def _circle_loop(e: Any, tol: float) -> Loop:
    c = e.dxf.center
    r = float(e.dxf.radius)
    n = max(_arc_steps(r, 2 * math.pi, tol), MIN_CIRCLE_SEGMENTS)
    a = np.arange(n) * (2 * math.pi / n)
    pts = np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)], axis=1)
    return Loop(_label(e), str(e.dxf.layer), _to_wcs(e, pts), [True] * n, [list(range(n))])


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
    profile_layer: str = "PROFILE",
    chord_tol_mm: float = 0.05,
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
    loops: list[Loop] = []
    open_on_layer: list[str] = []
    others_on_layer: list[str] = []
    for e in doc.modelspace():
        kind = e.dxftype()
        on_layer = str(e.dxf.get("layer", "0")).lower() == profile_layer.lower()
        if kind == "LWPOLYLINE" or (kind == "POLYLINE" and e.is_2d_polyline):
            got = _polyline_loop(e, tol, where)
            if isinstance(got, Loop):
                loops.append(got)
            elif on_layer:
                open_on_layer.append(got)
        elif kind == "CIRCLE":
            if float(e.dxf.radius) > 0:
                loops.append(_circle_loop(e, tol))
        elif on_layer:
            others_on_layer.append(kind)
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
        "dxf_segments": outline.segments,
    }
    try:
        return build_part(
            name,
            part_units,
            outline.points,
            [h.points for h in holes],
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
    profile_layer: str = "PROFILE",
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
