"""Jobs (issue 15): the store's identity, one row with a random id.

Workers of several stores may share one broker; each store's tasks go to a queue named
after this id, so that a worker never takes another store's tasks.

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-21
"""

from __future__ import annotations

import uuid
from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    table = op.create_table(
        "store_identity",
        sa.Column("one", sa.Integer(), nullable=False),
        sa.Column("store_id", sa.String(length=36), nullable=False),
        sa.CheckConstraint("one = 1", name=op.f("ck_store_identity_one_row")),
        sa.PrimaryKeyConstraint("one", name=op.f("pk_store_identity")),
    )
    op.bulk_insert(table, [{"one": 1, "store_id": str(uuid.uuid4())}])


def downgrade() -> None:
    op.drop_table("store_identity")
