"""A Celery worker SIGKILLed mid-chunk: time from the kill to the job's end, rows lost or doubled.

Runs ``deploy/local-cluster.sh`` (two solo workers, no beat) against a PostgreSQL database
of its own and Redis database 10, with the shipped rule for redelivery: no
``FIXVISE_VISIBILITY_TIMEOUT``, so it follows the hard time limit plus 120 s
(``fixvise/settings.py``). With the shipped limit (1800 s) that is 1,920 s; ``--time-limit T``
(default 60) runs the same rule with a hard limit of T seconds (soft: 0.8 T), so that the
figure takes minutes. It submits a generated family with one work item per chunk,
kills worker1 while it runs a chunk, starts it again, and waits for the job. Then it
checks every part's stored counts against an in-process enumeration and that each
revision has exactly one run (nothing lost, nothing doubled).

    .venv/bin/python benchmarks/sigkill.py [--time-limit 60] [--parts 4] [--pg URL]

Loopback only; it stops its workers and drops its database at the end.
"""

from __future__ import annotations

import argparse
import os
import secrets
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
BROKER = "redis://127.0.0.1:6379/10"
# jobs.celery_app takes its broker from the environment when it is first imported
os.environ["FIXVISE_BROKER_URL"] = BROKER

from sqlalchemy import create_engine, func, select, text  # noqa: E402
from sqlalchemy.engine import make_url  # noqa: E402
from sqlalchemy.pool import NullPool  # noqa: E402

from db.migrate import upgrade  # noqa: E402
from db.models import ConfigurationRow, JobPartRow, RunRow  # noqa: E402
from db.store import open_store  # noqa: E402
from enumerator.plan import enumerate_part  # noqa: E402
from enumerator.result import counts  # noqa: E402
from fixvise.settings import load_settings  # noqa: E402
from jobs.demo import write_family_drop  # noqa: E402
from jobs.drop import load_drop, load_part  # noqa: E402
from jobs.submit import job_status, submit_drop  # noqa: E402

SCRIPT = ROOT / "deploy" / "local-cluster.sh"


def _running_chunk(log: str) -> bool:
    import re

    got = re.findall(r"Task fixvise\.enumerate_chunk\[([0-9a-f-]+)\] received", log)
    done = set(re.findall(r"Task fixvise\.enumerate_chunk\[([0-9a-f-]+)\] succeeded", log))
    return any(t not in done for t in got)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pg", default="postgresql+psycopg://postgres@127.0.0.1:5432/test")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--parts", type=int, default=4)
    args = ap.parse_args()

    import redis

    redis.Redis.from_url(BROKER).flushdb()
    admin = create_engine(make_url(args.pg), isolation_level="AUTOCOMMIT", poolclass=NullPool)
    name = f"fixvise_sigkill_{secrets.token_hex(4)}"
    with admin.connect() as c:
        c.execute(text(f'CREATE DATABASE "{name}"'))
    url = make_url(args.pg).set(database=name).render_as_string(hide_password=False)
    limits = {
        "FIXVISE_TASK_TIME_LIMIT": f"{args.time_limit:g}",
        "FIXVISE_TASK_SOFT_TIME_LIMIT": f"{0.8 * args.time_limit:g}",
    }
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "cluster"
        env = {
            **{k: v for k, v in os.environ.items() if k != "FIXVISE_VISIBILITY_TIMEOUT"},
            **limits,
            "FIXVISE_DATABASE_URL": url,
            "FIXVISE_BROKER_URL": BROKER,
            "FIXVISE_CLUSTER_DIR": str(run_dir),
            "FIXVISE_NO_BEAT": "1",
        }

        def sh(*a: str) -> None:
            subprocess.run(["bash", str(SCRIPT), *a], env=env, check=True, capture_output=True)

        try:
            upgrade(url)
            settings = load_settings(
                {"FIXVISE_DATABASE_URL": url, "FIXVISE_BROKER_URL": BROKER, **limits},
                chunk_items=1,
            )
            print(
                f"time limits: soft {settings.jobs.task_soft_time_limit:g} s, hard "
                f"{settings.jobs.task_time_limit:g} s; visibility timeout "
                f"{settings.jobs.visibility_timeout:g} s (hard limit + 120 s)"
            )
            sh("start")
            drop = write_family_drop(Path(tmp) / "fam", args.parts, family="KILL")
            t_submit = time.monotonic()
            job = submit_drop(url, drop, backend="celery", settings=settings)
            log = run_dir / "worker1.log"
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                if log.exists() and _running_chunk(log.read_text(errors="replace")):
                    break
                time.sleep(0.02)
            else:
                for w in ("worker1", "worker2"):
                    f = run_dir / f"{w}.log"
                    tail = f.read_text(errors="replace")[-1500:] if f.exists() else "(no log)"
                    print(f"--- {w}.log (end)\n{tail}", file=sys.stderr)
                print("worker1 never ran a chunk", file=sys.stderr)
                return 1
            os.kill(int((run_dir / "worker1.pid").read_text()), signal.SIGKILL)
            t_kill = time.monotonic()
            sh("start")  # worker1 again; worker2 went on meanwhile
            while True:
                st = job_status(url, job)
                if st["status"] in ("done", "failed"):
                    break
                if time.monotonic() - t_kill > settings.jobs.visibility_timeout + 600:
                    print(f"job not done {time.monotonic() - t_kill:.0f} s after the kill")
                    return 1
                time.sleep(0.5)
            t_done = time.monotonic()
            print(f"job {st['status']}: killed {t_kill - t_submit:.1f} s after submit")
            print(f"kill -> job done: {t_done - t_kill:.1f} s")
            d = load_drop(drop)
            lost = doubled = 0
            with open_store(url) as store, store.session() as s:
                for p in st["report"]["parts"]:
                    want = counts(enumerate_part(load_part(d.entries[p["line"] - 2]), d.kit))
                    jp = s.scalar(
                        select(JobPartRow).where(
                            JobPartRow.job_id == job, JobPartRow.line == p["line"]
                        )
                    )
                    assert jp is not None
                    runs = s.scalar(
                        select(func.count())
                        .select_from(RunRow)
                        .where(RunRow.part_revision_id == jp.revision_id)
                    )
                    rows = s.scalar(
                        select(func.count())
                        .select_from(ConfigurationRow)
                        .where(ConfigurationRow.part_revision_id == jp.revision_id)
                    )
                    diff = int(rows or 0) - int(want["configurations"])
                    lost += max(0, -diff)
                    doubled += max(0, diff) + max(0, int(runs or 0) - 1)
                    print(
                        f"  {p['part_number']}: {rows} configurations stored, "
                        f"{want['configurations']} enumerated in-process, {runs} run(s), "
                        f"{jp.n_chunks} chunks"
                    )
            print(f"rows lost: {lost}, rows or runs doubled: {doubled}")
            return 0 if st["status"] == "done" and lost == doubled == 0 else 1
        finally:
            sh("stop")
            with admin.connect() as c:
                c.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
            admin.dispose()


if __name__ == "__main__":
    raise SystemExit(main())
