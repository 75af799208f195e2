"""``fixvise keys new``: a new API key and the digest the server is configured with."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from fixvise.settings import READ_KEYS_VAR, WRITE_KEYS_VAR

EXAMPLES = """examples:
  fixvise keys new                                  # prints KEY and its SHA-256 digest
  fixvise keys new --env-file deploy/api.env        # and puts the digest into the env file
  fixvise keys new --read --env-file deploy/api.env # a read-only key

The key goes to the API's clients (header X-API-Key); the server only ever holds its
digest (FIXVISE_API_KEYS_SHA256, or FIXVISE_API_READ_KEYS_SHA256 with --read). With
--env-file the digest is added to that variable in the file (created 0600 if absent),
keeping the digests already there; docker compose reads the file (deploy/README.md).
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "keys",
        help="API keys: make a new key and its digest",
        description="Make API keys for fixvise serve.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ks = p.add_subparsers(dest="keys_command", metavar="KEYS_COMMAND", required=True)
    n = ks.add_parser(
        "new",
        help="print a new random key and its SHA-256 digest",
        description="Print a new random API key and its SHA-256 digest.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    n.add_argument("--read", action="store_true", help="a read-only key (default: write)")
    n.add_argument("--env-file", metavar="FILE", help="add the digest to this env file")
    n.set_defaults(func=run_new)


def add_digest(path: Path, var: str, digest: str) -> None:
    """Add ``digest`` to ``var=`` in the env file ``path`` (comma-separated), other lines
    kept; a new file is made readable by its owner only."""
    lines = path.read_text(encoding="utf-8").splitlines() if path.exists() else []
    for k, line in enumerate(lines):
        name, sep, value = line.partition("=")
        if sep and name.strip() == var:
            have = [v for v in value.strip().split(",") if v]
            lines[k] = f"{var}={','.join([*have, digest])}"
            break
    else:
        lines.append(f"{var}={digest}")
    text = "\n".join(lines) + "\n"
    if path.exists():
        path.write_text(text, encoding="utf-8")
    else:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)


def run_new(args: argparse.Namespace) -> int:
    import secrets

    from fixvise.errors import InputError
    from fixvise.settings import hash_key

    key = secrets.token_urlsafe(32)
    digest = hash_key(key)
    var = READ_KEYS_VAR if args.read else WRITE_KEYS_VAR
    if args.env_file:
        path = Path(args.env_file)
        if not path.parent.is_dir():
            raise InputError(f"--env-file {args.env_file!r}: its directory does not exist")
        add_digest(path, var, digest)
        print(f"added the digest to {var} in {path}", file=sys.stderr)
    print(f"key:    {key}")
    print(f"digest: {digest}  ({var})")
    return 0
