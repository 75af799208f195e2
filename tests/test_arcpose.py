"""Pose solving with arcs (SPEC 9) against constructed poses.

A pose (theta, t, s) and a contact point on each peg's curve (an offset line or an
offset circle) are drawn first; the holes follow from them. Both root finders of
:mod:`enumerator.arcpose` (the reference's sampling and the fast exact finder)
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
from enumerator.arcpose import System, _contacts, arc_offset, build_system
from enumerator.arcpose import solve as solve_with
from enumerator.tolerance import Tolerance

FINDERS = ["sampled", "exact"]
TOL = Tolerance(diameter=60.0)  # the constructed parts' size


def solve(sy, finder: str):
    return solve_with(sy, finder, TOL)


def contact_residuals(sy, rows, theta, t, s):
    """The SPEC statement of contact (V2 without the range test), numpy: f (K, P) is
    ``|q - C| - rho`` on a circle and ``n . q - h`` on a line, ``q = R^T(W - t)``."""
    out = []
    for m, th, tt, ss in zip(rows, theta, t, s, strict=True):
        R = rot(th)
        P = sy.p_arc.shape[1]
        f = []
        for k in range(P):
            w = sy.p_hole[m, k] + (np.array([ss, 0.0]) if P == 4 and k >= 2 else 0.0)
            q = R.T @ (w - tt)
            if sy.p_arc[m, k]:
                f.append(np.linalg.norm(q - sy.p_c[m, k]) - sy.p_rho[m, k])
            else:
                f.append(sy.p_n[m, k] @ q - sy.p_h[m, k])
        out.append(f)
    return np.array(out).reshape(len(rows), -1), None


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from([1, 2]), pat=st.integers(0, 6))
def test_contact_kernel_matches_its_statement_and_derivative(
    seed: int, kind: int, pat: int
) -> None:
    """The compiled contact equations against the numpy statement, and their Jacobian
    against central differences."""
    pats = PATTERNS_I if kind == 1 else PATTERNS_II
    rng = np.random.default_rng(seed)
    *_, arc, n, h, c, rho, hole = construct(rng, kind, pats[pat % len(pats)], None)
    sy = build_system(kind, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    P = sy.p_arc.shape[1]
    x = np.array([rng.uniform(-3, 3), *rng.uniform(-20, 20, 2), rng.uniform(20, 60)])
    x = x[:P]

    def ev(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, J = np.empty(P), np.empty((P, P))
        sv = x[3] if P == 4 else 0.0
        _contacts(sy.p_arc[0], sy.p_n[0], sy.p_h[0], sy.p_c[0], sy.p_rho[0], sy.p_hole[0],
                  x[0], x[1], x[2], sv, f, J)  # fmt: skip
        return f, J

    f, J = ev(x)
    want, _ = contact_residuals(sy, [0], [x[0]], [x[1:3]], [x[3] if P == 4 else 0.0])
    assert np.allclose(f, want[0], atol=1e-10)
    for u in range(P):
        dx = np.zeros(P)
        dx[u] = 1e-6
        fd = (ev(x + dx)[0] - ev(x - dx)[0]) / 2e-6
        assert np.allclose(J[:, u], fd, atol=1e-5)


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


def test_sampled_brackets_two_close_roots_rather_than_take_a_dip_for_one() -> None:
    """Hypothesis found it: next to a near-tangent driver (1e-4) a branch crosses zero
    twice within a sample step; the dip between them is small against the residual's
    largest value, but it crosses zero, so it is two roots to bracket, not a tangent one."""
    theta, t, s, arc, n, h, c, rho, hole = construct(
        np.random.default_rng(1304194933), 1, [True, True, False, True], -1e-4
    )
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    assert matches(solve(sy, "sampled"), theta, t, s, 1, 1e-6)


@pytest.mark.parametrize("finder", FINDERS)
def test_a_branch_narrower_than_the_sampling_is_found(finder: str) -> None:
    """Hypothesis found it: a near-tangent driver (1e-4) whose branches exist only on
    an island of 1e-3 rad between two samples (D < 0 at every sample); the pose is on
    it."""
    theta, t, s, arc, n, h, c, rho, hole = construct(
        np.random.default_rng(1304194933), 1, [True, False, False, True], 1e-4
    )
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    grid = np.linspace(-np.pi, np.pi, arcpose.SAMPLES, endpoint=False) + np.pi / arcpose.SAMPLES
    assert (arcpose.driver(sy, grid[None])[3] < 0).all()
    assert matches(solve(sy, finder), theta, t, s, 1, 1e-6 if finder == "sampled" else 1e-9)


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


TANGENT_OFFSETS = [0.0, 1e-12, -1e-12, 1e-9, -1e-7, 1e-6, 1e-4, -1e-4, 1e-3, -1e-3, 1e-2, -1e-2]


@pytest.mark.parametrize("finder", FINDERS)
@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    kind=st.sampled_from([1, 2]),
    second_arc=st.booleans(),
    off=st.sampled_from(TANGENT_OFFSETS),
)
def test_tangent_driver_pose_is_found(
    finder: str, seed: int, kind: int, second_arc: bool, off: float
) -> None:
    # tangent and near-tangent drivers (the two branches meet at, or within 1e-12 ..
    # 1e-2 rad of, the pose's normal direction). The exact finder polishes on the
    # original equations, which are regular there, so it returns the pose to rounding;
    # the sampled finder bisects a branch residual that moves like the square root of
    # an angle error there, and is claimed only off exact tangency, to 1e-6.
    assume(finder == "exact" or abs(off) >= 1e-4)
    rng = np.random.default_rng(seed)
    arcs = [True, second_arc, False, True][: 4 if kind == 1 else 3]
    theta, t, s, arc, n, h, c, rho, hole = construct(rng, kind, arcs, off)
    sy = build_system(kind, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    assert matches(solve(sy, finder), theta, t, s, kind, 1e-9 if finder == "exact" else 1e-6)


@pytest.mark.parametrize("off", [1e-2, 1e-3, 1e-4])
def test_sampled_finds_a_root_pair_next_to_a_branch_end(off: float) -> None:
    # a near-tangent driver whose pose and a second root of the same branch lie 2e-6
    # (off 1e-2) to 5e-8 (off 1e-4) apart, 7e-5 to 7e-9 from the branch end: within one
    # step of the end scan's grid, found as a dip of |F| there (missed before)
    rng = np.random.default_rng(592)
    theta, t, s, arc, n, h, c, rho, hole = construct(rng, 1, [True, True, False, True], off)
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    got = solve(sy, "sampled")
    assert matches(got, theta, t, s, 1, 1e-6)
    exact = solve(sy, "exact")
    assert len(got[0]) == len(exact[0]) == 2


# Constructed exactly tangent drivers (circle / circle, then a line and a circle) whose
# pose the norm's eigenvalues alone miss (its coefficients are up to 1e16 times its
# values next to the pose); the interval search next to the root of D finds them.
NORM_MISSES = [52, 58, 79, 133]


@pytest.mark.parametrize("seed", NORM_MISSES)
def test_exact_finds_a_tangent_pose_the_norm_misses(
    seed: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    rng = np.random.default_rng(seed)
    theta, t, s, arc, n, h, c, rho, hole = construct(rng, 1, [True, True, False, True], 0.0)
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    assert matches(solve(sy, "exact"), theta, t, s, 1, 1e-9)
    with monkeypatch.context() as m:  # the case needs the tangency search
        m.setattr(arcpose, "end_estimates", lambda *a: (np.zeros(0, int),) + (np.zeros(0),) * 2)
        assert not matches(solve(sy, "exact"), theta, t, s, 1, 1e-9)


def _random_system(seed: int, kind: int, pat: int, p_tangent: float) -> System:
    """A constructed system of one pattern of ``kind``; its driver is tangent at the
    pose with probability ``p_tangent`` (when its first peg is on an arc)."""
    pats = PATTERNS_I if kind == 1 else PATTERNS_II
    rng = np.random.default_rng(seed)
    arcs = pats[pat % len(pats)]
    tangent = 0.0 if arcs[0] and rng.random() < p_tangent else None
    *_, arc, n, h, c, rho, hole = construct(rng, kind, arcs, tangent)
    return build_system(kind, arc[None], n[None], h[None], c[None], rho[None], hole[None])


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    kind=st.sampled_from([1, 2]),
    pat=st.integers(0, 6),
    sigma=st.sampled_from([1.0, -1.0]),
    at=st.floats(-math.pi, math.pi),
    log_width=st.floats(-9, 0),
)
def test_branch_enclosure_holds_every_value(
    seed: int, kind: int, pat: int, sigma: float, at: float, log_width: float
) -> None:
    """The interval enclosure of a branch residual over a cell contains the residual
    at every point of the cell where the branch is real (D >= 0)."""
    sy = _random_system(seed, kind, pat, 0.3)
    lo, hi = at, at + 10.0**log_width
    f = arcpose.kernel_fields(sy)
    enc = arcpose._branch_enclosure(*(x[0] for x in f), lo, hi, sigma)
    grid = np.linspace(lo, hi, 65)[None]
    fp, fm, D = arcpose.branches(sy, np.zeros(1, dtype=int), grid)
    val = np.real(fp if sigma > 0 else fm)[D >= 0]
    slack = 1e-12 * max(np.abs(val).max(initial=0.0), 1.0)  # the point values' rounding
    assert (val >= enc[0] - slack).all() and (val <= enc[1] + slack).all()


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    kind=st.sampled_from([1, 2]),
    pat=st.integers(0, 6),
    sigma=st.sampled_from([1.0, -1.0]),
    at=st.floats(-math.pi, math.pi),
    near=st.booleans(),
    log_off=st.floats(-10, -1),
    shift=st.floats(-1, 0),
    log_width=st.floats(-9, -1),
)
def test_mean_value_form_holds_every_value(
    seed: int, kind: int, pat: int, sigma: float, at: float, near: bool, log_off: float,
    shift: float, log_width: float,
) -> None:  # fmt: skip
    """F's mean-value form over a cell, alone (not intersected with the natural
    enclosure, which would hide its errors), contains the residual at every point of
    the cell where the branch is real. ``near``: the cell lies next to a root of D
    (a tangent driver, drawn with probability 0.5), up to touching or holding it,
    where sqrt(D)'s slope is steep, or unbounded (the form must then be the line)."""
    sy = _random_system(seed, kind, pat, 0.5)
    width = 10.0**log_width
    lo = at
    if near:
        roots = arcpose.d_roots(sy, TOL)[1]
        assume(len(roots))
        side = 1.0 if seed % 2 else -1.0
        lo = float(roots[seed % len(roots)]) + side * 10.0**log_off + shift * width
    hi = lo + width
    f = arcpose.kernel_fields(sy)
    enc = arcpose._branch_mean_value(*(x[0] for x in f), lo, hi, sigma)
    grid = np.linspace(lo, hi, 65)[None]
    fp, fm, D = arcpose.branches(sy, np.zeros(1, dtype=int), grid)
    val = np.real(fp if sigma > 0 else fm)[D >= 0]
    slack = 1e-12 * max(np.abs(val).max(initial=0.0), 1.0)  # the point values' rounding
    assert (val >= enc[0] - slack).all() and (val <= enc[1] + slack).all()


