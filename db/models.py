"""SQLAlchemy 2 models of the store (typed ``Mapped[...]``).

The Alembic migrations in ``db/migrations/versions`` create exactly this schema;
``tests/test_db_migrations.py`` checks that they do not drift apart.

Layout keys are compared byte-wise (SPEC 3): the key columns use the ``C``
collation on PostgreSQL (SQLite compares text with ``BINARY`` by default).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    CheckConstraint,
    DateTime,
    Dialect,
    Double,
    ForeignKey,
    Index,
    Integer,
    MetaData,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

from db.errors import clean_message
from enumerator.fixture_types import FIXTURE_TYPES

NAMING = {
    "ix": "ix_%(table_name)s_%(column_0_N_name)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}

#: 64-bit ids on PostgreSQL; SQLite only auto-increments ``INTEGER PRIMARY KEY``.
BigId = BigInteger().with_variant(Integer(), "sqlite")
#: Layout keys sort byte-wise, never by a locale collation.
KeyText = Text().with_variant(Text(collation="C"), "postgresql")


class Message(TypeDecorator[str]):
    """Text of a message for people (reasons, errors): stored clean
    (:func:`db.errors.clean_message`: no NUL, no control characters, bounded)."""

    impl = Text
    cache_ok = True

    def process_bind_param(self, value: str | None, dialect: Dialect) -> str | None:
        return None if value is None else clean_message(str(value))


RUN_STATUSES = ("running", "completed", "failed")


def one_of(column: str, values: Any) -> str:
    """A check constraint's text: ``column`` holds one of ``values`` (strings)."""
    return f"{column} IN ({', '.join(repr(str(v)) for v in values)})"


#: layouts.type: the fixture types of SPEC 2, from their one statement
TYPE_CHECK = one_of("type", FIXTURE_TYPES)
TYPE_LENGTH = max(len(t) for t in FIXTURE_TYPES)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)


class KitRow(Base):
    """A fixture kit, identified by the hash of its whole content."""

    __tablename__ = "kits"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    content_hash: Mapped[str] = mapped_column(String(64), unique=True)
    units: Mapped[str] = mapped_column(String(2))
    lx: Mapped[float] = mapped_column(Double)
    ly: Mapped[float] = mapped_column(Double)
    radii: Mapped[list[float]] = mapped_column(JSON)
    nx: Mapped[int | None] = mapped_column(Integer)
    ny: Mapped[int | None] = mapped_column(Integer)
    sigma_min: Mapped[float] = mapped_column(Double)
    sigma_max: Mapped[float | None] = mapped_column(Double)  # null: unbounded
    definition: Mapped[dict[str, Any]] = mapped_column(JSON)  # Kit.to_dict()
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class PartRow(Base):
    """A part, by name; its geometry lives in its revisions."""

    __tablename__ = "parts"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(Text, unique=True)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))

    revisions: Mapped[list[PartRevisionRow]] = relationship(back_populates="part")


