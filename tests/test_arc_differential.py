"""Differential tests with exact arcs (SPEC 9): the fast enumerator against the
reference, key sets and configuration sets equal.

The fast enumerator searches quartets with an arc like the reference (after rules 6a
and 6b of ``enumerator.fast``) and solves them with the exact finder
(``enumerator.arcpose.exact_poses``) where the reference samples; so these tests
compare the two root finders, the arc pruning rules, the split of the work between
the two paths (Type II line triples take arc fourths on the arc path only) and the
pruned line path. Parts are
small and kits coarse, but the sampling reference still takes minutes per case: all but
the smallest are the arc sweep (marked ``sweep``, which the test command leaves out:
``pytest -m sweep tests/test_arc_differential.py`` runs it, 20 minutes and more).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from test_fast_differential import assert_same

from enumerator.model import Part, build_part, parse_kit, parse_part


def SWEEP(test: Callable[..., None]) -> Callable[..., None]:
    """Too long for CI until the fast enumerator prunes arc quartets (issue 16): opt-in;
    also ``slow``, so the quick tier leaves it out too."""
    return pytest.mark.sweep(pytest.mark.slow(test))  # type: ignore[no-any-return]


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


@pytest.mark.slow  # the full suite runs it; the per-edit tier leaves it out
def test_small_disc_with_a_flat() -> None:
    """The quick case of the default run: a small disc with one flat, a coarse kit."""
    part = parse_part(DISC)
    fast, _ = assert_same(part, _kit(lx=8.0, ly=8.0, radii=[2.0]))
    assert _has_arc_configs(part, fast)


def _has_arc_configs(part: Part, fast) -> bool:
    return bool(part.is_arc[fast.edge].any())


@SWEEP
@pytest.mark.parametrize(
    "data, kit",
    [
        (FILLET, _kit()),
        (NOTCH, _kit(radii=[1.5])),
        (DISC, _kit(lx=7.0, ly=7.0)),
        (HOLE, _kit(lx=8.0, ly=8.0, radii=[2.0])),  # 10 mm, r 2.5: no configuration at all
        (DISC, _kit(lx=7.0, ly=7.0, radii=[1.5, 2.0])),
        (FILLET, _kit(nx=3, ny=2, sigma_max=30.0)),
    ],
    ids=["convex-fillet", "concave-arc", "disc-flat", "round-hole", "two-radii", "bounded"],
)
def test_fast_equals_reference_with_arcs(data: dict, kit) -> None:
    part = parse_part(data)
    fast, _ = assert_same(part, kit)
    assert len(fast) and _has_arc_configs(part, fast)


def random_arc_part(seed: int) -> Part:
    """A star-shaped polygon of 4-6 vertices with random bulges on some edges."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 7))
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    rad = rng.uniform(6, 10, n)
    pts = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    bulge = np.where(rng.random(n) < 0.5, rng.uniform(-0.3, 0.4, n), 0.0)
    return build_part(f"arc-{seed}", "mm", np.column_stack([pts, bulge]))


@SWEEP
@pytest.mark.parametrize("seed", range(3))
def test_random_arc_outlines(seed: int) -> None:
    try:
        part = random_arc_part(seed)
    except ValueError:
        pytest.skip("this seed draws a self-crossing outline")
    assert_same(part, _kit())


@pytest.mark.slow  # the full suite runs it; the per-edit tier leaves it out
def test_random_arc_outline_quick() -> None:
    """A seeded random arc outline small enough for the default run (about a minute of
    CPU, nearly all of it the sampling reference); it holds an arc configuration."""
    part = random_arc_part(3)
    fast, _ = assert_same(part, _kit())
    assert _has_arc_configs(part, fast)


@SWEEP
@pytest.mark.parametrize("seed", [4, 5, 6, 7, 8])
def test_random_arc_outlines_more(seed: int) -> None:
    try:
        part = random_arc_part(seed)
    except ValueError:
        pytest.skip("this seed draws a self-crossing outline")
    assert_same(part, _kit())
