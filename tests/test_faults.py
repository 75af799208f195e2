"""Clean errors on faults (issue 15): an unreachable or missing database, ids beyond
bigint, absurd coordinates, NUL bytes. Real servers where a server is involved."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from fixvise.cli import EXIT_NO_DATABASE, main
from fixvise.settings import Settings

pytest_plugins = ["conftest_db", "conftest_api"]

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"
WEDGE = str(EXAMPLES / "parts" / "wedge.json")
KIT = str(EXAMPLES / "kits" / "metric-10.json")


def _closed_port() -> int:
    """A loopback port nothing listens on (connecting to it is refused)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _commands(url: str) -> list[list[str]]:
    return [
        ["plan", str(EXAMPLES / "drop-demo"), "--db", url],
        ["enumerate", WEDGE, "--kit", KIT, "--db", url],
        ["db", "upgrade", "--db", url],
        ["db", "fixtures", "wedge", "--db", url],
        ["rank", "--db", url, "--part", "wedge", "--kit", KIT],
        ["family", "plan", "--db", url, "--family", "f"],
        ["show", "--db", url, "--part", "wedge", "--kit", KIT],
        ["serve", "--db", url, "--port", str(_closed_port())],
    ]


def test_unreachable_database_is_one_line_and_exit_3(capsys: pytest.CaptureFixture[str]) -> None:
    port = _closed_port()
    url = f"postgresql+psycopg://postgres@127.0.0.1:{port}/test"
    want = f"fixvise: error: cannot reach the database at 127.0.0.1:{port}: connection refused\n"
    for argv in _commands(url):
        assert main(argv) == EXIT_NO_DATABASE, argv
        assert capsys.readouterr().err == want, argv


def test_missing_database_names_it(capsys: pytest.CaptureFixture[str]) -> None:
    from conftest_db import pg_url_or_skip
    from sqlalchemy.engine import make_url

    base = make_url(pg_url_or_skip())
    url = base.set(database="fixvise_no_such_database").render_as_string(hide_password=False)
    for argv in _commands(url)[:3]:
        assert main(argv) == EXIT_NO_DATABASE, argv
        err = capsys.readouterr().err
        assert err == (
            f"fixvise: error: cannot reach the database at {base.host}:{base.port or 5432}: "
            'database "fixvise_no_such_database" does not exist\n'
        ), argv


def test_unopenable_sqlite_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "no" / "such" / "dir" / "x.sqlite3"
    assert main(["enumerate", WEDGE, "--kit", KIT, "--db", f"sqlite:///{path}"]) == 3
    err = capsys.readouterr().err
    assert (
        err
        == f"fixvise: error: cannot reach the database at {path}: unable to open database file\n"
    )


def test_exit_status_is_documented_and_the_console_script_returns_it() -> None:
    url = f"postgresql+psycopg://postgres@127.0.0.1:{_closed_port()}/test"
    help_text = subprocess.run(
        [sys.executable, "-m", "fixvise.cli", "--help"], capture_output=True, text=True
    ).stdout
    assert "exit status:" in help_text and "3    the database cannot be reached" in help_text
    r = subprocess.run(
        [sys.executable, "-m", "fixvise.cli", "db", "upgrade", "--db", url],
        capture_output=True,
        text=True,
    )
    assert r.returncode == EXIT_NO_DATABASE
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


# ----------------------------------------------------------------- HTTP: ids beyond bigint

HUGE = "99999999999999999999"  # > 2**63 - 1


