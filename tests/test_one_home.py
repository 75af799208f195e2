"""Each concept has one home (issue 14): the fixture types, the primary metric, the
ranking order and the settings are stated once, and what restated them derives from that statement.

Each check changes the statement in a fresh interpreter (a new fixture type, another
primary metric, a counted settings read) and looks at what follows from it, so a copy
that stayed behind fails here.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from ranking.registry import METRICS, STORED_NAMES

ROOT = Path(__file__).resolve().parents[1]

DERIVED = """
import json
import enumerator.fixture_types as ft
import ranking.registry as reg

ft.FIXTURE_TYPES["III"] = (3, (False, False, False, False))  # a new type, stated once
reg.PRIMARY = "ball"  # another primary metric

from db.models import LayoutRow
from fixvise.settings import Settings
from jobs.pipeline import job_options
from api.app import create_app

check = [str(c.sqltext) for c in LayoutRow.__table__.constraints if c.name == "ck_layouts_type"]
schema = create_app(Settings()).openapi()
params = schema["paths"]["/api/parts/{name}/fixtures"]["get"]["parameters"]
by = {p["name"]: p["schema"] for p in params}
types = [s.get("enum") for s in by["type"]["anyOf"] if "enum" in s]
print(json.dumps({
    "check": check,
    "api_types": types,
    "api_metric": by["metric"].get("default"),
    "job_metric": job_options(Settings())["metric"],
}))
"""


def _run(code: str, *args: str) -> str:
    out = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def test_fixture_types_and_primary_metric_are_derived_from_their_statement() -> None:
    got = json.loads(_run(DERIVED))
    assert got["check"] == ["type IN ('I', 'II', 'III')"]
    assert got["api_types"] == [["I", "II", "III"]]
    assert got["api_metric"] == "ball"
    assert got["job_metric"] == "ball"


def test_the_viewer_names_no_metric_of_its_own() -> None:
    """The viewer takes its metric list and default from GET /api/metrics."""
    html = (ROOT / "api" / "static" / "viewer.html").read_text(encoding="utf-8")
    assert "/api/metrics" in html
    for m in METRICS:
        for text in (f'"{m}"', f"metrics.{m}", f"forces.{m}", STORED_NAMES[m]):
            assert text not in html, text


def test_the_viewer_names_no_fixture_type_of_its_own(tmp_path: Path) -> None:
    """The viewer takes the fixture types from GET /api/fixture-types (FIXTURE_TYPES)."""
    from conftest_api import settings_for
    from fastapi.testclient import TestClient

    from api.app import create_app
    from db.migrate import upgrade
    from enumerator.fixture_types import FIXTURE_TYPES

    url = f"sqlite:///{tmp_path / 'types.sqlite3'}"
    upgrade(url)

    html = (ROOT / "api" / "static" / "viewer.html").read_text(encoding="utf-8")
    assert "/api/fixture-types" in html
    for t in FIXTURE_TYPES:
        for text in (f"Type {t} ", f'"Type {t}"', f"type_{t.lower()}"):
            assert text not in html, text
    with TestClient(create_app(settings_for(url))) as client:
        got = client.get("/api/fixture-types").json()["types"]
    assert [t["name"] for t in got] == list(FIXTURE_TYPES)
    assert [t["count"] for t in got] == ["type_i", "type_ii"]  # SPEC 8's counts fields


ORDER = """
import json
import numpy as np
import ranking.worst as rw

rw.best_first = lambda value, ranked: np.arange(len(value))[::-1]  # another order

from api.app import _best_first
from ranking.metrics import order

value = np.array([3.0, 1.0, np.nan, 2.0])
ok = ~np.isnan(value)
w = rw.WorstCase(value, np.zeros((4, 3)), np.zeros((4, 4)), None, np.zeros(4, dtype=int), ok,
                 rw.empty_reasons(4))
print(json.dumps({
    "ranking": order({"com": w}, "com")[0].tolist(),
    "api": _best_first({"com": value}, "com")[0].tolist(),
}))
"""


def test_the_ranking_order_is_stated_once() -> None:
    """ranking.metrics.order (fixvise rank, result files) and the API's stored-value
    listings take their order from ranking.worst.best_first."""
    got = json.loads(_run(ORDER))
    assert got == {"ranking": [3, 2, 1, 0], "api": [3, 2, 1, 0]}


def test_the_ranking_order_is_put_in_words_once() -> None:
    """A ranked result's ``ranking.order`` and ``fixvise rank``'s table say the order in
    the words of Ranking.order_text, written nowhere else."""
    packages = ("api", "db", "enumerator", "fixvise", "formats", "jobs", "ranking", "viz")
    homes = [
        str(p.relative_to(ROOT))
        for pkg in packages
        for p in sorted((ROOT / pkg).rglob("*.py"))
        if "unranked last" in p.read_text(encoding="utf-8")
    ]
    assert homes == ["ranking/worst.py"]


WORKER = """
import celery
import fixvise.settings as fs

calls = []
real = fs.load_settings
fs.load_settings = lambda *a, **k: calls.append(1) or real(*a, **k)
celery.Celery.worker_main = lambda self, argv=None: None  # not started here
import fixvise.commands.plan_cmd as plan_cmd

plan_cmd._serve_store = lambda: "fixvise.test"  # no store is bound here
from fixvise.cli import main

assert main(["worker"]) == 0
print(len(calls))
"""


def test_fixvise_worker_reads_the_settings_once() -> None:
    assert _run(WORKER) == "1"
