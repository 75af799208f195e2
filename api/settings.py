"""API settings, read once from the environment (:meth:`ApiSettings.from_env`).

- ``FIXVISE_DATABASE_URL``: the store (``db.settings``; ``--db`` overrides it).
- ``FIXVISE_API_KEYS_SHA256``: SHA-256 hex digests of the API keys allowed to write
  (comma or whitespace separated); keys themselves are never stored.
  ``fixvise serve --hash-key`` prints the digest of a key.
- ``FIXVISE_API_READ_KEYS_SHA256``: digests of keys that may read only.
- ``FIXVISE_API_OPEN_READS``: ``true`` lets anyone read (a trusted network); default
  ``false``: reads need a read or write key too.
- ``FIXVISE_API_MAX_BODY_BYTES`` (default 1 MiB) and ``FIXVISE_API_MAX_UPLOAD_BYTES``
  (default 8 MiB, DXF uploads): larger requests get 413.
- ``FIXVISE_JOBS_BACKEND``: ``local`` (default) or ``celery``, for triggered planning.
- ``FIXVISE_DROP_ROOT``: the directory under which drop folders may be planned
  (unset: drop planning over HTTP is refused).
- ``FIXVISE_API_READ_WORKERS`` (default 2): threads that compute rankings and family
  plans for reads; ``FIXVISE_API_READ_TIMEOUT`` (default 30 s): a read waits that long
  for one, then gets 503 with Retry-After (the computation goes on and is cached);
  ``FIXVISE_API_READ_PENDING`` (8) computations queued at most and
  ``FIXVISE_API_READ_WAITING`` (16) requests waiting at most, beyond which 503 at once.
- ``FIXVISE_MAX_WORK``: kits and parts whose estimated enumeration work is above
  this are refused with 422 (:mod:`enumerator.budget`).
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from db.settings import database_url
from enumerator.budget import DEFAULT_MAX_WORK, max_work_from_env
from fixvise.errors import SettingsError

_HEX64 = re.compile(r"^[0-9a-f]{64}$")
TRUE = {"1", "true", "yes", "on"}
FALSE = {"0", "false", "no", "off", ""}


def hash_key(key: str) -> str:
    """The stored form of an API key: its SHA-256 hex digest."""
    return hashlib.sha256(key.encode("utf-8")).hexdigest()


def _digests(raw: str | None, name: str) -> frozenset[str]:
    out = set()
    for tok in re.split(r"[\s,]+", (raw or "").strip()):
        if not tok:
            continue
        t = tok.lower()
        if not _HEX64.match(t):
            raise SettingsError(f"{name}: {tok[:12]!r}... is not a SHA-256 hex digest")
        out.add(t)
    return frozenset(out)


def _bool(raw: str | None, name: str, default: bool) -> bool:
    if raw is None:
        return default
    v = raw.strip().lower()
    if v in TRUE:
        return True
    if v in FALSE:
        return False
    raise SettingsError(f"{name}: expected true or false, got {raw!r}")


def _int(raw: str | None, name: str, default: int) -> int:
    if raw is None or not raw.strip():
        return default
    try:
        v = int(raw)
    except ValueError:
        raise SettingsError(f"{name}: expected a whole number, got {raw!r}") from None
    if v < 1:
        raise SettingsError(f"{name}: must be at least 1, got {v}")
    return v


def _seconds(raw: str | None, name: str, default: float) -> float:
    if raw is None or not raw.strip():
        return default
    try:
        v = float(raw)
    except ValueError:
        raise SettingsError(f"{name}: expected a number of seconds, got {raw!r}") from None
    if not v > 0 or v == float("inf"):
        raise SettingsError(f"{name}: must be a positive number of seconds, got {raw!r}")
    return v


@dataclass(frozen=True)
class ApiSettings:
    database_url: str
    write_key_hashes: frozenset[str] = field(default_factory=frozenset)
    read_key_hashes: frozenset[str] = field(default_factory=frozenset)
    open_reads: bool = False
    max_body_bytes: int = 1 << 20
    max_upload_bytes: int = 8 << 20
    jobs_backend: str = "local"
    drop_root: Path | None = None
    max_page: int = 200
    migrate_schema: bool | None = None  # None: the store's default (embedded or empty)
    max_work: float = DEFAULT_MAX_WORK
    read_workers: int = 2
    read_timeout: float = 30.0
    read_pending: int = 8
    read_waiting: int = 16

    @classmethod
    def from_env(
        cls, environ: Mapping[str, str] | None = None, *, db_url: str | None = None
    ) -> ApiSettings:
        env = os.environ if environ is None else environ
        backend = env.get("FIXVISE_JOBS_BACKEND", "local").strip() or "local"
        if backend not in ("local", "celery"):
            raise SettingsError(f"FIXVISE_JOBS_BACKEND: 'local' or 'celery', got {backend!r}")
        drop = env.get("FIXVISE_DROP_ROOT")
        return cls(
            database_url=database_url(db_url, env),
            write_key_hashes=_digests(
                env.get("FIXVISE_API_KEYS_SHA256"), "FIXVISE_API_KEYS_SHA256"
            ),
            read_key_hashes=_digests(
                env.get("FIXVISE_API_READ_KEYS_SHA256"), "FIXVISE_API_READ_KEYS_SHA256"
            ),
            open_reads=_bool(env.get("FIXVISE_API_OPEN_READS"), "FIXVISE_API_OPEN_READS", False),
            max_body_bytes=_int(
                env.get("FIXVISE_API_MAX_BODY_BYTES"), "FIXVISE_API_MAX_BODY_BYTES", 1 << 20
            ),
            max_upload_bytes=_int(
                env.get("FIXVISE_API_MAX_UPLOAD_BYTES"), "FIXVISE_API_MAX_UPLOAD_BYTES", 8 << 20
            ),
            jobs_backend=backend,
            drop_root=Path(drop).resolve() if drop else None,
            max_work=max_work_from_env(env),
            read_workers=_int(env.get("FIXVISE_API_READ_WORKERS"), "FIXVISE_API_READ_WORKERS", 2),
            read_timeout=_seconds(
                env.get("FIXVISE_API_READ_TIMEOUT"), "FIXVISE_API_READ_TIMEOUT", 30.0
            ),
            read_pending=_int(env.get("FIXVISE_API_READ_PENDING"), "FIXVISE_API_READ_PENDING", 8),
            read_waiting=_int(env.get("FIXVISE_API_READ_WAITING"), "FIXVISE_API_READ_WAITING", 16),
        )