@pytest.mark.parametrize("seed", [5, 9])
def test_a_simple_root_next_to_a_tangency_gets_one_start(seed: int) -> None:
    """A driver 0.02 rad off tangency at the pose: the pose is a simple root inside
    the interval search's window. F's natural enclosure there is tens of times wider
    than F's variation over a cell (F is a difference of large terms), so every cell
    within tens of widths of the root was kept: 20 and 50 starts at the pose on these
    seeds. The mean-value form is about |F'| times the cell wide: one start, or two
    where the root lies on a cell boundary."""
    rng = np.random.default_rng(seed)
    theta, *_, arc, n, h, c, rho, hole = construct(rng, 1, [True, False, False, False], 0.02)
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    th = arcpose.end_estimates(sy, TOL)[1]
    off = np.abs(np.remainder(th - theta + math.pi, 2 * math.pi) - math.pi)
    assert 1 <= (off <= 1e-4).sum() <= 2


def _d_cell(sy, lo: float, hi: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The mean-value and the plain enclosure of D over [lo, hi] for row 0 of sy."""
    f = [x[0] for x in arcpose.kernel_fields(sy)]
    cc, c1, r1, n2, h2, c2, r2, H1, H2 = f[0], f[2], f[3], f[4], f[5], f[6], f[7], f[16], f[17]
    dx, dy = H2[0] - H1[0], H2[1] - H1[1]
    hp = 0.5 * math.pi
    c, s = arcpose._icos(lo, hi), arcpose._icos(lo - hp, hi - hp)
    mv = arcpose._d_enclosure(cc, c1, r1, n2, h2, c2, r2, dx, dy, lo, hi, c, s)
    plain = arcpose._driver_enclosure(cc, c1, r1, n2, h2, c2, r2, dx, dy, c, s)[0]
    return mv, plain


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    kind=st.sampled_from([1, 2]),
    pat=st.integers(0, 6),
    at=st.floats(-math.pi, math.pi),
    log_width=st.floats(-9, 0),
)
def test_mean_value_enclosure_of_d_holds_every_value(
    seed: int, kind: int, pat: int, at: float, log_width: float
) -> None:
    """D's mean-value enclosure over a cell contains D at every point of it (negative
    values too: the branch residual's enclosure clips D only after intersecting)."""
    sy = _random_system(seed, kind, pat, 0.5)
    lo, hi = at, at + 10.0**log_width
    (m_lo, m_hi), _ = _d_cell(sy, lo, hi)
    D = arcpose.branches(sy, np.zeros(1, dtype=int), np.linspace(lo, hi, 65)[None])[2]
    slack = 1e-12 * max(np.abs(D).max(), 1.0)  # the point values' rounding
    assert (D >= m_lo - slack).all() and (D <= m_hi + slack).all()


@pytest.mark.parametrize("seed", range(6))
def test_mean_value_enclosure_of_d_is_tight_next_to_its_root(seed: int) -> None:
    """Next to a root of D (a tangent driver) the plain enclosure of D is wider than
    D's variation over the cell by its squares' cancellation (2x to 15x on these
    seeds); the mean-value one is D's variation to within 10% (D is nearly linear on a
    small cell), so the branch cells there are dropped sooner."""
    rng = np.random.default_rng(seed)
    theta, *_, arc, n, h, c, rho, hole = construct(rng, 1, [True, False, False, False], 0.0)
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    lo, hi = theta - 5e-7, theta + 5e-7
    mv, plain = _d_cell(sy, lo, hi)
    D = arcpose.branches(sy, np.zeros(1, dtype=int), np.linspace(lo, hi, 65)[None])[2]
    variation = np.ptp(D)
    assert mv[1] - mv[0] <= 1.1 * variation + 1e-12
    assert plain[1] - plain[0] > 1.5 * (mv[1] - mv[0])


def test_parallel_passenger_lines_do_not_count_the_square_root() -> None:
    """Type I with both passenger pegs on one line: F does not depend on the driver's
    square root (its coefficient is n3 x n4 = 0), so next to a tangent driver its
    enclosure shrinks with the cell like F itself (the filleted bracket kept 188-290
    cells of 1e-7 rad in each such window when sqrt(D)'s width counted twice)."""
    rng = np.random.default_rng(3)
    theta, _, _, arc, n, h, c, rho, hole = construct(rng, 1, [True, False, False, False], 0.0)
    n[3], h[3] = n[2], h[2]
    # peg 4 on peg 3's line: its hole moved along the line's world direction
    R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    along = R @ np.array([-n[2][1], n[2][0]])
    hole[3] = hole[2] + 7.0 * along
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    f = [x[0] for x in arcpose.kernel_fields(sy)]
    d_root = arcpose.d_roots(sy, TOL)[1]
    off = np.abs(np.remainder(d_root - theta + math.pi, 2 * math.pi) - math.pi)
    at = float(d_root[np.argmin(off)])
    for side in (1.0, -1.0):
        lo = at + side * 1e-5
        hi = lo + 1e-7
        enc = arcpose._branch_enclosure(*f, min(lo, hi), max(lo, hi), 1.0)
        grid = np.linspace(min(lo, hi), max(lo, hi), 9)[None]
        fp = np.real(arcpose.branches(sy, np.zeros(1, dtype=int), grid)[0])
        # F's own slope times the cell, not sqrt(D)'s blow-up there
        assert enc[1] - enc[0] <= 100 * (np.ptp(fp) + 1e-12) + 1e-9


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_branches_that_agree_give_their_roots_once_and_simple(seed: int) -> None:
    """Both passenger pegs on one line: F_+ = F_- (the square root's coefficient is
    n3 x n4 = 0), so the norm is a square and each of its roots double, which
    eigenvalues find twice and to ~1e-8; the norm's root P = F_+ gives each once, to
    rounding."""
    rng = np.random.default_rng(seed)
    theta, t, s, arc, n, h, c, rho, hole = construct(rng, 1, [True, False, False, False], None)
    n[3], h[3] = n[2], h[2]
    R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    hole[3] = hole[2] + 7.0 * (R @ np.array([-n[2][1], n[2][0]]))
    sy = build_system(1, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    assume(simple_root(sy, theta))
    _, est = arcpose.norm_estimates(sy, TOL)
    near = np.abs(np.remainder(est - theta + math.pi, 2 * math.pi) - math.pi)
    assert (near <= 1e-6).sum() == 1 and near.min() <= 1e-11
    assert matches(solve(sy, "exact"), theta, t, s, 1, 1e-9)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    kind=st.sampled_from([1, 2]),
    pat=st.integers(0, 6),
    tangent=st.sampled_from([None, 0.0, 1e-6, -1e-3]),
)
def test_exact_poses_satisfy_the_contact_equations(seed: int, kind: int, pat: int, tangent) -> None:
    """Every pose the exact finder returns solves the original equations within eps
    (it is verified by residual), and none is returned twice."""
    pats = PATTERNS_I if kind == 1 else PATTERNS_II
    arcs = pats[pat % len(pats)]
    assume(tangent is None or arcs[0])
    rng = np.random.default_rng(seed)
    theta, t, s, arc, n, h, c, rho, hole = construct(rng, kind, arcs, tangent)
    sy = build_system(kind, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    rows, th, tt, ss = got = solve(sy, "exact")
    f, _ = contact_residuals(sy, rows, th, tt, ss)
    assert (np.abs(f) <= TOL.eps).all()
    if tangent is not None or simple_root(sy, theta):
        assert matches(got, theta, t, s, kind, 1e-9)
    for a in range(len(th)):
        for b in range(a):
            assert abs(th[a] - th[b]) > TOL.pose_theta or np.abs(tt[a] - tt[b]).max() > 1e-6


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from([1, 2]), pat=st.integers(0, 6))
def test_exact_finds_what_sampling_finds(seed: int, kind: int, pat: int) -> None:
    """Differential: on generic systems (all sampled roots simple) the exact finder
    returns every pose the sampled reference finder returns, and no other."""
    pats = PATTERNS_I if kind == 1 else PATTERNS_II
    rng = np.random.default_rng(seed)
    *_, arc, n, h, c, rho, hole = construct(rng, kind, pats[pat % len(pats)], None)
    sy = build_system(kind, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    ref = solve(sy, "sampled")
    for th in ref[1]:
        assume(simple_root(sy, float(th)))
    got = solve(sy, "exact")
    # the sampled poses, polished to the same precision, are the exact ones
    f, _ = contact_residuals(sy, ref[0], ref[1], ref[2], ref[3])
    sure = np.abs(f).max(axis=1) <= 1e-3  # a pose, not a rounding artefact near a tangency
    for k in np.flatnonzero(sure):
        assert matches(got, ref[1][k], ref[2][k], ref[3][k], kind, 1e-6)
    for k in range(len(got[0])):
        assert matches(ref, got[1][k], got[2][k], got[3][k], kind, 1e-6)


def test_two_pegs_on_one_circle_in_one_column() -> None:
    """Both right pegs on one circle with holes in one column: the radical line
    degenerates (k = 0) and the pose needs the vertical-pair form."""
    rng = np.random.default_rng(5)
    tried = 0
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
        if not (abs(p4[1] - p3[1]) > 1.0 and dy > 0):
            continue  # the two pegs too close: not this case
        tried += 1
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
    assert tried >= 10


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


def _trig_from_roots(real: np.ndarray, pairs: np.ndarray, scale: float) -> tuple:
    """Samples (N_FFT,) on the FFT grid of g(theta) = scale * prod sin((theta - r) / 2)
    over the real roots ``real`` (an even count) times prod (cosh b - cos(theta - a))
    over ``pairs`` (a, b) (roots e^{i a} e^{-+b}, off the circle), and its degree."""
    grid = 2 * np.pi * np.arange(arcpose.N_FFT) / arcpose.N_FFT
    g = np.full(arcpose.N_FFT, scale)
    for r in real:
        g = g * np.sin((grid - r) / 2)
    for a, b in pairs:
        g = g * (np.cosh(b) - np.cos(grid - a))
    return g, len(real) // 2 + len(pairs)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n_real=st.integers(0, 5),
    n_pairs=st.integers(0, 3),
    spare=st.integers(0, 2),
)
def test_circle_roots_finds_every_real_root_once(
    seed: int, n_real: int, n_pairs: int, spare: int
) -> None:
    """circle_roots returns each real root of a constructed trig polynomial (simple,
    separated), nothing else within reach of the circle, with a degree bound above the
    true degree too (vanishing top coefficients) and at any scale."""
    rng = np.random.default_rng(seed)
    real = np.sort(rng.uniform(-np.pi, np.pi, 2 * n_real))
    assume(n_real == 0 or np.diff(np.r_[real, real[0] + 2 * np.pi]).min() > 0.05)
    pairs = np.stack([rng.uniform(-np.pi, np.pi, n_pairs), rng.uniform(0.3, 2.0, n_pairs)], 1)
    g, d = _trig_from_roots(real, pairs, 10.0 ** rng.uniform(-6, 6))
    assume(d >= 1)
    coef = np.fft.fft(g) / arcpose.N_FFT
    rows, theta = arcpose.circle_roots(
        coef[None], np.array([d + spare]), arcpose._pole_angle(g[None]), 1e-13, 0.05
    )
    assert (rows == 0).all()
    got = np.sort(theta)
    assert len(got) == len(real), (got, real)
    assert np.abs(np.angle(np.exp(1j * (got - real)))).max(initial=0.0) < 1e-8


def test_circle_roots_finds_a_root_at_pi_and_a_double_root() -> None:
    """A root at theta = pi (where an unturned Cayley map x = tan(theta / 2) puts it
    at infinity: the map is turned to put its pole at the largest sample instead) and
    a double root (a tangent pose, found to about the square root of rounding)."""
    g, d = _trig_from_roots(np.array([0.3, 0.3, 2.0, np.pi]), np.zeros((0, 2)), 1.0)
    coef = np.fft.fft(g) / arcpose.N_FFT
    pole = arcpose._pole_angle(g[None])
    _, theta = arcpose.circle_roots(coef[None], np.array([d]), pole, 1e-13, 0.05)
    theta = np.sort(np.mod(theta, 2 * np.pi))
    assert len(theta) == 4
    assert np.abs(theta[[2, 3]] - [2.0, np.pi]).max() < 1e-10
    assert np.abs(theta[:2] - 0.3).max() < 1e-6


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    P=st.sampled_from([3, 4]),
    log_small=st.one_of(st.floats(-16, -5), st.just(-math.inf)),
)
def test_null_vector_of_a_nearly_singular_jacobian(seed: int, P: int, log_small: float) -> None:
    """deflate_kernel's start: a unit vector that J (its pivots spanning 1e5 or more, or
    exactly singular) sends to within rounding of its smallest singular value."""
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.normal(size=(P, P)))
    V, _ = np.linalg.qr(rng.normal(size=(P, P)))
    sv = np.r_[rng.uniform(0.5, 20.0, P - 1), 10.0**log_small]
    J = U @ np.diag(sv) @ V.T
    v, scratch = np.empty(P), np.empty((8, 8))
    arcpose._null_vector(J, v, scratch, np.empty(8), np.empty(8))
    assert abs(np.linalg.norm(v) - 1.0) < 1e-12
    assert np.linalg.norm(J @ v) <= sv[-1] + 1e-12 * sv.max()


