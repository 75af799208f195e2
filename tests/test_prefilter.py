"""The compiled loose pass never drops a candidate that the check accepts."""

from __future__ import annotations

import numpy as np
import pytest

from enumerator.model import parse_kit, parse_part
from enumerator.prefilter import loose_mask
from enumerator.reference import (
    _type1_candidates,
    _type2_candidates,
    make_slots,
    reference_work,
)
from enumerator.validity import Candidates, check

OUTER = [[0, 0], [30.5, 0], [30.5, 7.2], [10.4, 9.1], [8.6, 24.8], [0, 24.8]]
PART = {"name": "ell", "outer": OUTER}
KIT = {"units": "mm", "lx": 11.0, "ly": 11.0, "radii": [2.5]}


def _raw_candidates(every: int = 1) -> Candidates:
    """Every pose-solved candidate of the reference search, before any check (of its
    Type I work items only those at every ``every``-th position of the work list: they
    take 97% of the time)."""
    part, kit = parse_part(PART), parse_kit(KIT)
    slots = make_slots(part, kit)
    out = []
    for n, (kind, combo) in enumerate(reference_work(part, kit)):
        if kind == "I":
            if n % every == 0:
                out.append(_type1_candidates(part, kit, slots, combo))
        else:
            out.extend(_type2_candidates(part, kit, slots, combo))
    return Candidates.concat([c for c in out if len(c)])


@pytest.fixture(scope="module")
def raw() -> Candidates:
    return _raw_candidates()


# The moves need valid candidates of both types, not all of them: the per-edit tier takes
# the Type I work items at every fifth position of the work list (3 s instead of 14 s); the
# full suite all as well.
@pytest.fixture(
    scope="module",
    params=[
        pytest.param(5, id="fifth-of-type-I"),
        pytest.param(1, id="all", marks=pytest.mark.slow),
    ],
)
def some_raw(request: pytest.FixtureRequest) -> Candidates:
    if request.param == 1:
        return request.getfixturevalue("raw")  # type: ignore[no-any-return]
    return _raw_candidates(request.param)


@pytest.mark.slow
def test_keeps_every_valid_candidate(raw: Candidates) -> None:
    part, kit = parse_part(PART), parse_kit(KIT)
    ok = check(part, kit, raw)
    loose = loose_mask(part, kit, raw)
    assert ok.sum() > 50
    assert not (ok & ~loose).any()
    # and it is worth running: it drops most of the invalid ones
    assert (~loose).sum() > 0.5 * (~ok).sum()


def test_keeps_valid_candidates_after_small_moves(some_raw: Candidates) -> None:
    part, kit = parse_part(PART), parse_kit(KIT)
    rng = np.random.default_rng(7)
    base = some_raw.take(np.flatnonzero(check(part, kit, some_raw)))
    assert len(base) >= 20  # Type I and Type II poses to move
    assert set(base.kind) == {1, 2}
    for scale in (1e-12, 1e-9, 1e-7):
        moved = Candidates(
            base.kind,
            base.edge,
            base.radius,
            base.hole,
            base.theta + rng.normal(0, scale, len(base)),
            base.t + rng.normal(0, scale * 30, base.t.shape),
            base.s + rng.normal(0, scale * 30, len(base)),
        )
        ok = check(part, kit, moved)
        assert not (ok & ~loose_mask(part, kit, moved)).any()
