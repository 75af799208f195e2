"""``fixvise serve``: the HTTP API and the web viewer (see :mod:`api`)."""

from __future__ import annotations

import argparse
import sys
import textwrap

from fixvise.commands.options import add_db_option
from fixvise.settings import VARIABLES

EXAMPLES = """examples:
  fixvise serve                                   # 127.0.0.1:8000, $FIXVISE_DATABASE_URL
  fixvise serve --host 0.0.0.0 --port 8080 --db postgresql+psycopg://fixvise@db/fixvise
  fixvise serve --hash-key 'my secret key'        # the digest for FIXVISE_API_KEYS_SHA256

The viewer is at /viewer, the OpenAPI schema at /openapi.json and its docs at /docs.

settings (environment; deploy/README.md says what each does):
"""
EXAMPLES += textwrap.fill(
    ", ".join(v.name for v in VARIABLES if v.section in ("store", "api") or v.field == "max_work"),
    88,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "serve",
        help="serve the HTTP API and the web viewer",
        description="Serve the fixvise HTTP API (OpenAPI at /openapi.json) and the web "
        "viewer (/viewer) on the store at --db.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    add_db_option(p, "database URL", optional=False)
    p.add_argument(
        "--hash-key", metavar="KEY", help="print the SHA-256 digest of KEY for the settings; exit"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from fixvise.errors import InputError
    from fixvise.settings import hash_key

    if args.hash_key is not None:
        print(hash_key(args.hash_key))
        return 0
    if not 0 < args.port < 65536:
        raise InputError(f"--port must be 1..65535, got {args.port}")
    settings = args.settings.with_(database_url=args.db) if args.db else args.settings
    import uvicorn

    from api.app import create_app, open_api_store
    from fixvise.errors import StoreError

    try:
        # opened here, not in the app's startup: a store that cannot be reached or is
        # not migrated is one line and an exit status, not a server traceback
        store = open_api_store(settings)
        app = create_app(settings, store)
    except StoreError as exc:
        raise InputError(f"--db: {exc}") from exc
    if not settings.api.write_key_hashes:
        print(
            "fixvise serve: no write keys (FIXVISE_API_KEYS_SHA256): writes are refused",
            file=sys.stderr,
        )
    try:
        uvicorn.run(app, host=args.host, port=args.port, log_level="info")
    finally:
        store.close()
    return 0
