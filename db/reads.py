"""The store's read model: what the API, the viewer, the CLI and the jobs read.

- a stored part's configurations as the columnar :class:`~enumerator.keys.Canonical`
  with their row ids and the stored values of the metrics asked for
  (:func:`stored_configurations`; with the result's header
  :func:`stored_result`): every reader of stored configurations starts here;
- family members by the one rule "current revision, latest completed run"
  (:func:`family_members`; the rule itself is :func:`db.queries.current_revision` and
  :func:`db.queries.completed_run`);
- the stored plan of a family's current members (:func:`stored_plan`);
- kit resolution (:func:`resolve_kit`).

Readers serve what is stored and compute only what is not (a part stored without
metrics, a metric or family plan that was never stored), then store it on the way out
with :func:`store_part_metrics` / :func:`store_plan`, in a short unit of work of its own.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from sqlalchemy import bindparam, func, select
from sqlalchemy.orm import Session, aliased

from db.keys import content_hash
from db.models import (
    ConfigurationRow,
    FamilyMemberRow,
    FamilyPlanRow,
    FamilyRow,
    KitRow,
    LayoutRow,
    MetricRow,
    PartRevisionRow,
    PartRow,
    RunRow,
)
from db.queries import completed_run, current_revision, raw_rows
from db.store import PreparedMetrics, _insert_ignore, kit_of, prepare_metric_arrays
from enumerator.fixture_types import KIND_OF_TYPE, RIGHT_OF_TYPE
from enumerator.keys import Canonical
from enumerator.layout import RADIUS_SCALE
from enumerator.model import Kit, Part, parse_kit, parse_part
from formats.spec8 import result_dict
from ranking.registry import DEFAULT_METRICS, STORED_NAMES

if TYPE_CHECKING:
    from ranking.contacts import ContactSet
    from ranking.family import PartConfigs
    from ranking.worst import WorstCase

# the metrics a store keeps per configuration (without parameters), by API/CLI name
STORED_METRICS = {m: STORED_NAMES[m] for m in DEFAULT_METRICS}
NO_PARAMS = content_hash({})


class NotStored(LookupError):
    """The thing asked for is not in the store."""


class Ambiguous(ValueError):
    """The request does not say which of several stored things it means."""


# ----------------------------------------------------------------- kits


def planned_kits(s: Session, revision_id: int) -> list[int]:
    """Kits a revision has a completed run with."""
    return sorted(
        s.scalars(
            select(RunRow.kit_id)
            .where(RunRow.part_revision_id == revision_id, RunRow.status == "completed")
            .distinct()
        )
    )


def resolve_kit(s: Session, revision_id: int, kit_id: int | None, part: str) -> int:
    """The kit to read: the one given (it must exist), else the only one planned."""
    if kit_id is not None:
        if s.get(KitRow, kit_id) is None:
            raise NotStored(f"kit {kit_id} is not in the store")
        return kit_id
    kits = planned_kits(s, revision_id)
    if len(kits) == 1:
        return kits[0]
    if not kits:
        raise NotStored(f"part {part!r} has not been planned with any kit yet")
    raise Ambiguous(f"part {part!r} was planned with kits {', '.join(map(str, kits))}: give kit=ID")


class PartRun(NamedTuple):
    revision_id: int
    kit_id: int
    run_id: int


def _part_run_query(with_kit: bool) -> Any:
    cur = (
        select(current_revision(PartRow.id).label("rev"))
        .where(PartRow.name == bindparam("part"))
        .scalar_subquery()
    )
    q = (
        select(RunRow.part_revision_id, RunRow.kit_id, func.max(RunRow.id))
        .where(RunRow.part_revision_id == cur, RunRow.status == "completed")
        .group_by(RunRow.part_revision_id, RunRow.kit_id)
        .limit(2)
    )
    return q.where(RunRow.kit_id == bindparam("kit")) if with_kit else q


# built once: the hottest read of the API pays for no statement construction
_PART_RUN = {False: _part_run_query(False), True: _part_run_query(True)}


_Compiled = tuple[str, tuple[str, ...] | None, dict[str, Any]]
_COMPILED: dict[tuple[str, bool], _Compiled] = {}


def _compiled(dialect: Any, with_kit: bool) -> _Compiled:
    """:data:`_PART_RUN`'s SQL for a dialect, its parameters' order (``None``: by
    name) and the values of its fixed parameters, compiled once."""
    got = _COMPILED.get((dialect.name, with_kit))
    if got is None:
        c = _PART_RUN[with_kit].compile(dialect=dialect)
        got = _COMPILED[(dialect.name, with_kit)] = (
            str(c),
            tuple(c.positiontup or ()) if c.positional else None,
            dict(c.construct_params({"part": None, "kit": None})),
        )
    return got


def part_run(s: Session, part: str, kit_id: int | None) -> PartRun | None:
    """A part's current revision, the kit to read (:func:`resolve_kit`'s rule) and its
    latest completed run with it, in one query; ``None`` when that rule has no single
    answer (the part is not stored, not planned, planned with several kits, or the kit
    is unknown: the caller asks the step-by-step functions, which say which)."""
    conn = s.connection()
    sql, names, fixed = _compiled(conn.dialect, kit_id is not None)
    values = {**fixed, "part": part, "kit": kit_id}
    cur = conn.connection.cursor()
    try:  # the driver's cursor: SQLAlchemy's execution context cost more than the query
        cur.execute(sql, tuple(values[n] for n in names) if names is not None else values)
        rows = cur.fetchall()
    finally:
        cur.close()
    if len(rows) != 1:
        return None
    rev, kit, run = rows[0]
    return PartRun(int(rev), int(kit), int(run))


# ----------------------------------------------------------------- members


class Member(NamedTuple):
    part: str
    revision_id: int | None  # None: no revision registered
    run_id: int | None  # the latest completed run with the kit; None: not planned


def family_members(s: Session, family_id: int, kit_id: int) -> list[Member]:
    """A family's members by name: current revision, latest completed run with the kit
    (one query)."""
    cur = (
        select(PartRow.name.label("name"), current_revision(PartRow.id).label("rev"))
        .join(FamilyMemberRow, FamilyMemberRow.part_id == PartRow.id)
        .where(FamilyMemberRow.family_id == family_id)
        .subquery()
    )
    rows = s.execute(
        select(cur.c.name, cur.c.rev, completed_run(cur.c.rev, kit_id)).order_by(cur.c.name)
    ).all()
    return [
        Member(str(n), None if r is None else int(r), None if run is None else int(run))
        for n, r, run in rows
    ]


def members_hash(members: Sequence[Member], metric: str) -> str:
    """What a stored plan is keyed by: the planned members' revisions and the metric."""
    planned = [[m.part, m.revision_id] for m in members if m.run_id is not None]
    return content_hash({"members": planned, "metric": metric})


