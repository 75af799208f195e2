"""Every setting of fixvise: read from the environment once, here, and passed down.

:func:`load_settings` is called once by each entry point (the command line, the Celery
app, the notebook's :func:`fixvise.store`) and the :class:`Settings` is handed on; no
other module reads ``os.environ``. The pure layers (:mod:`enumerator`, :mod:`ranking`)
never see it: they receive the values they need (a work limit, a time limit) as
arguments. This module imports nothing of the project but :mod:`fixvise.errors` and
:mod:`ranking.options` (both light), so every layer above the pure ones may import it.

Sections: :attr:`Settings.store` (where the store lives), :attr:`Settings.limits`
(limits the pure layers are given), :attr:`Settings.jobs` (the planning pipeline) and
:attr:`Settings.api` (``fixvise serve``). :data:`VARIABLES` is the one table of
environment variables; ``deploy/README.md`` documents each of them (a test keeps the
two the same). An empty variable counts as unset.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from enumerator.tolerance import DXF_CHORD_MM
from fixvise.errors import SettingsError
from formats import PROFILE_LAYER
from ranking.options import DEFAULT_TIME_LIMIT

APP_NAME = "fixvise"
DATABASE_URL_VAR = "FIXVISE_DATABASE_URL"
MAX_WORK_VAR = "FIXVISE_MAX_WORK"
WRITE_KEYS_VAR = "FIXVISE_API_KEYS_SHA256"
READ_KEYS_VAR = "FIXVISE_API_READ_KEYS_SHA256"
#: candidate quartets (:mod:`enumerator.budget`); the largest part in the examples and
#: benchmarks needs ~1.1e10
DEFAULT_MAX_WORK = 1e14
DEFAULT_BROKER = "redis://127.0.0.1:6379/0"
#: seconds between a task's hard time limit and its redelivery: no live task is handed
#: out twice, and a dead worker's task is taken up soon after it would have been killed
VISIBILITY_MARGIN = 120.0
BACKENDS = ("local", "celery")


# --------------------------------------------------------------------------- the store


def default_database_path() -> Path:
    """The embedded store: a SQLite file in the user's data directory."""
    import platformdirs

    return Path(platformdirs.user_data_dir(APP_NAME, appauthor=False)) / "fixvise.sqlite3"


def default_database_url() -> str:
    return f"sqlite:///{default_database_path()}"


def is_default_url(url: str) -> bool:
    return url == default_database_url()


def ensure_default_directory(url: str) -> None:
    """Create the user's data directory when ``url`` is the embedded default."""
    if is_default_url(url):
        default_database_path().parent.mkdir(parents=True, exist_ok=True)


def hash_key(key: str) -> str:
    """The stored form of an API key (what the key settings hold): its SHA-256 hex digest."""
    return hashlib.sha256(key.encode("utf-8")).hexdigest()


# --------------------------------------------------------------------------- sections


@dataclass(frozen=True)
class StoreSettings:
    database_url: str = field(default_factory=default_database_url)


@dataclass(frozen=True)
class Limits:
    """Limits that the enumerator and the family planner receive as arguments."""

    max_work: float = DEFAULT_MAX_WORK  # parts estimated above this are refused (budget)
    family_time_limit: float = DEFAULT_TIME_LIMIT  # seconds for a family's plan MILPs


@dataclass(frozen=True)
class JobSettings:
    broker_url: str = DEFAULT_BROKER
    kit: str | None = None  # path of the default kit JSON
    inbox: str | None = None  # folder of PLM drops (nightly scan)
    profile_layer: str = PROFILE_LAYER
    chord_tol_mm: float = DXF_CHORD_MM
    chunk_items: int = 8  # work items of the fast enumerator per chunk task
    workers: int = 0  # local runner processes (0: the number of CPUs)
    # broker: seconds before an unacked task (its worker died) is redelivered; by default
    # the hard time limit plus VISIBILITY_MARGIN (load_settings derives it)
    visibility_timeout: float = 1800.0 + VISIBILITY_MARGIN
    task_soft_time_limit: float = 1500.0
    task_time_limit: float = 1800.0
    max_retries: int = 5
    retry_backoff_max: float = 120.0
    scan_schedule: str = "0 2 * * *"  # crontab (min hour dom month dow) or seconds
    worker_concurrency: int = 0  # Celery worker processes (0: the number of CPUs)


