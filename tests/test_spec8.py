"""SPEC 8 configurations <-> Canonical arrays (formats.spec8): the one edge for dicts."""

from __future__ import annotations

import copy
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from conftest_db import K1, K3, configuration, hand_result, kit, rectangle

from enumerator.model import parse_kit, parse_part
from enumerator.plan import enumerate_part
from enumerator.result import counts
from fixvise.errors import InputError
from formats import spec8
from formats.spec8 import build_result, from_spec, to_spec


def test_round_trip_with_u_lambda_and_ids() -> None:
    configs = hand_result(rectangle("r"))["configurations"]
    cc = from_spec(configs)
    assert cc.u is not None and cc.lam is not None and cc.ids is None
    q = next(q for q, c in enumerate(configs) if "lambda" in c and "u" not in c)
    assert np.isnan(cc.u[q]).all() and not np.isnan(cc.lam[q]).any()
    assert to_spec(cc) == configs
    cc.ids = np.arange(100, 100 + len(cc))
    with_ids = to_spec(cc, ids=True)
    assert [c.pop("id") for c in with_ids] == list(range(100, 105))
    assert to_spec(cc) == configs  # ids only when asked for
    np.testing.assert_array_equal(from_spec(to_spec(cc, ids=True)).ids, cc.ids)
    assert with_ids == configs


def test_round_trip_of_an_enumeration() -> None:
    part = parse_part({"name": "tri", "outer": [[0, 0], [30, 0], [0, 20]]})
    k = parse_kit({"lx": 10, "ly": 10, "radii": [2.5], "nx": 4, "ny": 4})
    cc = enumerate_part(part, k)
    assert len(cc) > 10
    result = build_result(part, k, cc)
    assert result["counts"] == counts(cc)
    back = from_spec(result["configurations"])
    for f in ("key", "kind", "theta", "x", "y", "gap_x", "right", "hole", "radius", "edge"):
        np.testing.assert_array_equal(getattr(back, f), getattr(cc, f), f)
    assert back.u is None and back.lam is None


def test_pegs_keep_the_order_given() -> None:
    c = configuration(K3, 0.5, u=[0.1, 0.2, 0.3, 0.4])
    order = [3, 1, 0, 2]
    shuffled = {**c, "pegs": [c["pegs"][q] for q in order], "u": [c["u"][q] for q in order]}
    cc = from_spec([shuffled])
    assert cc.u is not None
    assert cc.right[0].tolist() == [p["jaw"] == "R" for p in shuffled["pegs"]]
    assert cc.u[0].tolist() == shuffled["u"]
    assert to_spec(cc) == [shuffled]


def _mutations(good: dict[str, Any]) -> list[dict[str, Any]]:
    peg = good["pegs"][0]
    rest = good["pegs"][1:]
    out = []
    for field, values in {
        "key": [None, 3],
        "type": ["III", None],
        "theta": ["1", None, float("nan"), True, 1],
        "x": [float("inf"), "x"],
        "gap_x": [None],
        "pegs": [None, good["pegs"][:3], [*good["pegs"], peg], "pegs"],
        "u": [[0.1], [0.1, 0.2, 0.3, float("nan")], [1, 2, 3, 4], "u", None],
        "lambda": [[1, 2, 3, float("inf")], [1.0, 2.0, 3.0, 4.0]],
    }.items():
        out += [{**good, field: v} for v in values]
    for field, values in {
        "jaw": ["M", None],
        "i": [1.0, "1", True, -3],
        "j": [None, 2.5],
        "radius": [0, -1.0, "r", float("nan"), 2],
        "edge": [-1, 1.0, True, None, 7],
    }.items():
        out += [{**good, "pegs": [{**peg, field: v}, *rest]} for v in values]
    out.append({k: v for k, v in good.items() if k != "y"})
    out.append({**good, "pegs": [{k: v for k, v in peg.items() if k != "edge"}, *rest]})
    return out


def test_the_fast_path_accepts_only_what_the_checked_path_accepts() -> None:
    """``_row_fast`` is a shortcut: where it answers, the checked parse agrees."""
    good = configuration(K1, 0.5, u=[0.1, 0.2, 0.3, 0.4])
    answered = 0
    for bad in _mutations(good):
        fast = spec8._row_fast(copy.deepcopy(bad))
        try:
            checked = spec8._row_checked(copy.deepcopy(bad), "c")
        except InputError:
            assert fast is None, bad
            continue
        if fast is not None:
            answered += 1
            assert fast == checked, bad
    assert answered >= 5  # the comparison ran on accepted rows


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda c: c.update(type="III"), "configuration 7: type must be 'I' or 'II'"),
        (lambda c: c.update(key=None), "configuration 7: layout key None"),
        (lambda c: c.update(theta=float("nan")), "configuration 7: theta must be finite"),
        (lambda c: c.update(x="1"), "configuration 7: x must be a number"),
        (lambda c: c["pegs"].pop(), "configuration 7: 'pegs' must list exactly 4 pegs"),
        (lambda c: c["pegs"][0].update(jaw="M"), "configuration 7: each peg needs jaw"),
        (lambda c: c["pegs"][1].update(i=1.5), "configuration 7: peg i must be an integer"),
        (lambda c: c["pegs"][2].update(radius=-1), "configuration 7: peg radius must be positive"),
        (lambda c: c["pegs"][3].update(edge=-2), "configuration 7: peg edge -2 is not"),
        (lambda c: c.update(u=[1, 2]), "configuration 7: u must be a list of 4"),
        (lambda c: c.update({"lambda": [1, 2, 3, None]}), r"configuration 7: lambda\[3\]"),
    ],
)
def test_errors_name_the_configuration_and_field(edit: Any, message: str) -> None:
    good = configuration(K1, 0.5)
    bad = copy.deepcopy(good)
    edit(bad)
    from_spec([good, good])  # the good one parses
    with pytest.raises(InputError, match=message):
        from_spec([good, good, bad], first_index=5)


