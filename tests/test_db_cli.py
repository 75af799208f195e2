"""``fixvise db ...`` end to end on a SQLite file (the commands are backend-blind)."""

# ruff: noqa: E402  (conftest_db is registered for assertion rewriting before its import)
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import pytest

pytest.register_assert_rewrite("conftest_db")

from conftest_db import K1, KIT_DICT, hand_result, rectangle

from db.migrate import head_revision
from fixvise.cli import COMMANDS
from fixvise.commands import db_cmd
from fixvise.settings import load_settings

pytest_plugins = ["conftest_db"]


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    parser = argparse.ArgumentParser(prog="fixvise")
    db_cmd.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["db", *argv])
    args.settings = load_settings()  # what fixvise.cli.main reads once
    code = args.func(args)
    out, err = capsys.readouterr()
    return code, out, err


def _write(path: Path, value: Any) -> Path:
    path.write_text(json.dumps(value))
    return path


def test_listed_in_commands() -> None:
    assert db_cmd in COMMANDS


def test_db_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    url = f"sqlite:///{tmp_path / 'cli.sqlite3'}"
    code, _, err = run(capsys, "fixtures", "plate", "--db", url)
    assert code == 2 and "part 'plate' is not in the store" in err  # a new file is initialised

    code, out, _ = run(capsys, "upgrade", "--db", url)
    assert code == 0 and f"at migration {head_revision()}" in out

    part = rectangle("plate")
    part_file = _write(tmp_path / "part.json", {"name": "plate", "outer": part.to_dict()["outer"]})
    kit_file = _write(tmp_path / "kit.json", KIT_DICT)
    result_file = _write(tmp_path / "plate.result.json", hand_result(part))

    def store(*files: Path) -> tuple[int, str, str]:
        return run(capsys, "store", *map(str, files), "--db", url)

    code, out, _ = store(part_file, kit_file, result_file)
    assert code == 0 and "3 fixtures (2 Type I, 1 Type II), 5 configurations, 5 new" in out
    code, out, _ = store(part_file, kit_file, result_file)
    assert code == 0 and "already planned" in out

    code, out, _ = run(capsys, "fixtures", "plate", "--db", url, "--json", "--limit", "1")
    page = json.loads(out)
    assert page["counts"]["fixtures"] == 3 and len(page["fixtures"]) == 1
    assert page["fixtures"][0]["key"] == K1 and page["next_after"] == K1
    code, out, _ = run(capsys, "fixtures", "plate", "--db", url, "--kit", str(kit_file))
    assert code == 0 and "3 fixtures" in out and "+14.324" in out and "theta [deg]" in out

    other = rectangle("other", w=90)
    other_file = _write(
        tmp_path / "other.json", {"name": "other", "outer": other.loops[0].tolist()}
    )
    res = hand_result(other)
    res["configurations"] = [c for c in res["configurations"] if c["key"] == K1]
    res["counts"] = {"fixtures": 1, "type_i": 1, "type_ii": 0, "configurations": 2}
    other_result = _write(tmp_path / "other.result.json", res)
    assert (
        run(capsys, "store", str(other_file), str(kit_file), str(other_result), "--db", url)[0] == 0
    )

    code, out, _ = run(capsys, "shared", "plate", "other", "--db", url, "--json")
    shared = json.loads(out)
    assert [(x["key"], x["n_parts"]) for x in shared["layouts"]] == [(K1, 2)]
    code, out, _ = run(capsys, "shared", "plate", "other", "--db", url)
    assert "1 layouts shared" in out

    empty = _write(tmp_path / "empty.result.json", {**res, "configurations": [], "counts": None})
    lonely = _write(tmp_path / "lonely.json", {"name": "lonely", "outer": [[0, 0], [5, 0], [0, 5]]})
    code, _, err = store(lonely, kit_file, empty)
    assert code == 2 and "is for part 'other'" in err
    empty = _write(tmp_path / "empty.result.json", {"part": "lonely", "configurations": []})
    assert store(lonely, kit_file, empty)[0] == 0
    code, out, _ = run(
        capsys, "family", "fam", "plate", "other", "lonely", "--kit", str(kit_file), "--db", url
    )
    assert code == 0
    code, out, _ = run(capsys, "unfixtured", "fam", "--db", url, "--json")
    assert [p["part"] for p in json.loads(out)["parts"]] == ["lonely"]

    code, _, err = run(capsys, "fixtures", "nope", "--db", url)
    assert code == 2 and "'nope' is not in the store" in err
    code, _, err = run(capsys, "upgrade", "--db", "mysql://x@y/z")
    assert code == 2 and "unsupported backend" in err


def test_upgrade_default_and_setting(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("FIXVISE_DATABASE_URL", raising=False)
    code, out, _ = run(capsys, "upgrade")
    assert code == 0 and str(tmp_path / "xdg") in out
    assert list((tmp_path / "xdg").rglob("fixvise.sqlite3"))
    url = f"sqlite:///{tmp_path / 'from-setting.sqlite3'}"
    monkeypatch.setenv("FIXVISE_DATABASE_URL", url)
    code, out, _ = run(capsys, "upgrade")
    assert code == 0 and "from-setting.sqlite3" in out
