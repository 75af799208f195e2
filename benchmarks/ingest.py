"""Ingest throughput: configurations per second into each backend.

    .venv/bin/python benchmarks/ingest.py                       # both backends
    .venv/bin/python benchmarks/ingest.py --backend sqlite --n 200000 --chunk 10000
    .venv/bin/python benchmarks/ingest.py --pg-url postgresql+psycopg://postgres@127.0.0.1:5432/postgres

Data: a synthetic enumeration result of one part (``--base`` SPEC-8 configurations
with ``u`` and ``lambda``, about two poses per layout) replicated over as many part
revisions as it takes to reach ``--n``, all with one kit: the first replica creates
its layouts, the others share them (as parts of a family do). Each backend gets a
fresh database (PostgreSQL: ``CREATE DATABASE fixvise_bench_<random>``, dropped
afterwards; SQLite: a temporary file). Timed, validation included, one transaction
per chunk:

- ``sequential`` (the figure held against the targets): :func:`db.ingest.ingest_chunk`
  called chunk after chunk;
- ``pipelined``: :func:`db.ingest.ingest_chunks`, which validates the next chunk while
  the database stores the previous one (it pays off when the database has cores of
  its own; on a small shared machine it is a wash).

Figures move with the machine's load: run it on a quiet machine, and look at
``uptime`` first.

Targets: 50,000/s on PostgreSQL, 20,000/s on SQLite.
"""

from __future__ import annotations

import argparse
import secrets
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy import create_engine, func, select, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session

from db.engine import make_engine
from db.ingest import ingest_chunk, ingest_chunks
from db.migrate import upgrade
from db.models import ConfigurationRow
from db.store import register_kit, register_part_revision, start_run

# the synthetic configurations are test data: tests/synthetic.py, shared with the tests
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from synthetic import synthetic_configurations

from enumerator.model import parse_kit, parse_part

TARGETS = {"postgresql": 50_000, "sqlite": 20_000}
DEFAULT_PG = "postgresql+psycopg://postgres@127.0.0.1:5432/postgres"


@contextmanager
def fresh_database(backend: str, pg_url: str) -> Iterator[str]:
    if backend == "sqlite":
        with tempfile.TemporaryDirectory() as d:
            yield f"sqlite:///{Path(d) / 'bench.sqlite3'}"
        return
    admin = create_engine(make_url(pg_url), isolation_level="AUTOCOMMIT")
    name = f"fixvise_bench_{secrets.token_hex(4)}"
    with admin.connect() as c:
        c.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        yield make_url(pg_url).set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as c:
            c.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


def run(backend: str, mode: str, n: int, base: int, chunk: int, pg_url: str) -> float:
    kit = parse_kit({"lx": 25.0, "ly": 25.0, "radii": [1.0, 0.75]})
    configs = synthetic_configurations(base, seed=7)
    replicas = -(-n // base)
    with fresh_database(backend, pg_url) as url:
        upgrade(url)
        engine = make_engine(url)
        runs = []
        with Session(engine) as s, s.begin():
            kit_id = register_kit(s, kit)
            for k in range(replicas):
                outer = [[0.0, 0.0], [100.0 + k, 0.0], [100.0 + k, 50.0], [0.0, 50.0]]
                rev = register_part_revision(s, parse_part({"name": f"p{k}", "outer": outer}))
                runs.append(start_run(s, rev.id, kit_id))
        done = 0
        t0 = time.perf_counter()
        for run_id in runs:
            todo = configs[: n - done]
            pieces = [todo[k : k + chunk] for k in range(0, len(todo), chunk)]
            if mode == "pipelined":
                ingest_chunks(engine, run_id, pieces)
            else:
                for piece in pieces:
                    ingest_chunk(engine, run_id, piece)
            done += len(todo)
        elapsed = time.perf_counter() - t0
        with Session(engine) as s:
            stored = s.scalar(select(func.count()).select_from(ConfigurationRow))
        engine.dispose()
    assert stored == n, (stored, n)
    rate = n / elapsed
    target = TARGETS[backend]
    verdict = "meets" if rate >= target else "MISSES"
    print(
        f"{backend:10s} {mode:10s} {n:>8,d} configurations in {elapsed:6.2f} s: {rate:>9,.0f}/s "
        f"(chunk {chunk:,d}; target {target:,d}/s: {verdict})"
    )
    return rate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--backend", choices=["sqlite", "postgresql", "both"], default="both")
    ap.add_argument("--n", type=int, default=200_000, help="configurations to ingest")
    ap.add_argument("--base", type=int, default=20_000, help="configurations per replica")
    ap.add_argument("--chunk", type=int, default=10_000, help="configurations per chunk")
    ap.add_argument("--mode", choices=["pipelined", "sequential", "both"], default="both")
    ap.add_argument("--pg-url", default=DEFAULT_PG, help="a PostgreSQL database to connect to")
    args = ap.parse_args(argv)
    backends = ["sqlite", "postgresql"] if args.backend == "both" else [args.backend]
    modes = ["sequential", "pipelined"] if args.mode == "both" else [args.mode]
    ok = True
    for b in backends:
        for m in modes:
            rate = run(b, m, args.n, args.base, args.chunk, args.pg_url)
            ok &= m != modes[0] or rate >= TARGETS[b]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
