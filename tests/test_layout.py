"""Layout keys (SPEC 3): the one format, its parser, widths, placements, peg moves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from enumerator.layout import (
    Layout,
    LayoutKeyError,
    Peg,
    format_key,
    key_strings,
    parse_key,
    peg_move_count,
    peg_moves,
    placement_range,
    split_placement,
    v7_gap,
)
from enumerator.model import parse_kit
from fixvise.errors import InputError

R = 2_500_000  # radius 2.5 in key units
K1 = f"L:0,0,{R};0,1,{R}|R:0,0,{R};0,1,{R}"
K2 = f"L:0,0,{R};1,1,{R}|R:0,0,{R};0,2,{R}"
K3 = "L:0,0,1000000;1,0,1000000;1,2,750000|R:0,1,1000000"  # Type II
KIT = parse_kit({"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5]})


def test_parse_key_pegs_and_spans() -> None:
    p = parse_key(K3)
    assert p.type == "II" and parse_key(K1).type == "I"
    assert p.slots == (
        ("L", 0, 0, 1000000),
        ("L", 1, 0, 1000000),
        ("L", 1, 2, 750000),
        ("R", 0, 1, 1000000),
    )
    assert p.slots[2].radius == 0.75 and str(p.slots[2]) == "L(1,2) r=0.75"
    assert (p.width_left, p.width_right, p.height) == (2, 1, 3)
    lay = parse_key(K2)
    assert (lay.width_left, lay.width_right) == (2, 1)
    assert Peg("L", 1, 1, R) in lay.pegs


@pytest.mark.parametrize(
    ("bad", "fault"),
    [
        ("", "expected 'L:"),
        ("x", "expected 'L:"),
        ("R:0,0,1|L:0,1,1", "expected 'L:"),
        ("L:0,0,1|R:", "is not 'i,j,R'"),
        ("L:0,0,1;0,1,1;0,2,1;0,3,1|R:0,0,1", "4 left and 1 right"),
        ("L:0,0,1|R:0,0,1", "1 left and 1 right"),
        ("L:0,0,a;0,1,1|R:0,0,1;0,1,1", "not integers"),
        ("L:0,0,0;0,1,1|R:0,0,1;0,1,1", "radius 0"),
        ("L:0,1,1;0,0,1|R:0,0,1;0,1,1", "not sorted"),
        ("L:1,0,1;2,0,1|R:0,0,1;0,1,1", "smallest column"),
        ("L:0,1,1;0,2,1|R:0,1,1;0,2,1", "smallest row"),
        ("L:0,0,1;0,0,2|R:0,0,1;1,0,1", "share a hole"),
    ],
)
def test_a_bad_key_names_itself_the_fault_and_where(bad: str, fault: str) -> None:
    with pytest.raises(LayoutKeyError, match=fault) as err:
        parse_key(bad, where="result of part 'a': configuration 3")
    assert isinstance(err.value, InputError)
    assert str(err.value).startswith(f"result of part 'a': configuration 3: layout key {bad!r}")


def test_a_key_that_is_not_a_string() -> None:
    with pytest.raises(LayoutKeyError, match="must be a string"):
        parse_key(None)


def test_format_and_parse_round_trip_the_enumerators_keys() -> None:
    # two configurations: Type I and Type II, pegs given out of key order
    right = np.array([[True, False, True, False], [False, True, False, False]])
    pat = np.array([[[0, 1], [1, 0], [0, 0], [0, 2]], [[1, 2], [0, 1], [1, 0], [0, 0]]])
    rcode = np.array([[5, 5, 7, 5], [750000, 1000000, 1000000, 1000000]])
    keys, order = key_strings(right, pat, rcode)
    assert list(keys) == ["L:0,2,5;1,0,5|R:0,0,7;0,1,5", K3]
    for k, key in enumerate(keys):
        lay = parse_key(key)
        got = [(bool(right[k, q]), *pat[k, q], rcode[k, q]) for q in order[k]]
        assert got == [(p.jaw == "R", p.i, p.j, p.r) for p in lay.slots]
        left = [(p.i, p.j, p.r) for p in lay.left]
        assert format_key(reversed(left), [(p.i, p.j, p.r) for p in lay.right]) == key
    assert isinstance(parse_key(K1), Layout)


def test_peg_moves_count_holes_used_by_one_layout_only() -> None:
    remove, insert = peg_moves(K1, K2)
    assert {str(p) for p in remove} == {"L(0,1) r=2.5", "R(0,1) r=2.5"}
    assert {str(p) for p in insert} == {"L(1,1) r=2.5", "R(0,2) r=2.5"}
    assert peg_move_count(K1, K2) == peg_move_count(K2, K1) == 4
    assert peg_move_count(K1, K1) == 0
    # the same holes with a peg of another radius: remove one, insert the other
    k1_big = f"L:0,0,{R};0,1,3000000|R:0,0,{R};0,1,{R}"
    assert peg_move_count(K1, k1_big) == 2
    k3 = f"L:0,0,{R};0,1,{R};1,2,{R}|R:0,0,{R}"
    assert peg_move_count(K1, k3) == 2  # L(1,2) in, R(0,1) out


def test_placements_and_the_v7_gap() -> None:
    assert KIT.sigma_min == 10.0 and math.isinf(KIT.sigma_max)
    assert placement_range(25.0, 1e-8, KIT) == (0, 1)
    # exactly on the bound counts, within eps too
    assert placement_range(30.0, 1e-8, KIT) == (0, 2)
    assert placement_range(30.0 - 1e-9, 1e-8, KIT) == (0, 2)
    assert placement_range(30.0 - 1e-6, 1e-8, KIT) == (0, 1)
    assert placement_range(25.0, 1e-8, KIT, 0) == (0, 0)
    lo, hi = placement_range(np.array([25.0, 30.0, 5.0]), 1e-8, KIT, np.array([9, 1, 9]))
    assert lo.tolist() == [0, 0, 0] and hi.tolist() == [1, 1, -1]
    bounded = parse_kit({**KIT.to_dict(), "nx": 4, "ny": 4, "sigma_max": 40.0})
    assert placement_range(65.0, 1e-8, bounded) == (3, 5)
    assert parse_key(K2).placements(bounded) == (4 - 2) + (4 - 1)
    assert parse_key(K2).placements(KIT) is None
    assert parse_key(K2).placements(parse_kit({**KIT.to_dict(), "nx": 1, "ny": 1})) == -1
    assert v7_gap(30.0, parse_key(K2).width_left, KIT.lx) == 20.0
    assert split_placement(5, bounded, 2) == (2, 3)
    assert split_placement(1, bounded, 2) == (1, 0)
    assert split_placement(5, KIT, 2) == (0, 5)
