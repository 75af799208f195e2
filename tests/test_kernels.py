"""The compiled clearance kernel agrees with the numpy kernels it replaces in V3."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from enumerator.kernels import disks_clear, point_segment_distance, points_inside

# an outer loop and a hole, as edges
OUTER = np.array([[0, 0], [30, 0], [30, 8], [10, 10], [9, 25], [0, 25]], dtype=float)
HOLE = np.array([[3, 3], [3, 7], [7, 7], [7, 3]], dtype=float)
A = np.vstack([OUTER, HOLE])
B = np.vstack([np.roll(OUTER, -1, axis=0), np.roll(HOLE, -1, axis=0)])


def _numpy(p: np.ndarray, r: np.ndarray, eps: float) -> np.ndarray:
    clear = (point_segment_distance(p, A, B) >= r[..., None] - eps).all(axis=(1, 2))
    return np.asarray(clear & ~points_inside(p, A, B).any(axis=1))


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.5, 2.0, 4.0]))
def test_agrees_with_numpy(seed: int, radius: float) -> None:
    rng = np.random.default_rng(seed)
    p = rng.uniform(-8, 38, (400, 4, 2))
    r = np.full((400, 4), radius)
    got = disks_clear(p, r, A, B, 1e-9)
    np.testing.assert_array_equal(got, _numpy(p, r, 1e-9))


def test_both_outcomes_and_boundary() -> None:
    # outside and clear; inside the hole's square (outside material) and clear;
    # inside the material; touching an edge exactly at distance r
    p = np.array([[[40.0, 40.0]], [[5.0, 5.0]], [[20.0, 4.0]], [[15.0, -1.0]]])
    r = np.full((4, 1), 1.0)
    np.testing.assert_array_equal(disks_clear(p, r, A, B, 1e-9), [True, True, False, True])
    assert not disks_clear(p[3:], r[3:] * 1.5, A, B, 1e-9)[0]
