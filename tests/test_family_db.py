"""``fixvise family shared|plan --db --family``: the same queries on stored parts (issue 6).

A temporary SQLite store holds the fast enumerations of ``plate-with-hole`` and
``wedge`` with the metric-10 kit; ``lbracket`` is registered but never planned. The
stored family's output must equal the file mode's on the same results, and a member
without a completed run is unfixturable, "not planned with this kit".
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from db.migrate import upgrade
from db.store import (
    add_family_members,
    create_family,
    open_store,
    register_part_revision,
    store_result,
)
from enumerator.plan import enumerate_part
from fixvise.cli import main
from fixvise.io import write_json_atomic
from formats.jsonfile import load_kit, load_part
from formats.spec8 import build_result

ROOT = Path(__file__).resolve().parents[1]
KIT = ROOT / "examples" / "kits" / "metric-10.json"
PARTS = ("plate-with-hole", "wedge")  # the store lists members by name


@pytest.fixture(scope="module")
def stored(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, list[Path]]:
    """(URL of the store, the planned parts' results as files, in name order)."""
    d = tmp_path_factory.mktemp("family_db")
    url = f"sqlite:///{d / 'store.sqlite3'}"
    upgrade(url)
    kit = load_kit(KIT)
    files = []
    for name in PARTS:
        part = load_part(ROOT / "examples" / "parts" / f"{name}.json")
        result = build_result(part, kit, enumerate_part(part, kit, "fast"))
        store_result(url, part, kit, result)
        files.append(d / f"{name}.result.json")
        write_json_atomic(files[-1], result)
    with open_store(url) as store, store.unit_of_work() as s:
        register_part_revision(s, load_part(ROOT / "examples" / "parts" / "lbracket.json"))
        add_family_members(s, create_family(s, "pair"), list(PARTS))
        add_family_members(s, create_family(s, "three"), [*PARTS, "lbracket"])
        create_family(s, "empty")
    return url, files


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["family", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _file_mode(
    capsys: pytest.CaptureFixture[str], files: list[Path], *argv: str
) -> tuple[int, str, str]:
    return run(capsys, *argv, "--kit", str(KIT), *map(str, files))


def _doc(out: str) -> Any:
    return json.loads(out)


@pytest.mark.parametrize("query", ["shared", "plan"])
def test_stored_family_equals_file_mode(
    stored: tuple[str, list[Path]], capsys: pytest.CaptureFixture[str], query: str
) -> None:
    url, files = stored
    for extra in ([], ["--json"], ["--metric", "ball", "--json"]):
        code, by_file, _ = _file_mode(capsys, files, query, *extra)
        assert code == 0
        code, by_db, err = run(capsys, query, "--db", url, "--family", "pair", *extra)
        assert code == 0, err
        assert by_db == by_file
        assert "2 planned member(s), 0 not planned" in err
    doc = _doc(by_db)
    assert doc["shared"] and doc["plan"]["fixtures"] and doc["plan"]["unfixturable"] == []


def test_unplanned_member_is_unfixturable(
    stored: tuple[str, list[Path]], capsys: pytest.CaptureFixture[str]
) -> None:
    url, files = stored
    code, out, _ = _file_mode(capsys, files, "plan", "--json")
    assert code == 0
    pair = _doc(out)
    code, out, err = run(capsys, "plan", "--db", url, "--family", "three", "--kit", str(KIT))
    assert code == 0 and "2 planned member(s), 1 not planned" in err
    assert "plan for 3 part(s)" in out
    assert "cannot be fixtured: lbracket: not planned with this kit" in out

    code, out, _ = run(capsys, "plan", "--db", url, "--family", "three", "--kit", "1", "--json")
    assert code == 0
    doc = _doc(out)
    assert doc["shared"] == []
    assert doc["plan"]["fixtures"] == pair["plan"]["fixtures"]
    assert doc["plan"]["moves"] == pair["plan"]["moves"]
    assert doc["plan"]["unfixturable"] == [
        {"part": "lbracket", "reason": "not planned with this kit"}
    ]

    code, out, _ = run(capsys, "shared", "--db", url, "--family", "three")
    assert code == 0
    assert "3 part(s)" in out and "hold all 3" in out
    assert "no fixture holds every part" in out
    assert "cannot be fixtured: lbracket: not planned with this kit" in out


def test_stored_family_bad_input(
    stored: tuple[str, list[Path]], capsys: pytest.CaptureFixture[str]
) -> None:
    url, files = stored
    cases: list[tuple[list[str], str]] = [
        (["plan", "--db", url, "--family", "nope"], "family 'nope' is not in the store"),
        (["shared", "--db", url, "--family", "empty"], "give --kit"),
        (["plan", "--db", url, "--family", "empty", "--kit", "1"], "has no members"),
        (["plan", "--db", url, "--family", "pair", "--kit", "7"], "kit 7 is not in the store"),
        (["plan", "--db", url, "--family", "pair", str(files[0])], "not both"),
        (["plan", "--db", url], "--db needs --family"),
        (["plan", "--family", "pair", "--kit", str(KIT), str(files[0])], "--family needs --db"),
        (["plan", str(files[0])], "--kit KIT.json is required"),
        (["plan"], "or --db with --family"),
    ]
    for argv, message in cases:
        code, out, err = run(capsys, *argv)
        assert code == 2 and message in err, (argv, err)
        assert out == ""