# ----------------------------------------------------------------- configurations


_PEG_COLUMNS = [getattr(LayoutRow, f"p{k}_{c}") for k in range(1, 5) for c in "ijr"]


@dataclass(frozen=True)
class StoredConfigs:
    """Stored configurations (with row ids, by key, then theta, then id: the order of a
    result) and the stored values of some metrics: ``metrics`` name -> (N,), NaN where
    none is stored."""

    configs: Canonical
    metrics: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.configs)

    def has(self, name: str) -> bool:
        """Every configuration has a stored value of metric ``name``."""
        v = self.metrics.get(name)
        return v is not None and not bool(np.isnan(v).any())


def _read(s: Session, metrics: Sequence[str], u_lambda: bool, *where: Any) -> StoredConfigs:
    """The read of stored configurations: pose, edges, ``u``, ``lambda`` and the values
    of ``metrics`` (API names) per configuration, then key, type and pegs once per
    layout (far fewer rows: a layout's columns are not repeated for each of its
    configurations), sorted as a result."""
    names = [STORED_METRICS[m] for m in metrics]
    joined = [aliased(MetricRow, name=f"m_{k}") for k in range(len(names))]
    c = ConfigurationRow
    extra = [c.u1, c.u2, c.u3, c.u4, c.lambda1, c.lambda2, c.lambda3, c.lambda4]
    q = select(
        c.id, c.layout_id, c.theta, c.x, c.y, c.gap_x, c.e1, c.e2, c.e3, c.e4,
        *(m.value for m in joined), *(extra if u_lambda else ()),
    )  # fmt: skip
    for m, name in zip(joined, names, strict=True):
        q = q.outerjoin(
            m, (m.configuration_id == c.id) & (m.name == name) & (m.params_hash == NO_PARAMS)
        )
    rows = raw_rows(s, q.where(*where))
    n = len(rows)
    if not n:
        empty = replace(Canonical.concat([]), ids=np.zeros(0, dtype=np.int64))
        return StoredConfigs(empty, {m: np.zeros(0) for m in metrics})
    used = select(c.layout_id).where(*where).scalar_subquery()
    lays = raw_rows(
        s,
        select(LayoutRow.id, LayoutRow.key, LayoutRow.type, *_PEG_COLUMNS).where(
            LayoutRow.id.in_(used)
        ),
    )
    lays.sort(key=lambda r: r[1])  # byte-wise key order, as the store's
    # whole tables at once, in C: no per-row Python objects past the driver's tuples
    larr = np.array(lays, dtype=object)  # (L, 15) id, key, type, then 4 x (i, j, r)
    lay_id = larr[:, 0].astype(np.int64)
    # (N, 10 + metrics [+ 8]): NULL -> NaN; ids, layouts and edges are integers, exact
    # in a float64 (< 2**53)
    arr = np.array(rows, dtype=float)
    ids = arr[:, 0].astype(np.int64)
    # each configuration's layout, as its index in key order
    by_id = np.argsort(lay_id)
    at = by_id[np.searchsorted(lay_id, arr[:, 1].astype(np.int64), sorter=by_id)]
    order = np.lexsort((ids, arr[:, 2], at))  # by key, then theta, then id
    at = at[order]
    arr = arr[order]

    def f(k: int) -> np.ndarray:
        return np.ascontiguousarray(arr[:, k])

    pegs = larr[:, 3:].astype(np.int64).reshape(len(lays), 4, 3)[at]  # (N, 4, 3)
    m0 = 10 + len(metrics)  # u and lambda follow the metrics
    u = arr[:, m0 : m0 + 4].copy() if u_lambda else None
    lam = arr[:, m0 + 4 : m0 + 8].copy() if u_lambda else None
    types = larr[:, 2].tolist()
    cc = Canonical(
        key=larr[:, 1][at],
        kind=np.array([KIND_OF_TYPE[t] for t in types], dtype=np.int8)[at],
        theta=f(2),
        x=f(3),
        y=f(4),
        gap_x=f(5),
        right=np.array([RIGHT_OF_TYPE[t] for t in types], dtype=bool).reshape(-1, 4)[at],
        hole=pegs[..., :2].copy(),
        radius=pegs[..., 2] / RADIUS_SCALE,
        edge=arr[:, 6:10].astype(np.int64),
        ids=ids[order],
        u=None if u is None or np.isnan(u).all() else u,
        lam=None if lam is None or np.isnan(lam).all() else lam,
    )
    # a missing value (NULL) becomes NaN
    values = {m: f(10 + k) for k, m in enumerate(metrics)}
    return StoredConfigs(cc, values)


