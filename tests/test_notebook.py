"""The notebook API (``import fixvise``) and the example notebook that uses it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import fixvise
from fixvise.cli import main
from ranking.ids import fixture_id
from ranking.registry import DEFAULT_METRICS, STORED_NAMES

REPO = Path(__file__).resolve().parent.parent
KIT = REPO / "examples" / "kits" / "metric-10.json"
WEDGE = REPO / "examples" / "parts" / "wedge.json"
LBRACKET = REPO / "examples" / "parts" / "lbracket.json"


def test_enumerate_returns_a_result_with_a_configurations_frame() -> None:
    r = fixvise.enumerate(WEDGE, json.loads(KIT.read_text()))
    assert isinstance(r, fixvise.Result) and r.part == "wedge" and not r.ranked
    frame = r.configurations_frame()
    assert isinstance(frame, pd.DataFrame) and len(frame) == r.counts["configurations"]
    assert list(frame.columns) == ["key", "type", "theta", "x", "y", "gap_x", "pegs"]
    ranked = r.rank()
    best = ranked.configurations_frame()
    assert list(best["rank"][:3]) == [1, 2, 3] and best["F_com"].is_monotonic_increasing
    people = ranked.configurations_frame(for_people=True)
    assert people["fixture_id"][0] == fixture_id(r.kit, best["key"][0])
    assert "theta [deg]" in people.columns and "x [mm]" in people.columns


def test_family_of_results_gives_frames_and_a_sheet(tmp_path: Path) -> None:
    rs = [fixvise.enumerate(p, KIT) for p in (WEDGE, LBRACKET)]
    fam = fixvise.family(rs)
    shared = fam.shared_frame()
    assert set(shared["part"]) == {"wedge", "lbracket"}
    plan = fam.plan_frame()
    assert sorted(plan["part"]) == ["lbracket", "wedge"]
    assert set(fam.moves_frame()["action"]) <= {"insert", "remove"}
    assert fam.unfixturable_frame().empty
    fam.sheet(tmp_path / "plan.html")
    assert "Changeover plan" in (tmp_path / "plan.html").read_text()


def test_store_handle_reads_fixtures_metrics_and_results(tmp_path: Path) -> None:
    db = f"sqlite:///{tmp_path / 's.sqlite3'}"
    with fixvise.store(db, upgrade=True) as st:
        assert st.parts().empty
    assert main(["enumerate", str(WEDGE), "--kit", str(KIT), "--db", db]) == 0
    assert main(["rank", "--db", db, "--part", "wedge"]) == 0
    with fixvise.store(db) as st:
        parts = st.parts()
        assert list(parts["part"]) == ["wedge"] and parts["kits"][0] == [1]
        fixtures = st.fixtures("wedge")
        assert fixtures["F_com"].notna().all() and fixtures["F_com"].is_monotonic_increasing
        result = st.result("wedge")
        assert len(fixtures) == result.counts["configurations"]
        best = result.rank().configurations_frame()
        assert fixtures["F_com"][0] == pytest.approx(best["F_com"][0])
        metrics = st.metrics("wedge")
        stored = {STORED_NAMES[m] for m in DEFAULT_METRICS}
        assert set(metrics["metric"]) == stored and len(metrics) == len(stored) * len(fixtures)


def test_the_example_notebook_runs(tmp_path: Path) -> None:
    env = {**os.environ, "FIXVISE_EXAMPLE_OUT": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, str(REPO / "examples" / "notebook.py")],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("family-plan.html", "family-plan.pdf", "family-plan.csv", "demo-plan.pdf"):
        assert (tmp_path / name).stat().st_size > 0
    assert (tmp_path / "demo-plan.pdf").read_bytes().startswith(b"%PDF")
    plan = pd.read_csv(tmp_path / "family-plan.csv")
    assert {"fixture_id", "theta [deg]", "sigma [mm]"} <= set(plan.columns)
