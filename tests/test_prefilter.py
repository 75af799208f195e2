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


def _raw_candidates() -> Candidates:
    """Every pose-solved candidate of the reference search, before any check."""
    part, kit = parse_part(PART), parse_kit(KIT)
    slots = make_slots(part, kit)
    out = []
    for kind, combo in reference_work(part, kit):
        if kind == "I":
            out.append(_type1_candidates(part, kit, slots, combo))
        else:
            out.extend(_type2_candidates(part, kit, slots, combo))
    return Candidates.concat([c for c in out if len(c)])


@pytest.fixture(scope="module")
def raw() -> Candidates:
    return _raw_candidates()


@pytest.mark.slow
def test_keeps_every_valid_candidate(raw: Candidates) -> None:
    part, kit = parse_part(PART), parse_kit(KIT)
    ok = check(part, kit, raw)
    loose = loose_mask(part, kit, raw)
    assert ok.sum() > 50
    assert not (ok & ~loose).any()
    # and it is worth running: it drops most of the invalid ones
    assert (~loose).sum() > 0.5 * (~ok).sum()


def test_keeps_valid_candidates_after_small_moves(raw: Candidates) -> None:
    part, kit = parse_part(PART), parse_kit(KIT)
    rng = np.random.default_rng(7)
    base = raw.take(np.flatnonzero(check(part, kit, raw)))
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
