"""Differential tests with exact arcs (SPEC 9): the fast enumerator against the
reference, key sets and configuration sets equal.

The fast enumerator searches quartets with an arc like the reference (after rules 6a
and 6b of ``enumerator.fast``) and solves them with the exact finder
(``enumerator.arcpose.exact_poses``) where the reference samples; so these tests
compare the two root finders, the arc pruning rules, the split of the work between
the two paths (Type II line triples take arc fourths on the arc path only) and the
pruned line path. Every case must produce configurations with a peg on an arc, and
covers what its name says (checked below). Parts are small and kits coarse; the
sampling reference still costs seconds to minutes per case, so all are ``slow``: the
full suite (CI) runs them, the per-edit tier (``-m "not slow"``) leaves them out.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_fast_differential import assert_same

from enumerator.fast import enumerate_fast
from enumerator.keys import Canonical
from enumerator.model import Part, build_part, parse_kit, parse_part
from enumerator.result import collect

T8 = math.tan(math.pi / 8)  # bulge of a quarter circle


def _kit(**kw: object):
    base: dict[str, object] = {"units": "mm", "lx": 9.0, "ly": 9.0, "radii": [2.0]}
    base.update(kw)
    return parse_kit(base)


FILLET = {"name": "fillet", "outer": [[0, 0], [16, 0, T8], [20, 4], [20, 13], [0, 13]]}
NOTCH = {"name": "notch", "outer": [[0, 0], [20, 0], [20, 4, -1], [20, 11], [0, 11]]}
FLAT = 9 * math.sqrt(1 - (6 / 9) ** 2)
DISC = {
    "name": "disc",
    "outer": [[-FLAT, -6], [FLAT, -6, math.tan((2 * math.pi - 2 * math.acos(6 / 9)) / 4)]],
}
HOLE = {
    "name": "ring",
    "outer": [[0, 0], [24, 0], [24, 18], [0, 18]],
    "holes": [[[6, 9, 1], [18, 9, 1]]],
    "accessible": [1, 3, 4, 5],
}


def _arc_pegs(part: Part, cc: Canonical) -> np.ndarray:
    """(N, 4) which pegs of each configuration touch an arc."""
    return part.is_arc[cc.edge]


def _same_with_arcs(part: Part, kit) -> Canonical:
    fast, _ = assert_same(part, kit)
    assert len(fast) and _arc_pegs(part, fast).any(), "no configuration touches an arc"
    return fast


@pytest.mark.slow
def test_convex_fillet() -> None:
    part = parse_part(FILLET)
    fast = _same_with_arcs(part, _kit(lx=10.0, ly=10.0))  # pitch 9 costs the reference 2.5x
    on = _arc_pegs(part, fast)
    assert (np.sign(part.arc_phi[fast.edge[on]]) > 0).all()  # the one arc is convex


@pytest.mark.slow
def test_concave_arc() -> None:
    part = parse_part(NOTCH)
    fast = _same_with_arcs(part, _kit(radii=[1.5]))
    on = _arc_pegs(part, fast)
    assert (np.sign(part.arc_phi[fast.edge[on]]) < 0).all()  # the notch is concave


@pytest.mark.slow
def test_disc_with_one_flat() -> None:
    part = parse_part(DISC)
    fast = _same_with_arcs(part, _kit(lx=8.0, ly=8.0))
    assert (~_arc_pegs(part, fast)).any()  # the flat carries pegs too


@pytest.mark.slow
def test_round_hole_with_pegs_inside() -> None:
    part = parse_part(HOLE)
    # pitch 7.5, not 8: two adjacent pegs 8 apart would sit on a diameter of the
    # offset circle (radius 6 - 2), a driver pair tangent at every theta (D == 0 up to
    # rounding) that the sampling reference brackets at ~900 false domain ends a row
    fast = _same_with_arcs(part, _kit(lx=7.5, ly=7.5))
    in_hole = part.edge_loop[fast.edge] == 1
    assert in_hole.any(axis=1).all()  # every configuration holds a peg in the hole


@pytest.mark.slow
def test_two_radii() -> None:
    part = parse_part(DISC)
    fast = _same_with_arcs(part, _kit(lx=8.0, ly=8.0, radii=[1.5, 2.0]))
    assert (fast.radius.max(axis=1) > fast.radius.min(axis=1)).any()  # radii mixed


@pytest.mark.slow
def test_bounded_plates() -> None:
    part = parse_part(DISC)
    bounded = _kit(lx=8.0, ly=8.0, nx=3, ny=2)
    fast = _same_with_arcs(part, bounded)
    free = collect(part, _kit(lx=8.0, ly=8.0), enumerate_fast(part, _kit(lx=8.0, ly=8.0)))
    assert len(fast) < len(free)  # the plates' bounds rule configurations out


def random_arc_part(seed: int) -> Part:
    """A star-shaped polygon of 4-6 vertices with random bulges on some edges."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 7))
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    rad = rng.uniform(6, 10, n)
    pts = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    bulge = np.where(rng.random(n) < 0.5, rng.uniform(-0.3, 0.4, n), 0.0)
    return build_part(f"arc-{seed}", "mm", np.column_stack([pts, bulge]))


@pytest.mark.slow
@pytest.mark.parametrize("seed", [3, 14])  # seeds with arc configurations (6 has none)
def test_random_arc_outlines(seed: int) -> None:
    _same_with_arcs(random_arc_part(seed), _kit())
