"""CSV and XLSX export of the configuration, fixture and plan tables (issue 17)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from fixvise.cli import main
from ranking.ids import fixture_id

REPO = Path(__file__).resolve().parent.parent
KIT = REPO / "examples" / "kits" / "metric-10.json"
PARTS = [REPO / "examples" / "parts" / f"{p}.json" for p in ("wedge", "lbracket")]


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    d = tmp_path_factory.mktemp("results")
    out = []
    for part in PARTS:
        f = d / f"{part.stem}.result.json"
        assert main(["enumerate", str(part), "--kit", str(KIT), "--out", str(f)]) == 0
        out.append(f)
    return out


@pytest.mark.parametrize("suffix", [".csv", ".xlsx"])
def test_rank_writes_the_configuration_table(
    results: list[Path], tmp_path: Path, suffix: str
) -> None:
    table, ranked_file = tmp_path / f"c{suffix}", tmp_path / "ranked.json"
    args = ["rank", str(results[0]), "--table", str(table), "--out", str(ranked_file)]
    assert main(args) == 0
    frame = pd.read_csv(table) if suffix == ".csv" else pd.read_excel(table)
    ranked = json.loads(ranked_file.read_text())
    assert len(frame) == ranked["counts"]["configurations"]
    assert list(frame.columns[:4]) == ["rank", "fixture_id", "key", "type"]
    assert {"theta [rad]", "theta [deg]", "x [mm]", "gap_x [mm]", "F_com", "F_ball"} <= set(
        frame.columns
    )
    best = ranked["configurations"][0]
    row = frame.iloc[0]
    assert row["key"] == best["key"] and row["fixture_id"] == fixture_id(ranked["kit"], best["key"])
    assert row["theta [deg]"] == pytest.approx(math.degrees(best["theta"]))
    assert row["F_com"] == pytest.approx(best["metrics"]["com"]["value"])


def test_family_plan_writes_plan_moves_and_unfixturable_sheets(
    results: list[Path], tmp_path: Path, capsys
) -> None:
    table = tmp_path / "plan.xlsx"
    args = ["family", "plan", "--kit", str(KIT), *map(str, results), "--json"]
    assert main([*args, "--table", str(table)]) == 0
    doc = json.loads(capsys.readouterr().out)
    sheets = pd.read_excel(table, sheet_name=None)
    assert list(sheets) == ["plan", "moves", "unfixturable"]
    plan = sheets["plan"]
    assert sorted(plan["part"]) == sorted(p.stem for p in PARTS)
    keys = [f["key"] for f in doc["plan"]["fixtures"]]
    assert list(dict.fromkeys(plan["key"])) == keys
    assert "sigma [mm]" in plan.columns and "fixture_id" in plan.columns
    assert set(sheets["moves"]["action"]) <= {"insert", "remove"}


def test_family_shared_csv_and_a_bad_suffix(results: list[Path], tmp_path: Path, capsys) -> None:
    table = tmp_path / "shared.csv"
    args = ["family", "shared", "--kit", str(KIT), *map(str, results)]
    assert main([*args, "--table", str(table)]) == 0
    shared = pd.read_csv(table)
    assert set(shared["part"]) <= {p.stem for p in PARTS}
    assert (tmp_path / "shared.unfixturable.csv").exists()
    capsys.readouterr()
    assert main([*args, "--table", str(tmp_path / "t.ods")]) == 2
    assert "must end in .csv or .xlsx" in capsys.readouterr().err
