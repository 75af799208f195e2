"""``fixvise sheet``: printable setup sheets (HTML or PDF) for a fixture or a plan."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fixvise.commands.family_cmd import add_family_arguments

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


def run(args: argparse.Namespace) -> int:
    from fixvise.commands.enumerate_cmd import check_out_path
    from fixvise.commands.family_cmd import load_family
    from fixvise.errors import InputError
    from fixvise.sheets import fixture_sheet, plan_sheet, to_html, to_pdf

    check_out_path(args.out)
    suffix = Path(args.out).suffix.lower()
    if suffix not in (".html", ".pdf"):
        raise InputError(f"--out {args.out!r}: the file must end in .html or .pdf")
    fam = load_family(args)
    if args.sheet_kind == "plan":
        sheet = plan_sheet(fam.family, fam.results, fam.plan(args.time_limit))
    else:
        if args.key is None:
            candidates = fam.shared()
            if not candidates:
                raise InputError("no fixture holds every part; give --key, or make a plan sheet")
        else:
            candidates = [f for f in fam.fixtures if f.key == args.key]
            if not candidates:
                raise InputError(f"--key {args.key!r}: no fixture of this key holds a part")
            candidates.sort(key=lambda f: (-len(f.parts), f.m))
        sheet = fixture_sheet(fam.family, fam.results, candidates[0])
    if suffix == ".pdf":
        Path(args.out).write_bytes(to_pdf(sheet))
    else:
        Path(args.out).write_text(to_html(sheet), encoding="utf-8")
    ids = ", ".join(p.fixture_id for p in sheet.pages)
    print(f"sheet: {sheet.title} [{ids}] -> {args.out}", file=sys.stderr)
    return 0
