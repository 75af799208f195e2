"""Layouts: the layout-key format (SPEC 3), its parser, pattern widths, placements and
peg moves (SPEC 6).

The one home of the key's string form: :func:`key_strings` writes it (the enumerator's
canonical keys), :func:`parse_key` reads it back (the store, the family planner, the
viewer). A :class:`Layout` is the pegs of a key in the key's frame: each jaw's pattern
starts at column 0, the lowest row of all four pegs is row 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np

from enumerator.fixture_types import RIGHT_OF_TYPE
from enumerator.model import RADIUS_SCALE as RADIUS_SCALE  # re-exported: its home is model
from enumerator.model import Kit
from fixvise.errors import InputError

KEY_FORM = "'L:i,j,R;...|R:i,j,R;...'"


class LayoutKeyError(InputError):
    """A malformed or non-canonical layout key; the message names the key and the fault."""


def radius_code(r: float) -> int:
    """``R = round(r * 10^6)``: the radius in millionths of the length unit."""
    return round(r * RADIUS_SCALE)


def radius_codes(r: np.ndarray) -> np.ndarray:
    """:func:`radius_code` of an array (``np.rint`` rounds half to even, as ``round``)."""
    return np.rint(np.asarray(r) * RADIUS_SCALE).astype(np.int64)


# --------------------------------------------------------------------------- the format


def _triple(i: int, j: int, r: int) -> str:
    return f"{i},{j},{r}"


def _join(left: Sequence[str], right: Sequence[str]) -> str:
    return f"L:{';'.join(left)}|R:{';'.join(right)}"


def format_key(left: Iterable[tuple[int, int, int]], right: Iterable[tuple[int, int, int]]) -> str:
    """The key string of each jaw's normalised ``(i, j, R)`` triples (sorted here)."""
    return _join([_triple(*t) for t in sorted(left)], [_triple(*t) for t in sorted(right)])


