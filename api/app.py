"""The FastAPI application: :func:`create_app` (settings in, app out).

Routes live under ``/api`` (schema at ``/openapi.json``, docs at ``/docs``); the web
viewer is at ``/viewer``. Every request that touches the store gets one session
(:func:`read_session` or :func:`write_session`), closed when the request ends.
"""

from __future__ import annotations

import hmac
import json
import math
import re
import tempfile
from collections.abc import AsyncIterator, Callable, Iterator, Sequence
from contextlib import asynccontextmanager
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, Protocol, cast

import anyio
import numpy as np
from fastapi import (
    APIRouter,
    Body,
    Depends,
    FastAPI,
    File,
    Form,
    HTTPException,
    Query,
    Request,
    UploadFile,
)
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse, Response
from fastapi_offline import FastAPIOffline
from pydantic import BaseModel, Field
from sqlalchemy import select
from sqlalchemy.exc import DBAPIError
from sqlalchemy.orm import Session

from api import data
from api.limits import BodyLimit
from db import reads
from db.errors import reason as db_reason
from db.models import KitRow, PartRevisionRow, PartRow
from db.queries import manifest_revision, parts_without_fixtures
from db.reads import compute_part_metrics
from db.store import (
    Store,
    find_kit,
    kit_of,
    open_store,
    register_kit,
    register_part_revision,
    store_metrics,
)
from enumerator.budget import WorkEstimate, check_work, estimate_part, kit_floor
from enumerator.fixture_types import COUNT_OF_TYPE, FIXTURE_TYPES, TYPE_OF_KIND
from enumerator.model import Kit, Part, parse_kit, parse_part
from enumerator.result import counts
from fixvise import sheets
from fixvise.errors import InputError, StoreError
from fixvise.settings import Settings as AppSettings
from fixvise.settings import hash_key
from formats.dxf import read_dxf
from ranking.family import Family, PartConfigs, family_from_configs, part_configs
from ranking.ids import fixture_id
from ranking.registry import BY_NAME, DEFAULT_METRICS, PRIMARY
from ranking.worst import best_first, rank_numbers
from viz import configuration_scene, family_scene, to_png, to_svg

STATIC = Path(__file__).with_name("static")
ID_MAX = 2**63 - 1  # row ids are SQL bigints: a larger one is bad input, not a lookup
KitQuery = Annotated[int | None, Query(ge=0, le=ID_MAX, description="kit id")]
READ_METRICS = DEFAULT_METRICS  # the stored metrics, read (or computed and stored)
if TYPE_CHECKING:
    Metric = str
    FixtureType = str
else:
    Metric = Literal[READ_METRICS]  # the API's choices, from the metric registry
    FixtureType = Literal[tuple(FIXTURE_TYPES)]  # SPEC 2, from their one statement


# ----------------------------------------------------------------- dependencies


# cheap dependencies are coroutines: FastAPI runs a plain function on the thread pool,
# and each hop there costs more than the work
async def get_settings(request: Request) -> AppSettings:
    settings: AppSettings = request.app.state.settings
    return settings


def get_store(request: Request) -> Store:
    store: Store = request.app.state.store
    return store


def read_session(request: Request) -> Iterator[Session]:
    """The request's session for reading."""
    with get_store(request).session() as s:
        yield s


def write_session(request: Request) -> Iterator[Session]:
    """The request's session for writing: committed when the route returns normally."""
    with get_store(request).write_session() as s, s.begin():
        yield s


def _presented_key(request: Request) -> str | None:
    key = request.headers.get("x-api-key")
    if key:
        return key
    auth = request.headers.get("authorization", "")
    scheme, _, token = auth.partition(" ")
    if scheme.lower() == "bearer" and token.strip():
        return token.strip()
    return None


def _key_in(key: str, digests: frozenset[str]) -> bool:
    digest = hash_key(key)
    # compare against every digest so the time does not tell which one matched
    found = False
    for d in digests:
        found |= hmac.compare_digest(digest, d)
    return found


def _unauthorised(detail: str) -> HTTPException:
    return HTTPException(401, detail, headers={"WWW-Authenticate": 'Bearer realm="fixvise"'})


async def require_write(request: Request) -> None:
    s: AppSettings = request.app.state.settings
    key = _presented_key(request)
    if key is None:
        raise _unauthorised("writing needs an API key (X-API-Key or Authorization: Bearer)")
    if not _key_in(key, s.api.write_key_hashes):
        raise HTTPException(403, "this API key may not write")


async def require_read(request: Request) -> None:
    s: AppSettings = request.app.state.settings
    if s.api.open_reads:
        return
    key = _presented_key(request)
    if key is None:
        raise _unauthorised("reading needs an API key (X-API-Key or Authorization: Bearer)")
    if not _key_in(key, s.api.write_key_hashes | s.api.read_key_hashes):
        raise HTTPException(403, "this API key may not read")


ReadSession = Annotated[Session, Depends(read_session)]
WriteSession = Annotated[Session, Depends(write_session)]
Settings = Annotated[AppSettings, Depends(get_settings)]


# ----------------------------------------------------------------- bodies


class PlanPart(BaseModel):
    part: str | dict[str, Any] = Field(
        description="a stored part's name, or a part in the part format of SPEC 8"
    )
    kit: Annotated[int, Field(ge=0, le=ID_MAX)] | dict[str, Any] = Field(
        description="a stored kit's id, or a kit (SPEC 8)"
    )


class PlanFamily(BaseModel):
    family: str
    kit: Annotated[int, Field(ge=0, le=ID_MAX)] | dict[str, Any] | None = Field(
        default=None, description="kit id or kit; default the family's kit"
    )


