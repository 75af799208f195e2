"""Pose solving with arcs (SPEC 9) against constructed poses.

A pose (theta, t, s) and a contact point on each peg's curve (an offset line or an
offset circle) are drawn first; the holes follow from them. Both root finders of
:mod:`enumerator.arcpose` (the reference's sampling and the fast norm polynomial)
must return that pose, for every mix of lines and circles in Type I and Type II,
including driver pairs that meet nearly tangentially (the two branches join next to
the pose).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from enumerator import arcpose
from enumerator.arcpose import arc_offset, build_system, solve

FINDERS = ["sampled", "polynomial"]


def rot(th: float) -> np.ndarray:
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s], [s, c]])


def construct(rng: np.random.Generator, kind: int, arcs: list[bool], tangent: float | None):
    """Curves, holes and the true pose; ``tangent``: angle by which the driver's second
    curve leaves tangency at the pose (0 = tangent), None = generic."""
    P = 4 if kind == 1 else 3
    theta = float(rng.uniform(-math.pi, math.pi))
    t = rng.uniform(-20, 20, 2)
    s = float(rng.uniform(20, 60)) if kind == 1 else 0.0
    q = rng.uniform(-15, 15, (P, 2))
    n = np.zeros((P, 2))
    h = np.zeros(P)
    c = np.full((P, 2), np.nan)
    rho = np.full(P, np.nan)
    for k in range(P):
        a = rng.uniform(-math.pi, math.pi)
        w = np.array([math.cos(a), math.sin(a)])
        if arcs[k]:
            rho[k] = rng.uniform(2, 12)
            c[k] = q[k] - rho[k] * w
        else:
            n[k] = w
            h[k] = w @ q[k]
    if tangent is not None:
        # the driver: peg 0 on a circle, peg 1 (same jaw) a line or circle whose normal
        # at its contact is (nearly) that of peg 0's: the branches meet at the pose
        assert arcs[0]
        w = (q[0] - c[0]) / rho[0]
        w1 = rot(tangent) @ w
        if arcs[1]:
            c[1] = q[1] - rho[1] * w1
        else:
            n[1], h[1] = w1, w1 @ q[1]
    right = [False, False, True, True] if kind == 1 else [False, False, False]
    R = rot(theta)
    hole = np.array(
        [R @ q[k] + t - (s * np.array([1.0, 0.0]) if right[k] else 0.0) for k in range(P)]
    )
    return theta, t, s, np.array(arcs), n, h, c, rho, hole


def simple_root(sy, theta: float) -> bool:
    """The constructed pose is a simple root of its branch residual (a generic pose;
    a double root is a tangent pose, fixed only to the square root of rounding)."""
    th = np.array([[theta - 1e-6, theta, theta + 1e-6]])
    grid = np.linspace(-np.pi, np.pi, 256)[None]
    scale = np.nanmax(np.abs(arcpose.residual(sy, grid, 1.0)))
    best = min((abs(np.real(arcpose.residual(sy, th, sv))[0, 1]), sv) for sv in (1.0, -1.0))
    f = np.real(arcpose.residual(sy, th, best[1]))[0]
    return bool(abs(f[2] - f[0]) / 2e-6 > 1e-3 * scale)


def matches(sol, theta: float, t: np.ndarray, s: float, kind: int, tol: float) -> bool:
    _, th, tt, ss = sol
    d = np.abs(np.remainder(th - theta + math.pi, 2 * math.pi) - math.pi)
    hit = (d <= tol) & (np.linalg.norm(tt - t, axis=1) <= 1e3 * tol)
    if kind == 1:
        hit &= np.abs(ss - s) <= 1e3 * tol
    return bool(hit.any())


PATTERNS_I = [
    [True, False, False, False],
    [True, True, False, False],
    [False, False, True, False],
    [True, False, True, False],
    [True, False, True, True],
    [False, False, True, True],
    [True, True, True, True],
]
PATTERNS_II = [[True, False, False], [True, True, False], [True, False, True], [True, True, True]]


def test_sampled_finds_two_roots_in_the_last_step_before_a_branch_end() -> None:
    """Hypothesis found it: a pose 1e-3 rad from the end of its branch's domain, with a
    second root between it and the last inside sample (no sign change between samples)."""
    theta, t, s, arc, n, h, c, rho, hole = construct(
        np.random.default_rng(134), 1, PATTERNS_I[2], None
    )
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    assert simple_root(sy, theta)
    assert matches(solve(sy, "sampled"), theta, t, s, 1, 1e-7)


@pytest.mark.parametrize("finder", FINDERS)
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), pat=st.sampled_from(range(len(PATTERNS_I))))
def test_type1_constructed_pose_is_found(finder: str, seed: int, pat: int) -> None:
    rng = np.random.default_rng(seed)
    theta, t, s, arc, n, h, c, rho, hole = construct(rng, 1, PATTERNS_I[pat], None)
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    assume(simple_root(sy, theta))
    assert matches(solve(sy, finder), theta, t, s, 1, 1e-7)


@pytest.mark.parametrize("finder", FINDERS)
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), pat=st.sampled_from(range(len(PATTERNS_II))))
def test_type2_constructed_pose_is_found(finder: str, seed: int, pat: int) -> None:
    rng = np.random.default_rng(seed)
    theta, t, _, arc, n, h, c, rho, hole = construct(rng, 2, PATTERNS_II[pat], None)
    sy = build_system(2, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    assume(simple_root(sy, theta))
    assert matches(solve(sy, finder), theta, t, 0.0, 2, 1e-7)


@pytest.mark.parametrize("finder", ["sampled"])
@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    second_arc=st.booleans(),
    off=st.sampled_from([1e-4, -1e-4, 1e-3, -1e-3, 1e-2]),
)
def test_tangent_driver_pose_is_found(finder: str, seed: int, second_arc: bool, off: float) -> None:
    # near-tangent drivers (the two branches meet within 1e-4 .. 1e-2 rad of the
    # pose's normal direction). Only the sampled finder is claimed here: the norm
    # polynomial loses some of these poses (g is tiny there against its rounding),
    # which is why the fast enumerator does not use it yet (enumerator.fast rule 6).
    # An exactly tangent driver is not generic and neither finder is claimed for it.
    rng = np.random.default_rng(seed)
    arcs = [True, second_arc, False, True]
    theta, t, s, arc, n, h, c, rho, hole = construct(rng, 1, arcs, off)
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    # at a tangency the pose moves with the square root of an angle error
    assert matches(solve(sy, finder), theta, t, s, 1, 1e-6)


def test_two_pegs_on_one_circle_in_one_column() -> None:
    """Both right pegs on one circle with holes in one column: the radical line
    degenerates (k = 0) and the pose needs the vertical-pair form."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        theta = float(rng.uniform(-math.pi, math.pi))
        t, s = rng.uniform(-5, 5, 2), 40.0
        c, rho = np.array([3.0, -2.0]), 8.0
        a3 = rng.uniform(-math.pi, math.pi)
        q3 = c + rho * np.array([math.cos(a3), math.sin(a3)])
        R = rot(theta)
        p3 = R @ q3 + t
        # the second peg straight above or below on the same world circle
        cw = R @ c + t
        dy = math.sqrt(max(rho**2 - (p3[0] - cw[0]) ** 2, 0.0))
        p4 = np.array([p3[0], 2 * cw[1] - p3[1]])
        assume(abs(p4[1] - p3[1]) > 1.0 and dy > 0)
        q4 = R.T @ (p4 - t)
        q = rng.uniform(-15, 15, (2, 2))
        c0 = q[0] - 6.0 * np.array([1.0, 0.0])
        n1 = np.array([0.0, 1.0])
        arc = np.array([True, False, True, True])
        n = np.array([[0, 0], n1, [0, 0], [0, 0]], float)
        h = np.array([0.0, n1 @ q[1], 0.0, 0.0])
        cc = np.array([c0, [np.nan, np.nan], c, c])
        rr = np.array([6.0, np.nan, rho, rho])
        hole = np.array([R @ q[0] + t, R @ q[1] + t, p3 - [s, 0], p4 - [s, 0]])
        del q4
        sy = build_system(1, arc[None], n[None], h[None], cc[None], rr[None], hole[None])
        assert sy.pat[0] == arcpose.P_VERT
        for finder in FINDERS:
            assert matches(solve(sy, finder), theta, t, s, 1, 1e-7), finder