def test_not_a_list() -> None:
    for value in ({"key": K1}, "configurations", None):
        with pytest.raises(InputError, match="must be a list"):
            from_spec(value)
    empty = from_spec([])
    assert len(empty) == 0 and to_spec(empty) == []


def test_build_result_converts_the_part_to_the_kit_units() -> None:
    part = parse_part({"name": "in", "units": "in", "outer": [[0, 0], [4, 0], [4, 2], [0, 2]]})
    k = kit()
    r = build_result(part, k, from_spec([]))
    assert r["units"] == "mm" and r["geometry"]["units"] == "mm"
    assert r["counts"] == {"fixtures": 0, "type_i": 0, "type_ii": 0, "configurations": 0}
    assert max(v[0] for v in r["geometry"]["outer"]) == pytest.approx(101.6)


def test_metric_entries_round_trip() -> None:
    """``metric_to_spec`` and ``metrics_from_spec`` are one pair: every ranked result's
    entries read back to the arrays they were written from (friction components are
    not read), unranked ones to their reasons."""
    from ranking.contacts import contacts_from_result
    from ranking.metrics import compute_metrics
    from ranking.task import parse_task

    part = parse_part({"name": "tri", "outer": [[0, 0], [30, 0], [0, 20]]})
    k = parse_kit({"lx": 10, "ly": 10, "radii": [2.5], "nx": 4, "ny": 4})
    result = build_result(part, k, enumerate_part(part, k))
    cs, part = contacts_from_result(result)
    task = parse_task([{"point": [5, 5], "force": [1, -2], "torque": 0.5}], cs.o, cs.rho)
    worst = compute_metrics(cs, ["com", "ball", "task"], task)
    ok, reason = worst["com"].ok.copy(), worst["com"].reason.copy()
    ok[1], reason[1] = False, "not force closure"  # an unranked entry too
    worst["com"] = replace(worst["com"], ok=ok, reason=reason)
    configs = [
        {"metrics": {n: spec8.metric_to_spec(w, q, cs.rho, n, 0.0) for n, w in worst.items()}}
        for q in range(len(cs))
    ]
    back = spec8.metrics_from_spec(configs, list(worst), cs.rho)
    assert back is not None
    for name, w in worst.items():
        b = back[name]
        np.testing.assert_array_equal(b.ok, w.ok, name)
        np.testing.assert_array_equal(b.reason[~w.ok], w.reason[~w.ok], name)
        ok = w.ok
        np.testing.assert_allclose(b.value[ok], w.value[ok], rtol=1e-12)
        np.testing.assert_allclose(b.wrench[ok], w.wrench[ok], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(b.forces[ok], w.forces[ok], rtol=1e-12)
        if name == "task":
            np.testing.assert_array_equal(b.index[ok], w.index[ok])
    assert spec8.metrics_from_spec(configs, ["com", "missing"], cs.rho) is None
    configs[0]["metrics"]["com"] = {"value": "x"}
    with pytest.raises(InputError, match="configuration 0: metric com: value"):
        spec8.metrics_from_spec(configs, ["com"], cs.rho)


def test_ranked_metrics_reads_the_ranking_or_names_the_fault() -> None:
    assert spec8.ranked_metrics({"configurations": []}) == []
    assert spec8.ranked_metrics({"ranking": None}) == []
    assert spec8.ranked_metrics({"ranking": {"metrics": ["F_com", "F_ball"]}}) == [
        "F_com",
        "F_ball",
    ]
    with pytest.raises(InputError, match="'ranking' must be an object"):
        spec8.ranked_metrics({"ranking": 5})
    with pytest.raises(InputError, match=r"'ranking\.metrics' must be a list"):
        spec8.ranked_metrics({"ranking": {"metrics": "F_com"}})


def test_a_sheet_member_with_a_bad_ranking_is_an_input_error() -> None:
    from fixvise.sheets import member_of

    result = hand_result(rectangle("r"))
    assert member_of(result).worst is None  # unranked
    with pytest.raises(InputError, match="'ranking' must be an object"):
        member_of({**result, "ranking": [1, 2]})