class PlanDrop(BaseModel):
    drop_dir: str = Field(description="a folder under the server's FIXVISE_DROP_ROOT")
    kit: Annotated[int, Field(ge=0, le=ID_MAX)] | dict[str, Any] | None = None


# ----------------------------------------------------------------- helpers


def _stored_by_id(s: Session, ids: Sequence[int]) -> dict[int, reads.StoredConfiguration]:
    """:func:`db.reads.configurations_with_metrics`, with the API's 404."""
    try:
        return reads.configurations_with_metrics(s, ids)
    except StoreError as exc:
        raise data.NotFound(str(exc)) from None


@dataclass
class _PartView:
    """A part's stored configurations and metrics with its fixture lists, made once per
    (metric, type) and kept with it in the read cache."""

    configs: reads.StoredConfigs
    kit: Kit
    memo: dict[tuple[str, str | None], list[dict[str, Any]]] = field(default_factory=dict)
    encoded: dict[tuple[str, str | None], list[str]] = field(default_factory=dict)

    def fixtures(self, metric: str, type_: str | None) -> list[dict[str, Any]]:
        got = self.memo.get((metric, type_))
        if got is None:  # two threads may both make it: the same list
            got = self.memo[(metric, type_)] = _fixture_list(self.configs, self.kit, metric, type_)
        return got

    def fixtures_json(self, metric: str, type_: str | None) -> list[str]:
        """:meth:`fixtures` each as its JSON text: a page is a join of slices, not an
        encoding of dictionaries per request."""
        got = self.encoded.get((metric, type_))
        if got is None:
            got = self.encoded[(metric, type_)] = [_json(f) for f in self.fixtures(metric, type_)]
        return got

    @cached_property
    def counts(self) -> dict[str, int]:
        """SPEC 3 counts: distinct keys (by type) and configurations."""
        return counts(self.configs.configs)


def _gone(request: Request) -> Callable[[], bool]:
    """Whether the client of a (sync) route went away: asked of the event loop."""

    def gone() -> bool:
        return bool(anyio.from_thread.run(request.is_disconnected))

    return gone


def _json(value: Any) -> str:
    """JSON text as FastAPI's JSONResponse writes it."""
    return json.dumps(value, ensure_ascii=False, allow_nan=False, separators=(",", ":"))


def _part_run(s: Session, name: str, kit: int | None) -> reads.PartRun:
    """The part's current revision, kit and completed run (one query); when there is no
    single answer the step-by-step reads say why (404 or 422)."""
    pr = reads.part_run(s, name, kit)
    if pr is not None:
        return pr
    rev = data.revision_of(s, name)
    kit_id = data.resolve_kit(s, rev, kit, name)
    run = data.last_run(s, rev, kit_id)
    if run is None:
        raise data.NotFound(f"part revision {rev} has no completed run with kit {kit_id}")
    return reads.PartRun(rev, kit_id, run)


def _stored_part(request: Request, s: Session, rev: int, kit_id: int, run: int) -> _PartView:
    """A part's stored configurations of run ``run`` with the stored metrics of
    :data:`READ_METRICS`.

    What is not stored (a part stored by ``fixvise enumerate --db``) is computed on the
    read pool and stored on the way out, in a unit of work of its own; no connection is
    held while it is computed."""
    store = get_store(request)

    def load() -> tuple[reads.StoredConfigs, Kit]:
        with store.session() as own:  # on the read pool: a short session of its own
            # a listing: neither u nor lambda is read
            sc = reads.stored_configurations(own, rev, kit_id, READ_METRICS, u_lambda=False)
            return sc, kit_of(own, kit_id)

    def work(loaded: tuple[reads.StoredConfigs, Kit]) -> _PartView:
        sc, kit = loaded
        if all(sc.has(m) for m in READ_METRICS):
            return _PartView(sc, kit)
        with store.session() as own:
            cs, ids = reads.stored_contacts(own, rev, kit_id)
        computed = compute_part_metrics(cs, ids, READ_METRICS)
        with store.unit_of_work() as w:
            store_metrics(w, computed.prepared)
        by_id, have = np.argsort(computed.ids), sc.configs.ids
        assert have is not None
        at = by_id[np.searchsorted(computed.ids, have, sorter=by_id)]
        return _PartView(
            replace(sc, metrics={m: computed.values[m][at] for m in READ_METRICS}), kit
        )

    cache: data.Cache = request.app.state.cache
    return cache.compute(
        ("part", rev, kit_id, run), load, work, release=s.close, gone=_gone(request)
    )


def _best_first(values: dict[str, np.ndarray], metric: str) -> tuple[np.ndarray, np.ndarray]:
    """The ranking order (:func:`ranking.worst.best_first`) by ``metric`` of stored
    values (name -> (N,), NaN where a metric could not rank one): ``idx`` (N,) and
    ``rank`` (N,) object in input order, 1.. (:func:`ranking.worst.rank_numbers`),
    ``None`` for an unranked one."""
    ranked = np.logical_and.reduce([~np.isnan(v) for v in values.values()])
    idx = best_first(values[metric], ranked)
    rank = np.full(len(ranked), None, dtype=object)
    rank[idx] = [r or None for r in rank_numbers(idx, ranked).tolist()]
    return idx, rank


