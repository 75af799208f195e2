"""Collected enumeration results as arrays: de-duplication, counts, re-validation.

Their SPEC 8 dictionaries are made in :mod:`formats.spec8`.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from enumerator.fixture_types import COUNT_OF_TYPE, KIND_OF_TYPE
from enumerator.keys import Canonical, canonicalise, dedupe
from enumerator.model import Kit, Part
from enumerator.validity import Candidates, check


def counts(cc: Canonical) -> dict[str, int]:
    """Fixtures (distinct keys), per type (SPEC 2) and in all, and configurations."""
    per = {
        COUNT_OF_TYPE[name]: len(
            {str(k) for k, t in zip(cc.key, cc.kind, strict=True) if t == kind}
        )
        for name, kind in KIND_OF_TYPE.items()
    }
    return {"fixtures": sum(per.values()), **per, "configurations": len(cc)}


def collect(part: Part, kit: Kit, batches: Iterable[Candidates]) -> Canonical:
    """Canonicalise and de-duplicate streamed valid candidates."""
    parts = [canonicalise(part, kit, b) for b in batches if len(b)]
    return dedupe(part, Canonical.concat(parts))


def candidates_of(cc: Canonical) -> Candidates:
    """Key-frame candidates of canonical configurations (for re-validation): the key
    order already puts the left pegs first, as candidates expect."""
    n = len(cc)
    return Candidates(
        kind=cc.kind.astype(np.int8),
        edge=cc.edge.astype(np.int64),
        radius=cc.radius.astype(float),
        hole=cc.hole.astype(np.int64),
        theta=cc.theta.astype(float),
        t=np.stack([cc.x, cc.y], axis=-1).astype(float).reshape(n, 2),
        s=cc.gap_x.astype(float),
    )


def revalidate(part: Part, kit: Kit, cc: Canonical) -> np.ndarray:
    """Mask of configurations that pass V1-V8 from their key, pose and gap."""
    return check(part, kit, candidates_of(cc))
