"""The one settings object: its table of variables, the documentation of each, and that
no other module reads the environment."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from fixvise.errors import SettingsError
from fixvise.settings import VARIABLES, Settings, load_settings

REPO = Path(__file__).resolve().parents[1]
PRODUCTION = ("fixvise", "enumerator", "ranking", "formats", "db", "jobs", "api", "viz")


def documented() -> dict[str, str]:
    """``deploy/README.md``'s settings table: variable -> its default cell."""
    text = (REPO / "deploy" / "README.md").read_text(encoding="utf-8")
    section = text.split("## Settings", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `(FIXVISE_[A-Z0-9_]+)` \| ([^|]*) \|", section, re.M)
    return dict(rows)


def shown(value: Any) -> str | None:
    """How the table writes a default, or None where it says it in words."""
    if (
        value is None
        or isinstance(value, frozenset)
        or (not isinstance(value, bool) and value == 0)
    ):
        return None
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, float):
        return "`" + f"{value:g}".replace("e+", "e") + "`"
    return f"`{value}`"


def test_every_variable_is_documented_once_with_its_default() -> None:
    table = documented()
    assert sorted(table) == sorted(v.name for v in VARIABLES)
    defaults = Settings()
    for var in VARIABLES:
        if var.field == "visibility_timeout":  # derived from the hard time limit
            assert "FIXVISE_TASK_TIME_LIMIT" in table[var.name]
            continue
        if var.field == "database_url":  # the user's data directory: said in words
            continue
        want = shown(getattr(getattr(defaults, var.section), var.field))
        if want is not None:
            assert want in table[var.name], (var.name, want, table[var.name])


def test_each_variable_sets_its_field() -> None:
    env = {
        "FIXVISE_DATABASE_URL": "sqlite:///x.db",
        "FIXVISE_MAX_WORK": "2e9",
        "FIXVISE_FAMILY_TIME_LIMIT": "7",
        "FIXVISE_CHUNK_ITEMS": "3",
        "FIXVISE_API_READ_WORKERS": "4",
        "FIXVISE_DROP_ROOT": "drops",
        "FIXVISE_KIT": "",  # empty: unset
    }
    s = load_settings(env)
    assert s.store.database_url == "sqlite:///x.db"
    assert (s.limits.max_work, s.limits.family_time_limit) == (2e9, 7.0)
    assert s.jobs.chunk_items == 3 and s.jobs.kit is None
    assert s.api.read_workers == 4 and s.api.drop_root == Path("drops").resolve()
    assert s.with_(chunk_items=5).jobs.chunk_items == 5
    with pytest.raises(TypeError):
        s.with_(no_such_setting=1)


@pytest.mark.parametrize(
    "var",
    [v for v in VARIABLES if v.parse.__name__ not in ("_text", "_path")],
    ids=lambda v: v.name,
)
def test_a_bad_value_is_refused_naming_its_variable(var: Any) -> None:
    with pytest.raises(SettingsError, match=var.name):
        load_settings({var.name: "garbage-value"})


def test_one_family_time_limit() -> None:
    from ranking.options import DEFAULT_TIME_LIMIT

    assert Settings().limits.family_time_limit == DEFAULT_TIME_LIMIT


def test_no_other_module_reads_the_environment() -> None:
    readers = []
    for package in PRODUCTION:
        for path in (REPO / package).rglob("*.py"):
            rel = path.relative_to(REPO).as_posix()
            text = path.read_text(encoding="utf-8")
            if rel != "fixvise/settings.py" and re.search(r"os\.environ|getenv\(", text):
                readers.append(rel)
    assert readers == []


def test_the_sections_are_the_settings_fields() -> None:
    from dataclasses import fields

    from fixvise.settings import SECTION_OF, SECTIONS

    assert [f.name for f in fields(Settings)] == list(SECTIONS)
    assert len(SECTION_OF) == sum(len(fields(c)) for c in SECTIONS.values())  # unique names