def _fixture_list(
    sc: reads.StoredConfigs, kit: Kit, metric: str, type_: str | None
) -> list[dict[str, Any]]:
    """A part's fixtures best first by ``metric`` (each by its best configuration, in
    the ranking order of :func:`_best_first`)."""
    values = {m: sc.metrics[m] for m in READ_METRICS}
    idx, rank = _best_first(values, metric)
    by_key: dict[str, dict[str, Any]] = {}
    cc = sc.configs
    assert cc.ids is not None
    ids, keys = cc.ids.tolist(), cc.key.tolist()
    types = [TYPE_OF_KIND[k] for k in cc.kind.tolist()]
    for q in idx.tolist():
        typ = types[q]
        if type_ is not None and typ != type_:
            continue
        key = keys[q]
        f = by_key.get(key)
        if f is None:
            vals = {m: None if math.isnan(v[q]) else float(v[q]) for m, v in values.items()}
            by_key[key] = {
                "key": key,
                "fixture_id": fixture_id(kit, key),
                "type": typ,
                "rank": rank[q],
                "metric": metric,
                "value": vals[metric],
                "metrics": vals,
                "best_configuration_id": ids[q],
                "configuration_ids": [ids[q]],
                "position": len(by_key) + 1,
            }
        else:
            f["configuration_ids"].append(ids[q])
    return list(by_key.values())


def _family_doc(
    request: Request, s: Session, name: str, metric: str, kit_id: int | None
) -> tuple[data.FamilyResults, dict[str, Any] | None]:
    """The family's stored plan document (:meth:`ranking.family.Family.document`) of
    its current members, or ``None`` when no member is planned. A plan that is not
    stored (another metric, a family planned outside a job) is computed on the read
    pool from the stored metrics and stored on the way out."""
    fr = data.family_results(s, name, kit_id)
    if not fr.planned:
        return fr, None
    store = get_store(request)

    def load() -> tuple[dict[str, Any] | None, list[Any]]:
        with store.session() as own:  # on the read pool: a short session of its own
            row = reads.stored_plan(own, fr.family_id, fr.kit_id, metric, fr.current)
            if row is not None:
                return row.plan, []
            revs = [rev for _, rev, _ in fr.planned]
            pcs = reads.members_configs(own, revs, fr.kit_id, metric)
            return None, [
                pc if pc is not None else data.stored_configs(own, rev, fr.kit_id)
                for rev, pc in zip(revs, pcs, strict=True)
            ]

    def work(loaded: tuple[dict[str, Any] | None, list[Any]]) -> dict[str, Any]:
        doc, parts = loaded
        if doc is not None:
            return doc
        pcs = [_member(p, fr.kit, metric) for p in parts]
        doc = family_from_configs(pcs, metric, kit=fr.kit).document()
        with store.unit_of_work() as w:
            reads.store_plan(w, fr.family_id, fr.kit_id, metric, fr.current, doc)
        return doc

    cache: data.Cache = request.app.state.cache
    doc = cache.compute(
        ("document", *fr.cache_key, metric), load, work, release=s.close, gone=_gone(request)
    )
    return fr, doc


def _member(p: PartConfigs | reads.StoredResult, kit: Kit, metric: str) -> PartConfigs:
    """A member's arrays: as read with their stored metric, or computed from its stored
    configurations."""
    return p if isinstance(p, PartConfigs) else part_configs(p.part(), kit, p.configs, metric)


def _configs_family(
    request: Request,
    s: Session,
    members: Sequence[tuple[str, int, int]],
    kit_id: int,
    kit: Kit,
    metric: str,
) -> Family:
    """The family of ``members`` (part, revision id, run id) from their stored metrics:
    metrics not stored are computed and stored first (:func:`_stored_part`); the
    fixtures are intersected here, nothing is ranked."""
    for _, rev, run in members:
        if metric in READ_METRICS:
            _stored_part(request, s, rev, kit_id, run)
    store = get_store(request)
    revs = [rev for _, rev, _ in members]

    def load() -> list[Any]:
        with store.session() as own:  # on the read pool: a short session of its own
            pcs = reads.members_configs(own, revs, kit_id, metric)
            return [
                pc if pc is not None else data.stored_configs(own, rev, kit_id)
                for rev, pc in zip(revs, pcs, strict=True)
            ]

    def work(parts: list[Any]) -> Family:
        pcs = [_member(p, kit, metric) for p in parts]
        return family_from_configs(pcs, metric, kit=kit)

    cache: data.Cache = request.app.state.cache
    key = ("configs-family", kit_id, tuple(members), metric)
    return cache.compute(key, load, work, release=s.close, gone=_gone(request))


def _fixture_doc(fam: Family, f: Any) -> tuple[dict[str, Any], list[int]]:
    """A fixture of a family from stored metrics as a stored document's fixture, and the
    configuration ids it names."""
    doc = fam.fixture_document(f)
    ids = [int(e["configuration_id"]) for e in doc["parts"].values()]
    return doc, ids


def _kit_from(s: Session, spec: int | dict[str, Any] | None, register: bool) -> Kit | None:
    if spec is None:
        return None
    if isinstance(spec, int):
        try:
            return kit_of(s, spec)
        except StoreError as exc:
            raise data.NotFound(str(exc)) from None
    kit = parse_kit(spec, where="kit")
    if register:
        register_kit(s, kit)
    return kit


def _check_work(est: WorkEstimate, kit: Kit, settings: AppSettings, where: str) -> None:
    check_work(est, kit, settings.limits.max_work, where, option=None)


class Submitter(Protocol):
    """What the API asks of the job machinery (:mod:`jobs.submit`)."""

    def submit_part(self, db_url: str, part: Part, kit: Kit, **kw: Any) -> str: ...
    def submit_drop(self, db_url: str, drop_dir: str, **kw: Any) -> str: ...
    def job_status(self, db_url: str, job_id: str) -> Any: ...