@pytest.mark.parametrize("backend", ["sqlite", "pg"])
def test_ids_beyond_bigint_are_bad_input_not_500(
    backend: str, request: pytest.FixtureRequest, make_client: object
) -> None:
    from conftest_api import WRITE

    url = request.getfixturevalue("sqlite_api_url" if backend == "sqlite" else "pg_api_url")
    client = make_client(url)  # type: ignore[operator]
    for path in (
        f"/api/configurations/{HUGE}",
        f"/api/configurations/{HUGE}/picture.svg",
        f"/api/kits/{HUGE}",
        f"/api/parts/wedge/fixtures?kit={HUGE}",
        f"/api/families/trio/shared?kit={HUGE}",
        f"/api/families/trio/plan?kit={HUGE}",
        f"/api/configurations/-{HUGE}",
    ):
        r = client.get(path)
        assert r.status_code == 422, (path, r.status_code, r.text)
    r = client.post("/api/plan/part", json={"part": "wedge", "kit": int(HUGE)}, headers=WRITE)
    assert r.status_code == 422, r.text
    assert client.get("/api/configurations/123456789").status_code == 404


# ----------------------------------------------------------------- absurd coordinates


def test_huge_coordinates_name_the_real_problem(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], sqlite_api_url: str, make_client: object
) -> None:
    import json

    from conftest_api import WRITE

    from enumerator.model import parse_part
    from fixvise.errors import InputError

    huge = {"name": "huge", "outer": [[0, 0], [1e300, 0], [0, 1e300]]}
    with pytest.raises(InputError, match=r"outer loop: vertex 1 \(1e\+300, 0\): coordinates too"):
        parse_part(huge)
    far = {"name": "far", "outer": [[1e12, 0], [1e12 + 10, 0], [1e12, 10]]}
    with pytest.raises(InputError, match=r"too large for the tolerance model: the part is 14\.1"):
        parse_part(far)
    parse_part({"name": "near", "outer": [[5000, 0], [5010, 0], [5000, 10]]})  # fine
    path = tmp_path / "huge.json"
    path.write_text(json.dumps(huge))
    assert main(["enumerate", str(path), "--kit", KIT]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "coordinates too large for the tolerance model" in err
    client = make_client(sqlite_api_url)  # type: ignore[operator]
    r = client.post("/api/parts", json=huge, headers=WRITE)
    assert r.status_code == 422 and "tolerance model" in r.json()["detail"]


# ----------------------------------------------------------------- NUL bytes, stored messages


def _with_nul(src: bytes, *, entity: bool) -> bytes:
    """A DXF with a NUL byte: inside its first LWPOLYLINE's name (``entity``) or inside
    a coordinate after the ENTITIES section starts."""
    lines = src.split(b"\n")
    start = next(k for k, ln in enumerate(lines) if ln.strip() == b"ENTITIES")
    for k in range(start, len(lines)):
        s = lines[k].strip()
        if entity and s == b"LWPOLYLINE":
            lines[k] = lines[k].replace(b"LWPOLYLINE", b"LW\x00POLYLINE")
            break
        if not entity and b"." in s and s.replace(b".", b"").lstrip(b"-").isdigit():
            lines[k] = lines[k].replace(b".", b".\x00", 1)
            break
    return b"\n".join(lines)


@pytest.mark.integration
def test_dxf_with_nul_bytes_is_rejected_with_a_clean_message(
    tmp_path: Path, fresh_pg_url: str, capsys: pytest.CaptureFixture[str]
) -> None:
    import json
    import shutil

    drop = tmp_path / "drop"
    shutil.copytree(EXAMPLES / "drop-demo", drop)
    a, b = drop / "DEMO-100_A.dxf", drop / "DEMO-110_A.dxf"
    a.write_bytes(_with_nul(a.read_bytes(), entity=False))
    b.write_bytes(_with_nul(b.read_bytes(), entity=True))
    assert main(["plan", str(drop), "--db", fresh_pg_url, "--json", "--workers", "1"]) == 0
    report = json.loads(capsys.readouterr().out)
    by = {p["part_number"]: p for p in report["parts"]}
    for name in ("DEMO-100", "DEMO-110"):
        reason = by[name]["reason"]
        assert by[name]["status"] == "rejected", by[name]
        assert "\x00" not in reason and "\\x00" in reason, reason
    assert "not a readable DXF file" in by["DEMO-110"]["reason"]
    assert by["DEMO-120"]["status"] == "planned"


@pytest.mark.integration
def test_a_failing_step_stores_the_reason_without_sql(fresh_pg_url: str) -> None:
    from sqlalchemy import text
    from sqlalchemy.exc import DBAPIError

    from db.models import JobPartRow
    from db.store import open_store
    from enumerator.model import parse_part
    from jobs.pipeline import Context, Step, create_part_job, fail_step, job_options

    store = open_store(fresh_pg_url)
    ctx = Context(store)
    part = parse_part({"name": "tri", "outer": [[0, 0], [30, 0], [0, 20]]})
    from enumerator.model import parse_kit

    kit = parse_kit({"lx": 10, "ly": 10, "radii": [2.5]})
    with ctx.write() as s:
        job = create_part_job(
            s, part, kit, job_options(Settings().with_(family_time_limit=5.0)), "local"
        )
        jp_id = s.query(JobPartRow.id).filter(JobPartRow.job_id == job).scalar()
    try:
        with store.session() as s:
            s.execute(text("SELECT CAST(:v AS integer) AS secret_column"), {"v": "12\x00x"})
        raise AssertionError("PostgreSQL took a NUL")
    except DBAPIError as exc:
        assert "secret_column" in str(exc)  # SQLAlchemy's text carries the statement
        fail_step(ctx, Step("ingest_part", (jp_id,)), exc)
    with ctx.read() as s:
        jp = s.get(JobPartRow, jp_id)
        assert jp is not None and jp.status == "failed"
        assert "secret_column" not in (jp.reason or "") and "SELECT" not in (jp.reason or "")
        assert jp.reason and jp.reason.startswith("ingest_part failed: ")
    store.close()


def test_control_characters_in_a_part_name_are_bad_input() -> None:
    from enumerator.model import parse_part
    from fixvise.errors import InputError

    with pytest.raises(InputError, match=r"part 'a\\x00b': the name must not contain control"):
        parse_part({"name": "a\x00b", "outer": [[0, 0], [30, 0], [0, 20]]})


# ----------------------------------------------------------------- the broker is down


def _cli(args: list[str], **env: str) -> subprocess.CompletedProcess[str]:
    import os

    return subprocess.run(
        [sys.executable, "-m", "fixvise.cli", *args],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=300,
    )


@pytest.mark.integration
def test_broker_down_at_submit_leaves_no_orphan_job(fresh_pg_url: str) -> None:
    from sqlalchemy import select

    from db.models import JobFamilyRow, JobPartRow, JobRow
    from db.store import open_store

    port = _closed_port()
    r = _cli(
        ["plan", str(EXAMPLES / "drop-demo"), "--db", fresh_pg_url, "--celery"],
        FIXVISE_BROKER_URL=f"redis://127.0.0.1:{port}/0",
    )
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert r.stderr.startswith(
        f"fixvise: error: cannot reach the broker at 127.0.0.1:{port}: connection refused (job "
    )
    with open_store(fresh_pg_url) as store, store.session() as s:
        (job,) = s.scalars(select(JobRow)).all()
        assert job.status == "failed" and "cannot reach the broker" in (job.error or "")
        assert job.id in r.stderr
        parts = s.scalars(select(JobPartRow)).all()
        assert parts and {p.status for p in parts} <= {"failed", "rejected"}
        assert all(f.status == "failed" for f in s.scalars(select(JobFamilyRow)))


# ----------------------------------------------------------------- the waiting submitter


@pytest.mark.integration
def test_waiting_submitter_survives_terminated_connections(fresh_pg_url: str) -> None:
    """The job's connections are terminated three times while the submitter waits; it
    reconnects (pool pre-ping, bounded retry) and reports the job once it is done."""
    import threading
    import time

    from sqlalchemy import create_engine, text, update
    from sqlalchemy.engine import make_url
    from sqlalchemy.pool import NullPool

    from db.models import JobRow
    from db.store import open_store
    from enumerator.model import parse_kit, parse_part
    from jobs.pipeline import create_part_job, job_options
    from jobs.submit import wait_job

    part = parse_part({"name": "tri", "outer": [[0, 0], [30, 0], [0, 20]]})
    kit = parse_kit({"lx": 10, "ly": 10, "radii": [2.5]})
    with open_store(fresh_pg_url) as store, store.unit_of_work() as s:
        job_id = create_part_job(
            s, part, kit, job_options(Settings().with_(family_time_limit=5.0)), "celery"
        )
    out: dict[str, object] = {}

    def waiter() -> None:
        try:
            out["status"] = wait_job(fresh_pg_url, job_id, timeout=120, poll=0.02, outage=60)
        except BaseException as exc:  # reported below
            out["error"] = exc

    t = threading.Thread(target=waiter)
    t.start()
    name = make_url(fresh_pg_url).database
    admin = create_engine(fresh_pg_url, poolclass=NullPool)
    kill = text(
        "SELECT count(pg_terminate_backend(pid)) FROM pg_stat_activity "
        "WHERE datname = :d AND pid <> pg_backend_pid()"
    )
    killed = 0
    try:
        for _ in range(3):
            n = 0
            while n == 0 and t.is_alive():  # until the waiter holds a connection
                with admin.connect() as c:
                    n = int(c.execute(kill, {"d": name}).scalar() or 0)
                time.sleep(0.05)
            killed += n
            time.sleep(0.2)  # the waiter polls on a dead pooled connection meanwhile
        with admin.begin() as c:
            c.execute(update(JobRow).where(JobRow.id == job_id).values(status="failed"))
    finally:
        t.join(60)
        admin.dispose()
    assert "error" not in out, repr(out.get("error"))
    assert killed >= 3
    assert isinstance(out["status"], dict) and out["status"]["status"] == "failed"


def test_waiting_submitter_gives_up_on_a_lasting_outage() -> None:
    from fixvise.errors import DatabaseUnreachable
    from jobs.submit import wait_job

    port = _closed_port()
    url = f"postgresql+psycopg://postgres@127.0.0.1:{port}/test"
    with pytest.raises(DatabaseUnreachable, match=f"at 127.0.0.1:{port}: connection refused"):
        wait_job(url, "no-such-job", timeout=30, poll=0.01, outage=0.2)


# ----------------------------------------------------------------- duplicate submissions


def test_a_duplicate_submission_reports_in_progress_in_the_other_job(fresh_url: str) -> None:
    from db.models import JobPartRow, JobRow
    from db.store import open_store
    from enumerator.model import parse_kit, parse_part
    from jobs.pipeline import Context, Step, create_part_job, job_options, run_step
    from jobs.report import format_report

    part = parse_part({"name": "tri", "outer": [[0, 0], [30, 0], [0, 20]]})
    kit = parse_kit({"lx": 10, "ly": 10, "radii": [2.5]})
    options = job_options(Settings().with_(family_time_limit=5.0))
    store = open_store(fresh_url)
    ctx = Context(store)

    def submit() -> str:
        with ctx.write() as s:
            return create_part_job(s, part, kit, options, "local")

    def run(steps: list[Step], until: str | None = None) -> list[Step]:
        """Run steps depth-first; stop before the first step named ``until``."""
        todo, held = list(steps), []
        while todo:
            st = todo.pop(0)
            if st.name == until:
                held.append(st)
                continue
            todo.extend(run_step(ctx, st))
        return held

    def outcome(job_id: str) -> tuple[JobRow, JobPartRow]:
        with ctx.read() as s:
            job = s.get(JobRow, job_id)
            jp = s.query(JobPartRow).filter(JobPartRow.job_id == job_id).one()
            assert job is not None
            return job, jp

    try:
        first = submit()
        chunks = run([Step("start_job", (first,))], until="enumerate_chunk")
        assert chunks and outcome(first)[1].status == "enumerating"
        for stage_steps, stage in ((chunks, "rank_part"), (None, None)):
            dup = submit()
            run([Step("start_job", (dup,))])
            job, jp = outcome(dup)
            assert job.status == "done" and jp.status == "skipped"
            assert jp.reason == f"in progress in job {first}: this revision is being planned there"
            text = format_report(job.report or {})
            assert f"tri: in progress in job {first}" in text and "best F_com -" not in text
            if stage_steps is None:
                break
            held = run(stage_steps, until=stage)  # the first job now ranks
            assert held and outcome(first)[1].status == "ranking"
            chunks = held
        run(chunks)
        assert outcome(first)[1].status == "done"
        later = submit()  # once the first job is done, the part is unchanged: skipped
        run([Step("start_job", (later,))])
        job, jp = outcome(later)
        assert jp.status == "skipped" and (jp.reason or "").startswith("unchanged")
        assert "best F_com -" not in format_report(job.report or {})
    finally:
        store.close()


# ----------------------------------------------------------------- interrupted local jobs


@pytest.mark.parametrize("backend", ["sqlite", "pg"])
def test_migration_0003_keeps_every_job_row(
    backend: str, tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    """Changing the jobs' status check rebuilds the table on SQLite; the rows that point
    at jobs (parts, chunks, families, drop claims) survive it."""
    from sqlalchemy import text
    from sqlalchemy.orm import Session

    from db.engine import make_engine, writer
    from db.migrate import upgrade
    from enumerator.model import parse_kit, parse_part
    from jobs.pipeline import create_part_job, job_options

    if backend == "sqlite":
        url = f"sqlite:///{tmp_path / 'm.sqlite3'}"
    else:
        url = request.getfixturevalue("empty_pg_url")
    upgrade(url, "0002")
    engine = make_engine(url)
    part = parse_part({"name": "t", "outer": [[0, 0], [30, 0], [0, 20]]})
    kit = parse_kit({"lx": 10, "ly": 10, "radii": [2.5]})
    try:
        with Session(writer(engine)) as s, s.begin():
            job = create_part_job(
                s,
                part,
                kit,
                job_options(Settings().with_(profile_layer="P", family_time_limit=5.0)),
                "local",
                "F",
            )
            jp = s.execute(text("SELECT id FROM job_parts")).scalar()
            s.execute(
                text(
                    "INSERT INTO job_chunks (job_part_id, chunk_index, configurations, "
                    "finished_at) VALUES (:p, 0, 3, CURRENT_TIMESTAMP)"
                ),
                {"p": jp},
            )
            s.execute(
                text(
                    "INSERT INTO drop_claims (content_key, path, job_id, claimed_at) "
                    "VALUES ('k', '/x', :j, CURRENT_TIMESTAMP)"
                ),
                {"j": job},
            )
        q = text(
            "SELECT (SELECT count(*) FROM job_parts), (SELECT count(*) FROM job_chunks), "
            "(SELECT count(*) FROM job_families), (SELECT job_id FROM drop_claims)"
        )
        with engine.connect() as c:
            before = tuple(c.execute(q).one())
        upgrade(url)
        with engine.begin() as c:
            assert tuple(c.execute(q).one()) == before == (1, 1, 1, job)
            c.execute(text("UPDATE jobs SET status = 'interrupted'"))
    finally:
        engine.dispose()


def _descendants(pid: int) -> set[int]:
    """Processes below ``pid`` (from /proc), e.g. the fork server and the pool workers."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(d.name))
    out, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.slow  # the full suite runs it; the per-edit tier leaves it out
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc")
def test_sigterm_marks_a_local_job_interrupted_and_the_next_plan_resumes_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json
    import os
    import signal
    import time

    from sqlalchemy import func, select

    from db.migrate import upgrade
    from db.models import JobChunkRow, JobPartRow, JobRow
    from db.store import open_store
    from jobs.demo import write_family_drop

    drop = write_family_drop(tmp_path / "drop", 12)
    (drop / "kit.json").write_text((EXAMPLES / "kits" / "metric-8-bounded.json").read_text())
    url = f"sqlite:///{tmp_path / 'plan.sqlite3'}"
    upgrade(url)
    proc = subprocess.Popen(
        [sys.executable, "-m", "fixvise.cli", "plan", str(drop), "--db", url, "--workers", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONWARNINGS": "default"},
    )
    store = open_store(url)
    try:
        chunks = 0
        deadline = time.monotonic() + 300
        while chunks == 0 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)  # until the job is under way: some chunk stored
            with store.session() as s:
                chunks = int(s.scalar(select(func.count()).select_from(JobChunkRow)) or 0)
        below = _descendants(proc.pid)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 130, err
        with store.session() as s:
            (job,) = s.scalars(select(JobRow)).all()
            parts = {p.status for p in s.scalars(select(JobPartRow))}
        assert job.status == "interrupted" and "SIGTERM" in (job.error or "")
        assert parts - {"done"}, "the job ended before it was stopped: nothing was tested"
        assert err.strip().splitlines()[-1] == (
            f"fixvise: interrupted: job {job.id} is interrupted (SIGTERM); "
            "the same fixvise plan resumes it"
        )
        assert "leaked semaphore" not in err and "Traceback" not in err
        deadline = time.monotonic() + 60  # the fork server leaves once its parent is gone
        while any(_alive(p) for p in below) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not [p for p in below if _alive(p)], "pool processes outlived the job"
        # the same drop again: the interrupted job is resumed, not planned afresh
        assert main(["plan", str(drop), "--db", url, "--json", "--workers", "1"]) == 0
        out = capsys.readouterr()
        assert f"fixvise: resuming job {job.id} of this drop (interrupted (SIGTERM)" in out.err
        report = json.loads(out.out)
        assert report["job"] == job.id and report["summary"]["planned"] == 12
        with store.session() as s:
            assert s.scalar(select(func.count()).select_from(JobRow)) == 1
    finally:
        if proc.poll() is None:
            proc.kill()
        store.close()


def test_an_interrupted_job_of_other_files_is_superseded_not_resumed(tmp_path: Path) -> None:
    import shutil

    from sqlalchemy import select

    from db.migrate import upgrade
    from db.models import JobRow
    from db.store import open_store
    from jobs.drop import load_drop
    from jobs.pipeline import create_drop_job, interrupt_job, job_options
    from jobs.submit import submit_drop

    drop = tmp_path / "drop"
    shutil.copytree(EXAMPLES / "drop-demo", drop)
    url = f"sqlite:///{tmp_path / 'plan.sqlite3'}"
    upgrade(url)
    with open_store(url) as store, store.unit_of_work() as s:
        old = create_drop_job(
            s, load_drop(drop), job_options(Settings().with_(family_time_limit=5.0)), "local"
        )
        assert interrupt_job(s, old, "SIGTERM")
    (drop / "DEMO-130_A.json").write_text((drop / "DEMO-130_A.json").read_text() + "\n")
    notes: list[str] = []
    new = submit_drop(url, drop, wait=True, workers=1, notice=notes.append)
    assert new != old
    assert len(notes) == 1 and notes[0].startswith(f"planning afresh in job {new}: job {old}")
    with open_store(url) as store, store.session() as s:
        jobs = {j.id: j for j in s.scalars(select(JobRow))}
    assert jobs[old].status == "failed" and f"superseded by job {new}" in (jobs[old].error or "")
    assert jobs[new].status == "done"


# ----------------------------------------------------------------- broker redelivery


def test_visibility_timeout_follows_the_task_time_limit() -> None:
    from fixvise.errors import InputError
    from fixvise.settings import VISIBILITY_MARGIN, load_settings

    s = load_settings({}).jobs
    assert s.visibility_timeout == s.task_time_limit + VISIBILITY_MARGIN <= 2000
    assert s.visibility_timeout == 1920  # what make_app gives the broker
    # (jobs.celery_app is not imported here: it reads the broker URL once, at import)
    short = load_settings({"FIXVISE_TASK_TIME_LIMIT": "600", "FIXVISE_TASK_SOFT_TIME_LIMIT": "500"})
    assert short.jobs.visibility_timeout == 720
    five = load_settings({"FIXVISE_VISIBILITY_TIMEOUT": "5000"})
    assert five.jobs.visibility_timeout == 5000
    with pytest.raises(InputError, match="FIXVISE_VISIBILITY_TIMEOUT"):
        load_settings({"FIXVISE_VISIBILITY_TIMEOUT": "-1"})


# ----------------------------------------------------------------- /docs offline


def test_docs_pages_need_no_cdn(sqlite_api_url: str, make_client: object) -> None:
    import re

    client = make_client(sqlite_api_url)  # type: ignore[operator]
    for page in ("/docs", "/redoc"):
        r = client.get(page)
        assert r.status_code == 200, page
        assert "cdn." not in r.text and "unpkg" not in r.text and "googleapis" not in r.text
        refs = re.findall(r"""(?:src|href)=['"]([^'"]+)['"]""", r.text)
        refs += re.findall(r"""url: ?['"]([^'"]+)['"]""", r.text)
        assert refs, page
        for ref in refs:
            assert ref.startswith("/"), (page, ref)  # served here, not from the internet
            assert client.get(ref).status_code == 200, (page, ref)
    js = client.get("/static-offline-docs/swagger-ui-bundle.js")
    assert js.status_code == 200 and len(js.content) > 100_000


# ----------------------------------------------------------------- expensive reads


def _forget_metrics(url: str, part: str) -> None:
    """Delete a part's stored metrics (as a part stored by ``fixvise enumerate --db``)."""
    from sqlalchemy import delete, select

    from db.models import ConfigurationRow, MetricRow
    from db.queries import current_revision_id
    from db.store import open_store

    with open_store(url) as store, store.unit_of_work() as s:
        rev = current_revision_id(s, part)
        ids = select(ConfigurationRow.id).where(ConfigurationRow.part_revision_id == rev)
        s.execute(delete(MetricRow).where(MetricRow.configuration_id.in_(ids)))


@pytest.mark.integration
def test_expensive_reads_hold_no_connection_are_bounded_and_health_answers(
    pg_api_url: str, make_client: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A ranking computed for a read runs on the read pool with no pooled connection
    checked out; while it runs /api/health answers, a second expensive read beyond the
    bound is refused at once (503, Retry-After), and identical requests share the one
    computation."""
    import threading

    import api.app as app_module

    started, release = threading.Event(), threading.Event()
    seen: list[int] = []
    calls: list[int] = []
    real_rank = app_module.compute_part_metrics

    def instrumented(*args: Any, **kw: Any) -> Any:
        calls.append(1)
        seen.append(client.app.state.store.engine.pool.checkedout())
        started.set()
        assert release.wait(120)
        return real_rank(*args, **kw)

    monkeypatch.setattr(app_module, "compute_part_metrics", instrumented)
    _forget_metrics(pg_api_url, "wedge")  # so that this read computes them
    client = make_client(  # type: ignore[operator]
        pg_api_url, read_workers=1, read_timeout=60.0, read_pending=1
    )
    answers: dict[str, Any] = {}

    def ask(name: str, path: str) -> None:
        answers[name] = client.get(path)

    slow = [
        threading.Thread(target=ask, args=(f"w{k}", "/api/parts/wedge/fixtures?limit=5"))
        for k in range(3)
    ]
    try:
        slow[0].start()
        assert started.wait(60)
        for t in slow[1:]:
            t.start()
        health = client.get("/api/health")
        assert health.status_code == 200 and health.json() == {"status": "ok"}
        other = client.get("/api/parts/lbracket/fixtures?limit=5")  # beyond the bound
        assert other.status_code == 503 and int(other.headers["retry-after"]) >= 1
        assert "ask again" in other.json()["detail"]
    finally:
        release.set()
        for t in slow:
            t.join(120)
    assert seen and seen[0] == 0  # no connection checked out while ranking ran
    assert [answers[f"w{k}"].status_code for k in range(3)] == [200, 200, 200]
    assert len(calls) == 1  # the three identical requests shared one computation
    r = client.get("/api/parts/wedge/fixtures?limit=5")
    assert r.status_code == 200 and r.json()["fixtures"]


def test_a_read_waits_at_most_the_timeout_and_the_computation_goes_on() -> None:
    import threading

    from api.data import Busy, Cache

    go = threading.Event()
    cache = Cache(workers=1, timeout=0.05)
    released: list[bool] = []
    try:
        with pytest.raises(Busy, match=r"still computing after 0\.05 s") as err:
            cache.compute(
                "k", lambda: 20, lambda x: x + int(go.wait(60)), lambda: released.append(True)
            )
        assert err.value.retry_after == 0.05 and released == [True]
        go.set()
        cache.timeout = 60
        assert cache.compute("k", lambda: 0, lambda x: -1) == 21  # the first computation's
    finally:
        cache.close()


@pytest.mark.integration
def test_a_queued_read_whose_client_disconnects_is_cancelled(
    tmp_path: Path, planned: list[tuple[Any, dict[str, Any]]], monkeypatch: pytest.MonkeyPatch
) -> None:
    """On a real server (uvicorn): a read queued behind another on the read pool is
    dropped when its client closes the connection; its load never runs."""
    import threading
    import time

    import httpx
    import uvicorn
    from conftest_api import populate, settings_for

    import api.app as app_module
    from api.app import create_app
    from db.migrate import upgrade

    url = f"sqlite:///{tmp_path / 'gone.sqlite3'}"
    upgrade(url)
    populate(url, planned)
    release = threading.Event()
    loads: list[int] = []
    real = app_module.reads.stored_configurations

    def blocking(s: Any, rev: int, *args: Any, **kw: Any) -> Any:
        loads.append(rev)
        assert release.wait(120)
        return real(s, rev, *args, **kw)

    monkeypatch.setattr(app_module.reads, "stored_configurations", blocking)
    app = create_app(settings_for(url, read_workers=1, read_timeout=120.0))
    port = _closed_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="error"))
    serving = threading.Thread(target=server.run)
    serving.start()
    cache = app.state.cache
    first: dict[str, Any] = {}

    def until(what: Any) -> None:  # polls the server's state, bounded
        for _ in range(600):
            if what():
                return
            time.sleep(0.05)
        raise AssertionError("the server did not get there")

    def ask_first() -> None:
        first["r"] = httpx.get(f"http://127.0.0.1:{port}/api/parts/wedge/fixtures", timeout=120)

    try:
        until(lambda: server.started)
        asking = threading.Thread(target=ask_first)
        asking.start()
        until(lambda: len(loads) == 1)  # the pool's one worker is busy with wedge
        with socket.create_connection(("127.0.0.1", port)) as sock:
            sock.sendall(b"GET /api/parts/lbracket/fixtures HTTP/1.1\r\nHost: t\r\n\r\n")
            until(lambda: len(cache._pending) == 2)  # lbracket is queued behind it
        until(lambda: len(cache._pending) == 1)  # its client went away: dropped
        release.set()
        asking.join(120)
        assert first["r"].status_code == 200
        # wedge's reads only (its listing, then its contacts for the metrics not
        # stored: the one read both times); lbracket's load never ran
        assert set(loads) == {loads[0]}
    finally:
        release.set()
        server.should_exit = True
        serving.join(30)
