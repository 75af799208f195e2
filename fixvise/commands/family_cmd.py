"""``fixvise family``: shared fixtures and a minimum changeover plan for a part family.

``fixvise family shared`` lists the fixtures (a layout key with one placement, SPEC 6)
that hold every part, best worst case first; ``fixvise family plan`` gives the fewest
fixtures that hold every fixturable part, the order that moves the fewest pegs, and the
parts no fixture holds. Both enumerate each part with the kit (or read its enumeration
result), compute the chosen metric and hand the results to :mod:`ranking.family`.
With ``--json`` both print the same document ``{"shared": [...], "plan": {...}}``.

Stored parts: ``--db [URL] --family NAME`` plans the family's members from the store,
each member's current revision with ``--kit`` (default: the family's kit, else the only
kit its members were planned with). Members without a completed run with that kit are
listed as unfixturable ("not planned with this kit"), and so no fixture holds all parts.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from fixvise.commands.options import add_db_option, add_enumerator_option
from ranking.options import DEFAULT_TIME_LIMIT
from ranking.registry import BY_NAME, METRICS, PRIMARY, TASK_METRICS

# The store, the enumerator and the solvers are imported where they are used, so
# that ``--help`` answers at once.
if TYPE_CHECKING:
    from enumerator.model import Kit, Part
    from ranking.family import Family, Fixture, Plan

EXAMPLES = """examples:
  fixvise family shared --kit kit.json bracket-41.json bracket-47.json
  fixvise family shared --kit kit.json a.json b.json --metric ball --json
  fixvise family plan --kit kit.json a.json b.json c.json
  fixvise family plan --kit kit.json a.result.json b.result.json --json
  fixvise family plan --db --family brackets --kit kit.json     # stored parts

