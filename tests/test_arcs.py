"""Exact arcs in parts (SPEC 9): parsing, cleaning, sizes and the validity rules.

- Bulge geometry: the SPEC 9 radius and centre; area and centroid against shapely on
  a fine polygon; D and rho over arc points, not only vertices.
- Cleaning: two-vertex loops, reversal negating bulges, no collinear merge across an
  arc, duplicate vertices dropping their zero-length edge's bulge; results carry
  bulges and parse back to the same part.
- Errors name the loop and the edge: a NaN bulge, an arc that makes its loop cross
  itself or a hole that an arc pushes out of the outer loop.
- Validity: V2 on an arc (contact distance, angle parameter, concave R > r + eps), V3
  against arcs (the distance of SPEC 9 and inside-ness), normals at the contact for
  V5, V6 and V8.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from enumerator.arcs import bulge_arcs
from enumerator.kernels import disks_clear
from enumerator.model import parse_part
from enumerator.validity import peg_contacts
from fixvise.errors import InputError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "arcs"

# a 40 x 30 plate with two convex 5 mm fillets and a round hole of radius 4
FILLETED = {
    "name": "filleted",
    "outer": [[0, 0], [35, 0, math.tan(math.pi / 8)], [40, 5], [40, 25, math.tan(math.pi / 8)],
              [35, 30], [0, 30]],
    "holes": [[[8, 15, 1], [16, 15, 1]]],
}  # fmt: skip
# a disc of radius 20 with one flat at y = -15
FLAT = 20 * math.sqrt(1 - 0.75**2)
DISC = {
    "name": "disc",
    "outer": [[-FLAT, -15], [FLAT, -15, math.tan((2 * math.pi - 2 * math.acos(0.75)) / 4)]],
}


def test_bulge_radius_and_centre() -> None:
    a, b = np.array([[1.0, 0.0]]), np.array([[-1.0, 0.0]])
    c, r, phi = bulge_arcs(a, b, np.array([1.0]))  # a half circle, counter-clockwise
    np.testing.assert_allclose(c, [[0, 0]], atol=1e-15)
    np.testing.assert_allclose(r, [1.0])
    np.testing.assert_allclose(phi, [math.pi])
    c, r, phi = bulge_arcs(a, b, np.array([-math.tan(math.pi / 8)]))  # quarter, clockwise
    np.testing.assert_allclose(r, [math.sqrt(2)])
    np.testing.assert_allclose(c, [[0, 1]], atol=1e-12)
    assert phi[0] == pytest.approx(-math.pi / 2)


def test_area_centroid_and_sizes_are_exact() -> None:
    p = parse_part(FILLETED)
    holes = p.dense_loops(1e-7)[1:]
    fine = shapely.Polygon(p.dense_loops(1e-7)[0], holes)
    area = 40 * 30 - 2 * (25 - math.pi * 25 / 4) - math.pi * 16
    assert fine.area == pytest.approx(area, rel=1e-8)
    assert p.polygon.area == pytest.approx(area, rel=1e-8)
    np.testing.assert_allclose(p.centroid, [fine.centroid.x, fine.centroid.y], rtol=1e-8)
    d = parse_part(DISC)
    assert d.diameter == pytest.approx(40.0, rel=1e-12)  # across the circle, not the flat
    # rho and D over every boundary point: against a dense sampling of the arcs
    for q in (d, p):
        pts = np.concatenate(q.dense_loops(1e-5))
        hull = np.asarray(shapely.get_coordinates(shapely.MultiPoint(pts).convex_hull))
        assert q.rho == pytest.approx(np.linalg.norm(pts - q.centroid, axis=1).max(), abs=2e-5)
        far = np.sqrt(((hull[:, None] - hull[None]) ** 2).sum(-1)).max()
        assert q.diameter == pytest.approx(far, abs=2e-5)
    # a round end: its farthest point from o is on the arc, not a vertex
    q = parse_part({"name": "end", "outer": [[0, 0], [20, 0, 1], [20, 10], [0, 10]]})
    assert q.rho == pytest.approx(25 - q.centroid[0], rel=1e-12)
    assert q.rho > np.linalg.norm(q.vertices - q.centroid, axis=1).max() + 1e-3


def test_two_vertex_hole_is_reversed_with_negated_bulges() -> None:
    p = parse_part(FILLETED)
    np.testing.assert_array_equal(p.loops[1], [[8, 15], [16, 15]])
    np.testing.assert_array_equal(p.bulges[1], [-1, -1])
    assert p.edge_map[6:] == ((7,), (6,))
    assert p.accessible[:6] == (True,) * 6  # arcs are accessible by default
    # a reversed outer loop: edge k carries the negated bulge of input edge n - k - 1
    q = parse_part({"name": "cw", "outer": [[0, 30], [35, 30, -math.tan(math.pi / 8)],
                                             [40, 25], [40, 5, -math.tan(math.pi / 8)],
                                             [35, 0], [0, 0]]})  # fmt: skip
    assert q.polygon.area == pytest.approx(parse_part({**FILLETED, "holes": []}).polygon.area)
    assert sorted(q.edge_bulge.tolist()) == sorted([0, 0, 0, 0] + [math.tan(math.pi / 8)] * 2)


def test_result_geometry_carries_bulges_and_parses_back() -> None:
    p = parse_part(FILLETED)
    d = p.to_dict()
    assert d["outer"][1] == [35.0, 0.0, pytest.approx(math.tan(math.pi / 8))]
    assert len(d["outer"][0]) == 2
    q = parse_part(json.loads(json.dumps(d)))
    np.testing.assert_array_equal(q.edge_bulge, p.edge_bulge)
    assert all(np.array_equal(a, b) for a, b in zip(q.loops, p.loops, strict=True))
    assert p.scaled(2.0, "mm").edge_bulge.tolist() == p.edge_bulge.tolist()


def test_arcs_are_never_merged_and_duplicates_drop_their_bulge() -> None:
    # two arcs on one circle stay two edges; the straight edges beside them are kept
    p = parse_part({"name": "o", "outer": [[1, 0, 0.5], [0, 1, 0.2], [-1, 0, 0.0], [0, -1, 0.4]]})
    assert p.n_edges == 4
    # a duplicate vertex: the zero-length edge 1 and its bulge go
    q = parse_part({"name": "d", "outer": [[0, 0], [10, 0, 0.7], [10, 0, 0.3], [10, 10], [0, 10]]})
    assert q.edge_bulge.tolist() == [0.0, 0.3, 0.0, 0.0]
    # collinear straight edges merge, but not a straight edge with an arc on its line
    r = parse_part({"name": "c", "outer": [[0, 0], [5, 0], [10, 0], [10, 10], [0, 10]]})
    assert r.n_edges == 4
    s = parse_part({"name": "c", "outer": [[0, 0], [5, 0, 0.1], [10, 0], [10, 10], [0, 10]]})
    assert s.n_edges == 5


@pytest.mark.parametrize(
    "data, message",
    [
        ({"name": "n", "outer": [[0, 0], [10, 0, float("nan")], [10, 10]]},
         "outer loop: input edge 1 has a non-finite bulge"),
        # the arc on edge 0 bulges (by 2.5) through the far edge
        ({"name": "x", "outer": [[0, 0, -0.5], [10, 0], [10, 2], [0, 2]]},
         "outer loop: self-intersection: input edge 0 meets input edge 2"),
        # an arc of the hole pushes it through the outer loop
        ({"name": "h", "outer": [[0, 0], [20, 0], [20, 20], [0, 20]],
          "holes": [[[5, 5, 1], [15, 5, 0], [15, 15], [5, 15]]]},
         "hole 0"),
        ({"name": "z", "outer": [[0, 0], [10, 0]]}, "outer loop: needs at least 3 vertices"),
        ({"name": "t", "outer": [[0, 0], [10, 0, 0, 1]]}, "vertex 1 must be [x, y] numbers"),
    ],
)  # fmt: skip
def test_bad_arcs_are_rejected_naming_loop_and_edge(data: dict, message: str) -> None:
    with pytest.raises(InputError) as exc:
        parse_part(data)
    assert message in str(exc.value), str(exc.value)


def test_concave_arc_contact_and_narrow_arc() -> None:
    # a slot-ended plate: the right end is a concave half circle of radius 5
    p = parse_part({"name": "u", "outer": [[0, 0], [30, 0], [30, 10, -1], [30, 20],
                                            [0, 20]]})  # fmt: skip
    e = int(np.flatnonzero(p.is_arc)[0])
    c, R = p.arc_centre[e], p.arc_radius[e]
    assert R == pytest.approx(5.0)
    r = 2.0
    cp = c + (R - r) * np.array([[-1.0, 0.0]])  # a peg inside the concave arc, touching it
    off, u, point, normal = peg_contacts(p, np.array([e]), cp, np.array([r]))
    assert abs(off[0]) < 1e-12 and 0 < u[0] < 1
    np.testing.assert_allclose(point[0], c + R * np.array([-1.0, 0.0]))
    np.testing.assert_allclose(normal[0], [1.0, 0.0])  # outward: away from the material
    clear = disks_clear(cp[None], np.array([[r]]), p.edge_a, p.edge_b, p.tol.eps, p.arc_tuple())
    assert clear[0]
    # the same peg on the arc's chord polygon would sit inside the material
    assert not disks_clear(cp[None], np.array([[r]]), p.edge_a, p.edge_b, p.tol.eps)[0]
    # a peg a little bigger than the distance allows overlaps the arc
    assert not disks_clear(cp[None], np.array([[r + 1e-3]]), p.edge_a, p.edge_b, p.tol.eps,
                           p.arc_tuple())[0]  # fmt: skip


def test_convex_arc_distance_uses_nearer_end_outside_the_arc() -> None:
    p = parse_part(DISC)
    e = int(np.flatnonzero(p.is_arc)[0])
    # below the flat, beyond the arc's angular range: its distance is to the flat
    q = np.array([[0.0, -18.0]])
    ok = disks_clear(q[None], np.array([[2.9]]), p.edge_a, p.edge_b, p.tol.eps, p.arc_tuple())
    assert ok[0]
    assert not disks_clear(q[None], np.array([[3.1]]), p.edge_a, p.edge_b, p.tol.eps,
                           p.arc_tuple())[0]  # fmt: skip
    # a peg on the circle's top touches the arc with the radial normal
    cp = np.array([[0.0, 23.0]])
    off, u, _, normal = peg_contacts(p, np.array([e]), cp, np.array([3.0]))
    assert abs(off[0]) < 1e-12 and 0 < u[0] < 1
    np.testing.assert_allclose(normal[0], [0, 1], atol=1e-15)


def test_example_arc_parts_parse() -> None:
    for name in ("filleted-bracket", "flanged-disc", "plate-round-hole"):
        p = parse_part(json.loads((EXAMPLES / f"{name}.json").read_text()))
        assert p.has_arcs and all(p.accessible)


def test_arc_result_contacts_and_picture() -> None:
    """An enumerated arc result: ranking's contacts lie on the arcs with radial normals
    (SPEC 9), and the picture draws the arc as an arc (chords within 1e-4 D)."""
    from enumerator.fast import enumerate_fast
    from enumerator.model import parse_kit
    from enumerator.result import collect
    from formats.spec8 import build_result, parse_result
    from ranking.contacts import contacts_from_result
    from viz.scene import configuration_scene

    small = 9 * math.sqrt(1 - (6 / 9) ** 2)
    disc = {
        "name": "d",
        "outer": [[-small, -6], [small, -6, math.tan((2 * math.pi - 2 * math.acos(6 / 9)) / 4)]],
    }
    part = parse_part(disc)
    kit = parse_kit({"lx": 8.0, "ly": 8.0, "radii": [2.0]})
    result = build_result(part, kit, collect(part, kit, enumerate_fast(part, kit)))
    cs, got = contacts_from_result(result)
    e = np.array([[p["edge"] for p in c["pegs"]] for c in result["configurations"]])
    on_arc = got.is_arc[e]
    assert on_arc.any()
    c = got.arc_centre[e]
    radial = cs.points - c
    r = np.linalg.norm(radial, axis=-1)
    assert np.allclose(r[on_arc], 9.0)
    # the push is -n = -(p - c)/R on a convex arc
    assert np.allclose(cs.normals[on_arc], -(radial / r[..., None])[on_arc], atol=1e-9)
    scene = configuration_scene(*parse_result(result))
    part_shape = next(s for s in scene.shapes if s.css == "part")
    assert len(part_shape.points) == 2 and part_shape.bulges[1] > 0  # the arc, not chords
    assert len(part_shape.extent) > 50  # its extent: chords within 1e-4 D


def test_pictures_draw_arcs_as_arcs() -> None:
    """SVG draws an arc edge with an ``A`` command of the arc's radius (a round hole as
    two half circles); PNG renders through matplotlib arc paths."""
    import re

    from enumerator.fast import enumerate_fast
    from enumerator.model import parse_kit
    from enumerator.result import collect
    from formats.spec8 import build_result, parse_result
    from viz.render import _mpl_arc_path, to_png, to_svg
    from viz.scene import configuration_scene

    part = parse_part(
        {"name": "ring", "outer": [[0, 0], [24, 0], [24, 18], [0, 18]],
         "holes": [[[6, 9, 1], [18, 9, 1]]]}
    )  # fmt: skip
    kit = parse_kit({"lx": 10.0, "ly": 10.0, "radii": [2.0]})
    result = build_result(part, kit, collect(part, kit, enumerate_fast(part, kit)))
    scene = configuration_scene(*parse_result(result))
    svg = to_svg(scene)
    hole = re.search(r'<path d="([^"]*)"[^>]*class="hole-cut"', svg)
    assert hole is not None
    arcs = re.findall(r"A ([0-9.]+) ([0-9.]+) 0 (\d) (\d)", hole.group(1))
    assert len(arcs) == 2
    shape = next(s for s in scene.shapes if s.css == "hole-cut")
    # both radii equal the hole's (6 mm) at the picture's scale; half circles: not large
    r_px = {float(a[0]) for a in arcs}
    assert len(r_px) == 1 and all(a[2] == "0" for a in arcs)
    (cx, cy), (dx, dy) = shape.points
    assert math.isclose(math.hypot(dx - cx, dy - cy), 12.0)
    path = _mpl_arc_path(shape.points, shape.bulges)
    pts = np.array([bez(u) for bez, _ in path.iter_bezier() for u in (0.25, 0.5)])
    centre = np.mean(np.array(shape.points), axis=0)
    assert np.allclose(np.linalg.norm(pts - centre, axis=1), 6.0, atol=1e-2)
    assert to_png(scene)[:4] == b"\x89PNG"
