"""The family and its minimum changeover plan: the cover, the order, the peg moves."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd

from enumerator.layout import Peg, parse_key, peg_moves
from enumerator.model import Kit
from fixvise.errors import InputError
from ranking.family.cover import Cover, solve_cover
from ranking.family.frames import fixtures_frame, plan_frame
from ranking.family.members import PartConfigs, metrics_of
from ranking.family.order import Order, order_by_moves
from ranking.family.table import Fixture, FixtureTable, finite, fixture_table, ragged_take
from ranking.options import DEFAULT_TIME_LIMIT
from ranking.registry import PRIMARY

DOCUMENT_FORMAT = 2  # of Family.document; a stored plan of another format is planned again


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
    metric: str = PRIMARY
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
        idx, off = ragged_take(t.offsets, rows)
        r_of = np.repeat(np.arange(len(rows)), np.diff(off))
        c_of = part_col[t.part[idx]]
        ok = c_of >= 0
        held[r_of[ok], c_of[ok]] = True
        values[r_of[ok], c_of[ok]] = metrics_of(self.parts, t.part, t.config)[idx][ok]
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
        body["worst"] = finite(plan.worst())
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


def _distinct_rows(t: FixtureTable, parts: Sequence[PartConfigs]) -> np.ndarray:
    """Rows of the table, one per distinct (held parts, their metrics): the first of
    each in quality order (the set cover needs no more)."""
    metric = metrics_of(parts, t.part, t.config)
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


def family_from_configs(
    parts: Sequence[PartConfigs], metric: str = PRIMARY, kit: Kit | None = None
) -> Family:
    """A :class:`Family` from members' arrays (:func:`part_configs`).

    Every member must carry the same kit (``kit``, when given, too) and part names
    must be distinct; otherwise :class:`InputError`."""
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