def stored_configurations(
    s: Session,
    revision_id: int,
    kit_id: int,
    metrics: Sequence[str] = (),
    u_lambda: bool = True,
) -> StoredConfigs:
    """Every stored configuration of a revision with a kit, with its row id, its
    stored ``u`` and ``lambda`` (unless ``u_lambda`` is false: a listing needs neither)
    and the stored values of ``metrics`` (API names, keys of :data:`STORED_METRICS`),
    by key, then theta, then id: the order of a result. Pegs come from the layout's
    slots (key order); two queries (the configurations, then their layouts)."""
    c = ConfigurationRow
    return _read(s, metrics, u_lambda, c.part_revision_id == revision_id, c.kit_id == kit_id)


@dataclass(frozen=True)
class StoredResult:
    """A stored revision's configurations with a kit and the header of their result
    (part, units, geometry in the kit's units, edge map, kit: :func:`stored_header`)."""

    header: dict[str, Any]
    configs: Canonical

    def to_spec(self, ids: bool = False) -> dict[str, Any]:
        """The SPEC 8 result (``"id"`` on each configuration when ``ids``)."""
        return result_dict(self.header, self.configs, ids=ids)

    def part(self) -> Part:
        """The part, in the kit's units, named as stored."""
        return header_part(self.header)

    def kit(self) -> Kit:
        return parse_kit(self.header["kit"], where="stored kit")


