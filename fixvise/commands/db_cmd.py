"""``fixvise db``: the store's migrations, results and queries.

Every sub-command takes ``--db URL`` (default: the ``FIXVISE_DATABASE_URL`` setting,
else the embedded SQLite file in the user's data directory).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from enumerator.fixture_types import FIXTURE_TYPES
from fixvise.commands.options import add_db_option
from ranking.registry import DEFAULT_METRICS, STORED_NAMES

# SQLAlchemy and the store are imported where they are used (fast ``--help``).
if TYPE_CHECKING:
    from sqlalchemy.orm import Session

    from db.store import Store

EXIT_ERROR = 2


def add_db_argument(parser: argparse.ArgumentParser) -> None:
    """``--db URL``; what ``fixvise enumerate`` and others can reuse."""
    add_db_option(
        parser, "database URL (sqlite:///FILE or postgresql+psycopg://...)", optional=False
    )


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("db", help="the configuration store: migrations, results, queries")
    sub = p.add_subparsers(dest="db_command", metavar="DB_COMMAND", required=True)

    up = sub.add_parser("upgrade", help="apply the database migrations (alembic upgrade head)")
    add_db_argument(up)
    up.set_defaults(func=cmd_upgrade)

    st = sub.add_parser("store", help="store an enumeration result file")
    st.add_argument("part", type=Path, help="the part (JSON) the result is for")
    st.add_argument("kit", type=Path, help="the kit (JSON) it was planned with")
    st.add_argument("result", type=Path, help="the enumeration result (JSON, SPEC 8)")
    st.add_argument("--force", action="store_true", help="store even if already planned")
    add_db_argument(st)
    st.set_defaults(func=cmd_store)

    fx = sub.add_parser("fixtures", help="a part's fixtures (layouts) with their poses")
    fx.add_argument("part", help="part name (its current revision)")
    _kit_argument(fx)
    fx.add_argument("--type", choices=list(FIXTURE_TYPES), dest="type_", help="only this type")
    fx.add_argument("--limit", type=int, default=50, help="fixtures per page (default 50)")
    fx.add_argument("--after", metavar="KEY", help="start after this key (the previous page's)")
    fx.add_argument(
        "--sort",
        choices=["key", *DEFAULT_METRICS],
        default="key",
        help="order: by key (default, pages with --after), or best first by the stored "
        "metric of each fixture's best pose (fixvise rank --db stores them)",
    )
    _json_argument(fx)
    add_db_argument(fx)
    fx.set_defaults(func=cmd_fixtures)

    sh = sub.add_parser("shared", help="layouts shared by a set of parts")
    sh.add_argument("parts", nargs="+", help="part names (their current revisions)")
    _kit_argument(sh)
    sh.add_argument("--min-parts", type=int, help="held by at least N parts (default: all)")
    sh.add_argument("--limit", type=int, help="at most N layouts")
    _json_argument(sh)
    add_db_argument(sh)
    sh.set_defaults(func=cmd_shared)

    fam = sub.add_parser("family", help="create a family or add parts to it")
    fam.add_argument("name")
    fam.add_argument("parts", nargs="*", help="part names to add")
    _kit_argument(fam)
    add_db_argument(fam)
    fam.set_defaults(func=cmd_family)

    un = sub.add_parser("unfixtured", help="parts of a family that have no fixture")
    un.add_argument("family")
    _kit_argument(un)
    un.add_argument(
        "--include-unplanned", action="store_true", help="also list parts never planned"
    )
    _json_argument(un)
    add_db_argument(un)
    un.set_defaults(func=cmd_unfixtured)


def _kit_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--kit",
        help="a kit JSON file or a stored kit id (default: the only kit the parts were "
        "planned with, or the family's)",
    )


def _json_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON")


def _fail(message: str) -> int:
    print(f"fixvise: error: {message}", file=sys.stderr)
    return EXIT_ERROR


def _guarded(fn: Any) -> Any:
    def run(args: argparse.Namespace) -> int:
        from sqlalchemy.exc import OperationalError

        from fixvise.errors import StoreError

        try:
            return int(fn(args) or 0)
        except StoreError as exc:
            return _fail(str(exc))
        except OperationalError as exc:
            return _fail(f"cannot use the database: {exc.orig}")

    run.__name__ = fn.__name__
    return run


def _read_json(path: Path) -> Any:
    from fixvise.errors import StoreError

    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise StoreError(f"{path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise StoreError(f"{path}: not JSON ({exc})") from None


def _resolve_kit(s: Session, spec: str | None, revision_ids: list[int]) -> int:
    from sqlalchemy import select

    from db.models import KitRow, RunRow
    from db.store import find_kit
    from enumerator.model import parse_kit
    from fixvise.errors import StoreError

    if spec is not None:
        if spec.isdigit():
            if s.get(KitRow, int(spec)) is None:
                raise StoreError(f"kit {spec} is not in the store")
            return int(spec)
        kit_id = find_kit(s, parse_kit(_read_json(Path(spec)), where=spec))
        if kit_id is None:
            raise StoreError(f"kit {spec} is not in the store (nothing was planned with it)")
        return kit_id
    kits = sorted(
        s.scalars(
            select(RunRow.kit_id)
            .where(RunRow.part_revision_id.in_(revision_ids), RunRow.status == "completed")
            .distinct()
        )
    )
    if len(kits) != 1:
        found = ", ".join(str(k) for k in kits) or "none"
        raise StoreError(f"give --kit (kits with completed runs: {found})")
    return kits[0]


def _revision(s: Session, part: str) -> int:
    from db.queries import current_revision_id
    from fixvise.errors import StoreError

    rev = current_revision_id(s, part)
    if rev is None:
        raise StoreError(f"part {part!r} is not in the store")
    return rev


def _open(args: argparse.Namespace) -> Store:
    from db.store import open_store

    return open_store(args.db or args.settings.store.database_url)


def _print_json(value: Any) -> None:
    json.dump(value, sys.stdout, indent=2)
    sys.stdout.write("\n")


# ----------------------------------------------------------------- commands


@_guarded
def cmd_upgrade(args: argparse.Namespace) -> int:
    from db import migrate
    from db.engine import normalize_url
    from fixvise.settings import ensure_default_directory

    url = args.db or args.settings.store.database_url
    ensure_default_directory(url)
    migrate.upgrade(url)
    shown = normalize_url(url).render_as_string(hide_password=True)
    print(f"{shown}: at migration {migrate.head_revision()}")
    return 0


@_guarded
def cmd_store(args: argparse.Namespace) -> int:
    from db.store import store_result
    from enumerator.model import parse_kit, parse_part

    part = parse_part(_read_json(args.part), where=str(args.part))
    kit = parse_kit(_read_json(args.kit), where=str(args.kit))
    result = _read_json(args.result)
    with _open(args) as store:
        out = store_result(store, part, kit, result, force=args.force)
    if out.already_planned:
        print(f"part {part.name!r} was already planned with this kit (run {out.run.id})")
    else:
        c = out.run.counts
        assert c is not None
        print(
            f"stored part {part.name!r} (revision {out.revision_id}, kit {out.kit_id}, "
            f"run {out.run.id}): {c.fixtures} fixtures ({c.type_i} Type I, {c.type_ii} "
            f"Type II), {c.configurations} configurations, {out.inserted} new"
        )
    return 0


@_guarded
def cmd_fixtures(args: argparse.Namespace) -> int:
    from db.queries import list_fixtures, manifest_revision, metric_values
    from db.store import kit_of
    from fixvise.errors import StoreError
    from fixvise.human import degrees, number, revision_text
    from ranking.ids import fixture_id

    if args.limit < 1:
        raise StoreError("--limit must be at least 1")
    if args.sort != "key" and args.after is not None:
        raise StoreError("--after pages the key order; it does not go with --sort")
    names = [STORED_NAMES[m] for m in DEFAULT_METRICS]
    with _open(args) as store, store.session() as s:
        rev = _revision(s, args.part)
        kit_id = _resolve_kit(s, args.kit, [rev])
        kit = kit_of(s, kit_id)
        label = manifest_revision(s, rev)
        if args.sort == "key":
            page = list_fixtures(
                s, rev, kit_id, limit=args.limit, after=args.after, type_=args.type_
            )
            fixtures, counts, more = list(page.fixtures), page.counts, page.next_after
        else:
            fixtures, after = [], None
            while True:  # every fixture: the order is by quality, not by key
                page = list_fixtures(s, rev, kit_id, limit=1000, after=after, type_=args.type_)
                fixtures += page.fixtures
                if page.next_after is None:
                    break
                after = page.next_after
            counts, more = page.counts, None
        ids = [p.configuration_id for f in fixtures for p in f.poses]
        values = metric_values(s, ids, names)
    if args.sort != "key":
        by = STORED_NAMES[args.sort]

        def best(f: Any) -> float:
            got = [values.get(p.configuration_id, {}).get(by) for p in f.poses]
            return min((v for v in got if v is not None), default=float("inf"))

        fixtures.sort(key=lambda f: (best(f), f.key))  # unranked (no metric) last
        fixtures = fixtures[: args.limit]
    if args.json:
        doc = {
            "part": args.part,
            "revision": label,
            "revision_id": rev,
            "kit_id": kit_id,
            "counts": asdict(counts),
            "fixtures": [
                {
                    **asdict(f),
                    "id": fixture_id(kit, f.key),
                    "metrics": {
                        str(p.configuration_id): values.get(p.configuration_id, {}) for p in f.poses
                    },
                }
                for f in fixtures
            ],
            "next_after": more,
        }
        _print_json(doc)
        return 0
    c, u = counts, kit.units
    print(
        f"part {args.part!r} ({revision_text(label, rev)}), kit {kit_id}: {c.fixtures} fixtures "
        f"({c.type_i} Type I, {c.type_ii} Type II), {c.configurations} configurations"
    )
    print(
        f"      {'theta [deg]':>11} {'x [' + u + ']':>10} {'y [' + u + ']':>10} "
        f"{'gap_x [' + u + ']':>11}" + "".join(f" {n:>10}" for n in names)
    )
    for f in fixtures:
        print(f"{f.type:>2}  {fixture_id(kit, f.key)}  {f.key}")
        for p in f.poses:
            m = values.get(p.configuration_id, {})
            print(
                f"      {degrees(p.theta):>11} {p.x:>10.4f} {p.y:>10.4f} {p.gap_x:>11.4f}"
                + "".join(f" {number(m.get(n)):>10}" for n in names)
            )
    if more is not None:
        print(f"more: --after '{more}'")
    return 0


@_guarded
def cmd_shared(args: argparse.Namespace) -> int:
    from db.queries import shared_layouts
    from db.store import kit_of
    from ranking.ids import fixture_id

    with _open(args) as store, store.session() as s:
        revs = [_revision(s, p) for p in args.parts]
        kit_id = _resolve_kit(s, args.kit, revs)
        shared = shared_layouts(s, kit_id, revs, min_parts=args.min_parts, limit=args.limit)
        kit = kit_of(s, kit_id)
    if args.json:
        _print_json({"kit_id": kit_id, "layouts": [asdict(x) for x in shared]})
        return 0
    print(f"{len(shared)} layouts shared by the parts (kit {kit_id}); parts (their poses)")
    for x in shared:
        parts = ", ".join(f"{p.part} ({len(p.poses)})" for p in x.parts)
        print(f"{x.n_parts:>3} parts  {x.type:>2}  {fixture_id(kit, x.key)}  {x.key}  {parts}")
    return 0


@_guarded
def cmd_family(args: argparse.Namespace) -> int:
    from db.store import add_family_members, create_family, register_kit
    from enumerator.model import parse_kit

    with _open(args) as store, store.unit_of_work() as s:
        kit_id = None
        if args.kit is not None:
            if args.kit.isdigit():
                kit_id = _resolve_kit(s, args.kit, [])
            else:
                kit_id = register_kit(s, parse_kit(_read_json(Path(args.kit)), where=args.kit))
        fam = create_family(s, args.name, kit_id)
        add_family_members(s, fam, args.parts)
    print(f"family {args.name!r}: {len(args.parts)} part(s) added")
    return 0


@_guarded
def cmd_unfixtured(args: argparse.Namespace) -> int:
    from sqlalchemy import select

    from db.models import FamilyRow
    from db.queries import parts_without_fixtures
    from fixvise.errors import StoreError

    with _open(args) as store, store.session() as s:
        fam = s.scalar(select(FamilyRow).where(FamilyRow.name == args.family))
        if fam is None:
            raise StoreError(f"family {args.family!r} is not in the store")
        if args.kit is None and fam.kit_id is not None:
            kit_id = fam.kit_id
        else:
            kit_id = _resolve_kit(s, args.kit, [])
        parts = parts_without_fixtures(
            s, args.family, kit_id, include_unplanned=args.include_unplanned
        )
    if args.json:
        _print_json({"family": args.family, "kit_id": kit_id, "parts": [asdict(p) for p in parts]})
        return 0
    for p in parts:
        state = "not planned" if p.run_id is None else f"no fixture (run {p.run_id})"
        print(f"{p.part}: {state}")
    if not parts:
        print(f"every planned part of {args.family!r} has a fixture")
    return 0
