"""Ranking kernels: the closed forms against the conic programs (SPEC 4)."""

from __future__ import annotations

import dpp
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ranking import conic, fast
from ranking.contacts import ContactSet, friction_generators, null_vector, wrench_matrix
from ranking.task import parse_task
from ranking.tolerance import AGREE_REL
from ranking.worst import REASON_NOT_CLOSURE

RHO = 1.5  # contact points lie in [-1, 1]^2, so |p - o| <= sqrt(2) < RHO
WELL_POSED = 1e-3  # random sets kept when min |lambda| >= this * max |lambda|


def to_closure(points: np.ndarray, normals: np.ndarray) -> ContactSet:
    """Random contacts made force closure: flipping contact k's normal flips every
    lambda_j but lambda_k, so flipping those whose sign differs from lambda_0 leaves
    all four of one sign (SPEC V5). (N, 4, 2) each."""
    lam, _ = null_vector(ContactSet(points, normals, np.zeros(2), RHO).wrenches())
    flip = np.sign(lam) != np.sign(lam[:, :1])
    return ContactSet(points, np.where(flip[..., None], -normals, normals), np.zeros(2), RHO)


def random_closure_sets(n: int, seed: int) -> ContactSet:
    """``n`` random well-posed force-closure contact sets."""
    rng = np.random.default_rng(seed)
    m = 2 * n
    ang = rng.uniform(0, 2 * np.pi, (m, 4))
    cs = to_closure(rng.uniform(-1, 1, (m, 4, 2)), np.stack([np.cos(ang), np.sin(ang)], -1))
    lam, closure = null_vector(cs.wrenches())
    keep = closure & (lam.min(axis=1) >= WELL_POSED * lam.max(axis=1))
    assert keep.sum() >= n
    return cs.take(np.flatnonzero(keep)[:n])


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def unit_rows(x: np.ndarray) -> np.ndarray:
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    r = np.sqrt(1 - z**2)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


@pytest.fixture(scope="module")
def sets() -> ContactSet:
    return random_closure_sets(3000, seed=7)


@pytest.fixture(scope="module")
def task() -> np.ndarray:
    rng = np.random.default_rng(3)
    return rng.normal(size=(4, 3))


@pytest.fixture(scope="module")
def fast_all(sets: ContactSet, task: np.ndarray) -> dict[str, object]:
    g = sets.wrenches()
    lam, closure = null_vector(g)
    return {
        "ball": fast.f_ball(g, lam, closure),
        "com": fast.f_com(g, lam, closure),
        "task": fast.f_task(g, lam, closure, task),
    }


@pytest.fixture(scope="module")
def conic_all(sets: ContactSet, task: np.ndarray) -> dict[str, object]:
    solver = conic.BatchSolver()
    out: dict[str, object] = dict(conic.facet_metrics(sets, ("ball", "com"), solver))
    out["task"] = conic.f_task(sets, task, 0.0, solver)
    return out


# --------------------------------------------------------------------------- kernels


def test_null_vector_spans_null_space(sets: ContactSet) -> None:
    g = sets.wrenches()
    lam, closure = null_vector(g)
    assert closure.all()
    assert (lam > 0).all()
    assert np.abs(np.einsum("nik,nk->ni", g, lam)).max() < 1e-12


def test_not_closure_is_masked_not_raised() -> None:
    # all four contacts push to +x: no force closure, and a repeated contact (rank < 3)
    pts = np.array([[[0, 0], [0, 1], [1, 0], [1, 1.0]], [[0, 0], [0, 0], [0, 0], [0, 0.0]]])
    nrm = np.tile(np.array([1.0, 0.0]), (2, 4, 1))
    cs = ContactSet(pts, nrm, np.zeros(2), RHO)
    g = cs.wrenches()
    lam, closure = null_vector(g)
    assert not closure.any()
    for res in (
        fast.f_ball(g, lam, closure),
        fast.f_com(g, lam, closure),
        fast.f_task(g, lam, closure, np.eye(3)),
        *conic.facet_metrics(cs).values(),
        conic.f_task(cs, np.eye(3), 0.3),
    ):
        assert not res.ok.any()
        assert np.isnan(res.value).all()
        assert list(res.reason) == [REASON_NOT_CLOSURE] * 2


