"""``fixvise sheet``: printable setup sheets (HTML or PDF) for a fixture or a plan."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from fixvise.commands.family_cmd import add_family_arguments

if TYPE_CHECKING:
    from fixvise.sheets import Sheet

EXAMPLES = """examples:
  fixvise sheet fixture --kit kit.json part.json --out part.pdf          # its best fixture
  fixvise sheet fixture --kit kit.json a.json b.json --key 'L:...|R:...' --out f.html
  fixvise sheet plan --kit kit.json a.json b.json c.json --out plan.pdf
  fixvise sheet plan --db --family brackets --out brackets.html            # stored parts

PART.json is a part or its enumeration result (fixvise enumerate --out). A fixture
sheet shows the fixture that holds every part, best first (or --key: the placement of that key
holding the most parts); a plan
sheet the order of fixtures and the peg moves between them, then a page per fixture.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sheet",
        help="setup sheets (HTML or PDF) of a fixture or a changeover plan",
        description="Write a printable setup sheet: the kit, each plate's holes from a "
        "datum with pegs and radii, a picture with a legend, and each part's pose, jaw "
        "separation and metrics; for a plan also the order and the peg moves.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    kinds = p.add_subparsers(dest="sheet_kind", metavar="KIND", required=True)
    for name, helptext in (
        ("fixture", "one fixture that holds every given part (the best, or --key)"),
        ("plan", "the minimum changeover plan of the parts"),
    ):
        q = kinds.add_parser(
            name,
            help=helptext,
            description=helptext,
            epilog=EXAMPLES,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        add_family_arguments(q)
        q.add_argument(
            "--out", required=True, metavar="FILE.html|.pdf", help="the sheet (HTML or PDF)"
        )
        if name == "fixture":
            q.add_argument("--key", help="the fixture's layout key (default: the best shared)")
        q.set_defaults(func=run)


def _stored_plan_sheet(args: argparse.Namespace) -> Sheet | None:
    """With ``--db --family``: the sheet of the family's stored plan (the one its jobs
    or the API stored for its current members), read as stored; ``None`` when there is
    none (it is planned here, from the members' stored metrics)."""
    from ranking.registry import DEFAULT_METRICS  # the metrics every planned part stores

    if args.db is None or args.metric not in DEFAULT_METRICS or args.task:
        return None
    from db import reads
    from db.store import kit_of, open_store
    from fixvise.commands.family_cmd import family_kit
    from fixvise.errors import InputError, StoreError
    from fixvise.sheets import document_ids, document_plan_sheet

    try:
        with open_store(args.db or args.settings.store.database_url) as store:
            with store.session() as s:
                fam, kit_id = family_kit(s, args.family, args.kit)
                members = reads.family_members(s, fam.id, kit_id)
                row = reads.stored_plan(s, fam.id, kit_id, args.metric, members)
                if row is None:
                    return None
                doc = row.plan
                configs = reads.configurations_with_metrics(s, document_ids(doc))
                kit = kit_of(s, kit_id)
    except StoreError as exc:
        raise InputError(f"--db: {exc}") from exc
    print(f"family {args.family!r}, kit {kit_id}: the stored plan", file=sys.stderr)
    return document_plan_sheet(doc, kit, configs)


def run(args: argparse.Namespace) -> int:
    from fixvise.commands.enumerate_cmd import check_out_path
    from fixvise.commands.family_cmd import load_family
    from fixvise.errors import InputError
    from fixvise.sheets import fixture_sheet, member_of, plan_sheet, to_html, to_pdf

    check_out_path(args.out)
    suffix = Path(args.out).suffix.lower()
    if suffix not in (".html", ".pdf"):
        raise InputError(f"--out {args.out!r}: the file must end in .html or .pdf")
    stored = _stored_plan_sheet(args) if args.sheet_kind == "plan" else None
    if stored is not None:
        sheet = stored
    elif args.sheet_kind == "plan":
        fam = load_family(args)
        members = [member_of(r) for r in fam.results]  # the files' dicts, parsed once
        sheet = plan_sheet(fam.family, members, fam.plan(args.time_limit))
    else:
        fam = load_family(args)
        if args.key is None:
            candidates = fam.shared()
            if not candidates:
                raise InputError("no fixture holds every part; give --key, or make a plan sheet")
        else:
            candidates = [f for f in fam.fixtures if f.key == args.key]
            if not candidates:
                raise InputError(f"--key {args.key!r}: no fixture of this key holds a part")
            candidates.sort(key=lambda f: (-len(f.parts), f.m))
        sheet = fixture_sheet(fam.family, [member_of(r) for r in fam.results], candidates[0])
    if suffix == ".pdf":
        Path(args.out).write_bytes(to_pdf(sheet))
    else:
        Path(args.out).write_text(to_html(sheet), encoding="utf-8")
    ids = ", ".join(p.fixture_id for p in sheet.pages)
    print(f"sheet: {sheet.title} [{ids}] -> {args.out}", file=sys.stderr)
    return 0
