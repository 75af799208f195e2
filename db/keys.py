"""The store's pose code and content hashes of kits and part revisions.

Pure functions: no database access. Layout keys are parsed by
:func:`enumerator.layout.parse_key`.
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any

from enumerator.model import Kit, Part

THETA_SCALE = 1_000_000  # the store keys a pose by theta in micro-radians
_PI_URAD = round(math.pi * THETA_SCALE)  # 3141593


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