def _jobs(request: Request) -> Submitter:
    """The app's submitter (``create_app(submitter=...)``), else :mod:`jobs.submit`,
    imported when planning is first asked for (the job machinery loads only then); a
    server without it answers 503."""
    got: Submitter | None = request.app.state.submitter
    if got is None:
        try:
            import jobs.submit
        except ImportError as exc:
            raise HTTPException(
                503, f"planning jobs are not available on this server ({exc})"
            ) from None
        got = request.app.state.submitter = cast(Submitter, jobs.submit)
    return got


def _job_response(job_id: str, request: Request, **extra: Any) -> JSONResponse:
    body = {"job_id": job_id, "status_url": str(request.url_for("job", job_id=job_id)), **extra}
    return JSONResponse(body, status_code=202)


def _csv(frame: Any, filename: str) -> Response:
    filename = re.sub(r"[^A-Za-z0-9._-]", "_", filename)
    return Response(
        frame.to_csv(index=False),
        media_type="text/csv; charset=utf-8",
        headers={"Content-Disposition": f'attachment; filename="{filename}"'},
    )


def _fixture_at(fam: Any, name: str, key: str, m: int) -> Any:
    """The family's fixture of ``key`` whose placement range holds ``m`` (404 if none)."""
    f = next((f for f in fam.fixtures if f.key == key and f.m <= m <= f.m_max), None)
    if f is None:
        raise data.NotFound(f"family {name!r}: no fixture with key {key!r} at m={m}")
    return f


def _sheet(sheet: Any, fmt: str) -> Response:
    if fmt == "html":
        return Response(sheets.to_html(sheet), media_type="text/html; charset=utf-8")
    return Response(sheets.to_pdf(sheet), media_type="application/pdf")


def _picture(scene: Any, fmt: str) -> Response:
    if fmt == "svg":
        return Response(to_svg(scene), media_type="image/svg+xml")
    return Response(to_png(scene), media_type="image/png")


# ----------------------------------------------------------------- routes


