"""Scenes to pictures: SVG written by hand, PNG through matplotlib (Agg, no pyplot)."""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from html import escape
from typing import Any

import numpy as np

from enumerator.arcs import bulge_arcs
from ranking.tolerance import DRAW_EXTENT_MIN
from viz.scene import Scene, Shape

MAX_W, MAX_H, MARGIN, TITLE_H = 960.0, 720.0, 24.0, 28.0
HEAD = 8.0  # arrowhead length in pixels


def _fit(scene: Scene) -> tuple[float, float, float, float, float]:
    """Scale (pixels per unit), world x0 and y1, canvas width and height."""
    x0, y0, x1, y1 = scene.bounds()
    w, h = max(x1 - x0, DRAW_EXTENT_MIN), max(y1 - y0, DRAW_EXTENT_MIN)
    s = min((MAX_W - 2 * MARGIN) / w, (MAX_H - 2 * MARGIN - TITLE_H) / h)
    # text below the drawing (legends) and above it (labels) needs some room
    return s, x0, y1, w * s + 2 * MARGIN, h * s + 2 * MARGIN + TITLE_H


def _f(v: float) -> str:
    return f"{v:.2f}"


def to_svg(scene: Scene) -> str:
    """The scene as a standalone SVG document (classes on elements, numbers in data-*)."""
    s, x0, y1, width, height = _fit(scene)

    def px(p: tuple[float, float]) -> tuple[float, float]:
        return (MARGIN + (p[0] - x0) * s, MARGIN + TITLE_H + (y1 - p[1]) * s)

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_f(width)}" height="{_f(height)}" '
        f'viewBox="0 0 {_f(width)} {_f(height)}" font-family="sans-serif" overflow="visible">',
        '<rect width="100%" height="100%" fill="#ffffff"/>',
        f'<text x="{MARGIN}" y="{MARGIN}" font-size="14" class="title">'
        f"{escape(scene.title)}</text>",
    ]
    for sh in scene.shapes:
        out.append(_svg_shape(sh, px, s))
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _attrs(sh: Shape) -> str:
    a = [f'stroke="{sh.stroke}"', f'stroke-width="{sh.width:g}"']
    if sh.opacity != 1.0:
        a.append(f'fill-opacity="{sh.opacity:g}"')
    if sh.dash:
        a.append('stroke-dasharray="4 3"')
    if sh.css:
        a.append(f'class="{escape(sh.css)}"')
    return " ".join(a)


def _svg_shape(
    sh: Shape, px: Callable[[tuple[float, float]], tuple[float, float]], s: float
) -> str:
    if sh.kind == "polygon" and sh.bulges:
        title = f"<title>{escape(sh.text)}</title>" if sh.text else ""
        d = _svg_arc_path(sh.points, sh.bulges, px, s)
        return f'<path d="{d}" fill="{sh.fill}" {_attrs(sh)}>{title}</path>'
    if sh.kind == "polygon":
        pts = " ".join(f"{_f(x)},{_f(y)}" for x, y in (px(p) for p in sh.points))
        title = f"<title>{escape(sh.text)}</title>" if sh.text else ""
        return f'<polygon points="{pts}" fill="{sh.fill}" {_attrs(sh)}>{title}</polygon>'
    if sh.kind == "circle":
        x, y = px(sh.points[0])
        return (
            f'<circle cx="{_f(x)}" cy="{_f(y)}" r="{_f(max(sh.radius * s, 0.8))}" '
            f'fill="{sh.fill}" {_attrs(sh)}/>'
        )
    if sh.kind == "line":
        (xa, ya), (xb, yb) = px(sh.points[0]), px(sh.points[1])
        return f'<line x1="{_f(xa)}" y1="{_f(ya)}" x2="{_f(xb)}" y2="{_f(yb)}" {_attrs(sh)}/>'
    if sh.kind == "arrow":
        (xa, ya), (xb, yb) = px(sh.points[0]), px(sh.points[1])
        head = _head(xa, ya, xb, yb)
        hp = " ".join(f"{_f(x)},{_f(y)}" for x, y in head)
        return (
            f'<g {_attrs(sh)}><line x1="{_f(xa)}" y1="{_f(ya)}" x2="{_f(xb)}" y2="{_f(yb)}"/>'
            f'<polygon points="{hp}" fill="{sh.stroke}" stroke="none"/></g>'
        )
    if sh.kind == "text":
        x, y = px(sh.points[0])
        colour = sh.stroke if sh.stroke != "#000000" else "#111111"
        cls = f' class="{escape(sh.css)}"' if sh.css else ""
        return (
            f'<text x="{_f(x)}" y="{_f(y)}" font-size="{sh.size:g}" fill="{colour}" '
            f'text-anchor="{sh.anchor}"{cls}>{escape(sh.text)}</text>'
        )
    raise ValueError(f"unknown shape kind {sh.kind!r}")


