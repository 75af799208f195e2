"""Shared fixtures across a part family and a minimum changeover plan (SPEC 6).

Pure: enumeration results (SPEC 8 dictionaries, ranked or not) and arrays in, frozen
dataclasses, JSON-ready dictionaries and pandas DataFrames out. Nothing here reads a
store or starts a job; a store that wants these queries hands over result dictionaries
(or builds :class:`PartConfigs` from its rows).

Terms (SPEC 6)
--------------
A *fixture* is ``(K, m)``: a layout key ``K`` (SPEC 3) and a placement ``m`` of its two
patterns on the plates. With the V7 gap ``g`` of a configuration of part ``p`` with key
``K`` (min x of the right peg centres minus max x of the left peg centres, in the key
frame: a left centre is at ``i*lx``, a right centre at ``gap_x + i*lx``), the jaw
separation is ``sigma = g - m*lx``; ``0 <= m <= M = (nx - wL) + (nx - wR)`` on bounded
plates, any ``m >= 0`` on unbounded ones. ``(K, m)`` holds ``p`` when some configuration
of ``p`` with key ``K`` has ``sigma`` in ``[sigma_min, sigma_max]`` (each bound within the
part's ``eps = 1e-9 D``, SPEC 5); the part then uses the best such configuration by the
chosen metric (lower is better; a configuration the metric could not rank counts as
infinitely bad but still holds). A fixture's quality ``worst`` is the worst of its parts'
metrics.

Placements, exactly. A configuration with gap ``g`` can be used at the integer
placements ``lo <= m <= hi`` with ``hi = floor((g - sigma_min) / lx)``: ``sigma_min``
bounds ``m`` from above, so even on unbounded plates only finitely many placements hold
anything. Along ``m`` the set of usable configurations, hence the held parts, their
poses and metrics, is piecewise constant and changes only where some configuration's
interval starts or ends. :func:`key_fixtures` returns one :class:`Fixture` per maximal
run ``m .. m_max`` of placements with the same configuration for every part (runs that
hold nothing are dropped): every placement of the run holds the same parts with the same
poses and metrics, only ``sigma`` differs. ``Fixture.m`` is the *smallest* placement of
its run (the widest jaw separation); ``m_max`` the largest. No placement outside the runs
holds any part, so this is exact on bounded and unbounded plates alike.
:func:`fixture_table` computes the same runs for every key of a family at once, as flat
arrays (a family's table; :class:`Fixture` objects are built only for what is returned),
and is tested equal to :func:`key_fixtures`, which stays as its plain statement.

Plan. :func:`solve_cover` is the exact set cover: fewest fixtures (MILP with HiGHS,
``scipy.optimize.milp``), then, among plans with that count, the smallest worst part
metric where each part runs on the best chosen fixture that holds it (a second MILP,
bottleneck form, on metric ranks). A time limit covers both; when the first MILP does not
finish, the better of its incumbent and a greedy cover is returned with a proven lower
bound on the count. :func:`order_by_moves` orders the plan's fixtures to minimise peg
moves between consecutive fixtures (SPEC 6: holes, with their peg radius, used by one
layout and not the other, both in their key frames); exact up to
:data:`EXACT_ORDER_LIMIT` fixtures, a heuristic beyond.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from itertools import pairwise, permutations
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import Bounds, LinearConstraint, linprog, milp
from scipy.sparse import coo_matrix, csr_matrix

from enumerator.layout import (
    Peg,
    parse_key,
    peg_move_count,
    peg_moves,
    placement_range,
    v7_gap,
)
from enumerator.model import Kit, parse_kit, parse_part
from fixvise.errors import InputError
from ranking.contacts import contacts_from_result
from ranking.metrics import compute_metrics
from ranking.options import DEFAULT_TIME_LIMIT
from ranking.registry import METRICS
from ranking.task import parse_task

LENGTH_REL = 1e-9  # SPEC 5: eps = 1e-9 * D
EXACT_ORDER_LIMIT = 12  # fixtures up to which the peg-move order is exact
DOCUMENT_FORMAT = 2  # of Family.document; a stored plan of another format is planned again

# --------------------------------------------------------------------------- part data


@dataclass(frozen=True)
class PartConfigs:
    """The configurations of one part, as arrays, with one metric (SPEC 8 result).

    ``metric`` is ``inf`` where the metric could not rank a configuration. ``gap`` is
    the V7 gap from the pegs (not ``gap_x``). ``eps`` is the part's length tolerance.
    """

    name: str
    key: tuple[str, ...]
    theta: np.ndarray
    x: np.ndarray
    y: np.ndarray
    gap_x: np.ndarray
    gap: np.ndarray
    metric: np.ndarray
    eps: float
    kit: Kit
    ids: np.ndarray | None = None  # (N,) store row ids, when the arrays come from a store

    def __len__(self) -> int:
        return len(self.key)

    def id_of(self, q: int) -> int | None:
        return None if self.ids is None else int(self.ids[q])


def _num(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{what} must be finite, got {value!r}")
    return v


def _diameter(geometry: Any, where: str) -> float:
    if not isinstance(geometry, Mapping) or not isinstance(geometry.get("outer"), list):
        raise InputError(f"{where}: 'geometry' must be a part object with an 'outer' loop")
    loops = [geometry["outer"], *(geometry.get("holes") or [])]
    if any(isinstance(v, list) and len(v) == 3 for lp in loops for v in lp):
        # SPEC 9: D takes the arcs' farthest points too; the part model knows how
        return parse_part(dict(geometry), where=where).diameter
    try:
        pts = np.array([v for lp in loops for v in lp], dtype=float).reshape(-1, 2)
    except (TypeError, ValueError):
        raise InputError(f"{where}: geometry vertices must be [x, y] numbers") from None
    if len(pts) < 3 or not np.isfinite(pts).all():
        raise InputError(f"{where}: geometry needs at least 3 finite vertices")
    d = pts[:, None, :] - pts[None, :, :]
    return float(np.sqrt((d**2).sum(-1)).max())


def _is_ranked(result: Mapping[str, Any], metric: str) -> bool:
    configs = result.get("configurations")
    if not isinstance(configs, list):
        return False
    return all(
        isinstance(c, Mapping)
        and isinstance(c.get("metrics"), Mapping)
        and isinstance(c["metrics"].get(metric), Mapping)
        for c in configs
    )


def part_configs(
    result: Mapping[str, Any], metric: str = "com", task: Any = None, mu: float = 0.0
) -> PartConfigs:
    """Arrays of one enumeration result with the values of ``metric``.

    A result whose configurations already carry ``metrics[metric]`` (``fixvise rank``
    output, or any ranked result) is used as it is; otherwise the metric is computed
    here (:func:`ranking.metrics.compute_metrics`; ``task`` is the task JSON for the task
    metric). Arrays are in the result's configuration order.
    """
    if metric not in METRICS:
        raise InputError(f"unknown metric {metric!r} (choose from {', '.join(METRICS)})")
    if not isinstance(result, Mapping):
        raise InputError(f"result: expected a JSON object, got {type(result).__name__}")
    name = result.get("part")
    if not isinstance(name, str) or not name:
        raise InputError("result: 'part' must be the part's name")
    where = f"result of part {name!r}"
    for k in ("kit", "geometry", "configurations"):
        if k not in result:
            raise InputError(f"{where}: missing {k!r}")
    kit = parse_kit(result["kit"], where=f"{where}: kit")
    eps = LENGTH_REL * _diameter(result["geometry"], where)
    values: np.ndarray | None = None
    if not _is_ranked(result, metric):
        cs, _ = contacts_from_result(result)
        wrenches = None if task is None else parse_task(task, cs.o, cs.rho)
        res = compute_metrics(cs, [metric], wrenches, mu)[metric]
        values = np.where(res.ok, res.value, np.inf) if len(cs) else np.zeros(0)
    configs = result["configurations"]
    n = len(configs)
    keys: list[str] = []
    arr = np.zeros((6, n))
    for q, cfg in enumerate(configs):
        w = f"{where}: configuration {q}"
        for k in ("key", "theta", "x", "y", "gap_x"):
            if k not in cfg:
                raise InputError(f"{w}: missing {k!r}")
        layout = parse_key(cfg["key"], where=w)
        keys.append(layout.key)
        theta, x, y, gap_x = (_num(cfg[k], f"{w}: {k}") for k in ("theta", "x", "y", "gap_x"))
        gap = v7_gap(gap_x, layout.width_left, kit.lx)
        if values is not None:
            m = float(values[q])
        else:
            value = cfg["metrics"][metric].get("value")
            m = math.inf if value is None else _num(value, f"{w}: metric {metric}")
        arr[:, q] = (theta, x, y, gap_x, gap, m)
    ids = [cfg.get("id") for cfg in configs]
    return PartConfigs(
        name,
        tuple(keys),
        theta=arr[0],
        x=arr[1],
        y=arr[2],
        gap_x=arr[3],
        gap=arr[4],
        metric=arr[5],
        eps=eps,
        kit=kit,
        ids=np.array(ids, dtype=np.int64) if all(isinstance(i, int) for i in ids) else None,
    )


def configs_from_arrays(
    name: str,
    kit: Kit,
    geometry: Mapping[str, Any],
    keys: Sequence[str],
    theta: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    gap_x: np.ndarray,
    gap: np.ndarray,
    metric: np.ndarray,
    ids: np.ndarray | None = None,
) -> PartConfigs:
    """:class:`PartConfigs` of arrays already in result order (key, then theta), as a
    store holds them: what :func:`part_configs` builds from a result's dicts."""
    where = f"configurations of part {name!r}"
    eps = LENGTH_REL * _diameter(geometry, where)
    canon = {k: parse_key(k, where=where).key for k in set(keys)}
    return PartConfigs(
        name,
        tuple(canon[k] for k in keys),
        theta=np.asarray(theta, dtype=float),
        x=np.asarray(x, dtype=float),
        y=np.asarray(y, dtype=float),
        gap_x=np.asarray(gap_x, dtype=float),
        gap=np.asarray(gap, dtype=float),
        metric=np.asarray(metric, dtype=float),
        eps=eps,
        kit=kit,
        ids=None if ids is None else np.asarray(ids, dtype=np.int64),
    )


