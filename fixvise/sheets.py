"""Setup sheets for the shop floor: one per fixture, one per changeover plan.

A sheet says what an operator needs at the vise: the kit; for each fixture its short
id, the holes used on each plate with their positions from a named datum, the pegs
and radii, and a picture with a legend; for each part its pose (angle in degrees), the
jaw separation sigma and its metric values; for a plan the order of the fixtures and
the peg moves between them. :func:`fixture_sheet` and :func:`plan_sheet` collect it
from a :class:`ranking.family.Family` (a single part is a family of one) and the
members' results; :func:`to_html` writes a printable page and :func:`to_pdf` a PDF
through matplotlib's PDF backend (one page per fixture, after the plan's overview).
"""

from __future__ import annotations

import io
import math
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from html import escape
from typing import TYPE_CHECKING, Any

from ranking.registry import DEFAULT_METRICS, STORED_NAMES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from db.reads import StoredConfiguration
    from enumerator.keys import Canonical
    from enumerator.model import Kit, Part
    from ranking.family import Family, Fixture, Held, Move, Plan
    from viz.scene import Scene, Worst

#: Metrics every sheet lists for each part (lower is better).
SHEET_METRICS = DEFAULT_METRICS

DATUM_NOTE = (
    "Datum L0: the left-plate hole in the left-most column of the left pegs and the lowest "
    "row of all pegs. Datum R0: the right-plate hole in the left-most column of the right "
    "pegs, on the same row. x runs along the rows towards the right jaw, y up the columns."
)
LEGEND = (
    "Picture: dark discs are the pegs, numbered 1-4; grey arrows the contact normals; red "
    "arrows and f1-f4 the contact forces of the worst case of the metric, per unit load; the "
    "purple arrow from the reference point (black dot) the direction of the worst load; the "
    "bracket between the plates the jaw separation sigma. The vise closes by moving the "
    "right jaw towards the left one. Lengths in {units}."
)


@dataclass(frozen=True)
class Hole:
    plate: str  # "left" | "right"
    i: int
    j: int
    x: float  # from the plate's datum
    y: float
    radius: float  # the peg's


@dataclass(frozen=True)
class PartLine:
    part: str
    theta_deg: float
    x: float
    y: float
    sigma: float
    metrics: dict[str, float | None]


@dataclass(frozen=True)
class Step:
    """One changeover step as the operator reads it."""

    heading: str
    actions: list[str]
    parts: list[str]


@dataclass
class FixturePage:
    number: int
    fixture_id: str
    key: str
    m: int
    worst: float | None
    holes: list[Hole]
    parts: list[PartLine]
    scene: Scene
    step: Step | None = None


