"""The nightly scan: every new drop in the inbox is planned exactly once.

A drop is a sub-folder of ``FIXVISE_INBOX`` with a ``manifest.csv`` (folders whose
names start with ``.`` or ``_`` are ignored: a PLM export should write a drop under
such a name and rename it when complete). A drop is *claimed* by inserting the hash
of its files into ``drop_claims`` (unique): of two scans racing over the same drop,
one inserts the row and creates the job in the same transaction, the other finds
the row and does nothing. A drop seen again, unchanged, changes nothing; a drop
whose files changed is a new drop. A drop rejected as a whole keeps its claim with
the reason (it is not retried every night).
"""

from __future__ import annotations

from pathlib import Path

from db.models import DropClaimRow
from db.store import _insert_ignore
from fixvise.errors import InputError
from fixvise.settings import Settings
from formats.manifest import MANIFEST
from jobs.drop import drop_content_key, load_drop
from jobs.pipeline import Context, Step, Steps, create_drop_job, job_options, now


def inbox_drops(inbox: str | Path) -> list[Path]:
    root = Path(inbox)
    if not root.is_dir():
        return []
    return sorted(
        p
        for p in root.iterdir()
        if p.is_dir() and not p.name.startswith((".", "_")) and (p / MANIFEST).is_file()
    )


def scan(ctx: Context, settings: Settings, backend: str = "celery") -> tuple[list[str], Steps]:
    """Claim the inbox's new drops; the new job ids and their first steps."""
    if not settings.jobs.inbox:
        return [], []
    options = job_options(settings)
    started: list[str] = []
    steps: Steps = []
    for folder in inbox_drops(settings.jobs.inbox):
        key = drop_content_key(folder)
        with ctx.write() as s:
            claimed = _insert_ignore(
                s,
                DropClaimRow,
                {"content_key": key, "path": str(folder.resolve()), "claimed_at": now()},
                ["content_key"],
            )
            if not claimed:
                continue
            row = s.query(DropClaimRow).filter(DropClaimRow.content_key == key).one()
            try:
                drop = load_drop(folder, None, settings.jobs.kit)
            except InputError as exc:
                row.error = str(exc)
                continue
            job_id = create_drop_job(s, drop, options, backend)
            row.job_id = job_id
            started.append(job_id)
            steps.append(Step("start_job", (job_id,)))
    return started, steps