# --------------------------------------------------------------------------- fixtures


@dataclass(frozen=True)
class Held:
    """How a fixture holds one part: its configuration (index in the result), pose, sigma."""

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
            "metric": _finite(self.metric),
        }


def _finite(v: float) -> float | None:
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
            "worst": _finite(worst),
            "parts": {h.part: h.to_dict() for h in held},
        }


def _held(pc: PartConfigs, q: int, m: int, kit: Kit) -> Held:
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


def key_fixtures(
    key: str,
    parts: Sequence[PartConfigs],
    kit: Kit,
    members: Sequence[tuple[int, int]] | None = None,
) -> list[Fixture]:
    """Every fixture of ``key``: one per maximal run of placements with equal choices.

    ``members``: the (part index, configuration index) pairs with this key, when the
    caller has grouped them already.
    """
    big_m = parse_key(key).placements(kit)
    if big_m is not None and big_m < 0:
        return []
    if members is None:
        members = [(pi, q) for pi, pc in enumerate(parts) for q, k in enumerate(pc.key) if k == key]
    # (part index, config index, lo, hi)
    entries: list[tuple[int, int, int, int]] = []
    for pi, q in members:
        pc = parts[pi]
        lo, hi = placement_range(float(pc.gap[q]), pc.eps, kit, big_m)
        if lo <= hi:
            entries.append((pi, q, int(lo), int(hi)))
    if not entries:
        return []
    cuts = sorted({e[2] for e in entries} | {e[3] + 1 for e in entries})
    runs: list[tuple[int, int, tuple[tuple[int, int], ...]]] = []
    for start, stop in pairwise(cuts):
        best: dict[int, int] = {}
        for pi, q, lo, hi in entries:
            if lo <= start <= hi:
                cur = best.get(pi)
                if cur is None or (parts[pi].metric[q], q) < (parts[pi].metric[cur], cur):
                    best[pi] = q
        choice = tuple(sorted(best.items()))
        if runs and runs[-1][1] == start - 1 and runs[-1][2] == choice:
            runs[-1] = (runs[-1][0], stop - 1, choice)
        elif choice:
            runs.append((start, stop - 1, choice))
    out = []
    for m, m_max, choice in runs:
        held = [_held(parts[pi], q, m, kit) for pi, q in choice]
        out.append(Fixture(key, m, m_max, tuple(held)))
    return out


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
            _held(parts[int(self.part[k])], int(self.config[k]), m, kit)
            for k in range(int(self.offsets[f]), int(self.offsets[f + 1]))
        ]
        return Fixture(self.keys[int(self.key[f])], m, int(self.m_max[f]), tuple(held))


