"""The jobs' settings: read from the environment once, here, and passed down.

Every setting is an environment variable (deploy/README.md has the table). Code
below :mod:`jobs` never reads ``os.environ``: the CLI, the Celery app and the local
runner call :func:`load_settings` once and hand the :class:`Settings` on.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, replace
from typing import Any

from db.settings import database_url
from enumerator.budget import DEFAULT_MAX_WORK, ENV_MAX_WORK, parse_max_work
from fixvise.errors import InputError

DEFAULT_BROKER = "redis://127.0.0.1:6379/0"
#: seconds between a task's hard time limit and its redelivery: no live task is handed
#: out twice, and a dead worker's task is taken up soon after it would have been killed
VISIBILITY_MARGIN = 120.0


@dataclass(frozen=True)
class Settings:
    database_url: str
    broker_url: str = DEFAULT_BROKER
    kit: str | None = None  # FIXVISE_KIT: path of the default kit JSON
    inbox: str | None = None  # FIXVISE_INBOX: folder of PLM drops (nightly scan)
    profile_layer: str = "PROFILE"
    chord_tol_mm: float = 0.05
    chunk_items: int = 8  # work items of the fast enumerator per chunk task
    workers: int = 0  # local runner processes (0: the number of CPUs)
    # broker: seconds before an unacked task (its worker died) is redelivered; by default
    # the hard time limit plus VISIBILITY_MARGIN (load_settings derives it)
    visibility_timeout: float = 1800.0 + 120.0
    task_soft_time_limit: float = 1500.0
    task_time_limit: float = 1800.0
    max_retries: int = 5
    retry_backoff_max: float = 120.0
    scan_schedule: str = "0 2 * * *"  # crontab (min hour dom month dow) or seconds
    worker_concurrency: int = 0  # Celery worker processes (0: the number of CPUs)
    family_time_limit: float = 20.0  # seconds for the changeover-plan MILP
    max_work: float = DEFAULT_MAX_WORK  # parts estimated above this are rejected (budget)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def with_(self, **changes: Any) -> Settings:
        return replace(self, **changes)


#: environment variable -> (field, parser)
ENV: dict[str, str] = {
    "FIXVISE_DATABASE_URL": "database_url",
    "FIXVISE_BROKER_URL": "broker_url",
    "FIXVISE_KIT": "kit",
    "FIXVISE_INBOX": "inbox",
    "FIXVISE_PROFILE_LAYER": "profile_layer",
    "FIXVISE_CHORD_TOL": "chord_tol_mm",
    "FIXVISE_CHUNK_ITEMS": "chunk_items",
    "FIXVISE_WORKERS": "workers",
    "FIXVISE_VISIBILITY_TIMEOUT": "visibility_timeout",
    "FIXVISE_TASK_SOFT_TIME_LIMIT": "task_soft_time_limit",
    "FIXVISE_TASK_TIME_LIMIT": "task_time_limit",
    "FIXVISE_MAX_RETRIES": "max_retries",
    "FIXVISE_RETRY_BACKOFF_MAX": "retry_backoff_max",
    "FIXVISE_SCAN_SCHEDULE": "scan_schedule",
    "FIXVISE_WORKER_CONCURRENCY": "worker_concurrency",
    "FIXVISE_FAMILY_TIME_LIMIT": "family_time_limit",
    ENV_MAX_WORK: "max_work",
}


def _parse(name: str, field: str, raw: str) -> Any:
    kind = type(getattr(Settings("x"), field))
    if field in ("kit", "inbox"):
        return raw or None
    if field == "max_work":
        return parse_max_work(raw, name)
    if kind is int:
        try:
            v = int(raw)
        except ValueError:
            raise InputError(f"{name}={raw!r}: expected a whole number") from None
        if v < 0 or (field == "chunk_items" and v < 1):
            raise InputError(f"{name}={raw!r}: out of range")
        return v
    if kind is float:
        try:
            f = float(raw)
        except ValueError:
            raise InputError(f"{name}={raw!r}: expected a number") from None
        if not math.isfinite(f) or f <= 0:
            raise InputError(f"{name}={raw!r}: expected a positive number")
        return f
    if not raw:
        raise InputError(f"{name} is set but empty")
    return raw


def load_settings(environ: Mapping[str, str] | None = None, **overrides: Any) -> Settings:
    """The settings from ``environ`` (default: the process environment) and overrides."""
    env = os.environ if environ is None else environ
    values: dict[str, Any] = {"database_url": database_url(None, env)}
    for name, field in ENV.items():
        if field == "database_url":
            continue
        raw = env.get(name)
        if raw is not None:
            values[field] = _parse(name, field, raw)
    values.update({k: v for k, v in overrides.items() if v is not None})
    if "visibility_timeout" not in values:
        limit = values.get("task_time_limit", Settings("x").task_time_limit)
        values["visibility_timeout"] = limit + VISIBILITY_MARGIN
    s = Settings(**values)
    if s.task_soft_time_limit >= s.task_time_limit:
        raise InputError(
            "FIXVISE_TASK_SOFT_TIME_LIMIT must be below FIXVISE_TASK_TIME_LIMIT "
            f"({s.task_soft_time_limit:g} >= {s.task_time_limit:g})"
        )
    return s
