"""File output for the CLI: JSON results, atomically, compact or indented.

Files are read by :mod:`formats.jsonfile`; this module writes them.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

#: ``json.dump`` separators of the compact form (the default for results).
COMPACT = (",", ":")


def dump_json(data: Any, fh: IO[str], indent: int | None = None) -> None:
    """JSON and a newline: compact unless ``indent`` is given; NaN is refused."""
    json.dump(
        data, fh, indent=indent, separators=COMPACT if indent is None else None, allow_nan=False
    )
    fh.write("\n")


def to_stdout(write: Callable[[IO[str]], object]) -> None:
    """Run ``write(sys.stdout)``; a reader that has gone (``| head``) ends it quietly."""
    try:
        write(sys.stdout)
        sys.stdout.flush()
    except BrokenPipeError:
        # Python flushes stdout again at exit; point it at /dev/null so that the
        # closed pipe is not reported a second time.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_json_atomic(path: str | Path, data: Any, indent: int | None = None) -> None:
    """Write JSON to ``path`` all at once: a failure leaves no partial file behind.

    The file gets the permissions of a plain ``open()`` (0644 under umask 022), not
    the 0600 of the temporary file it is written to.
    """
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", dir=p.parent or Path("."))
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            dump_json(data, fh, indent)
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def add_indent_argument(parser: Any) -> None:
    """``--indent N``: pretty-print the JSON written (compact by default)."""
    parser.add_argument(
        "--indent",
        type=int,
        default=None,
        metavar="N",
        help="indent the result JSON by N spaces (default: compact, one line)",
    )