PART.json is a part (SPEC 8), or an enumeration result of that part with this kit
(fixvise enumerate --out), which is then not enumerated again.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "family",
        help="shared fixtures and a minimum changeover plan for a part family (SPEC 6)",
        description="Plan a family of parts with one kit: the fixtures that hold every "
        "part, and the fewest fixtures that hold them all, in the order that moves the "
        "fewest pegs.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    fam = p.add_subparsers(dest="family_command", metavar="QUERY", required=True)
    for name, helptext, func in (
        ("shared", "fixtures that hold every part, best worst case first", run_shared),
        ("plan", "fewest fixtures for all parts, peg moves, unfixturable parts", run_plan),
    ):
        q = fam.add_parser(
            name,
            help=helptext,
            description=helptext,
            epilog=EXAMPLES,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        add_family_arguments(q)
        q.add_argument("--top", type=int, default=10, metavar="N", help="table rows (default 10)")
        q.add_argument("--json", action="store_true", help="print the JSON document")
        q.add_argument(
            "--table",
            metavar="FILE.csv|.xlsx",
            help="also write the tables: shared fixtures (shared), or the plan, peg moves and "
            "unfixturable parts (plan; CSV: FILE plus FILE's stem.moves.csv, .unfixturable.csv)",
        )
        q.set_defaults(func=func)


def add_family_arguments(q: argparse.ArgumentParser) -> None:
    """The family's source and metric options (``fixvise family``, ``fixvise sheet``)."""
    q.add_argument("parts", nargs="*", metavar="PART.json", help="parts or results")
    q.add_argument(
        "--kit",
        metavar="KIT.json",
        help="fixture kit (SPEC 8); with --db also a stored kit id (default: the "
        "family's kit, else the only kit its members were planned with)",
    )
    add_db_option(q, "plan the stored parts of --family", optional=True)
    q.add_argument("--family", metavar="NAME", help="with --db: the stored family")
    q.add_argument(
        "--metric",
        choices=list(METRICS),
        default=PRIMARY,
        help=f"quality metric, lower is better (default {PRIMARY})",
    )
    q.add_argument("--task", metavar="T.json", help="task wrenches for --metric task (part frame)")
    add_enumerator_option(q)
    q.add_argument(
        "--time-limit",
        type=float,
        default=DEFAULT_TIME_LIMIT,
        metavar="S",
        help=f"seconds for the exact set cover (default {DEFAULT_TIME_LIMIT:g}); "
        "then a greedy plan with its bound",
    )


# --------------------------------------------------------------------------- inputs


def load_inputs(paths: Sequence[str], kit: Kit) -> list[Part | dict[str, Any]]:
    """Parse every input before computing anything (SPEC 7): parts or results."""
    from enumerator.model import Part, parse_kit, parse_part
    from fixvise.errors import InputError
    from formats.jsonfile import load_json

    out: list[Part | dict[str, Any]] = []
    for path in paths:
        data = load_json(path, "part")
        if isinstance(data, dict) and "configurations" in data:
            where = f"result file {path!r}"
            if parse_kit(data.get("kit"), where=f"{where}: kit") != kit:
                raise InputError(f"{where} was planned with another kit than --kit")
            out.append(data)
        else:
            out.append(parse_part(data, where=f"part file {path!r}"))
    names = [x.name if isinstance(x, Part) else x.get("part") for x in out]
    dup = sorted({str(n) for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"part names must be distinct in a family: {', '.join(dup)}")
    return out


NOT_PLANNED = "not planned with this kit"


@dataclass(frozen=True)
class Planned:
    """A family and the members that have no stored result to plan (``--db`` only)."""

    family: Family
    unplanned: tuple[str, ...] = ()
    results: tuple[dict[str, Any], ...] = ()  # the members' results, in family order

    @property
    def n_parts(self) -> int:
        return len(self.family.parts) + len(self.unplanned)

    @property
    def metric(self) -> str:
        return self.family.metric

    @property
    def fixtures(self) -> tuple[Fixture, ...]:
        return self.family.fixtures

    def shared(self) -> list[Fixture]:
        """Fixtures that hold every part; none while a member is not planned."""
        return [] if self.unplanned else self.family.shared()

    def unfixturable(self) -> list[tuple[str, str]]:
        return [*self.family.unfixturable(), *((n, NOT_PLANNED) for n in self.unplanned)]

    def plan(self, time_limit: float) -> Plan:
        plan = self.family.plan(time_limit)
        extra = tuple((n, NOT_PLANNED) for n in self.unplanned)
        return replace(plan, unfixturable=plan.unfixturable + extra) if extra else plan


def check_mode(args: argparse.Namespace) -> None:
    """Exactly one source: PART.json files with --kit, or --db with --family."""
    from fixvise.errors import InputError

    if args.parts and args.db is not None:
        raise InputError("give PART.json files or --db (with --family), not both")
    if not args.parts and args.db is None:
        raise InputError("give PART.json files (with --kit), or --db with --family")
    if args.db is None:
        if args.family is not None:
            raise InputError("--family needs --db")
        if args.kit is None:
            raise InputError("--kit KIT.json is required")
    elif not args.family:
        raise InputError("--db needs --family NAME")


def family_kit(s: Any, name: str, kit: str | None) -> tuple[Any, int]:
    """A stored family's row and the kit id to read it with: ``kit`` (a kit JSON path or
    stored id), else the family's, else the only one its members were planned with."""
    from sqlalchemy import select

    from db.models import FamilyRow
    from db.reads import family_members
    from fixvise.commands.db_cmd import _resolve_kit
    from fixvise.errors import StoreError

    fam = s.scalar(select(FamilyRow).where(FamilyRow.name == name))
    if fam is None:
        raise StoreError(f"family {name!r} is not in the store")
    if kit is None and fam.kit_id is not None:
        return fam, int(fam.kit_id)
    # no kit yet: only the members' current revisions are used here
    revs = [r for _, r, _ in family_members(s, fam.id, -1) if r is not None]
    return fam, _resolve_kit(s, kit, revs)


def family_of_store(
    store: Any, name: str, kit: str | None = None, metric: str = PRIMARY, task: Any = None
) -> tuple[Planned, int]:
    """A stored family: each member's current revision's result with the kit (a kit
    JSON path or stored id; default the family's, else the only one its members were
    planned with), and the kit id. Store errors propagate; the caller names the store."""

    from db.reads import family_members as _members
    from db.reads import members_configs, stored_result
    from db.store import kit_of
    from fixvise.errors import InputError, StoreError
    from ranking.family import family_from_configs, part_configs

    with store.session() as s:
        fam, kit_id = family_kit(s, name, kit)
        the_kit = kit_of(s, kit_id)
        members = _members(s, fam.id, kit_id)
        if not members:
            raise StoreError(f"family {name!r} has no members")
        revs = [rev for _, rev, run in members if rev is not None and run is not None]
        read = [stored_result(s, rev, kit_id) for rev in revs]
        # the stored metric where every configuration has it (no ranking here)
        stored = members_configs(s, revs, kit_id, metric) if task is None else [None] * len(revs)
    unplanned = tuple(n for n, rev, run in members if rev is None or run is None)
    if not read:
        raise InputError(f"no member of family {name!r} is planned with kit {kit_id}")
    parts = [
        pc
        if pc is not None and _same_order(r.configs, pc)
        else part_configs(r.part(), the_kit, r.configs, metric, task=task)
        for r, pc in zip(read, stored, strict=True)
    ]
    family = family_from_configs(parts, metric, kit=the_kit)
    return Planned(family, unplanned, tuple(r.to_spec() for r in read)), kit_id


def _same_order(cc: Any, pc: Any) -> bool:
    """The stored arrays are in the result's configuration order (the family's
    configuration indices point into the result)."""
    import numpy as np

    return (
        len(cc) == len(pc)
        and tuple(cc.key.tolist()) == pc.key
        and np.array_equal(cc.theta, pc.theta)
        and np.array_equal(cc.x, pc.x)
    )


def stored_family(args: argparse.Namespace, task: Any) -> Planned:
    """``--family`` from the store (:func:`family_of_store`), reporting what it found."""
    from sqlalchemy.exc import OperationalError

    from db.store import open_store
    from fixvise.errors import InputError, StoreError

    try:
        with open_store(args.db or args.settings.store.database_url) as store:
            planned, kit_id = family_of_store(store, args.family, args.kit, args.metric, task)
    except StoreError as exc:
        raise InputError(f"--db: {exc}") from exc
    except OperationalError as exc:
        raise InputError(f"--db: cannot use the database: {exc.orig}") from exc
    print(
        f"family {args.family!r}, kit {kit_id}: {len(planned.family.parts)} planned member(s), "
        f"{len(planned.unplanned)} not planned",
        file=sys.stderr,
    )
    return planned


def _options(args: argparse.Namespace) -> Any:
    """Validate the metric options; the task JSON or ``None``."""
    from fixvise.errors import InputError
    from formats.jsonfile import load_json

    needs_task = BY_NAME[args.metric].needs_task
    if args.task and not needs_task:
        raise InputError(f"--task is given but --metric is not {' or '.join(TASK_METRICS)}")
    task = load_json(args.task, "task") if args.task else None
    if needs_task and task is None:
        raise InputError(f"--metric {args.metric} needs --task T.json")
    if not math.isfinite(args.time_limit) or args.time_limit < 0:
        raise InputError(f"--time-limit must be a number >= 0, got {args.time_limit}")
    return task


def build_family(args: argparse.Namespace) -> Planned:
    from enumerator.model import Part
    from fixvise.commands.enumerate_cmd import enumerate_result, max_work
    from fixvise.errors import InputError
    from fixvise.members import family_from_results
    from fixvise.progress import Heartbeat
    from formats.jsonfile import load_kit

    kit = load_kit(args.kit)
    task = _options(args)
    inputs = load_inputs(args.parts, kit)
    from enumerator.budget import check_work, estimate_part

    limit = max_work(args)
    for item in inputs:  # every part's work is checked before any is enumerated
        if isinstance(item, Part):
            check_work(estimate_part(item, kit), kit, limit, f"part {item.name!r}")
    beat = Heartbeat("family", len(inputs), "parts")
    results: list[dict[str, Any]] = []
    for item in inputs:
        beat.update(len(results))
        if isinstance(item, Part):
            t0 = time.perf_counter()
            try:
                res = enumerate_result(item, kit, args.method, show=True, limit=limit)
            except NotImplementedError as exc:
                raise InputError(str(exc)) from None
            c = res["counts"]
            print(
                f"{item.name}: {c['fixtures']} fixtures, {c['configurations']} configurations "
                f"in {time.perf_counter() - t0:.1f} s",
                file=sys.stderr,
            )
            results.append(res)
        else:
            results.append(item)
    return Planned(family_from_results(results, args.metric, task, kit=kit), (), tuple(results))


# --------------------------------------------------------------------------- text


def _v(x: float | None) -> str:
    from fixvise.human import number

    return number(x)


def fixture_table(f: Fixture, names: Sequence[str] | None, metric: str, units: str) -> list[str]:
    from fixvise.human import degrees

    keep = None if names is None else set(names)
    u = f"[{units}]"
    lines = [
        f"    {'part':<20} {'theta [deg]':>11} {'x ' + u:>10} {'y ' + u:>10} "
        f"{'gap_x ' + u:>11} {'sigma ' + u:>11} {'F_' + metric:>10}"
    ]
    for h in f.parts:
        if keep is not None and h.part not in keep:
            continue
        lines.append(
            f"    {h.part:<20} {degrees(h.theta):>11} {h.x:>10.4f} {h.y:>10.4f} {h.gap_x:>11.4f} "
            f"{h.sigma:>11.4f} {_v(h.metric):>10}"
        )
    return lines


def shared_text(fam: Planned, top: int) -> str:
    from ranking.ids import fixture_id

    shared = fam.shared()
    n = fam.n_parts
    lines = [
        f"{n} part(s), metric F_{fam.metric} (lower is better); {len(fam.fixtures)} fixture(s) "
        f"hold at least one part, {len(shared)} hold all {n}"
    ]
    for k, f in enumerate(shared[: max(top, 0)], 1):
        span = f"m={f.m}" if f.m == f.m_max else f"m={f.m} (same up to m={f.m_max})"
        fid = fixture_id(fam.family.kit, f.key)
        lines.append(f"{k:>3}. {fid}  worst {_v(f.worst)}  {span}  {f.key}")
        lines += fixture_table(f, None, fam.metric, fam.family.kit.units)
    if len(shared) > top:
        lines.append(f"... {len(shared) - top} more (--top N)")
    if not shared:
        lines.append("no fixture holds every part; see 'fixvise family plan'")
    bad = fam.unfixturable()
    for name, reason in bad:
        lines.append(f"cannot be fixtured: {name}: {reason}")
    return "\n".join(lines)


def plan_text(fam: Planned, plan: Plan) -> str:
    from ranking.ids import fixture_id

    lines = [
        f"plan for {fam.n_parts} part(s), metric F_{fam.metric}: {plan.cover.status}; "
        f"worst part {_v(plan.worst())}",
        f"order: {plan.order.moves} peg move(s) between fixtures ({plan.order.method})",
    ]
    for k, f in enumerate(plan.fixtures):
        names = plan.parts_of(k)
        fid = fixture_id(fam.family.kit, f.key)
        worst = _v(f.to_dict(names)["worst"])
        lines.append(f"fixture {k + 1}: {fid}  worst {worst}  m={f.m}  {f.key}")
        lines += fixture_table(f, names, fam.metric, fam.family.kit.units)
    if plan.moves:
        lines.append("operator moves:")
        lines += [f"  {mv.text(fam.family.kit)}" for mv in plan.moves]
    for name, reason in plan.unfixturable:
        lines.append(f"cannot be fixtured: {name}: {reason}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- run


def _emit_json(fam: Planned, plan: Plan) -> None:
    doc = {"shared": [f.to_dict() for f in fam.shared()], "plan": plan.to_dict()}
    from fixvise.io import dump_json, to_stdout

    to_stdout(lambda fh: dump_json(doc, fh, indent=1))


def load_family(args: argparse.Namespace) -> Planned:
    """The family to query: from PART.json files, or from the store (``--db``)."""
    check_mode(args)
    if args.db is None:
        return build_family(args)
    return stored_family(args, _options(args))


def _tables(args: argparse.Namespace, fam: Planned, plan: Plan | None) -> None:
    from fixvise.tables import for_people, write_tables
    from ranking.family import fixtures_frame, moves_frame, plan_frame

    kit = fam.family.kit
    if plan is None:
        tables = {"shared": for_people(fixtures_frame(fam.shared()), kit)}
    else:
        tables = {
            "plan": for_people(plan_frame(plan), kit),
            "moves": for_people(moves_frame(plan), kit),
        }
    import pandas as pd

    tables["unfixturable"] = pd.DataFrame(fam.unfixturable(), columns=["part", "reason"])
    for path in write_tables(args.table, tables):
        print(f"table: {path}", file=sys.stderr)


def _check_table(args: argparse.Namespace) -> None:
    if args.table:
        from fixvise.tables import check_table_path

        check_table_path(args.table)


def run_shared(args: argparse.Namespace) -> int:
    _check_table(args)
    fam = load_family(args)
    if args.table:
        _tables(args, fam, None)
    if args.json:
        plan = fam.plan(args.time_limit)
        print(plan.cover.status, file=sys.stderr)
        _emit_json(fam, plan)
    else:
        print(shared_text(fam, args.top))
    return 0


def run_plan(args: argparse.Namespace) -> int:
    _check_table(args)
    fam = load_family(args)
    plan = fam.plan(args.time_limit)
    if args.table:
        _tables(args, fam, plan)
    if args.json:
        print(plan.cover.status, file=sys.stderr)
        _emit_json(fam, plan)
    else:
        print(plan_text(fam, plan))
    return 0
