"""Short, stable fixture ids for people: ``F-3K9Q7T`` beside the SPEC key.

A layout key (SPEC 3) is exact but long; an operator reads and says a short id. The id
is derived from the kit (its whole content, SPEC 3's kit identity) and the key only,
so it is the same in every output, run and store. It is shown beside the key, never
instead of it: 30 bits make clashes rare, not impossible.
"""

from __future__ import annotations

import functools
import hashlib
import json
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from enumerator.model import Kit

#: Crockford's base 32: no I, L, O or U, so nothing reads as another letter or a digit.
ALPHABET = "0123456789ABCDEFGHJKMNPQRSTVWXYZ"
LENGTH = 6


def fixture_id(kit: Kit | dict[str, Any], key: str) -> str:
    """The short id of layout ``key`` with ``kit`` (a :class:`Kit` or its JSON form)."""
    from enumerator.model import Kit, parse_kit

    k = kit if isinstance(kit, Kit) else parse_kit(kit, where="kit")
    blob = _kit_text(k) + "\n" + key
    n = int.from_bytes(hashlib.sha256(blob.encode()).digest()[:8], "big")
    chars = []
    for _ in range(LENGTH):
        n, d = divmod(n, 32)
        chars.append(ALPHABET[d])
    return "F-" + "".join(chars)


@functools.lru_cache(maxsize=64)
def _kit_text(kit: Kit) -> str:
    return json.dumps(kit.to_dict(), sort_keys=True, separators=(",", ":"))
