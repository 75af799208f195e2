"""Validity checks V1-V8 (SPEC 2) against independent computations.

- Force closure: the signed-minor rule of V5 (``validity.wrench_minors``) against a
  linear program (HiGHS): is there ``lambda >= 1`` with ``M lambda = 0``?
- Every rule of :func:`enumerator.validity.check`, rule by rule, against a validator
  written here from the SPEC text with shapely distances and an LP for closure, on
  the pose-solved candidates of a tiny part (valid ones and rejected ones).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
import shapely.affinity
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from enumerator import reference
from enumerator.model import Kit, Part, parse_kit, parse_part
from enumerator.validity import Candidates, check, contact_minors, peg_centres

# ------------------------------------------------------------------ force closure


def minors_of(points: np.ndarray, pushes: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """``wrench_minors`` on raw contacts: points (N, 4, 2), push directions (N, 4, 2)."""
    return contact_minors(points, -pushes, origin)


def fc_rule(lam: np.ndarray) -> np.ndarray:
    """SPEC V5 with SPEC 5's tolerance, from the signed minors."""
    a = np.abs(lam)
    same = (np.sign(lam) == np.sign(lam[:, :1])).all(axis=1)
    return same & (a.min(axis=1) > 1e-9 * a.max(axis=1))


def wrench_matrix(points: np.ndarray, pushes: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """M = [w_1 .. w_4] (3x4) of one contact set, written out from SPEC V5."""
    q = points - origin
    tau = q[:, 0] * pushes[:, 1] - q[:, 1] * pushes[:, 0]
    return np.vstack([pushes[:, 0], pushes[:, 1], tau])


def lp_closure(m: np.ndarray) -> bool:
    """Frictionless force closure by LP: M has rank 3 and some lambda >= 1 has M lambda = 0."""
    if np.linalg.matrix_rank(m, tol=1e-9 * max(1.0, np.abs(m).max())) < 3:
        return False
    res = linprog(np.zeros(4), A_eq=m, b_eq=np.zeros(3), bounds=[(1, None)] * 4, method="highs")
    assert res.status in (0, 2), res.message
    return bool(res.status == 0)


def null_ratio(m: np.ndarray) -> float:
    """min |v| / max |v| of M's null vector (SVD): how far from a closure boundary."""
    v = np.linalg.svd(m)[2][-1]
    return float(np.abs(v).min() / np.abs(v).max())


def random_contacts(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    pts = rng.uniform(-20, 20, (n, 4, 2))
    ang = rng.uniform(-math.pi, math.pi, (n, 4))
    return pts, np.stack([np.cos(ang), np.sin(ang)], axis=-1)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), flip=st.booleans())
def test_force_closure_rule_agrees_with_lp(seed: int, flip: bool) -> None:
    rng = np.random.default_rng(seed)
    pts, push = random_contacts(rng, 60)
    origin = rng.uniform(-5, 5, 2)
    lam = minors_of(pts, push, origin)
    if flip:
        # flipping contact k's direction flips every lambda but lambda_k: make all of
        # one sign, so that about half the sets are in force closure
        bad = np.sign(lam) != np.sign(lam[:, :1])
        push = np.where(bad[..., None], -push, push)
        lam = minors_of(pts, push, origin)
    rule = fc_rule(lam)
    compared = 0
    for k in range(len(pts)):
        m = wrench_matrix(pts[k], push[k], origin)
        if null_ratio(m) < 1e-6:
            continue  # too close to the boundary for an LP with tolerances
        compared += 1
        assert rule[k] == lp_closure(m), (pts[k], push[k], lam[k])
    assert compared >= 50


def test_force_closure_batch_has_both_outcomes() -> None:
    rng = np.random.default_rng(3)
    pts, push = random_contacts(rng, 400)
    lam = minors_of(pts, push, np.zeros(2))
    rule = fc_rule(lam)
    lp = np.array(
        [lp_closure(wrench_matrix(p, q, np.zeros(2))) for p, q in zip(pts, push, strict=True)]
    )
    assert 10 < rule.sum() < 390
    assert (rule == lp).all()


