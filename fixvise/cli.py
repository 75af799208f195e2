"""The ``fixvise`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from fixvise import __version__
from fixvise.commands import (
    db_cmd,
    enumerate_cmd,
    family_cmd,
    keys_cmd,
    plan_cmd,
    rank_cmd,
    serve_cmd,
    sheet_cmd,
    show_cmd,
)
from fixvise.errors import BrokerUnreachable, DatabaseUnreachable, InputError
from fixvise.settings import load_settings

#: the sub-commands, in the order of ``fixvise --help``
COMMANDS = (
    enumerate_cmd,
    rank_cmd,
    db_cmd,
    family_cmd,
    plan_cmd,
    serve_cmd,
    show_cmd,
    sheet_cmd,
    keys_cmd,
)
EXIT_BAD_INPUT = 2
EXIT_NO_DATABASE = 3
EXIT_STATUS = """exit status:
  0    success
  1    a job failed, or did not finish in --timeout
  2    bad input, or the broker cannot be reached (one line on stderr; nothing stored)
  3    the database cannot be reached (one line on stderr)
  130  interrupted (Ctrl-C, or SIGTERM of a local fixvise plan)
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fixvise",
        description="Plan modular fixture-vise configurations for parts and product families.",
        epilog=EXIT_STATUS,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"fixvise {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        # the one read of the environment (after parsing: help needs none of it)
        args.settings = load_settings()
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"fixvise: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except DatabaseUnreachable as exc:
        print(f"fixvise: error: {exc}", file=sys.stderr)
        return EXIT_NO_DATABASE
    except BrokerUnreachable as exc:
        print(f"fixvise: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:
        detail = f": {exc}" if str(exc) else ""  # e.g. which job to resume
        print(f"fixvise: interrupted{detail}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
