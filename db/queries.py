"""Read queries with typed results.

Every function takes a :class:`~sqlalchemy.orm.Session` (one unit of work, the
caller's) and returns frozen dataclasses. Grouping and counting happen in SQL;
layout keys are ordered byte-wise (the key column's collation is ``C`` on
PostgreSQL and ``BINARY`` on SQLite, both code-point order for these ASCII keys).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from sqlalchemy import Row, Select, and_, distinct, exists, func, select
from sqlalchemy.orm import Session

from db.models import (
    ConfigurationRow,
    FamilyMemberRow,
    FamilyRow,
    JobPartRow,
    KitRow,
    LayoutRow,
    MetricRow,
    PartRevisionRow,
    PartRow,
    RunRow,
)
from enumerator.layout import Peg, parse_key

_IN_BATCH = 500


def raw_rows(session: Session, stmt: Select[Any]) -> list[tuple[Any, ...]]:
    """All rows of a Core ``select`` as the driver's plain tuples, without SQLAlchemy's
    result processing (several times faster on large reads). Only for columns the
    driver already returns as the Python values wanted (numbers, text): no JSON or
    date columns, whose conversion SQLAlchemy would do."""
    conn = session.connection()
    compiled = stmt.compile(dialect=conn.dialect, compile_kwargs={"render_postcompile": True})
    params = compiled.construct_params()
    args: Any = (
        tuple(params[k] for k in compiled.positiontup or ()) if compiled.positional else params
    )
    cur = conn.connection.cursor()
    try:
        cur.execute(str(compiled), args)
        return [tuple(r) for r in cur.fetchall()]
    finally:
        cur.close()


@dataclass(frozen=True)
class FixtureCounts:
    """SPEC 3 counts: distinct canonical keys (by type) and distinct (key, pose) pairs."""

    fixtures: int
    type_i: int
    type_ii: int
    configurations: int

    def to_dict(self) -> dict[str, int]:
        return asdict(self)


@dataclass(frozen=True)
class Pose:
    """A stored configuration of a layout: the pose in the key's frame, its pegs (in
    key order) with the edge each touches and its contact parameter (when stored)."""

    configuration_id: int
    theta: float
    x: float
    y: float
    gap_x: float
    pegs: tuple[Peg, ...]
    edges: tuple[int, ...]
    u: tuple[float | None, ...]
    lambda_: tuple[float, ...] | None

    def to_spec(self, key: str, type_: str) -> dict[str, Any]:
        """The SPEC-8 configuration dict (with ``u``/``lambda`` when they are stored)."""
        out: dict[str, Any] = {
            "key": key,
            "type": type_,
            "theta": self.theta,
            "x": self.x,
            "y": self.y,
            "gap_x": self.gap_x,
            "pegs": [
                {**p.to_dict(), "edge": e} for p, e in zip(self.pegs, self.edges, strict=True)
            ],
        }
        if all(v is not None for v in self.u):
            out["u"] = list(self.u)
        if self.lambda_ is not None:
            out["lambda"] = list(self.lambda_)
        return out


@dataclass(frozen=True)
class Fixture:
    """A layout (canonical key) of a part revision with all its poses."""

    layout_id: int
    key: str
    type: str
    poses: tuple[Pose, ...]


@dataclass(frozen=True)
class FixturePage:
    revision_id: int
    kit_id: int
    counts: FixtureCounts
    fixtures: tuple[Fixture, ...]
    next_after: str | None  # pass as ``after`` for the next page; None on the last


@dataclass(frozen=True)
class PartPoses:
    part: str
    revision_id: int
    poses: tuple[Pose, ...]


@dataclass(frozen=True)
class SharedLayout:
    """A layout held by ``n_parts`` distinct parts of the set, with their poses."""

    layout_id: int
    key: str
    type: str
    n_parts: int
    parts: tuple[PartPoses, ...]


@dataclass(frozen=True)
class UnfixturedPart:
    part: str
    revision_id: int | None
    run_id: int | None  # the completed run that found nothing; None: not planned


# ----------------------------------------------------------------- helpers

_CONFIG_COLUMNS = (
    ConfigurationRow.id,
    ConfigurationRow.layout_id,
    ConfigurationRow.part_revision_id,
    ConfigurationRow.theta,
    ConfigurationRow.x,
    ConfigurationRow.y,
    ConfigurationRow.gap_x,
    ConfigurationRow.e1,
    ConfigurationRow.e2,
    ConfigurationRow.e3,
    ConfigurationRow.e4,
    ConfigurationRow.u1,
    ConfigurationRow.u2,
    ConfigurationRow.u3,
    ConfigurationRow.u4,
    ConfigurationRow.lambda1,
    ConfigurationRow.lambda2,
    ConfigurationRow.lambda3,
    ConfigurationRow.lambda4,
)


def _pose(row: Row[Any], key: str) -> Pose:
    edges, us, lams = row[7:11], row[11:15], row[15:19]
    lam = None if any(v is None for v in lams) else tuple(float(v) for v in lams)
    return Pose(
        int(row[0]), row[3], row[4], row[5], row[6], parse_key(key).slots,
        tuple(int(e) for e in edges), tuple(us), lam,
    )  # fmt: skip


def _batches(ids: Sequence[int]) -> Iterable[Sequence[int]]:
    for k in range(0, len(ids), _IN_BATCH):
        yield ids[k : k + _IN_BATCH]


def _poses_by(
    session: Session, kit_id: int, revision_ids: Sequence[int], layouts: dict[int, str]
) -> dict[tuple[int, int], list[Pose]]:
    """Poses of the given revisions on the given layouts, by (layout id, revision id)."""
    out: dict[tuple[int, int], list[Pose]] = {}
    ids = sorted(layouts)
    for batch in _batches(ids):
        rows = session.execute(
            select(*_CONFIG_COLUMNS)
            .where(
                ConfigurationRow.kit_id == kit_id,
                ConfigurationRow.part_revision_id.in_(revision_ids),
                ConfigurationRow.layout_id.in_(batch),
            )
            .order_by(ConfigurationRow.layout_id, ConfigurationRow.theta)
        )
        for row in rows:
            out.setdefault((row[1], row[2]), []).append(_pose(row, layouts[row[1]]))
    return out


# ----------------------------------------------------------------- queries


def fixture_counts(session: Session, revision_id: int, kit_id: int) -> FixtureCounts:
    """Fixtures (distinct layouts) by type and configurations of a revision with a kit."""
    rows = session.execute(
        select(LayoutRow.type, func.count(distinct(LayoutRow.id)), func.count())
        .select_from(ConfigurationRow)
        .join(LayoutRow, LayoutRow.id == ConfigurationRow.layout_id)
        .where(ConfigurationRow.part_revision_id == revision_id, ConfigurationRow.kit_id == kit_id)
        .group_by(LayoutRow.type)
    ).all()
    by = {t: (int(n), int(c)) for t, n, c in rows}
    n1, c1 = by.get("I", (0, 0))
    n2, c2 = by.get("II", (0, 0))
    return FixtureCounts(n1 + n2, n1, n2, c1 + c2)


def list_fixtures(
    session: Session,
    revision_id: int,
    kit_id: int,
    *,
    limit: int = 50,
    after: str | None = None,
    type_: str | None = None,
) -> FixturePage:
    """One page of a revision's fixtures, by key, each with its poses (by theta).

    Keyset pagination: pass the page's ``next_after`` as ``after`` for the next one.
    """
    if limit < 1:
        raise ValueError(f"limit must be at least 1, got {limit}")
    has_config = exists().where(
        ConfigurationRow.layout_id == LayoutRow.id,
        ConfigurationRow.part_revision_id == revision_id,
        ConfigurationRow.kit_id == kit_id,
    )
    q = select(LayoutRow.id, LayoutRow.key, LayoutRow.type).where(
        LayoutRow.kit_id == kit_id, has_config
    )
    if after is not None:
        q = q.where(LayoutRow.key > after)
    if type_ is not None:
        q = q.where(LayoutRow.type == type_)
    rows = session.execute(q.order_by(LayoutRow.key).limit(limit + 1)).all()
    more = len(rows) > limit
    rows = rows[:limit]
    layouts = {int(r[0]): str(r[1]) for r in rows}
    poses = _poses_by(session, kit_id, [revision_id], layouts)
    fixtures = tuple(
        Fixture(int(lid), key, typ, tuple(poses.get((lid, revision_id), ())))
        for lid, key, typ in rows
    )
    return FixturePage(
        revision_id,
        kit_id,
        fixture_counts(session, revision_id, kit_id),
        fixtures,
        fixtures[-1].key if more and fixtures else None,
    )


def shared_layouts(
    session: Session,
    kit_id: int,
    revision_ids: Sequence[int],
    *,
    min_parts: int | None = None,
    limit: int | None = None,
) -> list[SharedLayout]:
    """Layouts held by at least ``min_parts`` (default: all) distinct parts of the set.

    Grouped and counted in SQL; most widely shared first, then by key. Each comes
    with every given revision's poses for it.
    """
    revision_ids = sorted(set(revision_ids))
    if not revision_ids:
        return []
    n_parts = func.count(distinct(PartRevisionRow.part_id))
    if min_parts is None:
        min_parts = int(
            session.scalar(
                select(func.count(distinct(PartRevisionRow.part_id))).where(
                    PartRevisionRow.id.in_(revision_ids)
                )
            )
            or 0
        )
    q = (
        select(LayoutRow.id, LayoutRow.key, LayoutRow.type, n_parts.label("n_parts"))
        .select_from(ConfigurationRow)
        .join(PartRevisionRow, PartRevisionRow.id == ConfigurationRow.part_revision_id)
        .join(LayoutRow, LayoutRow.id == ConfigurationRow.layout_id)
        .where(
            ConfigurationRow.kit_id == kit_id,
            ConfigurationRow.part_revision_id.in_(revision_ids),
        )
        .group_by(LayoutRow.id, LayoutRow.key, LayoutRow.type)
        .having(n_parts >= max(min_parts, 1))
        .order_by(n_parts.desc(), LayoutRow.key)
    )
    if limit is not None:
        q = q.limit(limit)
    groups = session.execute(q).all()
    layouts = {int(g[0]): str(g[1]) for g in groups}
    names: dict[int, str] = {
        int(r): str(n)
        for r, n in session.execute(
            select(PartRevisionRow.id, PartRow.name)
            .join(PartRow, PartRow.id == PartRevisionRow.part_id)
            .where(PartRevisionRow.id.in_(revision_ids))
        )
    }
    poses = _poses_by(session, kit_id, revision_ids, layouts)
    out = []
    for lid, key, typ, n in groups:
        parts = tuple(
            PartPoses(names[r], r, tuple(poses[(lid, r)]))
            for r in sorted(revision_ids, key=lambda r: (names[r], r))
            if (lid, r) in poses
        )
        out.append(SharedLayout(int(lid), key, typ, int(n), parts))
    return out


# The one statement of "current revision, latest completed run" (SQL expressions, so
# that one part, a family and a whole query all use the same rule).


def current_revision(part_id: Any) -> Any:
    """The scalar subquery of a part's current revision id: its most recently
    registered one (``part_id`` a value or a correlated column)."""
    r = PartRevisionRow.__table__.alias("current_rev")
    return (
        select(r.c.id)
        .where(r.c.part_id == part_id)
        .order_by(r.c.registered_at.desc(), r.c.id.desc())
        .limit(1)
        .scalar_subquery()
    )


def completed_run(revision_id: Any, kit_id: Any) -> Any:
    """The scalar subquery of a revision's latest completed run id with a kit (NULL when
    it was never planned with it)."""
    return (
        select(func.max(RunRow.id))
        .where(
            RunRow.part_revision_id == revision_id,
            RunRow.kit_id == kit_id,
            RunRow.status == "completed",
        )
        .scalar_subquery()
    )


def current_revision_id(session: Session, part_name: str) -> int | None:
    """A part's current revision: its most recently registered one."""
    return session.scalar(select(current_revision(PartRow.id)).where(PartRow.name == part_name))


