"""Parts and kits: loading, cleaning per SPEC 1.1, unit conversion, bad input (SPEC 7)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from enumerator.model import Part, build_part, parse_kit, parse_part
from fixvise.errors import InputError
from formats.jsonfile import load_kit, load_part

SQUARE = [[0, 0], [10, 0], [10, 10], [0, 10]]
KIT = {"lx": 10, "ly": 10, "radii": [2.5]}


def part(**fields) -> Part:
    return parse_part({"name": "p", **fields})


def edge_map(p: Part) -> list[list[int]]:
    """edge_map with each entry sorted (SPEC 1.1 fixes the set, not an order)."""
    return [sorted(e) for e in p.edge_map]


def signed_area(loop: np.ndarray) -> float:
    x, y = loop[:, 0], loop[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


# ------------------------------------------------------------------ example files


def test_every_project_example_loads(examples_dir: Path) -> None:
    parts = sorted((examples_dir / "parts").glob("*.json"))
    kits = sorted((examples_dir / "kits").glob("*.json"))
    assert parts and kits
    for f in parts:
        p = load_part(f)
        assert p.name == json.loads(f.read_text())["name"]
        assert p.n_edges >= 3 and p.accessible_edges.size > 0
        assert p.polygon.is_valid and p.polygon.area > 0
    for f in kits:
        k = load_kit(f)
        assert k.lx > 0 and k.ly > 0 and k.radii


def test_every_shared_example_loads(shared_examples: Path) -> None:
    parts = sorted((shared_examples / "parts").glob("*.json"))
    kits = sorted((shared_examples / "kits").glob("*.json"))
    kits += sorted(shared_examples.glob("*/kit.json"))
    assert parts and kits
    failures = []
    for f in parts:
        try:
            p = load_part(f)
            assert p.polygon.is_valid and p.polygon.area > 0
        except (InputError, AssertionError) as exc:
            failures.append(f"{f.name}: {exc}")
    for f in kits:
        try:
            load_kit(f)
        except InputError as exc:
            failures.append(f"{f}: {exc}")
    assert not failures, failures


def test_loaded_loops_are_oriented_and_normals_point_out(examples_dir: Path) -> None:
    files = sorted((examples_dir / "parts").glob("*.json"))
    for f in files:
        p = load_part(f)
        assert signed_area(p.loops[0]) > 0
        assert all(signed_area(h) < 0 for h in p.loops[1:])
        # a point just outside each edge's midpoint (along nu) is not material
        mid = 0.5 * (p.edge_a + p.edge_b)
        for m, n in zip(mid, p.edge_normal, strict=True):
            out = m + 1e-6 * p.diameter * n
            inside = m - 1e-6 * p.diameter * n
            assert not p.polygon.contains(_pt(out)) and p.polygon.contains(_pt(inside))


def _pt(xy: np.ndarray):
    import shapely

    return shapely.Point(float(xy[0]), float(xy[1]))


# ------------------------------------------------------------------ cleaning (SPEC 1.1)


def test_repeated_vertex_and_closing_duplicate() -> None:
    outer = [[0, 0], [10, 0], [10, 0], [10, 8], [0, 8], [0, 0]]
    p = part(outer=outer)
    np.testing.assert_array_equal(p.loops[0], [[0, 0], [10, 0], [10, 8], [0, 8]])
    assert edge_map(p) == [[0], [1, 2], [3], [4, 5]]
    assert p.input_edge_count == 6
    assert p.accessible == (True, True, True, True)
    # a merged edge is accessible only if every input edge it covers is
    p = part(outer=outer, accessible=[0, 2, 3, 4, 5])
    assert p.accessible == (True, False, True, True)
    p = part(outer=outer, accessible=[0, 1, 2, 3, 4])
    assert p.accessible == (True, True, True, False)


def test_repeated_vertex_within_eps() -> None:
    p = part(outer=[[0, 0], [10, 0], [10 + 1e-12, 1e-12], [10, 8], [0, 8]])
    np.testing.assert_array_equal(p.loops[0], [[0, 0], [10, 0], [10, 8], [0, 8]])
    assert edge_map(p) == [[0], [1, 2], [3], [4]]
    # a vertex well outside eps is kept (and then merged as collinear or not)
    p = part(outer=[[0, 0], [10, 0], [10, 1e-3], [10, 8], [0, 8]])
    assert len(p.loops[0]) == 4
    assert edge_map(p) == [[0], [1, 2], [3], [4]]


def test_collinear_merge_with_vertex_zero_merged_away() -> None:
    # v0 = (5, 0) lies on the bottom edge: it is dropped and the cleaned loop starts
    # at v1, the first input vertex that survives
    outer = [[5, 0], [10, 0], [10, 10], [6, 10], [0, 10], [0, 0]]
    p = part(outer=outer, accessible=[0, 1, 2, 3, 4, 5])
    np.testing.assert_array_equal(p.loops[0], [[10, 0], [10, 10], [0, 10], [0, 0]])
    assert edge_map(p) == [[1], [2, 3], [4], [0, 5]]
    assert p.accessible == (True, True, True, True)
    p = part(outer=outer, accessible=[1, 2, 4, 5])
    assert p.accessible == (True, False, True, False)


def test_collinear_but_reversing_vertex_is_not_merged() -> None:
    # (10, 0) -> (5, 0) turns back: not "pointing the same way"; the spike is invalid
    with pytest.raises(InputError, match=r"outer loop: self-intersection"):
        part(outer=[[0, 0], [10, 0], [5, 0], [5, 5]])


def test_nearly_collinear_vertex_is_kept() -> None:
    p = part(outer=[[0, 0], [5, 1e-6], [10, 0], [10, 10], [0, 10]])
    assert len(p.loops[0]) == 5
    assert edge_map(p) == [[0], [1], [2], [3], [4]]


def test_clockwise_outer_is_reversed_from_v0() -> None:
    outer = [[0, 0], [0, 8], [10, 8], [10, 0]]  # clockwise
    p = part(outer=outer, accessible=[0, 1])
    # [v0, v3, v2, v1]
    np.testing.assert_array_equal(p.loops[0], [[0, 0], [10, 0], [10, 8], [0, 8]])
    assert edge_map(p) == [[3], [2], [1], [0]]
    assert p.accessible == (False, False, True, True)
    np.testing.assert_allclose(p.edge_normal, [[0, -1], [1, 0], [0, 1], [-1, 0]], atol=1e-15)


def test_clockwise_outer_with_merge_and_duplicate() -> None:
    # clockwise; v0 = (0, 4) is collinear (dropped), v5 repeats v4
    outer = [[0, 4], [0, 8], [10, 8], [10, 0], [0, 0], [0, 0]]
    p = part(outer=outer)
    # cleaned before re-orientation: [v1, v2, v3, v4]; reversed: [v1, v4, v3, v2]
    np.testing.assert_array_equal(p.loops[0], [[0, 8], [0, 0], [10, 0], [10, 8]])
    assert edge_map(p) == [[0, 4, 5], [3], [2], [1]]


def test_counter_clockwise_hole_is_reversed() -> None:
    outer = [[0, 0], [20, 0], [20, 20], [0, 20]]
    hole = [[5, 5], [10, 5], [10, 10], [5, 10]]  # counter-clockwise: wrong for a hole
    p = part(outer=outer, holes=[hole])
    np.testing.assert_array_equal(p.loops[1], [[5, 5], [5, 10], [10, 10], [10, 5]])
    assert edge_map(p) == [[0], [1], [2], [3], [7], [6], [5], [4]]
    # default accessibility: the outer edges only
    assert p.accessible == (True,) * 4 + (False,) * 4
    p = part(outer=outer, holes=[hole], accessible=[0, 7])
    assert p.accessible == (True, False, False, False, True, False, False, False)
    # hole normals point into the hole, away from the material
    np.testing.assert_allclose(p.edge_normal[4], [1, 0], atol=1e-15)
    assert signed_area(p.loops[1]) < 0


def test_clockwise_hole_is_kept() -> None:
    outer = [[0, 0], [20, 0], [20, 20], [0, 20]]
    hole = [[5, 5], [5, 10], [10, 10], [10, 5]]
    p = part(outer=outer, holes=[hole])
    np.testing.assert_array_equal(p.loops[1], hole)
    assert edge_map(p)[4:] == [[4], [5], [6], [7]]


def test_hole_cleaning_uses_input_numbering() -> None:
    outer = [[0, 0], [20, 0], [20, 20], [0, 20], [0, 20]]  # 5 input edges
    hole = [[7, 5], [5, 5], [5, 10], [10, 10], [10, 5]]  # CW; v0 collinear
    p = part(outer=outer, holes=[hole], accessible=[5, 6, 7, 8, 9])
    np.testing.assert_array_equal(p.loops[1], [[5, 5], [5, 10], [10, 10], [10, 5]])
    assert edge_map(p) == [[0], [1], [2], [3, 4], [6], [7], [8], [5, 9]]
    assert p.accessible == (False,) * 4 + (True,) * 4


def test_arc_edges_are_not_accessible_by_default() -> None:
    p = build_part("arc", "mm", np.array(SQUARE, float), arc_edges=[2])
    assert p.accessible == (True, True, False, True)
    p = build_part("arc", "mm", np.array(SQUARE, float), accessible=[2], arc_edges=[2])
    assert p.accessible == (False, False, True, False)


def test_reference_point_and_diameter() -> None:
    p = part(outer=[[0, 0], [20, 0], [20, 20], [0, 20]], holes=[[[2, 2], [2, 6], [6, 6], [6, 2]]])
    # centroid of the material: (400*(10,10) - 16*(4,4)) / 384
    np.testing.assert_allclose(p.centroid, (np.array([4000.0, 4000]) - 64) / 384)
    assert p.diameter == pytest.approx(20 * math.sqrt(2))


# ------------------------------------------------------------------ units


def test_inch_part_converted_to_mm() -> None:
    p = part(
        units="in", outer=[[0, 0], [1, 0], [1, 0.5]], keepout=[[[0.6, 0.1], [0.9, 0.1], [0.9, 0.2]]]
    )
    q = p.in_units("mm")
    assert q.units == "mm"
    np.testing.assert_allclose(q.loops[0], [[0, 0], [25.4, 0], [25.4, 12.7]])
    np.testing.assert_allclose(q.keepouts[0], np.array(p.keepouts[0]) * 25.4)
    assert q.diameter == pytest.approx(25.4 * p.diameter)
    assert q.tol.eps == pytest.approx(25.4 * p.tol.eps)
    assert q.edge_map == p.edge_map and q.accessible == p.accessible
    back = q.in_units("in")
    np.testing.assert_allclose(back.loops[0], p.loops[0], rtol=1e-15)
    assert p.in_units("in") is p


def test_kit_defaults_filled() -> None:
    k = parse_kit(KIT)
    assert (k.units, k.nx, k.ny, k.sigma_min, k.sigma_max) == ("mm", None, None, 10.0, math.inf)
    assert k.to_dict()["sigma_max"] is None
    k = parse_kit({**KIT, "units": "in", "nx": 4, "ny": 3, "sigma_min": 2, "sigma_max": 40})
    assert (k.units, k.nx, k.ny, k.sigma_min, k.sigma_max) == ("in", 4, 3, 2.0, 40.0)


# ------------------------------------------------------------------ bad parts

BAD_PARTS = [
    # self-intersection names the edges that meet
    (
        {"outer": [[0, 0], [10, 10], [10, 0], [0, 10]]},
        r"outer loop: self-intersection: input edge (0 meets input edge 2|2 meets input edge 0)",
    ),
    (
        {"outer": [[0, 0], [10, 0], [10, 10], [5, -5], [0, 10]]},
        r"outer loop: self-intersection: input edge (0 meets input edge 2|2 meets input edge 0)",
    ),
    (
        {
            "outer": [[0, 0], [20, 0], [20, 20], [0, 20]],
            "holes": [[[2, 2], [8, 8], [8, 2], [2, 8]]],
        },
        r"hole 0: self-intersection: input edge (4 meets input edge 6|6 meets input edge 4)",
    ),
    # holes outside, crossing or touching the outer loop
    (
        {"outer": SQUARE, "holes": [[[20, 20], [22, 20], [22, 22]]]},
        r"hole 0: vertex 0 \(20, 20\) is not strictly inside the outer loop",
    ),
    (
        {"outer": SQUARE, "holes": [[[5, 5], [5, 6], [15, 6], [15, 5]]]},
        r"hole 0: vertex 2 \(15, 6\) is not strictly inside the outer loop",
    ),
    (
        {
            "outer": [[0, 0], [10, 0], [10, 10], [5, 2], [0, 10]],
            "holes": [[[2, 4], [8, 4], [8, 5], [2, 5]]],
        },
        r"hole 0: crosses or touches the outer loop",
    ),
    (
        {"outer": SQUARE, "holes": [[[0, 5], [3, 4], [3, 6]]]},
        r"hole 0: vertex 0 \(0, 5\) is not strictly inside the outer loop",
    ),
    (
        {
            "outer": [[0, 0], [10, 0], [10, 10], [5, 5], [0, 10]],
            "holes": [[[4, 3], [5, 4.999999999999], [6, 3]]],
        },
        r"hole 0: crosses or touches the outer loop",
    ),
    # holes touching or overlapping each other
    (
        {
            "outer": SQUARE,
            "holes": [[[2, 2], [2, 4], [4, 4], [4, 2]], [[4, 2], [4, 4], [6, 4], [6, 2]]],
        },
        r"hole 1: touches hole 0",
    ),
    (
        {
            "outer": SQUARE,
            "holes": [[[2, 2], [2, 4], [4, 4], [4, 2]], [[4, 4], [4, 6], [6, 6], [6, 4]]],
        },
        r"hole 1: touches hole 0",
    ),
    (
        {
            "outer": SQUARE,
            "holes": [[[2, 2], [2, 4], [4, 4], [4, 2]], [[3, 2], [3, 4], [6, 4], [6, 2]]],
        },
        r"hole 1: overlaps hole 0",
    ),
    (
        {
            "outer": SQUARE,
            "holes": [[[1, 1], [1, 9], [9, 9], [9, 1]], [[3, 3], [3, 4], [4, 4], [4, 3]]],
        },
        r"hole 1: is nested with hole 0",
    ),
    # zero area, too few vertices
    ({"outer": [[0, 0], [1, 0], [2, 0]]}, r"outer loop: zero area"),
    ({"outer": [[0, 0], [2, 0], [1, 0], [3, 0]]}, r"outer loop: zero area"),
    ({"outer": SQUARE, "holes": [[[1, 1], [2, 2], [3, 3]]]}, r"hole 0: zero area"),
    ({"outer": [[0, 0], [1, 0]]}, r"outer loop: needs at least 3 vertices, got 2"),
    ({"outer": SQUARE, "holes": [[[1, 1], [2, 2]]]}, r"hole 0: needs at least 3 vertices, got 2"),
    ({"outer": [[0, 0], [1, 0], [0, 0]]}, r"outer loop: fewer than 3 distinct vertices"),
    ({"outer": [[0, 0], [1, 0], [1, 0], [0, 0]]}, r"outer loop: fewer than 3 distinct vertices"),
    # non-finite coordinates name the loop and the vertex
    (
        {"outer": [[0, 0], [1, 0], [math.nan, 1]]},
        r"outer loop: vertex 2 has a non-finite coordinate",
    ),
    (
        {"outer": [[0, 0], [math.inf, 0], [1, 1]]},
        r"outer loop: vertex 1 has a non-finite coordinate",
    ),
    (
        {"outer": SQUARE, "holes": [[[2, 2], [2, 4], [4, 4]], [[5, 5], [-math.inf, 5], [6, 6]]]},
        r"hole 1: vertex 1 has a non-finite coordinate",
    ),
    (
        {"outer": SQUARE, "keepout": [[[1, 1], [2, 1], [math.nan, 2]]]},
        r"keepout 0: vertex 2 has a non-finite coordinate",
    ),
    ({"outer": [[0, 0], [1, 0], [1]]}, r"outer loop: vertex 2 must be \[x, y\] numbers"),
    ({"outer": [[0, 0], [1, 0], ["1", 1]]}, r"outer loop: vertex 2 must be \[x, y\] numbers"),
    # accessible-edge indices
    (
        {"outer": SQUARE, "accessible": [0, 4]},
        r"accessible edge 4 does not exist \(input edges are 0..3\)",
    ),
    ({"outer": SQUARE, "accessible": [-1]}, r"accessible edge -1 does not exist"),
    ({"outer": SQUARE, "accessible": [1.5]}, r"accessible edge 1.5 is not an edge index"),
    ({"outer": SQUARE, "accessible": [True]}, r"accessible edge True is not an edge index"),
    ({"outer": SQUARE, "accessible": "all"}, r"'accessible' must be a list"),
    (
        {"outer": SQUARE, "holes": [[[2, 2], [2, 4], [4, 4]]], "accessible": [7]},
        r"accessible edge 7 does not exist \(input edges are 0..6\)",
    ),
    # units and fields
    ({"outer": SQUARE, "units": "cm"}, r"units must be 'mm' or 'in', got 'cm'"),
    ({"outer": SQUARE, "colour": "red"}, r"unknown field\(s\) colour; known fields: accessible"),
    (
        {"outer": SQUARE, "acessible": [0]},
        r"unknown field\(s\) acessible \(did you mean 'accessible'\?\)",
    ),
]


@pytest.mark.parametrize(("fields", "message"), BAD_PARTS)
def test_bad_part_is_rejected_with_its_reason(fields: dict, message: str) -> None:
    with pytest.raises(InputError, match=message) as info:
        part(**fields)
    assert str(info.value).startswith(("part 'p': ", "part: "))
    assert "\n" not in str(info.value)


def test_bad_part_names() -> None:
    with pytest.raises(InputError, match=r"'name' must be a non-empty string"):
        parse_part({"outer": SQUARE})
    with pytest.raises(InputError, match=r"missing 'outer'"):
        parse_part({"name": "x"})
    with pytest.raises(InputError, match=r"expected a JSON object"):
        parse_part([SQUARE])


def test_nan_from_json_text(tmp_path: Path) -> None:
    f = tmp_path / "nan.json"
    f.write_text('{"name": "n", "outer": [[0, 0], [1, 0], [1, NaN]]}')
    with pytest.raises(InputError, match=r"outer loop: vertex 2 has a non-finite coordinate"):
        load_part(f)
    f.write_text('{"name": "n", "outer": [[0, 0], [1, 0], [Infinity, 1]]}')
    with pytest.raises(InputError, match=r"outer loop: vertex 2 has a non-finite coordinate"):
        load_part(f)


def test_build_part_rejects_non_finite_arrays() -> None:
    with pytest.raises(InputError, match=r"outer loop: vertex 1 is not finite"):
        build_part("x", "mm", np.array([[0, 0], [np.nan, 0], [1, 1]]))


# ------------------------------------------------------------------ bad kits

BAD_KITS = [
    ({**KIT, "lx": 0}, r"hole spacing lx must be positive, got 0"),
    ({**KIT, "ly": -1}, r"hole spacing ly must be positive, got -1"),
    ({"ly": 1, "radii": [1]}, r"missing hole spacing lx"),
    ({**KIT, "lx": math.nan}, r"lx must be finite"),
    ({**KIT, "lx": "10"}, r"lx must be a number"),
    ({**KIT, "radii": [1, 0]}, r"radii\[1\] must be positive, got 0"),
    ({**KIT, "radii": [-2]}, r"radii\[0\] must be positive, got -2"),
    ({**KIT, "radii": []}, r"radii must be a non-empty list"),
    ({**KIT, "radii": 2.5}, r"radii must be a non-empty list"),
    ({**KIT, "radii": [1.0000001]}, r"radii\[0\] = 1.0000001 has more than 6 decimals"),
    ({**KIT, "nx": 3}, r"nx and ny are given together or not at all"),
    ({**KIT, "ny": 3}, r"nx and ny are given together or not at all"),
    ({**KIT, "nx": 0, "ny": 3}, r"nx must be at least 1, got 0"),
    ({**KIT, "nx": 2, "ny": 2.5}, r"ny must be a whole number"),
    (
        {**KIT, "sigma_min": 30, "sigma_max": 35},
        r"sigma_max \(35\) must be at least sigma_min \+ lx \(30 \+ 10\)",
    ),
    ({**KIT, "sigma_max": 15}, r"sigma_max \(15\) must be at least sigma_min \+ lx \(10 \+ 10\)"),
    ({**KIT, "sigma_min": -1}, r"sigma_min must not be negative"),
    ({**KIT, "units": "cm"}, r"units must be 'mm' or 'in', got 'cm'"),
    ({**KIT, "pitch": 3}, r"unknown field\(s\) pitch; known"),
    ({**KIT, "sigma_mx": 30}, r"unknown field\(s\) sigma_mx \(did you mean 'sigma_max'\?\)"),
]


@pytest.mark.parametrize(("data", "message"), BAD_KITS)
def test_bad_kit_is_rejected_with_its_reason(data: dict, message: str) -> None:
    with pytest.raises(InputError, match=message) as info:
        parse_kit(data)
    assert str(info.value).startswith("kit: ")


def test_kit_sigma_max_exactly_sigma_min_plus_lx_is_accepted() -> None:
    k = parse_kit({**KIT, "sigma_min": 30, "sigma_max": 40})
    assert (k.sigma_min, k.sigma_max) == (30.0, 40.0)


def test_missing_and_malformed_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"part file .*nope.json.* does not exist"):
        load_part(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"lx": 1,')
    with pytest.raises(InputError, match=r"kit file .*bad.json.* is not valid JSON"):
        load_kit(bad)