def _ragged_take(offsets: np.ndarray, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
    idx, _ = _ragged_take(np.r_[g0, len(iv)].astype(np.int64), run0)
    h_part, h_q = c_part[idx], c_q[idx]
    h_met = _metrics_of(parts, h_part, h_q)
    worst = np.maximum.reduceat(h_met, f_off[:-1])
    # quality order: most parts, best worst case, key, m
    qo = np.lexsort((f_m, f_key, worst, -np.diff(f_off)))
    idx, off = _ragged_take(f_off, qo)
    return FixtureTable(keys, f_key[qo], f_m[qo], f_mmax[qo], worst[qo], off, h_part[idx], h_q[idx])


def _quality_order(f: Fixture) -> tuple[Any, ...]:
    return (-len(f.parts), f.worst, f.key, f.m)


# --------------------------------------------------------------------------- set cover


@dataclass(frozen=True)
class Cover:
    """A set cover of the columns of ``held`` by rows (fixtures).

    ``assign[p]`` is the chosen row that column ``p`` uses (its best chosen row by
    rank); ``worst`` the largest rank so used. ``optimal``: the count is proven minimal;
    ``quality_optimal``: ``worst`` is proven minimal among covers of that count.
    ``lower_bound`` is a proven lower bound on the minimal count.
    """

    chosen: tuple[int, ...]
    assign: tuple[int, ...]
    worst: float
    method: str
    optimal: bool
    quality_optimal: bool
    lower_bound: int
    seconds: float

    @property
    def count(self) -> int:
        return len(self.chosen)

    @property
    def status(self) -> str:
        if self.optimal:
            tie = "worst case optimal" if self.quality_optimal else "worst case not proven"
            return f"minimum {self.count} fixture(s), proven ({self.method}); {tie}"
        return (
            f"{self.count} fixture(s) by {self.method}, not proven minimal: "
            f"the minimum is at least {self.lower_bound}"
        )


def _assign(held: np.ndarray, rank: np.ndarray, chosen: Sequence[int]) -> tuple[list[int], float]:
    sub = np.where(held[list(chosen)], rank[list(chosen)], np.inf)
    best = sub.argmin(axis=0)
    assign = [int(chosen[b]) for b in best]
    worst = float(sub.min(axis=0).max()) if held.shape[1] else 0.0
    return assign, worst


def greedy_cover(held: np.ndarray, rank: np.ndarray) -> list[int]:
    """Greedy set cover: most new columns first, then the best worst rank among them."""
    _n_rows, n_cols = held.shape
    uncovered = np.ones(n_cols, dtype=bool)
    chosen: list[int] = []
    while uncovered.any():
        gain = (held & uncovered).sum(axis=1)
        top = int(gain.max())
        if top == 0:
            raise ValueError("some column is held by no row")
        cand = np.flatnonzero(gain == top)
        worst_new = np.where(held[cand] & uncovered, rank[cand], -np.inf).max(axis=1)
        pick = int(cand[np.argmin(worst_new)])
        chosen.append(pick)
        uncovered &= ~held[pick]
    return chosen


def _harmonic(n: int) -> float:
    return sum(1.0 / k for k in range(1, n + 1))


def _lp_bound(a: csr_matrix, n_rows: int) -> float:
    res = linprog(
        np.ones(n_rows), A_ub=-a, b_ub=-np.ones(a.shape[0]), bounds=(0, 1), method="highs"
    )
    return float(res.fun) if res.status == 0 else 0.0


def solve_cover(
    held: np.ndarray, rank: np.ndarray, time_limit: float = DEFAULT_TIME_LIMIT
) -> Cover:
    """Fewest rows covering every column, then the smallest worst rank (exact MILPs).

    ``held`` (F, P) bool: row ``f`` covers column ``p``; ``rank`` (F, P) quality of that
    pair, lower is better (only where held). Every column must be covered by some row.
    Stage 1 minimises the count (no MILP when the greedy cover is one row: nothing is
    fewer); stage 2 fixes the count and minimises the largest rank
    each column gets from its best chosen row (bottleneck MILP with assignment
    variables). ``time_limit`` (seconds) is shared by both; ``time_limit <= 0`` skips
    the MILPs (greedy only). Without a proof the result is the better of the MILP's
    incumbent and the greedy cover, with the best lower bound known (MILP dual bound,
    LP relaxation, and greedy count / H(largest row)).
    """
    t0 = time.monotonic()
    held = np.asarray(held, dtype=bool)
    rank = np.asarray(rank, dtype=float)
    n_rows, n_cols = held.shape
    if n_cols == 0:
        return Cover((), (), 0.0, "trivial", True, True, 0, 0.0)
    if not held.any(axis=0).all():
        raise ValueError("some column is held by no row")
    greedy = greedy_cover(held, rank)
    a = csr_matrix(held.T.astype(float))
    best: list[int] = greedy
    method, optimal, bound = "greedy", False, 1
    if len(greedy) == 1:  # one row covers everything: nothing beats it
        optimal = True
    elif time_limit > 0:
        res = milp(
            np.ones(n_rows),
            constraints=LinearConstraint(a, lb=np.ones(n_cols), ub=np.inf),
            integrality=np.ones(n_rows),
            bounds=Bounds(0, 1),
            options={"time_limit": max(time_limit, 0.01), "disp": False},
        )
        if res.x is not None:
            cand = [int(f) for f in np.flatnonzero(res.x > 0.5)]
            if len(cand) <= len(best) and held[cand].any(axis=0).all():
                best, method = cand, "MILP (HiGHS)"
        if res.status == 0:
            optimal, bound = True, len(best)
        else:
            dual = getattr(res, "mip_dual_bound", None)
            if dual is not None and math.isfinite(dual):
                bound = max(bound, math.ceil(dual - 1e-6))
            method += " (time limit)" if method != "greedy" else ""
    if not optimal:
        bound = max(bound, math.ceil(_lp_bound(a, n_rows) - 1e-6))
        bound = max(bound, math.ceil(len(greedy) / _harmonic(int(held.sum(axis=1).max())) - 1e-9))
        if bound >= len(best):
            optimal, bound = True, len(best)
    k = len(best)
    quality_optimal = False
    remaining = time_limit - (time.monotonic() - t0)
    if optimal and remaining > 0:
        stage2 = _bottleneck(held, rank, k, remaining)
        if stage2 is not None:
            best, quality_optimal = stage2
    assign, worst = _assign(held, rank, best)
    used = sorted(set(assign))  # a row no column uses can only be a tie; drop it
    if len(used) < len(best):  # pragma: no cover - impossible at the minimum count
        best = used
    return Cover(
        tuple(sorted(best)),
        tuple(assign),
        worst,
        method,
        optimal,
        quality_optimal and optimal,
        bound,
        time.monotonic() - t0,
    )


def _bottleneck(
    held: np.ndarray, rank: np.ndarray, k: int, time_limit: float, closed_form: bool = True
) -> tuple[list[int], bool] | None:
    """Rows (exactly ``k``) minimising the largest rank each column gets; None if no answer.

    Variables: x_f (row chosen), y_e (pair e = (f, p) used), z. Constraints: sum x = k;
    each column uses one pair; y_e <= x_f; rank_e y_e <= z. Minimise z.
    ``k = 1`` with a full row needs no MILP (``closed_form=False`` forces it, for
    tests).
    """
    n_rows, n_cols = held.shape
    if k == 1 and closed_form:
        # One row holds every column: its bottleneck is its own worst rank, so the
        # optimum is the full row with the smallest worst rank, which is what the
        # MILP proves optimal (and the MILP, with a variable for every held pair,
        # takes seconds on a family with a thousand distinct fixtures). Among tied
        # rows the first one is taken: rows come in the family's fixture order.
        full = np.flatnonzero(held.all(axis=1))
        if len(full):
            worst = rank[full].max(axis=1)
            return [int(full[int(np.argmin(worst))])], True
    pf, pp = np.nonzero(held)
    n_pairs = len(pf)
    n_var = n_rows + n_pairs + 1
    iz = n_var - 1
    ranks = rank[pf, pp]
    ye = n_rows + np.arange(n_pairs)  # variable index of y_e
    # row 0: sum x = k; rows 1..P: each column uses one pair;
    # then y_e - x_f <= 0 and rank_e y_e - z <= 0 for every pair
    link = 1 + n_cols + np.arange(n_pairs)
    bott = 1 + n_cols + n_pairs + np.arange(n_pairs)
    rows = np.concatenate([np.zeros(n_rows), 1 + pp, link, link, bott, bott])
    cols = np.concatenate([np.arange(n_rows), ye, ye, pf, ye, np.full(n_pairs, iz)])
    vals = np.concatenate(
        [
            np.ones(n_rows),
            np.ones(n_pairs),
            np.ones(n_pairs),
            -np.ones(n_pairs),
            ranks,
            -np.ones(n_pairs),
        ]
    )
    r = 1 + n_cols + 2 * n_pairs
    lb = np.concatenate([[k], np.ones(n_cols), np.full(2 * n_pairs, -np.inf)])
    ub = np.concatenate([[k], np.ones(n_cols), np.zeros(2 * n_pairs)])
    a = coo_matrix((vals, (rows, cols)), shape=(r, n_var)).tocsr()
    c = np.zeros(n_var)
    c[iz] = 1.0
    integrality = np.ones(n_var)
    integrality[iz] = 0
    upper = np.ones(n_var)
    upper[iz] = np.inf
    res = milp(
        c,
        constraints=LinearConstraint(a, lb=lb, ub=ub),
        integrality=integrality,
        bounds=Bounds(np.zeros(n_var), upper),
        options={"time_limit": max(time_limit, 0.01), "disp": False},
    )
    if res.x is None:
        return None
    chosen = [int(f) for f in np.flatnonzero(res.x[:n_rows] > 0.5)]
    if len(chosen) != k or not held[chosen].any(axis=0).all():
        return None
    return chosen, res.status == 0


# --------------------------------------------------------------------------- ordering


@dataclass(frozen=True)
class Order:
    order: tuple[int, ...]
    moves: int  # total SPEC 6 peg moves between consecutive fixtures
    exact: bool

    @property
    def method(self) -> str:
        return "exact" if self.exact else "heuristic (nearest neighbour + 2-opt)"


def order_by_moves(
    keys: Sequence[str],
    shifts: Sequence[int] | None = None,
    exact_limit: int = EXACT_ORDER_LIMIT,
    brute_limit: int = 8,
) -> Order:
    """An order of fixtures minimising the peg moves between consecutive ones (open path).

    ``keys`` the fixtures' layout keys; ``shifts`` their placements ``m``: among orders
    with equally few peg moves, the smallest total placement change ``|m - m'|`` wins
    (two placements of one key need no peg moves in key frames, SPEC 6, but the patterns
    shift on the plates). Up to ``brute_limit`` fixtures every permutation is tried,
    first in the given order (so ties keep it); up to ``exact_limit`` a Held-Karp
    dynamic programme is exact; beyond, nearest neighbour from every start improved by
    2-opt (heuristic; ``Order.exact`` is then False).
    """
    n = len(keys)
    m = list(shifts) if shifts is not None else [0] * n
    moves = np.array([[peg_move_count(a, b) for b in keys] for a in keys], dtype=np.int64)
    big = 1 + 2 * (max(m, default=0) - min(m, default=0)) * max(n, 1)
    cost = moves * big + np.abs(np.subtract.outer(np.array(m), np.array(m)))
    if n <= 1:
        return Order(tuple(range(n)), 0, True)

    def length(seq: Sequence[int]) -> int:
        return int(sum(cost[a, b] for a, b in pairwise(seq)))

    def total(seq: Sequence[int]) -> int:
        return int(sum(moves[a, b] for a, b in pairwise(seq)))

    if n <= brute_limit:
        best = min(permutations(range(n)), key=length)
        return Order(tuple(best), total(best), True)
    if n <= exact_limit:
        cl = cost.tolist()
        full = (1 << n) - 1
        inf = 1 << 62
        dp = [[inf] * n for _ in range(1 << n)]
        for v in range(n):
            dp[1 << v][v] = 0
        for mask in range(1, 1 << n):
            row = dp[mask]
            for v in range(n):
                if row[v] >= inf:
                    continue
                for w in range(n):
                    if not mask >> w & 1:
                        nm = mask | (1 << w)
                        c = row[v] + cl[v][w]
                        if c < dp[nm][w]:
                            dp[nm][w] = c
        last = min(range(n), key=lambda v: dp[full][v])
        seq = [last]
        mask = full
        while mask != (1 << last):
            prev_mask = mask & ~(1 << last)
            prev = next(
                v
                for v in range(n)
                if prev_mask >> v & 1 and dp[prev_mask][v] + cl[v][last] == dp[mask][last]
            )
            seq.append(prev)
            mask, last = prev_mask, prev
        seq.reverse()
        return Order(tuple(seq), total(seq), True)
    best_seq: list[int] | None = None
    for start in range(n):
        seq = [start]
        left = set(range(n)) - {start}
        while left:
            nxt = min(left, key=lambda w: (cost[seq[-1], w], w))
            seq.append(nxt)
            left.remove(nxt)
        improved = True
        while improved:
            improved = False
            for i in range(1, n - 1):
                for j in range(i + 1, n):
                    cand = seq[:i] + seq[i : j + 1][::-1] + seq[j + 1 :]
                    if length(cand) < length(seq):
                        seq, improved = cand, True
        if best_seq is None or length(seq) < length(best_seq):
            best_seq = seq
    assert best_seq is not None
    return Order(tuple(best_seq), total(best_seq), False)


# --------------------------------------------------------------------------- the family


@dataclass(frozen=True)
class Move:
    """What the operator does before running the parts of ``target``."""

    step: int
    source: Fixture | None
    target: Fixture
    remove: tuple[Peg, ...]
    insert: tuple[Peg, ...]
    parts: tuple[str, ...]

    @property
    def count(self) -> int:
        return len(self.remove) + len(self.insert)

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "from": None if self.source is None else {"key": self.source.key, "m": self.source.m},
            "to": {"key": self.target.key, "m": self.target.m},
            "remove": [p.to_dict() for p in self.remove],
            "insert": [p.to_dict() for p in self.insert],
            "pegs_moved": self.count,
            "parts": list(self.parts),
        }

    def heading(self, kit: Kit | None = None) -> str:
        """``2. change from A to B``; with ``kit``, fixtures by their short ids."""
        from ranking.ids import fixture_id

        def name(f: Fixture) -> str:
            return f"{f.key} m={f.m}" if kit is None else f"{fixture_id(kit, f.key)} (m={f.m})"

        head = "set up" if self.source is None else f"change from {name(self.source)}"
        return f"{self.step}. {head} to {name(self.target)}"

    def actions(self, kit: Kit | None = None) -> list[str]:
        """What the operator does, one action each; with ``kit``, pegs by hole position."""

        def peg(p: Peg) -> str:
            return str(p) if kit is None else p.describe(kit)

        acts = [f"remove {peg(p)}" for p in self.remove]
        acts += [f"insert {peg(p)}" for p in self.insert]
        if self.source is not None and not acts:
            acts = ["no peg moves"]
            if self.source.m != self.target.m:
                acts.append(f"re-place the patterns: m {self.source.m} -> {self.target.m}")
        return acts

    def text(self, kit: Kit | None = None) -> str:
        """The step as one line; with ``kit``, fixtures by short id and pegs by position."""
        return (
            f"{self.heading(kit)}: "
            + "; ".join(self.actions(kit))
            + f"; then run {', '.join(self.parts)}"
        )


