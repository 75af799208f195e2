"""DXF import (issue 7): outlines, holes, arcs as chords, recover mode, units."""

from __future__ import annotations

from pathlib import Path

import ezdxf
import numpy as np
import pytest

from enumerator.model import InputError
from jobs.dxf import read_dxf, write_profile

RECT = [(0, 0), (30, 0), (30, 20), (0, 20)]


def test_outline_and_circle_hole(tmp_path: Path) -> None:
    f = tmp_path / "p.dxf"
    write_profile(f, RECT, circles=[(8.0, 8.0, 2.0)])
    p = read_dxf(f, "P")
    assert p.units == "mm" and len(p.loops) == 2
    assert list(p.accessible[:4]) == [True] * 4 and not any(p.accessible[4:])
    hole = p.loops[1]
    r = np.hypot(*(hole - [8.0, 8.0]).T)
    assert np.allclose(r, 2.0)  # vertices on the circle
    # chords within the tolerance: sagitta = r (1 - cos(pi / n)) <= 0.05
    n = len(hole)
    assert 2.0 * (1 - np.cos(np.pi / n)) <= 0.05 + 1e-12
    assert p.meta["holes"] and p.meta["recovered"] is False


def test_bulge_arc_chords_are_not_accessible_unless_named(tmp_path: Path) -> None:
    f = tmp_path / "arc.dxf"
    # segment 1 (30,0)->(30,20) is a 90-degree arc bulging outwards
    write_profile(f, [(0, 0), (30, 0, 0.41421356), (30, 20), (0, 20)])
    p = read_dxf(f, "ARC", chord_tol_mm=0.01)
    seg = p.meta["dxf_segments"]
    assert (
        len(seg) == 4 and len(seg[1]) > 5 and [len(s) for s in (seg[0], seg[2], seg[3])] == [1] * 3
    )
    acc = {e for k, cov in enumerate(p.edge_map) if p.accessible[k] for e in cov}
    assert acc == {seg[0][0], seg[2][0], seg[3][0]}
    # the arc bulges out of the chord's line x = 30
    assert p.loops[0][:, 0].max() > 30 + 1.0
    # named: all of its chords become accessible
    q = read_dxf(f, "ARC", chord_tol_mm=0.01, accessible=[1])
    acc_q = {e for k, cov in enumerate(q.edge_map) if q.accessible[k] for e in cov}
    assert acc_q == set(seg[1])
    # a finer tolerance gives more chords
    fine = read_dxf(f, "ARC", chord_tol_mm=0.001)
    assert len(fine.meta["dxf_segments"][1]) > len(seg[1])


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