def test_copies_of_a_pose_between_other_poses_at_its_angle_are_one() -> None:
    """Two poses at one angle (the two branches) and a copy of the first: two poses,
    the better polished copy kept (sorted by angle alone the copies were apart)."""
    rows = np.zeros(3, dtype=int)
    theta = np.full(3, 0.5)
    t = np.array([[1.0, 2.0], [5.0, 6.0], [1.0, 2.0 + 1e-12]])
    s, res = np.zeros(3), np.array([1e-12, 1e-13, 1e-14])
    r, _, tt, _ = arcpose.one_per_pose(rows, theta, t, s, res, 1e-7, 1e-9)
    assert len(r) == 2 and {tuple(x) for x in tt} == {(1.0, 2.0 + 1e-12), (5.0, 6.0)}


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from([1, 2]), pat=st.integers(0, 6))
def test_compiled_d_values_are_the_drivers_d(seed: int, kind: int, pat: int) -> None:
    """d_values (d_roots' samples) gives driver()'s D, circle/line and circle/circle."""
    sy = _random_system(seed, kind, pat, 0.3)
    got = arcpose.d_values(*arcpose.kernel_fields(sy), 8)
    grid = 2 * np.pi * np.arange(8) / 8
    want = arcpose.driver(sy, np.broadcast_to(grid, (len(sy), 8)))[3]
    assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