def test_minors_are_the_null_vector() -> None:
    rng = np.random.default_rng(5)
    pts, push = random_contacts(rng, 50)
    origin = np.array([1.5, -2.0])
    lam = minors_of(pts, push, origin)
    for k in range(50):
        m = wrench_matrix(pts[k], push[k], origin)
        np.testing.assert_allclose(m @ lam[k], 0, atol=1e-9 * np.abs(lam[k]).max() * 40)
        # and they are the cofactors: lambda_k = +-det(M without column k), alternating
        raw = [np.linalg.det(np.delete(m, q, axis=1)) for q in range(4)]
        alt = np.array([(-1) ** q * raw[q] for q in range(4)])
        np.testing.assert_allclose(np.abs(alt), np.abs(lam[k]), rtol=1e-9, atol=1e-12)
        assert abs(np.dot(alt, lam[k]) / np.dot(alt, alt)) == pytest.approx(1, rel=1e-9)


def test_square_pinwheel_alternating_signs_matter() -> None:
    # square [-1, 1]^2: bottom, right, top, left contacts in a pinwheel: force closure
    pts = np.array([[[0.5, -1], [1, -0.5], [-0.5, 1], [-1, 0.5]]], dtype=float)
    push = np.array([[[0, 1], [-1, 0], [0, -1], [1, 0]]], dtype=float)
    lam = minors_of(pts, push, np.zeros(2))
    assert fc_rule(lam)[0]
    assert lp_closure(wrench_matrix(pts[0], push[0], np.zeros(2)))
    # the plain minors do not all have one sign: the (-1)^k is what makes the rule
    m = wrench_matrix(pts[0], push[0], np.zeros(2))
    raw = np.array([np.linalg.det(np.delete(m, q, axis=1)) for q in range(4)])
    assert not (np.sign(raw) == np.sign(raw[0])).all()
    # the mirrored pinwheel with the same torque sign everywhere is not closure
    pts2 = np.array([[[0.5, -1], [1, 0.5], [-0.5, 1], [-1, -0.5]]], dtype=float)
    assert not fc_rule(minors_of(pts2, push, np.zeros(2)))[0]
    assert not lp_closure(wrench_matrix(pts2[0], push[0], np.zeros(2)))


def test_degenerate_wrench_sets_are_not_closure() -> None:
    o = np.zeros(2)
    cases = [
        # four forces through one point: no torque at all
        (np.zeros((4, 2)), np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], float)),
        # all parallel
        (np.array([[0, 0], [0, 1], [0, 2], [0, 3]], float), np.array([[1, 0]] * 4, float)),
        # two opposed pairs on one line each: rank 2
        (
            np.array([[0, 0], [1, 0], [0, 0], [0, 1]], float),
            np.array([[1, 0], [-1, 0], [0, 1], [0, -1]], float),
        ),
        # three pushes in one half-plane
        (
            np.array([[0, 0], [1, 0], [2, 1], [3, -1]], float),
            np.array([[0, 1], [0.3, 1], [-0.2, 1], [1, 0.1]], float),
        ),
    ]
    for pts, push in cases:
        push = push / np.linalg.norm(push, axis=1)[:, None]
        assert not fc_rule(minors_of(pts[None], push[None], o))[0]
        assert not lp_closure(wrench_matrix(pts, push, o))


# ------------------------------------------------------------------ V1-V8, rule by rule

TRI = {"name": "tri", "outer": [[0, 0], [30, 0], [12, 22]]}
KEEPOUT = [[[20, -6], [26, -6], [26, 2], [20, 2]]]  # over the bottom edge, outside too
KIT = {"lx": 12, "ly": 12, "radii": [3]}


def precheck_candidates(part: Part, kit: Kit, limit: int, seed: int) -> Candidates:
    """Pose-solved candidates of the reference search before V1-V8 (valid or not)."""
    slots = reference.make_slots(part, kit)
    out = []
    for kind, combo in reference.reference_work(part, kit):
        if kind == "I":
            out.append(reference._type1_candidates(part, kit, slots, combo))
        else:
            out.extend(reference._type2_candidates(part, kit, slots, combo))
    cand = Candidates.concat([c for c in out if len(c)])
    ok = check(part, kit, cand)
    rng = np.random.default_rng(seed)
    others = np.flatnonzero(~ok)
    pick = rng.choice(others, min(limit, len(others)), replace=False)
    return cand.take(np.sort(np.concatenate([np.flatnonzero(ok), pick])))


