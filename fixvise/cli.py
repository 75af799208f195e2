"""The ``fixvise`` command line."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from fixvise import __version__
from fixvise.commands import COMMANDS

EXIT_BAD_INPUT = 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fixvise",
        description="Plan modular fixture-vise configurations for parts and product families.",
    )
    parser.add_argument("--version", action="version", version=f"fixvise {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        importlib.import_module(f"fixvise.commands.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # imported after parsing: help and argument errors need none of numpy and the rest
    from enumerator.model import InputError

    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"fixvise: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("fixvise: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
