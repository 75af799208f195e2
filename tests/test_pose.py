"""Pose solvers (Type I and Type II): recovery of constructed poses, root completeness.

Contacts are built from a chosen pose: a peg with world centre ``c`` touches the
offset line of edge ``e`` when ``(R n_e) . (c - t) = h_e``. The tests compute
``h`` from a random pose and check that the solvers return that pose; root
completeness is checked against a dense scan of the 4x4 augmented determinant.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from enumerator.pose import (
    solve_type1,
    solve_type2_left,
    trig_eval,
    trig_roots,
    type1_coefficients,
    type2_offset,
    wrap_angle,
)
from enumerator.tolerance import Tolerance

LX, LY = 10.0, 10.0
RIGHT1 = np.array([0.0, 0.0, 1.0, 1.0])
TOL = Tolerance(diameter=1.0)  # the solvers' thresholds are relative: any size will do
SPECIAL_THETAS = [
    math.pi,
    math.pi - 1e-9,
    -math.pi + 1e-9,
    math.pi - 1e-6,
    -math.pi,
    0.0,
    1e-9,
    math.pi / 2,
    -math.pi / 2,
]
thetas = st.one_of(st.sampled_from(SPECIAL_THETAS), st.floats(-math.pi, math.pi))
seeds = st.integers(0, 2**32 - 1)


def rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def angle_diff(a: np.ndarray | float, b: float) -> np.ndarray:
    """|a - b| modulo 2 pi."""
    return np.abs(np.remainder(np.asarray(a) - b + math.pi, 2 * math.pi) - math.pi)


def unit(angles: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(angles), np.sin(angles)], axis=-1)


def augmented(
    n: np.ndarray, h: np.ndarray, c0: np.ndarray, right: np.ndarray, theta: np.ndarray
) -> np.ndarray:
    """The 4x4 augmented matrices of the contact equations, one per theta.

    Row k, unknowns (u = R^T t, s): ``-n_k . u + right_k (R n_k)_x s = h_k - (R n_k) . c0_k``
    (from ``(R n).(c0 + right s e_x - t) = h``). n (4, 2), theta (m,) -> (m, 4, 4).
    """
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    wx = c * n[:, 0] - s * n[:, 1]
    wy = s * n[:, 0] + c * n[:, 1]
    m = np.empty((len(theta), 4, 4))
    m[:, :, 0] = -n[:, 0]
    m[:, :, 1] = -n[:, 1]
    m[:, :, 2] = right * wx
    m[:, :, 3] = h - (wx * c0[:, 0] + wy * c0[:, 1])
    return m


def det4(n, h, c0, right, theta) -> np.ndarray:
    return np.linalg.det(augmented(n, h, c0, right, np.atleast_1d(theta)))


def distinct_holes(rng: np.random.Generator, jaws: list[int]) -> np.ndarray:
    """Random holes in [-3, 3]^2, distinct on each jaw (V4); -> (4, 2) int."""
    cells = np.array([(i, j) for i in range(-3, 4) for j in range(-3, 4)])
    hole = np.empty((4, 2), dtype=np.int64)
    for size, at in ((jaws[0], 0), (jaws[1], jaws[0])):
        hole[at : at + size] = cells[rng.choice(len(cells), size, replace=False)]
    return hole


def random_type1(rng: np.random.Generator, theta: float):
    """A random Type I contact set that the pose (theta, t, s) satisfies."""
    n = unit(rng.uniform(-math.pi, math.pi, 4))
    hole = distinct_holes(rng, [2, 2])
    c0 = hole * np.array([LX, LY])
    t = rng.uniform(-30, 30, 2)
    s = rng.uniform(20, 60)
    world = c0 + np.outer(RIGHT1, [s, 0.0])
    h = np.einsum("kj,kj->k", n @ rot(theta).T, world - t)
    return n, h, c0, t, s


def well_posed_type1(n, h, c0, theta) -> bool:
    """The pose is a simple root and (u, s) is determined: the only inputs we test."""
    a = augmented(n, h, c0, RIGHT1, np.array([theta]))[0, :, :3]
    sv = np.linalg.svd(a, compute_uv=False)
    if sv[-1] < 1e-2 * sv[0]:
        return False
    grid = np.linspace(-math.pi, math.pi, 64)
    scale = np.abs(det4(n, h, c0, RIGHT1, grid)).max()
    if scale < 1e-6 * (1 + np.abs(h).max()) ** 2:
        return False  # (nearly) identically zero: a continuum of poses
    d = 1e-6
    slope = (det4(n, h, c0, RIGHT1, theta + d) - det4(n, h, c0, RIGHT1, theta - d))[0] / (2 * d)
    return bool(abs(slope) > 1e-2 * scale)


# ------------------------------------------------------------------ Type I


@settings(max_examples=300, deadline=None)
@given(seed=seeds, theta=thetas)
def test_type1_recovers_constructed_pose(seed: int, theta: float) -> None:
    rng = np.random.default_rng(seed)
    n, h, c0, t, s = random_type1(rng, theta)
    assume(well_posed_type1(n, h, c0, theta))
    th, tt, ss, ok = solve_type1(n[None], h[None], c0[None], RIGHT1, TOL)
    assert ok[0].any()
    hit = ok[0] & (angle_diff(th[0], theta) <= 1e-9)
    assert hit.any(), (theta, th[0][ok[0]])
    k = int(np.flatnonzero(hit)[0])
    np.testing.assert_allclose(tt[0, k], t, rtol=0, atol=1e-8)
    assert abs(ss[0, k] - s) <= 1e-8
    assert -math.pi < th[0, k] <= math.pi


@settings(max_examples=100, deadline=None)
@given(seed=seeds, theta=thetas)
def test_type1_roots_satisfy_every_contact(seed: int, theta: float) -> None:
    """Soundness of the solver: each returned root puts all four pegs on their lines."""
    rng = np.random.default_rng(seed)
    n, h, c0, _, _ = random_type1(rng, theta)
    assume(well_posed_type1(n, h, c0, theta))
    th, tt, ss, ok = solve_type1(n[None], h[None], c0[None], RIGHT1, TOL)
    for k in np.flatnonzero(ok[0]):
        world = c0 + np.outer(RIGHT1, [ss[0, k], 0.0])
        resid = np.einsum("kj,kj->k", n @ rot(th[0, k]).T, world - tt[0, k]) - h
        assert np.abs(resid).max() <= 1e-8 * (1 + np.abs(h).max())


def test_type1_exactly_pi_batch() -> None:
    """Many generic sets posed at theta = pi exactly: none loses that root."""
    rng = np.random.default_rng(7)
    sets = [random_type1(rng, math.pi) for _ in range(400)]
    sets = [x for x in sets if well_posed_type1(x[0], x[1], x[2], math.pi)]
    assert len(sets) > 200
    n, h, c0 = (np.stack([x[i] for x in sets]) for i in range(3))
    th, _, _, ok = solve_type1(n, h, c0, RIGHT1, TOL)
    hit = ok & (angle_diff(th, math.pi) <= 1e-9)
    assert hit.any(axis=1).all()
    assert ((th > -math.pi) & (th <= math.pi)).all()


@settings(max_examples=60, deadline=None)
@given(seed=seeds)
def test_type1_coefficients_expand_the_augmented_determinant(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, h, c0, _, _ = random_type1(rng, rng.uniform(-math.pi, math.pi))
    h = h + rng.normal(0, 5, 4)  # generic offsets: no root needed here
    grid = rng.uniform(-math.pi, math.pi, 32)
    ref = det4(n, h, c0, RIGHT1, grid)
    k = type1_coefficients(n[None], h[None], c0[None], RIGHT1)[0]
    f, df = trig_eval(k[None], grid[None])
    # the same trigonometric polynomial up to one constant factor (sign convention)
    ratio = np.dot(f[0], ref) / np.dot(ref, ref)
    assert abs(abs(ratio) - 1) < 1e-9
    np.testing.assert_allclose(f[0], ratio * ref, atol=1e-9 * np.abs(ref).max())
    # and the derivative is the derivative
    d = 1e-6
    num = (trig_eval(k[None], grid[None] + d)[0] - trig_eval(k[None], grid[None] - d)[0]) / (2 * d)
    np.testing.assert_allclose(df, num, atol=1e-5 * np.abs(k).sum())


def scan_roots(fun, lo: float = -math.pi, hi: float = math.pi, m: int = 20001):
    """Odd-multiplicity roots of ``fun`` on [lo, hi]: sign changes refined by brentq.

    Returns the roots and whether the scan is trustworthy: no local minimum of |f|
    that comes close to zero without a sign change (a near-double root).
    """
    grid = np.linspace(lo, hi, m)
    v = fun(grid)
    scale = np.abs(v).max()
    roots = []
    for a, b, fa, fb in zip(grid[:-1], grid[1:], v[:-1], v[1:], strict=True):
        if fa == 0:
            roots.append(float(a))
        elif fa * fb < 0:
            roots.append(brentq(lambda x: float(fun(np.array([x]))[0]), a, b, xtol=1e-14))
    if v[-1] == 0:
        roots.append(float(grid[-1]))
    av = np.abs(v)
    local_min = (av[1:-1] <= av[:-2]) & (av[1:-1] <= av[2:])
    sign_change = (v[:-2] * v[1:-1] <= 0) | (v[1:-1] * v[2:] <= 0)
    trusted = not (local_min & ~sign_change & (av[1:-1] < 1e-4 * scale)).any()
    if len(roots) > 1:
        gaps = np.diff(np.sort(roots))
        trusted &= bool(gaps.min() > 1e-3) and (2 * math.pi - (roots[-1] - roots[0])) > 1e-3
    # de-duplicate -pi / pi
    out: list[float] = []
    for r in roots:
        if all(angle_diff(r, q) > 1e-9 for q in out):
            out.append(r)
    return np.array(out), trusted, scale


@settings(max_examples=120, deadline=None)
@given(seed=seeds, posed=st.booleans())
def test_type1_root_completeness_against_determinant_scan(seed: int, posed: bool) -> None:
    rng = np.random.default_rng(seed)
    n, h, c0, _, _ = random_type1(rng, rng.uniform(-math.pi, math.pi))
    if not posed:
        h = h + rng.normal(0, 10, 4)  # a random system: zero, two or four roots
    roots, trusted, scale = scan_roots(lambda th: det4(n, h, c0, RIGHT1, th))
    assume(trusted)
    th, _, _, ok = solve_type1(n[None], h[None], c0[None], RIGHT1, TOL)
    found = th[0][ok[0]]
    # no root lost
    for r in roots:
        assert (angle_diff(found, r) <= 1e-8).any(), (roots, found)
    # no root invented
    for f in found:
        assert (angle_diff(roots, f) <= 1e-8).any(), (roots, found)
        assert abs(det4(n, h, c0, RIGHT1, f)[0]) <= 1e-7 * scale
    assert len(found) == len(roots)


@settings(max_examples=200, deadline=None)
@given(seed=seeds)
def test_trig_roots_against_scan(seed: int) -> None:
    rng = np.random.default_rng(seed)
    k = rng.normal(0, 1, 5) * rng.choice([1.0, 1e-3, 1e3], 5)
    if rng.random() < 0.3:
        k[3:] = 0.0  # degree 1
    roots, trusted, _ = scan_roots(lambda th: trig_eval(k, th)[0])
    assume(trusted)
    th, ok = trig_roots(k[None], TOL)
    found = th[0][ok[0]]
    assert len(found) == len(roots), (roots, found)
    for r in roots:
        assert (angle_diff(found, r) <= 1e-8).any(), (roots, found)


def test_trig_roots_at_pi() -> None:
    cases = [
        ([0, 0, 1, 0, 0], [0.0, math.pi]),  # sin
        ([0, 0, 0, 0, 1], [0.0, math.pi / 2, -math.pi / 2, math.pi]),  # sin 2t
        ([1, 1, 0, 0, 0], [math.pi]),  # 1 + cos: double root at pi
        ([0, 1, 1, 0, 0], [-math.pi / 4, 3 * math.pi / 4]),  # cos + sin
        ([1, 0, 0, 1, 0], [math.pi / 2, -math.pi / 2]),  # 1 + cos 2t: two double roots
        ([0.5, 1, 0, 0.5, 0], [math.pi / 2, -math.pi / 2, math.pi]),  # cos (1 + cos)
    ]
    for k, expected in cases:
        th, ok = trig_roots(np.array([k], dtype=float), TOL)
        found = th[0][ok[0]]
        # a double root may come back twice, a few 1e-8 apart (the poses dedupe)
        distinct = [f for q, f in enumerate(found) if (angle_diff(found[:q], f) > 1e-7).all()]
        assert len(distinct) == len(expected), (k, found)
        for e in expected:
            assert (angle_diff(found, e) <= 1e-7).any(), (k, found)
        assert (found > -math.pi).all() and (found <= math.pi).all()
    th, ok = trig_roots(np.zeros((1, 5)), TOL)
    assert not ok.any()  # identically zero: a continuum, no roots reported
    th, ok = trig_roots(np.array([[3.0, 1, 0, 0.5, 0.2]]), TOL)
    assert not ok.any()  # 3 + ... > 0 everywhere


def test_wrap_angle() -> None:
    w = wrap_angle(np.array([math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 0.5, 2 * math.pi]))
    np.testing.assert_allclose(w, [math.pi, math.pi, math.pi, math.pi, 0.5, 0.0], atol=1e-15)
    assert (w > -math.pi).all() and (w <= math.pi).all()


# ------------------------------------------------------------------ Type II


def random_type2(rng: np.random.Generator, theta: float):
    n = unit(rng.uniform(-math.pi, math.pi, 4))
    hole = distinct_holes(rng, [3, 1])
    c0 = hole * np.array([LX, LY])
    t = rng.uniform(-30, 30, 2)
    s = rng.uniform(20, 60)
    world = c0 + np.outer([0, 0, 0, 1.0], [s, 0.0])
    h = np.einsum("kj,kj->k", n @ rot(theta).T, world - t)
    return n, h, c0, t, s


def well_posed_type2(n, h, c0, theta) -> bool:
    """Simple root of the 3x3 determinant, translation determined, right peg fixes s."""
    a = -n[:3]
    sv = np.linalg.svd(a, compute_uv=False)
    if sv[-1] < 1e-2 * sv[0]:
        return False

    def det3(th: float) -> float:
        c, s = math.cos(th), math.sin(th)
        w = n[:3] @ np.array([[c, -s], [s, c]]).T
        col = h[:3] - np.einsum("kj,kj->k", w, c0[:3])
        return float(np.linalg.det(np.column_stack([-n[:3], col])))

    grid = np.linspace(-math.pi, math.pi, 64)
    scale = max(abs(det3(g)) for g in grid)
    if scale < 1e-6 * (1 + np.abs(h).max()):
        return False  # (nearly) identically zero: a continuum of poses
    d = 1e-6
    slope = (det3(theta + d) - det3(theta - d)) / (2 * d)
    wx = (rot(theta) @ n[3])[0]
    return abs(slope) > 1e-2 * scale and abs(wx) > 0.05


@settings(max_examples=300, deadline=None)
@given(seed=seeds, theta=thetas)
def test_type2_recovers_constructed_pose(seed: int, theta: float) -> None:
    rng = np.random.default_rng(seed)
    n, h, c0, t, s = random_type2(rng, theta)
    assume(well_posed_type2(n, h, c0, theta))
    th, tt, ok = solve_type2_left(n[None, :3], h[None, :3], c0[None, :3], TOL)
    hit = ok[0] & (angle_diff(th[0], theta) <= 1e-9)
    assert hit.any(), (theta, th[0], ok[0])
    k = int(np.flatnonzero(hit)[0])
    np.testing.assert_allclose(tt[0, k], t, rtol=0, atol=1e-8)
    assert -math.pi < th[0, k] <= math.pi
    ss, ok4 = type2_offset(
        n[None, 3], h[None, 3], c0[None, 3], th[0, k : k + 1], tt[0, k : k + 1], TOL
    )
    assert ok4[0]
    assert abs(ss[0] - s) <= 1e-8
    # every returned root satisfies the three left contacts
    for q in np.flatnonzero(ok[0]):
        resid = np.einsum("kj,kj->k", n[:3] @ rot(th[0, q]).T, c0[:3] - tt[0, q]) - h[:3]
        assert np.abs(resid).max() <= 1e-8 * (1 + np.abs(h).max())


def test_type2_exactly_pi_and_near_pi() -> None:
    rng = np.random.default_rng(11)
    for theta in (math.pi, math.pi - 1e-9, -math.pi + 1e-9):
        sets = [random_type2(rng, theta) for _ in range(300)]
        sets = [x for x in sets if well_posed_type2(x[0], x[1], x[2], theta)]
        assert len(sets) > 100
        n, h, c0 = (np.stack([x[i][:3] for x in sets]) for i in range(3))
        th, _, ok = solve_type2_left(n, h, c0, TOL)
        hit = ok & (angle_diff(th, theta) <= 1e-9)
        assert hit.any(axis=1).all(), theta


def test_type2_offset_masks_vertical_right_normal() -> None:
    # a right edge whose world normal has no x part fixes no offset (and cannot preload)
    _, ok = type2_offset(
        np.array([[0.0, 1.0]]),
        np.array([3.0]),
        np.array([[0.0, 0.0]]),
        np.zeros(1),
        np.zeros((1, 2)),
        TOL,
    )
    assert not ok[0]
