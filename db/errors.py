"""Database faults as clean errors (no driver traceback, no SQL).

:class:`DatabaseUnreachable` says in one line which database could not be reached and
why (``cannot reach the database at HOST:PORT: connection refused``); the store raises
it when opening a connection fails, and the CLI prints it with its own exit status.
(The class itself lives with the other user-facing errors in :mod:`fixvise.errors`.)
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator
from typing import Any

from fixvise.errors import DatabaseUnreachable


def where(url: Any) -> str:
    """``HOST:PORT`` of a PostgreSQL URL, the file of an SQLite one (no password)."""
    from sqlalchemy.engine import make_url

    u = make_url(url) if isinstance(url, str) else url
    if u.get_backend_name() == "sqlite":
        return u.database or ":memory:"
    return f"{u.host or 'localhost'}:{u.port or 5432}"


def reason(exc: BaseException) -> str:
    """The driver's reason in a few words: ``connection refused``, ``database "x" does
    not exist``, ``unable to open database file``."""
    orig = getattr(exc, "orig", None) or exc
    first = str(orig).strip().splitlines()[0] if str(orig).strip() else type(orig).__name__
    text = first.rsplit("failed: ", 1)[-1]  # psycopg: 'connection to server at ... failed: X'
    text = re.sub(r"^(FATAL|ERROR):\s+", "", text).strip()
    return text[:1].lower() + text[1:]


def is_connect_failure(exc: BaseException) -> bool:
    """A DBAPI error raised while connecting (no statement ran), not by a statement."""
    from sqlalchemy.exc import DBAPIError

    return isinstance(exc, DBAPIError) and exc.statement is None and not exc.connection_invalidated


@contextlib.contextmanager
def reaching(url: Any) -> Iterator[None]:
    """Inside the block, a failure to connect to ``url`` is :class:`DatabaseUnreachable`."""
    try:
        yield
    except Exception as exc:
        if not is_connect_failure(exc):
            raise
        raise DatabaseUnreachable(
            f"cannot reach the database at {where(url)}: {reason(exc)}"
        ) from None


MESSAGE_MAX = 4000  # characters of a stored message
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")


def clean_message(text: str) -> str:
    """A message fit to store and show: control characters written as visible escapes
    (PostgreSQL refuses NUL in text), at most MESSAGE_MAX characters."""
    out = _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", text)
    return out if len(out) <= MESSAGE_MAX else out[: MESSAGE_MAX - 3] + "..."


def describe(exc: BaseException) -> str:
    """``Type: message`` of an exception for a report; for a database error the driver's
    reason only, never the SQL statement or its parameters."""
    from sqlalchemy.exc import StatementError

    if isinstance(exc, StatementError):
        orig = exc.orig if exc.orig is not None else exc
        return clean_message(f"{type(orig).__name__}: {reason(exc)}")
    return clean_message(f"{type(exc).__name__}: {exc}")
