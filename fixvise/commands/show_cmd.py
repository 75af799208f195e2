"""``fixvise show``: a picture of a configuration (SVG, or PNG through matplotlib)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ranking.registry import DEFAULT_METRICS, PRIMARY

if TYPE_CHECKING:
    from enumerator.keys import Canonical
    from enumerator.model import Kit, Part

EXAMPLES = """examples:
  fixvise show examples/parts/wedge.json --kit examples/kits/metric-10.json --out wedge.svg
  fixvise show part.json --kit kit.json --key 'L:0,0,2500000;1,0,2500000|R:0,1,2500000;0,2,2500000'
  fixvise show part.json --kit kit.json --metric ball --out best.png --json
  fixvise show part.result.json --out best.svg          # a result JSON: not enumerated again
  fixvise show --db sqlite:///fixvise.sqlite3 --part bracket-41 --kit 1 --out b41.png

Draws the best configuration by --metric (lower is better), or the best one of --key:
the part in its pose, both plates with their holes, the pegs, the jaw separation,
contact normals and the worst-case contact forces. Without --out the SVG goes to stdout.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "show",
        help="draw a configuration of a part (SVG or PNG)",
        description="Draw the best configuration of a part with a kit (or one of --key).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "part",
        nargs="?",
        metavar="PART.json|RESULT.json",
        help="a part (enumerated here with --kit) or its enumeration result (SPEC 8, drawn "
        "as it is); or --db/--part",
    )
    p.add_argument(
        "--kit", metavar="KIT.json|ID", help="kit file; with --db also a stored kit's id"
    )
    p.add_argument("--key", help="draw the best configuration of this layout key")
    p.add_argument("--metric", choices=DEFAULT_METRICS, default=PRIMARY, help="ranking metric")
    p.add_argument("--m", type=int, default=0, metavar="M", help="plate placement (SPEC 6)")
    p.add_argument("--out", metavar="FILE.svg|.png", help="output file (default: SVG on stdout)")
    p.add_argument("--db", metavar="URL", help="read a stored part from this store")
    p.add_argument("--part", dest="stored_part", metavar="NAME", help="stored part (with --db)")
    p.add_argument("--json", action="store_true", help="print the drawn numbers as JSON")
    p.set_defaults(func=run)


def _stored(args: argparse.Namespace) -> tuple[Part, Kit, Canonical]:
    from db.queries import current_revision_id
    from db.reads import stored_result
    from db.store import find_kit, open_store
    from fixvise.commands.db_cmd import _resolve_kit
    from fixvise.errors import InputError, StoreError
    from formats.jsonfile import load_kit

    try:
        with open_store(args.db or args.settings.store.database_url) as store, store.session() as s:
            rev = current_revision_id(s, args.stored_part)
            if rev is None:
                raise InputError(f"--part {args.stored_part!r} is not in the store")
            if args.kit is not None and not args.kit.isdigit():
                kit_id = find_kit(s, load_kit(args.kit))
                if kit_id is None:
                    raise InputError(f"--kit {args.kit!r}: nothing was planned with this kit")
            else:  # a kit id, or the only kit the part was planned with
                kit_id = _resolve_kit(s, args.kit, [rev])
            stored = stored_result(s, rev, kit_id)
            return stored.part(), stored.kit(), stored.configs
    except StoreError as exc:
        raise InputError(f"--db: {exc}") from exc


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from enumerator.model import parse_kit, parse_part
    from fixvise.commands.enumerate_cmd import check_out_path, enumerate_shown, max_work
    from fixvise.errors import InputError
    from formats.jsonfile import load_json, load_kit
    from formats.spec8 import parse_result
    from ranking.contacts import contacts_of
    from ranking.ids import fixture_id
    from ranking.metrics import compute_metrics, order

    if args.out:
        check_out_path(args.out)
        if Path(args.out).suffix.lower() not in (".svg", ".png"):
            raise InputError(f"--out {args.out!r}: the file must end in .svg or .png")
    if args.m < 0:
        raise InputError(f"--m must be >= 0, got {args.m}")
    if args.db is not None or args.stored_part is not None:
        # a stored part is drawn from the store, not enumerated again
        if args.part is not None:
            raise InputError("give PART.json or --db URL --part NAME, not both")
        if args.stored_part is None:
            raise InputError("--db needs --part NAME")
        part, kit, cc = _stored(args)
    else:
        if args.part is None:
            raise InputError(
                "give PART.json --kit KIT.json, RESULT.json, or --db URL --part NAME [--kit ID]"
            )
        data = load_json(args.part, "part")
        if isinstance(data, dict) and "configurations" in data:
            # SPEC 8: a result is self-contained, pictures need nothing else
            if args.kit is not None and parse_kit(data.get("kit"), where=args.part) != load_kit(
                args.kit
            ):
                raise InputError(f"{args.part!r} was planned with another kit than --kit")
            part, kit, cc = parse_result(data)
        else:
            if args.kit is None:
                raise InputError("--kit KIT.json is required to enumerate PART.json")
            given = parse_part(data, where=f"part file {args.part!r}")
            kit = load_kit(args.kit)
            cc = enumerate_shown(given, kit, "fast", True, max_work(args))
            part = given.in_units(kit.units)
    if args.key is not None:
        cc = cc.take(np.flatnonzero(cc.key == args.key))
        if not len(cc):
            raise InputError(f"--key {args.key!r}: the part has no configuration with this key")
    if not len(cc):
        raise InputError(f"part {part.name!r} has no valid configuration with this kit")
    worst = compute_metrics(contacts_of(part, kit, cc), (args.metric, *DEFAULT_METRICS))
    q = int(order(worst, args.metric)[0][0])  # the best by --metric
    from viz import configuration_scene, to_png, to_svg

    scene = configuration_scene(part, kit, cc, q, worst=worst, metric=args.metric, m=args.m)
    if args.out and args.out.lower().endswith(".png"):
        Path(args.out).write_bytes(to_png(scene))
    elif args.out:
        Path(args.out).write_text(to_svg(scene), encoding="utf-8")
    else:
        sys.stdout.write(to_svg(scene))
    if args.json:
        json.dump(scene.info, sys.stdout if args.out else sys.stderr, indent=1, default=float)
        print(file=sys.stdout if args.out else sys.stderr)
    elif args.out:
        v = scene.info["metrics"][args.metric].get("value")
        key = str(cc.key[q])
        print(
            f"{part.name}: {fixture_id(kit, key)} {key} F_{args.metric}={v} -> {args.out}",
            file=sys.stderr,
        )
    return 0