def _plain_newton(sy, m: int, th: float, t: np.ndarray, s: float, steps: int, max_turn: float):
    """polish_kernel's steps for one start without its 2-cycle shortcut -> the final
    pose and whether the run entered a 2-cycle (the pose of two steps before)."""
    P = sy.p_arc.shape[1]
    x = np.array([th, t[0], t[1], s])
    seen: list[np.ndarray] = [x.copy()]
    f, J, step = np.empty(P), np.empty((P, P)), np.empty(P)
    for _ in range(steps):
        args = (sy.p_arc[m], sy.p_n[m], sy.p_h[m], sy.p_c[m], sy.p_rho[m], sy.p_hole[m])
        _contacts(*args, x[0], x[1], x[2], x[3], f, J)
        if not arcpose._gauss(J, f, step):
            break
        scale = max(abs(step[0]) / max_turn, 1.0)
        x2 = x.copy()
        x2[:P] += step / scale  # (theta, t_x, t_y[, s])
        if np.array_equal(x2, x):
            break
        x = x2
        seen.append(x.copy())
    cycled = any(np.array_equal(seen[k], seen[k - 2]) for k in range(2, len(seen)))
    return x, cycled


def _tangent_driver_pose(seed: int) -> tuple[int, float, np.ndarray, float, System]:
    """A constructed pose whose driver is tangent there, Type I or II by the seed's
    parity, with and without a second arc: kind, theta, t, s and the system."""
    rng = np.random.default_rng(seed)
    kind = 1 + seed % 2
    arcs = [True, bool(seed % 3), False, True][: 4 if kind == 1 else 3]
    theta, t, s, arc, n, h, c, rho, hole = construct(rng, kind, arcs, 0.0)
    sy = build_system(kind, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    return kind, theta, t, s, sy


def test_polish_shortcut_of_a_two_cycle_ends_where_all_steps_end() -> None:
    # starts next to tangent driver poses (Newton is slow there and rounding can
    # flip the pose between two neighbours): the kernel, which stops at a 2-cycle and
    # takes the pose of the right parity, ends bit for bit where every step ends
    cycles = 0
    for seed in range(40):
        kind, theta, t, s, sy = _tangent_driver_pose(seed)
        for d in (1e-9, 1e-7, 1e-5, 1e-3):
            for steps in (arcpose.NEWTON, arcpose.NEWTON + 1):
                th0, t0 = theta + d, t + d
                s0 = s + d if kind == 1 else 0.0
                want, cycled = _plain_newton(sy, 0, th0, t0, s0, steps, 0.1)
                cycles += cycled
                th_k, t_k, s_k = np.array([th0]), t0[None].copy(), np.array([s0])
                arcpose.polish_kernel(
                    sy.p_arc, sy.p_n, sy.p_h, sy.p_c, sy.p_rho, sy.p_hole,
                    np.zeros(1, dtype=np.int64), th_k, t_k, s_k, steps, 0.1, 0.0,
                    np.empty(1, dtype=bool),
                )  # fmt: skip
                got = np.array([th_k[0], t_k[0, 0], t_k[0, 1], s_k[0]])
                assert np.array_equal(got, want, equal_nan=True), (seed, d, steps)
    assert cycles > 0  # the shortcut was taken


def _fillet_double_root() -> tuple[System, float]:
    """A peg where a concave fillet (centre (22, 22), R 6, peg r 3) meets its tangent
    line x = 16 + 3 (the filleted bracket's): the driver's offset circle and offset line
    touch at the pose theta = atan2(4, 3), a double root. -> the Type II system, theta."""
    arc = np.array([True, False, False])
    n = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0]])
    h = np.array([0.0, 19.0, 3.0])
    c = np.array([[22.0, 22.0], [np.nan, np.nan], [np.nan, np.nan]])
    rho = np.array([3.0, np.nan, np.nan])
    hole = np.array([[10.0, 0.0], [0.0, 0.0], [-10.0, -20.0]])
    sy = build_system(2, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    return sy, math.atan2(4.0, 3.0)


def _polish_one(sy, th: float, t: np.ndarray, s: float, steps: int):
    th_k, t_k, s_k = np.array([th]), t[None].astype(float), np.array([float(s)])
    conv = np.empty(1, dtype=bool)
    res = arcpose.polish_kernel(
        sy.p_arc, sy.p_n, sy.p_h, sy.p_c, sy.p_rho, sy.p_hole, np.zeros(1, dtype=np.int64),
        th_k, t_k, s_k, steps, 0.1, arcpose.NEWTON_CONVERGED_REL, conv,
    )  # fmt: skip
    return th_k[0], t_k[0], s_k[0], res[0], bool(conv[0])


def test_polish_says_converged_at_a_simple_root_and_not_at_a_double_one() -> None:
    # a simple root: quadratic convergence gets a step within NEWTON_CONVERGED_REL soon
    for seed in range(20):
        kind, theta, t, s, sy = _tangent_driver_pose(seed)
        th, tt, _, res, conv = _polish_one(sy, theta + 1e-4, t + 1e-4, s if kind == 1 else 0.0,
                                           arcpose.NEWTON)  # fmt: skip
        assert conv and res <= 1e-9, seed
        assert abs(th - theta) <= 1e-9 and np.abs(tt - t).max() <= 1e-9, seed
    # a double root (the fillet's junction): the steps only halve, so after
    # NEWTON of them it has not converged, though the residual is already small
    sy, at = _fillet_double_root()
    _, _, _, res, conv = _polish_one(sy, at + 1e-3, np.array([12.6, -33.2]), 0.0,
                                     arcpose.NEWTON)  # fmt: skip
    assert not conv and res <= 1e-6


def test_a_double_root_is_one_pose(monkeypatch: pytest.MonkeyPatch) -> None:
    """A peg where a concave fillet (centre (22, 22), R 6, peg r 3) meets its tangent
    line x = 16 + 3 (the filleted bracket's): the driver's offset circle and offset line
    touch there and the pose is a double root, where Newton only halves the error per
    step. The exact finder gives one pose there, to rounding (the deflated equations);
    after 16 steps its starts had stopped up to 1.2e-4 apart, all within eps: 13 poses,
    not one. Without deflation the further Newton steps bring them within about the
    square root of rounding only (whether they then merge depends on the starts)."""
    sy, at = _fillet_double_root()

    def near() -> tuple[np.ndarray, np.ndarray]:
        _, th, t, _ = solve(sy, "exact")
        pick = np.abs(th - at) <= 1e-6
        return th[pick], t[pick]

    th, t = near()
    assert len(t) == 1 and np.abs(t[0] - [12.6, -33.2]).max() <= 1e-12
    assert abs(th[0] - at) <= 1e-13
    with monkeypatch.context() as m:
        m.setattr(arcpose, "DEFLATE_STEPS", 0)
        th, t = near()
        err = np.abs(t - [12.6, -33.2]).max(axis=1)
        assert len(t) >= 1 and (err > 1e-11).all() and (err <= 1e-5).all()
        m.setattr(arcpose, "NEWTON_MORE", 0)
        assert len(near()[1]) > 1


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    arc2=st.booleans(),
    u=st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
    tangent=st.sampled_from([0.0, 1e-3, None]),
)
def test_d_floor_bounds_d_at_poses_within_eps(
    seed: int, arc2: bool, u: tuple[float, float], tangent: float | None
) -> None:
    """A pose whose driver contacts are within eps of their curves (the curves moved by
    up to eps from exact ones) has D >= -tau/2 (tau/2 the derived bound; end_cells uses
    tau, doubled for rounding); at tangent drivers D is then often negative."""
    rng = np.random.default_rng(seed)
    theta, _, _, arc, n, h, c, rho, hole = construct(rng, 2, [True, arc2, False], tangent)
    eps = 0.05  # large, so that D < 0 is far above rounding
    rho = rho.copy()
    h = h.copy()
    rho[0] += u[0] * eps
    if arc2:
        rho[1] += u[1] * eps
    else:
        h[1] += u[1] * eps
    sy = build_system(2, arc[None], n[None], h[None], c[None], rho[None], hole[None])
    D = arcpose.driver(sy, np.array([[theta]]))[3][0, 0]
    tau = arcpose.d_floor(sy, eps)[0]
    assert D >= -tau / 2 * (1 + 1e-9) - 1e-9, (D, tau)


