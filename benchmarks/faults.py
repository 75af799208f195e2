"""Faults and bounds of issue 15, measured on this machine (loopback only, bounded).

    .venv/bin/python benchmarks/faults.py [--pg URL] [--parts 12] [--seconds 30]
        [--clients 16] [--sqlite-parts 3]
        [--only refusals outages interrupt storm reads sqlite3]

- ``refusals``: the exploding kits of the issue (hole spacing 1e-6 mm, 2,000 radii,
  100,000 x 100,000 holes) through the library check, ``fixvise enumerate`` (a fresh
  process: start-up included) and ``POST /api/kits``; the time of each and its message.
- ``outages``: ``fixvise plan`` with the database down (a closed loopback port) and with
  the broker down (``--celery``); the one line printed, the exit status, and the jobs
  left queued or running afterwards (none).
- ``interrupt``: a local ``fixvise plan`` of a generated family stopped by SIGTERM once
  its first chunk is stored; the seconds from the signal to exit, the job's status, and
  the next plan of the same drop (it resumes).
- ``storm``: the same family planned into PostgreSQL, served by ``fixvise serve`` on a
  loopback port, and ``--clients`` threads for ``--seconds`` mixing cheap reads
  (``/api/health``, ``/api/parts``) with expensive ones (a part's fixtures, the family's
  shared fixtures and plan); throughput, p50 and p99 per endpoint, answers by status,
  and the longest time a connection of the database stayed idle in a transaction
  (sampled from ``pg_stat_activity`` every 0.2 s).
- ``reads``: clean read throughput on stored data: the family planned into PostgreSQL
  (metrics stored by the job), then ``--clients`` threads for ``--seconds`` asking only
  ``GET /api/parts/{name}/fixtures?limit=50``; throughput, p50 and p99.
- ``sqlite3``: three ``fixvise plan`` processes at once on one SQLite file (a family of
  ``--sqlite-parts`` parts each); "database is locked" in their output, and lost or
  duplicated configuration rows (none).

PostgreSQL: ``--pg`` or ``FIXVISE_TEST_PG_URL`` (default the test server); a database of
the run's own is created and dropped.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import secrets
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

PY = sys.executable
WEDGE = str(REPO / "examples" / "parts" / "wedge.json")
KIT8 = REPO / "examples" / "kits" / "metric-8-bounded.json"
EXPLODING = {
    "spacing 1e-6 mm": {"lx": 1e-6, "ly": 1e-6, "radii": [2.5]},
    "2,000 radii": {"lx": 10, "ly": 10, "radii": [round(0.01 * (k + 1), 2) for k in range(2000)]},
    "100,000 x 100,000 holes": {
        "lx": 10,
        "ly": 10,
        "radii": [2.5],
        "nx": 100_000,
        "ny": 100_000,
    },
}


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _cli(*args: str, **env: str) -> tuple[subprocess.CompletedProcess[str], float]:
    t0 = time.perf_counter()
    r = subprocess.run(
        [PY, "-m", "fixvise.cli", *args],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=600,
        cwd=REPO,
    )
    return r, time.perf_counter() - t0


def refusals(tmp: Path) -> dict[str, Any]:
    from fastapi.testclient import TestClient

    from api.app import create_app
    from db.migrate import upgrade
    from enumerator.budget import check_work, estimate_part
    from enumerator.model import parse_kit, parse_part
    from fixvise.errors import InputError
    from fixvise.settings import DEFAULT_MAX_WORK, Settings, hash_key

    wedge = parse_part(json.loads(Path(WEDGE).read_text()))
    url = f"sqlite:///{tmp / 'api.sqlite3'}"
    upgrade(url)
    settings = Settings().with_(
        database_url=url, write_key_hashes=frozenset({hash_key("k")}), open_reads=True
    )
    out: dict[str, Any] = {}
    with TestClient(create_app(settings)) as client:
        for name, kit in EXPLODING.items():
            row: dict[str, Any] = {}
            t0 = time.perf_counter()
            try:
                k = parse_kit(kit)
                check_work(estimate_part(wedge, k), k, DEFAULT_MAX_WORK, "part 'wedge'")
                row["library"] = "accepted"
            except InputError as exc:
                row["library"] = str(exc)
            row["library_s"] = time.perf_counter() - t0
            path = tmp / "kit.json"
            path.write_text(json.dumps(kit))
            r, sec = _cli("enumerate", WEDGE, "--kit", str(path), "--out", str(tmp / "r.json"))
            row["cli_exit"], row["cli_s"], row["cli"] = r.returncode, sec, r.stderr.strip()
            t0 = time.perf_counter()
            resp = client.post("/api/kits", json=kit, headers={"X-API-Key": "k"})
            row["api_s"] = time.perf_counter() - t0
            row["api_status"], row["api"] = resp.status_code, resp.json().get("detail")
            out[name] = row
    return out


def _jobs_left(url: str) -> dict[str, int]:
    from sqlalchemy import func, select

    from db.models import JobPartRow, JobRow
    from db.store import open_store

    with open_store(url) as store, store.session() as s:
        jobs = dict(s.execute(select(JobRow.status, func.count()).group_by(JobRow.status)).all())
        parts = dict(
            s.execute(select(JobPartRow.status, func.count()).group_by(JobPartRow.status)).all()
        )
    return {f"jobs {k}": int(v) for k, v in jobs.items()} | {
        f"parts {k}": int(v) for k, v in parts.items()
    }


def outages(pg_url: str) -> dict[str, Any]:
    drop = str(REPO / "examples" / "drop-demo")
    down = f"postgresql+psycopg://postgres@127.0.0.1:{_closed_port()}/test"
    r, sec = _cli("plan", drop, "--db", down)
    out: dict[str, Any] = {
        "database down": {"exit": r.returncode, "seconds": sec, "stderr": r.stderr.strip()}
    }
    r, sec = _cli(
        "plan",
        drop,
        "--db",
        pg_url,
        "--celery",
        FIXVISE_BROKER_URL=f"redis://127.0.0.1:{_closed_port()}/0",
    )
    out["broker down"] = {
        "exit": r.returncode,
        "seconds": sec,
        "stderr": r.stderr.strip(),
        "rows after": _jobs_left(pg_url),
    }
    return out


def _family(tmp: Path, parts: int) -> Path:
    from jobs.demo import write_family_drop

    drop = write_family_drop(tmp / "family", parts)
    (drop / "kit.json").write_text(KIT8.read_text())
    return drop


def interrupt(tmp: Path, drop: Path) -> dict[str, Any]:
    from sqlalchemy import func, select

    from db.migrate import upgrade
    from db.models import JobChunkRow, JobRow
    from db.store import open_store

    url = f"sqlite:///{tmp / 'interrupt.sqlite3'}"
    upgrade(url)
    proc = subprocess.Popen(
        [PY, "-m", "fixvise.cli", "plan", str(drop), "--db", url, "--workers", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    store = open_store(url)
    try:
        deadline = time.monotonic() + 300
        while proc.poll() is None and time.monotonic() < deadline:
            with store.session() as s:
                if s.scalar(select(func.count()).select_from(JobChunkRow)):
                    break
            time.sleep(0.05)
        t0 = time.perf_counter()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
        stop_s = time.perf_counter() - t0
        with store.session() as s:
            job = s.scalars(select(JobRow)).one()
            status, job_id = job.status, job.id
    finally:
        if proc.poll() is None:
            proc.kill()
        store.close()
    r, resume_s = _cli("plan", str(drop), "--db", url, "--workers", "2", "--json")
    report = json.loads(r.stdout) if r.returncode == 0 else {}
    return {
        "exit": proc.returncode,
        "seconds from SIGTERM to exit": stop_s,
        "job status": status,
        "stderr": err.strip().splitlines()[-1:],
        "next plan": r.stderr.strip().splitlines()[:1],
        "resumed the same job": report.get("job") == job_id,
        "next plan seconds": resume_s,
        "summary": report.get("summary"),
    }


def _percentile(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


@contextlib.contextmanager
def _server(tmp: Path, url: str) -> Iterator[str]:
    """``fixvise serve`` on a loopback port (open reads); its base URL."""
    import httpx

    port = _closed_port()
    env = {**os.environ, "FIXVISE_API_OPEN_READS": "true"}
    log = (tmp / "serve.log").open("w")
    server = subprocess.Popen(
        [PY, "-m", "fixvise.cli", "serve", "--db", url, "--port", str(port)],
        stdout=log,
        stderr=subprocess.STDOUT,
        env=env,
        cwd=REPO,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(300):
            try:
                if httpx.get(f"{base}/api/health", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        else:
            raise SystemExit("the server did not start")
        yield base
    finally:
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(30)
        except subprocess.TimeoutExpired:
            server.kill()
        log.close()


def _server_exceptions(tmp: Path) -> list[str]:
    lines = (tmp / "serve.log").read_text(errors="replace").splitlines()
    raised = [ln for ln in lines if ln and not ln.startswith((" ", "INFO", "Traceback"))]
    return sorted({ln for ln in raised if "Error" in ln or "Exception" in ln})[:5]


def _hammer(
    base: str,
    clients: int,
    seconds: float,
    pick: Any,
    during: Any = None,
) -> tuple[float, dict[str, Any], list[str]]:
    """``clients`` threads asking ``pick(n) -> (name, path)`` for ``seconds`` (``during``
    runs beside them until they stop); wall seconds, per name (requests, per s, p50 and
    p99 ms, answers by status) and transport errors."""
    import httpx

    lat: dict[str, list[float]] = {}
    codes: dict[str, dict[int, int]] = {}
    errors: list[str] = []
    lock = threading.Lock()
    stop = threading.Event()

    def client(k: int) -> None:
        n = k
        with httpx.Client(base_url=base, timeout=120) as c:
            while not stop.is_set():
                name, path = pick(n)
                n += 1
                t0 = time.perf_counter()
                try:
                    code = c.get(path).status_code
                except httpx.HTTPError as exc:
                    with lock:
                        errors.append(f"{name}: {type(exc).__name__}")
                    continue
                dt = time.perf_counter() - t0
                with lock:
                    lat.setdefault(name, []).append(dt)
                    codes.setdefault(name, {}).setdefault(code, 0)
                    codes[name][code] += 1

    threads = [threading.Thread(target=client, args=(k,)) for k in range(clients)]
    if during is not None:
        threads.append(threading.Thread(target=during, args=(stop,)))
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    time.sleep(seconds)
    stop.set()
    for t in threads:
        t.join(180)
    wall = time.perf_counter() - t0
    per = {
        name: {
            "requests": len(xs),
            "per_s": len(xs) / wall,
            "p50_ms": 1000 * statistics.median(xs),
            "p99_ms": 1000 * _percentile(xs, 0.99),
            "status": codes.get(name, {}),
        }
        for name, xs in sorted(lat.items())
    }
    return wall, per, errors[:10]


def _plan_into(url: str, drop: Path) -> dict[str, Any]:
    r, plan_s = _cli("plan", str(drop), "--db", url, "--workers", "2", "--json")
    if r.returncode != 0:
        raise SystemExit(f"planning the family failed: {r.stderr}")
    report = json.loads(r.stdout)
    report["planning_s"] = plan_s
    return report


def storm(
    tmp: Path, report: dict[str, Any], pg_url: str, seconds: float, clients: int
) -> dict[str, Any]:
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url
    from sqlalchemy.pool import NullPool

    configs = sum(p["configurations"] or 0 for p in report["parts"])
    names = [p["part_number"] for p in report["parts"] if p["configurations"]]
    family = report["families"][0]["family"]
    idle_max = [0.0]
    mix = [
        ("health", "/api/health"),
        ("parts", "/api/parts"),
        ("health", "/api/health"),
        ("fixtures", None),
        ("shared", f"/api/families/{family}/shared?limit=20"),
        ("plan", f"/api/families/{family}/plan"),
    ]

    def pick(n: int) -> tuple[str, str]:
        name, path = mix[n % len(mix)]
        return name, path or f"/api/parts/{names[n % len(names)]}/fixtures?limit=50"

    db = make_url(pg_url).database
    admin = create_engine(pg_url, poolclass=NullPool)

    def watch(stop: threading.Event) -> None:
        q = text(
            "SELECT coalesce(max(extract(epoch FROM now() - state_change)), 0) "
            "FROM pg_stat_activity WHERE datname = :d AND state = 'idle in transaction'"
        )
        while not stop.is_set():
            with admin.connect() as c:
                idle_max[0] = max(idle_max[0], float(c.execute(q, {"d": db}).scalar() or 0))
            time.sleep(0.2)

    with _server(tmp, pg_url) as base:
        wall, per, errors = _hammer(base, clients, seconds, pick, watch)
    admin.dispose()
    return {
        "family": family,
        "parts": len(names),
        "configurations": configs,
        "planning_s": report["planning_s"],
        "clients": clients,
        "seconds": wall,
        "endpoints": per,
        "transport errors": errors,
        "server exceptions": _server_exceptions(tmp),
        "longest idle in transaction (s)": idle_max[0],
    }


def reads(
    tmp: Path, report: dict[str, Any], pg_url: str, seconds: float, clients: int
) -> dict[str, Any]:
    """Clean read throughput on stored data: only ``GET /api/parts/{name}/fixtures?limit=50``
    of the planned family's parts (metrics stored by the job), after one warm-up read of
    each part (the server's first load of a part's arrays)."""
    import httpx

    names = [p["part_number"] for p in report["parts"] if p["configurations"]]
    refused: list[str] = []  # a planned part must never be refused: each one is named
    with _server(tmp, pg_url) as base:
        t0 = time.perf_counter()
        for n in names:
            for attempt in range(10):
                r = httpx.get(f"{base}/api/parts/{n}/fixtures?limit=50", timeout=120)
                if r.status_code == 200:
                    break
                refused.append(f"{n} attempt {attempt + 1}: {r.status_code} {r.text[:200]}")
                time.sleep(0.5)
        warm = time.perf_counter() - t0
        wall, per, errors = _hammer(
            base,
            clients,
            seconds,
            lambda n: ("fixtures", f"/api/parts/{names[n % len(names)]}/fixtures?limit=50"),
        )
    return {
        "parts": len(names),
        "configurations": sum(p["configurations"] or 0 for p in report["parts"]),
        "clients": clients,
        "warm-up s (first read of every part)": warm,
        "planned parts refused at warm-up": refused,
        "seconds": wall,
        "endpoints": per,
        "transport errors": errors,
        "server exceptions": _server_exceptions(tmp),
        "cpus": os.cpu_count(),
    }


def sqlite3(tmp: Path, parts: int) -> dict[str, Any]:
    """Three ``fixvise plan`` processes at once on one SQLite file, each a drop of its
    own family (the same outlines under other names): every process's stderr checked for
    "database is locked"; per part the stored configurations equal its run's count and
    the other families' twin part's (same outline), with no duplicate rows."""
    from sqlalchemy import func, select

    from db.migrate import upgrade
    from db.models import ConfigurationRow, PartRevisionRow, PartRow, RunRow
    from db.store import open_store
    from jobs.demo import write_family_drop

    url = f"sqlite:///{tmp / 'three.sqlite3'}"
    upgrade(url)
    drops = []
    for fam in ("GA", "GB", "GC"):
        d = write_family_drop(tmp / f"three-{fam}", parts, family=fam)
        (d / "kit.json").write_text(KIT8.read_text())
        drops.append(d)
    t0 = time.perf_counter()
    procs = [
        subprocess.Popen(
            [PY, "-m", "fixvise.cli", "plan", str(d), "--db", url, "--workers", "1", "--json"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=REPO,
        )
        for d in drops
    ]
    outs = [p.communicate(timeout=1800) for p in procs]
    wall = time.perf_counter() - t0
    c = ConfigurationRow
    with open_store(url) as store, store.session() as s:
        rows = s.execute(
            select(PartRow.name, func.count())
            .select_from(c)
            .join(PartRevisionRow, PartRevisionRow.id == c.part_revision_id)
            .join(PartRow, PartRow.id == PartRevisionRow.part_id)
            .group_by(PartRow.name)
        ).all()
        stored = {str(n): int(k) for n, k in rows}
        dups = s.scalar(
            select(func.count()).select_from(
                select(c.part_revision_id, c.kit_id, c.layout_id, c.theta, c.x, c.y)
                .group_by(c.part_revision_id, c.kit_id, c.layout_id, c.theta, c.x, c.y)
                .having(func.count() > 1)
                .subquery()
            )
        )
        runs = {
            str(n): int(k or 0)
            for n, k in s.execute(
                select(PartRow.name, RunRow.n_configurations)
                .join(PartRevisionRow, PartRevisionRow.id == RunRow.part_revision_id)
                .join(PartRow, PartRow.id == PartRevisionRow.part_id)
                .where(RunRow.status == "completed")
            )
        }
    twins = {k: {stored.get(f"{fam}-{k:03d}") for fam in ("GA", "GB", "GC")} for k in range(parts)}
    return {
        "processes": 3,
        "parts per process": parts,
        "seconds": wall,
        "exit": [p.returncode for p in procs],
        "'database is locked' in stderr": sum("database is locked" in e for _, e in outs),
        "configurations stored": sum(stored.values()),
        "parts whose stored rows differ from their run's count": sorted(
            n for n in runs if runs[n] != stored.get(n, 0)
        ),
        "outlines whose three twins differ": sorted(k for k, v in twins.items() if len(v) != 1),
        "duplicate configuration rows": int(dups or 0),
        "stderr tails": [e.strip().splitlines()[-1:] for _, e in outs],
    }


def _pg_database(base: str) -> tuple[str, Any]:
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    name = f"fixvise_faults_{secrets.token_hex(4)}"
    admin = create_engine(base, isolation_level="AUTOCOMMIT")
    with admin.connect() as c:
        c.execute(text(f'CREATE DATABASE "{name}"'))
    url = make_url(base).set(database=name).render_as_string(hide_password=False)

    def drop() -> None:
        with admin.connect() as c:
            c.execute(
                text("SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = :d"),
                {"d": name},
            )
            c.execute(text(f'DROP DATABASE IF EXISTS "{name}"'))
        admin.dispose()

    return url, drop


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pg", default=os.environ.get("FIXVISE_TEST_PG_URL"))
    ap.add_argument("--parts", type=int, default=12)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--clients", type=int, default=16)
    ap.add_argument(
        "--only",
        nargs="+",
        default=["refusals", "outages", "interrupt", "storm", "reads", "sqlite3"],
    )
    ap.add_argument("--sqlite-parts", type=int, default=3, help="parts per process (sqlite3)")
    args = ap.parse_args()
    args.seconds = min(args.seconds, 120.0)
    args.clients = min(args.clients, 32)
    pg_base = args.pg or "postgresql+psycopg://postgres@127.0.0.1:5432/test"
    from db.migrate import upgrade

    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="fixvise-faults-") as d:
        tmp = Path(d)
        drop = _family(tmp, args.parts)
        if "refusals" in args.only:
            out["refusals"] = refusals(tmp)
        if "interrupt" in args.only:
            out["interrupt"] = interrupt(tmp, drop)
        if "sqlite3" in args.only:
            out["sqlite3"] = sqlite3(tmp, min(args.sqlite_parts, 12))
        if "outages" in args.only:
            url, drop_db = _pg_database(pg_base)
            try:
                upgrade(url)
                out["outages"] = outages(url)
            finally:
                drop_db()
        if "storm" in args.only or "reads" in args.only:
            url, drop_db = _pg_database(pg_base)  # one planned family for both
            try:
                upgrade(url)
                report = _plan_into(url, drop)
                if "reads" in args.only:  # first: on a quiet server
                    out["reads"] = reads(tmp, report, url, args.seconds, args.clients)
                if "storm" in args.only:
                    out["storm"] = storm(tmp, report, url, args.seconds, args.clients)
            finally:
                drop_db()
    json.dump(out, sys.stdout, indent=1, default=str)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