def _arc(
    a: tuple[float, float], b: tuple[float, float], bulge: float
) -> tuple[np.ndarray, float, float]:
    """Centre, radius and signed angle of one edge with a bulge (SPEC 9)."""
    c, r, phi = bulge_arcs(np.array([a], float), np.array([b], float), np.array([bulge]))
    return c[0], float(r[0]), float(phi[0])


def _svg_arc_path(
    points: tuple[tuple[float, float], ...],
    bulges: tuple[float, ...],
    px: Callable[[tuple[float, float]], tuple[float, float]],
    s: float,
) -> str:
    """A closed loop with bulges (SPEC 9) as SVG path data: ``L`` for straight edges,
    ``A`` (elliptical arc with equal radii) for arcs. The picture flips y, so a
    counter-clockwise arc (bulge > 0) is drawn clockwise on the canvas: sweep flag 1;
    the large-arc flag is set when |phi| > pi, i.e. |bulge| > 1."""
    n = len(points)
    x0, y0 = px(points[0])
    out = [f"M {_f(x0)} {_f(y0)}"]
    for k in range(n):
        a, b = points[k], points[(k + 1) % n]
        xb, yb = px(b)
        bulge = bulges[k]
        if bulge == 0:
            out.append(f"L {_f(xb)} {_f(yb)}")
            continue
        r = float(_arc(a, b, bulge)[1]) * s
        large = 1 if abs(bulge) > 1 else 0
        sweep = 1 if bulge > 0 else 0
        out.append(f"A {_f(r)} {_f(r)} 0 {large} {sweep} {_f(xb)} {_f(yb)}")
    out.append("Z")
    return " ".join(out)


def _mpl_arc_path(points: tuple[tuple[float, float], ...], bulges: tuple[float, ...]) -> Any:
    """A closed loop with bulges as a matplotlib Path: arcs as cubic Bezier pieces
    (``Path.arc``), straight edges as line segments."""
    from matplotlib.path import Path

    verts: list = [points[0]]
    codes: list = [Path.MOVETO]
    n = len(points)
    for k in range(n):
        a, b = np.asarray(points[k]), np.asarray(points[(k + 1) % n])
        bulge = bulges[k]
        if bulge == 0:
            verts.append(tuple(b))
            codes.append(Path.LINETO)
            continue
        centre, r, phi = _arc(tuple(a), tuple(b), bulge)
        a0 = math.degrees(math.atan2(a[1] - centre[1], a[0] - centre[0]))
        a1 = a0 + math.degrees(phi)
        unit = Path.arc(min(a0, a1), max(a0, a1))
        uv = np.asarray(unit.vertices)
        v = uv if phi > 0 else uv[::-1]
        verts += [tuple(centre + r * p) for p in v[1:]]
        codes += [int(c) for c in np.asarray(unit.codes)[1:]]
    verts.append(points[0])
    codes.append(Path.CLOSEPOLY)
    return Path(verts, codes)


