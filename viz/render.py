"""Scenes to pictures: SVG written by hand, PNG through matplotlib (Agg, no pyplot)."""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from html import escape

from viz.scene import Scene, Shape

MAX_W, MAX_H, MARGIN, TITLE_H = 960.0, 720.0, 24.0, 28.0
HEAD = 8.0  # arrowhead length in pixels


def _fit(scene: Scene) -> tuple[float, float, float, float, float]:
    """Scale (pixels per unit), world x0 and y1, canvas width and height."""
    x0, y0, x1, y1 = scene.bounds()
    w, h = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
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
    from matplotlib.patches import Circle, FancyArrowPatch, Polygon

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
        if sh.kind == "polygon":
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