@dataclass
class Sheet:
    kind: str  # "fixture" | "plan"
    title: str
    kit: Kit
    metric: str
    pages: list[FixturePage]
    steps: list[Step] = field(default_factory=list)
    unfixturable: list[tuple[str, str]] = field(default_factory=list)
    created: str = field(default_factory=lambda: datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"))

    @property
    def units(self) -> str:
        return self.kit.units

    def kit_text(self) -> str:
        k = self.kit
        plates = f"{k.nx} x {k.ny} holes per plate" if k.nx is not None else "unbounded plates"
        smax = "no upper limit" if k.sigma_max == float("inf") else f"{k.sigma_max:g}"
        return (
            f"{k.units}; hole spacing lx = {k.lx:g}, ly = {k.ly:g}; peg radii "
            f"{', '.join(f'{r:g}' for r in k.radii)}; {plates}; jaw separation "
            f"{k.sigma_min:g} .. {smax} ({k.units})"
        )


# --------------------------------------------------------------------------- content


def _holes(key: str, kit: Kit) -> list[Hole]:
    from enumerator.layout import parse_key

    out = []
    for p in sorted(parse_key(key).pegs, key=lambda p: (p.jaw, p.j, p.i)):
        x, y = p.position(kit)
        out.append(Hole("left" if p.jaw == "L" else "right", p.i, p.j, x, y, p.radius))
    return out


@dataclass(frozen=True)
class Member:
    """A part's configurations as its family indexes them (``Held.config``), with their
    metric arrays (:class:`~ranking.worst.WorstCase` by name, in that order) where at
    hand: stored, or read from a ranked result."""

    part: Part  # in the kit's units
    configs: Canonical
    worst: Worst | None = None


def member_of(result: Mapping[str, Any]) -> Member:
    """The :class:`Member` of a SPEC 8 result (ranked or not): the edge for files."""
    from formats.spec8 import metrics_from_spec, parse_result, ranked_metrics

    part, _kit, cc = parse_result(result)
    names = ranked_metrics(result)
    worst = metrics_from_spec(result["configurations"], names, part.rho) if names else None
    return Member(part, cc, worst)


def _page(
    number: int,
    f: Fixture,
    names: Sequence[str] | None,
    members: Mapping[str, Member],
    kit: Kit,
    metric: str,
) -> FixturePage:
    from ranking.ids import fixture_id
    from ranking.metrics import entries
    from viz.scene import config_worst, configuration_scene, family_scene

    held = [h for h in f.parts if names is None or h.part in names]
    lines, drawn = [], []
    for h in held:
        mem = members[h.part]
        wanted = tuple(dict.fromkeys((metric, *SHEET_METRICS)))
        worst = config_worst(mem.part, kit, mem.configs, h.config, wanted, mem.worst)
        mets = entries(worst, 0, mem.part.rho)
        lines.append(
            PartLine(
                h.part,
                math.degrees(h.theta),
                h.x,
                h.y,
                h.sigma,
                {n: mets[n].get("value") for n in mets},
            )
        )
        drawn.append((mem.part, mem.configs.take(slice(h.config, h.config + 1)), worst))
    fid = fixture_id(kit, f.key)
    title = f"{fid}  m={f.m}"
    if len(drawn) == 1:
        part, one, worst = drawn[0]
        scene = configuration_scene(part, kit, one, worst=worst, metric=metric, m=f.m, title=title)
    else:
        scene = family_scene(kit, [(p, one, 0) for p, one, _ in drawn], m=f.m, title=title)
    worst_value = max((h.metric for h in held), default=math.inf)
    return FixturePage(
        number,
        fid,
        f.key,
        f.m,
        worst_value if math.isfinite(worst_value) else None,
        _holes(f.key, kit),
        lines,
        scene,
    )


def _by_name(members: Sequence[Member]) -> dict[str, Member]:
    return {m.part.name: m for m in members}


def fixture_sheet(family: Family, members: Sequence[Member], fixture: Fixture) -> Sheet:
    """The sheet of one fixture with every part of ``family`` that it holds
    (``members``: the parts' configurations as the family indexes them)."""
    return _fixture_sheet(fixture, _by_name(members), family.kit, family.metric)


def _fixture_sheet(fixture: Fixture, by: Mapping[str, Member], kit: Kit, metric: str) -> Sheet:
    page = _page(1, fixture, None, by, kit, metric)
    parts = ", ".join(p.part for p in page.parts)
    return Sheet("fixture", f"Setup sheet: fixture {page.fixture_id} ({parts})", kit, metric,
                 [page])  # fmt: skip


def plan_sheet(family: Family, members: Sequence[Member], plan: Plan) -> Sheet:
    """The sheet of a changeover plan: overview, moves, then one page per fixture."""
    parts_of = [plan.parts_of(k) for k in range(len(plan.fixtures))]
    return _plan_sheet(
        list(plan.fixtures), parts_of, list(plan.moves), list(plan.unfixturable),
        _by_name(members), family.kit, family.metric, len(family.parts),
    )  # fmt: skip


def _plan_sheet(
    fixtures: Sequence[Fixture],
    parts_of: Sequence[Sequence[str]],
    moves: Sequence[Move],
    unfixturable: Sequence[tuple[str, str]],
    by: Mapping[str, Member],
    kit: Kit,
    metric: str,
    n_parts: int,
) -> Sheet:
    pages = [_page(k + 1, f, parts_of[k], by, kit, metric) for k, f in enumerate(fixtures)]
    steps = [Step(mv.heading(kit), mv.actions(kit), list(mv.parts)) for mv in moves]
    for page, step in zip(pages, steps, strict=False):
        page.step = step
    return Sheet(
        "plan",
        f"Changeover plan: {len(pages)} fixture(s) for {n_parts} part(s)",
        kit,
        metric,
        pages,
        steps=steps,
        unfixturable=list(unfixturable),
    )


# ------------------------------------------------------------- from a stored plan

#: stored configurations by row id (:func:`db.reads.configurations_with_metrics`)
StoredConfigs = Mapping[int, "StoredConfiguration"]


class _Members:
    """The members of a stored document: per part the configurations the document
    names, in the order they are first asked for."""

    def __init__(self, configs: StoredConfigs) -> None:
        self.configs = configs
        self.named: dict[str, list[int]] = {}
        self.index: dict[int, int] = {}

    def held(self, part: str, entry: Mapping[str, Any]) -> Held:
        from ranking.family import Held

        cid = int(entry["configuration_id"])
        ids = self.named.setdefault(part, [])
        if cid not in self.index:
            self.index[cid] = len(ids)
            ids.append(cid)
        metric = entry.get("metric")
        return Held(part, self.index[cid], float(entry["theta"]), float(entry["x"]),
                    float(entry["y"]), float(entry["gap_x"]), math.nan, float(entry["sigma"]),
                    math.inf if metric is None else float(metric))  # fmt: skip

    def fixture(self, doc: Mapping[str, Any]) -> Fixture:
        from ranking.family import Fixture

        held = tuple(self.held(p, e) for p, e in doc["parts"].items())
        return Fixture(doc["key"], int(doc["m"]), int(doc.get("m_max", doc["m"])), held)

    @property
    def by(self) -> dict[str, Member]:
        from enumerator.keys import Canonical
        from ranking.worst import WorstCase

        out = {}
        for part, ids in self.named.items():
            rows = [self.configs[c] for c in ids]
            worst = None
            if all(r.worst is not None for r in rows):
                names = list(rows[0].worst or {})
                worst = {n: WorstCase.concat([(r.worst or {})[n] for r in rows]) for n in names}
            cc = Canonical.concat([r.configs for r in rows])
            out[part] = Member(rows[0].part, cc, worst)
        return out


def document_ids(doc: Mapping[str, Any]) -> list[int]:
    """The configuration ids a stored family document's fixtures name (shared and plan)."""
    fixtures = [*doc.get("shared", []), *doc["plan"]["fixtures"]]
    ids = (e.get("configuration_id") for f in fixtures for e in f["parts"].values())
    return sorted({int(c) for c in ids if c is not None})


def document_plan_sheet(doc: Mapping[str, Any], kit: Kit, configs: StoredConfigs) -> Sheet:
    """:func:`plan_sheet` of a stored plan (:meth:`ranking.family.Family.document`) and
    the stored configurations it names: nothing is planned or ranked again."""
    from enumerator.layout import Peg, radius_code
    from ranking.family import Move

    members = _Members(configs)
    plan = doc["plan"]
    fixtures = [members.fixture(f) for f in plan["fixtures"]]
    parts_of = [list(f["parts"]) for f in plan["fixtures"]]

    def pegs(rows: Sequence[Mapping[str, Any]]) -> tuple[Peg, ...]:
        return tuple(
            Peg(p["jaw"], int(p["i"]), int(p["j"]), radius_code(float(p["radius"]))) for p in rows
        )

    moves = [
        Move(
            int(mv["step"]),
            fixtures[k - 1] if k else None,
            fixtures[k],
            pegs(mv["remove"]),
            pegs(mv["insert"]),
            tuple(mv["parts"]),
        )
        for k, mv in enumerate(plan["moves"])
    ]
    bad = [(u["part"], u["reason"]) for u in plan["unfixturable"]]
    n_parts = len({p for ps in parts_of for p in ps}) + len(bad)
    return _plan_sheet(fixtures, parts_of, moves, bad, members.by, kit, doc["metric"], n_parts)


def document_fixture_sheet(
    fixture: Mapping[str, Any], kit: Kit, metric: str, configs: StoredConfigs
) -> Sheet:
    """:func:`fixture_sheet` of a fixture of a stored document (``shared`` or the plan's)."""
    members = _Members(configs)
    f = members.fixture(fixture)
    return _fixture_sheet(f, members.by, kit, metric)


# --------------------------------------------------------------------------- HTML

CSS = """
body { font-family: sans-serif; margin: 1.5em; color: #111; }
h1 { font-size: 1.4em; margin-bottom: 0.2em; }
h2 { font-size: 1.15em; margin-top: 1.2em; border-bottom: 1px solid #999; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.92em; }
th, td { border: 1px solid #999; padding: 0.2em 0.55em; text-align: right; }
th { background: #eee; } td.t { text-align: left; }
.picture svg { max-width: 100%; height: auto; border: 1px solid #ccc; }
.note, .legend { font-size: 0.85em; color: #333; max-width: 60em; }
.moves li { margin: 0.25em 0; }
section.fixture { page-break-inside: avoid; }
@media print { section.fixture { page-break-before: always; } body { margin: 0.5cm; } }
"""


def _num(v: float | None, fmt: str = ".4f") -> str:
    return "-" if v is None else format(v, fmt)


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], text_cols: int = 1) -> str:
    h = "".join(f"<th>{escape(c)}</th>" for c in head)
    body = []
    for r in rows:
        cells = "".join(
            f'<td class="t">{escape(c)}</td>' if k < text_cols else f"<td>{escape(c)}</td>"
            for k, c in enumerate(r)
        )
        body.append(f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def hole_rows(page: FixturePage) -> list[list[str]]:
    return [
        [h.plate, f"({h.i},{h.j})", f"{h.x:g}", f"{h.y:g}", f"{h.radius:g}"] for h in page.holes
    ]


def hole_head(units: str) -> list[str]:
    return ["plate", "hole (col,row)", f"x [{units}]", f"y [{units}]", f"peg r [{units}]"]


def part_rows(page: FixturePage) -> list[list[str]]:
    return [
        [
            p.part,
            f"{p.theta_deg:+.3f}",
            f"{p.x:.4f}",
            f"{p.y:.4f}",
            f"{p.sigma:.4f}",
            *(_num(p.metrics.get(n), ".4g") for n in SHEET_METRICS),
        ]
        for p in page.parts
    ]


def part_head(units: str) -> list[str]:
    return [
        "part",
        "angle [deg]",
        f"x [{units}]",
        f"y [{units}]",
        f"sigma [{units}]",
        *(STORED_NAMES[n] for n in SHEET_METRICS),
    ]


def _step_html(step: Step) -> str:
    acts = "".join(f"<li>{escape(a)}</li>" for a in step.actions)
    run = escape(", ".join(step.parts))
    return (
        f'<div class="step"><b>{escape(step.heading)}</b><ul class="moves">{acts}'
        f"<li>then run {run}</li></ul></div>"
    )


def to_html(sheet: Sheet) -> str:
    """A printable, self-contained HTML page (inline SVG pictures)."""
    from viz import to_svg

    u = sheet.units
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{escape(sheet.title)}</title><style>{CSS}</style></head><body>",
        f"<h1>{escape(sheet.title)}</h1>",
        f'<p class="note">Kit: {escape(sheet.kit_text())}. Metric for choosing: '
        f"F_{escape(sheet.metric)} (contact force per unit load, lower is better). "
        f"Printed {escape(sheet.created)}.</p>",
    ]
    if sheet.kind == "plan":
        out.append("<h2>Order of fixtures and peg moves</h2>")
        for step in sheet.steps:
            out.append(_step_html(step))
        if sheet.unfixturable:
            out.append("<h2>Parts no fixture holds</h2><ul>")
            out += [f"<li>{escape(n)}: {escape(r)}</li>" for n, r in sheet.unfixturable]
            out.append("</ul>")
    for page in sheet.pages:
        out.append('<section class="fixture">')
        out.append(
            f"<h2>Fixture {page.number}: {escape(page.fixture_id)} "
            f"(placement m={page.m}, worst F_{escape(sheet.metric)} "
            f"{_num(page.worst, '.4g')})</h2>"
        )
        out.append(f'<p class="note">Layout key {escape(page.key)}</p>')
        if page.step is not None:
            out.append(_step_html(page.step))
        out.append("<h3>Holes used</h3>")
        out.append(_table(hole_head(u), hole_rows(page)))
        out.append(f'<p class="note">{escape(DATUM_NOTE)}</p>')
        out.append("<h3>Parts</h3>")
        out.append(_table(part_head(u), part_rows(page)))
        out.append(f'<div class="picture">{to_svg(page.scene)}</div>')
        out.append(f'<p class="legend">{escape(LEGEND.format(units=u))}</p>')
        out.append("</section>")
    out.append("</body></html>")
    return "\n".join(out)


