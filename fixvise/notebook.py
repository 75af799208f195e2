"""The Python API for notebooks and scripts; ``import fixvise`` gives its names.

- :func:`enumerate` plans one part with a kit and returns a :class:`Result`, whose
  :meth:`Result.configurations_frame` is a pandas DataFrame (best first once ranked);
- :func:`family` takes results (or a :class:`StoreHandle` and a family name) and gives
  a :class:`FamilyView`: shared fixtures, the changeover plan and its peg moves, the
  parts no fixture holds, all as DataFrames, and setup sheets;
- :func:`store` opens the SQL store (``None``: ``$FIXVISE_DATABASE_URL`` or the embedded
  SQLite default): the stored parts, their fixtures, metrics and results, and families.

Parts and kits are given as objects (:class:`~enumerator.model.Part`,
:class:`~enumerator.model.Kit`), their JSON dictionaries or paths to JSON files.
Lengths are in the kit's units and angles in radians, as in the result JSON; the
``for_people`` forms of the tables add the fixture id, degrees and units.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ranking.registry import DEFAULT_METRICS, PRIMARY, STORED_NAMES

if TYPE_CHECKING:
    import pandas as pd

    from db.store import Store
    from enumerator.model import Kit, Part
    from ranking.family import Family, Plan


def _part(part: Part | Mapping[str, Any] | str | Path) -> Part:
    from enumerator.model import Part, parse_part
    from formats.jsonfile import load_part

    if isinstance(part, Part):
        return part
    if isinstance(part, Mapping):
        return parse_part(dict(part))
    return load_part(part)


def _kit(kit: Kit | Mapping[str, Any] | str | Path) -> Kit:
    from enumerator.model import Kit, parse_kit
    from formats.jsonfile import load_kit

    if isinstance(kit, Kit):
        return kit
    if isinstance(kit, Mapping):
        return parse_kit(dict(kit))
    return load_kit(kit)


@dataclass(frozen=True)
class Result:
    """An enumeration result (SPEC 8), ranked or not; ``data`` is its JSON dictionary."""

    data: dict[str, Any]

    @property
    def part(self) -> str:
        return str(self.data["part"])

    @property
    def counts(self) -> dict[str, int]:
        return dict(self.data["counts"])

    @property
    def kit(self) -> Kit:
        return _kit(self.data["kit"])

    @property
    def ranked(self) -> bool:
        return "ranking" in self.data

    def rank(
        self, metrics: Sequence[str] = DEFAULT_METRICS, task: Any = None, mu: float = 0.0
    ) -> Result:
        """The same result with metrics (SPEC 4), best first by the first metric."""
        from ranking.metrics import rank_result

        return Result(rank_result(self.data, metrics, task=task, mu=mu))

    def configurations_frame(self, for_people: bool = False) -> pd.DataFrame:
        """One row per configuration: key, type, theta, x, y, gap_x, pegs, and rank and
        ``F_*`` once ranked; ``for_people`` adds the fixture id and degrees and puts the
        units in the column names."""
        from fixvise.tables import for_people as people
        from fixvise.tables import result_frame

        frame = result_frame(self.data)
        return people(frame, self.data["kit"]) if for_people else frame

    def to_json(self, path: str | Path, indent: int | None = None) -> None:
        """Write the result JSON (compact unless ``indent``)."""
        from fixvise.io import write_json_atomic

        write_json_atomic(path, self.data, indent)

    def sheet(self, path: str | Path, key: str | None = None, metric: str = PRIMARY) -> None:
        """A setup sheet (``.html`` or ``.pdf``) of the best fixture, or of ``key``."""
        family([self], metric=metric).sheet(path, key=key)


def enumerate(
    part: Part | Mapping[str, Any] | str | Path,
    kit: Kit | Mapping[str, Any] | str | Path,
    method: str = "fast",
    show: bool = False,
) -> Result:
    """Every valid configuration of ``part`` with ``kit`` (SPEC 2); ``show`` draws
    progress on stderr. A large enumeration is announced first (a warning, with one
    more when a unit conversion multiplies the work)."""
    import warnings

    from enumerator.budget import estimate_part, notices
    from enumerator.plan import enumerate_part
    from fixvise.progress import stages
    from fixvise.settings import Limits
    from formats.spec8 import build_result

    p, k = _part(part), _kit(kit)
    for line in notices(p, k, estimate_part(p, k), Limits.max_work):
        warnings.warn(line, stacklevel=2)
    return Result(build_result(p, k, enumerate_part(p, k, method, progress=stages(show))))


@dataclass
class FamilyView:
    """A part family planned with one kit and one metric, as DataFrames."""

    model: Family
    results: tuple[dict[str, Any], ...]
    unplanned: tuple[str, ...] = ()
    time_limit: float | None = None
    _plan: Plan | None = None

    @property
    def kit(self) -> Kit:
        return self.model.kit

    def plan(self) -> Plan:
        """The minimum changeover plan (computed once)."""
        from ranking.options import DEFAULT_TIME_LIMIT

        if self._plan is None:
            limit = DEFAULT_TIME_LIMIT if self.time_limit is None else self.time_limit
            self._plan = self.model.plan(limit)
        return self._plan

    def _people(self, frame: pd.DataFrame, for_people: bool) -> pd.DataFrame:
        from fixvise.tables import for_people as people

        return people(frame, self.kit) if for_people else frame

    def shared_frame(self, for_people: bool = False) -> pd.DataFrame:
        """Fixtures that hold every part, best worst case first (row per fixture, part)."""
        from ranking.family import fixtures_frame

        shared = [] if self.unplanned else self.model.shared()
        return self._people(fixtures_frame(shared), for_people)

    def fixtures_frame(self, for_people: bool = False) -> pd.DataFrame:
        """Every fixture that holds at least one part (row per fixture and part)."""
        return self._people(self.model.fixtures_frame(), for_people)

    def plan_frame(self, for_people: bool = False) -> pd.DataFrame:
        """The plan: row per part with its step, fixture, pose and sigma."""
        from ranking.family import plan_frame

        return self._people(plan_frame(self.plan()), for_people)

    def moves_frame(self, for_people: bool = False) -> pd.DataFrame:
        """The plan's peg moves: row per insert or remove."""
        from ranking.family import moves_frame

        return self._people(moves_frame(self.plan()), for_people)

    def unfixturable_frame(self) -> pd.DataFrame:
        """Parts no fixture holds, with the reason (members not planned included)."""
        import pandas as pd

        rows = [
            *self.model.unfixturable(),
            *((n, "not planned with this kit") for n in self.unplanned),
        ]
        return pd.DataFrame(rows, columns=["part", "reason"])

    def sheet(self, path: str | Path, key: str | None = None) -> None:
        """A setup sheet (``.html`` or ``.pdf``): the plan's, or one fixture's by ``key``
        (default, without a plan: the best fixture that holds every part)."""
        from fixvise import sheets
        from fixvise.errors import InputError

        p = Path(path)
        if p.suffix.lower() not in (".html", ".pdf"):
            raise InputError(f"sheet {str(p)!r}: the file must end in .html or .pdf")
        members = [sheets.member_of(r) for r in self.results]
        if key is None and len(self.results) > 1:
            sheet = sheets.plan_sheet(self.model, members, self.plan())
        else:
            pool = (
                self.model.shared()
                if key is None
                else [f for f in self.model.fixtures if f.key == key]
            )
            if not pool:
                raise InputError(
                    "no fixture" + (f" with key {key!r}" if key else " holds the part")
                )
            sheet = sheets.fixture_sheet(self.model, members, pool[0])
        if p.suffix.lower() == ".pdf":
            p.write_bytes(sheets.to_pdf(sheet))
        else:
            p.write_text(sheets.to_html(sheet), encoding="utf-8")