def completed_run_id(session: Session, revision_id: int, kit_id: int) -> int | None:
    """A revision's latest completed run with a kit; ``None`` when never planned."""
    run = session.scalar(select(completed_run(revision_id, kit_id)))
    return None if run is None else int(run)


def manifest_revision(session: Session, revision_id: int) -> str | None:
    """The revision a PLM manifest gave a stored part revision ("A", "B"...), from its
    latest job; ``None`` for a part stored without a manifest."""
    label = session.scalar(
        select(JobPartRow.revision)
        .where(JobPartRow.revision_id == revision_id, JobPartRow.revision != "")
        .order_by(JobPartRow.updated_at.desc(), JobPartRow.id.desc())
        .limit(1)
    )
    return None if label is None else str(label)


def metric_values(
    session: Session, configuration_ids: Sequence[int], names: Sequence[str]
) -> dict[int, dict[str, float]]:
    """Stored values of the metrics ``names`` (``F_com``, ``F_ball``: metrics without
    parameters) by configuration id; configurations without them are left out."""
    out: dict[int, dict[str, float]] = {}
    for batch in _batches(sorted(configuration_ids)):
        rows = session.execute(
            select(MetricRow.configuration_id, MetricRow.name, MetricRow.value).where(
                MetricRow.configuration_id.in_(batch), MetricRow.name.in_(list(names))
            )
        )
        for cid, name, value in rows:
            out.setdefault(int(cid), {})[str(name)] = float(value)
    return out