@dataclass(frozen=True)
class Plan:
    """A minimum changeover plan: fixtures in operator order, moves, unfixturable parts."""

    fixtures: tuple[Fixture, ...]
    assignment: Mapping[str, int]  # part -> index into fixtures
    moves: tuple[Move, ...]
    unfixturable: tuple[tuple[str, str], ...]
    cover: Cover
    order: Order

    def parts_of(self, k: int) -> list[str]:
        return [p for p, f in self.assignment.items() if f == k]

    def worst(self) -> float:
        vals = [self.fixtures[f].held(p).metric for p, f in self.assignment.items()]  # type: ignore[union-attr]
        return max(vals, default=math.inf)

    def to_dict(self) -> dict[str, Any]:
        """``{"fixtures", "moves", "unfixturable"}``; each fixture lists the parts it runs."""
        return {
            "fixtures": [f.to_dict(self.parts_of(k)) for k, f in enumerate(self.fixtures)],
            "moves": [m.to_dict() for m in self.moves],
            "unfixturable": [{"part": p, "reason": r} for p, r in self.unfixturable],
        }


@dataclass(frozen=True)
class Family:
    """A part family planned with one kit and one metric (SPEC 6)."""

    parts: tuple[PartConfigs, ...]
    kit: Kit
    metric: str = "com"
    counts: Mapping[str, int] = field(default_factory=dict)

    @cached_property
    def table(self) -> FixtureTable:
        """Every fixture as flat arrays (:func:`fixture_table`), in quality order."""
        return fixture_table(self.parts, self.kit)

    @cached_property
    def fixtures(self) -> tuple[Fixture, ...]:
        """Every fixture that holds at least one part: most parts, then best, first."""
        t = self.table
        return tuple(t.fixture(f, self.parts, self.kit) for f in range(len(t)))

    def _fixtures_at(self, rows: Iterable[int]) -> list[Fixture]:
        if "fixtures" in self.__dict__:  # already built: no second copy
            return [self.fixtures[f] for f in rows]
        return [self.table.fixture(int(f), self.parts, self.kit) for f in rows]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(pc.name for pc in self.parts)

    def shared(self) -> list[Fixture]:
        """The fixtures holding every part of the family, best worst-case first."""
        return self._fixtures_at(np.flatnonzero(self.table.n_parts == len(self.parts)))

    def unfixturable(self) -> list[tuple[str, str]]:
        """Parts no fixture holds, with the reason."""
        held = {self.parts[int(p)].name for p in np.unique(self.table.part)}
        out = []
        for pc in self.parts:
            if pc.name in held:
                continue
            if len(pc) == 0:
                reason = "no valid configuration with this kit (zero fixtures)"
            else:
                fits = [parse_key(k).placements(self.kit) for k in set(pc.key)]
                if all(f is not None and f < 0 for f in fits):
                    reason = (
                        f"{len(pc)} configuration(s), but every layout is wider than the plates"
                    )
                else:
                    hi = "inf" if math.isinf(self.kit.sigma_max) else f"{self.kit.sigma_max:g}"
                    reason = (
                        f"{len(pc)} configuration(s), but none has a jaw separation in "
                        f"[{self.kit.sigma_min:g}, {hi}] at any placement"
                    )
            out.append((pc.name, reason))
        return out

    def plan(self, time_limit: float = DEFAULT_TIME_LIMIT) -> Plan:
        """The minimum changeover plan (see :func:`solve_cover` and :func:`order_by_moves`)."""
        bad = self.unfixturable()
        bad_names = {p for p, _ in bad}
        names = [n for n in self.names if n not in bad_names]
        t = self.table
        rows = _distinct_rows(t, self.parts)
        col = {n: c for c, n in enumerate(names)}
        part_col = np.array([col.get(pc.name, -1) for pc in self.parts], dtype=np.int64)
        held = np.zeros((len(rows), len(names)), dtype=bool)
        values = np.full((len(rows), len(names)), np.inf)
        idx, off = _ragged_take(t.offsets, rows)
        r_of = np.repeat(np.arange(len(rows)), np.diff(off))
        c_of = part_col[t.part[idx]]
        ok = c_of >= 0
        held[r_of[ok], c_of[ok]] = True
        values[r_of[ok], c_of[ok]] = _metrics_of(self.parts, t.part, t.config)[idx][ok]
        rank = _dense_rank(values, held)
        cover = solve_cover(held, rank, time_limit)
        chosen = sorted(
            cover.chosen,
            key=lambda f: (t.worst[rows[f]], t.keys[t.key[rows[f]]], t.m[rows[f]]),
        )
        picked = dict(zip(chosen, self._fixtures_at(rows[chosen]), strict=True))
        order = order_by_moves([picked[f].key for f in chosen], [picked[f].m for f in chosen])
        fixtures = tuple(picked[chosen[k]] for k in order.order)
        index = {chosen[k]: pos for pos, k in enumerate(order.order)}
        assignment = {n: index[cover.assign[p]] for p, n in enumerate(names)}
        moves = []
        for pos, f in enumerate(fixtures):
            prev = fixtures[pos - 1] if pos else None
            remove: tuple[Peg, ...] = ()
            if prev is None:
                insert = tuple(sorted(parse_key(f.key).pegs))
            else:
                remove, insert = peg_moves(prev.key, f.key)
            run = tuple(n for n in names if assignment[n] == pos)
            moves.append(Move(pos + 1, prev, f, remove, insert, run))
        return Plan(fixtures, assignment, tuple(moves), tuple(bad), cover, order)

    def to_json(self, time_limit: float = DEFAULT_TIME_LIMIT) -> dict[str, Any]:
        """The family document ``{"shared": [...], "plan": {...}}`` of the CLI's ``--json``."""
        return {
            "shared": [f.to_dict() for f in self.shared()],
            "plan": self.plan(time_limit).to_dict(),
        }

    def fixture_document(self, f: Fixture, only: Iterable[str] | None = None) -> dict[str, Any]:
        """:meth:`Fixture.to_dict` with ``m_max``, the ``fixture_id`` and each part's
        store ``configuration_id`` (None for arrays without row ids)."""
        from ranking.ids import fixture_id

        d = f.to_dict(only)
        d["m_max"] = f.m_max
        d["fixture_id"] = fixture_id(self.kit, f.key)
        index = {pc.name: pc for pc in self.parts}
        for h in f.parts:
            if h.part in d["parts"]:
                d["parts"][h.part]["configuration_id"] = index[h.part].id_of(h.config)
        return d

    def document(self, time_limit: float = DEFAULT_TIME_LIMIT) -> dict[str, Any]:
        """What a store keeps of a planned family and the API serves as it is:
        :meth:`to_json` with :meth:`fixture_document` fixtures, and the plan's cover
        ``status``, ``worst`` metric and total ``peg_moves``."""
        plan = self.plan(time_limit)
        body = plan.to_dict()
        body["fixtures"] = [
            self.fixture_document(f, plan.parts_of(k)) for k, f in enumerate(plan.fixtures)
        ]
        body["status"] = plan.cover.status
        body["worst"] = _finite(plan.worst())
        body["peg_moves"] = plan.order.moves
        return {
            "format": DOCUMENT_FORMAT,
            "metric": self.metric,
            "shared": [self.fixture_document(f) for f in self.shared()],
            "plan": body,
        }

    # ---- DataFrames: one row per part and fixture --------------------------------------

    def fixtures_frame(self) -> pd.DataFrame:
        """Every fixture holding at least one part (row per fixture and part)."""
        return fixtures_frame(self.fixtures)

    def shared_frame(self) -> pd.DataFrame:
        """The shared fixtures, best first (row per fixture and part)."""
        return fixtures_frame(self.shared())

    def plan_frame(self, time_limit: float = DEFAULT_TIME_LIMIT) -> pd.DataFrame:
        """The plan: row per part, with its fixture (``step``: operator order, 1 first)."""
        return plan_frame(self.plan(time_limit))

    def unfixturable_frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.unfixturable(), columns=["part", "reason"])