def world_polygon(poly, theta: float, t: np.ndarray):
    c, s = math.cos(theta), math.sin(theta)
    return shapely.affinity.affine_transform(poly, [c, -s, s, c, float(t[0]), float(t[1])])


def independent_rules(part: Part, kit: Kit, c: Candidates, k: int) -> list[bool | None]:
    """V1..V8 for candidate k from the SPEC text; None where too close to call."""
    eps = 1e-9 * part.diameter
    kind = int(c.kind[k])
    right = [False, False, True, True] if kind == 1 else [False, False, False, True]
    theta, t, s = float(c.theta[k]), c.t[k], float(c.s[k])
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    centres = np.array(
        [
            [(s if right[q] else 0.0) + c.hole[k, q, 0] * kit.lx, c.hole[k, q, 1] * kit.ly]
            for q in range(4)
        ]
    )
    r = c.radius[k]
    loops = [np.asarray(lp) for lp in part.loops]
    edges = [(lp[q], lp[(q + 1) % len(lp)]) for lp in loops for q in range(len(lp))]
    world_edges = [(rot @ a + t, rot @ b + t) for a, b in edges]
    rules: list[bool | None] = [kind in (1, 2)]

    # V2
    ok2 = True
    normals = []
    for q in range(4):
        e = int(c.edge[k, q])
        a, b = world_edges[e]
        d = b - a
        nu = np.array([d[1], -d[0]]) / np.linalg.norm(d)
        normals.append(nu)
        u = float(np.dot(centres[q] - a, d) / np.dot(d, d))
        ok2 &= abs(float(np.dot(nu, centres[q] - a)) - r[q]) <= eps
        ok2 &= 1e-9 <= u <= 1 - 1e-9
        ok2 &= bool(part.accessible[e])
    counts = [list(c.edge[k]).count(e) for e in c.edge[k]]
    ok2 &= max(counts) <= 2
    rules.append(ok2)

    # V3, with shapely distances in the world
    wpoly = world_polygon(part.polygon, theta, t)
    ok3 = True
    for q in range(4):
        pt = shapely.Point(*centres[q])
        for a, b in world_edges:
            ok3 &= shapely.LineString([a, b]).distance(pt) >= r[q] - eps
        ok3 &= not wpoly.contains(pt)
        for ko in part.keepouts:
            wko = world_polygon(shapely.Polygon(ko), theta, t)
            ok3 &= wko.distance(pt) >= r[q] - eps
    rules.append(ok3)

    # V4
    ok4 = True
    for p_, q_ in itertools.combinations(range(4), 2):
        if right[p_] == right[q_] and tuple(c.hole[k, p_]) == tuple(c.hole[k, q_]):
            ok4 = False
        ok4 &= np.linalg.norm(centres[p_] - centres[q_]) >= r[p_] + r[q_] - eps
    rules.append(ok4)

    # V5 by LP, V6 from the LP's lambda
    o_w = rot @ part.centroid + t
    push = -np.array(normals)
    contact = centres - r[:, None] * np.array(normals)
    m = wrench_matrix(contact, push, o_w)
    ratio = null_ratio(m)
    if 1e-12 <= ratio < 1e-6 and np.linalg.matrix_rank(m, tol=1e-9 * np.abs(m).max()) == 3:
        rules.extend([None, None])  # closure too close to its boundary for an LP
    else:
        fc = ratio >= 1e-12 and lp_closure(m)
        rules.append(fc)
        if not fc:
            rules.append(None)  # preload is only defined for a closure lambda
        else:
            lam = np.abs(np.linalg.svd(m)[2][-1])
            pushx = sum(lam[q] * push[q, 0] for q in range(4) if right[q])
            if abs(pushx) < 1e-6 * lam.sum():
                rules.append(None)
            else:
                rules.append(bool(pushx < -1e-9 * lam.sum()))

    # V7
    xs = centres[:, 0]
    gap = min(xs[q] for q in range(4) if right[q]) - max(xs[q] for q in range(4) if not right[q])
    ok7 = gap >= kit.sigma_min - eps
    if kit.nx is not None and kit.ny is not None:
        js = c.hole[k, :, 1]
        ok7 &= js.max() - js.min() + 1 <= kit.ny
        il = [int(c.hole[k, q, 0]) for q in range(4) if not right[q]]
        ir = [int(c.hole[k, q, 0]) for q in range(4) if right[q]]
        wl, wr = max(il) - min(il) + 1, max(ir) - min(ir) + 1
        ok7 &= wl <= kit.nx and wr <= kit.nx
        ok7 &= gap - ((kit.nx - wl) + (kit.nx - wr)) * kit.lx <= kit.sigma_max + eps
    rules.append(bool(ok7))

    # V8 (part-frame normals; parallel is rotation invariant)
    if kind == 1:
        pn = part.edge_normal[c.edge[k]]
        par_l = abs(pn[0, 0] * pn[1, 1] - pn[0, 1] * pn[1, 0]) <= 1e-12
        par_r = abs(pn[2, 0] * pn[3, 1] - pn[2, 1] * pn[3, 0]) <= 1e-12
        rules.append(not (par_l and par_r))
    else:
        rules.append(True)
    return rules


