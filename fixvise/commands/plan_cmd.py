"""``fixvise plan``: plan a PLM drop; ``fixvise worker`` / ``fixvise nightly``: Celery."""

from __future__ import annotations

import argparse
import json
import signal
import sys

from fixvise.commands.options import add_db_option

EXAMPLES = """examples:
  fixvise plan examples/drop-demo                  # local runner, embedded SQLite
  fixvise plan DROP --kit kit.json --workers 2 --json
  fixvise plan DROP --db postgresql+psycopg://user@host/db --celery   # through the workers
  fixvise worker                                   # a Celery worker (FIXVISE_* settings)
  fixvise nightly                                  # Celery beat: scan FIXVISE_INBOX
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plan",
        help="plan a PLM drop (manifest.csv, geometry files, kit.json) and print the report",
        description="Plan every part of the drop DROP_DIR: read and validate its manifest and "
        "geometry (DXF or part JSON), enumerate new revisions, rank them, plan each family's "
        "shared fixtures and changeover, and print the run report. Unchanged revisions are "
        "not enumerated again. Exit status 2 when the drop is rejected as a whole; a drop with "
        "rejected parts still plans the others, reports them and exits 0.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("drop", metavar="DROP_DIR", help="the drop folder")
    p.add_argument("--kit", metavar="KIT.json", help="kit to plan with (overrides kit.json)")
    add_db_option(p, "SQL store", optional=False)
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local worker processes (default: $FIXVISE_WORKERS or the number of CPUs)",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument(
        "--celery",
        action="store_true",
        help="run through the Celery workers ($FIXVISE_BROKER_URL) and wait for the report",
    )
    p.add_argument(
        "--timeout", type=float, default=3600.0, help="with --celery: seconds to wait (3600)"
    )
    from fixvise.commands.enumerate_cmd import add_max_work

    add_max_work(p)
    p.set_defaults(func=run)

    w = sub.add_parser(
        "worker",
        help="start a Celery worker with the FIXVISE_* settings",
        description="Start a Celery worker for the planning tasks of the store "
        "$FIXVISE_DATABASE_URL: it consumes that store's queue only, fixvise.<the first 12 hex "
        "digits of the store's id> (arguments after -- go to celery worker; -Q is refused).",
    )
    w.add_argument("celery_args", nargs=argparse.REMAINDER)
    w.set_defaults(func=run_worker)
    n = sub.add_parser(
        "nightly",
        help="start Celery beat: scan FIXVISE_INBOX on FIXVISE_SCAN_SCHEDULE",
        description="Start Celery beat, which scans the inbox for new drops on the "
        "schedule (arguments after -- go to celery beat).",
    )
    n.add_argument("celery_args", nargs=argparse.REMAINDER)
    n.set_defaults(func=run_beat)


def run(args: argparse.Namespace) -> int:
    from sqlalchemy.engine import make_url

    from fixvise.errors import InputError, StoreError
    from fixvise.progress import Heartbeat
    from fixvise.settings import parse_max_work
    from jobs.report import format_report
    from jobs.submit import job_status, stop_local, submit_drop, wait_job, wait_local

    settings = args.settings
    if args.db:
        settings = settings.with_(database_url=args.db)
    if args.max_work is not None:
        settings = settings.with_(max_work=parse_max_work("--max-work", args.max_work))
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    backend = "celery" if args.celery else "local"
    if not args.celery:  # SIGTERM stops a local job like Ctrl-C: marked interrupted
        signal.signal(signal.SIGTERM, _terminated)
    try:
        # the job runs in the background (local thread or the workers) while this
        # process reports its progress
        job_id = submit_drop(
            settings.store.database_url,
            args.drop,
            kit=args.kit,
            backend=backend,
            settings=settings,
            wait=False,
            workers=args.workers,
            notice=lambda m: print(f"fixvise: {m}", file=sys.stderr),
        )
        beat = Heartbeat("plan", 100, "%")
        if args.celery:
            # a database away for a while only pauses the wait (bounded retry)
            status = wait_job(
                settings.store.database_url,
                job_id,
                args.timeout,
                on_status=lambda st: beat.update(round(100 * st["progress"])),
            )
            if status["status"] not in ("done", "failed"):
                print(
                    f"fixvise: job {job_id} not done after {args.timeout:g} s "
                    f"({status['progress']:.0%}); it goes on in the workers",
                    file=sys.stderr,
                )
                return 1
        else:
            try:
                status = job_status(settings.store.database_url, job_id)
                while True:
                    beat.update(round(100 * status["progress"]))
                    if status["status"] in ("done", "failed"):
                        break
                    ended = wait_local(job_id, 0.5)
                    status = job_status(settings.store.database_url, job_id)
                    if ended and status["status"] not in ("done", "failed"):
                        print(f"fixvise: job {job_id} stopped unfinished", file=sys.stderr)
                        return 1
            except KeyboardInterrupt as exc:
                why = str(exc) or "Ctrl-C"
                stop_local(job_id, why)  # the runner stops its pool and marks the job
                raise KeyboardInterrupt(
                    f"job {job_id} is interrupted ({why}); the same fixvise plan resumes it"
                ) from None
    except StoreError as exc:
        raise InputError(f"--db: {exc}") from exc
    if status["status"] == "failed":
        print(f"fixvise: job {job_id} failed: {status['error']}", file=sys.stderr)
        return 1
    report = status["report"]
    # a first run on the embedded default must say where its results went
    shown = make_url(settings.store.database_url).render_as_string(hide_password=True)
    print(f"fixvise plan: job {job_id} stored in {shown}", file=sys.stderr)
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(format_report(report))
    return 0


def _terminated(signum: int, frame: object) -> None:
    raise KeyboardInterrupt("SIGTERM")


def _celery_args(extra: list[str]) -> list[str]:
    return [a for a in extra if a != "--"]


def _serve_store() -> str:
    """Bind this worker or beat to its store (its id, read once); the store's queue."""
    from fixvise.errors import InputError, StoreError
    from jobs.celery_app import serve_store

    try:
        return serve_store()
    except StoreError as exc:  # e.g. at an older migration: say so in one line
        raise InputError(f"FIXVISE_DATABASE_URL: {exc}") from exc


#: celery worker options that would make a worker serve other queues than its store's
QUEUE_OPTIONS = ("-Q", "--queues", "-X", "--exclude-queues")


def run_worker(args: argparse.Namespace) -> int:
    from fixvise.errors import InputError

    extra = _celery_args(args.celery_args)
    if any(a.split("=")[0] in QUEUE_OPTIONS or a[:2] in ("-Q", "-X") for a in extra):
        raise InputError(
            "fixvise worker: a worker serves its store's queue only (fixvise.<store id>); "
            "do not pass -Q/-X, start one worker per store (FIXVISE_DATABASE_URL)"
        )
    from fixvise.settings import hand_over

    hand_over(args.settings)  # read once, by fixvise.cli.main
    from jobs.celery_app import app

    queue = _serve_store()
    app.worker_main(["worker", "--loglevel=INFO", "-Q", queue, *extra])
    return 0


def run_beat(args: argparse.Namespace) -> int:
    from fixvise.settings import hand_over

    hand_over(args.settings)
    from jobs.celery_app import app

    _serve_store()
    app.start(["beat", "--loglevel=INFO", *_celery_args(args.celery_args)])
    return 0