@dataclass(frozen=True)
class ApiSettings:
    write_key_hashes: frozenset[str] = frozenset()
    read_key_hashes: frozenset[str] = frozenset()
    open_reads: bool = False
    max_body_bytes: int = 1 << 20
    max_upload_bytes: int = 8 << 20
    jobs_backend: str = "local"
    drop_root: Path | None = None  # None: drop planning over HTTP is refused
    read_workers: int = 2
    read_timeout: float = 30.0
    read_pending: int = 8
    read_waiting: int = 16
    # not environment variables: set by the caller (tests, benchmarks)
    max_page: int = 200
    migrate_schema: bool | None = None  # None: the store's default (embedded or empty)


@dataclass(frozen=True)
class Settings:
    store: StoreSettings = field(default_factory=StoreSettings)
    limits: Limits = field(default_factory=Limits)
    jobs: JobSettings = field(default_factory=JobSettings)
    api: ApiSettings = field(default_factory=ApiSettings)

    def with_(self, **changes: Any) -> Settings:
        """These settings with some fields changed, by field name (unique across sections)."""
        by_section: dict[str, dict[str, Any]] = {}
        for name, value in changes.items():
            if name not in SECTION_OF:
                raise TypeError(f"no setting {name!r}")
            by_section.setdefault(SECTION_OF[name], {})[name] = value
        return replace(
            self, **{sec: replace(getattr(self, sec), **kw) for sec, kw in by_section.items()}
        )


SECTIONS: dict[str, type] = {
    "store": StoreSettings,
    "limits": Limits,
    "jobs": JobSettings,
    "api": ApiSettings,
}
#: field name -> the section that holds it
SECTION_OF: dict[str, str] = {f.name: sec for sec, cls in SECTIONS.items() for f in fields(cls)}


# --------------------------------------------------------------------------- parsers
# Each takes the variable's name (or option) and its non-empty value.


def parse_positive(what: str, raw: str, noun: str = "number") -> float:
    """A finite number above zero (``1e14``, ``0.05``)."""
    try:
        v = float(raw)
    except ValueError:
        raise SettingsError(f"{what}={raw!r}: expected a {noun}") from None
    if not math.isfinite(v) or v <= 0:
        raise SettingsError(f"{what}={raw!r}: expected a positive {noun}")
    return v


def parse_max_work(what: str, raw: str) -> float:
    """A work limit as written by a user (``1e14``, ``200000000``)."""
    return parse_positive(what, raw, "number of candidate quartets")


def _seconds(what: str, raw: str) -> float:
    return parse_positive(what, raw, "number of seconds")


def _whole(least: int) -> Callable[[str, str], int]:
    def parse(what: str, raw: str) -> int:
        try:
            v = int(raw)
        except ValueError:
            raise SettingsError(f"{what}={raw!r}: expected a whole number") from None
        if v < least:
            raise SettingsError(f"{what}={raw!r}: must be at least {least}")
        return v

    return parse


def _text(what: str, raw: str) -> str:
    return raw


def _path(what: str, raw: str) -> Path:
    return Path(raw).resolve()


_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


def _bool(what: str, raw: str) -> bool:
    v = raw.strip().lower()
    if v in _TRUE | _FALSE:
        return v in _TRUE
    raise SettingsError(f"{what}={raw!r}: expected true or false")


_HEX64 = re.compile(r"^[0-9a-f]{64}$")


def _digests(what: str, raw: str) -> frozenset[str]:
    out = set()
    for tok in re.split(r"[\s,]+", raw.strip()):
        if tok and not _HEX64.match(tok.lower()):
            raise SettingsError(f"{what}: {tok[:12]!r}... is not a SHA-256 hex digest")
        if tok:
            out.add(tok.lower())
    return frozenset(out)


def _backend(what: str, raw: str) -> str:
    v = raw.strip()
    if v not in BACKENDS:
        raise SettingsError(f"{what}={raw!r}: expected one of {', '.join(BACKENDS)}")
    return v


# --------------------------------------------------------------------------- the table


@dataclass(frozen=True)
class Var:
    """An environment variable: the field it sets and how its value is read."""

    name: str
    field: str
    parse: Callable[[str, str], Any]

    @property
    def section(self) -> str:
        return SECTION_OF[self.field]


