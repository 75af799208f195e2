"""The brute-force reference enumerator and the SPEC 8 results it produces.

- Completeness of the search bounds: enlarging every distance bound by 50% finds
  exactly the same configurations (a search that cut a valid one off would differ).
- Every configuration of a result re-validates from its stored key, pose and gap,
  and its key, pegs, order and counts are consistent (rebuilt here from the SPEC).
- Plate rules: a bounded kit gives the unbounded result filtered by V7 (written here).
- Units: a part drawn in inches plans like the same part drawn in millimetres.

Run times: the reference is slow, so parts are small and kits coarse. The project's
example parts are checked with coarse kits (hole spacing D / 2.5); with their own
example kits only clip-inch x inch-0.5 is run (~13 s), the other pairings take from
45 s to many minutes.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from enumerator import reference
from enumerator.model import Kit, Part, parse_kit, parse_part
from enumerator.result import collect, revalidate
from formats.jsonfile import load_kit, load_part
from formats.spec8 import build_result, from_spec

TRI = {"name": "tri", "outer": [[0, 0], [30, 0], [12, 22]]}
TRI_KITS = [{"lx": 12, "ly": 12, "radii": [3]}, {"lx": 13, "ly": 11, "radii": [2.5]}]


def enumerate_part(part: Part, kit: Kit) -> dict:
    """The library path of ``fixvise enumerate --method reference``."""
    part = part.in_units(kit.units)
    return build_result(part, kit, collect(part, kit, reference.enumerate_reference(part, kit)))


def angle_diff(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


def same_pose(a: dict, b: dict, tol: float) -> bool:
    return (
        a["key"] == b["key"]
        and a["type"] == b["type"]
        and angle_diff(a["theta"], b["theta"]) <= 1e-7
        and all(abs(a[f] - b[f]) <= tol for f in ("x", "y", "gap_x"))
    )


def assert_same_configurations(a: list[dict], b: list[dict], tol: float) -> None:
    """The two lists hold the same (key, pose) set (poses matched mod 2 pi)."""
    assert len(a) == len(b)
    unmatched = list(b)
    for ca in a:
        hit = [k for k, cb in enumerate(unmatched) if same_pose(ca, cb, tol)]
        assert hit, f"only in the first: {ca['key']} theta={ca['theta']:.9f}"
        unmatched.pop(hit[0])
    assert not unmatched


# ------------------------------------------------------------------ consistency


def key_from_pegs(pegs: list[dict]) -> str:
    def side(jaw: str) -> str:
        trip = sorted((p["i"], p["j"], round(p["radius"] * 1e6)) for p in pegs if p["jaw"] == jaw)
        return ";".join(f"{i},{j},{r}" for i, j, r in trip)

    return f"L:{side('L')}|R:{side('R')}"


def rotated_key_from_pegs(pegs: list[dict]) -> str:
    """SPEC 3: left pattern (-i, -j, r) of the old right one, and vice versa, normalised."""
    turned = [
        {**p, "jaw": "L" if p["jaw"] == "R" else "R", "i": -p["i"], "j": -p["j"]} for p in pegs
    ]
    j0 = min(p["j"] for p in turned)
    a = {jaw: min(p["i"] for p in turned if p["jaw"] == jaw) for jaw in "LR"}
    return key_from_pegs([{**p, "i": p["i"] - a[p["jaw"]], "j": p["j"] - j0} for p in turned])


def check_result(part: Part, kit: Kit, result: dict) -> None:
    """Everything a result must satisfy, from SPEC 3 and 8 (part in the kit's units)."""
    configs = result["configurations"]
    assert result["units"] == kit.units and result["geometry"]["units"] == kit.units
    assert result["edge_map"] == [list(e) for e in part.edge_map]
    assert result["kit"] == kit.to_dict()
    # the stored geometry is the cleaned part: it loads back as itself
    back = parse_part(result["geometry"])
    assert len(back.loops) == len(part.loops)
    for a, b in zip(back.loops, part.loops, strict=True):
        np.testing.assert_allclose(a, b)
    assert back.accessible == part.accessible
    assert set(result["geometry"]["accessible"]) == set(part.accessible_edges.tolist())
    # every configuration re-validates from its key, pose and gap
    if configs:
        assert revalidate(part, kit, from_spec(configs)).all()
    for c in configs:
        pegs = c["pegs"]
        jaws = [p["jaw"] for p in pegs]
        assert jaws == (["L", "L", "R", "R"] if c["type"] == "I" else ["L", "L", "L", "R"])
        # key frame: smallest column on each jaw and smallest row overall are 0
        assert min(p["i"] for p in pegs if p["jaw"] == "L") == 0
        assert min(p["i"] for p in pegs if p["jaw"] == "R") == 0
        assert min(p["j"] for p in pegs) == 0
        assert c["key"] == key_from_pegs(pegs)
        left = [(p["i"], p["j"], round(p["radius"] * 1e6)) for p in pegs if p["jaw"] == "L"]
        assert left == sorted(left)
        assert all(any(math.isclose(p["radius"], r) for r in kit.radii) for p in pegs)
        assert all(part.accessible[p["edge"]] for p in pegs)
        assert -math.pi < c["theta"] <= math.pi
        if c["type"] == "I":
            rot = rotated_key_from_pegs(pegs)
            assert c["key"] <= rot
            if rot == c["key"]:
                assert (c["theta"] + 1) % (2 * math.pi) < math.pi
    order = [(c["key"], c["theta"]) for c in configs]
    assert order == sorted(order)
    # no (key, pose) twice (poses compared mod 2 pi, so theta near pi meets near -pi)
    for k, a in enumerate(configs):
        for b in configs[k + 1 :]:
            if b["key"] != a["key"]:
                break
            assert not same_pose(a, b, 1e-7 * part.diameter)
    keys_i = {c["key"] for c in configs if c["type"] == "I"}
    keys_ii = {c["key"] for c in configs if c["type"] == "II"}
    assert result["counts"] == {
        "fixtures": len(keys_i) + len(keys_ii),
        "type_i": len(keys_i),
        "type_ii": len(keys_ii),
        "configurations": len(configs),
    }


def perturbed(configs: list[dict], field: str, delta: float) -> list[dict]:
    return [{**c, field: c[field] + delta} for c in configs]


def coarse_kit(part: Part) -> Kit:
    """A kit that keeps the reference search short: spacing D / 2.5, radius D / 10."""
    d = part.diameter
    return parse_kit(
        {
            "units": part.units,
            "lx": round(d / 2.5, 3),
            "ly": round(d / 2.5, 3),
            "radii": [round(d / 10, 3)],
        }
    )


@pytest.fixture(scope="module")
def example_results(examples_dir: Path) -> dict[str, tuple[Part, Kit, dict]]:
    out = {}
    for f in sorted((examples_dir / "parts").glob("*.json")):
        part = load_part(f)
        kit = coarse_kit(part)
        out[f.stem] = (part.in_units(kit.units), kit, enumerate_part(part, kit))
    return out


def test_example_parts_results_revalidate_and_are_consistent(example_results) -> None:
    assert len(example_results) >= 4
    total = 0
    for name, (part, kit, result) in example_results.items():
        check_result(part, kit, result)
        total += len(result["configurations"])
        assert result["part"] == part.name, name
    assert total >= 20  # the checks above ran on real configurations


def test_revalidation_can_fail(example_results) -> None:
    """The stored pose and gap are what makes a configuration valid: move them, it fails."""
    for part, kit, result in example_results.values():
        configs = result["configurations"]
        if not configs:
            continue
        for field, delta in (("theta", 1e-6), ("gap_x", 1e-5), ("x", 1e-5), ("y", -1e-5)):
            moved = from_spec(perturbed(configs, field, delta))
            assert not revalidate(part, kit, moved).any(), field
        # another radius breaks contact
        bad = [
            {**c, "pegs": [{**p, "radius": p["radius"] * 1.01} for p in c["pegs"]]} for c in configs
        ]
        assert not revalidate(part, kit, from_spec(bad)).any()


@pytest.mark.slow
def test_example_clip_with_its_inch_kit(examples_dir: Path) -> None:
    part = load_part(examples_dir / "parts" / "clip-inch.json")
    kit = load_kit(examples_dir / "kits" / "inch-0.5.json")
    result = enumerate_part(part, kit)
    check_result(part.in_units(kit.units), kit, result)
    assert result["counts"]["type_i"] > 0 and result["counts"]["type_ii"] > 0


# ------------------------------------------------------------------ completeness


@pytest.mark.slow
@pytest.mark.parametrize("kit_data", TRI_KITS, ids=["12x12-r3", "13x11-r2.5"])
def test_enlarged_search_bounds_find_nothing_new(monkeypatch, kit_data) -> None:
    part, kit = parse_part(TRI), parse_kit(kit_data)
    base = enumerate_part(part, kit)
    assert base["counts"]["type_i"] > 0 and base["counts"]["type_ii"] > 0
    make_slots = reference.make_slots

    def enlarged(part: Part, kit: Kit) -> reference.Slots:
        s = make_slots(part, kit)
        return reference.Slots(s.edge, s.radius, s.a, s.b, s.n, s.h, 0.5 * s.dmin, 1.5 * s.dmax)

    monkeypatch.setattr(reference, "make_slots", enlarged)
    big = enumerate_part(part, kit)
    assert_same_configurations(base["configurations"], big["configurations"], 1e-6)
    assert base["counts"] == big["counts"]


def test_search_cut_short_loses_configurations(monkeypatch) -> None:
    """The comparison above can fail: shrinking the bounds loses configurations."""
    part, kit = parse_part(TRI), parse_kit(TRI_KITS[0])
    base = enumerate_part(part, kit)
    make_slots = reference.make_slots

    def shrunk(part: Part, kit: Kit) -> reference.Slots:
        s = make_slots(part, kit)
        return reference.Slots(s.edge, s.radius, s.a, s.b, s.n, s.h, s.dmin, 0.8 * s.dmax)

    monkeypatch.setattr(reference, "make_slots", shrunk)
    small = enumerate_part(part, kit)
    assert small["counts"]["configurations"] < base["counts"]["configurations"]


# ------------------------------------------------------------------ plates, units


def v7_bounded(c: dict, kit: Kit, eps: float) -> bool:
    """SPEC V7 from a stored configuration (key frame: left x = i lx, right x = gap_x + i lx)."""
    assert kit.nx is not None and kit.ny is not None
    pegs = c["pegs"]
    xl = [p["i"] * kit.lx for p in pegs if p["jaw"] == "L"]
    xr = [c["gap_x"] + p["i"] * kit.lx for p in pegs if p["jaw"] == "R"]
    gap = min(xr) - max(xl)
    js = [p["j"] for p in pegs]
    wl = max(p["i"] for p in pegs if p["jaw"] == "L") + 1
    wr = max(p["i"] for p in pegs if p["jaw"] == "R") + 1
    return (
        gap >= kit.sigma_min - eps
        and max(js) - min(js) + 1 <= kit.ny
        and wl <= kit.nx
        and wr <= kit.nx
        and gap - ((kit.nx - wl) + (kit.nx - wr)) * kit.lx <= kit.sigma_max + eps
    )


def test_bounded_kit_is_the_unbounded_result_filtered_by_v7() -> None:
    part = parse_part(TRI)
    free = enumerate_part(part, parse_kit(TRI_KITS[0]))
    bounded_kit = parse_kit({**TRI_KITS[0], "nx": 2, "ny": 2, "sigma_min": 14, "sigma_max": 30})
    bounded = enumerate_part(part, bounded_kit)
    eps = 1e-9 * part.diameter
    expected = [c for c in free["configurations"] if v7_bounded(c, bounded_kit, eps)]
    assert 0 < len(expected) < len(free["configurations"])
    assert_same_configurations(expected, bounded["configurations"], 1e-9)
    check_result(part, bounded_kit, bounded)


def test_inch_part_plans_like_the_mm_part() -> None:
    mm = enumerate_part(parse_part(TRI), parse_kit(TRI_KITS[0]))
    inch_part = parse_part(
        {**TRI, "units": "in", "outer": [[x / 25.4, y / 25.4] for x, y in TRI["outer"]]}
    )
    got = enumerate_part(inch_part, parse_kit(TRI_KITS[0]))
    assert got["units"] == "mm" and got["geometry"]["units"] == "mm"
    np.testing.assert_allclose(got["geometry"]["outer"], TRI["outer"], atol=1e-12)
    assert got["counts"] == mm["counts"]
    assert_same_configurations(mm["configurations"], got["configurations"], 1e-8)


def test_mm_part_with_inch_kit_reports_inches() -> None:
    part = parse_part(TRI)
    kit = parse_kit({"units": "in", "lx": 12 / 25.4, "ly": 12 / 25.4, "radii": [0.118110]})
    got = enumerate_part(part, kit)
    assert got["units"] == "in"
    np.testing.assert_allclose(
        got["geometry"]["outer"], np.array(TRI["outer"]) / 25.4, rtol=1e-12, atol=1e-15
    )
    check_result(part.in_units("in"), kit, got)
    json.dumps(got)  # plain JSON types only
