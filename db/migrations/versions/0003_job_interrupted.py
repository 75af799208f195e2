"""Jobs (issue 15): a local job stopped by SIGTERM or Ctrl-C is ``interrupted``.

Only the jobs' status check changes (a resumable state besides queued/running).

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-15
"""

from __future__ import annotations

from collections.abc import Sequence

from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

OLD = "status IN ('queued', 'running', 'done', 'failed')"
NEW = "status IN ('queued', 'running', 'interrupted', 'done', 'failed')"


#: rows that SQLite's table rebuild would delete (ON DELETE CASCADE) or unlink (SET NULL)
CHILDREN = ("job_parts", "job_chunks", "job_families")


def _check(condition: str) -> None:
    sqlite = op.get_bind().dialect.name == "sqlite"
    if sqlite:
        # SQLite changes a CHECK by rebuilding the table, and dropping the old one deletes
        # what references it (foreign keys are on, and cannot be turned off inside the
        # migration's transaction): keep those rows aside and put them back
        for t in CHILDREN:
            op.execute(f"CREATE TEMP TABLE keep_{t} AS SELECT * FROM {t}")
        op.execute("CREATE TEMP TABLE keep_claims AS SELECT id, job_id FROM drop_claims")
    with op.batch_alter_table("jobs", schema=None) as batch_op:
        batch_op.drop_constraint(batch_op.f("ck_jobs_status"), type_="check")
        batch_op.create_check_constraint(batch_op.f("ck_jobs_status"), condition)
    if sqlite:
        for t in CHILDREN:
            op.execute(f"INSERT OR IGNORE INTO {t} SELECT * FROM keep_{t}")
            op.execute(f"DROP TABLE keep_{t}")
        op.execute(
            "UPDATE drop_claims SET job_id = (SELECT k.job_id FROM keep_claims k "
            "WHERE k.id = drop_claims.id)"
        )
        op.execute("DROP TABLE keep_claims")


def upgrade() -> None:
    _check(NEW)


def downgrade() -> None:
    op.execute("UPDATE jobs SET status = 'failed' WHERE status = 'interrupted'")
    _check(OLD)