def key_strings(
    right: np.ndarray, pat: np.ndarray, rcode: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Key strings and the peg order (left sorted by (i, j, R), then right sorted).

    right (N, 4) bool, pat (N, 4, 2) int normalised pattern holes, rcode (N, 4) int
    -> (N,) object str, (N, 4) order.
    """
    n = len(right)
    rows = np.repeat(np.arange(n), 4)
    flat = np.lexsort(
        (rcode.ravel(), pat[..., 1].ravel(), pat[..., 0].ravel(), right.ravel(), rows)
    )
    order = (flat % 4).reshape(n, 4)
    idx = np.arange(n)[:, None]
    i_s, j_s, r_s = pat[idx, order, 0], pat[idx, order, 1], rcode[idx, order]
    n_left = (~right).sum(axis=1)
    if (n_left == 0).any() or (n_left == 4).any():  # pragma: no cover - both jaws always
        raise ValueError("a configuration needs pegs on both jaws")
    if n == 0:
        return np.empty(0, dtype=object), order
    # each distinct peg (i, j, R) is formatted once
    radii, r_idx = np.unique(r_s.ravel(), return_inverse=True)
    ii, jj = i_s.ravel() - i_s.min(), j_s.ravel() - j_s.min()  # >= 0 for packing
    span_j, span_r = int(jj.max()) + 1, len(radii)
    packed = (ii * span_j + jj) * span_r + np.asarray(r_idx).ravel()
    uniq, inverse = np.unique(packed, return_inverse=True)
    u_r = radii[uniq % span_r]
    u_j = (uniq // span_r) % span_j + j_s.min()
    u_i = (uniq // span_r) // span_j + i_s.min()
    peg = [_triple(*t) for t in zip(u_i.tolist(), u_j.tolist(), u_r.tolist(), strict=True)]
    code = np.asarray(inverse).reshape(n, 4)
    keys = np.empty(n, dtype=object)
    for nl in (1, 2, 3):
        rows_nl = np.flatnonzero(n_left == nl)
        if not len(rows_nl):
            continue
        cols = [[peg[q] for q in code[rows_nl, c].tolist()] for c in range(4)]
        keys[rows_nl] = [_join(c[:nl], c[nl:]) for c in zip(*cols, strict=True)]
    return keys, order


# --------------------------------------------------------------------------- layouts


class Peg(NamedTuple):
    """One peg of a layout in its key frame: jaw ``L``/``R``, pattern hole, radius code.

    A tuple ``(jaw, i, j, R)``: pegs sort and compare as the key orders them.
    """

    jaw: str
    i: int
    j: int
    r: int  # radius in millionths (the key's ``R``)

    @property
    def radius(self) -> float:
        return self.r / RADIUS_SCALE

    def to_dict(self) -> dict[str, Any]:
        return {"jaw": self.jaw, "i": self.i, "j": self.j, "radius": self.radius}

    def __str__(self) -> str:
        return f"{self.jaw}({self.i},{self.j}) r={self.radius:g}"

    def position(self, kit: Kit) -> tuple[float, float]:
        """The hole's centre from its plate's datum (key-frame hole ``(0, 0)`` of the jaw)."""
        return self.i * kit.lx, self.j * kit.ly

    def describe(self, kit: Kit) -> str:
        """The peg as an operator reads it: plate, hole, position from the datum, radius."""
        x, y = self.position(kit)
        side = "left" if self.jaw == "L" else "right"
        return (
            f"{side} plate hole ({self.i},{self.j}) at x={x:g} y={y:g} {kit.units} from "
            f"datum {self.jaw}0, peg r={self.radius:g} {kit.units}"
        )


class Layout(NamedTuple):
    """The pegs of a canonical key (SPEC 3) in its key frame, each jaw in key order."""

    key: str
    left: tuple[Peg, ...]
    right: tuple[Peg, ...]

    @property
    def type(self) -> str:
        return next(t for t, right in RIGHT_OF_TYPE.items() if sum(right) == len(self.right))

    @property
    def slots(self) -> tuple[Peg, ...]:
        """The four pegs in the store's and the result's order: left, then right."""
        return self.left + self.right

    @property
    def pegs(self) -> frozenset[Peg]:
        return frozenset(self.slots)

    @property
    def width_left(self) -> int:
        """Column span ``wL`` of the left pattern (its columns start at 0)."""
        return max(p.i for p in self.left) + 1

    @property
    def width_right(self) -> int:
        return max(p.i for p in self.right) + 1

    @property
    def height(self) -> int:
        return max(p.j for p in self.slots) + 1

    def placements(self, kit: Kit) -> int | None:
        """``M = (nx - wL) + (nx - wR)``; ``None`` on unbounded plates, -1 if it cannot fit."""
        if kit.nx is None:
            return None
        wl, wr = self.width_left, self.width_right
        if wl > kit.nx or wr > kit.nx:
            return -1
        return (kit.nx - wl) + (kit.nx - wr)


def _pegs(jaw: str, text: str, key: str) -> tuple[Peg, ...]:
    out = []
    for triple in text.split(";"):
        fields = triple.split(",")
        if len(fields) != 3:
            raise LayoutKeyError(f"layout key {key!r}: peg {triple!r} is not 'i,j,R'")
        try:
            i, j, r = (int(f) for f in fields)
        except ValueError:
            raise LayoutKeyError(f"layout key {key!r}: peg {triple!r} is not integers") from None
        if r <= 0:
            raise LayoutKeyError(f"layout key {key!r}: radius {r} in {triple!r} is not positive")
        out.append(Peg(jaw, i, j, r))
    return tuple(out)


def parse_key(key: Any, where: str | None = None) -> Layout:
    """The layout of a key ``L:i,j,R;...|R:i,j,R;...``, checked to be canonical (SPEC 3).

    Raises :class:`LayoutKeyError` (an :class:`InputError`) naming the key, the fault
    and, with ``where``, the place the key came from.
    """
    try:
        if not isinstance(key, str):
            raise LayoutKeyError(f"layout key must be a string {KEY_FORM}, got {key!r}")
        return _parse_key(key)
    except LayoutKeyError as exc:
        if where is None:
            raise
        raise LayoutKeyError(f"{where}: {exc}") from None


@lru_cache(maxsize=1 << 16)
def _parse_key(key: str) -> Layout:
    # every pose of a layout carries its key, and a family's members share keys
    if not key.startswith("L:") or key.count("|R:") != 1:
        raise LayoutKeyError(f"layout key {key!r}: expected {KEY_FORM}")
    left_s, right_s = key[2:].split("|R:")
    left, right = _pegs("L", left_s, key), _pegs("R", right_s, key)
    if (len(left), len(right)) not in ((2, 2), (3, 1)):
        raise LayoutKeyError(
            f"layout key {key!r}: {len(left)} left and {len(right)} right pegs "
            "(expected 2+2 for Type I or 3+1 for Type II)"
        )
    if list(left) != sorted(left) or list(right) != sorted(right):
        raise LayoutKeyError(f"layout key {key!r}: pegs are not sorted by (i, j, R)")
    if min(p.i for p in left) != 0 or min(p.i for p in right) != 0:
        raise LayoutKeyError(f"layout key {key!r}: smallest column of each jaw must be 0")
    if min(p.j for p in left + right) != 0:
        raise LayoutKeyError(f"layout key {key!r}: smallest row must be 0")
    for side in (left, right):
        if len({(p.i, p.j) for p in side}) != len(side):
            raise LayoutKeyError(f"layout key {key!r}: two pegs of one jaw share a hole")
    return Layout(key, left, right)


# --------------------------------------------------------------------------- placements


def v7_gap(gap_x: Any, width_left: Any, lx: float) -> Any:
    """The V7 gap (min x of the right peg centres minus max x of the left ones) from
    ``gap_x`` and the left pattern's width; scalars or arrays."""
    return gap_x - (width_left - 1) * lx


def placement_range(gap: Any, eps: Any, kit: Kit, big_m: Any = None) -> tuple[Any, Any]:
    """Placements ``lo..hi`` (maybe empty, ``lo > hi``) with ``sigma = gap - m*lx`` in
    ``[sigma_min, sigma_max]`` (each bound within ``eps``) and ``m <= big_m`` (``M`` of
    :meth:`Layout.placements`; ``None`` or ``inf``: unbounded). Scalars or arrays
    (float values)."""
    hi = np.floor((gap - kit.sigma_min + eps) / kit.lx)
    lo = np.zeros_like(hi)
    if math.isfinite(kit.sigma_max):
        lo = np.maximum(0.0, np.ceil((gap - kit.sigma_max - eps) / kit.lx))
    if big_m is not None:
        hi = np.minimum(hi, big_m)
    return lo, hi


def split_placement(m: int, kit: Kit, width_left: int) -> tuple[int, int]:
    """Free columns inside the left plate (mL) and the right plate (mR) at placement m."""
    if kit.nx is None:
        return 0, m
    m_left = max(0, min(m, kit.nx - width_left))
    return m_left, m - m_left


# --------------------------------------------------------------------------- peg moves


def peg_moves(a: str, b: str) -> tuple[tuple[Peg, ...], tuple[Peg, ...]]:
    """Pegs to remove and to insert to change layout ``a`` into ``b`` (SPEC 6).

    Both layouts are taken in their key frames; a hole counts when it is used by one
    layout and not the other. A hole used by both with pegs of different radii counts
    twice (remove one peg, insert the other): the hole-with-its-peg is what differs.
    """
    pa, pb = parse_key(a).pegs, parse_key(b).pegs
    return tuple(sorted(pa - pb)), tuple(sorted(pb - pa))


def peg_move_count(a: str, b: str) -> int:
    remove, insert = peg_moves(a, b)
    return len(remove) + len(insert)