def _read_routes(r: APIRouter) -> None:
    @r.get("/health", summary="the server is up and reaches its store")
    def health(s: ReadSession) -> dict[str, Any]:
        s.execute(select(1))
        return {"status": "ok"}

    @r.get("/metrics", summary="the metrics the API reads and sorts by, and its default")
    async def metrics() -> dict[str, Any]:
        return {
            "default": PRIMARY,
            "metrics": [
                {"name": m, "stored": BY_NAME[m].stored, "summary": BY_NAME[m].summary}
                for m in READ_METRICS
            ],
        }

    @r.get("/fixture-types", summary="the fixture types (SPEC 2) and their counts' fields")
    async def fixture_types() -> dict[str, Any]:
        # a result's counts name each type's field type_<name> (SPEC 8)
        return {"types": [{"name": t, "count": COUNT_OF_TYPE[t]} for t in FIXTURE_TYPES]}

    @r.get("/kits", summary="stored kits")
    def kits(s: ReadSession) -> dict[str, Any]:
        rows = s.scalars(select(KitRow).order_by(KitRow.id))
        return {"kits": [{"id": k.id, "kit": k.definition} for k in rows]}

    @r.get("/kits/{kit_id}", summary="one stored kit")
    def kit(kit_id: Annotated[int, PathParam(ge=0, le=ID_MAX)], s: ReadSession) -> dict[str, Any]:
        return {"id": kit_id, "kit": data.kit_row(s, kit_id).definition}

    @r.get("/parts", summary="stored parts with their current revision")
    def parts(
        s: ReadSession,
        offset: Annotated[int, Query(ge=0)] = 0,
        limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    ) -> dict[str, Any]:
        names = list(s.scalars(select(PartRow.name).order_by(PartRow.name)))
        page = names[offset : offset + limit]
        out = []
        for n in page:
            rev = data.revision_of(s, n)
            out.append(
                {
                    "name": n,
                    "revision_id": rev,
                    "revision": manifest_revision(s, rev),
                    "kits": data.planned_kits(s, rev),
                }
            )
        return {"total": len(names), "offset": offset, "limit": limit, "parts": out}

    @r.get("/parts/{name}", summary="a stored part: current geometry and planned kits")
    def part(name: str, s: ReadSession) -> dict[str, Any]:
        rev = data.revision_of(s, name)
        row = s.get(PartRevisionRow, rev)
        assert row is not None
        return {
            "name": name,
            "revision_id": rev,
            "geometry": row.geometry,
            "kits": data.planned_kits(s, rev),
        }

    @r.get(
        "/parts/{name}/fixtures",
        summary="a part's fixtures (layout keys), best first by a metric, paginated",
        response_class=JSONResponse,
    )
    def fixtures(
        name: str,
        request: Request,
        settings: Settings,
        kit: Annotated[
            int | None, Query(ge=0, le=ID_MAX, description="kit id (default: the only one)")
        ] = None,
        metric: Annotated[Metric, Query(description="sort key, lower is better")] = PRIMARY,
        offset: Annotated[int, Query(ge=0)] = 0,
        limit: Annotated[int, Query(ge=1)] = 20,
        type: Annotated[FixtureType | None, Query()] = None,
    ) -> Response:
        if limit > settings.api.max_page:
            raise HTTPException(422, f"limit must be at most {settings.api.max_page}, got {limit}")
        # the hot read: one query, then the cached part's pre-encoded page
        with get_store(request).session() as s:
            rev, kit_id, run = _part_run(s, name, kit)
            view = _stored_part(request, s, rev, kit_id, run)
        items = view.fixtures_json(metric, type)
        head = {
            "part": name,
            "revision_id": rev,
            "kit_id": kit_id,
            "metric": metric,
            "counts": view.counts,
            "total": len(items),
            "offset": offset,
            "limit": limit,
        }
        body = f'{_json(head)[:-1]},"fixtures":[{",".join(items[offset : offset + limit])}]}}'
        return Response(body, media_type="application/json")

    @r.get(
        "/configurations/{configuration_id}",
        summary="one configuration with its metrics and worst-case contact forces",
    )
    def one_configuration(
        configuration_id: Annotated[int, PathParam(ge=0, le=ID_MAX)], s: ReadSession
    ) -> dict[str, Any]:
        sc = data.configuration(s, configuration_id)
        result = sc.result  # the HTTP answer's JSON
        cfg = result["configurations"][0]
        scene = configuration_scene(sc.part, sc.kit, sc.configs)
        info = scene.info
        contacts = []
        for k in range(4):
            contacts.append(
                {
                    "peg": k + 1,
                    **cfg["pegs"][k],
                    "center": info["pegs"][k]["center"],
                    "point": info["contacts"][k],
                    "normal": info["normals"][k],
                    "forces": {
                        m: info["metrics"][m].get("forces", [None] * 4)[k] for m in READ_METRICS
                    },
                }
            )
        return {
            "id": sc.id,
            "part": result["part"],
            "revision_id": sc.revision_id,
            "kit_id": sc.kit_id,
            "units": result["units"],
            "configuration": cfg,
            "gap": info["gap"],
            "sigma": info["sigma"],
            "metrics": info["metrics"],
            "contacts": contacts,
            "picture": {
                "svg": f"/api/configurations/{sc.id}/picture.svg",
                "png": f"/api/configurations/{sc.id}/picture.png",
            },
        }

    @r.get(
        "/configurations/{configuration_id}/picture.{fmt}",
        summary="picture of one configuration (svg or png)",
        response_class=Response,
    )
    def configuration_picture(
        configuration_id: Annotated[int, PathParam(ge=0, le=ID_MAX)],
        fmt: Literal["svg", "png"],
        s: ReadSession,
        metric: Metric = PRIMARY,
        m: Annotated[int, Query(ge=0, le=10_000)] = 0,
    ) -> Response:
        sc = data.configuration(s, configuration_id)
        scene = configuration_scene(sc.part, sc.kit, sc.configs, metric=metric, m=m)
        return _picture(scene, fmt)

    @r.get("/families", summary="families with their members and kit")
    def list_families(s: ReadSession) -> dict[str, Any]:
        return {
            "families": [
                {
                    "name": f.name,
                    "kit_id": f.kit_id,
                    "parts": f.members,
                    "state": data.family_state(s, f.name),
                }
                for f in data.families(s)
            ]
        }

    @r.get("/families/{name}", summary="one family")
    def family(name: str, s: ReadSession) -> dict[str, Any]:
        f = data.family_info(s, name)
        state = data.family_state(s, name)
        return {"name": f.name, "kit_id": f.kit_id, "parts": f.members, "state": state}

    @r.get(
        "/families/{name}/shared",
        summary="fixtures that hold every planned part, best worst case first",
    )
    def family_shared(
        name: str,
        request: Request,
        s: ReadSession,
        settings: Settings,
        metric: Metric = PRIMARY,
        kit: KitQuery = None,
        offset: Annotated[int, Query(ge=0)] = 0,
        limit: Annotated[int, Query(ge=1)] = 20,
    ) -> dict[str, Any]:
        if limit > settings.api.max_page:
            raise HTTPException(422, f"limit must be at most {settings.api.max_page}, got {limit}")
        fr, doc = _family_doc(request, s, name, metric, kit)
        shared = doc["shared"] if doc is not None else []
        return {
            "family": name,
            "kit_id": fr.kit_id,
            "metric": metric,
            "parts": [p for p, _, _ in fr.planned],
            "unplanned": fr.unplanned,
            "total": len(shared),
            "offset": offset,
            "limit": limit,
            "fixtures": shared[offset : offset + limit],
        }

    @r.get("/families/{name}/plan", summary="minimum changeover plan of a family")
    def family_plan(
        name: str, request: Request, s: ReadSession, metric: Metric = PRIMARY, kit: KitQuery = None
    ) -> dict[str, Any]:
        fr, doc = _family_doc(request, s, name, metric, kit)
        body: dict[str, Any] = {
            "family": name,
            "kit_id": fr.kit_id,
            "metric": metric,
            "unplanned": fr.unplanned,
        }
        if doc is None:
            body.update(fixtures=[], moves=[], unfixturable=[], status="nothing planned yet")
            return body
        plan = doc["plan"]
        body.update(plan)
        body["fixtures"] = [{**f, "step": k + 1} for k, f in enumerate(plan["fixtures"])]
        return body

    @r.get("/families/{name}/unfixturable", summary="parts that cannot be fixtured")
    def family_unfixturable(
        name: str,
        request: Request,
        s: ReadSession,
        kit: KitQuery = None,
        include_unplanned: bool = False,
    ) -> dict[str, Any]:
        fr, doc = _family_doc(request, s, name, PRIMARY, kit)
        out: dict[str, dict[str, Any]] = {}
        for p in parts_without_fixtures(s, name, fr.kit_id, include_unplanned=include_unplanned):
            out[p.part] = {
                "part": p.part,
                "planned": p.run_id is not None,
                "reason": "no valid configuration with this kit (zero fixtures)"
                if p.run_id is not None
                else "not planned with this kit yet",
            }
        for u in [] if doc is None else doc["plan"]["unfixturable"]:
            out.setdefault(u["part"], {"part": u["part"], "planned": True, "reason": u["reason"]})
        return {"family": name, "kit_id": fr.kit_id, "parts": sorted(out.values(), key=str)}

    @r.get(
        "/families/{name}/picture.{fmt}",
        summary="every part of one fixture (key, m) drawn on the same pegs",
        response_class=Response,
    )
    def family_picture(
        name: str,
        fmt: Literal["svg", "png"],
        request: Request,
        s: ReadSession,
        key: Annotated[str, Query(min_length=5, max_length=2000)],
        m: Annotated[int, Query(ge=0, le=10_000)] = 0,
        metric: Metric = PRIMARY,
        kit: KitQuery = None,
    ) -> Response:
        _, doc = _family_doc(request, s, name, metric, kit)
        if doc is None:
            raise data.NotFound(f"family {name!r}: nothing planned yet")
        title = f"{name}: {key} (m={m})"
        held = next(
            (f for f in doc["shared"] if f["key"] == key and f["m"] <= m <= f["m_max"]), None
        )
        ids = [] if held is None else [h["configuration_id"] for h in held["parts"].values()]
        if ids and None not in ids:  # a shared fixture: its stored configurations
            stored = [data.configuration(s, int(c)) for c in ids]
            members = [(sc.part, sc.configs, 0) for sc in stored]
            return _picture(family_scene(stored[0].kit, members, m=m, title=title), fmt)
        # another fixture (not stored with the plan): from the family's table
        fr = data.family_results(s, name, kit)
        fam = _configs_family(request, s, fr.planned, fr.kit_id, fr.kit, metric)
        _, ids = _fixture_doc(fam, _fixture_at(fam, name, key, m))
        configs = _stored_by_id(s, ids)
        members = [(configs[c].part, configs[c].configs, 0) for c in ids]
        return _picture(family_scene(configs[ids[0]].kit, members, m=m, title=title), fmt)

    @r.get(
        "/families/{name}/sheet.{fmt}",
        summary="setup sheet (html or pdf) of a family's changeover plan, or of one fixture",
        response_class=Response,
    )
    def family_sheet(
        name: str,
        fmt: Literal["html", "pdf"],
        request: Request,
        s: ReadSession,
        key: Annotated[str | None, Query(min_length=5, max_length=2000)] = None,
        m: Annotated[int, Query(ge=0, le=10_000)] = 0,
        metric: Metric = PRIMARY,
        kit: int | None = None,
    ) -> Response:
        fr, doc = _family_doc(request, s, name, metric, kit)
        if doc is None:
            raise data.NotFound(f"family {name!r}: nothing planned yet")
        if key is None:
            configs = _stored_by_id(s, sheets.document_ids(doc))
            return _sheet(sheets.document_plan_sheet(doc, fr.kit, configs), fmt)
        shared = [f for f in doc["shared"] if f["key"] == key and f["m"] <= m <= f["m_max"]]
        if shared:
            fdoc = shared[0]
        else:  # a fixture that does not hold every part: from the family's table
            fam = _configs_family(request, s, fr.planned, fr.kit_id, fr.kit, metric)
            fdoc, _ = _fixture_doc(fam, _fixture_at(fam, name, key, m))
        configs = _stored_by_id(s, [int(e["configuration_id"]) for e in fdoc["parts"].values()])
        return _sheet(sheets.document_fixture_sheet(fdoc, fr.kit, metric, configs), fmt)

    @r.get(
        "/parts/{name}/sheet.{fmt}",
        summary="setup sheet (html or pdf) of a part's best fixture, or of one key",
        response_class=Response,
    )
    def part_sheet(
        name: str,
        fmt: Literal["html", "pdf"],
        request: Request,
        s: ReadSession,
        key: Annotated[str | None, Query(min_length=5, max_length=2000)] = None,
        metric: Metric = PRIMARY,
        kit: int | None = None,
    ) -> Response:
        rev, kit_id, run = _part_run(s, name, kit)
        fam = _configs_family(request, s, [(name, rev, run)], kit_id, kit_of(s, kit_id), metric)
        fixtures = fam.shared() if key is None else [f for f in fam.fixtures if f.key == key]
        if not fixtures:
            raise data.NotFound(
                f"part {name!r}: no fixture" + (f" with key {key!r}" if key else "")
            )
        fdoc, ids = _fixture_doc(fam, fixtures[0])
        configs = _stored_by_id(s, ids)
        return _sheet(sheets.document_fixture_sheet(fdoc, fam.kit, metric, configs), fmt)

    @r.get(
        "/parts/{name}/configurations.csv",
        summary="a part's configurations as CSV, best first (fixture id, degrees, units)",
        response_class=Response,
    )
    def part_csv(
        name: str,
        request: Request,
        s: ReadSession,
        metric: Metric = PRIMARY,
        kit: int | None = None,
    ) -> Response:
        from fixvise.tables import configurations_frame, for_people

        rev, kit_id, run = _part_run(s, name, kit)
        view = _stored_part(request, s, rev, kit_id, run)
        names = (metric, *(m for m in READ_METRICS if m != metric))  # the first orders
        values = {m: view.configs.metrics[m] for m in names}
        idx, rank = _best_first(values, metric)
        frame = configurations_frame(
            view.configs.configs.take(idx), view.kit.units, name,
            {m: v[idx] for m, v in values.items()}, rank[idx].tolist(),
        )  # fmt: skip
        frame = for_people(frame, view.kit)
        return _csv(frame, f"{name}-configurations.csv")

    @r.get(
        "/families/{name}/plan.csv",
        summary="a family's changeover plan as CSV (row per part)",
        response_class=Response,
    )
    def family_plan_csv(
        name: str,
        request: Request,
        s: ReadSession,
        metric: Metric = PRIMARY,
        kit: int | None = None,
    ) -> Response:
        from fixvise.tables import for_people, plan_document_frame

        fr, doc = _family_doc(request, s, name, metric, kit)
        if doc is None:
            raise data.NotFound(f"family {name!r}: nothing planned yet")
        frame = plan_document_frame(doc["plan"])
        return _csv(for_people(frame, fr.kit), f"{name}-plan.csv")

    @r.get("/jobs/{job_id}", name="job", summary="a planning job's status and progress")
    def job(job_id: str, request: Request, settings: Settings) -> dict[str, Any]:
        jobs = _jobs(request)
        try:
            st = jobs.job_status(settings.store.database_url, job_id)
        except (KeyError, LookupError) as exc:
            raise data.NotFound(f"job {job_id!r} does not exist ({exc})") from None
        if st is None:
            raise data.NotFound(f"job {job_id!r} does not exist")
        return {"job_id": job_id, **dict(st)}


