"""Ranking of result files (SPEC 8) and the ``fixvise rank`` command."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.optimize import fsolve

from enumerator.model import build_part, parse_part
from fixvise.cli import main
from fixvise.errors import InputError
from ranking.contacts import contacts_from_result, null_vector
from ranking.metrics import compute_metrics, rank_result
from ranking.registry import DEFAULT_METRICS, TASK_METRICS
from ranking.task import parse_task
from ranking.tolerance import AGREE_REL

KIT = {"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5, 3.0]}
RECT = build_part("rect", "mm", np.array([[0, 0], [30, 0], [30, 20], [0, 20.0]]))

# (jaw, i, j, radius, edge) on the 30 x 20 rectangle, with a guess of (theta, x, y, gap_x):
# two pegs of the left jaw on the left and bottom edges, two of the right jaw on the
# right and top edges; the pose is solved exactly so every disk touches its edge.
PEG_SETS = [
    ([("L", 0, -1, 2.5, 3), ("L", 1, -1, 3.0, 0), ("R", 0, 1, 2.5, 1), ("R", -2, 2, 2.5, 2)],
     (0.6, 3.55, -10.77, 28.72)),
    ([("L", 0, 0, 2.5, 3), ("L", 1, -1, 2.5, 0), ("R", 0, 1, 2.5, 1), ("R", -1, 2, 3.0, 2)],
     (0.26, 4.92, -8.77, 33.56)),
    ([("L", 0, -1, 2.5, 3), ("L", 1, -1, 3.0, 0), ("R", 0, 2, 2.5, 1), ("R", -1, 2, 3.0, 2)],
     (0.35, 2.5, -9.56, 26.27)),
]  # fmt: skip
# not force closure: two pegs on the left edge, two on the right (no resistance along y)
FLAT = {
    "key": "flat",
    "type": "I",
    "theta": 0.0,
    "x": 2.5,
    "y": -5.0,
    "gap_x": 35.0,
    "pegs": [
        {"jaw": "L", "i": 0, "j": 0, "radius": 2.5, "edge": 3},
        {"jaw": "L", "i": 0, "j": 1, "radius": 2.5, "edge": 3},
        {"jaw": "R", "i": 0, "j": 0, "radius": 2.5, "edge": 1},
        {"jaw": "R", "i": 0, "j": 1, "radius": 2.5, "edge": 1},
    ],
}
TASK = [
    {"point": [0.0, 20.0], "force": [10.0, -3.0]},
    {"point": [15.0, 20.0], "force": [10.0, -3.0]},
    {"point": [30.0, 20.0], "force": [10.0, -3.0], "torque": 25.0},
]


def solve_pose(pegs: list[tuple], guess: tuple[float, ...]) -> tuple[float, ...]:
    a, n = RECT.edge_a, RECT.edge_normal

    def holes(gap: float) -> np.ndarray:
        return np.array(
            [((gap if jaw == "R" else 0) + i * 10.0, j * 10.0) for jaw, i, j, *_ in pegs]
        )

    def residual(v: np.ndarray) -> list[float]:
        th, x, y, gap = v
        rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        c = (holes(gap) - [x, y]) @ rot  # R^T (c - t), row-wise
        return [float(n[e] @ (c[k] - a[e]) - r) for k, (_, _, _, r, e) in enumerate(pegs)]

    v = fsolve(residual, guess, xtol=1e-14)
    assert max(abs(r) for r in residual(v)) < 1e-10
    return tuple(float(c) for c in v)


def config(pegs: list[tuple], pose: tuple[float, ...], key: str) -> dict[str, Any]:
    theta, x, y, gap_x = pose
    return {
        "key": key,
        "type": "I",
        "theta": theta,
        "x": x,
        "y": y,
        "gap_x": gap_x,
        "pegs": [{"jaw": jaw, "i": i, "j": j, "radius": r, "edge": e} for jaw, i, j, r, e in pegs],
    }


@pytest.fixture(scope="module")
def result() -> dict[str, Any]:
    configs = [
        config(pegs, solve_pose(pegs, guess), f"K{q}") for q, (pegs, guess) in enumerate(PEG_SETS)
    ]
    configs.insert(1, copy.deepcopy(FLAT))
    return {
        "part": "rect",
        "units": "mm",
        "geometry": RECT.to_dict(),
        "edge_map": [list(e) for e in RECT.edge_map],
        "kit": KIT,
        "counts": {"fixtures": 4, "type_i": 4, "type_ii": 0, "configurations": 4},
        "configurations": configs,
    }


# --------------------------------------------------------------------------- contacts


def test_parsing_cleaned_geometry_keeps_edge_numbering() -> None:
    # duplicate vertex, collinear vertex, clockwise: cleaning renumbers the input edges
    messy = build_part(
        "messy",
        "mm",
        np.array([[0, 0], [0, 20], [0, 20], [30, 20], [30, 10], [30, 0], [15, 0.0]]),
        holes=[np.array([[10, 5], [20, 5], [20, 15], [10, 15.0]])],
    )
    again = parse_part(messy.to_dict())
    assert len(again.loops) == len(messy.loops)
    for a, b in zip(again.loops, messy.loops, strict=True):
        assert np.array_equal(a, b)
    assert again.accessible == messy.accessible
    assert np.array_equal(again.edge_normal, messy.edge_normal)
    assert np.allclose(again.centroid, messy.centroid) and again.rho == messy.rho


def test_uncleaned_geometry_is_rejected(result: dict[str, Any]) -> None:
    bad = copy.deepcopy(result)
    bad["geometry"]["outer"].insert(1, [15.0, 0.0])  # a collinear vertex: renumbers edges
    with pytest.raises(InputError, match="not cleaned"):
        contacts_from_result(bad)


def test_contacts_in_the_part_frame(result: dict[str, Any]) -> None:
    cs, part = contacts_from_result(result)
    assert len(cs) == 4
    assert np.allclose(cs.o, [15.0, 10.0]) and np.isclose(cs.rho, np.hypot(15, 10))
    for q, cfg in enumerate(result["configurations"]):
        th = cfg["theta"]
        rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        for k, peg in enumerate(cfg["pegs"]):
            e = peg["edge"]
            n = part.edge_normal[e]
            assert np.allclose(cs.normals[q, k], -n)
            p = cs.points[q, k]
            assert abs(n @ (p - part.edge_a[e])) < 1e-9  # on the edge's line
            centre = np.array(
                [(cfg["gap_x"] if peg["jaw"] == "R" else 0) + peg["i"] * 10.0, peg["j"] * 10.0]
            )
            world = rot @ p + [cfg["x"], cfg["y"]]
            assert np.allclose(world + peg["radius"] * (rot @ n), centre)
    _, closure = null_vector(cs.wrenches())
    assert list(closure) == [True, False, True, True]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda r: r["configurations"][0].update(x=r["configurations"][0]["x"] + 0.1), "touch"),
        (lambda r: r["configurations"][0]["pegs"][0].update(edge=9), "does not exist"),
        (lambda r: r["configurations"][0]["pegs"][0].update(jaw="M"), "jaw"),
        (lambda r: r["configurations"][0]["pegs"].pop(), "exactly 4"),
        (lambda r: r["configurations"][0].update(theta=float("nan")), "finite"),
        (lambda r: r["configurations"][0].pop("gap_x"), "gap_x"),
        (lambda r: r.pop("kit"), "kit"),
        (lambda r: r["kit"].update(units="in"), "units"),
        (lambda r: r["configurations"][0]["pegs"][1].update(radius=-1), "radius"),
    ],
)
def test_bad_results_are_rejected(result: dict[str, Any], edit: Any, message: str) -> None:
    bad = copy.deepcopy(result)
    edit(bad)
    with pytest.raises(InputError, match=message):
        contacts_from_result(bad)


# --------------------------------------------------------------------------- metrics


def test_real_configurations_fast_equals_conic(result: dict[str, Any]) -> None:
    cs, _ = contacts_from_result(result)
    w = parse_task(TASK, cs.o, cs.rho)
    names = ("com", "ball", "task")
    got_fast = compute_metrics(cs, names, w, method="fast")
    got_conic = compute_metrics(cs, names, w, method="conic")
    for name in names:
        f, c = got_fast[name], got_conic[name]
        assert list(f.ok) == list(c.ok) == [True, False, True, True]
        good = f.ok
        assert np.all(np.abs(c.value[good] - f.value[good]) <= AGREE_REL * f.value[good])
        assert np.allclose(
            c.forces[good], f.forces[good], rtol=0, atol=AGREE_REL * np.nanmax(f.value)
        )
        assert "force closure" in f.reason[1] and "force closure" in c.reason[1]


def test_rank_result_orders_best_first(result: dict[str, Any]) -> None:
    ranked = rank_result(result, ["ball", "com"])
    json.dumps(ranked, allow_nan=False)
    configs = ranked["configurations"]
    assert [c["rank"] for c in configs] == [1, 2, 3, None]
    values = [c["metrics"]["ball"]["value"] for c in configs[:3]]
    assert values == sorted(values)
    assert configs[-1]["key"] == "flat"
    assert "force closure" in configs[-1]["unranked"]
    assert configs[-1]["metrics"]["ball"] == {"unranked": configs[-1]["unranked"][6:]}
    best = configs[0]["metrics"]["com"]
    assert set(best) == {"value", "wrench", "forces"}
    assert best["wrench"]["torque"] == 0.0 and len(best["forces"]) == 4
    assert ranked["ranking"]["ranked"] == 3 and ranked["ranking"]["unranked"] == 1
    assert result["configurations"][1]["key"] == "flat"  # the input is not modified
    assert "metrics" not in result["configurations"][0]


def test_rank_result_task_with_friction(result: dict[str, Any]) -> None:
    plain = rank_result(result, ["task"], task=TASK)
    rough = rank_result(result, ["task"], task=TASK, mu=0.3)
    by_key = {c["key"]: c["metrics"]["task"] for c in plain["configurations"]}
    for cfg in rough["configurations"]:
        m = cfg["metrics"]["task"]
        if cfg["rank"] is None:
            continue
        assert m["mu"] == 0.3 and len(m["tangential"]) == 4
        assert m["value"] <= by_key[cfg["key"]]["value"] * (1 + AGREE_REL)
        assert m["task_index"] in (0, 1, 2)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"metrics": ["task"]}, "task wrenches"),
        ({"metrics": ["speed"]}, "unknown metric"),
        ({"metrics": ["com"], "mu": 0.2}, "task metric only"),
        ({"metrics": ["task"], "task": TASK, "mu": -1.0}, "mu"),
        ({"metrics": ["com"], "method": "guess"}, "method"),
    ],
)
def test_rank_result_rejects_bad_options(
    result: dict[str, Any], kwargs: dict[str, Any], message: str
) -> None:
    with pytest.raises(InputError, match=message):
        rank_result(result, **kwargs)


def test_empty_result_ranks_to_nothing(result: dict[str, Any]) -> None:
    empty = dict(result, configurations=[])
    ranked = rank_result(empty, ["com", "ball", "task"], task=TASK, method="conic")
    assert ranked["configurations"] == [] and ranked["ranking"]["ranked"] == 0


# --------------------------------------------------------------------------- CLI


@pytest.fixture()
def files(tmp_path: Path, result: dict[str, Any]) -> dict[str, Path]:
    res = tmp_path / "rect.result.json"
    res.write_text(json.dumps(result))
    task = tmp_path / "cut.json"
    task.write_text(json.dumps(TASK))
    return {"result": res, "task": task, "dir": tmp_path}


def test_cli_rank_json(files: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    out = files["dir"] / "ranked.json"
    args = ["rank", str(files["result"]), "--task", str(files["task"]), "--out", str(out)]
    assert main([*args, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    written = json.loads(out.read_text())
    assert printed == written
    assert written["ranking"]["metrics"] == [*DEFAULT_METRICS, *TASK_METRICS]
    assert [c["rank"] for c in written["configurations"]] == [1, 2, 3, None]


def test_cli_rank_table(files: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["rank", str(files["result"]), "--metric", "ball", "--method", "conic"]) == 0
    text = capsys.readouterr().out
    assert "3 ranked, 1 unranked" in text and "F_ball" in text and "unranked:" in text


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--metric", "task"], "task wrenches"),
        (["--mu", "0.3"], "task metric only"),
        (["--mu", "-1", "--metric", "task", "--task", "TASK"], "mu"),
        (["--task", "MISSING"], "does not exist"),
        (["--task", "BADJSON"], "not valid JSON"),
        (["--task", "TASK", "--metric", "com"], "--task is given"),
    ],
)
def test_cli_bad_input_exits_2(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    bad = files["dir"] / "bad.json"
    bad.write_text("{not json")
    subst = {"TASK": str(files["task"]), "MISSING": str(files["dir"] / "nope.json")}
    subst["BADJSON"] = str(bad)
    argv = ["rank", str(files["result"]), *(subst.get(a, a) for a in extra)]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_cli_bad_result_exits_2(files: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    data = json.loads(files["result"].read_text())
    data["configurations"][0]["y"] += 1.0
    files["result"].write_text(json.dumps(data))
    assert main(["rank", str(files["result"])]) == 2
    assert "does not touch" in capsys.readouterr().err


def test_the_registry_defaults_need_no_task_and_stored_names_are_distinct() -> None:
    from ranking.registry import BY_NAME, DEFAULT_METRICS, REGISTRY, STORED_NAMES

    assert DEFAULT_METRICS and not any(BY_NAME[m].needs_task for m in DEFAULT_METRICS)
    assert len(set(STORED_NAMES.values())) == len(REGISTRY) == len(BY_NAME)