def header_part(header: Mapping[str, Any]) -> Part:
    """The part of a stored header (:func:`stored_header`), in the kit's units, named as
    stored."""
    part = parse_part(dict(header["geometry"]), where="stored part")
    return replace(part, name=str(header["part"]))


def stored_header(s: Session, revision_id: int, kit_id: int) -> dict[str, Any]:
    """A stored result without counts and configurations."""
    kit = kit_of(s, kit_id)
    name, geometry = part_geometry(s, revision_id, kit.units)
    edge_map = s.scalar(select(PartRevisionRow.edge_map).where(PartRevisionRow.id == revision_id))
    return {
        "part": name,
        "units": kit.units,
        "geometry": geometry,
        "edge_map": edge_map,
        "kit": kit.to_dict(),
    }


def stored_result(s: Session, revision_id: int, kit_id: int) -> StoredResult:
    """:func:`stored_configurations` with their result's header."""
    return StoredResult(
        stored_header(s, revision_id, kit_id), stored_configurations(s, revision_id, kit_id).configs
    )


def part_geometry(s: Session, revision_id: int, units: str) -> tuple[str, dict[str, Any]]:
    """A revision's part name and its geometry in ``units`` (the kit's)."""
    row = s.execute(
        select(PartRow.name, PartRevisionRow.geometry)
        .join(PartRow, PartRow.id == PartRevisionRow.part_id)
        .where(PartRevisionRow.id == revision_id)
    ).first()
    if row is None:
        raise NotStored(f"part revision {revision_id} is not in the store")
    name, geometry = str(row[0]), dict(row[1])
    if geometry.get("units") != units:  # the tolerance is in the kit's units
        # (a stored geometry is a cleaned part's: parsing it again gives its own vertices)
        geometry = parse_part(geometry, where="stored part").in_units(units).to_dict()
    return name, geometry


def members_configs(
    s: Session, revision_ids: Sequence[int], kit_id: int, metric: str
) -> list[PartConfigs | None]:
    """Family members' :class:`~ranking.family.PartConfigs` (with row ids) straight from
    the store; ``None`` for a member with a configuration that has no stored value of
    ``metric`` (the caller computes it)."""
    from ranking.family import part_configs

    if metric not in STORED_METRICS:
        return [None] * len(revision_ids)
    kit = kit_of(s, kit_id)
    out: dict[int, PartConfigs | None] = {}
    for rid in dict.fromkeys(revision_ids):
        sc = stored_configurations(s, rid, kit_id, [metric], u_lambda=False)
        try:
            name, geometry = part_geometry(s, rid, kit.units)
        except NotStored:
            out[rid] = None
            continue
        if not sc.has(metric):
            out[rid] = None
            continue
        part = replace(parse_part(geometry, where="stored part"), name=name)
        out[rid] = part_configs(part, kit, sc.configs, metric, sc.metrics[metric])
    return [out[r] for r in revision_ids]


@dataclass(frozen=True)
class StoredConfiguration:
    """One stored configuration: its part (in the kit's units), kit, the configuration
    (``configs``, one row, with its id), its result's header, and its stored metrics of
    :data:`STORED_METRICS` (arrays of one) when every one of them is stored."""

    id: int
    revision_id: int
    kit_id: int
    part: Part
    kit: Kit
    configs: Canonical
    header: dict[str, Any]
    worst: dict[str, WorstCase] | None = None

    @property
    def result(self) -> dict[str, Any]:
        """Its SPEC 8 result (the header with this one configuration, with its id)."""
        return result_dict(self.header, self.configs, ids=True)


def _by_run(s: Session, ids: Sequence[int]) -> dict[tuple[int, int], list[int]]:
    """Configuration row ids (without repeats, in order) by their revision and kit: one
    query. Raises :class:`NotStored` for the first that is not in the store."""
    wanted = list(dict.fromkeys(int(c) for c in ids))
    c = ConfigurationRow
    q = select(c.id, c.part_revision_id, c.kit_id).where(c.id.in_(wanted))
    found = {int(cid): (int(rev), int(kit_id)) for cid, rev, kit_id in s.execute(q)}
    groups: dict[tuple[int, int], list[int]] = {}
    for cid in wanted:
        if cid not in found:
            raise NotStored(f"configuration {cid} is not in the store")
        groups.setdefault(found[cid], []).append(cid)
    return groups


