"""The vectorised fixture table against :func:`key_fixtures`, its plain statement.

:func:`ranking.family.fixture_table` lists every fixture of a family in one pass of
array operations; :func:`key_fixtures` here states the same runs key by key with a
loop over elementary intervals (the family's fixtures are checked against the
definition, placement by placement, in ``test_family.py``). Here random families, with shared
keys, tied and unrankable metrics, bounded and unbounded plates, open and closed
separation ranges, must give the same fixtures, in the same order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from enumerator.layout import parse_key, placement_range
from enumerator.model import Kit, parse_kit
from ranking.family import LENGTH_REL, Family, Fixture, PartConfigs, fixture_table
from ranking.family.table import held_at

R = 2_500_000
KEYS = [
    f"L:0,0,{R};0,1,{R}|R:0,0,{R};0,1,{R}",
    f"L:0,0,{R};1,1,{R}|R:0,0,{R};0,2,{R}",
    f"L:0,0,{R};0,1,{R};1,2,{R}|R:0,0,{R}",
    f"L:0,0,{R};2,1,{R}|R:0,0,{R};1,3,{R}",
    f"L:0,0,{R};3,2,{R}|R:0,0,{R};3,1,{R}",
]
EPS = LENGTH_REL * math.hypot(20, 20)  # of a 20 x 20 square part


def key_fixtures(
    key: str,
    parts: Sequence[PartConfigs],
    kit: Kit,
    members: Sequence[tuple[int, int]] | None = None,
) -> list[Fixture]:
    """Every fixture of ``key``: one per maximal run of placements with equal choices.

    ``members``: the (part index, configuration index) pairs with this key, when the
    caller has grouped them already.
    """
    big_m = parse_key(key).placements(kit)
    if big_m is not None and big_m < 0:
        return []
    if members is None:
        members = [(pi, q) for pi, pc in enumerate(parts) for q, k in enumerate(pc.key) if k == key]
    # (part index, config index, lo, hi)
    entries: list[tuple[int, int, int, int]] = []
    for pi, q in members:
        pc = parts[pi]
        lo, hi = placement_range(float(pc.gap[q]), pc.eps, kit, big_m)
        if lo <= hi:
            entries.append((pi, q, int(lo), int(hi)))
    if not entries:
        return []
    cuts = sorted({e[2] for e in entries} | {e[3] + 1 for e in entries})
    runs: list[tuple[int, int, tuple[tuple[int, int], ...]]] = []
    for start, stop in pairwise(cuts):
        best: dict[int, int] = {}
        for pi, q, lo, hi in entries:
            if lo <= start <= hi:
                cur = best.get(pi)
                if cur is None or (parts[pi].metric[q], q) < (parts[pi].metric[cur], cur):
                    best[pi] = q
        choice = tuple(sorted(best.items()))
        if runs and runs[-1][1] == start - 1 and runs[-1][2] == choice:
            runs[-1] = (runs[-1][0], stop - 1, choice)
        elif choice:
            runs.append((start, stop - 1, choice))
    out = []
    for m, m_max, choice in runs:
        held = [held_at(parts[pi], q, m, kit) for pi, q in choice]
        out.append(Fixture(key, m, m_max, tuple(held)))
    return out


def quality_order(f: Fixture) -> tuple[Any, ...]:
    return (-len(f.parts), f.worst, f.key, f.m)


def _reference(parts: list[PartConfigs], kit: Any) -> list[Any]:
    groups: dict[str, list[tuple[int, int]]] = {}
    for pi, pc in enumerate(parts):
        for q, k in enumerate(pc.key):
            groups.setdefault(k, []).append((pi, q))
    out = [f for key in sorted(groups) for f in key_fixtures(key, parts, kit, groups[key])]
    return sorted(out, key=quality_order)


kits = st.sampled_from(
    [
        {"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5]},
        {"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5], "sigma_min": 10.0},
        {
            "units": "mm",
            "lx": 10.0,
            "ly": 10.0,
            "radii": [2.5],
            "sigma_min": 5.0,
            "sigma_max": 28.0,
        },
        {"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5], "nx": 4, "ny": 4},
        {"units": "mm", "lx": 7.5, "ly": 10.0, "radii": [2.5], "nx": 3, "ny": 5, "sigma_max": 40.0},
    ]
)
config = st.tuples(
    st.integers(0, len(KEYS) - 1),
    # gaps on and off the lattice, so that ranges start and end at every kind of cut
    st.one_of(st.integers(0, 120).map(float), st.floats(0.0, 120.0)),
    st.one_of(st.sampled_from([0.5, 1.0, 2.0, math.inf]), st.floats(0.0, 3.0)),
)


@settings(max_examples=300, deadline=None)
@given(kit=kits, members=st.lists(st.lists(config, max_size=12), min_size=1, max_size=5))
def test_fixture_table_equals_key_fixtures(
    kit: dict[str, Any], members: list[list[tuple[int, float, float]]]
) -> None:
    k = parse_kit(kit, where="test kit")
    parts = []
    for p, cfgs in enumerate(members):
        gap = np.array([g for _, g, _ in cfgs], dtype=float)
        parts.append(
            PartConfigs(
                f"p{p}",
                tuple(KEYS[c] for c, _, _ in cfgs),
                theta=np.linspace(0.1, 0.2, len(cfgs)),
                x=np.zeros(len(cfgs)),
                y=np.zeros(len(cfgs)),
                gap_x=gap,
                gap=gap,  # the table reads the V7 gap only
                metric=np.array([v for _, _, v in cfgs], dtype=float),
                eps=EPS,
                kit=k,
            )
        )
    t = fixture_table(parts, k)
    got = [t.fixture(f, parts, k) for f in range(len(t))]
    assert got == _reference(parts, k)
    fam = Family(tuple(parts), k)
    assert list(fam.fixtures) == got
    assert fam.shared() == [f for f in got if len(f.parts) == len(parts)]
    n = np.diff(t.offsets)
    assert (n >= 1).all() and len(t.part) == int(n.sum())
    for f in range(len(t)):
        seg = t.part[t.offsets[f] : t.offsets[f + 1]]
        assert (np.diff(seg) > 0).all()  # each part at most once, in family order