@pytest.mark.parametrize(
    ("part_data", "kit_data"),
    [
        (TRI, KIT),
        ({**TRI, "keepout": KEEPOUT}, {**KIT, "nx": 2, "ny": 2, "sigma_max": 40}),
        (
            {
                "name": "quad",
                "outer": [[0, 0], [28, 3], [25, 21], [4, 17]],
                "accessible": [0, 1, 3],
            },
            {"lx": 16, "ly": 13, "radii": [2.5, 4]},
        ),
    ],
    ids=["triangle", "triangle-keepout-bounded", "quad-two-radii"],
)
def test_check_agrees_rule_by_rule_with_independent_validator(part_data, kit_data) -> None:
    part, kit = parse_part(part_data), parse_kit(kit_data)
    cand = precheck_candidates(part, kit, limit=500, seed=1)
    detail = check(part, kit, cand, detail=True)
    assert detail.shape == (len(cand), 8)
    # the fast path (V2 first) gives the same answer as all rules
    np.testing.assert_array_equal(check(part, kit, cand), detail.all(axis=1))
    undecided = 0
    valid = detail.all(axis=1)
    # solver output with absurd translations (near-singular systems) is numerically
    # meaningless for any validator; it must not pass
    absurd = (np.abs(cand.t).max(axis=1) > 1e3 * part.diameter) | (
        np.abs(cand.s) > 1e3 * part.diameter
    )
    assert not (absurd & valid).any()
    for k in np.flatnonzero(~absurd):
        mine = independent_rules(part, kit, cand, k)
        undecided += any(m is None for m in mine[:5]) or (mine[4] and mine[5] is None)
        for rule, (theirs, ours) in enumerate(zip(detail[k], mine, strict=True)):
            if ours is not None:
                assert bool(theirs) == ours, (f"V{rule + 1}", k, cand.take(np.array([k])))
    assert valid.any() and (~valid).any()
    # each rule rejects something here (so each comparison above could fail)
    assert (~detail[:, 1]).any() and (~detail[:, 2]).any() and (~detail[:, 4]).any()
    assert undecided < 0.05 * len(cand)


def test_check_rejects_perturbed_valid_configuration() -> None:
    part, kit = parse_part(TRI), parse_kit(KIT)
    cand = precheck_candidates(part, kit, limit=0, seed=0)
    assert len(cand) and check(part, kit, cand).all()
    for field, delta in (("theta", 1e-6), ("s", 1e-5)):
        moved = cand.take(np.arange(len(cand)))
        setattr(moved, field, getattr(moved, field) + delta)
        assert not check(part, kit, moved).any(), field
    moved = cand.take(np.arange(len(cand)))
    moved.t = moved.t + np.array([0.0, 1e-5])
    assert not check(part, kit, moved).any()
    moved = cand.take(np.arange(len(cand)))
    moved.radius = moved.radius * 1.001
    assert not check(part, kit, moved).any()