# --------------------------------------------------------------------------- PDF

A4 = (8.27, 11.69)  # inches


def _text_block(fig: Figure, y: float, text: str, size: float = 9, width: int = 110) -> float:
    """Wrapped text from height ``y`` (figure fraction, top down); the height below it."""
    lines = []
    for para in text.split("\n"):
        lines += textwrap.wrap(para, width) or [""]
    for line in lines:
        fig.text(0.06, y, line, fontsize=size, va="top", family="DejaVu Sans")
        y -= size * 1.45 / 72 / A4[1]
    return y


def _fig_table(fig: Figure, y: float, head: Sequence[str], rows: Sequence[Sequence[str]]) -> float:
    row_h = 0.022
    h = row_h * (len(rows) + 1)
    ax = fig.add_axes((0.06, y - h, 0.88, h))
    ax.axis("off")
    from matplotlib.transforms import Bbox

    cells = [list(r) for r in rows] or [["-"] * len(head)]
    box = Bbox.from_bounds(0, 0, 1, 1)
    t = ax.table(cellText=cells, colLabels=list(head), cellLoc="right", bbox=box)
    t.auto_set_font_size(False)
    t.set_fontsize(8)
    for (r, c), cell in t.get_celld().items():
        if r == 0:
            cell.set_facecolor("#eeeeee")
        elif c == 0:  # names read from the left, numbers line up on the right
            cell.get_text().set_horizontalalignment("left")
            cell.PAD = 0.03
    return y - h - 0.012