def test_mixed_batch_keeps_good_rows(sets: ContactSet) -> None:
    good = sets.take(slice(0, 3))
    pts = np.concatenate([good.points, np.zeros((1, 4, 2))])
    nrm = np.concatenate([good.normals, np.tile([1.0, 0.0], (1, 4, 1))])
    cs = ContactSet(pts, nrm, good.o, good.rho)
    g = cs.wrenches()
    lam, closure = null_vector(g)
    res_fast = fast.f_ball(g, lam, closure)
    res_conic = conic.f_ball(cs)
    assert list(res_fast.ok) == [True, True, True, False]
    assert list(res_conic.ok) == [True, True, True, False]
    assert rel_err(res_conic.value[:3], res_fast.value[:3]) < AGREE_REL


def test_phi_forces_resist_the_wrench(sets: ContactSet, task: np.ndarray) -> None:
    g = sets.wrenches()
    lam, _ = null_vector(g)
    value, f = fast.phi(g, lam, task)
    assert (f >= 0).all()
    resid = np.einsum("nik,nqk->nqi", g, f) + task[None]
    assert np.abs(resid).max() < 1e-9 * max(1.0, float(value.max()))
    assert np.allclose(f.max(axis=-1), value)
    assert np.isclose(f.min(axis=-1), 0, atol=1e-12).all()  # the optimum has a zero force


def test_friction_generators_reduce_to_normals_without_friction(sets: ContactSet) -> None:
    gen = friction_generators(sets.points, sets.normals, sets.o, sets.rho, 0.0)
    g = sets.wrenches()
    assert np.allclose(gen[..., 0::2], g) and np.allclose(gen[..., 1::2], g)


def test_parse_task_wrenches_about_o() -> None:
    o = np.array([1.0, 2.0])
    w = parse_task(
        [{"point": [1, 2], "force": [3, 4]}, {"point": [2, 2], "force": [0, 1], "torque": 5}],
        o,
        2.0,
    )
    assert np.allclose(w, [[3, 4, 0], [0, 1, (1 * 1 + 5) / 2.0]])


@pytest.mark.parametrize(
    "bad",
    [
        [],
        {"point": [0, 0], "force": [1, 0]},
        [{"point": [0, 0]}],
        [{"point": [0], "force": [1, 0]}],
        [{"point": [0, 0], "force": [1, float("nan")]}],
        [{"point": [0, 0], "force": [1, 0], "torque": "big"}],
        [{"point": [0, 0], "force": [1, 0], "moment": 1}],
    ],
)
def test_parse_task_rejects_bad_input(bad: object) -> None:
    from fixvise.errors import InputError

    with pytest.raises(InputError, match="task"):
        parse_task(bad, np.zeros(2), 1.0)


# --------------------------------------------------------------------------- DPP


def test_cvxpy_problems_are_dpp() -> None:
    for n_rays in (4, 8):
        assert dpp.PhiProblem(n_rays).problem.is_dpp()
    assert dpp.SupportProblem().problem.is_dpp()


def test_dpp_solver_agrees_with_fast_path(sets: ContactSet, task: np.ndarray) -> None:
    few = sets.take(slice(0, 15))
    g = few.wrenches()
    lam, closure = null_vector(g)
    solver = dpp.DppSolver()
    got = conic.facet_metrics(few, ("ball", "com"), solver)
    got_task = conic.f_task(few, task, 0.0, solver)
    assert got["ball"].ok.all() and got["com"].ok.all() and got_task.ok.all()
    assert rel_err(got["ball"].value, fast.f_ball(g, lam, closure).value) < AGREE_REL
    assert rel_err(got["com"].value, fast.f_com(g, lam, closure).value) < AGREE_REL
    assert rel_err(got_task.value, fast.f_task(g, lam, closure, task).value) < AGREE_REL


# --------------------------------------------------------------------------- agreement


@pytest.mark.parametrize("name", ["ball", "com", "task"])
def test_fast_and_conic_agree_on_thousands(
    name: str, sets: ContactSet, fast_all: dict, conic_all: dict
) -> None:
    f, c = fast_all[name], conic_all[name]
    assert len(f) >= 2500
    assert f.ok.all(), set(f.reason)
    assert c.ok.all(), set(c.reason)
    assert rel_err(c.value, f.value) < AGREE_REL
    scale = f.value[:, None]
    assert np.max(np.abs(c.forces - f.forces) / scale) < AGREE_REL
    assert np.array_equal(c.index, f.index) or name != "task"