def family(
    source: Iterable[Result | Mapping[str, Any]] | StoreHandle,
    name: str | None = None,
    *,
    kit: Kit | Mapping[str, Any] | str | Path | None = None,
    metric: str = PRIMARY,
    task: Any = None,
    time_limit: float | None = None,
) -> FamilyView:
    """A family from results (:class:`Result` or result dictionaries of one kit), or
    the stored family ``name`` of a :class:`StoreHandle` (``kit``: a stored kit id or a
    kit JSON path; default the family's)."""
    from fixvise.errors import InputError
    from fixvise.members import family_from_results

    if isinstance(source, StoreHandle):
        if name is None:
            raise InputError("family(store, name): name the stored family")
        return source.family(name, kit=kit, metric=metric, task=task, time_limit=time_limit)
    results = tuple(r.data if isinstance(r, Result) else dict(r) for r in source)
    model = family_from_results(results, metric, task, kit=None if kit is None else _kit(kit))
    return FamilyView(model, results, time_limit=time_limit)


class StoreHandle:
    """The SQL store seen from a notebook; use as a context manager or call close()."""

    def __init__(self, store: Store, url: str) -> None:
        self._store, self.url = store, url

    def __enter__(self) -> StoreHandle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._store.close()

    def parts(self) -> pd.DataFrame:
        """One row per stored part: name, current revision id, manifest revision, the
        kits it has completed runs with."""
        import pandas as pd
        from sqlalchemy import select

        from db.models import PartRow, RunRow
        from db.queries import current_revision_id, manifest_revision

        rows = []
        with self._store.session() as s:
            for name in s.scalars(select(PartRow.name).order_by(PartRow.name)):
                rev = current_revision_id(s, name)
                kits = [] if rev is None else sorted(set(s.scalars(
                    select(RunRow.kit_id).where(
                        RunRow.part_revision_id == rev, RunRow.status == "completed"
                    )
                )))  # fmt: skip
                label = None if rev is None else manifest_revision(s, rev)
                rows.append({"part": name, "revision_id": rev, "revision": label, "kits": kits})
        return pd.DataFrame(rows, columns=["part", "revision_id", "revision", "kits"])

    def _revision_and_kit(self, s: Any, part: str, kit: Any) -> tuple[int, int]:
        from fixvise.commands.db_cmd import _resolve_kit, _revision
        from fixvise.errors import StoreError

        rev = _revision(s, part)
        spec = None if kit is None else str(kit)
        try:
            return rev, _resolve_kit(s, spec, [rev])
        except StoreError as exc:
            raise StoreError(f"part {part!r}: {exc}") from None

    def result(self, part: str, kit: int | str | None = None) -> Result:
        """The stored result of ``part``'s current revision with ``kit`` (id or JSON path;
        default: its only kit)."""
        from db.reads import stored_result

        with self._store.session() as s:
            rev, kit_id = self._revision_and_kit(s, part, kit)
            return Result(stored_result(s, rev, kit_id).to_spec())

    def fixtures(self, part: str, kit: int | str | None = None) -> pd.DataFrame:
        """One row per stored configuration: fixture id, key, type, pose, and the stored
        ``F_com`` and ``F_ball`` (NaN until ``fixvise rank --db`` or a plan stores them),
        best first by ``F_com``."""
        import pandas as pd

        from db.queries import list_fixtures, metric_values
        from db.store import kit_of
        from ranking.ids import fixture_id

        names = [STORED_NAMES[m] for m in DEFAULT_METRICS]
        rows = []
        with self._store.session() as s:
            rev, kit_id = self._revision_and_kit(s, part, kit)
            the_kit = kit_of(s, kit_id)
            after = None
            while True:
                page = list_fixtures(s, rev, kit_id, limit=1000, after=after)
                ids = [p.configuration_id for f in page.fixtures for p in f.poses]
                values = metric_values(s, ids, names)
                for f in page.fixtures:
                    fid = fixture_id(the_kit, f.key)
                    for p in f.poses:
                        m = values.get(p.configuration_id, {})
                        rows.append({
                            "configuration_id": p.configuration_id, "fixture_id": fid,
                            "key": f.key, "type": f.type, "theta": p.theta, "x": p.x,
                            "y": p.y, "gap_x": p.gap_x,
                            **{n: m.get(n, float("nan")) for n in names},
                        })  # fmt: skip
                if page.next_after is None:
                    break
                after = page.next_after
        cols = ["configuration_id", "fixture_id", "key", "type", "theta", "x", "y", "gap_x"]
        frame = pd.DataFrame(rows, columns=[*cols, *names])
        frame = frame.sort_values([names[0], "key"], kind="stable", na_position="last")
        frame.attrs["units"] = the_kit.units
        return frame.reset_index(drop=True)

    def metrics(self, part: str, kit: int | str | None = None) -> pd.DataFrame:
        """The stored metric values of ``part``'s configurations (long form: one row per
        configuration and metric)."""
        frame = self.fixtures(part, kit)
        names = [c for c in frame.columns if c.startswith("F_")]
        long = frame.melt(
            id_vars=["configuration_id", "fixture_id", "key"], value_vars=names,
            var_name="metric", value_name="value",
        )  # fmt: skip
        return long.dropna(subset=["value"]).reset_index(drop=True)

    def family(
        self,
        name: str,
        *,
        kit: Any = None,
        metric: str = PRIMARY,
        task: Any = None,
        time_limit: float | None = None,
    ) -> FamilyView:
        """The stored family ``name``: its members' current revisions with the kit."""
        from fixvise.commands.family_cmd import family_of_store

        spec = None if kit is None else str(kit)
        planned, _ = family_of_store(self._store, name, spec, metric, task)
        return FamilyView(planned.family, planned.results, planned.unplanned, time_limit)

    def plan(self, name: str, **options: Any) -> pd.DataFrame:
        """The changeover plan of the stored family ``name`` as a DataFrame."""
        return self.family(name, **options).plan_frame()


def store(url: str | None = None, upgrade: bool = False) -> StoreHandle:
    """Open the SQL store at ``url`` (default: ``$FIXVISE_DATABASE_URL``, else the
    embedded SQLite file); ``upgrade`` first applies the migrations (``fixvise db
    upgrade``), which a new store needs."""
    from db import migrate
    from db.store import open_store
    from fixvise.settings import ensure_default_directory, load_settings

    u = url or load_settings().store.database_url
    if upgrade:
        ensure_default_directory(u)
        migrate.upgrade(u)
    return StoreHandle(open_store(u), u)
