"""The fixture table: every fixture ``(K, m .. m_max)`` of a family as flat arrays.

See :mod:`ranking.family` for the runs of placements it lists; the tests state the
same runs key by key with a plain loop and compare.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from enumerator.layout import parse_key, placement_range
from enumerator.model import Kit
from fixvise.errors import InputError
from ranking.family.members import PartConfigs, metrics_of


@dataclass(frozen=True)
class Held:
    """How a fixture holds one part: its configuration (index in the member's
    configurations), pose, sigma."""

    part: str
    config: int
    theta: float
    x: float
    y: float
    gap_x: float
    gap: float
    sigma: float
    metric: float  # inf: the metric could not rank this configuration

    def to_dict(self) -> dict[str, Any]:
        return {
            "theta": self.theta,
            "x": self.x,
            "y": self.y,
            "gap_x": self.gap_x,
            "sigma": self.sigma,
            "metric": finite(self.metric),
        }


def finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


@dataclass(frozen=True)
class Fixture:
    """A key with the run of placements ``m .. m_max`` that use the same configurations."""

    key: str
    m: int
    m_max: int
    parts: tuple[Held, ...]  # in family order

    @property
    def worst(self) -> float:
        return max(h.metric for h in self.parts)

    @property
    def names(self) -> frozenset[str]:
        return frozenset(h.part for h in self.parts)

    def held(self, name: str) -> Held | None:
        return next((h for h in self.parts if h.part == name), None)

    def to_dict(self, only: Iterable[str] | None = None) -> dict[str, Any]:
        """``{"key", "m", "worst", "parts"}`` (SPEC 6 output), optionally for some parts."""
        keep = None if only is None else set(only)
        held = [h for h in self.parts if keep is None or h.part in keep]
        worst = max((h.metric for h in held), default=math.inf)
        return {
            "key": self.key,
            "m": self.m,
            "worst": finite(worst),
            "parts": {h.part: h.to_dict() for h in held},
        }


def held_at(pc: PartConfigs, q: int, m: int, kit: Kit) -> Held:
    """How placement ``m`` holds part ``pc`` with its configuration ``q``."""
    return Held(
        part=pc.name,
        config=q,
        theta=float(pc.theta[q]),
        x=float(pc.x[q]),
        y=float(pc.y[q]),
        gap_x=float(pc.gap_x[q]),
        gap=float(pc.gap[q]),
        sigma=float(pc.gap[q] - m * kit.lx),
        metric=float(pc.metric[q]),
    )


@dataclass(frozen=True)
class FixtureTable:
    """Every fixture of a family as flat arrays, in quality order (most parts, then
    best worst case, then key, then ``m``): what :func:`key_fixtures` gives for every
    key, without an object per fixture.

    Fixture ``f`` is ``(keys[key[f]], m[f] .. m_max[f])``; it holds the parts
    ``part[offsets[f]:offsets[f + 1]]`` (indices into the family, increasing) with
    their configurations ``config[...]`` (indices into each part's arrays).
    """

    keys: tuple[str, ...]  # distinct keys, sorted
    key: np.ndarray  # (F,) int64 index into keys
    m: np.ndarray  # (F,) int64
    m_max: np.ndarray  # (F,) int64
    worst: np.ndarray  # (F,) float: largest metric of the held parts
    offsets: np.ndarray  # (F + 1,) int64
    part: np.ndarray  # (H,) int64
    config: np.ndarray  # (H,) int64

    def __len__(self) -> int:
        return len(self.m)

    @property
    def n_parts(self) -> np.ndarray:
        """(F,) number of parts each fixture holds."""
        return np.diff(self.offsets)

    def fixture(self, f: int, parts: Sequence[PartConfigs], kit: Kit) -> Fixture:
        """Fixture ``f`` as a :class:`Fixture` (``parts``: the family's members)."""
        m = int(self.m[f])
        held = [
            held_at(parts[int(self.part[k])], int(self.config[k]), m, kit)
            for k in range(int(self.offsets[f]), int(self.offsets[f + 1]))
        ]
        return Fixture(self.keys[int(self.key[f])], m, int(self.m_max[f]), tuple(held))


def ragged_take(offsets: np.ndarray, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices of the segments ``order`` of a ragged array, and their new offsets."""
    counts = np.diff(offsets)[order]
    new = np.zeros(len(order) + 1, dtype=np.int64)
    np.cumsum(counts, out=new[1:])
    within = np.arange(int(new[-1]), dtype=np.int64) - np.repeat(new[:-1], counts)
    return np.repeat(offsets[:-1][order], counts) + within, new


def fixture_table(parts: Sequence[PartConfigs], kit: Kit) -> FixtureTable:
    """Every fixture of the family, vectorised: the same runs as :func:`key_fixtures`.

    Each configuration's placements ``lo..hi`` (:func:`placement_range`) cut its key's
    placement axis; between consecutive cuts of a key (an elementary interval) the set
    of usable configurations is constant. Every (configuration, interval it covers)
    pair is listed, the best configuration of each part per interval kept (smallest
    metric, then smallest index), and consecutive intervals with the same choices
    merged into one run.
    """
    n = np.array([len(pc) for pc in parts], dtype=np.int64)
    empty = np.zeros(0, dtype=np.int64)
    none = FixtureTable((), empty, empty, empty, np.zeros(0), np.zeros(1, np.int64), empty, empty)
    if not n.sum():
        return none
    all_keys = [k for pc in parts for k in pc.key]
    keys = tuple(sorted(set(all_keys)))
    code = {k: c for c, k in enumerate(keys)}
    kc = np.fromiter((code[k] for k in all_keys), dtype=np.int64, count=len(all_keys))
    pi = np.repeat(np.arange(len(parts), dtype=np.int64), n)
    q = np.concatenate([np.arange(k, dtype=np.int64) for k in n])
    gap = np.concatenate([np.asarray(pc.gap, dtype=float) for pc in parts])
    eps = np.repeat(np.array([pc.eps for pc in parts], dtype=float), n)
    metric = np.concatenate([np.asarray(pc.metric, dtype=float) for pc in parts])
    lo, hi = placement_range(gap, eps, kit)
    if kit.nx is not None:
        live = np.unique(kc[lo <= hi])
        big = np.full(len(keys), np.inf)
        big[live] = [parse_key(keys[c]).placements(kit) for c in live]
        hi = np.minimum(hi, big[kc])
    keep = lo <= hi
    if not keep.any():
        return none
    kc, pi, q, metric = kc[keep], pi[keep], q[keep], metric[keep]
    lo_i, hi_i = lo[keep].astype(np.int64), hi[keep].astype(np.int64)
    # cuts of each key's axis as one sorted code: key * span + placement
    span = int(hi_i.max()) + 2
    if (len(keys) + 1) * span >= 2**62:  # pragma: no cover - placements beyond any plate
        raise InputError("placements too large to tabulate")
    cuts = np.unique(np.concatenate([kc * span + lo_i, kc * span + hi_i + 1]))
    start = np.searchsorted(cuts, kc * span + lo_i)
    stop = np.searchsorted(cuts, kc * span + hi_i + 1)
    # (configuration, elementary interval) pairs
    count = stop - start
    first = np.zeros(len(count) + 1, dtype=np.int64)
    np.cumsum(count, out=first[1:])
    rep = np.repeat(np.arange(len(count)), count)
    iv = start[rep] + np.arange(int(first[-1]), dtype=np.int64) - first[rep]
    p_part, p_q, p_met = pi[rep], q[rep], metric[rep]
    # the best configuration of each part in each interval
    order = np.lexsort((p_q, p_met, p_part, iv))
    iv, p_part, p_q = iv[order], p_part[order], p_q[order]
    head = np.ones(len(iv), dtype=bool)
    head[1:] = (iv[1:] != iv[:-1]) | (p_part[1:] != p_part[:-1])
    iv, c_part, c_q = iv[head], p_part[head], p_q[head]
    # one group per interval (its choices, by part)
    g0 = np.flatnonzero(np.r_[True, iv[1:] != iv[:-1]])
    gn = np.diff(np.r_[g0, len(iv)])
    giv = iv[g0]
    # a group continues the previous run: the next interval, the same choices
    same = np.zeros(len(g0), dtype=bool)
    same[1:] = (giv[1:] == giv[:-1] + 1) & (gn[1:] == gn[:-1])
    g_of = np.repeat(np.arange(len(g0)), gn)
    prev = np.maximum(np.arange(len(iv)) - gn[g_of], 0)
    eq = (c_part == c_part[prev]) & (c_q == c_q[prev])
    same &= np.logical_and.reduceat(eq, g0)
    run0 = np.flatnonzero(~same)  # first group of each run
    run1 = np.r_[run0[1:], len(g0)] - 1  # last group of each run
    f_key = cuts[giv[run0]] // span
    f_m = cuts[giv[run0]] % span
    f_mmax = cuts[giv[run1] + 1] % span - 1
    f_off = np.zeros(len(run0) + 1, dtype=np.int64)
    np.cumsum(gn[run0], out=f_off[1:])
    idx, _ = ragged_take(np.r_[g0, len(iv)].astype(np.int64), run0)
    h_part, h_q = c_part[idx], c_q[idx]
    h_met = metrics_of(parts, h_part, h_q)
    worst = np.maximum.reduceat(h_met, f_off[:-1])
    # quality order: most parts, best worst case, key, m
    qo = np.lexsort((f_m, f_key, worst, -np.diff(f_off)))
    idx, off = ragged_take(f_off, qo)
    return FixtureTable(keys, f_key[qo], f_m[qo], f_mmax[qo], worst[qo], off, h_part[idx], h_q[idx])