def _write_routes(r: APIRouter) -> None:
    @r.post("/parts", status_code=201, summary="store a part (JSON, SPEC 8); validated")
    def submit_part(s: WriteSession, body: Annotated[Any, Body()]) -> dict[str, Any]:
        part = parse_part(body, where="part")
        rev = register_part_revision(s, part)
        return {
            "name": part.name,
            "revision_id": rev.id,
            "created": rev.created,
            "edges": part.n_edges,
            "geometry": part.to_dict(),
        }

    @r.post("/kits", status_code=201, summary="store a kit (JSON, SPEC 8); validated")
    def submit_kit(
        s: WriteSession, settings: Settings, body: Annotated[Any, Body()]
    ) -> dict[str, Any]:
        kit = parse_kit(body, where="kit")
        _check_work(kit_floor(kit), kit, settings, "kit")
        existed = find_kit(s, kit) is not None
        kit_id = register_kit(s, kit)
        return {"id": kit_id, "created": not existed, "kit": kit.to_dict()}

    @r.post("/plan/part", status_code=202, summary="plan one part with a kit: a job")
    def plan_part(body: PlanPart, request: Request, s: WriteSession, settings: Settings) -> Any:
        jobs = _jobs(request)
        part: Part
        if isinstance(body.part, str):
            rev = data.revision_of(s, body.part)
            row = s.get(PartRevisionRow, rev)
            assert row is not None
            part = parse_part(dict(row.geometry), where=f"stored part {body.part!r}")
        else:
            part = parse_part(body.part, where="part")
        kit = _kit_from(s, body.kit, register=False)
        assert kit is not None
        _check_work(estimate_part(part, kit), kit, settings, f"part {part.name!r}")
        job_id = jobs.submit_part(
            settings.store.database_url,
            part,
            kit,
            backend=settings.api.jobs_backend,
            settings=settings,
        )
        return _job_response(str(job_id), request, part=part.name)

    @r.post("/plan/family", status_code=202, summary="plan every member of a family: jobs")
    def plan_family(body: PlanFamily, request: Request, s: WriteSession, settings: Settings) -> Any:
        jobs = _jobs(request)
        info = data.family_info(s, body.family)
        kit = _kit_from(s, body.kit, register=False)
        if kit is None:
            if info.kit_id is None:
                raise HTTPException(422, f"family {body.family!r} has no kit: give 'kit'")
            kit = kit_of(s, info.kit_id)
        if not info.members:
            raise HTTPException(422, f"family {body.family!r} has no parts")
        parts = []
        for name in info.members:
            row = s.get(PartRevisionRow, data.revision_of(s, name))
            assert row is not None
            parts.append(parse_part(dict(row.geometry), where=f"stored part {name!r}"))
        for p in parts:  # every part is checked before any job is submitted
            _check_work(estimate_part(p, kit), kit, settings, f"part {p.name!r}")
        ids = [
            str(
                jobs.submit_part(
                    settings.store.database_url,
                    p,
                    kit,
                    backend=settings.api.jobs_backend,
                    settings=settings,
                    family=body.family,
                )
            )
            for p in parts
        ]
        return _job_response(
            ids[0],
            request,
            family=body.family,
            jobs=[{"part": p.name, "job_id": j} for p, j in zip(parts, ids, strict=True)],
        )

    @r.post("/plan/drop", status_code=202, summary="plan a drop folder on the server: a job")
    def plan_drop(body: PlanDrop, request: Request, s: WriteSession, settings: Settings) -> Any:
        jobs = _jobs(request)
        if settings.api.drop_root is None:
            raise HTTPException(403, "planning drop folders over HTTP is off (FIXVISE_DROP_ROOT)")
        folder = (settings.api.drop_root / body.drop_dir).resolve()
        if not folder.is_relative_to(settings.api.drop_root):
            raise HTTPException(422, f"drop_dir {body.drop_dir!r} is outside the drop root")
        if not folder.is_dir():
            raise HTTPException(422, f"drop_dir {body.drop_dir!r} is not a folder")
        kit = _kit_from(s, body.kit, register=False)
        if kit is not None:
            _check_work(kit_floor(kit), kit, settings, "kit")
        job_id = jobs.submit_drop(
            settings.store.database_url,
            str(folder),
            kit=kit,
            backend=settings.api.jobs_backend,
            settings=settings,
        )
        return _job_response(str(job_id), request, drop_dir=body.drop_dir)