def _step_text(fig: Figure, y: float, step: Step, size: float = 9.5) -> float:
    y = _text_block(fig, y, step.heading, size)
    for a in [*step.actions, f"then run {', '.join(step.parts)}"]:
        y = _text_block(fig, y, f"    - {a}", size - 0.5, 105)
    return y


def figures(sheet: Sheet) -> list[Figure]:
    """The sheet's pages as matplotlib figures (A4 portrait): for a plan its overview
    first, then one page per fixture."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from viz import to_png

    u = sheet.units
    figs = []

    def new_page(heading: str) -> tuple[Figure, float]:
        fig = Figure(figsize=A4)
        FigureCanvasAgg(fig)
        fig.text(0.06, 0.965, heading, fontsize=14, weight="bold", va="top")
        y = _text_block(fig, 0.935, f"Kit: {sheet.kit_text()}", 8.5)
        y = _text_block(
            fig,
            y,
            f"Metric for choosing: F_{sheet.metric} (contact force per unit load, lower is "
            f"better). Printed {sheet.created}.",
            8.5,
        )
        return fig, y - 0.01

    if sheet.kind == "plan":
        fig, y = new_page(sheet.title)
        y = _text_block(fig, y, "Order of fixtures and peg moves", 11)
        for step in sheet.steps:
            y = _step_text(fig, y - 0.004, step)
        if sheet.unfixturable:
            y = _text_block(fig, y - 0.01, "Parts no fixture holds", 11)
            for n, r in sheet.unfixturable:
                y = _text_block(fig, y, f"{n}: {r}", 9)
        figs.append(fig)
    for page in sheet.pages:
        heading = (
            f"Fixture {page.number}: {page.fixture_id}  (m={page.m}, worst F_{sheet.metric} "
            f"{_num(page.worst, '.4g')})"
        )
        fig, y = new_page(heading if sheet.kind == "plan" else f"{sheet.title}")
        if sheet.kind != "plan":
            y = _text_block(fig, y, heading, 10.5)
        y = _text_block(fig, y, f"Layout key {page.key}", 8)
        if page.step is not None:
            y = _step_text(fig, y, page.step, 8.5)
        y = _text_block(fig, y - 0.004, "Holes used", 10.5)
        y = _fig_table(fig, y, hole_head(u), hole_rows(page))
        y = _text_block(fig, y, DATUM_NOTE, 7.5, 130)
        y = _text_block(fig, y - 0.004, "Parts", 10.5)
        y = _fig_table(fig, y, part_head(u), part_rows(page))
        legend_h = 0.075
        img_h = max(0.2, y - 0.04 - legend_h)
        import matplotlib.image as mpimg

        png = mpimg.imread(io.BytesIO(to_png(page.scene, dpi=150)), format="png")
        ax = fig.add_axes((0.06, y - img_h - 0.005, 0.88, img_h))
        ax.imshow(png)
        ax.axis("off")
        _text_block(fig, y - img_h - 0.015, LEGEND.format(units=u), 7.5, 130)
        figs.append(fig)
    return figs


def to_pdf(sheet: Sheet) -> bytes:
    """The sheet as a PDF (matplotlib's PDF backend), a page per figure of :func:`figures`."""
    from matplotlib.backends.backend_pdf import PdfPages

    buf = io.BytesIO()
    with PdfPages(buf, metadata={"Title": sheet.title, "Creator": "fixvise"}) as pdf:
        for fig in figures(sheet):
            pdf.savefig(fig)
    return buf.getvalue()


def to_png_pages(sheet: Sheet, dpi: int = 80) -> list[bytes]:
    """The same pages as PNG images (for previews and checks)."""
    out = []
    for fig in figures(sheet):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        out.append(buf.getvalue())
    return out
