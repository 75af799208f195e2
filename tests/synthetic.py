"""Synthetic SPEC-8 configurations for tests and benchmarks (``benchmarks/ingest.py``
puts ``tests/`` on its path for them).

Realistic in shape: normalised keys (SPEC 3) of both types on a small hole
lattice, one to three poses per layout, contact parameters and a null vector.
Not geometrically valid (nothing here solves poses): the store does not need it.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from typing import Any

from enumerator.layout import format_key, parse_key, radius_code


def make_key(
    left: Sequence[tuple[int, int, float]], right: Sequence[tuple[int, int, float]]
) -> str:
    """The SPEC-3 key string of pegs given as ``(i, j, radius)`` per jaw (normalised here)."""
    j0 = min(j for _, j, _ in [*left, *right])
    a_l = min(i for i, _, _ in left)
    a_r = min(i for i, _, _ in right)
    return format_key(
        [(i - a_l, j - j0, radius_code(r)) for i, j, r in left],
        [(i - a_r, j - j0, radius_code(r)) for i, j, r in right],
    )


def _pegs_of(key: str, rng: random.Random, n_edges: int) -> list[dict[str, Any]]:
    return [{**p.to_dict(), "edge": rng.randrange(n_edges)} for p in parse_key(key).slots]


def synthetic_layouts(
    n: int, *, seed: int = 0, radii: Sequence[float] = (1.0, 0.75), span: int = 6
) -> list[str]:
    """``n`` distinct keys, about one in five of Type II."""
    rng = random.Random(seed)
    keys: list[str] = []
    seen: set[str] = set()
    while len(keys) < n:
        n_left = 3 if rng.random() < 0.2 else 2

        def holes(k: int) -> list[tuple[int, int, float]]:
            cells = rng.sample([(i, j) for i in range(span) for j in range(span)], k)
            return [(i, j, rng.choice(radii)) for i, j in cells]

        key = make_key(holes(n_left), holes(4 - n_left))
        if key not in seen:
            seen.add(key)
            keys.append(key)
    return keys


def synthetic_configurations(
    n: int, *, seed: int = 0, keys: Sequence[str] | None = None, n_edges: int = 12
) -> list[dict[str, Any]]:
    """``n`` configuration dicts (with ``u`` and ``lambda``) sorted by key, then theta.

    Poses are spread over ``keys`` (default: about ``n / 2`` synthetic layouts), one
    to three per layout; each pose has a distinct theta.
    """
    rng = random.Random(seed)
    if keys is None:
        keys = synthetic_layouts(max(1, n // 2), seed=seed)
    out: list[dict[str, Any]] = []
    k = 0
    while len(out) < n:
        key = keys[k % len(keys)]
        k += 1
        typ = "I" if key.split("|")[0].count(";") == 1 else "II"
        m = min(rng.randint(1, 3), n - len(out))
        for sector in rng.sample(range(3), m):  # one pose per third of the circle
            theta = -math.pi + (2 * math.pi / 3) * (sector + rng.uniform(0.01, 0.99))
            lam = [rng.uniform(0.1, 2.0) for _ in range(4)]
            out.append(
                {
                    "key": key,
                    "type": typ,
                    "theta": theta,
                    "x": rng.uniform(-50.0, 150.0),
                    "y": rng.uniform(-50.0, 150.0),
                    "gap_x": rng.uniform(20.0, 200.0),
                    "pegs": _pegs_of(key, rng, n_edges),
                    "u": [rng.uniform(0.01, 0.99) for _ in range(4)],
                    "lambda": lam,
                }
            )
    out.sort(key=lambda c: (c["key"], c["theta"]))
    return out