def _stored_of_run(
    s: Session, revision_id: int, kit_id: int, ids: Sequence[int]
) -> list[StoredConfiguration]:
    """Stored configurations ``ids`` of one revision with one kit, in that order (their
    header, part and kit read once; their rows in one :func:`_read`)."""
    header = stored_header(s, revision_id, kit_id)
    part, kit = header_part(header), kit_of(s, kit_id)
    cc = _read(s, (), True, ConfigurationRow.id.in_(ids)).configs
    assert cc.ids is not None
    at = {int(cid): q for q, cid in enumerate(cc.ids.tolist())}
    return [
        StoredConfiguration(
            cid, revision_id, kit_id, part, kit, cc.take(slice(at[cid], at[cid] + 1)), header
        )
        for cid in ids
    ]


def stored_configuration(s: Session, configuration_id: int) -> StoredConfiguration:
    """One stored configuration (:func:`stored_result`'s read, of one row)."""
    ((rev, kit_id), ids), *_ = _by_run(s, [configuration_id]).items()
    return _stored_of_run(s, rev, kit_id, ids)[0]


def configurations_with_metrics(s: Session, ids: Sequence[int]) -> dict[int, StoredConfiguration]:
    """Stored configurations by row id, in the order of ``ids`` (each as
    :func:`stored_configuration` reads it), each with its stored metrics of
    :data:`STORED_METRICS` where every one of them is stored for its revision and kit
    (none is computed here). Each revision and kit has its header, configurations and
    metrics read once, not each configuration."""
    out: dict[int, StoredConfiguration] = {}
    for (rev, kit_id), cids in _by_run(s, ids).items():
        stored = stored_worst_cases(s, rev, kit_id, cids, tuple(STORED_METRICS))
        for q, sc in enumerate(_stored_of_run(s, rev, kit_id, cids)):
            if stored is not None:  # not stored: whoever draws it computes them
                sc = replace(sc, worst={m: w.take(slice(q, q + 1)) for m, w in stored.items()})
            out[sc.id] = sc
    return {int(c): out[int(c)] for c in ids}


# ----------------------------------------------------------------- metrics


def stored_contacts(s: Session, revision_id: int, kit_id: int) -> tuple[ContactSet, list[int]]:
    """The contacts of a revision's stored configurations with a kit, and their ids, by
    id (straight from :func:`stored_configurations`, no result dictionaries)."""
    from ranking.contacts import contacts_of

    rev = s.get(PartRevisionRow, revision_id)
    if rev is None:
        raise NotStored(f"part revision {revision_id} does not exist")
    kit = kit_of(s, kit_id)
    where = f"stored revision {revision_id}"
    part = parse_part(dict(rev.geometry), where=where).in_units(kit.units)
    cc = stored_configurations(s, revision_id, kit_id).configs
    assert cc.ids is not None
    by_id = np.argsort(cc.ids, kind="stable")  # metrics are stored in id order
    ids = cc.ids[by_id].tolist()
    cc = cc.take(by_id)
    cs = contacts_of(part, kit, cc, where, ids)
    return cs, ids


def stored_worst_cases(
    s: Session, revision_id: int, kit_id: int, ids: Sequence[int], metrics: Sequence[str]
) -> dict[str, WorstCase] | None:
    """The stored metrics (API names, keys of :data:`STORED_METRICS`) of a revision's
    configurations ``ids`` with a kit, as :class:`~ranking.worst.WorstCase` arrays in the
    order of ``ids``; ``None`` when one of them has no stored value (compute it)."""
    from ranking.worst import WorstCase, empty_reasons

    if any(m not in STORED_METRICS for m in metrics):
        return None
    pos = {int(c): q for q, c in enumerate(ids)}
    n = len(pos)
    c, m = ConfigurationRow, MetricRow
    rows = raw_rows(
        s,
        select(m.configuration_id, m.name, m.value, m.worst_wrench, m.contact_forces)
        .join(c, c.id == m.configuration_id)
        .where(
            c.part_revision_id == revision_id,
            c.kit_id == kit_id,
            m.name.in_([STORED_METRICS[k] for k in metrics]),
            m.params_hash == NO_PARAMS,
        ),
    )
    by_name = {STORED_METRICS[k]: k for k in metrics}
    value = {k: np.full(n, np.nan) for k in metrics}
    wrench = {k: np.zeros((n, 3)) for k in metrics}
    forces = {k: np.zeros((n, 4)) for k in metrics}
    for cid, name, v, w, f in rows:
        q = pos.get(int(cid))
        if q is None or w is None or f is None:
            continue
        k = by_name[str(name)]
        value[k][q] = v
        # a JSON column may come back as text (raw rows skip the type's decoding)
        wrench[k][q] = json.loads(w) if isinstance(w, str) else w
        forces[k][q] = json.loads(f) if isinstance(f, str) else f
    if any(np.isnan(v).any() for v in value.values()):
        return None
    return {
        k: WorstCase(
            value[k],
            wrench[k],
            forces[k],
            None,
            np.zeros(n, dtype=np.int64),
            np.ones(n, dtype=bool),
            empty_reasons(n),
        )
        for k in metrics
    }