def _dxf_route(r: APIRouter, settings: AppSettings) -> None:
    """``POST /parts/dxf``: a part from a DXF upload (:func:`formats.dxf.read_dxf`)."""

    @r.post("/parts/dxf", status_code=201, summary="store a part from a DXF upload")
    def submit_dxf(
        s: WriteSession,
        file: Annotated[UploadFile, File(description="the DXF file")],
        name: Annotated[str | None, Form(description="part name (default: file name)")] = None,
        units: Annotated[Literal["mm", "in"] | None, Form()] = None,
    ) -> dict[str, Any]:
        raw = file.file.read(settings.api.max_upload_bytes + 1)
        if len(raw) > settings.api.max_upload_bytes:
            raise HTTPException(413, f"upload is larger than {settings.api.max_upload_bytes} bytes")
        part_name = name or Path(file.filename or "part.dxf").stem
        with tempfile.TemporaryDirectory(prefix="fixvise-dxf-") as tmp:
            path = Path(tmp) / "upload.dxf"
            path.write_bytes(raw)
            part = read_dxf(path, part_name, units=units, where=f"DXF upload {part_name!r}")
        rev = register_part_revision(s, part)
        return {
            "name": part.name,
            "revision_id": rev.id,
            "created": rev.created,
            "edges": part.n_edges,
            "geometry": part.to_dict(),
        }