def test_worst_wrench_attains_the_metric(sets: ContactSet, fast_all: dict) -> None:
    g = sets.wrenches()
    lam, _ = null_vector(g)
    for name in ("ball", "com"):
        res = fast_all[name]
        assert np.allclose(np.linalg.norm(res.wrench, axis=1), 1.0)
        value, _ = fast.phi(g, lam, res.wrench[:, None, :])
        assert rel_err(value[:, 0], res.value) < 1e-9
    assert np.all(fast_all["com"].wrench[:, 2] == 0)
    assert np.all(fast_all["com"].value <= fast_all["ball"].value * (1 + 1e-12))


def _sampled_max(g: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """max over ``dirs`` (N, K, 3) of phi, one LP per (configuration, wrench)."""
    n, k, _ = dirs.shape
    value, _, ok, reason = conic.phi_many(
        conic.BatchSolver(), np.repeat(g, k, axis=0), dirs.reshape(n * k, 3)
    )
    assert ok.all(), set(reason)
    return value.reshape(n, k).max(axis=1)


def _cap(centre: np.ndarray, radius: float, k: int, seed: int) -> np.ndarray:
    """(N, k, 3) random unit vectors within ``radius`` (rad) of each centre (N, 3)."""
    rng = np.random.default_rng(seed)
    v = centre[:, None, :] + radius * rng.uniform(-1, 1, (len(centre), k, 3)) / np.sqrt(3)
    return unit_rows(v)


def test_dense_sampling_approaches_from_below(sets: ContactSet) -> None:
    few = sets.take(slice(0, 6))
    g = few.wrenches()
    lam, closure = null_vector(g)
    ball = fast.f_ball(g, lam, closure)
    com = fast.f_com(g, lam, closure)
    n = len(few)
    gaps = []
    for k in (300, 3000):
        best = _sampled_max(g, np.broadcast_to(fibonacci_sphere(k), (n, k, 3)))
        assert np.all(best <= ball.value * (1 + AGREE_REL))
        gaps.append(np.mean(1 - best / ball.value))
    assert gaps[1] < gaps[0] and gaps[1] < 1e-2
    # ever closer caps around the worst wrench: the samples close in, never exceed
    for radius, gap in ((1e-1, 1e-1), (1e-2, 1e-2), (1e-4, 1e-4)):
        best = _sampled_max(g, _cap(ball.wrench, radius, 400, seed=int(1 / radius)))
        assert np.all(best <= ball.value * (1 + AGREE_REL))
        assert np.all(best >= ball.value * (1 - gap))
    for k, gap in ((60, 1e-1), (2000, 1e-4)):
        t = np.linspace(0, 2 * np.pi, k, endpoint=False) + 0.1
        circle = np.column_stack([np.cos(t), np.sin(t), np.zeros_like(t)])
        best = _sampled_max(g, np.broadcast_to(circle, (n, k, 3)))
        assert np.all(best <= com.value * (1 + AGREE_REL))
        assert np.all(best >= com.value * (1 - gap))


def test_friction_never_increases_phi(sets: ContactSet, task: np.ndarray) -> None:
    few = sets.take(slice(0, 300))
    base = conic.f_task(few, task, 0.0)
    previous = base.value
    for mu in (0.1, 0.3, 1.0):
        res = conic.f_task(few, task, mu)
        assert res.ok.all(), set(res.reason)
        assert res.tangential is not None
        assert np.all(np.abs(res.tangential) <= mu * res.forces * (1 + 1e-6) + 1e-9)
        assert np.all(res.value <= previous * (1 + AGREE_REL))
        previous = res.value


def test_degenerate_chunk_is_resolved_block_by_block(sets: ContactSet) -> None:
    # a chunk with an infeasible block: Clarabel fails the chunk, the others survive
    g = sets.wrenches()[:5].copy()
    g[2] = np.tile(g[2][:, :1], (1, 4))  # four equal contacts: only +g_0 directions
    w = np.tile(np.array([0.3, -0.2, 0.9]), (5, 1))
    ans = conic.BatchSolver(chunk=8).phi(g, unit_rows(w))
    assert list(ans.ok) == [True, True, False, True, True]
    assert "status" in ans.reason[2]


# --------------------------------------------------------------------------- hypothesis

contact_arrays = st.tuples(
    arrays(np.float64, (4,), elements=st.floats(0, 2 * np.pi)),
    arrays(np.float64, (4, 2), elements=st.floats(-1, 1)),
    arrays(np.float64, (3,), elements=st.floats(-1, 1)),
    st.floats(0.05, 1.0),
)


def _one_set(data: tuple) -> tuple[ContactSet, np.ndarray, float]:
    ang, pts, w, mu = data
    cs = to_closure(pts[None], np.stack([np.cos(ang), np.sin(ang)], axis=-1)[None])
    lam, closure = null_vector(cs.wrenches())
    assume(closure[0] and lam[0].min() >= WELL_POSED * lam[0].max())
    assume(np.linalg.norm(w) >= 1e-3)
    return cs, w, mu


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(contact_arrays)
def test_hypothesis_fast_matches_lp(data: tuple) -> None:
    cs, w, mu = _one_set(data)
    g = cs.wrenches()
    lam, _closure = null_vector(g)
    value, _f = fast.phi(g, lam, w[None])
    for solver in (conic.BatchSolver(), dpp.DppSolver()):
        lp_value, _coef, ok, reason = conic.phi_many(solver, g, w[None])
        assert ok[0], reason[0]
        assert abs(lp_value[0] - value[0, 0]) <= AGREE_REL * value[0, 0]
    gen = friction_generators(cs.points, cs.normals, cs.o, cs.rho, mu)
    fr_value, _, ok, reason = conic.phi_many(conic.BatchSolver(), gen, w[None])
    assert ok[0], reason[0]
    assert fr_value[0] <= value[0, 0] * (1 + AGREE_REL)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(contact_arrays)
def test_hypothesis_ball_and_com_bound_every_unit_wrench(data: tuple) -> None:
    cs, w, _ = _one_set(data)
    g = cs.wrenches()
    lam, closure = null_vector(g)
    ball = fast.f_ball(g, lam, closure).value[0]
    com = fast.f_com(g, lam, closure).value[0]
    assume(np.linalg.norm(w[:2]) >= 1e-3)
    u = w / np.linalg.norm(w)
    value, _ = fast.phi(g, lam, np.stack([u, [*unit_rows(u[None, :2])[0], 0.0]]))
    assert value[0, 0] <= ball * (1 + 1e-12)
    assert value[0, 1] <= com * (1 + 1e-12)
    h = conic.facet_supports(g, conic.BatchSolver())[1]
    assert abs(1 / h.min() - ball) <= AGREE_REL * ball


def test_wrench_matrix_shape_and_torque() -> None:
    p = np.array([[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]])
    m = np.array([[[0.0, 1.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0]]])
    g = wrench_matrix(p, m, np.zeros(2), 2.0)
    assert g.shape == (1, 3, 4)
    assert np.allclose(g[0, 2], [0.5, -0.5, -0.5, 0.5])


def test_contacts_from_pegs_names_the_configuration_of_a_peg_off_its_edge() -> None:
    from enumerator.model import parse_kit, parse_part
    from fixvise.errors import InputError
    from ranking.contacts import contacts_from_pegs

    part = parse_part(
        {"name": "sq", "units": "mm", "outer": [[0, 0], [20, 0], [20, 20], [0, 20]]}, where="t"
    )
    kit = parse_kit({"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5]}, where="t")
    # the square moved by (2.5, -5), unrotated: left pegs centred on x = 0 touch its edge
    # 3 (x = 2.5 in the world), right pegs centred on x = gap_x = 25 its edge 1 (x = 22.5)
    pose = np.array([[0.0, 2.5, -5.0]])
    gap_x = np.array([25.0])
    right = np.array([[False, False, True, True]])
    col = np.array([[0, 0, 0, 0]])
    row = np.array([[0, 1, 0, 1]])
    radii = np.full((1, 4), 2.5)
    edges = np.array([[3, 3, 1, 1]])
    cs = contacts_from_pegs(part, kit, pose, gap_x, right, col, row, radii, edges)
    np.testing.assert_allclose(cs.points[0, :, 0], [0.0, 0.0, 20.0, 20.0], atol=1e-12)
    with pytest.raises(InputError, match="stored: configuration 42: peg 2 does not touch edge 1"):
        contacts_from_pegs(
            part, kit, pose, gap_x + 1.0, right, col, row, radii, edges, "stored", [42]
        )
    with pytest.raises(InputError, match="configuration 42: peg 0: edge 9 does not exist"):
        contacts_from_pegs(
            part, kit, pose, gap_x, right, col, row, radii, np.array([[9, 3, 1, 1]]), "s", [42]
        )
