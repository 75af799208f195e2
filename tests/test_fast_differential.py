"""Differential tests: the fast enumerator against the brute-force reference.

Key sets must be equal and configuration sets equal (same key, pose within the
SPEC 3 identity tolerances), on hand-made and seeded random parts. Cases are
sized so the slow reference finishes in seconds.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np
import pytest

from enumerator.fast import enumerate_fast, run_chunk, work_items
from enumerator.keys import Canonical, dedupe
from enumerator.model import Kit, Part, build_part, parse_kit, parse_part
from enumerator.reference import enumerate_reference
from enumerator.result import collect, revalidate

# The quick tier (pytest -m "not slow") keeps the convex, hole, two-radii and two random
# cases; the full suite (CI) runs every case.
SLOW = pytest.mark.slow


def _kit(**kw: object) -> Kit:
    base: dict[str, object] = {"units": "mm", "lx": 11.0, "ly": 11.0, "radii": [2.5]}
    base.update(kw)
    return parse_kit(base)


def _poses(part: Part, cc: Canonical) -> dict[str, list[tuple[float, float, float]]]:
    out: dict[str, list[tuple[float, float, float]]] = defaultdict(list)
    o = part.centroid
    for k in range(len(cc)):
        th = float(cc.theta[k])
        ox = math.cos(th) * o[0] - math.sin(th) * o[1] + float(cc.x[k])
        oy = math.sin(th) * o[0] + math.cos(th) * o[1] + float(cc.y[k])
        out[str(cc.key[k])].append((th, ox, oy))
    return out


def assert_same(part: Part, kit: Kit) -> tuple[Canonical, Canonical]:
    part = part.in_units(kit.units)
    fast = collect(part, kit, enumerate_fast(part, kit))
    ref = collect(part, kit, enumerate_reference(part, kit))
    assert set(fast.key) == set(ref.key), (
        f"keys only in fast: {sorted(set(fast.key) - set(ref.key))[:5]}, "
        f"only in reference: {sorted(set(ref.key) - set(fast.key))[:5]}"
    )
    fp, rp = _poses(part, fast), _poses(part, ref)
    tol = part.tol
    for key in rp:
        a, b = sorted(fp[key]), sorted(rp[key])
        assert len(a) == len(b), f"{key}: {len(a)} poses in fast, {len(b)} in reference"
        for (t1, x1, y1), (t2, x2, y2) in zip(a, b, strict=True):
            assert abs(math.remainder(t1 - t2, 2 * math.pi)) <= tol.pose_theta, key
            assert math.hypot(x1 - x2, y1 - y2) <= tol.pose_pos, key
    # the result also re-validates from the stored key, pose and gap
    assert revalidate(part, kit, fast).all()
    return fast, ref


CONVEX = {"name": "pentagon", "outer": [[0, 0], [27, 1.5], [31, 17], [14, 26], [-2, 15]]}
NONCONVEX = {
    "name": "ell",
    "outer": [[0, 0], [30.5, 0], [30.5, 7.2], [10.4, 9.1], [8.6, 24.8], [0, 24.8]],
}
HOLED = {
    "name": "holed",
    "outer": [[0, 0], [29.0, 0], [33.5, 13.0], [18.0, 26.5], [2.0, 20.0]],
    "holes": [[[11, 8], [11, 15], [18, 15], [18, 8]]],
}


@pytest.mark.parametrize(
    ("data", "kit"),
    [
        pytest.param(CONVEX, _kit(), id="convex"),
        pytest.param(NONCONVEX, _kit(), id="non-convex", marks=SLOW),
        pytest.param(HOLED, _kit(), id="hole"),
        pytest.param(
            dict(NONCONVEX, accessible=[0, 1, 3, 4, 5]), _kit(), id="accessible-subset", marks=SLOW
        ),
        pytest.param(
            dict(CONVEX, keepout=[[[9, 7], [18, 7], [18, 14], [9, 14]]]),
            _kit(),
            id="keep-out",
            marks=SLOW,
        ),
        pytest.param(
            CONVEX,
            _kit(lx=11.0, ly=11.0, nx=4, ny=4, sigma_min=11.0, sigma_max=40.0),
            id="bounded-plates",
            marks=SLOW,
        ),
        pytest.param(
            {"name": "quad", "outer": [[0, 0], [18, 1.5], [16, 14], [1, 11]]},
            _kit(lx=12.0, ly=12.0, radii=[2.0, 3.0]),
            id="two-radii",
        ),
        pytest.param(
            {
                "name": "clip",
                "units": "in",
                "outer": [[0, 0], [1.2, 0.1], [1.25, 0.6], [0.7, 0.66], [0.1, 0.9]],
            },
            _kit(),
            id="inch-part-mm-kit",
            marks=SLOW,
        ),
        pytest.param(
            {"name": "clip", "units": "in", "outer": [[0, 0], [1.2, 0.1], [1.3, 0.9], [0.1, 1.0]]},
            _kit(units="in", lx=0.5, ly=0.5, radii=[0.1]),
            id="inch-kit",
            marks=SLOW,
        ),
    ],
)
def test_fast_equals_reference(data: dict, kit: Kit) -> None:
    fast, _ = assert_same(parse_part(data), kit)
    assert len(fast) > 0  # a case that finds nothing would test nothing


@SLOW
def test_near_regular_hexagon() -> None:
    rng = np.random.default_rng(7)
    ang = np.arange(6) * math.pi / 3 + 0.1 + rng.normal(0, 1e-3, 6)
    r = 11.0 * (1 + rng.normal(0, 1e-3, 6))
    outer = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
    fast, _ = assert_same(build_part("hex", "mm", outer), _kit(lx=8.0, ly=8.0, radii=[1.5]))
    assert len(fast) > 0


def _random_polygon(seed: int) -> Part:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(6, 13))
    ang = np.sort(rng.uniform(0, 2 * math.pi, n))
    # keep vertices apart in angle so the polygon is star-shaped and not degenerate
    ang = np.linspace(0, 2 * math.pi, n, endpoint=False) + rng.uniform(-0.2, 0.2, n) * (
        2 * math.pi / n
    )
    rad = rng.uniform(0.55, 1.0, n) * 12.0
    return build_part(
        f"random-{seed}", "mm", np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    )


@pytest.mark.parametrize("seed", [0, 1, *(pytest.param(k, marks=SLOW) for k in range(2, 6))])
def test_random_polygons(seed: int) -> None:
    part = _random_polygon(seed)
    assert_same(part, _kit(lx=12.0, ly=12.0, radii=[2.0]))


def test_chunks_partition_the_result() -> None:
    part = parse_part(NONCONVEX)
    kit = _kit()
    whole = collect(part, kit, enumerate_fast(part, kit))
    pieces = [run_chunk(part, kit, item) for item in work_items(part, kit)]
    union = dedupe(part, Canonical.concat(pieces))
    assert len(whole) > 0
    assert list(union.key) == list(whole.key)
    assert np.allclose(union.theta, whole.theta, atol=1e-9)