# ----------------------------------------------------------------- the app


#: Engine options of the API's store. Connections are not pinged at checkout: the ping
#: is a round trip per request, as dear as the read itself; a connection the server
#: dropped fails one request (503), and that disconnect makes SQLAlchemy replace every
#: pooled connection. The pool keeps as many connections as requests run at once (the
#: thread pool's size), so they are not opened and closed per request.
API_ENGINE: dict[str, Any] = {"pool_pre_ping": False, "pool_size": 20, "max_overflow": 20}


def open_api_store(settings: AppSettings) -> Store:
    """The store of an API server, with :data:`API_ENGINE`."""
    url = settings.store.database_url
    options = {} if url.startswith("sqlite") else API_ENGINE
    return open_store(url, migrate_schema=settings.api.migrate_schema, **options)


def create_app(
    settings: AppSettings, store: Store | None = None, submitter: Submitter | None = None
) -> FastAPI:
    """The application for ``settings``; ``store`` replaces opening one and
    ``submitter`` the job machinery (:mod:`jobs.submit`) (tests)."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        owned = app.state.store is None
        if owned:
            app.state.store = open_api_store(settings)
        try:
            yield
        finally:
            app.state.cache.close()
            if owned:
                app.state.store.close()
                app.state.store = None

    # the docs pages' Swagger UI and ReDoc assets are served by the app itself (a
    # factory network has no CDN): /docs, /redoc, /static-offline-docs/...
    app = FastAPIOffline(
        title="fixvise",
        version="1",
        summary="Modular fixture-vise planning: parts, kits, fixtures, family plans",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.store = store
    app.state.submitter = submitter
    app.state.cache = data.Cache(
        workers=settings.api.read_workers,
        timeout=settings.api.read_timeout,
        max_pending=settings.api.read_pending,
        max_waiting=settings.api.read_waiting,
    )

    reads = APIRouter(prefix="/api", dependencies=[Depends(require_read)], tags=["read"])
    _read_routes(reads)
    writes = APIRouter(prefix="/api", dependencies=[Depends(require_write)], tags=["write"])
    _write_routes(writes)
    _dxf_route(writes, settings)
    app.include_router(reads)
    app.include_router(writes)

    @app.exception_handler(InputError)
    async def bad_input(_: Request, exc: InputError) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=422)

    @app.exception_handler(ConnectionError)  # the database or the broker is away
    async def no_service(_: Request, exc: ConnectionError) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=503)

    @app.exception_handler(DBAPIError)
    async def database_fault(_: Request, exc: DBAPIError) -> JSONResponse:
        # the driver's reason only: SQL statements and parameters never reach a client
        return JSONResponse({"detail": f"database error: {db_reason(exc)}"}, status_code=503)

    @app.exception_handler(data.Busy)
    async def busy(_: Request, exc: data.Busy) -> JSONResponse:
        retry = str(max(1, math.ceil(exc.retry_after)))
        return JSONResponse({"detail": str(exc)}, status_code=503, headers={"Retry-After": retry})

    @app.exception_handler(data.Gone)
    async def gone(_: Request, exc: data.Gone) -> JSONResponse:
        # nobody reads this answer: the client closed its connection (nginx's 499)
        return JSONResponse({"detail": str(exc)}, status_code=499)

    @app.exception_handler(data.NotFound)
    async def not_found(_: Request, exc: data.NotFound) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=404)

    @app.exception_handler(data.Unprocessable)
    async def unprocessable(_: Request, exc: data.Unprocessable) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=422)

    @app.get("/healthz", include_in_schema=False)
    def healthz(request: Request) -> dict[str, Any]:
        # liveness for container healthchecks: no key needed, says nothing but "up"
        with request.app.state.store.session() as s:
            s.execute(select(1))
        return {"status": "ok"}

    @app.get("/", include_in_schema=False)
    def root() -> RedirectResponse:
        return RedirectResponse("/viewer")

    @app.get("/viewer", include_in_schema=False)
    def viewer() -> FileResponse:
        return FileResponse(STATIC / "viewer.html", media_type="text/html")

    def limit_for(path: str) -> int:
        return (
            settings.api.max_upload_bytes if path.endswith("/dxf") else settings.api.max_body_bytes
        )

    app.add_middleware(BodyLimit, limit_for=limit_for)
    return app
