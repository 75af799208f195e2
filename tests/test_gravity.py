"""F_gravity: the largest contact force holding the part's weight in a vertical vise."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from fixvise.cli import main
from fixvise.commands.rank_cmd import stored_metrics
from fixvise.errors import InputError
from ranking.contacts import ContactSet, contacts_from_result
from ranking.metrics import compute_metrics, ranking_of
from ranking.registry import BY_NAME, DEFAULT_METRICS, METRICS
from ranking.tolerance import AGREE_REL

ROOT = Path(__file__).resolve().parents[1]
S = math.sqrt(0.5)

# Four contacts about o = 0 (rho = 1), scaled wrenches g_k = (m, p x m):
# (1, 0, .5), (-1, 0, .5), (0, 1, -.5), (0, -1, -.5); force closure with lambda = 1.
POINTS = np.array([[-1.0, -0.5], [1.0, 0.5], [-0.5, -1.0], [0.5, 1.0]])
NORMALS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
# By hand: the contacts must give G f = (sin theta, cos theta, 0). At theta = 0 that is
# f = (b + .5, b + .5, b + 1, b), b >= 0, best at b = 0; at pi / 4, f = (c + s, c, c + s, c)
# with s = sqrt(1/2), best at c = 0; pi and pi / 2 likewise.
THETA = np.array([0.0, math.pi / 4, math.pi, math.pi / 2])
VALUE = [1.0, S, 1.0, 1.0]
FORCES = [[0.5, 0.5, 1.0, 0.0], [S, 0.0, S, 0.0], [0.5, 0.5, 0.0, 1.0], [1.0, 0.0, 0.5, 0.5]]


def hand_made() -> ContactSet:
    n = len(THETA)
    return ContactSet(
        np.tile(POINTS, (n, 1, 1)), np.tile(NORMALS, (n, 1, 1)), np.zeros(2), 1.0, THETA
    )


@pytest.mark.parametrize("method", ["fast", "conic"])
def test_a_hand_computed_case(method: str) -> None:
    got = compute_metrics(hand_made(), ["gravity"], method=method)["gravity"]
    assert got.ok.all()
    np.testing.assert_allclose(got.value, VALUE, rtol=1e-6)
    np.testing.assert_allclose(got.forces, FORCES, atol=1e-6)
    down = np.stack([-np.sin(THETA), -np.cos(THETA), np.zeros(4)], axis=-1)
    np.testing.assert_allclose(got.wrench, down, atol=1e-12)


def test_without_force_closure_it_is_unranked() -> None:
    cs = hand_made()
    # the last contact turned round: every torque is +.5, nothing resists a negative one
    pts = cs.points.copy()
    pts[:, 3] = [-0.5, 1.0]
    bad = ContactSet(pts, cs.normals, cs.o, cs.rho, cs.theta)
    for method in ("fast", "conic"):
        got = compute_metrics(bad, ["gravity"], method=method)["gravity"]
        assert not got.ok.any() and np.isnan(got.value).all()
        assert all("force closure" in str(r) for r in got.reason)


def test_it_needs_the_poses() -> None:
    cs = hand_made()
    with pytest.raises(InputError, match="needs the configurations' poses"):
        compute_metrics(ContactSet(cs.points, cs.normals, cs.o, cs.rho), ["gravity"])


def test_the_registry_makes_it_a_choice_not_a_default() -> None:
    assert "gravity" in METRICS and "gravity" not in DEFAULT_METRICS
    assert BY_NAME["gravity"].stored == "F_gravity" and not BY_NAME["gravity"].needs_task


def _lp_phi(g: np.ndarray, w: np.ndarray) -> float:
    """min t subject to G f = -w, 0 <= f <= t (variables f_1..f_4, t)."""
    a_eq = np.hstack([g, np.zeros((3, 1))])
    a_ub = np.hstack([np.eye(4), -np.ones((4, 1))])
    res = linprog(
        np.r_[np.zeros(4), 1.0], A_ub=a_ub, b_ub=np.zeros(4), A_eq=a_eq, b_eq=-w,
        bounds=[(0, None)] * 5, method="highs",
    )  # fmt: skip
    assert res.status == 0
    return float(res.fun)


def test_a_real_part_by_the_cli_fast_conic_and_an_lp_agree(tmp_path: Path) -> None:
    part, kit = ROOT / "examples/parts/wedge.json", ROOT / "examples/kits/metric-10.json"
    res, ranked = tmp_path / "r.json", tmp_path / "ranked.json"
    assert main(["enumerate", str(part), "--kit", str(kit), "--out", str(res)]) == 0
    assert main(["rank", str(res), "--metric", "gravity", "--out", str(ranked)]) == 0
    out = json.loads(ranked.read_text())
    assert out["ranking"]["metrics"] == ["gravity"]
    result = json.loads(res.read_text())
    cs, _ = contacts_from_result(result)
    assert len(cs) >= 10
    fast = compute_metrics(cs, ["gravity"], method="fast")["gravity"]
    # what rank --db stores: one row per ranked configuration, under the stored name
    rk = ranking_of({"gravity": fast}, cs.o, cs.rho)
    rows = stored_metrics(rk, list(range(100, 100 + len(cs))), None, 0.0)
    assert len(rows) == int(fast.ok.sum())
    assert {r.name for r in rows} == {"F_gravity"} and all(r.params is None for r in rows)
    conic = compute_metrics(cs, ["gravity"], method="conic")["gravity"]
    assert fast.ok.sum() >= 10
    np.testing.assert_array_equal(fast.ok, conic.ok)
    ok = fast.ok
    np.testing.assert_allclose(conic.value[ok], fast.value[ok], rtol=AGREE_REL)
    values = sorted(c["metrics"]["gravity"]["value"] for c in out["configurations"][: ok.sum()])
    np.testing.assert_allclose(values, np.sort(fast.value[ok]), rtol=1e-12)
    g = cs.wrenches()
    for q in np.flatnonzero(ok)[:: max(1, int(ok.sum()) // 8)]:
        t = cs.theta[q]
        want = _lp_phi(g[q], np.array([-math.sin(t), -math.cos(t), 0.0]))
        assert fast.value[q] == pytest.approx(want, rel=1e-6)
