"""Edge-quartet pruning: exact against an LP, and sound against sampled contacts."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from enumerator.quartets import fc_possible as _fc_possible
from enumerator.tolerance import Tolerance

TOL = Tolerance(diameter=1.0)  # the quartet thresholds are relative


def fc_possible(
    m: np.ndarray, tlo: np.ndarray, thi: np.ndarray, e: np.ndarray, margin: float
) -> bool:
    return _fc_possible(m, tlo, thi, e, margin, TOL.sign_rel, TOL.triple_degenerate)


def _lp_feasible(m: np.ndarray, tlo: np.ndarray, thi: np.ndarray) -> bool:
    """lambda >= 0, sum 1, sum lambda m = 0, y_k in lambda_k [tlo, thi], sum y = 0.

    y_k stands for lambda_k tau_k, which makes the bilinear condition linear.
    """
    # variables: lambda (4), y (4)
    a_eq = np.zeros((4, 8))
    a_eq[0, :4] = 1.0
    a_eq[1, :4] = m[:, 0]
    a_eq[2, :4] = m[:, 1]
    a_eq[3, 4:] = 1.0
    b_eq = np.array([1.0, 0.0, 0.0, 0.0])
    a_ub = np.zeros((8, 8))
    for k in range(4):
        a_ub[k, k], a_ub[k, 4 + k] = tlo[k], -1.0  # lambda tlo - y <= 0
        a_ub[4 + k, k], a_ub[4 + k, 4 + k] = -thi[k], 1.0  # y - lambda thi <= 0
    res = linprog(
        np.zeros(8), A_ub=a_ub, b_ub=np.zeros(8), A_eq=a_eq, b_eq=b_eq,
        bounds=[(0, None)] * 4 + [(None, None)] * 4, method="highs",
    )  # fmt: skip
    return bool(res.status == 0)


def _minors_fc(m: np.ndarray, tau: np.ndarray) -> bool:
    w = np.vstack([m.T, tau])  # (3, 4)
    lam = np.array([(-1.0) ** k * np.linalg.det(np.delete(w, k, axis=1)) for k in range(4)])
    amax = np.abs(lam).max()
    return bool(amax > 0 and np.abs(lam).min() > 1e-9 * amax and len(set(np.sign(lam))) == 1)


quartet = st.tuples(
    st.lists(st.floats(-np.pi, np.pi), min_size=4, max_size=4),
    st.lists(st.floats(-5.0, 5.0), min_size=4, max_size=4),
    st.lists(st.floats(0.0, 4.0), min_size=4, max_size=4),
    st.integers(0, 2**31),
)


def _instance(q: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ang, lo, width, _ = q
    m = np.column_stack([np.cos(ang), np.sin(ang)])
    tlo = np.asarray(lo, dtype=float)
    return m, tlo, tlo + np.asarray(width, dtype=float)


@settings(max_examples=300, deadline=None)
@given(quartet)
def test_matches_lp(q: tuple) -> None:
    m, tlo, thi = _instance(q)
    e = np.arange(4)
    exact = fc_possible(m, tlo, thi, e, 0.0)
    lp = _lp_feasible(m, tlo, thi)
    if exact != lp:
        # only a borderline instance may differ: a small margin must settle it
        assert fc_possible(m, tlo, thi, e, 1e-7) or not _lp_feasible(m, tlo - 1e-7, thi + 1e-7)


@settings(max_examples=200, deadline=None)
@given(quartet)
def test_sound_against_sampled_contacts(q: tuple) -> None:
    m, tlo, thi = _instance(q)
    rng = np.random.default_rng(q[3])
    if fc_possible(m, tlo, thi, np.arange(4), 1e-9):
        return
    for _ in range(200):
        tau = tlo + rng.uniform(0.0, 1.0, 4) * (thi - tlo)
        assert not _minors_fc(m, tau)


def test_known_cases() -> None:
    # a square's four sides, contacts anywhere: closure is possible (torques can cancel)
    m = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    lo, hi = np.full(4, -1.0), np.full(4, 1.0)
    e = np.arange(4)
    assert fc_possible(m, lo, hi, e, 0.0)
    # same normals, every torque positive: they cannot cancel
    assert not fc_possible(m, lo + 2.0, hi + 2.0, e, 0.0)
    # normals in one half-plane cannot balance
    m2 = np.array([[1.0, 0.0], [0.0, 1.0], [0.7, 0.7], [0.6, 0.8]])
    assert not fc_possible(m2, lo, hi, e, 0.0)
    # edge indices select rows
    assert fc_possible(np.vstack([m2, m]), np.r_[lo, lo], np.r_[hi, hi], e + 4, 0.0)


def test_triple_tables_give_the_same_answers() -> None:
    from enumerator.quartets import _crosses, _fc4, _triple_tables

    rng = np.random.default_rng(3)
    ang = rng.uniform(-np.pi, np.pi, 9)
    ang[3] = ang[2] + np.pi  # an antiparallel pair
    m = np.column_stack([np.cos(ang), np.sin(ang)])
    tlo = rng.uniform(-5, 5, 9)
    thi = tlo + rng.uniform(0, 4, 9)
    F, G = _triple_tables(_crosses(m), tlo, thi, TOL.sign_rel, TOL.triple_degenerate)
    seen = set()
    for e in rng.integers(0, 9, (3000, 4)):
        a = fc_possible(m, tlo, thi, e, 1e-9)
        assert a == _fc4(F, G, e[0], e[1], e[2], e[3], 1e-9), e
        seen.add(a)
    assert seen == {True, False}
