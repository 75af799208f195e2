"""DXF import (issue 7, SPEC 9): outlines, holes, exact arcs, LINE/ARC chains, splines
as inaccessible chords, recover mode, units."""

from __future__ import annotations

from pathlib import Path

import ezdxf
import numpy as np
import pytest

from fixvise.errors import InputError
from formats.dxf import read_dxf, write_profile

RECT = [(0, 0), (30, 0), (30, 20), (0, 20)]


def test_outline_and_circle_hole(tmp_path: Path) -> None:
    f = tmp_path / "p.dxf"
    write_profile(f, RECT, circles=[(8.0, 8.0, 2.0)])
    p = read_dxf(f, "P")
    assert p.units == "mm" and len(p.loops) == 2
    assert list(p.accessible[:4]) == [True] * 4 and not any(p.accessible[4:])
    hole = p.loops[1]
    r = np.hypot(*(hole - [8.0, 8.0]).T)
    assert np.allclose(r, 2.0) and len(hole) == 2  # two exact half circles (SPEC 9)
    assert p.bulges[1].tolist() == [-1.0, -1.0]  # a hole runs clockwise
    assert p.polygon.area == pytest.approx(600 - 4 * np.pi, rel=1e-8)
    assert p.meta["holes"] and p.meta["recovered"] is False


def test_bulge_arcs_are_exact_and_accessible(tmp_path: Path) -> None:
    f = tmp_path / "arc.dxf"
    # segment 1 (30,0)->(30,20) is a 90-degree arc bulging outwards
    write_profile(f, [(0, 0), (30, 0, 0.41421356), (30, 20), (0, 20)])
    p = read_dxf(f, "ARC")
    assert p.meta["dxf_segments"] == [[0], [1], [2], [3]]
    assert p.n_edges == 4 and p.is_arc.tolist() == [False, True, False, False]
    assert all(p.accessible)  # arcs are accessible by default (SPEC 9)
    r = 10 * np.sqrt(2)
    assert p.polygon.area == pytest.approx(600 + (r**2 / 2) * (np.pi / 2 - 1), rel=1e-6)
    q = read_dxf(f, "ARC", accessible=[0, 2, 3])
    assert q.accessible == (True, False, True, True)


def test_line_and_arc_entities_are_chained_into_a_loop(tmp_path: Path) -> None:
    f = tmp_path / "chain.dxf"
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4
    msp = doc.modelspace()
    at = {"layer": "PROFILE"}
    # a 30 x 20 plate with a round right end (radius 10), drawn as separate entities in
    # no particular order, one of them backwards; the joints miss by 1e-4 mm
    msp.add_line((30, 20), (0, 20), dxfattribs=at)
    msp.add_line((0, 0), (30.0001, 0), dxfattribs=at)
    msp.add_arc((30, 10), 10, -90, 90, dxfattribs=at)
    msp.add_line((0, 0), (0, 20), dxfattribs=at)
    msp.add_circle((10, 10), 3, dxfattribs={"layer": "HOLES"})
    doc.saveas(f)
    p = read_dxf(f, "CHAIN")
    assert len(p.loops[0]) == 4 and int(p.is_arc[:4].sum()) == 1 and len(p.loops) == 2
    assert p.polygon.area == pytest.approx(600 + 50 * np.pi - 9 * np.pi, rel=1e-6)
    assert p.meta["outline"].startswith("chain of 4 entities")
    # beyond the joining tolerance the chain stays open
    with pytest.raises(InputError, match="not part of a closed chain"):
        read_dxf(f, "CHAIN", join_tol_mm=1e-5)


def test_splines_stay_polygons_and_are_named(tmp_path: Path) -> None:
    f = tmp_path / "spline.dxf"
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4
    msp = doc.modelspace()
    at = {"layer": "PROFILE"}
    msp.add_line((0, 0), (30, 0), dxfattribs=at)
    msp.add_line((30, 0), (30, 20), dxfattribs=at)
    s = msp.add_spline([(30, 20), (20, 24), (10, 18), (0, 20)], dxfattribs=at)
    msp.add_line((0, 20), (0, 0), dxfattribs=at)
    doc.saveas(f)
    p = read_dxf(f, "S", chord_tol_mm=0.01)
    assert p.meta["polygonised"] == [f"SPLINE #{s.dxf.handle} on layer PROFILE"]
    chords = p.meta["dxf_segments"][2]
    assert len(chords) > 5 and not any(p.accessible[k] for k in range(p.n_edges)
                                       if p.edge_map[k][0] in chords)  # fmt: skip
    assert not p.has_arcs


