"""Options shared by several commands: one statement of each flag's meaning."""

from __future__ import annotations

import argparse

DB_DEFAULT = "$FIXVISE_DATABASE_URL, else the embedded SQLite file"


def add_db_option(p: argparse.ArgumentParser, purpose: str, *, optional: bool) -> None:
    """``--db URL``. ``optional``: the command also runs without a store, and a bare
    ``--db`` means the default store; otherwise the store is always used."""
    if optional:
        p.add_argument(
            "--db",
            nargs="?",
            const="",
            default=None,
            metavar="URL",
            help=f"{purpose} (bare --db: {DB_DEFAULT})",
        )
    else:
        p.add_argument(
            "--db", metavar="URL", default=None, help=f"{purpose} (default: {DB_DEFAULT})"
        )


def add_enumerator_option(p: argparse.ArgumentParser) -> None:
    """``--method`` of the commands that enumerate parts."""
    p.add_argument(
        "--method",
        choices=["reference", "fast"],
        default="fast",
        help="enumerator: 'fast' (default) or 'reference', the slow brute-force oracle",
    )
