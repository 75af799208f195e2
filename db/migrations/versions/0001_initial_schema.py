"""Initial schema: kits, parts, revisions, families, runs, layouts, configurations, metrics.

Revision ID: 0001
Revises:
Create Date: 2026-12-12
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "configurations",
        sa.Column("id", sa.BigInteger().with_variant(sa.Integer(), "sqlite"), nullable=False),
        sa.Column("part_revision_id", sa.Integer(), nullable=False),
        sa.Column("kit_id", sa.Integer(), nullable=False),
        sa.Column("layout_id", sa.Integer(), nullable=False),
        sa.Column("theta_urad", sa.Integer(), nullable=False),
        sa.Column("theta", sa.Double(), nullable=False),
        sa.Column("x", sa.Double(), nullable=False),
        sa.Column("y", sa.Double(), nullable=False),
        sa.Column("gap_x", sa.Double(), nullable=False),
        sa.Column("e1", sa.Integer(), nullable=False),
        sa.Column("e2", sa.Integer(), nullable=False),
        sa.Column("e3", sa.Integer(), nullable=False),
        sa.Column("e4", sa.Integer(), nullable=False),
        sa.Column("u1", sa.Double(), nullable=True),
        sa.Column("u2", sa.Double(), nullable=True),
        sa.Column("u3", sa.Double(), nullable=True),
        sa.Column("u4", sa.Double(), nullable=True),
        sa.Column("lambda1", sa.Double(), nullable=True),
        sa.Column("lambda2", sa.Double(), nullable=True),
        sa.Column("lambda3", sa.Double(), nullable=True),
        sa.Column("lambda4", sa.Double(), nullable=True),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_configurations")),
        sa.UniqueConstraint(
            "part_revision_id",
            "kit_id",
            "layout_id",
            "theta_urad",
            name=op.f("uq_configurations_part_revision_id_kit_id_layout_id_theta_urad"),
        ),
    )
    op.create_table(
        "kits",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("content_hash", sa.String(length=64), nullable=False),
        sa.Column("units", sa.String(length=2), nullable=False),
        sa.Column("lx", sa.Double(), nullable=False),
        sa.Column("ly", sa.Double(), nullable=False),
        sa.Column("radii", sa.JSON(), nullable=False),
        sa.Column("nx", sa.Integer(), nullable=True),
        sa.Column("ny", sa.Integer(), nullable=True),
        sa.Column("sigma_min", sa.Double(), nullable=False),
        sa.Column("sigma_max", sa.Double(), nullable=True),
        sa.Column("definition", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_kits")),
        sa.UniqueConstraint("content_hash", name=op.f("uq_kits_content_hash")),
    )
    op.create_table(
        "parts",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_parts")),
        sa.UniqueConstraint("name", name=op.f("uq_parts_name")),
    )
    op.create_table(
        "families",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("kit_id", sa.Integer(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["kit_id"], ["kits.id"], name=op.f("fk_families_kit_id_kits")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_families")),
        sa.UniqueConstraint("name", name=op.f("uq_families_name")),
    )
    op.create_table(
        "layouts",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("kit_id", sa.Integer(), nullable=False),
        sa.Column(
            "key", sa.Text().with_variant(sa.Text(collation="C"), "postgresql"), nullable=False
        ),
        sa.Column("type", sa.String(length=2), nullable=False),
        sa.Column("p1_i", sa.Integer(), nullable=False),
        sa.Column("p1_j", sa.Integer(), nullable=False),
        sa.Column("p1_r", sa.Integer(), nullable=False),
        sa.Column("p2_i", sa.Integer(), nullable=False),
        sa.Column("p2_j", sa.Integer(), nullable=False),
        sa.Column("p2_r", sa.Integer(), nullable=False),
        sa.Column("p3_i", sa.Integer(), nullable=False),
        sa.Column("p3_j", sa.Integer(), nullable=False),
        sa.Column("p3_r", sa.Integer(), nullable=False),
        sa.Column("p4_i", sa.Integer(), nullable=False),
        sa.Column("p4_j", sa.Integer(), nullable=False),
        sa.Column("p4_r", sa.Integer(), nullable=False),
        sa.Column("width_left", sa.Integer(), nullable=False),
        sa.Column("width_right", sa.Integer(), nullable=False),
        sa.Column("height", sa.Integer(), nullable=False),
        sa.CheckConstraint("type IN ('I', 'II')", name=op.f("ck_layouts_type")),
        sa.ForeignKeyConstraint(["kit_id"], ["kits.id"], name=op.f("fk_layouts_kit_id_kits")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_layouts")),
        sa.UniqueConstraint("kit_id", "key", name=op.f("uq_layouts_kit_id_key")),
    )
    op.create_table(
        "metrics",
        sa.Column("id", sa.BigInteger().with_variant(sa.Integer(), "sqlite"), nullable=False),
        sa.Column(
            "configuration_id", sa.BigInteger().with_variant(sa.Integer(), "sqlite"), nullable=False
        ),
        sa.Column("name", sa.String(length=64), nullable=False),
        sa.Column("params", sa.JSON(), nullable=False),
        sa.Column("params_hash", sa.String(length=64), nullable=False),
        sa.Column("value", sa.Double(), nullable=False),
        sa.Column("worst_wrench", sa.JSON(), nullable=True),
        sa.Column("contact_forces", sa.JSON(), nullable=True),
        sa.ForeignKeyConstraint(
            ["configuration_id"],
            ["configurations.id"],
            name=op.f("fk_metrics_configuration_id_configurations"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_metrics")),
        sa.UniqueConstraint(
            "configuration_id",
            "name",
            "params_hash",
            name=op.f("uq_metrics_configuration_id_name_params_hash"),
        ),
    )
    op.create_table(
        "part_revisions",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("part_id", sa.Integer(), nullable=False),
        sa.Column("content_hash", sa.String(length=64), nullable=False),
        sa.Column("units", sa.String(length=2), nullable=False),
        sa.Column("geometry", sa.JSON(), nullable=False),
        sa.Column("edge_map", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("registered_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["part_id"],
            ["parts.id"],
            name=op.f("fk_part_revisions_part_id_parts"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_part_revisions")),
        sa.UniqueConstraint(
            "part_id", "content_hash", name=op.f("uq_part_revisions_part_id_content_hash")
        ),
    )
    op.create_index(op.f("ix_part_revisions_part_id"), "part_revisions", ["part_id"], unique=False)

    op.create_table(
        "enumeration_runs",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("part_revision_id", sa.Integer(), nullable=False),
        sa.Column("kit_id", sa.Integer(), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("n_fixtures", sa.Integer(), nullable=True),
        sa.Column("n_type_i", sa.Integer(), nullable=True),
        sa.Column("n_type_ii", sa.Integer(), nullable=True),
        sa.Column("n_configurations", sa.Integer(), nullable=True),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("enumerator_version", sa.String(length=64), nullable=False),
        sa.CheckConstraint(
            "status IN ('running', 'completed', 'failed')", name=op.f("ck_enumeration_runs_status")
        ),
        sa.ForeignKeyConstraint(
            ["kit_id"], ["kits.id"], name=op.f("fk_enumeration_runs_kit_id_kits")
        ),
        sa.ForeignKeyConstraint(
            ["part_revision_id"],
            ["part_revisions.id"],
            name=op.f("fk_enumeration_runs_part_revision_id_part_revisions"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_enumeration_runs")),
    )
    op.create_index(
        op.f("ix_enumeration_runs_kit_id"), "enumeration_runs", ["kit_id"], unique=False
    )
    op.create_index(
        op.f("ix_enumeration_runs_part_revision_id_kit_id_status"),
        "enumeration_runs",
        ["part_revision_id", "kit_id", "status"],
        unique=False,
    )

    op.create_table(
        "family_members",
        sa.Column("family_id", sa.Integer(), nullable=False),
        sa.Column("part_id", sa.Integer(), nullable=False),
        sa.ForeignKeyConstraint(
            ["family_id"],
            ["families.id"],
            name=op.f("fk_family_members_family_id_families"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["part_id"],
            ["parts.id"],
            name=op.f("fk_family_members_part_id_parts"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("family_id", "part_id", name=op.f("pk_family_members")),
    )
    op.create_index(op.f("ix_family_members_part_id"), "family_members", ["part_id"], unique=False)


def downgrade() -> None:
    op.drop_index(op.f("ix_family_members_part_id"), table_name="family_members")

    op.drop_table("family_members")
    op.drop_index(
        op.f("ix_enumeration_runs_part_revision_id_kit_id_status"), table_name="enumeration_runs"
    )
    op.drop_index(op.f("ix_enumeration_runs_kit_id"), table_name="enumeration_runs")

    op.drop_table("enumeration_runs")
    op.drop_index(op.f("ix_part_revisions_part_id"), table_name="part_revisions")

    op.drop_table("part_revisions")
    op.drop_table("metrics")
    op.drop_table("layouts")
    op.drop_table("families")
    op.drop_table("parts")
    op.drop_table("kits")
    op.drop_table("configurations")