def test_open_profile_is_rejected_with_the_file_and_reason(tmp_path: Path) -> None:
    f = tmp_path / "BAD.dxf"
    write_profile(f, RECT, closed=False)
    with pytest.raises(InputError, match=r"BAD\.dxf: profile on layer PROFILE is not closed"):
        read_dxf(f, "BAD")


def test_no_profile_layer_uses_the_largest_closed_loop(tmp_path: Path) -> None:
    f = tmp_path / "other.dxf"
    write_profile(f, RECT, circles=[(5, 5, 1)], profile_layer="OUTLINE")
    p = read_dxf(f, "X")
    assert len(p.loops) == 2 and abs(p.polygon.area - (600 - np.pi)) < 0.3
    with pytest.raises(InputError, match="no outline"):
        empty = tmp_path / "empty.dxf"
        doc = ezdxf.new()
        doc.header["$INSUNITS"] = 4
        doc.saveas(empty)
        read_dxf(empty, "E")


def test_a_loop_crossing_the_outline_rejects_the_part(tmp_path: Path) -> None:
    f = tmp_path / "cross.dxf"
    write_profile(f, RECT, circles=[(29.0, 10.0, 3.0)])
    with pytest.raises(InputError, match=r"CIRCLE .* crosses the outline"):
        read_dxf(f, "X")


def test_recover_mode_reads_a_damaged_file(tmp_path: Path) -> None:
    ok = tmp_path / "ok.dxf"
    write_profile(ok, RECT, circles=[(8.0, 8.0, 2.0)])
    bad = tmp_path / "damaged.dxf"
    bad.write_text(ok.read_text().replace("  0\nEOF\n", ""))  # no EOF: readfile refuses
    with pytest.raises(ezdxf.DXFStructureError):
        ezdxf.readfile(bad)
    p = read_dxf(bad, "D")
    assert p.meta["recovered"] is True and len(p.loops) == 2
    junk = tmp_path / "junk.dxf"
    junk.write_bytes(b"\x00\x01 not a dxf at all")
    with pytest.raises(InputError, match=r"junk\.dxf"):
        read_dxf(junk, "J")


def test_units_from_insunits_and_manifest(tmp_path: Path) -> None:
    inch = tmp_path / "inch.dxf"
    write_profile(inch, [(0, 0), (1.2, 0), (1.2, 0.8), (0, 0.8)], insunits=1)
    assert read_dxf(inch, "I").units == "in"
    assert read_dxf(inch, "I", units="in").units == "in"
    with pytest.raises(InputError, match=r"manifest says 'mm'.*\$INSUNITS is 1 \(inches"):
        read_dxf(inch, "I", units="mm")
    none = tmp_path / "unitless.dxf"
    write_profile(none, RECT, insunits=0)
    assert read_dxf(none, "U", units="mm").units == "mm"
    with pytest.raises(InputError, match="no units"):
        read_dxf(none, "U")
    cm = tmp_path / "cm.dxf"
    write_profile(cm, RECT, insunits=5)
    with pytest.raises(InputError, match="centimeters"):
        read_dxf(cm, "C")


def test_accessible_segment_out_of_range(tmp_path: Path) -> None:
    f = tmp_path / "p.dxf"
    write_profile(f, RECT)
    with pytest.raises(InputError, match=r"accessible edge 7 does not exist .*0\.\.3"):
        read_dxf(f, "P", accessible=[7])


def test_example_arc_dxfs_read_as_exact_arcs(examples_dir: Path) -> None:
    bulged = read_dxf(examples_dir / "arcs" / "filleted-bracket.dxf", "B")
    chained = read_dxf(examples_dir / "arcs" / "round-end-plate.dxf", "R")
    assert int(bulged.is_arc.sum()) == 2 and all(bulged.accessible)
    assert chained.meta["outline"].startswith("chain of 4 entities")
    assert chained.polygon.area == pytest.approx(1500 + 112.5 * np.pi - 16 * np.pi, rel=1e-9)
