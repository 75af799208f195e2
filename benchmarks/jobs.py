"""Benchmark of the local runner: a generated family of parts with 1 and with 2 workers.

    .venv/bin/python benchmarks/jobs.py [--parts 24] [--workers 1 2] [--repeat 3]
        [--kit KIT.json] [--db-dir DIR] [--cold]

Each run plans the same generated drop (``jobs.demo.write_family_drop``: brackets with
a bolt hole, kit lx = ly = 10 mm, r = 2.5 mm) on a fresh SQLite store and reports the
wall time (pool start, enumeration, ingest, ranking, family plan) and the speed-up over
one worker. Target: at least 1.6x with 2 workers on 2 cores. With ``--repeat N`` the
worker counts take turns N times (1, 2, 1, 2, ...) so that a passing disturbance hits
both; the speed-up is that of the median wall times, and every run is printed.

Each run also reports the CPU time stolen by the hypervisor while it ran (``steal_pct``,
from ``/proc/stat``; on a shared virtual machine a run that meets steal is slowed by it),
and after each round the machine's own 2-core ceiling is measured: pure CPU work as long
as the 1-worker run (at most ten seconds), twice in one process against once in each of
two processes at once (no job can beat it; on a shared virtual machine it is often well
below 2). The job's speed-up is printed as a share of that ceiling too. The larger
family of the same parts: ``--kit examples/kits/metric-8-bounded.json`` (8 mm lattice,
bounded plates; about 290,000 configurations instead of 5,000).

The local runner forks its workers from a fork server that starts once per process
(imports, numba warm-up: about a second). By default it is started first, timed and
printed on its own line, so that every run starts the same way (as every job but the
first one of a long-lived process does); otherwise the first run alone would pay it.
``--cold`` runs each worker count in a fresh interpreter instead, so that every run
pays it (as a one-off ``fixvise plan`` does).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import tempfile
import time
from pathlib import Path

# this file is named jobs.py: its own folder must not shadow the jobs package
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))

from db.migrate import upgrade  # noqa: E402
from fixvise.settings import load_settings  # noqa: E402
from jobs.demo import write_family_drop  # noqa: E402
from jobs.local import start_fork_server  # noqa: E402
from jobs.submit import job_status, submit_drop  # noqa: E402

STEAL_WARN = 5.0  # percent of stolen CPU time above which a figure is flagged
CEILING_MAX_S = 10.0  # seconds of work, at most, for the machine's ceiling


def cpu_ticks() -> list[int] | None:
    """The machine's CPU time counters (``/proc/stat``), or None where there are none."""
    try:
        with open("/proc/stat") as f:
            return [int(v) for v in f.readline().split()[1:9]]
    except (OSError, ValueError):  # pragma: no cover - not Linux
        return None


def steal_percent(before: list[int] | None, after: list[int] | None) -> float | None:
    """Share of CPU time the hypervisor gave to other guests ("steal") between two
    readings: on a shared virtual machine it slows the runs that meet it."""
    if before is None or after is None:
        return None
    d = [b - a for a, b in zip(before, after, strict=True)]
    return round(100.0 * d[7] / max(1, sum(d)), 1)


def run(drop: Path, workers: int, root: Path, chunk_items: int) -> dict[str, object]:
    url = f"sqlite:///{root / f'bench-{workers}-{time.monotonic_ns()}.sqlite3'}"
    upgrade(url)
    settings = load_settings({"FIXVISE_DATABASE_URL": url}, chunk_items=chunk_items)
    ticks = cpu_ticks()
    t0 = time.perf_counter()
    job = submit_drop(url, drop, settings=settings, wait=True, workers=workers)
    wall = time.perf_counter() - t0
    steal = steal_percent(ticks, cpu_ticks())
    r = job_status(url, job)["report"]
    assert r is not None
    return {
        "workers": workers,
        "wall_s": round(wall, 2),
        "steal_pct": steal,
        "planned": r["summary"]["planned"],
        "configurations": sum(p["configurations"] or 0 for p in r["parts"]),
        "plan_fixtures": len(r["families"][0]["plan"]["fixtures"]),
    }


def _run_cold(conn: object, drop: Path, workers: int, root: Path, chunk_items: int) -> None:
    conn.send(run(drop, workers, root, chunk_items))  # type: ignore[attr-defined]


def run_cold(drop: Path, workers: int, root: Path, chunk_items: int) -> dict[str, object]:
    """:func:`run` in a fresh interpreter (its own fork server, started in the run)."""
    ctx = mp.get_context("spawn")
    here, there = ctx.Pipe()
    p = ctx.Process(target=_run_cold, args=(there, drop, workers, root, chunk_items))
    p.start()
    row: dict[str, object] = here.recv()
    p.join()
    return row


