"""Drawing primitives of a configuration or of a family on one fixture, in world units.

The world is the key frame of SPEC 3: left hole ``(i, j)`` at ``(i*lx, j*ly)``, right
hole at ``(gap_x + i*lx, j*ly)``, the part at ``R(theta) p + (x, y)``; y points up.
A placement ``m`` (SPEC 6) shifts the plates, not the pegs: ``mL`` free columns lie
between the left pattern and the left plate's innermost column, ``mR = m - mL`` between
the right pattern and the right plate's; the jaw separation is then ``gap - m*lx``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from enumerator.fixture_types import TYPE_OF_KIND
from enumerator.keys import Canonical
from enumerator.layout import split_placement
from enumerator.model import Kit, Part
from enumerator.validity import peg_contacts
from fixvise.errors import InputError
from ranking.contacts import contacts_of
from ranking.metrics import compute_metrics, entries
from ranking.registry import DEFAULT_METRICS, PRIMARY
from ranking.tolerance import ARC_DRAW_REL, FORCE_DRAW_REL
from ranking.worst import WorstCase

#: metric arrays by name, each (N,) in the order of the configurations they go with
Worst = Mapping[str, WorstCase]

PALETTE = ("#1f5fa8", "#c8501e", "#2a8a3e", "#8a3ea8", "#a8861e", "#1e8aa8", "#a81e5a")
FORCE_COLOUR = "#d62728"
NORMAL_COLOUR = "#444444"
WRENCH_COLOUR = "#7a1fa2"


@dataclass(frozen=True)
class Shape:
    """One primitive. ``kind``: polygon, circle, arrow, line or text."""

    kind: str
    points: tuple[tuple[float, float], ...]
    radius: float = 0.0
    fill: str = "none"
    stroke: str = "#000000"
    width: float = 1.0  # stroke width in pixels
    opacity: float = 1.0
    dash: bool = False
    text: str = ""
    size: float = 11.0  # text size in pixels
    anchor: str = "middle"  # start, middle, end
    css: str = ""  # class name in SVG (tests and the viewer find things by it)
    # polygons: per vertex the bulge of the edge to the next vertex (SPEC 9; empty: all
    # straight), drawn as exact arcs; ``extent`` (chords of those arcs) sizes the box
    bulges: tuple[float, ...] = ()
    extent: tuple[tuple[float, float], ...] = ()


@dataclass
class Scene:
    """Shapes in drawing order, the world box they occupy, a title and the numbers shown."""

    shapes: list[Shape] = field(default_factory=list)
    title: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    def add(self, shape: Shape) -> None:
        self.shapes.append(shape)

    def bounds(self) -> tuple[float, float, float, float]:
        xs: list[float] = []
        ys: list[float] = []
        for s in self.shapes:
            for x, y in s.extent or s.points:
                xs += [x - s.radius, x + s.radius]
                ys += [y - s.radius, y + s.radius]
        if not xs:
            return (0.0, 0.0, 1.0, 1.0)
        return (min(xs), min(ys), max(xs), max(ys))


def _pt(v: Sequence[float] | np.ndarray) -> tuple[float, float]:
    return (float(v[0]), float(v[1]))


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def config_worst(
    part: Part,
    kit: Kit,
    cc: Canonical,
    q: int,
    metrics: Sequence[str] = DEFAULT_METRICS,
    worst: Worst | None = None,
) -> dict[str, WorstCase]:
    """Configuration ``q``'s metrics (arrays of one): from ``worst`` (arrays in the
    order of ``cc``, stored or computed before) when it has every one, else computed
    now (the fast closed forms)."""
    if worst is not None and all(m in worst for m in metrics):
        return {m: worst[m].take(slice(q, q + 1)) for m in metrics}
    return compute_metrics(contacts_of(part, kit, cc.take(slice(q, q + 1))), metrics)


@dataclass(frozen=True)
class _Placed:
    """A configuration in the world: part loops, peg centres, contacts."""

    loops: list[np.ndarray]  # as chords (ARC_DRAW_REL), for extents
    outlines: list[tuple[np.ndarray, np.ndarray]]  # exact: vertices and their bulges
    keepouts: list[np.ndarray]
    centres: np.ndarray  # (4, 2)
    radii: np.ndarray  # (4,)
    jaws: list[str]
    holes: list[tuple[int, int]]
    contacts: np.ndarray  # (4, 2)
    inward: np.ndarray  # (4, 2) unit normals the pegs push along
    origin: np.ndarray  # (2,) the reference point o in the world
    gap: float  # V7 gap: min right centre x - max left centre x


def _place(part: Part, kit: Kit, cc: Canonical, q: int) -> _Placed:
    theta, x, y = float(cc.theta[q]), float(cc.x[q]), float(cc.y[q])
    gap_x = float(cc.gap_x[q])
    rot, t = _rot(theta), np.array([x, y])
    loops = [lp @ rot.T + t for lp in part.dense_loops(ARC_DRAW_REL * part.diameter)]
    outlines, first = [], 0
    for lp in part.loops:  # a rigid motion keeps every bulge
        outlines.append((lp @ rot.T + t, part.edge_bulge[first : first + len(lp)]))
        first += len(lp)
    keepouts = [k @ rot.T + t for k in part.keepouts]
    centres = np.zeros((4, 2))
    radii = np.zeros(4)
    jaws: list[str] = []
    holes: list[tuple[int, int]] = []
    contacts = np.zeros((4, 2))
    inward = np.zeros((4, 2))
    for k in range(4):
        on_right = bool(cc.right[q, k])
        i, j, e = int(cc.hole[q, k, 0]), int(cc.hole[q, k, 1]), int(cc.edge[q, k])
        if not 0 <= e < part.n_edges:
            raise InputError(f"configuration: peg {k}: edge {e} does not exist")
        r = float(cc.radius[q, k])
        centres[k] = ((gap_x if on_right else 0.0) + i * kit.lx, j * kit.ly)
        radii[k] = r
        jaws.append("R" if on_right else "L")
        holes.append((i, j))
        local = rot.T @ (centres[k] - t)  # SPEC 9: an arc's normal is at its contact
        _, _, p_k, n_k = peg_contacts(part, np.array([e]), local[None], np.array([r]))
        contacts[k] = rot @ p_k[0] + t
        inward[k] = -(rot @ n_k[0])
    left = [centres[k, 0] for k in range(4) if jaws[k] == "L"]
    right = [centres[k, 0] for k in range(4) if jaws[k] == "R"]
    gap = min(right) - max(left) if left and right else float("nan")
    return _Placed(
        loops, outlines, keepouts, centres, radii, jaws, holes, contacts, inward,
        rot @ part.centroid + t, gap,
    )  # fmt: skip


def _plates(
    scene: Scene,
    kit: Kit,
    placed: _Placed,
    m: int,
    extent: tuple[float, float, float, float],
    right_offset: float,
) -> tuple[float, float, float]:
    """Draw both plates with their hole lattices; returns (x_left_inner, x_right_inner, y_top)."""
    cols_l = [placed.holes[k][0] for k in range(4) if placed.jaws[k] == "L"]
    cols_r = [placed.holes[k][0] for k in range(4) if placed.jaws[k] == "R"]
    rows = [h[1] for h in placed.holes]
    w_left = max(cols_l) - min(cols_l) + 1
    m_left, m_right = split_placement(m, kit, w_left)
    inner_l = max(cols_l) + m_left
    inner_r = min(cols_r) - m_right
    xmin, ymin, xmax, ymax = extent
    lx, ly = kit.lx, kit.ly
    if kit.nx is not None and kit.ny is not None:
        span = max(rows) - min(rows) + 1
        j_lo = min(rows) - max(0, (kit.ny - span) // 2)
        j_hi = j_lo + kit.ny - 1
        l_lo, r_hi = inner_l - kit.nx + 1, inner_r + kit.nx - 1
    else:
        j_lo = min(min(rows), math.floor(ymin / ly)) - 1
        j_hi = max(max(rows), math.ceil(ymax / ly)) + 1
        l_lo = min(min(cols_l), math.floor(xmin / lx)) - 1
        r_hi = max(max(cols_r), math.ceil((xmax - right_offset) / lx)) + 1
    hole_r = 0.45 * min(kit.radii)
    for lo, hi, dx, name in ((l_lo, inner_l, 0.0, "left"), (inner_r, r_hi, right_offset, "right")):
        x0, x1 = dx + (lo - 0.5) * lx, dx + (hi + 0.5) * lx
        y0, y1 = (j_lo - 0.5) * ly, (j_hi + 0.5) * ly
        scene.add(
            Shape(
                "polygon",
                ((x0, y0), (x1, y0), (x1, y1), (x0, y1)),
                fill="#e4e7eb",
                stroke="#9aa3ad",
                css=f"plate plate-{name}",
            )
        )
        for i in range(lo, hi + 1):
            for j in range(j_lo, j_hi + 1):
                scene.add(
                    Shape(
                        "circle",
                        ((dx + i * lx, j * ly),),
                        radius=hole_r,
                        fill="#ffffff",
                        stroke="#9aa3ad",
                        width=0.6,
                        css="hole",
                    )
                )
    return inner_l * lx, right_offset + inner_r * lx, (j_hi + 0.5) * ly


def _part_shapes(scene: Scene, placed: _Placed, colour: str, label: str, alpha: float) -> None:
    (outer, outer_b), *holes = placed.outlines
    outer_d, *holes_d = placed.loops
    scene.add(
        Shape(
            "polygon",
            tuple(_pt(p) for p in outer),
            fill=colour,
            stroke=colour,
            width=1.5,
            opacity=alpha,
            text=label,
            css="part",
            bulges=tuple(float(b) for b in outer_b) if outer_b.any() else (),
            extent=tuple(_pt(p) for p in outer_d),
        )
    )
    for (h, hb), hd in zip(holes, holes_d, strict=True):
        scene.add(
            Shape(
                "polygon",
                tuple(_pt(p) for p in h),
                fill="#ffffff",
                stroke=colour,
                css="hole-cut",
                bulges=tuple(float(b) for b in hb) if hb.any() else (),
                extent=tuple(_pt(p) for p in hd),
            )
        )
    for ko in placed.keepouts:
        scene.add(
            Shape(
                "polygon",
                tuple(_pt(p) for p in ko),
                fill="#ffd9d9",
                stroke="#c05050",
                dash=True,
                css="keepout",
            )
        )


def _pegs(scene: Scene, placed: _Placed, which: Sequence[int], colour: str) -> None:
    for k in which:
        scene.add(
            Shape(
                "circle",
                (_pt(placed.centres[k]),),
                radius=float(placed.radii[k]),
                fill="#5a5a5a",
                stroke=colour,
                width=1.2,
                css=f"peg peg-{placed.jaws[k]}",
            )
        )


def _arrow_len(d: float) -> float:
    return 0.18 * d


def _separation(scene: Scene, xl: float, xr: float, y: float, sigma: float, ly: float) -> None:
    ydim = y + 0.6 * ly
    for xv in (xl, xr):
        scene.add(Shape("line", ((xv, y - 0.5 * ly), (xv, ydim + 0.2 * ly)), dash=True, width=0.8))
    scene.add(Shape("arrow", ((0.5 * (xl + xr), ydim), (xl, ydim)), width=1.0, css="sigma"))
    scene.add(Shape("arrow", ((0.5 * (xl + xr), ydim), (xr, ydim)), width=1.0, css="sigma"))
    scene.add(
        Shape(
            "text",
            ((0.5 * (xl + xr), ydim + 0.25 * ly),),
            text=f"jaw separation σ = {sigma:.4g}",
            size=12,
            css="sigma-label",
        )
    )


def _closing(scene: Scene, xr: float, ytop: float, kit: Kit) -> None:
    """An arrow right of the jaw-separation bracket: the way the right jaw closes."""
    y = ytop + 0.6 * kit.ly
    scene.add(
        Shape("arrow", ((xr + 2.4 * kit.lx, y), (xr + 0.5 * kit.lx, y)), width=1.4, css="closing")
    )
    scene.add(
        Shape(
            "text",
            ((xr + 1.45 * kit.lx, y + 0.25 * kit.ly),),
            text="closing",
            size=11,
            css="closing-label",
        )
    )


def _legend(scene: Scene, lines: Sequence[tuple[str, str]]) -> None:
    """Legend lines below the drawing, one under the other (they cannot overlap it)."""
    bx0, by0, _bx1, by1 = scene.bounds()
    step = 0.055 * (by1 - by0)
    for n, (text, colour) in enumerate(lines):
        scene.add(
            Shape(
                "text",
                ((bx0, by0 - (n + 1) * step),),
                text=text,
                stroke=colour,
                anchor="start",
                size=11,
                css="legend",
            )
        )


def configuration_scene(
    part: Part,
    kit: Kit,
    cc: Canonical,
    q: int = 0,
    *,
    worst: Worst | None = None,
    metric: str = PRIMARY,
    m: int = 0,
    title: str | None = None,
) -> Scene:
    """Configuration ``q`` of ``cc`` (of ``part``, in the kit's units): the part in its
    pose, both plates and hole lattices, the pegs, the jaw separation, contact normals
    and the worst-case contact forces of ``metric`` as arrows scaled to the largest.
    Metrics come from ``worst`` (arrays in the order of ``cc``) where it has them, else
    they are computed (:func:`config_worst`)."""
    placed = _place(part, kit, cc, q)
    one = config_worst(part, kit, cc, q, tuple(dict.fromkeys((metric, *DEFAULT_METRICS))), worst)
    chosen = one[metric]  # drawn from its arrays (of one); entries only for scene.info
    ranked = bool(chosen.ok[0])
    forces = chosen.forces[0].tolist() if ranked else []
    sigma = placed.gap - m * kit.lx
    d = part.diameter
    scene = Scene(title=title or f"{part.name}  {cc.key[q]}")
    pts = np.concatenate([*placed.loops, placed.centres])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    extent = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    gap_x = float(cc.gap_x[q])
    xl, xr, ytop = _plates(scene, kit, placed, m, extent, gap_x)
    _part_shapes(scene, placed, PALETTE[0], part.name, 0.35)
    _pegs(scene, placed, range(4), "#222222")
    _separation(scene, xl, xr, ytop, sigma, kit.ly)
    ln = _arrow_len(d)
    fmax = max(forces) if forces else 0.0
    for k in range(4):
        p, n = placed.contacts[k], placed.inward[k]
        scene.add(
            Shape("arrow", (_pt(p), _pt(p + 0.5 * ln * n)), stroke=NORMAL_COLOUR, css="normal")
        )
        scene.add(
            Shape(
                "text",
                # beside the peg, across the force's line: the force label sits on it
                (_pt(placed.centres[k] + (placed.radii[k] + 0.03 * d) * np.array([-n[1], n[0]])),),
                text=f"{k + 1}",
                size=10,
                css="peg-label",
            )
        )
        if forces and fmax > 0:
            length = 1.6 * ln * forces[k] / fmax
            start = p - (placed.radii[k] * 2 + length) * n
            end = p - placed.radii[k] * 2 * n
            if forces[k] > FORCE_DRAW_REL * fmax:  # a zero force has no arrow, only its label
                scene.add(
                    Shape(
                        "arrow",
                        (_pt(start), _pt(end)),
                        stroke=FORCE_COLOUR,
                        width=2.2,
                        css="force",
                    )
                )
            scene.add(
                Shape(
                    "text",
                    (_pt(start - 0.05 * d * n),),
                    text=f"f{k + 1}={forces[k]:.3g}",
                    size=10,
                    stroke=FORCE_COLOUR,
                    css="force-label",
                )
            )
    o = placed.origin
    scene.add(Shape("circle", (_pt(o),), radius=0.012 * d, fill="#000000", css="origin"))
    if forces:
        f = chosen.wrench[0, :2]  # the worst load's force part (fx, fy)
        if np.linalg.norm(f) > 0:
            w = f / np.linalg.norm(f) * ln
            scene.add(
                Shape("arrow", (_pt(o), _pt(o + w)), stroke=WRENCH_COLOUR, width=1.6, css="wrench")
            )
    _closing(scene, xr, ytop, kit)
    shown = f"{float(chosen.value[0]):.4g}" if ranked else "unranked"
    pegs = {
        jaw: ", ".join(
            f"{k + 1} at ({placed.holes[k][0]},{placed.holes[k][1]}) r {placed.radii[k]:g}"
            for k in range(4)
            if placed.jaws[k] == jaw
        )
        for jaw in ("L", "R")
    }
    _legend(
        scene,
        [
            (f"F_{metric} = {shown} (contact force per unit load, lower is better)", "#222222"),
            ("red arrows f1-f4: contact forces of the worst case", FORCE_COLOUR),
            ("purple arrow: direction of the worst load, from the reference point", WRENCH_COLOUR),
            (f"left pegs (hole col,row): {pegs['L']}", "#222222"),
            (f"right pegs (hole col,row): {pegs['R']}", "#222222"),
            (f"lengths in {kit.units}; the vise closes by moving the right jaw left", "#222222"),
        ],
    )
    scene.info = {
        "part": part.name,
        "key": str(cc.key[q]),
        "type": TYPE_OF_KIND[int(cc.kind[q])],
        "theta": float(cc.theta[q]),
        "x": float(cc.x[q]),
        "y": float(cc.y[q]),
        "gap_x": gap_x,
        "gap": placed.gap,
        "m": m,
        "sigma": sigma,
        "metric": metric,
        "metrics": entries(one, 0, part.rho),
        "forces": forces,
        "contacts": [_pt(p) for p in placed.contacts],
        "normals": [_pt(n) for n in placed.inward],
        "pegs": [
            {"jaw": placed.jaws[k], "center": _pt(placed.centres[k]), "radius": placed.radii[k]}
            for k in range(4)
        ],
        "units": kit.units,
    }
    return scene


def family_scene(
    kit: Kit,
    members: Sequence[tuple[Part, Canonical, int]],
    *,
    m: int = 0,
    title: str = "",
) -> Scene:
    """Every part of a shared fixture drawn on the same pegs.

    ``members`` lists ``(part, configurations, q)`` per part (in the kit's units), each
    drawn in its configuration ``q``, all with one key. The left jaw and its pegs do not
    move; the right jaw (with its pegs) sits at each part's own jaw separation, drawn in
    the part's colour. The plates are drawn for the first part.
    """
    if not members:
        raise InputError("family picture: no parts")
    keys = {str(cc.key[q]) for _, cc, q in members}
    if len(keys) != 1:
        raise InputError("family picture: the parts' configurations must share one key")
    scene = Scene(title=title or f"shared fixture {next(iter(keys))}")
    placed_all = [(part, _place(part, kit, cc, q)) for part, cc, q in members]
    p0 = placed_all[0][1]
    _, cc0, q0 = members[0]
    pts = np.concatenate([np.concatenate([*p.loops, p.centres]) for _, p in placed_all])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    extent = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    xl, xr, ytop = _plates(scene, kit, p0, m, extent, float(cc0.gap_x[q0]))
    parts_info: list[dict[str, Any]] = []
    left = [k for k in range(4) if p0.jaws[k] == "L"]
    for n, (part, placed) in enumerate(placed_all):
        colour = PALETTE[n % len(PALETTE)]
        name = part.name
        _part_shapes(scene, placed, colour, name, 0.22)
        right = [k for k in range(4) if placed.jaws[k] == "R"]
        _pegs(scene, placed, right, colour)
        sigma = placed.gap - m * kit.lx
        parts_info.append({"part": name, "colour": colour, "sigma": sigma, "gap": placed.gap})
    _pegs(scene, p0, left, "#222222")
    _separation(scene, xl, xr, ytop, parts_info[0]["sigma"], kit.ly)
    bx0, by0, _bx1, by1 = scene.bounds()
    for n, info in enumerate(parts_info):
        scene.add(
            Shape(
                "text",
                ((bx0, by0 - (n + 1) * 0.06 * (by1 - by0)),),
                text=f"■ {info['part']}: σ = {info['sigma']:.4g}",
                stroke=str(info["colour"]),
                anchor="start",
                size=12,
                css="legend",
            )
        )
    scene.info = {"key": next(iter(keys)), "m": m, "parts": parts_info, "units": kit.units}
    return scene