def _metrics_of(parts: Sequence[PartConfigs], part: np.ndarray, config: np.ndarray) -> np.ndarray:
    """(H,) the metric of each (part index, configuration index) pair."""
    start = np.zeros(len(parts), dtype=np.int64)
    np.cumsum([len(pc) for pc in parts[:-1]], out=start[1:])
    metric = np.concatenate([np.asarray(pc.metric, dtype=float) for pc in parts] or [np.zeros(0)])
    return metric[start[part] + config]


def _distinct_rows(t: FixtureTable, parts: Sequence[PartConfigs]) -> np.ndarray:
    """Rows of the table, one per distinct (held parts, their metrics): the first of
    each in quality order (the set cover needs no more)."""
    metric = _metrics_of(parts, t.part, t.config)
    seen: set[bytes] = set()
    out = []
    for f in range(len(t)):
        a, b = int(t.offsets[f]), int(t.offsets[f + 1])
        sig = t.part[a:b].tobytes() + metric[a:b].tobytes()
        if sig not in seen:
            seen.add(sig)
            out.append(f)
    return np.array(out, dtype=np.int64)


def _dense_rank(values: np.ndarray, held: np.ndarray) -> np.ndarray:
    """Ranks 0, 1, ... of the distinct held values (inf last); the bottleneck needs order only."""
    vals = values[held]
    uniq = np.unique(vals)
    rank = np.zeros(values.shape)
    rank[held] = np.searchsorted(uniq, vals).astype(float)
    return rank