def test_clearance_and_plates_on_random_poses_of_a_concave_part_with_a_hole() -> None:
    """V3 (centres inside the material, near hole loops, keep-outs), V4, V7, V8 on
    random unsolved candidates, against the independent validator."""
    part = parse_part(
        {
            "name": "ell",
            "outer": [[0, 0], [40, 0], [40, 12], [14, 12], [14, 30], [0, 30]],
            "holes": [[[4, 4], [4, 9], [10, 9], [10, 4]]],
            "keepout": [[[30, 10], [44, 10], [44, 16], [30, 16]]],
        }
    )
    kit = parse_kit({"lx": 5, "ly": 5, "radii": [1, 2], "nx": 4, "ny": 5, "sigma_max": 40})
    rng = np.random.default_rng(4)
    n = 600
    kind = rng.choice([1, 2], n).astype(np.int8)
    hole = rng.integers(-2, 8, (n, 4, 2))
    cand = Candidates(
        kind=kind,
        edge=rng.integers(0, part.n_edges, (n, 4)),
        radius=rng.choice([1.0, 2.0], (n, 4)),
        hole=hole,
        theta=rng.uniform(-math.pi, math.pi, n),
        t=rng.uniform(0, 35, (n, 2)),
        s=rng.uniform(-5, 30, n),
    )
    detail = check(part, kit, cand, detail=True)
    for k in range(n):
        mine = independent_rules(part, kit, cand, k)
        for rule in (0, 2, 3, 6, 7):
            assert bool(detail[k, rule]) == mine[rule], (f"V{rule + 1}", k)
    # some centres are inside the material yet clear of every edge: only the
    # inside test rejects them
    cp = np.einsum(
        "nji,nkj->nki",
        np.stack(
            [
                np.stack([np.cos(cand.theta), -np.sin(cand.theta)], -1),
                np.stack([np.sin(cand.theta), np.cos(cand.theta)], -1),
            ],
            -2,
        ),
        peg_centres(kit, cand) - cand.t[:, None, :],
    )
    deep = [
        part.polygon.contains(shapely.Point(*cp[k, q]))
        and part.polygon.exterior.distance(shapely.Point(*cp[k, q])) > 2.5
        for k in range(n)
        for q in range(4)
    ]
    assert sum(deep) > 10
    assert detail[:, 2].any() and (~detail[:, 2]).any()
    assert detail[:, 6].any() and (~detail[:, 6]).any()


def test_v8_excludes_type1_with_both_pairs_parallel() -> None:
    part = parse_part({"name": "sq", "outer": [[0, 0], [10, 0], [10, 10], [0, 10]]})
    kit = parse_kit({"lx": 10, "ly": 10, "radii": [1]})
    edges = [[0, 2, 1, 3], [0, 1, 1, 3], [0, 2, 1, 2], [1, 3, 1, 3]]
    n = len(edges)
    c = Candidates(
        kind=np.array([1, 1, 1, 2], dtype=np.int8),
        edge=np.array(edges),
        radius=np.ones((n, 4)),
        hole=np.array([[[0, 0], [0, 1], [0, 0], [0, 1]]] * n),
        theta=np.full(n, 0.3),
        t=np.zeros((n, 2)),
        s=np.full(n, 20.0),
    )
    v8 = check(part, kit, c, detail=True)[:, 7]
    # 0 | 2 and 1 | 3 are parallel pairs; Type II is never excluded by V8
    assert v8.tolist() == [False, True, True, True]


def test_peg_centres() -> None:
    kit = parse_kit({"lx": 10, "ly": 7, "radii": [1]})
    c = Candidates(
        kind=np.array([1, 2], dtype=np.int8),
        edge=np.zeros((2, 4), dtype=np.int64),
        radius=np.ones((2, 4)),
        hole=np.array([[[0, 0], [1, 2], [0, -1], [3, 1]]] * 2),
        theta=np.zeros(2),
        t=np.zeros((2, 2)),
        s=np.array([5.0, 6.0]),
    )
    np.testing.assert_allclose(
        peg_centres(kit, c),
        [[[0, 0], [10, 14], [5, -7], [35, 7]], [[0, 0], [10, 14], [0, -7], [36, 7]]],
    )