def test_d_floor_is_needed_at_a_tangent_driver() -> None:
    """At a tangent driver, curves moved by eps the right way make D clearly negative
    at the pose (so dropping cells with D < 0 alone would lose it): within a factor 4
    of the bound for a circle and a line."""
    worst = 0.0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        theta, _, _, arc, n, h, c, rho, hole = construct(rng, 2, [True, False, False], 0.0)
        eps = 0.05
        best = 0.0
        for u0, u1 in ((-1, 1), (-1, -1), (1, 1), (1, -1)):
            r2, h2 = rho.copy(), h.copy()
            r2[0] += u0 * eps
            h2[1] += u1 * eps
            sy = build_system(2, arc[None], n[None], h2[None], c[None], r2[None], hole[None])
            D = arcpose.driver(sy, np.array([[theta]]))[3][0, 0]
            best = min(best, D / (arcpose.d_floor(sy, eps)[0] / 2))
        worst = min(worst, best)
        assert best < -0.25, seed
    assert worst >= -1.0 - 1e-9


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from([1, 2]), pat=st.integers(0, 6))
def test_rows_equal_up_to_peg_order_and_translation_share_their_poses(
    seed: int, kind: int, pat: int
) -> None:
    """A row whose pegs are another's in another order on each jaw, all holes moved by d,
    is solved once: it gets the other's poses with t + d, and they solve its own
    equations; a row with one peg moved is a class of its own."""
    pats = PATTERNS_I if kind == 1 else PATTERNS_II
    rng = np.random.default_rng(seed)
    *_, arc, n, h, c, rho, hole = construct(rng, kind, pats[pat % len(pats)], None)
    hole = np.round(hole * 8) / 8  # on a binary grid, as lattice holes are: moved exactly
    perm = np.r_[rng.permutation(2), 2 + rng.permutation(2)] if kind == 1 else rng.permutation(3)
    d = rng.integers(-3, 4, 2) * 10.0
    moved_h, moved_rho = h.copy(), rho.copy()  # one peg's curve moved by 0.5
    if arc[0]:
        moved_rho[0] += 0.5
    else:
        moved_h[0] += 0.5
    rows = [
        (arc, n, h, c, rho, hole),
        (arc[perm], n[perm], h[perm], c[perm], rho[perm], hole[perm] + d),
        (arc, n, moved_h, c, moved_rho, hole),
    ]
    sy = build_system(kind, *(np.stack([r[i] for r in rows]) for i in range(6)))
    rep, of, shift = arcpose.equivalent_rows(sy)
    assert of[0] == of[1] != of[2]
    assert (shift[rep] == 0).all() and np.array_equal(shift[1] - shift[0], d)
    got = solve(sy, "exact")
    alone = [solve(sy.take(np.array([m])), "exact") for m in range(3)]
    assume(len(alone[0][0]))
    f, _ = contact_residuals(sy, *got)
    assert (np.abs(f) <= TOL.eps).all()
    for m in (0, 1):
        mine = got[0] == m
        assert mine.sum() == len(alone[0][0])
        assert np.allclose(got[1][mine], alone[0][1], atol=1e-9)
        assert np.allclose(got[2][mine], alone[0][2] + (d if m == 1 else 0.0), atol=1e-9)
    # the moved peg's row is solved on its own
    mine = got[0] == 2
    assert mine.sum() == len(alone[2][0])


