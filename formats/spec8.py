"""Enumeration results as SPEC 8 JSON dictionaries: the one edge between them and the
columnar :class:`~enumerator.keys.Canonical` that every layer passes around.

- :func:`to_spec` / :func:`from_spec`: configurations, arrays to dicts and back (the
  only parser of SPEC 8 configurations);
- :func:`metric_to_spec` / :func:`metrics_from_spec`: a ranked configuration's
  ``"metrics"`` entries, arrays (:class:`~ranking.worst.WorstCase`) to dicts and back;
- :func:`result_header`, :func:`result_dict`, :func:`build_result`: a whole result;
  :func:`parse_result` the other way (part, kit and configurations of a result);
  :func:`ranked_result_dict` a ranked one (:class:`~ranking.worst.Ranking`).

Configurations may carry two store extensions, ``"u"`` (the four contact parameters)
and ``"lambda"`` (the force-closure null vector), both in the order of ``"pegs"``, and
``"id"`` (the store's row id) when read from a store.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from itertools import chain
from typing import Any

import numpy as np

from enumerator.fixture_types import KIND_OF_TYPE, TYPE_OF_KIND
from enumerator.keys import Canonical
from enumerator.model import Kit, Part, finite_number, parse_kit, parse_part
from enumerator.result import counts
from fixvise.errors import InputError
from ranking.registry import BY_NAME  # pure: neither imports formats
from ranking.worst import Ranking, WorstCase, empty_reasons

_JAW = {"L": False, "R": True}
_NAN4 = (math.nan,) * 4


# ----------------------------------------------------------------- arrays to dicts


def _optional_rows(a: np.ndarray | None, n: int) -> list[list[float] | None]:
    if a is None:
        return [None] * n
    ok = np.isfinite(a).all(axis=1).tolist()
    return [r if k else None for r, k in zip(a.tolist(), ok, strict=True)]


def to_spec(cc: Canonical, *, ids: bool = False) -> list[dict[str, Any]]:
    """The SPEC 8 configuration dicts of ``cc``, in its order; ``"u"``/``"lambda"`` where
    ``cc`` has them, ``"id"`` too when ``ids`` (and ``cc`` has row ids)."""
    n = len(cc)
    if n == 0:
        return []
    key, kind = cc.key.tolist(), cc.kind.tolist()
    theta, x, y, gap_x = cc.theta.tolist(), cc.x.tolist(), cc.y.tolist(), cc.gap_x.tolist()
    jaw = np.where(cc.right, "R", "L").tolist()
    hi, hj = cc.hole[..., 0].tolist(), cc.hole[..., 1].tolist()
    radius, edge = cc.radius.tolist(), cc.edge.tolist()
    u, lam = _optional_rows(cc.u, n), _optional_rows(cc.lam, n)
    rid = cc.ids.tolist() if ids and cc.ids is not None else None
    out = []
    for k in range(n):
        jk, ik, jjk, rk, ek = jaw[k], hi[k], hj[k], radius[k], edge[k]
        d: dict[str, Any] = {
            "key": str(key[k]),
            "type": TYPE_OF_KIND[kind[k]],
            "theta": theta[k],
            "x": x[k],
            "y": y[k],
            "gap_x": gap_x[k],
            "pegs": [
                {"jaw": jk[p], "i": ik[p], "j": jjk[p], "radius": rk[p], "edge": ek[p]}
                for p in range(4)
            ],
        }
        if u[k] is not None:
            d["u"] = u[k]
        if lam[k] is not None:
            d["lambda"] = lam[k]
        if rid is not None:
            d["id"] = rid[k]
        out.append(d)
    return out


# ----------------------------------------------------------------- dicts to arrays


def _four(value: Any, what: str) -> tuple[float, ...]:
    if value is None:
        return _NAN4
    if not isinstance(value, list | tuple) or len(value) != 4:
        raise InputError(f"{what} must be a list of 4 numbers or null, got {value!r}")
    return tuple(finite_number(v, f"{what}[{q}]") for q, v in enumerate(value))


Four = tuple[Any, Any, Any, Any]
#: a parsed configuration: key, kind, (theta, x, y, gap_x), and per peg: right, i, j,
#: radius, edge; then u and lambda (NaN when absent)
_Row = tuple[str, int, Four, Four, Four, Four, Four, Four, Four, Four]


def _row_fast(c: Any) -> _Row | None:
    """The common case in few operations; ``None`` sends it to :func:`_row_checked`,
    which accepts exactly what this accepts and names the fault of anything else."""
    try:
        key, kind = c["key"], KIND_OF_TYPE[c["type"]]
        pose = (c["theta"], c["x"], c["y"], c["gap_x"])
        q0, q1, q2, q3 = c["pegs"]
        right = (_JAW[q0["jaw"]], _JAW[q1["jaw"]], _JAW[q2["jaw"]], _JAW[q3["jaw"]])
        ii = (q0["i"], q1["i"], q2["i"], q3["i"])
        jj = (q0["j"], q1["j"], q2["j"], q3["j"])
        rr = (q0["radius"], q1["radius"], q2["radius"], q3["radius"])
        ee = (q0["edge"], q1["edge"], q2["edge"], q3["edge"])
        u, lam = c.get("u"), c.get("lambda")
    except (KeyError, TypeError, ValueError, AttributeError):
        return None
    if type(key) is not str:
        return None
    for v in (*ii, *jj, *ee):
        if type(v) is not int:
            return None
    nums = [*pose, *rr]
    for extra in (u, lam):
        if extra is not None:
            if type(extra) is not list or len(extra) != 4:
                return None
            nums += extra
    for v in nums:
        if type(v) is not float and type(v) is not int:
            return None
    try:
        if not math.isfinite(math.fsum(nums)):
            return None
    except OverflowError:
        return None
    if min(rr) <= 0 or min(ee) < 0:
        return None
    return (
        key, kind, pose, right, ii, jj, rr, ee,
        _NAN4 if u is None else tuple(u),
        _NAN4 if lam is None else tuple(lam),
    )  # fmt: skip


def _row_checked(c: Any, where: str) -> _Row:
    if not isinstance(c, dict):
        raise InputError(f"{where}: expected an object, got {type(c).__name__}")
    key = c.get("key")
    if not isinstance(key, str):
        raise InputError(f"{where}: layout key {key!r}: expected 'L:...|R:...'")
    if c.get("type") not in KIND_OF_TYPE:
        names = " or ".join(map(repr, KIND_OF_TYPE))
        raise InputError(f"{where}: type must be {names}, got {c.get('type')!r}")
    pose = tuple(finite_number(c.get(f), f"{where}: {f}") for f in ("theta", "x", "y", "gap_x"))
    raw = c.get("pegs")
    if not isinstance(raw, list) or len(raw) != 4:
        raise InputError(f"{where}: 'pegs' must list exactly 4 pegs")
    pegs: list[tuple[bool, int, int, float, int]] = []
    for q in raw:
        try:
            right, i, j, edge = _JAW[q["jaw"]], q["i"], q["j"], q["edge"]
        except (KeyError, TypeError):
            raise InputError(
                f"{where}: each peg needs jaw 'L'|'R', integers i, j, edge and a radius"
            ) from None
        for name, v in (("i", i), ("j", j)):
            if isinstance(v, bool) or not isinstance(v, int):
                raise InputError(f"{where}: peg {name} must be an integer, got {v!r}")
        r = finite_number(q.get("radius"), f"{where}: peg radius")
        if r <= 0:
            raise InputError(f"{where}: peg radius must be positive, got {r!r}")
        if isinstance(edge, bool) or not isinstance(edge, int) or edge < 0:
            raise InputError(f"{where}: peg edge {edge!r} is not an edge index")
        pegs.append((right, i, j, r, edge))
    u = _four(c.get("u"), f"{where}: u")
    lam = _four(c.get("lambda"), f"{where}: lambda")
    cols = tuple(zip(*pegs, strict=True))
    return (key, KIND_OF_TYPE[c["type"]], pose, *cols, u, lam)  # type: ignore[return-value]


def from_spec(configurations: Any, first_index: int = 0) -> Canonical:
    """Parse SPEC 8 configuration dicts into a :class:`Canonical`, pegs (and ``u``,
    ``lambda``) in the order given: the key order of SPEC 8 for fixvise's own results,
    and the order a hand-written file lists them in (so per-peg answers line up).

    Row ids (``"id"``) are kept when every configuration has one. Checks the form:
    types, finite numbers, positive radii, edge indices (>= 0), four
    pegs. Whether the pegs are their key's, and in what order, is the reader's
    business (the store checks both and puts pegs in key order).
    Raises :class:`InputError` naming the configuration (numbered from
    ``first_index``) and the field.
    """
    if not isinstance(configurations, Sequence) or isinstance(configurations, str | bytes):
        raise InputError("configurations must be a list of configuration objects")
    n = len(configurations)
    if n == 0:
        return Canonical.concat([])
    rows = [
        _row_fast(c) or _row_checked(c, f"configuration {first_index + k}")
        for k, c in enumerate(configurations)
    ]
    key, kind, pose, right, ii, jj, rr, ee, u, lam = zip(*rows, strict=True)

    def flat(cols: tuple[Four, ...], dtype: Any) -> np.ndarray:  # (n, 4), fast from tuples
        return np.fromiter(chain.from_iterable(cols), dtype=dtype, count=4 * n).reshape(n, 4)

    arr, u_arr, lam_arr = flat(pose, float), flat(u, float), flat(lam, float)
    # a store's row ids (``"id"``, as :func:`to_spec` writes them) where all carry one
    rid = [c.get("id") if isinstance(c, dict) else None for c in configurations]
    ids = all(type(i) is int for i in rid)
    return Canonical(
        key=np.array(key, dtype=object),
        kind=np.array(kind, dtype=np.int8),
        theta=arr[:, 0].copy(),
        x=arr[:, 1].copy(),
        y=arr[:, 2].copy(),
        gap_x=arr[:, 3].copy(),
        right=flat(right, bool),
        hole=np.stack([flat(ii, np.int64), flat(jj, np.int64)], axis=-1),
        radius=flat(rr, float),
        edge=flat(ee, np.int64),
        ids=np.array(rid, dtype=np.int64) if ids else None,
        u=None if np.isnan(u_arr).all() else u_arr,
        lam=None if np.isnan(lam_arr).all() else lam_arr,
    )


# ----------------------------------------------------------------- metric entries


def metric_to_spec(res: WorstCase, q: int, rho: float, name: str, mu: float) -> dict[str, Any]:
    """Configuration ``q``'s entry of metric ``name`` (SPEC 8 ``"metrics"``): value,
    worst wrench with its real torque (``rho`` the torque scale), contact forces, task
    index, friction; or ``{"unranked": reason}``."""
    if not res.ok[q]:
        return {"unranked": str(res.reason[q])}
    w = res.wrench[q]
    entry: dict[str, Any] = {
        "value": float(res.value[q]),
        "wrench": {"force": [float(w[0]), float(w[1])], "torque": float(w[2] * rho)},
        "forces": [float(f) for f in res.forces[q]],
    }
    m = BY_NAME[name]
    if m.needs_task:
        entry["task_index"] = int(res.index[q])
    if m.friction:
        entry["mu"] = float(mu)
        if res.tangential is not None:
            entry["tangential"] = [float(f) for f in res.tangential[q]]
    return entry


def _entry_row(
    e: Mapping[str, Any], rho: float, w: str
) -> tuple[float, tuple[float, ...], tuple[float, ...], int]:
    value = finite_number(e["value"], f"{w}: value")
    wrench: tuple[float, ...] = (math.nan,) * 3
    forces: tuple[float, ...] = _NAN4
    if "wrench" in e:  # a hand-written entry may give the value alone
        try:
            f, t = e["wrench"]["force"], e["wrench"]["torque"]
            fx, fy = (finite_number(v, f"{w}: wrench force") for v in f)
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{w}: 'wrench' must be {{force: [fx, fy], torque}}") from None
        wrench = (fx, fy, finite_number(t, f"{w}: wrench torque") / rho)
    if "forces" in e:
        forces = _four(e["forces"], f"{w}: forces")
    index = e.get("task_index", 0)
    if isinstance(index, bool) or not isinstance(index, int):
        raise InputError(f"{w}: task_index must be an integer, got {index!r}")
    return value, wrench, forces, index


def metrics_from_spec(
    configurations: Sequence[Any], names: Sequence[str], rho: float
) -> dict[str, WorstCase] | None:
    """:func:`metric_to_spec`'s other way: the arrays of metrics ``names`` that ranked
    configurations carry, in their order; ``None`` when one lacks an entry of one of
    them. Values, worst wrenches, contact forces (NaN where an entry gives the value
    alone), task indices and validity are read; friction components are not.
    Raises :class:`InputError` naming the configuration, metric and field."""
    n = len(configurations)
    out = {}
    for name in names:
        value, wrench, forces = np.full(n, np.nan), np.zeros((n, 3)), np.zeros((n, 4))
        index, ok = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=bool)
        reason = empty_reasons(n)
        for q, c in enumerate(configurations):
            have = c.get("metrics") if isinstance(c, Mapping) else None
            e = have.get(name) if isinstance(have, Mapping) else None
            if not isinstance(e, Mapping):
                return None
            if "value" not in e or e["value"] is None:
                reason[q] = str(e.get("unranked", ""))
                continue
            w = f"configuration {q}: metric {name}"
            value[q], wrench[q], forces[q], index[q] = _entry_row(e, rho, w)
            ok[q] = True
        out[name] = WorstCase(value, wrench, forces, None, index, ok, reason)
    return out


# ----------------------------------------------------------------- whole results


def result_header(part: Part, kit: Kit) -> dict[str, Any]:
    """A result without counts and configurations: part, units, geometry in the kit's
    units, edge map, kit."""
    part = part.in_units(kit.units)
    return {
        "part": part.name,
        "units": kit.units,
        "geometry": part.to_dict(),
        "edge_map": [list(e) for e in part.edge_map],
        "kit": kit.to_dict(),
    }


def result_dict(header: dict[str, Any], cc: Canonical, *, ids: bool = False) -> dict[str, Any]:
    """The SPEC 8 result of a header and its configurations (``"id"`` on each when
    ``ids``)."""
    return {**header, "counts": counts(cc), "configurations": to_spec(cc, ids=ids)}


def build_result(part: Part, kit: Kit, cc: Canonical) -> dict[str, Any]:
    """The self-contained result of SPEC 8 for a part planned with a kit."""
    return result_dict(result_header(part, kit), cc)


def ranked_result_dict(
    header: Mapping[str, Any], cc: Canonical, rk: Ranking, *, ids: bool = False
) -> dict[str, Any]:
    """The ranked result of SPEC 8: ``header`` (a result's fields but its
    configurations, copied), configurations ``cc`` best first with ``"metrics"`` (one
    entry per metric, :func:`metric_to_spec`) and ``"rank"`` (1 = best; ``null`` with
    ``"unranked"``: reason), and ``"ranking"`` (metrics, order, method, mu, reference
    point, rho, counts; ``task_wrenches`` with a task)."""
    out = {k: copy.deepcopy(v) for k, v in header.items() if k != "configurations"}
    idx = rk.order.tolist()
    configs = to_spec(cc.take(rk.order), ids=ids)
    rank = rk.rank().tolist()
    for cfg, q, r in zip(configs, idx, rank, strict=True):
        cfg["metrics"] = {n: metric_to_spec(w, q, rk.rho, n, rk.mu) for n, w in rk.results.items()}
        cfg["rank"] = r or None
        if not r:
            cfg["unranked"] = rk.why_unranked(q)
    names = rk.names
    n_ranked = int(np.count_nonzero(rk.ranked))
    out["configurations"] = configs
    out["ranking"] = {
        "metrics": list(names),
        "order": rk.order_text,
        "method": rk.method,
        "mu": float(rk.mu),
        "reference_point": [float(c) for c in rk.o],
        "rho": float(rk.rho),
        "ranked": n_ranked,
        "unranked": len(cc) - n_ranked,
    }
    if rk.task_wrenches is not None:
        out["ranking"]["task_wrenches"] = rk.task_wrenches
    return out


def _check_geometry(part: Part, geometry: Any) -> None:
    """Parsing a cleaned part must keep its vertices, hence its edge numbering."""
    raw = [geometry["outer"], *(geometry.get("holes") or [])]
    if len(raw) != len(part.loops):
        raise InputError("result geometry: loops changed when parsed; it is not a cleaned part")
    for k, (given, loop) in enumerate(zip(raw, part.loops, strict=True)):
        name = "outer loop" if k == 0 else f"hole {k - 1}"
        # vertices may carry a bulge (SPEC 9); the coordinates fix the numbering
        arr = np.asarray([v[:2] for v in given], dtype=float).reshape(-1, 2)
        if arr.shape != loop.shape or not np.array_equal(arr, loop):
            raise InputError(
                f"result geometry: {name} is not cleaned (parsing it renumbers its edges)"
            )


def ranked_metrics(result: Mapping[str, Any]) -> list[str]:
    """The metric names a SPEC 8 result is ranked by (its ``ranking.metrics``), none for
    an unranked one. Raises :class:`InputError` for a malformed ``ranking``."""
    ranking = result.get("ranking")
    if ranking is None:
        return []
    if not isinstance(ranking, Mapping):
        raise InputError(f"result: 'ranking' must be an object, got {type(ranking).__name__}")
    names = ranking.get("metrics", [])
    if not isinstance(names, list) or not all(isinstance(m, str) for m in names):
        raise InputError("result: 'ranking.metrics' must be a list of metric names")
    return list(names)


def parse_result(result: Any) -> tuple[Part, Kit, Canonical]:
    """The part (in the kit's units, named as the result names it), the kit and the
    configurations (:func:`from_spec`, in the result's order) of a SPEC 8 result.

    Raises :class:`InputError` for a result that is not one: fields missing, a
    geometry that is not a cleaned part's, a geometry in other units than the kit."""
    if not isinstance(result, Mapping):
        raise InputError(f"result: expected a JSON object, got {type(result).__name__}")
    for name in ("geometry", "kit", "configurations"):
        if name not in result:
            raise InputError(f"result: missing {name!r}")
    if not isinstance(result["geometry"], Mapping) or "outer" not in result["geometry"]:
        raise InputError("result: 'geometry' must be a part object with an 'outer' loop")
    part = parse_part(dict(result["geometry"]), where="result geometry")
    _check_geometry(part, result["geometry"])
    kit = parse_kit(result["kit"], where="result kit")
    if kit.units != part.units:
        raise InputError(
            f"result: geometry is in {part.units!r} but the kit in {kit.units!r}; "
            "a result's geometry is in the kit's units"
        )
    configs = result["configurations"]
    if not isinstance(configs, list):
        raise InputError("result: 'configurations' must be a list")
    try:
        cc = from_spec(configs)
    except InputError as exc:
        raise InputError(f"result: {exc}") from None
    named = result.get("part")
    if isinstance(named, str) and named and named != part.name:
        part = replace(part, name=named)
    return part, kit, cc
