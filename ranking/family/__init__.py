"""Shared fixtures across a part family and a minimum changeover plan (SPEC 6).

Pure: each member's part, kit and configurations (the columnar
:class:`~enumerator.keys.Canonical`, :func:`part_configs`) in, frozen dataclasses,
JSON-ready dictionaries and pandas DataFrames out. Nothing here reads a store, a file
or a SPEC 8 dictionary (result files: :mod:`fixvise.members`).

By concern: :mod:`~ranking.family.members` (each part's configurations as arrays),
:mod:`~ranking.family.table` (every fixture of a family as flat arrays),
:mod:`~ranking.family.cover` (the exact set cover), :mod:`~ranking.family.order` (the
peg-move order), :mod:`~ranking.family.plan` (the family and its plan) and
:mod:`~ranking.family.frames` (DataFrames). Keys, placements and peg moves are
:mod:`enumerator.layout`'s.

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
interval starts or ends. A family's fixtures are one :class:`Fixture` per maximal
run ``m .. m_max`` of placements with the same configuration for every part (runs that
hold nothing are dropped): every placement of the run holds the same parts with the same
poses and metrics, only ``sigma`` differs. ``Fixture.m`` is the *smallest* placement of
its run (the widest jaw separation); ``m_max`` the largest. No placement outside the runs
holds any part, so this is exact on bounded and unbounded plates alike.
:func:`fixture_table` computes these runs for every key of a family at once, as flat
arrays (:class:`Fixture` objects are built only for what is returned); the tests state
the runs key by key with a plain loop and compare.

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

from ranking.family.cover import Cover, greedy_cover, solve_cover
from ranking.family.frames import fixtures_frame, moves_frame, plan_frame
from ranking.family.members import LENGTH_REL, PartConfigs, metric_values, part_configs
from ranking.family.order import EXACT_ORDER_LIMIT, Order, order_by_moves
from ranking.family.plan import (
    DOCUMENT_FORMAT,
    Family,
    Move,
    Plan,
    family_from_configs,
)
from ranking.family.table import Fixture, FixtureTable, Held, fixture_table

__all__ = [
    "DOCUMENT_FORMAT",
    "EXACT_ORDER_LIMIT",
    "LENGTH_REL",
    "Cover",
    "Family",
    "Fixture",
    "FixtureTable",
    "Held",
    "Move",
    "Order",
    "PartConfigs",
    "Plan",
    "family_from_configs",
    "fixture_table",
    "fixtures_frame",
    "greedy_cover",
    "metric_values",
    "moves_frame",
    "order_by_moves",
    "part_configs",
    "plan_frame",
    "solve_cover",
]
