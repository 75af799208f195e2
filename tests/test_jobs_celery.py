"""Celery integration (issue 7): real Redis, PostgreSQL and worker processes.

The workers are started by ``deploy/local-cluster.sh`` against a PostgreSQL database
of this module's own and a Redis database of its own, with a short broker visibility
timeout so that a task of a killed worker is delivered again within seconds.
Redis or PostgreSQL unreachable: with CI=true the tests fail, otherwise they are
skipped loudly.
"""

# ruff: noqa: E402
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
import uuid
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.register_assert_rewrite("conftest_db")

from conftest_db import _create_pg_database, pg_url_or_skip
from sqlalchemy import func, select

from db.migrate import upgrade
from db.models import DropClaimRow, JobChunkRow, JobPartRow, JobRow, RunRow
from db.reads import stored_result
from db.store import open_store
from enumerator.plan import enumerate_part
from enumerator.result import counts
from fixvise.settings import load_settings
from jobs.demo import write_demo_drop, write_family_drop
from jobs.drop import load_drop, load_part
from jobs.pipeline import Context
from jobs.submit import job_status, submit_drop

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parent.parent
SCRIPT = REPO / "deploy" / "local-cluster.sh"
REDIS_URL = os.environ.get("FIXVISE_TEST_REDIS_URL", "redis://127.0.0.1:6379/11")
VISIBILITY = 4
_LOCK = "fixvise:test-session"


def _claim_redis_db() -> tuple[str, Callable[[], None]]:
    """A Redis database of this test session's own, flushed.

    Two test sessions on one machine (two checkouts at once) sharing a database
    would take each other's tasks and flush each other's queues; each claims one of
    databases 11-15 with ``SET NX`` instead. An explicit FIXVISE_TEST_REDIS_URL is
    used as it is.
    """
    import redis

    if "FIXVISE_TEST_REDIS_URL" in os.environ:
        redis.Redis.from_url(REDIS_URL).flushdb()
        return REDIS_URL, lambda: None
    token = f"{os.getpid()}-{uuid.uuid4()}"
    for db in range(11, 16):
        url = f"redis://127.0.0.1:6379/{db}"
        r = redis.Redis.from_url(url)
        if r.set(_LOCK, token, nx=True, ex=3600):
            r.flushdb()
            r.set(_LOCK, token, ex=3600)

            def release(r: Any = r) -> None:
                if r.get(_LOCK) == token.encode():
                    r.delete(_LOCK)

            return url, release
    pytest.fail("Redis databases 11-15 are all claimed by other test sessions", pytrace=False)


def _redis_or_skip() -> None:
    import redis

    try:
        redis.Redis.from_url(REDIS_URL, socket_connect_timeout=3).ping()
    except Exception as exc:
        reason = f"Redis at {REDIS_URL} is unreachable ({type(exc).__name__}: {exc})"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI=true and {reason}", pytrace=False)
        msg = f"!!! SKIPPING CELERY TESTS: {reason} !!!"
        warnings.warn(msg, stacklevel=2)
        pytest.skip(msg)


class Cluster:
    def __init__(self, url: str, run_dir: Path, broker: str) -> None:
        self.url = url
        self.dir = run_dir
        self.broker = broker
        self.env = {
            **os.environ,
            "FIXVISE_DATABASE_URL": url,
            "FIXVISE_BROKER_URL": broker,
            "FIXVISE_CLUSTER_DIR": str(run_dir),
            "FIXVISE_VISIBILITY_TIMEOUT": str(VISIBILITY),
            "FIXVISE_NO_BEAT": "1",
        }

    def sh(self, *args: str) -> str:
        out = subprocess.run(
            ["bash", str(SCRIPT), *args], env=self.env, capture_output=True, text=True, timeout=120
        )
        assert out.returncode == 0, out.stdout + out.stderr
        return out.stdout

    def pid(self, name: str) -> int:
        return int((self.dir / f"{name}.pid").read_text())

    def log(self, name: str) -> str:
        p = self.dir / f"{name}.log"
        return p.read_text(errors="replace") if p.exists() else ""

    def settings(self, **kw: Any) -> Any:
        return load_settings(
            {"FIXVISE_DATABASE_URL": self.url, "FIXVISE_BROKER_URL": self.broker}, **kw
        )


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    _redis_or_skip()
    base = pg_url_or_skip()
    broker, release = _claim_redis_db()
    url, drop = _create_pg_database(base)
    os.environ["FIXVISE_BROKER_URL"] = broker  # the submitting side (this process)
    c = Cluster(url, tmp_path_factory.mktemp("cluster"), broker)
    try:
        upgrade(url)
        c.sh("start")
        yield c
    finally:
        try:
            c.sh("stop")
        finally:
            drop()
            release()


