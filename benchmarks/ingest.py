"""Ingest throughput: configurations per second into each backend, from arrays and
through the old dict round trip.

    .venv/bin/python benchmarks/ingest.py                       # both backends
    .venv/bin/python benchmarks/ingest.py --backend sqlite --n 200000 --chunk 10000
    .venv/bin/python benchmarks/ingest.py --pg-url postgresql+psycopg://postgres@127.0.0.1:5432/postgres

Data: a synthetic enumeration result of one part (``--base`` configurations with ``u``
and ``lambda``, about two poses per layout, as the columnar ``Canonical`` the
enumerator hands over) replicated over as many part revisions as it takes to reach
``--n``, all with one kit: the first replica creates its layouts, the others share them
(as parts of a family do). Each run gets a fresh database (PostgreSQL: ``CREATE
DATABASE fixvise_bench_<random>``, dropped afterwards; SQLite: a temporary file).
Timed, validation included, one transaction per chunk:

- ``sequential`` (the figure held against the targets): :func:`db.ingest.prepare_chunk`
  and :func:`db.ingest.ingest_prepared` chunk after chunk;
- ``pipelined``: :func:`db.ingest.ingest_chunks`, which validates the next chunk while
  the database stores the previous one (it pays off when the database has cores of
  its own; on a small shared machine it is a wash).

Each is run on two paths, ``--repeat`` times each (taking turns), and the fastest wall
and CPU times are printed with their ratio:

- ``arrays``: the chunk's arrays go to ingest as they are (what the pipeline does);
- ``dicts``: the round trip the pipeline used to make, SPEC 8 dicts of the arrays
  (:func:`formats.spec8.to_spec`) parsed and validated back
  (:func:`formats.spec8.from_spec`) before ingest.

CPU is this process's (on SQLite that includes the database's work; PostgreSQL's
server CPU is not in it); ``prepare`` is the CPU of validation alone (sequential).
Figures move with the machine's load: run it on a quiet machine, and look at
``uptime`` first.

Targets: 50,000/s on PostgreSQL, 20,000/s on SQLite (the arrays path).
"""

from __future__ import annotations

import argparse
import gc
import secrets
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import create_engine, func, select, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session

from db.engine import make_engine
from db.ingest import ingest_chunks, ingest_prepared, prepare_chunk
from db.migrate import upgrade
from db.models import ConfigurationRow
from db.store import register_kit, register_part_revision, start_run
from enumerator.keys import Canonical

# the synthetic configurations are test data: tests/synthetic.py, shared with the tests
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from synthetic import synthetic_configurations

from enumerator.model import parse_kit, parse_part
from formats.spec8 import from_spec, to_spec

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


@dataclass(frozen=True)
class Timing:
    wall: float  # seconds
    cpu: float  # seconds of this process
    prepare: float  # CPU seconds of validation (sequential mode)


def _pieces(cc: Canonical, n: int, chunk: int) -> list[Canonical]:
    return [cc.take(slice(k, min(k + chunk, n))) for k in range(0, min(n, len(cc)), chunk)]


def run(
    backend: str, mode: str, path: str, n: int, cc: Canonical, chunk: int, pg_url: str
) -> Timing:
    kit = parse_kit({"lx": 25.0, "ly": 25.0, "radii": [1.0, 0.75]})
    base = len(cc)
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
        prepare = 0.0

        def given(piece: Canonical) -> Canonical | list[dict[str, Any]]:
            return to_spec(piece) if path == "dicts" else piece

        gc.collect()
        t0, c0 = time.perf_counter(), time.process_time()
        for run_id in runs:
            pieces = _pieces(cc, n - done, chunk)
            if mode == "pipelined":
                ingest_chunks(engine, run_id, (given(p) for p in pieces))
            else:
                offset = 0
                for piece in pieces:
                    p0 = time.process_time()
                    prepared = prepare_chunk(given(piece), offset)
                    prepare += time.process_time() - p0
                    offset += len(piece)
                    ingest_prepared(engine, run_id, prepared)
            done += sum(len(p) for p in pieces)
        timing = Timing(time.perf_counter() - t0, time.process_time() - c0, prepare)
        with Session(engine) as s:
            stored = s.scalar(select(func.count()).select_from(ConfigurationRow))
        engine.dispose()
    assert stored == n, (stored, n)
    return timing


def report(backend: str, mode: str, path: str, n: int, chunk: int, t: Timing) -> float:
    rate = n / t.wall
    target = TARGETS[backend]
    verdict = "meets" if rate >= target else "MISSES"
    prep = f", prepare CPU {t.prepare:5.2f} s" if mode == "sequential" else ""
    print(
        f"{backend:10s} {mode:10s} {path:6s} {n:>8,d} configurations: wall {t.wall:6.2f} s "
        f"({rate:>9,.0f}/s), CPU {t.cpu:6.2f} s{prep} (chunk {chunk:,d}; target "
        f"{target:,d}/s: {verdict})"
    )
    return rate


def fastest(times: list[Timing]) -> Timing:
    return Timing(
        min(t.wall for t in times), min(t.cpu for t in times), min(t.prepare for t in times)
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--backend", choices=["sqlite", "postgresql", "both"], default="both")
    ap.add_argument("--n", type=int, default=200_000, help="configurations to ingest")
    ap.add_argument("--base", type=int, default=20_000, help="configurations per replica")
    ap.add_argument("--chunk", type=int, default=10_000, help="configurations per chunk")
    ap.add_argument("--mode", choices=["pipelined", "sequential", "both"], default="both")
    ap.add_argument("--path", choices=["arrays", "dicts", "both"], default="both")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each path (fastest shown)")
    ap.add_argument("--pg-url", default=DEFAULT_PG, help="a PostgreSQL database to connect to")
    args = ap.parse_args(argv)
    backends = ["sqlite", "postgresql"] if args.backend == "both" else [args.backend]
    modes = ["sequential", "pipelined"] if args.mode == "both" else [args.mode]
    paths = ["arrays", "dicts"] if args.path == "both" else [args.path]
    cc = from_spec(synthetic_configurations(args.base, seed=7))
    print(f"fastest of {max(1, args.repeat)} runs of each path")
    ok = True
    for b in backends:
        for m in modes:
            times: dict[str, list[Timing]] = {p: [] for p in paths}
            for _ in range(max(1, args.repeat)):
                for p in paths:  # taking turns: a passing disturbance meets both
                    times[p].append(run(b, m, p, args.n, cc, args.chunk, args.pg_url))
            best = {p: fastest(ts) for p, ts in times.items()}
            rates = {p: report(b, m, p, args.n, args.chunk, t) for p, t in best.items()}
            if len(best) == 2:
                new, old = best["arrays"], best["dicts"]
                prep = (
                    f", prepare CPU {old.prepare / new.prepare:.2f}x"
                    if m == "sequential" and new.prepare > 0
                    else ""
                )
                print(
                    f"{b:10s} {m:10s} without the dict round trip: wall "
                    f"{old.wall / new.wall:.2f}x, CPU {old.cpu / new.cpu:.2f}x{prep} "
                    f"(dicts time / arrays time)"
                )
            if m == modes[0] and "arrays" in rates:
                ok &= rates["arrays"] >= TARGETS[b]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