def parts_without_fixtures(
    session: Session, family: str, kit_id: int, *, include_unplanned: bool = False
) -> list[UnfixturedPart]:
    """Members of ``family`` whose current revision has a completed run with ``kit_id``
    and no configuration (SPEC 6: cannot be fixtured with the kit); with
    ``include_unplanned`` also those with no completed run (``run_id`` None)."""
    current = current_revision(PartRow.id)
    last_run = completed_run(PartRevisionRow.id, kit_id)
    has_config = exists().where(
        ConfigurationRow.part_revision_id == PartRevisionRow.id,
        ConfigurationRow.kit_id == kit_id,
    )
    q = (
        select(PartRow.name, PartRevisionRow.id, last_run.label("run_id"))
        .select_from(FamilyRow)
        .join(FamilyMemberRow, FamilyMemberRow.family_id == FamilyRow.id)
        .join(PartRow, PartRow.id == FamilyMemberRow.part_id)
        .outerjoin(PartRevisionRow, and_(PartRevisionRow.id == current))
        .where(FamilyRow.name == family, ~has_config)
        .order_by(PartRow.name)
    )
    out = []
    for name, rev, run in session.execute(q):
        if run is None and not include_unplanned:
            continue
        out.append(UnfixturedPart(name, rev, run))
    return out


@dataclass(frozen=True)
class IntegrityReport:
    """Configurations whose references do not hold (all zero in a healthy store)."""

    missing_revision: int
    missing_kit: int
    layout_of_other_kit: int  # layout missing, or belonging to another kit

    @property
    def ok(self) -> bool:
        return not (self.missing_revision or self.missing_kit or self.layout_of_other_kit)


def integrity_problems(session: Session) -> IntegrityReport:
    """Check the references that ``configurations`` keeps without foreign keys."""
    c = ConfigurationRow

    def orphans(*conds: Any) -> int:
        return int(session.scalar(select(func.count()).select_from(c).where(*conds)) or 0)

    return IntegrityReport(
        orphans(~exists().where(PartRevisionRow.id == c.part_revision_id)),
        orphans(~exists().where(KitRow.id == c.kit_id)),
        orphans(~exists().where(LayoutRow.id == c.layout_id, LayoutRow.kit_id == c.kit_id)),
    )
