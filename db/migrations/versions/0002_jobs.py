"""Jobs (issue 7): jobs, their parts, chunks and families; family plans; drop claims.

Additive: new tables only.

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-12
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "jobs",
        sa.Column("id", sa.String(length=36), nullable=False),
        sa.Column("kind", sa.String(length=8), nullable=False),
        sa.Column("backend", sa.String(length=8), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("drop_dir", sa.Text(), nullable=True),
        sa.Column("drop_key", sa.String(length=64), nullable=True),
        sa.Column("kit_id", sa.Integer(), nullable=False),
        sa.Column("kit_source", sa.Text(), nullable=True),
        sa.Column("options", sa.JSON(), nullable=False),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("report", sa.JSON(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.CheckConstraint(
            "status IN ('queued', 'running', 'done', 'failed')", name=op.f("ck_jobs_status")
        ),
        sa.ForeignKeyConstraint(["kit_id"], ["kits.id"], name=op.f("fk_jobs_kit_id_kits")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_jobs")),
    )
    op.create_table(
        "drop_claims",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("content_key", sa.String(length=64), nullable=False),
        sa.Column("path", sa.Text(), nullable=False),
        sa.Column("job_id", sa.String(length=36), nullable=True),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("claimed_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["job_id"], ["jobs.id"], name=op.f("fk_drop_claims_job_id_jobs"), ondelete="SET NULL"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_drop_claims")),
        sa.UniqueConstraint("content_key", name=op.f("uq_drop_claims_content_key")),
    )
    op.create_table(
        "family_plans",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("family_id", sa.Integer(), nullable=False),
        sa.Column("kit_id", sa.Integer(), nullable=False),
        sa.Column("members_hash", sa.String(length=64), nullable=False),
        sa.Column("members", sa.JSON(), nullable=False),
        sa.Column("metric", sa.String(length=16), nullable=False),
        sa.Column("plan", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["family_id"],
            ["families.id"],
            name=op.f("fk_family_plans_family_id_families"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(["kit_id"], ["kits.id"], name=op.f("fk_family_plans_kit_id_kits")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_family_plans")),
        sa.UniqueConstraint(
            "family_id",
            "kit_id",
            "members_hash",
            name=op.f("uq_family_plans_family_id_kit_id_members_hash"),
        ),
    )
    op.create_table(
        "job_families",
        sa.Column("job_id", sa.String(length=36), nullable=False),
        sa.Column("family", sa.Text(), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("plan_id", sa.Integer(), nullable=True),
        sa.Column("error", sa.Text(), nullable=True),
        sa.ForeignKeyConstraint(
            ["job_id"], ["jobs.id"], name=op.f("fk_job_families_job_id_jobs"), ondelete="CASCADE"
        ),
        sa.ForeignKeyConstraint(
            ["plan_id"], ["family_plans.id"], name=op.f("fk_job_families_plan_id_family_plans")
        ),
        sa.PrimaryKeyConstraint("job_id", "family", name=op.f("pk_job_families")),
    )
    op.create_table(
        "job_parts",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("job_id", sa.String(length=36), nullable=False),
        sa.Column("line", sa.Integer(), nullable=False),
        sa.Column("part_number", sa.Text(), nullable=False),
        sa.Column("revision", sa.Text(), nullable=False),
        sa.Column("family", sa.Text(), nullable=True),
        sa.Column("geometry", sa.Text(), nullable=True),
        sa.Column("source", sa.JSON(), nullable=True),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("reason", sa.Text(), nullable=True),
        sa.Column("revision_id", sa.Integer(), nullable=True),
        sa.Column("run_id", sa.Integer(), nullable=True),
        sa.Column("n_chunks", sa.Integer(), nullable=True),
        sa.Column("chunk_items", sa.Integer(), nullable=True),
        sa.Column("n_fixtures", sa.Integer(), nullable=True),
        sa.Column("n_configurations", sa.Integer(), nullable=True),
        sa.Column("best_metric", sa.Double(), nullable=True),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint(
            "status IN ('pending', 'enumerating', 'ranking', 'done', 'skipped', 'rejected', "
            "'failed')",
            name=op.f("ck_job_parts_status"),
        ),
        sa.ForeignKeyConstraint(
            ["job_id"], ["jobs.id"], name=op.f("fk_job_parts_job_id_jobs"), ondelete="CASCADE"
        ),
        sa.ForeignKeyConstraint(
            ["revision_id"],
            ["part_revisions.id"],
            name=op.f("fk_job_parts_revision_id_part_revisions"),
        ),
        sa.ForeignKeyConstraint(
            ["run_id"], ["enumeration_runs.id"], name=op.f("fk_job_parts_run_id_enumeration_runs")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_job_parts")),
        sa.UniqueConstraint("job_id", "line", name=op.f("uq_job_parts_job_id_line")),
    )
    with op.batch_alter_table("job_parts", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_job_parts_job_id"), ["job_id"], unique=False)

    op.create_table(
        "job_chunks",
        sa.Column("job_part_id", sa.Integer(), nullable=False),
        sa.Column("chunk_index", sa.Integer(), nullable=False),
        sa.Column("configurations", sa.Integer(), nullable=False),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["job_part_id"],
            ["job_parts.id"],
            name=op.f("fk_job_chunks_job_part_id_job_parts"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("job_part_id", "chunk_index", name=op.f("pk_job_chunks")),
    )


def downgrade() -> None:
    op.drop_table("job_chunks")
    with op.batch_alter_table("job_parts", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_job_parts_job_id"))

    op.drop_table("job_parts")
    op.drop_table("job_families")
    op.drop_table("family_plans")
    op.drop_table("drop_claims")
    op.drop_table("jobs")