class PartRevisionRow(Base):
    """One geometry of a part: cleaned loops, accessible edges, keep-outs and units.

    ``content_hash`` covers exactly those (not the name), so re-registering an
    unchanged part finds its revision and its completed runs. ``registered_at`` is
    refreshed on every registration: a part's current revision is its most recently
    registered one.
    """

    __tablename__ = "part_revisions"
    __table_args__ = (UniqueConstraint("part_id", "content_hash"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    part_id: Mapped[int] = mapped_column(ForeignKey("parts.id", ondelete="CASCADE"), index=True)
    content_hash: Mapped[str] = mapped_column(String(64))
    units: Mapped[str] = mapped_column(String(2))
    geometry: Mapped[dict[str, Any]] = mapped_column(JSON)  # Part.to_dict()
    edge_map: Mapped[list[list[int]]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    registered_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))

    part: Mapped[PartRow] = relationship(back_populates="revisions")


class FamilyRow(Base):
    """A product family: parts planned with one kit (SPEC 6)."""

    __tablename__ = "families"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(Text, unique=True)
    kit_id: Mapped[int | None] = mapped_column(ForeignKey("kits.id"))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class FamilyMemberRow(Base):
    __tablename__ = "family_members"

    family_id: Mapped[int] = mapped_column(
        ForeignKey("families.id", ondelete="CASCADE"), primary_key=True
    )
    part_id: Mapped[int] = mapped_column(
        ForeignKey("parts.id", ondelete="CASCADE"), primary_key=True, index=True
    )


class RunRow(Base):
    """One enumeration of a part revision with a kit."""

    __tablename__ = "enumeration_runs"
    __table_args__ = (
        CheckConstraint(one_of("status", RUN_STATUSES), name="status"),
        Index(None, "part_revision_id", "kit_id", "status"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    part_revision_id: Mapped[int] = mapped_column(
        ForeignKey("part_revisions.id", ondelete="CASCADE")
    )
    kit_id: Mapped[int] = mapped_column(ForeignKey("kits.id"), index=True)
    status: Mapped[str] = mapped_column(String(16))
    started_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))
    n_fixtures: Mapped[int | None] = mapped_column(Integer)
    n_type_i: Mapped[int | None] = mapped_column(Integer)
    n_type_ii: Mapped[int | None] = mapped_column(Integer)
    n_configurations: Mapped[int | None] = mapped_column(Integer)
    error: Mapped[str | None] = mapped_column(Message)
    enumerator_version: Mapped[str] = mapped_column(String(64))


class LayoutRow(Base):
    """A canonical layout key of a kit, with its peg pattern as columns.

    Pegs ``p1..p4`` are in the key's order: the left triples sorted by (i, j, R),
    then the right ones. Type I is L, L, R, R; Type II is L, L, L, R. ``*_r`` is
    ``R = round(radius * 10^6)``. ``width_left``/``width_right`` are the column spans
    of each jaw's pegs and ``height`` the row span of all four (SPEC 2, V7).
    """

    __tablename__ = "layouts"
    __table_args__ = (
        UniqueConstraint("kit_id", "key"),
        CheckConstraint(TYPE_CHECK, name="type"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    kit_id: Mapped[int] = mapped_column(ForeignKey("kits.id"))
    key: Mapped[str] = mapped_column(KeyText)
    type: Mapped[str] = mapped_column(String(TYPE_LENGTH))
    p1_i: Mapped[int] = mapped_column(Integer)
    p1_j: Mapped[int] = mapped_column(Integer)
    p1_r: Mapped[int] = mapped_column(Integer)
    p2_i: Mapped[int] = mapped_column(Integer)
    p2_j: Mapped[int] = mapped_column(Integer)
    p2_r: Mapped[int] = mapped_column(Integer)
    p3_i: Mapped[int] = mapped_column(Integer)
    p3_j: Mapped[int] = mapped_column(Integer)
    p3_r: Mapped[int] = mapped_column(Integer)
    p4_i: Mapped[int] = mapped_column(Integer)
    p4_j: Mapped[int] = mapped_column(Integer)
    p4_r: Mapped[int] = mapped_column(Integer)
    width_left: Mapped[int] = mapped_column(Integer)
    width_right: Mapped[int] = mapped_column(Integer)
    height: Mapped[int] = mapped_column(Integer)


class ConfigurationRow(Base):
    """One configuration: a layout of a kit and a pose of a part revision.

    The pose is in the key's frame (SPEC 3); ``theta_urad`` is theta rounded to
    6 decimals, the pose's identity in the store. Peg ``k`` (``e_k`` its cleaned
    edge, ``u_k`` its contact parameter, ``lambda_k`` the force-closure null
    vector's entry) is pattern slot ``p_k`` of the layout.

    This is the bulk table and carries no foreign keys: on PostgreSQL each one costs
    a trigger and a row lock per inserted row, which more than doubled the ingest
    time. Integrity holds by construction: :mod:`db.ingest`, the only writer, takes
    the revision and kit from an existing run and the layout id from a join with
    that kit's layouts; :func:`db.store.delete_part_revision` removes a revision's
    rows; :func:`db.queries.integrity_problems` finds orphans if anything else wrote.
    """

    __tablename__ = "configurations"
    __table_args__ = (UniqueConstraint("part_revision_id", "kit_id", "layout_id", "theta_urad"),)

    id: Mapped[int] = mapped_column(BigId, primary_key=True)
    part_revision_id: Mapped[int] = mapped_column(Integer)  # part_revisions.id
    kit_id: Mapped[int] = mapped_column(Integer)  # kits.id
    layout_id: Mapped[int] = mapped_column(Integer)  # layouts.id, of the same kit
    theta_urad: Mapped[int] = mapped_column(Integer)
    theta: Mapped[float] = mapped_column(Double)
    x: Mapped[float] = mapped_column(Double)
    y: Mapped[float] = mapped_column(Double)
    gap_x: Mapped[float] = mapped_column(Double)
    e1: Mapped[int] = mapped_column(Integer)
    e2: Mapped[int] = mapped_column(Integer)
    e3: Mapped[int] = mapped_column(Integer)
    e4: Mapped[int] = mapped_column(Integer)
    u1: Mapped[float | None] = mapped_column(Double)
    u2: Mapped[float | None] = mapped_column(Double)
    u3: Mapped[float | None] = mapped_column(Double)
    u4: Mapped[float | None] = mapped_column(Double)
    lambda1: Mapped[float | None] = mapped_column(Double)
    lambda2: Mapped[float | None] = mapped_column(Double)
    lambda3: Mapped[float | None] = mapped_column(Double)
    lambda4: Mapped[float | None] = mapped_column(Double)


class MetricRow(Base):
    """A quality metric of a configuration (SPEC 4), e.g. ``F_ball`` or ``F_task``."""

    __tablename__ = "metrics"
    __table_args__ = (UniqueConstraint("configuration_id", "name", "params_hash"),)

    id: Mapped[int] = mapped_column(BigId, primary_key=True)
    configuration_id: Mapped[int] = mapped_column(
        BigInteger().with_variant(Integer(), "sqlite"),
        ForeignKey("configurations.id", ondelete="CASCADE"),
    )
    name: Mapped[str] = mapped_column(String(64))
    params: Mapped[dict[str, Any]] = mapped_column(JSON)
    params_hash: Mapped[str] = mapped_column(String(64))
    value: Mapped[float] = mapped_column(Double)
    worst_wrench: Mapped[list[float] | None] = mapped_column(JSON)
    contact_forces: Mapped[list[float] | None] = mapped_column(JSON)


# ----------------------------------------------------------------- jobs (issue 7)

JOB_STATUSES = ("queued", "running", "interrupted", "done", "failed")
JOB_PART_STATUSES = ("pending", "enumerating", "ranking", "done", "skipped", "rejected", "failed")


class JobRow(Base):
    """A planning job: a PLM drop or one part, run by the local runner or by Celery."""

    __tablename__ = "jobs"
    __table_args__ = (CheckConstraint(one_of("status", JOB_STATUSES), name="status"),)

    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    kind: Mapped[str] = mapped_column(String(8))  # "drop" or "part"
    backend: Mapped[str] = mapped_column(String(8))  # "local" or "celery"
    status: Mapped[str] = mapped_column(String(16))
    drop_dir: Mapped[str | None] = mapped_column(Text)
    drop_key: Mapped[str | None] = mapped_column(String(64))
    kit_id: Mapped[int] = mapped_column(ForeignKey("kits.id"))
    kit_source: Mapped[str | None] = mapped_column(Text)
    options: Mapped[dict[str, Any]] = mapped_column(JSON)  # what the tasks need of the settings
    error: Mapped[str | None] = mapped_column(Message)
    report: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))


class JobPartRow(Base):
    """One part of a job (a manifest row): its state in the pipeline and its outcome."""

    __tablename__ = "job_parts"
    __table_args__ = (
        UniqueConstraint("job_id", "line"),
        CheckConstraint(one_of("status", JOB_PART_STATUSES), name="status"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    line: Mapped[int] = mapped_column(Integer)  # manifest line (0: a part given directly)
    part_number: Mapped[str] = mapped_column(Text)
    revision: Mapped[str] = mapped_column(Text)
    family: Mapped[str | None] = mapped_column(Text)
    geometry: Mapped[str | None] = mapped_column(Text)  # path inside the drop
    source: Mapped[dict[str, Any] | None] = mapped_column(JSON)  # part JSON or manifest row
    status: Mapped[str] = mapped_column(String(16))
    reason: Mapped[str | None] = mapped_column(Message)
    revision_id: Mapped[int | None] = mapped_column(ForeignKey("part_revisions.id"))
    run_id: Mapped[int | None] = mapped_column(ForeignKey("enumeration_runs.id"))
    n_chunks: Mapped[int | None] = mapped_column(Integer)
    chunk_items: Mapped[int | None] = mapped_column(Integer)
    n_fixtures: Mapped[int | None] = mapped_column(Integer)
    n_configurations: Mapped[int | None] = mapped_column(Integer)
    best_metric: Mapped[float | None] = mapped_column(Double)
    updated_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class JobChunkRow(Base):
    """A finished enumeration chunk of a job part (completion is counted here, in SQL)."""

    __tablename__ = "job_chunks"

    job_part_id: Mapped[int] = mapped_column(
        ForeignKey("job_parts.id", ondelete="CASCADE"), primary_key=True
    )
    chunk_index: Mapped[int] = mapped_column(Integer, primary_key=True)
    configurations: Mapped[int] = mapped_column(Integer)  # found by the chunk (before merging)
    finished_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class JobFamilyRow(Base):
    """A family touched by a job, planned once all its parts in the job are settled."""

    __tablename__ = "job_families"

    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    family: Mapped[str] = mapped_column(Text, primary_key=True)
    status: Mapped[str] = mapped_column(String(16))  # pending, done, failed
    plan_id: Mapped[int | None] = mapped_column(ForeignKey("family_plans.id"))
    error: Mapped[str | None] = mapped_column(Message)


class FamilyPlanRow(Base):
    """A family's shared fixtures and changeover plan for one set of member revisions.

    ``members_hash`` covers the member revisions and the metric: a family is planned
    again only when a member changes."""

    __tablename__ = "family_plans"
    __table_args__ = (UniqueConstraint("family_id", "kit_id", "members_hash"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    family_id: Mapped[int] = mapped_column(ForeignKey("families.id", ondelete="CASCADE"))
    kit_id: Mapped[int] = mapped_column(ForeignKey("kits.id"))
    members_hash: Mapped[str] = mapped_column(String(64))
    members: Mapped[list[Any]] = mapped_column(JSON)
    metric: Mapped[str] = mapped_column(String(16))
    plan: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class DropClaimRow(Base):
    """A drop claimed for planning, by the hash of its files: each is planned once."""

    __tablename__ = "drop_claims"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    content_key: Mapped[str] = mapped_column(String(64), unique=True)
    path: Mapped[str] = mapped_column(Text)
    job_id: Mapped[str | None] = mapped_column(ForeignKey("jobs.id", ondelete="SET NULL"))
    error: Mapped[str | None] = mapped_column(Message)
    claimed_at: Mapped[datetime] = mapped_column(DateTime(timezone=True))


class StoreIdentityRow(Base):
    """The store's identity: one row, a random id written by migration 0004.

    Celery tasks carry row ids only, so a worker must serve exactly one store: the
    queue is named after this id (:func:`jobs.celery_app.store_queue`)."""

    __tablename__ = "store_identity"
    __table_args__ = (CheckConstraint("one = 1", name="one_row"),)

    one: Mapped[int] = mapped_column(Integer, primary_key=True)
    store_id: Mapped[str] = mapped_column(String(36))