def _spin(n: int) -> int:
    """Pure interpreter work (no memory traffic, no I/O): n loop turns."""
    s = 0
    for i in range(n):
        s += i * i
    return s


def machine_ceiling(seconds: float) -> float:
    """The machine's own 2-core speed-up right now, for work of about ``seconds``:
    the same pure CPU work done twice in a row in this process, then once in each of
    two processes at the same time. A perfectly parallel job cannot beat it; on a
    shared virtual machine it is often well below 2, and changes from minute to
    minute. At most ten seconds of work: longer, it would itself drain what the host
    lends (after a minute on both cores it was seen to fall to 1.1)."""
    seconds = min(seconds, CEILING_MAX_S)
    turns = 200_000
    t0 = time.perf_counter()
    _spin(turns)
    n = max(turns, int(seconds / 2 / ((time.perf_counter() - t0) / turns)))
    t0 = time.perf_counter()
    _spin(n)
    _spin(n)
    serial = time.perf_counter() - t0
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    procs = [ctx.Process(target=_spin, args=(n,)) for _ in range(2)]
    t0 = time.perf_counter()
    for p in procs:
        p.start()
    for p in procs:
        p.join()
    return round(serial / (time.perf_counter() - t0), 2)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", type=int, default=24)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--chunk-items", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3, help="runs per worker count (median)")
    ap.add_argument("--db-dir", help="where the SQLite stores go (default: a temporary folder)")
    ap.add_argument("--kit", help="plan the generated drop with this kit instead of its own")
    ap.add_argument(
        "--cold", action="store_true", help="each run in a fresh interpreter (pays the fork server)"
    )
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(dir=args.db_dir) as tmp:
        root = Path(tmp)
        drop = write_family_drop(root / "drop", args.parts, family="BENCH")
        if args.kit:
            (drop / "kit.json").write_text(Path(args.kit).read_text())
        server = None if args.cold else start_fork_server()
        one = run_cold if args.cold else run
        runs: dict[int, list[dict[str, object]]] = {w: [] for w in args.workers}
        ceilings: list[float] = []
        for _ in range(max(1, args.repeat)):
            for w in args.workers:
                runs[w].append(one(drop, w, root, args.chunk_items))
            # the machine's ceiling for work as long as one worker's run, right after it
            ceilings.append(machine_ceiling(float(runs[args.workers[0]][-1]["wall_s"])))  # type: ignore[arg-type]
    rows = []
    for w in args.workers:
        walls = sorted(float(r["wall_s"]) for r in runs[w])  # type: ignore[arg-type]
        row = dict(runs[w][0])
        row["wall_s"] = round(walls[len(walls) // 2], 2)
        row["runs_s"] = [r["wall_s"] for r in runs[w]]
        row["steal_pct"] = [r["steal_pct"] for r in runs[w]]
        rows.append(row)
    base = rows[0]["wall_s"]
    for r in rows:
        r["speedup"] = round(float(base) / float(r["wall_s"]), 2)  # type: ignore[arg-type]
    print(
        f"{args.parts} parts, cpus available: {len(os.sched_getaffinity(0))}, "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    if server is None:
        print("cold: each run in a fresh interpreter, its wall time includes the fork server")
    else:
        print(f"fork server started in {server:.2f} s (before the runs, not in their wall times)")
    print(f"median of {max(1, args.repeat)} runs per worker count")
    for r in rows:
        print(json.dumps(r))
    ceiling = sorted(ceilings)[len(ceilings) // 2]
    print(
        f"machine ceiling (pure CPU work as long as a 1-worker run, at most "
        f"{CEILING_MAX_S:g} s, on 2 processes): "
        f"median {ceiling} of {ceilings}; "
        + ", ".join(
            f"{r['workers']} workers: {float(r['speedup']) / ceiling:.0%} of it"  # type: ignore[arg-type]
            for r in rows[1:]
        )
    )
    for r in rows:
        stolen = [v for v in r["steal_pct"] if v is not None]  # type: ignore[attr-defined]
        if stolen and sorted(stolen)[len(stolen) // 2] > STEAL_WARN:
            print(
                f"warning: the hypervisor took {sorted(stolen)[len(stolen) // 2]}% of the CPU "
                f"(median) from the {r['workers']}-worker runs: their times are the host's, "
                "not only the code's; run again when the machine is quiet"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