def test_arc_offset_puts_the_right_peg_on_its_circle() -> None:
    rng = np.random.default_rng(3)
    theta = rng.uniform(-3, 3, 50)
    t = rng.uniform(-5, 5, (50, 2))
    c = rng.uniform(-5, 5, (50, 2))
    rho = rng.uniform(1, 6, 50)
    hole = rng.uniform(-10, 10, (50, 2))
    s, ok = arc_offset(c, rho, hole, theta, t)
    for k in range(2):
        w = hole + s[:, k, None] * np.array([1.0, 0.0]) - t
        cs, sn = np.cos(theta), np.sin(theta)
        q = np.stack([cs * w[:, 0] + sn * w[:, 1], -sn * w[:, 0] + cs * w[:, 1]], 1)
        err = np.abs(np.linalg.norm(q - c, axis=1) - rho)
        assert (err[ok[:, k]] < 1e-9).all()
    assert ok[:, 0].any() and not ok[:, 0].all()


def test_norm_has_the_stated_degree() -> None:
    """The FFT of g leaves nothing above the pattern's degree (the count is right)."""
    rng = np.random.default_rng(11)
    for kind, pats in ((1, PATTERNS_I), (2, PATTERNS_II)):
        for arcs in pats:
            _, _, _, arc, n, h, c, rho, hole = construct(rng, kind, arcs, None)
            sy = build_system(kind, arc[None], n[None], h[None], c[None], rho[None], hole[None])
            coef = arcpose.norm_coefficients(sy)[0]
            d = int(sy.degree[0])
            k = np.minimum(np.arange(arcpose.N_FFT), arcpose.N_FFT - np.arange(arcpose.N_FFT))
            assert np.abs(coef[k > d]).max() <= 1e-9 * np.abs(coef).max(), (kind, arcs)