def _head(xa: float, ya: float, xb: float, yb: float) -> list[tuple[float, float]]:
    dx, dy = xb - xa, yb - ya
    n = math.hypot(dx, dy) or 1.0
    ux, uy = dx / n, dy / n
    h = min(HEAD, 0.6 * n)
    bx, by = xb - h * ux, yb - h * uy
    return [
        (xb, yb),
        (bx - 0.45 * h * uy, by + 0.45 * h * ux),
        (bx + 0.45 * h * uy, by - 0.45 * h * ux),
    ]


def to_png(scene: Scene, dpi: int = 100) -> bytes:
    """The scene as a PNG through matplotlib (Agg canvas; safe in threads, no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, FancyArrowPatch, PathPatch, Polygon

    s, _x0, _y1, width, height = _fit(scene)
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    bx0, by0, bx1, by1 = scene.bounds()
    pad = MARGIN / s
    ax.set_xlim(bx0 - pad, bx1 + pad)
    ax.set_ylim(by0 - pad, by1 + pad + TITLE_H / s)
    ax.set_aspect("equal")
    ax.axis("off")
    pt = 72.0 / dpi  # points per pixel
    z = 0
    for sh in scene.shapes:
        z += 1
        ls = "--" if sh.dash else "-"
        if sh.kind == "polygon" and sh.bulges:
            fc = "none" if sh.fill == "none" else sh.fill
            ax.add_patch(
                PathPatch(
                    _mpl_arc_path(sh.points, sh.bulges),
                    facecolor=fc,
                    edgecolor=sh.stroke,
                    linewidth=sh.width * pt,
                    linestyle=ls,
                    zorder=z,
                )
            )
            if sh.opacity != 1.0 and fc != "none":
                ax.patches[-1].set_facecolor((*_rgb(fc), sh.opacity))
        elif sh.kind == "polygon":
            fc = "none" if sh.fill == "none" else sh.fill
            ax.add_patch(
                Polygon(
                    sh.points,
                    closed=True,
                    facecolor=fc,
                    edgecolor=sh.stroke,
                    linewidth=sh.width * pt,
                    alpha=None,
                    linestyle=ls,
                    zorder=z,
                )
            )
            if sh.opacity != 1.0 and fc != "none":
                ax.patches[-1].set_facecolor((*_rgb(fc), sh.opacity))
        elif sh.kind == "circle":
            ax.add_patch(
                Circle(
                    sh.points[0],
                    max(sh.radius, 0.8 / s),
                    facecolor=sh.fill,
                    edgecolor=sh.stroke,
                    linewidth=sh.width * pt,
                    zorder=z,
                )
            )
        elif sh.kind == "line":
            (xa, ya), (xb, yb) = sh.points
            ax.plot([xa, xb], [ya, yb], color=sh.stroke, lw=sh.width * pt, ls=ls, zorder=z)
        elif sh.kind == "arrow":
            ax.add_patch(
                FancyArrowPatch(
                    sh.points[0],
                    sh.points[1],
                    arrowstyle="-|>",
                    mutation_scale=HEAD * 1.4 * pt * 1.5,
                    color=sh.stroke,
                    lw=sh.width * pt,
                    zorder=z,
                    shrinkA=0,
                    shrinkB=0,
                )
            )
        elif sh.kind == "text":
            ha = {"start": "left", "middle": "center", "end": "right"}[sh.anchor]
            colour = sh.stroke if sh.stroke != "#000000" else "#111111"
            ax.text(*sh.points[0], sh.text, fontsize=sh.size * pt, color=colour, ha=ha, zorder=z)
    ax.text(bx0 - pad * 0.5, by1 + pad + TITLE_H / s * 0.5, scene.title, fontsize=14 * pt)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def _rgb(colour: str) -> tuple[float, float, float]:
    c = colour.lstrip("#")
    return (int(c[0:2], 16) / 255, int(c[2:4], 16) / 255, int(c[4:6], 16) / 255)