VARIABLES: tuple[Var, ...] = (
    Var(DATABASE_URL_VAR, "database_url", _text),
    Var(MAX_WORK_VAR, "max_work", parse_max_work),
    Var("FIXVISE_FAMILY_TIME_LIMIT", "family_time_limit", _seconds),
    Var("FIXVISE_BROKER_URL", "broker_url", _text),
    Var("FIXVISE_KIT", "kit", _text),
    Var("FIXVISE_INBOX", "inbox", _text),
    Var("FIXVISE_SCAN_SCHEDULE", "scan_schedule", _text),
    Var("FIXVISE_PROFILE_LAYER", "profile_layer", _text),
    Var("FIXVISE_CHORD_TOL", "chord_tol_mm", parse_positive),
    Var("FIXVISE_CHUNK_ITEMS", "chunk_items", _whole(1)),
    Var("FIXVISE_WORKERS", "workers", _whole(0)),
    Var("FIXVISE_WORKER_CONCURRENCY", "worker_concurrency", _whole(0)),
    Var("FIXVISE_VISIBILITY_TIMEOUT", "visibility_timeout", _seconds),
    Var("FIXVISE_TASK_SOFT_TIME_LIMIT", "task_soft_time_limit", _seconds),
    Var("FIXVISE_TASK_TIME_LIMIT", "task_time_limit", _seconds),
    Var("FIXVISE_MAX_RETRIES", "max_retries", _whole(0)),
    Var("FIXVISE_RETRY_BACKOFF_MAX", "retry_backoff_max", _seconds),
    Var(WRITE_KEYS_VAR, "write_key_hashes", _digests),
    Var(READ_KEYS_VAR, "read_key_hashes", _digests),
    Var("FIXVISE_API_OPEN_READS", "open_reads", _bool),
    Var("FIXVISE_API_MAX_BODY_BYTES", "max_body_bytes", _whole(1)),
    Var("FIXVISE_API_MAX_UPLOAD_BYTES", "max_upload_bytes", _whole(1)),
    Var("FIXVISE_JOBS_BACKEND", "jobs_backend", _backend),
    Var("FIXVISE_DROP_ROOT", "drop_root", _path),
    Var("FIXVISE_API_READ_WORKERS", "read_workers", _whole(1)),
    Var("FIXVISE_API_READ_TIMEOUT", "read_timeout", _seconds),
    Var("FIXVISE_API_READ_PENDING", "read_pending", _whole(1)),
    Var("FIXVISE_API_READ_WAITING", "read_waiting", _whole(1)),
)


_HANDED: list[Settings] = []


def hand_over(settings: Settings) -> None:
    """An entry point that has read its settings hands them to a module that would
    otherwise read them at import (:mod:`jobs.celery_app`, for ``fixvise worker`` and
    ``fixvise nightly``): the environment is read once on that path too."""
    _HANDED[:] = [settings]


def handed_over() -> Settings | None:
    """The settings an entry point handed over (:func:`hand_over`), if any."""
    return _HANDED[0] if _HANDED else None


def load_settings(environ: Mapping[str, str] | None = None, **overrides: Any) -> Settings:
    """The settings from ``environ`` (default: the process environment), then
    ``overrides`` by field name (a ``None`` override is no override: an unset option)."""
    env = os.environ if environ is None else environ
    values: dict[str, Any] = {}
    for var in VARIABLES:
        raw = env.get(var.name)
        if raw is not None and raw.strip():
            values[var.field] = var.parse(var.name, raw)
    values.update({k: v for k, v in overrides.items() if v is not None})
    if "visibility_timeout" not in values:
        limit = values.get("task_time_limit", JobSettings.task_time_limit)
        values["visibility_timeout"] = limit + VISIBILITY_MARGIN
    s = Settings().with_(**values)
    if s.jobs.task_soft_time_limit >= s.jobs.task_time_limit:
        raise SettingsError(
            "FIXVISE_TASK_SOFT_TIME_LIMIT must be below FIXVISE_TASK_TIME_LIMIT "
            f"({s.jobs.task_soft_time_limit:g} >= {s.jobs.task_time_limit:g})"
        )
    return s
