"""Layout keys (SPEC 3) and content hashes of kits and part revisions.

Pure functions: no database access. A layout key is parsed back into its peg
pattern here, so that the store can check a configuration against its key and
keep the pattern in queryable columns.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from enumerator.model import Kit, Part

RADIUS_SCALE = 1_000_000  # R = round(r * 10^6) (SPEC 3)
THETA_SCALE = 1_000_000  # the store keys a pose by theta in micro-radians
_PI_URAD = round(math.pi * THETA_SCALE)  # 3141593


class LayoutKeyError(ValueError):
    """A malformed layout key."""


Triple = tuple[int, int, int]


@dataclass(frozen=True)
class Pattern:
    """The peg pattern of a layout key: left and right triples ``(i, j, R)``, sorted.

    ``slots`` lists the pegs in the store's canonical order: the left triples, then
    the right ones, each as ``(jaw, i, j, R)``.
    """

    key: str
    left: tuple[Triple, ...]
    right: tuple[Triple, ...]

    @property
    def type(self) -> str:
        return "I" if len(self.left) == 2 else "II"

    @property
    def slots(self) -> tuple[tuple[str, int, int, int], ...]:
        return tuple(("L", *t) for t in self.left) + tuple(("R", *t) for t in self.right)

    @property
    def width_left(self) -> int:
        return max(t[0] for t in self.left) - min(t[0] for t in self.left) + 1

    @property
    def width_right(self) -> int:
        return max(t[0] for t in self.right) - min(t[0] for t in self.right) + 1

    @property
    def height(self) -> int:
        rows = [t[1] for t in self.left + self.right]
        return max(rows) - min(rows) + 1


def _triples(text: str, key: str) -> tuple[Triple, ...]:
    out: list[Triple] = []
    for part in text.split(";"):
        fields = part.split(",")
        if len(fields) != 3:
            raise LayoutKeyError(f"layout key {key!r}: triple {part!r} is not 'i,j,R'")
        try:
            i, j, r = (int(f) for f in fields)
        except ValueError:
            raise LayoutKeyError(f"layout key {key!r}: triple {part!r} is not integers") from None
        if r <= 0:
            raise LayoutKeyError(f"layout key {key!r}: radius {r} in {part!r} is not positive")
        out.append((i, j, r))
    return tuple(out)


@lru_cache(maxsize=65536)
def parse_key(key: str) -> Pattern:
    """Parse ``L:i,j,R;...|R:i,j,R;...`` and check that it is normalised (SPEC 3)."""
    if not isinstance(key, str):
        raise LayoutKeyError(f"layout key {key!r}: expected 'L:...|R:...'")
    return _parse_key(key)


@lru_cache(maxsize=1 << 16)
def _parse_key(key: str) -> Pattern:
    # every pose of a layout carries its key: parse each key once
    if not key.startswith("L:") or "|R:" not in key:
        raise LayoutKeyError(f"layout key {key!r}: expected 'L:...|R:...'")
    left_s, right_s = key[2:].split("|R:", 1)
    left, right = _triples(left_s, key), _triples(right_s, key)
    if (len(left), len(right)) not in ((2, 2), (3, 1)):
        raise LayoutKeyError(
            f"layout key {key!r}: {len(left)} left and {len(right)} right pegs "
            "(expected 2+2 for Type I or 3+1 for Type II)"
        )
    if list(left) != sorted(left) or list(right) != sorted(right):
        raise LayoutKeyError(f"layout key {key!r}: triples are not sorted by (i, j, R)")
    if min(t[0] for t in left) != 0 or min(t[0] for t in right) != 0:
        raise LayoutKeyError(f"layout key {key!r}: smallest column of each jaw must be 0")
    if min(t[1] for t in left + right) != 0:
        raise LayoutKeyError(f"layout key {key!r}: smallest row must be 0")
    if len(set((i, j) for i, j, _ in left)) != len(left) or len(right) != len(
        set((i, j) for i, j, _ in right)
    ):
        raise LayoutKeyError(f"layout key {key!r}: two pegs of one jaw share a hole")
    return Pattern(key, left, right)


def radius_code(r: float) -> int:
    """``R = round(r * 10^6)``: the radius in millionths of the length unit."""
    return round(r * RADIUS_SCALE)


def theta_code(theta: float) -> int:
    """Theta rounded to 6 decimals as integer micro-radians, with -pi folded onto pi."""
    t = round(theta * THETA_SCALE)
    return _PI_URAD if t == -_PI_URAD else t


# ---------------------------------------------------------------- content hashes


def _canonical(value: Any) -> Any:
    if isinstance(value, float):
        return value + 0.0  # -0.0 -> 0.0
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    return value


def content_hash(value: Any) -> str:
    """SHA-256 of the canonical JSON of ``value`` (sorted keys, no spaces)."""
    text = json.dumps(_canonical(value), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def kit_content(kit: Kit) -> dict[str, Any]:
    """What identifies a kit: :meth:`Kit.to_dict` with the radii as a sorted set."""
    d = kit.to_dict()
    d["radii"] = sorted(d["radii"])
    return d


def kit_hash(kit: Kit) -> str:
    return content_hash(kit_content(kit))


def revision_content(part: Part) -> dict[str, Any]:
    """What identifies a part revision: the cleaned part without its name."""
    d = part.to_dict()
    del d["name"]
    return d


def revision_hash(part: Part) -> str:
    return content_hash(revision_content(part))
