"""Two processes ingesting overlapping chunks at the same time: no duplicates, nothing lost."""

# ruff: noqa: E402  (conftest_db is registered for assertion rewriting before its import)
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

pytest.register_assert_rewrite("conftest_db")

from conftest_db import kit, rectangle
from sqlalchemy import func, select, text
from sqlalchemy.orm import Session
from sqlalchemy.pool import NullPool
from synthetic import synthetic_configurations

from db.engine import make_engine
from db.keys import theta_code
from db.migrate import current_revision, head_revision
from db.models import ConfigurationRow, LayoutRow
from db.queries import integrity_problems
from db.store import register_kit, register_part_revision, start_run

pytest_plugins = ["conftest_db"]

ROOT = Path(__file__).resolve().parents[1]
TOTAL, SEED = 12_000, 11

CHILD = r"""
import json, os, sys, time
from db.engine import make_engine
from db.ingest import ingest_chunks
from synthetic import synthetic_configurations
url, run_id, start, stop, chunk, reverse, go, total, seed = sys.argv[1:10]
configs = synthetic_configurations(int(total), seed=int(seed))[int(start):int(stop)]
chunks = [configs[k:k + int(chunk)] for k in range(0, len(configs), int(chunk))]
if reverse == "1":
    chunks.reverse()
engine = make_engine(url)
with engine.connect():
    pass
deadline = time.time() + 60
while not os.path.exists(go) and time.time() < deadline:
    time.sleep(0.005)
st = ingest_chunks(engine, int(run_id), chunks)
print(json.dumps([st.received, st.inserted]))
"""

UPGRADE_CHILD = r"""
import os, sys, time
from db.migrate import upgrade
url, go = sys.argv[1:3]
while not os.path.exists(go):
    time.sleep(0.005)
upgrade(url)
"""


def _spawn(code: str, *args: Any) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}
    return subprocess.Popen(
        [sys.executable, "-c", code, *map(str, args)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(procs: list[subprocess.Popen[str]]) -> list[str]:
    outs = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        outs.append(out)
    return outs


def _overlapping_ingest(url: str, tmp_path: Path) -> None:
    engine = make_engine(url, poolclass=NullPool)
    try:
        with Session(engine) as s, s.begin():
            rev = register_part_revision(s, rectangle("shared-part"))
            kit_id = register_kit(s, kit())
            runs = [start_run(s, rev.id, kit_id), start_run(s, rev.id, kit_id)]
        go = tmp_path / "go"
        # A: [0, 8000) ascending in chunks of 500; B: [4000, 12000) descending in 700s
        procs = [
            _spawn(CHILD, url, runs[0], 0, 8000, 500, 0, go, TOTAL, SEED),
            _spawn(CHILD, url, runs[1], 4000, TOTAL, 700, 1, go, TOTAL, SEED),
        ]
        time.sleep(1.0)  # both imported and connected
        go.touch()
        (a_recv, a_new), (b_recv, b_new) = (json.loads(o) for o in _finish(procs))
        assert (a_recv, b_recv) == (8000, 8000)
        assert a_new + b_new == TOTAL  # every row inserted by exactly one of them
        assert a_new >= 4000 and b_new >= 4000  # each has a range the other never touches

        expected = {
            (c["key"], theta_code(c["theta"])) for c in synthetic_configurations(TOTAL, seed=SEED)
        }
        assert len(expected) == TOTAL
        with Session(engine) as s:
            rows = s.execute(
                select(LayoutRow.key, ConfigurationRow.theta_urad).join(
                    LayoutRow, LayoutRow.id == ConfigurationRow.layout_id
                )
            ).all()
            assert len(rows) == TOTAL  # no duplicates
            assert {(k, t) for k, t in rows} == expected  # nothing lost
            n_layouts = s.scalar(select(func.count()).select_from(LayoutRow))
            assert n_layouts == len({k for k, _ in expected})
            assert integrity_problems(s).ok
    finally:
        engine.dispose()


@pytest.mark.integration
def test_two_processes_postgresql(fresh_pg_url: str, tmp_path: Path) -> None:
    _overlapping_ingest(fresh_pg_url, tmp_path)


def test_two_processes_sqlite(fresh_sqlite_url: str, tmp_path: Path) -> None:
    _overlapping_ingest(fresh_sqlite_url, tmp_path)


@pytest.mark.integration
def test_concurrent_upgrades_postgresql(empty_pg_url: str, tmp_path: Path) -> None:
    go = tmp_path / "go"
    procs = [_spawn(UPGRADE_CHILD, empty_pg_url, go) for _ in range(3)]
    time.sleep(0.8)
    go.touch()
    _finish(procs)
    engine = make_engine(empty_pg_url, poolclass=NullPool)
    try:
        assert current_revision(engine) == head_revision()
        with engine.connect() as c:
            assert c.execute(text("SELECT count(*) FROM alembic_version")).scalar() == 1
    finally:
        engine.dispose()