def test_a_flat_double_root_that_newton_calls_converged_is_deflated(examples_dir) -> None:  # type: ignore[no-untyped-def]
    """The plate with a round hole, three left pegs whose pose (-24.4, -55.8, theta =
    atan2(3, 4)) puts one at a slot's end: a double root where the residual is
    flat, so from the simple root of the norm's P Newton takes a step below
    NEWTON_CONVERGED_REL 1.2e-7 away (f is rounding there, so the step is noise). The
    Jacobian's pivots say so, and the pose comes out to rounding."""
    import json

    from enumerator.model import parse_kit, parse_part
    from enumerator.reference import make_slots

    d = json.loads((examples_dir / "arcs" / "plate-round-hole.json").read_text())
    part = parse_part(d.get("part", d)).in_units("mm")
    kit = parse_kit({"units": "mm", "lx": 10, "ly": 10, "radii": [3.0]})
    slots = make_slots(part, kit)
    k = [int(np.flatnonzero((slots.edge == e) & (slots.radius == 3.0))[0]) for e in (1, 3, 5)]
    left = np.array([k])
    hole = np.array([[[0, 0], [-4, -4], [-2, -3]]]) * 10.0
    sy = build_system(2, slots.arc[left], slots.n[left], slots.h[left], slots.centre[left],
                      slots.rho[left], hole)  # fmt: skip
    _, th, t, _ = solve_with(sy, "exact", part.tol)
    pick = np.abs(th - math.atan2(3.0, 4.0)) <= 1e-6
    assert pick.sum() == 1
    assert np.abs(t[pick][0] - [-24.4, -55.8]).max() <= 1e-12