FRAME_COLUMNS = [
    "fixture",
    "key",
    "m",
    "m_max",
    "worst",
    "n_parts",
    "part",
    "config",
    "theta",
    "x",
    "y",
    "gap_x",
    "gap",
    "sigma",
    "metric",
]


def fixtures_frame(fixtures: Sequence[Fixture]) -> pd.DataFrame:
    """Row per fixture and part (``fixture``: position in ``fixtures``; inf = unranked)."""
    rows = [
        {
            "fixture": k,
            "key": f.key,
            "m": f.m,
            "m_max": f.m_max,
            "worst": f.worst,
            "n_parts": len(f.parts),
            "part": h.part,
            "config": h.config,
            "theta": h.theta,
            "x": h.x,
            "y": h.y,
            "gap_x": h.gap_x,
            "gap": h.gap,
            "sigma": h.sigma,
            "metric": h.metric,
        }
        for k, f in enumerate(fixtures)
        for h in f.parts
    ]
    return pd.DataFrame(rows, columns=FRAME_COLUMNS)


def plan_frame(plan: Plan) -> pd.DataFrame:
    """Row per fixturable part: ``step`` (operator order) and its fixture, pose, sigma."""
    rows = []
    for k, f in enumerate(plan.fixtures):
        for name in plan.parts_of(k):
            h = f.held(name)
            assert h is not None
            rows.append(
                {
                    "step": k + 1,
                    "key": f.key,
                    "m": f.m,
                    "m_max": f.m_max,
                    "worst": f.to_dict(plan.parts_of(k))["worst"],
                    "part": name,
                    "config": h.config,
                    "theta": h.theta,
                    "x": h.x,
                    "y": h.y,
                    "gap_x": h.gap_x,
                    "sigma": h.sigma,
                    "metric": h.metric,
                    "pegs_moved_before": plan.moves[k].count if k else 0,
                }
            )
    cols = ["step", "key", "m", "m_max", "worst", "part", "config", "theta", "x", "y"]
    cols += ["gap_x", "sigma", "metric", "pegs_moved_before"]
    return pd.DataFrame(rows, columns=cols)


