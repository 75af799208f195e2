"""Settings: where the store lives.

:func:`database_url` is the one place that reads ``FIXVISE_DATABASE_URL``; callers
(CLI commands, jobs) call it once and pass the URL down. ``--db URL`` overrides it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import platformdirs

ENV_VAR = "FIXVISE_DATABASE_URL"
APP_NAME = "fixvise"


def default_database_path() -> Path:
    """The embedded store: a SQLite file in the user's data directory."""
    return Path(platformdirs.user_data_dir(APP_NAME, appauthor=False)) / "fixvise.sqlite3"


def default_database_url() -> str:
    return f"sqlite:///{default_database_path()}"


def database_url(override: str | None = None, environ: Mapping[str, str] | None = None) -> str:
    """The database URL: ``override`` (``--db URL``), else the setting, else the default."""
    if override:
        return override
    env = os.environ if environ is None else environ
    return env.get(ENV_VAR) or default_database_url()


def is_default_url(url: str) -> bool:
    return url == default_database_url()


def ensure_default_directory(url: str) -> None:
    """Create the user's data directory when ``url`` is the embedded default."""
    if is_default_url(url):
        default_database_path().parent.mkdir(parents=True, exist_ok=True)
