"""Enumeration results in the JSON form of SPEC 8 (as plain dictionaries)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from enumerator.keys import Canonical, canonicalise, dedupe
from enumerator.model import Kit, Part
from enumerator.validity import Candidates, check


def configuration_dicts(cc: Canonical) -> list[dict[str, Any]]:
    out = []
    for k in range(len(cc)):
        out.append(
            {
                "key": str(cc.key[k]),
                "type": "I" if cc.kind[k] == 1 else "II",
                "theta": float(cc.theta[k]),
                "x": float(cc.x[k]),
                "y": float(cc.y[k]),
                "gap_x": float(cc.gap_x[k]),
                "pegs": [
                    {
                        "jaw": "R" if cc.right[k, p] else "L",
                        "i": int(cc.hole[k, p, 0]),
                        "j": int(cc.hole[k, p, 1]),
                        "radius": float(cc.radius[k, p]),
                        "edge": int(cc.edge[k, p]),
                    }
                    for p in range(4)
                ],
            }
        )
    return out


def counts(cc: Canonical) -> dict[str, int]:
    keys_i = {str(k) for k, t in zip(cc.key, cc.kind, strict=True) if t == 1}
    keys_ii = {str(k) for k, t in zip(cc.key, cc.kind, strict=True) if t == 2}
    return {
        "fixtures": len(keys_i) + len(keys_ii),
        "type_i": len(keys_i),
        "type_ii": len(keys_ii),
        "configurations": len(cc),
    }


def collect(part: Part, kit: Kit, batches: Iterable[Candidates]) -> Canonical:
    """Canonicalise and de-duplicate streamed valid candidates."""
    parts = [canonicalise(part, kit, b) for b in batches if len(b)]
    return dedupe(part, Canonical.concat(parts))


def build_result(part: Part, kit: Kit, cc: Canonical) -> dict[str, Any]:
    """The self-contained result of SPEC 8 for a part planned with a kit."""
    return {
        "part": part.name,
        "units": kit.units,
        "geometry": part.to_dict(),
        "edge_map": [list(e) for e in part.edge_map],
        "kit": kit.to_dict(),
        "counts": counts(cc),
        "configurations": configuration_dicts(cc),
    }


def candidates_from_configurations(configs: list[dict[str, Any]]) -> Candidates:
    """Rebuild key-frame candidates from result configurations (for re-validation)."""
    n = len(configs)
    kind = np.array([1 if c["type"] == "I" else 2 for c in configs], dtype=np.int8)
    edge = np.zeros((n, 4), dtype=np.int64)
    radius = np.zeros((n, 4))
    hole = np.zeros((n, 4, 2), dtype=np.int64)
    for k, c in enumerate(configs):
        # Candidates expect the left pegs first; the key order already is left, right
        for p, peg in enumerate(c["pegs"]):
            edge[k, p] = peg["edge"]
            radius[k, p] = peg["radius"]
            hole[k, p] = (peg["i"], peg["j"])
    return Candidates(
        kind=kind,
        edge=edge,
        radius=radius,
        hole=hole,
        theta=np.array([c["theta"] for c in configs], dtype=float),
        t=np.array([[c["x"], c["y"]] for c in configs], dtype=float).reshape(n, 2),
        s=np.array([c["gap_x"] for c in configs], dtype=float),
    )


def revalidate(part: Part, kit: Kit, configs: list[dict[str, Any]]) -> np.ndarray:
    """Mask of stored configurations that pass V1-V8 from their key, pose and gap."""
    return check(part, kit, candidates_from_configurations(configs))