def moves_frame(plan: Plan) -> pd.DataFrame:
    """Row per peg action of the plan: step, action (insert/remove), jaw, i, j, radius."""
    rows = [
        {
            "step": mv.step,
            "to_key": mv.target.key,
            "to_m": mv.target.m,
            "action": act,
            **p.to_dict(),
        }
        for mv in plan.moves
        for act, pegs in (("remove", mv.remove), ("insert", mv.insert))
        for p in pegs
    ]
    return pd.DataFrame(
        rows, columns=["step", "to_key", "to_m", "action", "jaw", "i", "j", "radius"]
    )


def family_from_results(
    results: Sequence[Mapping[str, Any]],
    metric: str = "com",
    task: Any = None,
    mu: float = 0.0,
    kit: Kit | None = None,
) -> Family:
    """A :class:`Family` from enumeration results (ranked or not) of one kit.

    Every result must carry the same kit (``kit``, when given, too) and part names
    must be distinct; otherwise :class:`InputError`.
    """
    if not results:
        raise InputError("a family needs at least one part")
    return family_from_configs([part_configs(r, metric, task, mu) for r in results], metric, kit)


def family_from_configs(
    parts: Sequence[PartConfigs], metric: str = "com", kit: Kit | None = None
) -> Family:
    """A :class:`Family` from members' arrays (:func:`part_configs` or
    :func:`configs_from_arrays`); the same checks as :func:`family_from_results`."""
    if not parts:
        raise InputError("a family needs at least one part")
    parts = tuple(parts)
    kits = {pc.kit for pc in parts}
    if kit is not None:
        kits.add(kit)
    if len(kits) != 1:
        raise InputError("the results of a family must all be planned with one kit")
    names = [pc.name for pc in parts]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"part names must be distinct in a family: {', '.join(dup)}")
    return Family(parts, kits.pop(), metric)


def shared_fixtures(
    results: Sequence[Mapping[str, Any]], metric: str = "com", task: Any = None
) -> pd.DataFrame:
    """Fixtures holding every part, best worst case first (row per fixture and part)."""
    return family_from_results(results, metric, task).shared_frame()


def changeover_plan(
    results: Sequence[Mapping[str, Any]],
    metric: str = "com",
    task: Any = None,
    time_limit: float = DEFAULT_TIME_LIMIT,
) -> pd.DataFrame:
    """The minimum changeover plan (row per part; see :meth:`Family.plan`)."""
    return family_from_results(results, metric, task).plan_frame(time_limit)


def unfixturable_parts(results: Sequence[Mapping[str, Any]]) -> pd.DataFrame:
    """Parts that no fixture of the kit holds, with the reason (columns part, reason)."""
    return family_from_results(results).unfixturable_frame()
