"""``fixvise enumerate``: every valid configuration of one part with one kit."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from fixvise.commands.options import add_db_option, add_enumerator_option
from fixvise.io import add_indent_argument
from fixvise.settings import DEFAULT_MAX_WORK, MAX_WORK_VAR

# Heavy modules (numba, the store) are imported where they are used, so that
# ``fixvise --help`` and argument errors answer at once.
if TYPE_CHECKING:
    from enumerator.keys import Canonical
    from enumerator.model import Kit, Part

EXAMPLES = """examples:
  fixvise enumerate examples/parts/wedge.json --kit examples/kits/metric-10.json
  fixvise enumerate part.json --kit kit.json --out part.result.json
  fixvise enumerate part.json --kit kit.json --method reference   # the slow oracle
  fixvise enumerate part.json --kit kit.json --db                  # store in the default SQLite
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "enumerate",
        help="list every valid configuration of a part (SPEC 2) as a result JSON",
        description="Enumerate every valid fixture-vise configuration of PART with KIT and "
        "write the result JSON of SPEC 8 (stdout unless --out). Counts go to stderr.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("part", metavar="PART.json", help="part in the part format of SPEC 8")
    p.add_argument("--kit", required=True, metavar="KIT.json", help="fixture kit (SPEC 8)")
    add_enumerator_option(p)
    add_db_option(
        p,
        "store the result in the SQL store; a part already planned with this kit is not "
        "enumerated again",
        optional=True,
    )
    p.add_argument(
        "--out",
        metavar="RESULT.json",
        help="write the result here, not to stdout (also when --db has it already)",
    )
    add_indent_argument(p)
    add_max_work(p)
    p.set_defaults(func=run)


MAX_WORK_HELP = (
    "refuse a part whose estimated enumeration work (an upper count of candidate peg "
    f"quartets) is above N (default: ${MAX_WORK_VAR} or {DEFAULT_MAX_WORK:g})"
)


def add_max_work(p: argparse.ArgumentParser) -> None:
    """The ``--max-work`` option of every command that enumerates."""
    p.add_argument("--max-work", metavar="N", help=MAX_WORK_HELP)


def max_work(args: argparse.Namespace) -> float:
    """The work limit of this command: ``--max-work``, else the settings'."""
    from fixvise.settings import parse_max_work

    raw = getattr(args, "max_work", None)
    if raw is not None:
        return parse_max_work("--max-work", raw)
    return float(args.settings.limits.max_work)


def enumerate_shown(
    part: Part, kit: Kit, method: str = "fast", show: bool = False, limit: float | None = None
) -> Canonical:
    """:func:`enumerator.plan.enumerate_part` with the commands' progress display."""
    from enumerator.plan import enumerate_part
    from fixvise.progress import stages

    return enumerate_part(part, kit, method, limit=limit, progress=stages(show))


def enumerate_result(
    part: Part, kit: Kit, method: str = "fast", show: bool = False, limit: float | None = None
) -> dict:
    """:func:`enumerate_shown` as the SPEC 8 result dictionary the commands print."""
    from formats.spec8 import build_result

    return build_result(part, kit, enumerate_shown(part, kit, method, show, limit))


def check_out_path(path: str) -> None:
    """Refuse an ``--out`` that cannot be written, before any work is done."""
    from fixvise.errors import InputError

    p = Path(path)
    if p.is_dir():
        raise InputError(f"--out {path!r} is a directory, not a file")
    if not p.parent.is_dir():
        raise InputError(f"--out {path!r}: directory {str(p.parent)!r} does not exist")


def run(args: argparse.Namespace) -> int:
    from fixvise.errors import InputError, StoreError
    from fixvise.io import dump_json, to_stdout, write_json_atomic
    from formats.jsonfile import load_kit, load_part

    part = load_part(args.part)
    kit = load_kit(args.kit)
    limit = max_work(args)
    from enumerator.budget import check_work, estimate_part, notices

    est = check_work(estimate_part(part, kit), kit, limit, f"part {part.name!r}")
    if args.out:
        check_out_path(args.out)
    if args.indent is not None and args.indent < 0:
        raise InputError(f"--indent must be >= 0, got {args.indent}")

    def emit(result: dict) -> None:
        if args.out:
            write_json_atomic(args.out, result, args.indent)
        else:
            to_stdout(lambda fh: dump_json(result, fh, args.indent))

    # the store is imported only now: a refused part answers without SQLAlchemy's imports
    from db.reads import stored_result
    from db.store import find_completed_run, open_store, store_result
    from formats.spec8 import build_result

    store = None
    if args.db is not None:
        url = args.db or args.settings.store.database_url
        try:
            store = open_store(url)
            done = find_completed_run(store, part, kit)
            if done is not None:
                # the stored result is the answer: --out (or stdout) gets it all the same
                with store.session() as s:
                    stored = stored_result(s, done.revision_id, done.kit_id).to_spec()
        except StoreError as exc:
            raise InputError(f"--db: {exc}") from exc
        if done is not None:
            store.close()
            print(
                f"{part.name}: already planned with this kit (run {done.id}); not enumerated again",
                file=sys.stderr,
            )
            emit(stored)
            return 0
    for line in notices(part, kit, est, limit):
        print(line, file=sys.stderr)
    t0 = time.perf_counter()
    cc = enumerate_shown(part, kit, args.method, show=True, limit=limit)
    seconds = time.perf_counter() - t0
    if store is not None:
        with store:
            outcome = store_result(store, part, kit, cc)
        print(
            f"stored: run {outcome.run.id}, {outcome.inserted} new configurations", file=sys.stderr
        )
    result = build_result(part, kit, cc)
    emit(result)
    c = result["counts"]
    print(
        f"{part.name}: {c['fixtures']} fixtures (Type I {c['type_i']}, Type II {c['type_ii']}), "
        f"{c['configurations']} configurations in {seconds:.1f} s",
        file=sys.stderr,
    )
    return 0