def _wait(url: str, job_id: str, timeout: float = 150.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        st = job_status(url, job_id)
        if st["status"] in ("done", "failed"):
            return st
        time.sleep(0.3)
    raise AssertionError(f"job {job_id} not done after {timeout} s: {job_status(url, job_id)}")


def _stored(url: str, report: dict[str, Any]) -> dict[str, Any]:
    """Per planned part: its stored configurations (rounded) and F_com values."""
    from db.models import MetricRow

    out = {}
    with open_store(url) as store:
        ctx = Context(store)
        with ctx.read() as s:
            for p in report["parts"]:
                if p["status"] not in ("planned", "skipped"):
                    continue
                kit_id = s.get(RunRow, p["run_id"]).kit_id
                st = stored_result(s, p["revision_id"], kit_id)
                result, ids = st.to_spec(), st.configs.ids.tolist()
                vals = dict(
                    s.execute(
                        select(MetricRow.configuration_id, MetricRow.value).where(
                            MetricRow.configuration_id.in_(ids), MetricRow.name == "F_com"
                        )
                    ).all()
                )
                out[p["part_number"]] = [
                    (
                        c["key"],
                        round(c["theta"], 7),
                        round(c["x"], 6),
                        round(c["y"], 6),
                        round(vals[cid], 6) if cid in vals else None,
                    )
                    for c, cid in zip(result["configurations"], ids, strict=True)
                ]
    return out


def _rounded(v: Any) -> Any:
    if isinstance(v, float):
        return float(f"{v:.9g}")
    if isinstance(v, dict):
        # row ids are each store's own: two stores hold the same rows under other ids
        return {k: _rounded(x) for k, x in v.items() if k not in ("seconds", "configuration_id")}
    if isinstance(v, list):
        return [_rounded(x) for x in v]
    return v


def test_celery_gives_the_local_result_and_skips_a_second_submission(
    cluster: Cluster, tmp_path: Path
) -> None:
    drop = write_demo_drop(tmp_path / "demo")
    job = submit_drop(cluster.url, drop, backend="celery", settings=cluster.settings())
    st = _wait(cluster.url, job)
    assert st["status"] == "done" and st["error"] is None
    r = st["report"]
    assert r["summary"]["planned"] == 4 and r["summary"]["rejected"] == 1
    assert r["families"][0]["plan"]["fixtures"]
    local_url = f"sqlite:///{tmp_path / 'local.sqlite3'}"
    upgrade(local_url)
    local_job = submit_drop(local_url, drop, wait=True, workers=2)
    local = job_status(local_url, local_job)["report"]
    assert _stored(cluster.url, r) == _stored(local_url, local)
    assert _rounded(r["families"][0]["plan"]) == _rounded(local["families"][0]["plan"])

    with open_store(cluster.url) as store, store.session() as s:
        runs = s.scalar(select(func.count()).select_from(RunRow))
    job2 = submit_drop(cluster.url, drop, backend="celery", settings=cluster.settings())
    r2 = _wait(cluster.url, job2)["report"]
    assert r2["summary"]["skipped"] == 4 and r2["summary"]["planned"] == 0
    with open_store(cluster.url) as store, store.session() as s:
        assert s.scalar(select(func.count()).select_from(RunRow)) == runs
        assert (
            s.scalar(
                select(func.count())
                .select_from(JobChunkRow)
                .join(JobPartRow, JobPartRow.id == JobChunkRow.job_part_id)
                .where(JobPartRow.job_id == job2)
            )
            == 0
        )


def _assert_counts(report: dict[str, Any], drop: Path) -> None:
    """Each part's fixture and configuration counts are those of enumerating it here."""
    d = load_drop(drop)
    for p in report["parts"]:
        want = counts(enumerate_part(load_part(d.entries[p["line"] - 2]), d.kit))
        assert (p["fixtures"], p["configurations"]) == (want["fixtures"], want["configurations"])


def _running_chunk(log: str) -> bool:
    """A chunk task received by the worker and not finished yet (solo pool)."""
    import re

    got = re.findall(r"Task fixvise\.enumerate_chunk\[([0-9a-f-]+)\] received", log)
    done = set(re.findall(r"Task fixvise\.enumerate_chunk\[([0-9a-f-]+)\] succeeded", log))
    return any(t not in done for t in got)


@pytest.mark.slow  # the full suite runs it; the per-edit tier leaves it out
def test_sigkill_mid_chunk_loses_and_duplicates_nothing(cluster: Cluster, tmp_path: Path) -> None:
    drop = write_family_drop(tmp_path / "fam", 4, family="KILL")
    settings = cluster.settings(chunk_items=1)
    job = submit_drop(cluster.url, drop, backend="celery", settings=settings)
    deadline = time.monotonic() + 60
    killed = False
    while time.monotonic() < deadline and not killed:
        if _running_chunk(cluster.log("worker1")):
            os.kill(cluster.pid("worker1"), signal.SIGKILL)
            killed = True
        else:
            time.sleep(0.02)
    assert killed, "worker1 never ran a chunk"
    cluster.sh("start")  # worker1 again (worker2 goes on meanwhile)
    st = _wait(cluster.url, job, timeout=180)
    assert st["status"] == "done", st
    r = st["report"]
    assert r["summary"]["planned"] == 4
    _assert_counts(r, drop)
    with open_store(cluster.url) as store, store.session() as s:
        for p in r["parts"]:
            jp = s.scalar(
                select(JobPartRow).where(JobPartRow.job_id == job, JobPartRow.line == p["line"])
            )
            assert jp is not None and jp.n_chunks and jp.n_chunks > 1
            chunks = s.scalar(
                select(func.count())
                .select_from(JobChunkRow)
                .where(JobChunkRow.job_part_id == jp.id)
            )
            assert chunks == jp.n_chunks
            assert (
                s.scalar(
                    select(func.count())
                    .select_from(RunRow)
                    .where(RunRow.part_revision_id == jp.revision_id)
                )
                == 1
            )


def test_racing_scans_claim_a_drop_once(cluster: Cluster, tmp_path: Path) -> None:
    from jobs.nightly import scan

    inbox = tmp_path / "inbox"
    write_demo_drop(inbox / "drop-1")
    write_family_drop(inbox / "_incomplete", 2)  # ignored: still being written
    settings = cluster.settings(inbox=str(inbox))
    barrier = threading.Barrier(4)
    started: list[list[str]] = []

    def one() -> None:
        with open_store(cluster.url) as store:
            barrier.wait()
            ids, _steps = scan(Context(store), settings, backend="celery")
            started.append(ids)

    threads = [threading.Thread(target=one) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert sorted(len(x) for x in started) == [0, 0, 0, 1]
    with open_store(cluster.url) as store, store.session() as s:
        assert s.scalar(select(func.count()).select_from(DropClaimRow)) == 1
        (job_id,) = next(x for x in started if x)
        assert s.get(JobRow, job_id) is not None
    # seen again: nothing changes
    with open_store(cluster.url) as store:
        assert scan(Context(store), settings)[0] == []


def test_a_worker_serves_its_own_store_only(cluster: Cluster, tmp_path: Path) -> None:
    """Two stores on one broker database, workers of store A (the module's) only: a job
    of store B waits in B's queue, untouched, while A's job completes with the right
    counts; a worker of B started later runs it. A task of B sent to A's queue by
    mistake is refused by A's worker (not run on A's rows) and handed on to B's queue."""
    import redis

    from db.identity import store_id
    from jobs.celery_app import app, store_queue

    url_b, drop_b = _create_pg_database(pg_url_or_skip())
    b = Cluster(url_b, tmp_path / "cluster-b", cluster.broker)
    b.env["FIXVISE_CLUSTER_WORKERS"] = "1"
    try:
        upgrade(url_b)
        with open_store(cluster.url) as st:
            sid_a = store_id(st)
        with open_store(url_b) as st:
            sid_b = store_id(st)
        assert sid_a != sid_b and store_queue(sid_a) != store_queue(sid_b)
        queue_b = store_queue(sid_b)
        broker = redis.Redis.from_url(cluster.broker)
        drop = write_family_drop(tmp_path / "fam", 2, family="TWO")
        job_b = submit_drop(url_b, drop, backend="celery", settings=b.settings())
        app.tasks["fixvise.start_job"].apply_async(
            args=[job_b], kwargs={"store": sid_b}, queue=store_queue(sid_a)
        )
        job_a = submit_drop(cluster.url, drop, backend="celery", settings=cluster.settings())
        st_a = _wait(cluster.url, job_a)
        assert st_a["status"] == "done" and st_a["error"] is None, st_a
        assert st_a["report"]["summary"]["planned"] == 2
        _assert_counts(st_a["report"], drop)

        def logs() -> str:
            return cluster.log("worker1") + cluster.log("worker2")

        deadline = time.monotonic() + 60
        while f"is a task of store {sid_b}" not in logs() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert f"is a task of store {sid_b}" in logs() and f"handed on to queue {queue_b}" in logs()
        assert "does not exist" not in logs()
        # B's two start_job tasks (the submitted one, the one handed on) wait for B's worker
        assert broker.llen(queue_b) == 2
        assert job_status(url_b, job_b)["status"] == "queued"
        with open_store(cluster.url) as store, store.session() as s:
            assert s.get(JobRow, job_b) is None

        b.sh("start")
        st_b = _wait(url_b, job_b)
        assert st_b["status"] == "done" and st_b["error"] is None, st_b
        assert st_b["report"]["summary"]["planned"] == 2
        _assert_counts(st_b["report"], drop)
        assert broker.llen(queue_b) == 0
    finally:
        try:
            b.sh("stop")
        finally:
            drop_b()


def test_fixvise_worker_refuses_other_queues() -> None:
    import argparse

    from fixvise.commands.plan_cmd import run_worker
    from fixvise.errors import InputError

    for extra in (["-Q", "fixvise"], ["-Qfixvise"], ["--queues=fixvise"], ["-X", "a"]):
        with pytest.raises(InputError, match="serves its store's queue only"):
            run_worker(argparse.Namespace(celery_args=["--", *extra]))
