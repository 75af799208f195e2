"""``fixvise rank --db``: a stored part revision ranked, its metrics stored (issue 5).

A temporary SQLite store holds the fast enumeration of ``wedge`` with the metric-10 kit
(well under a second); the stored metrics must equal the file-mode ranking.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import select

from db.migrate import upgrade
from db.models import MetricRow
from db.queries import current_revision_id, list_fixtures
from db.store import find_kit, open_store, store_result
from enumerator.plan import enumerate_part
from fixvise.cli import main
from fixvise.io import write_json_atomic
from formats.jsonfile import load_kit, load_part
from formats.spec8 import build_result
from ranking.registry import DEFAULT_METRICS, STORED_NAMES

ROOT = Path(__file__).resolve().parents[1]
KIT = ROOT / "examples" / "kits" / "metric-10.json"
PART = ROOT / "examples" / "parts" / "wedge.json"


@pytest.fixture(scope="module")
def stored(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path]:
    """(URL of a store with wedge planned, the same result as a file)."""
    d = tmp_path_factory.mktemp("rank_db")
    url = f"sqlite:///{d / 'store.sqlite3'}"
    upgrade(url)
    part, kit = load_part(PART), load_kit(KIT)
    result = build_result(part, kit, enumerate_part(part, kit, "fast"))
    store_result(url, part, kit, result)
    write_json_atomic(d / "wedge.result.json", result)
    return url, d / "wedge.result.json"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["rank", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _by_pose(ranked: dict[str, Any], name: str) -> dict[tuple[str, float], float]:
    return {(c["key"], c["theta"]): c["metrics"][name]["value"] for c in ranked["configurations"]}


def _stored_values(url: str) -> dict[str, dict[tuple[str, float], float]]:
    """Stored metric values by name, then by (key, theta) of the configuration."""
    with open_store(url) as store, store.session() as s:
        rev = current_revision_id(s, "wedge")
        kit_id = find_kit(s, load_kit(KIT))
        assert rev is not None and kit_id is not None
        pose = {
            p.configuration_id: (f.key, p.theta)
            for f in list_fixtures(s, rev, kit_id, limit=10_000).fixtures
            for p in f.poses
        }
        out: dict[str, dict[tuple[str, float], float]] = {}
        for cid, name, value in s.execute(
            select(MetricRow.configuration_id, MetricRow.name, MetricRow.value)
        ):
            out.setdefault(name, {})[pose[cid]] = value
    return out


def _same(a: dict[tuple[str, float], float], b: dict[tuple[str, float], float]) -> None:
    assert a.keys() == b.keys()
    for k, v in a.items():
        assert math.isclose(v, b[k], rel_tol=1e-9), k


def test_rank_db_stores_the_file_mode_metrics(
    stored: tuple[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    url, result_file = stored
    code, out, _ = run(capsys, str(result_file), "--json")
    assert code == 0
    by_file = json.loads(out)

    code, out, err = run(capsys, "--db", url, "--part", "wedge", "--kit", str(KIT), "--json")
    assert code == 0, err
    by_db = json.loads(out)
    n = 377 * len(DEFAULT_METRICS)  # 377 configurations, each default metric
    assert f"stored {n} new metric(s) of {n}" in err
    assert by_db["ranking"] == by_file["ranking"]
    assert by_db["counts"] == by_file["counts"]
    assert [c["rank"] for c in by_db["configurations"]] == list(range(1, 378))
    assert all("_index" not in c for c in by_db["configurations"])

    values = _stored_values(url)
    assert set(values) == {STORED_NAMES[m] for m in DEFAULT_METRICS}
    for name in DEFAULT_METRICS:
        _same(_by_pose(by_db, name), _by_pose(by_file, name))
        _same(values[STORED_NAMES[name]], _by_pose(by_file, name))

    # again, by kit id and with the table: nothing new is stored, the table is the same
    code, out_db, err = run(capsys, "--db", url, "--part", "wedge", "--kit", "1")
    assert code == 0 and f"stored 0 new metric(s) of {n}" in err
    code, out_file, _ = run(capsys, str(result_file))
    assert code == 0
    assert out_db.splitlines()[:2] == out_file.splitlines()[:2]


def test_rank_db_bad_input(
    stored: tuple[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url, result_file = stored
    older = f"sqlite:///{tmp_path / 'older.sqlite3'}"
    upgrade(older, "0001")
    cases: list[tuple[list[str], str]] = [
        (["--db", url, "--part", "nope"], "part 'nope' is not in the store"),
        ([str(result_file), "--db", url, "--part", "wedge"], "not both or neither"),
        ([], "not both or neither"),
        (["--db", url], "--db needs --part"),
        ([str(result_file), "--part", "wedge"], "--part and --kit need --db"),
        (["--db", url, "--part", "wedge", "--kit", "99"], "kit 99 is not in the store"),
        (
            ["--db", f"sqlite:///{tmp_path / 'empty.sqlite3'}", "--part", "wedge"],
            "part 'wedge' is not in the store",  # a new file is initialised, then read
        ),
        (["--db", older, "--part", "wedge"], "run 'fixvise db upgrade --db URL'"),
    ]
    for argv, message in cases:
        code, out, err = run(capsys, *argv)
        assert code == 2 and message in err, (argv, err)
        assert out == ""