@dataclass(frozen=True)
class ComputedMetrics:
    """Stored metrics computed for configurations: ``values`` name -> (N,) (NaN where
    the metric could not rank one), and the rows to store."""

    ids: np.ndarray
    values: dict[str, np.ndarray]
    prepared: PreparedMetrics


def compute_part_metrics(
    cs: ContactSet, ids: Sequence[int], metrics: Sequence[str] = tuple(STORED_METRICS)
) -> ComputedMetrics:
    """The stored metrics (fast path) of configurations with contacts ``cs``; no store
    needed (run it with no connection held)."""
    from ranking.metrics import compute_metrics

    cid = np.asarray(ids, dtype=np.int64)
    if not len(cid):
        return ComputedMetrics(cid, {m: np.zeros(0) for m in metrics}, PreparedMetrics(()))
    res = compute_metrics(cs, tuple(metrics), method="fast")
    rows: tuple[Any, ...] = ()
    values = {}
    for name, wc in res.items():
        ok = np.asarray(wc.ok, dtype=bool)
        values[name] = np.where(ok, np.asarray(wc.value, dtype=float), np.nan)
        # encoded here, not under the write lock
        rows += prepare_metric_arrays(
            STORED_METRICS[name], cid[ok], wc.value[ok], wc.wrench[ok], wc.forces[ok]
        ).rows
    return ComputedMetrics(cid, values, PreparedMetrics(rows))


# ----------------------------------------------------------------- family plans


def family_id(s: Session, name: str) -> int | None:
    fid = s.scalar(select(FamilyRow.id).where(FamilyRow.name == name))
    return None if fid is None else int(fid)


def stored_plan(
    s: Session, fam_id: int, kit_id: int, metric: str, members: Sequence[Member]
) -> FamilyPlanRow | None:
    """The stored plan of a family's current members (``members``, as
    :func:`family_members` gives them) with a kit and metric; ``None`` when none is, or
    only one of another document format (:data:`ranking.family.DOCUMENT_FORMAT`)."""
    from ranking.family import DOCUMENT_FORMAT

    row = s.scalar(
        select(FamilyPlanRow).where(
            FamilyPlanRow.family_id == fam_id,
            FamilyPlanRow.kit_id == kit_id,
            FamilyPlanRow.members_hash == members_hash(members, metric),
        )
    )
    return row if row is not None and row.plan.get("format") == DOCUMENT_FORMAT else None


def store_plan(
    s: Session,
    fam_id: int,
    kit_id: int,
    metric: str,
    members: Sequence[Member],
    plan: dict[str, Any],
) -> int:
    """Store a family's plan of ``members`` (a plan already stored for them stays, but
    one of an older document format is replaced); its row id."""
    digest = members_hash(members, metric)
    _insert_ignore(
        s,
        FamilyPlanRow,
        {
            "family_id": fam_id,
            "kit_id": kit_id,
            "members_hash": digest,
            "members": [{"part": n, "revision_id": r, "run_id": run} for n, r, run in members],
            "metric": metric,
            "plan": plan,
            "created_at": datetime.now(UTC),
        },
        ["family_id", "kit_id", "members_hash"],
    )
    row = s.scalar(
        select(FamilyPlanRow).where(
            FamilyPlanRow.family_id == fam_id,
            FamilyPlanRow.kit_id == kit_id,
            FamilyPlanRow.members_hash == digest,
        )
    )
    assert row is not None
    if row.plan.get("format") != plan.get("format"):
        row.plan = plan
        s.flush()
    return int(row.id)
