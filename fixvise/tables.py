"""Tables of configurations, fixtures and plans as pandas DataFrames, and their export.

The frames of :mod:`ranking.family` (fixtures, plan, moves) and
:func:`configurations_frame` (one row per configuration, of the columnar
:class:`~enumerator.keys.Canonical`; :func:`result_frame` of a SPEC 8 result) carry plain
column names in the kit's units and radians, as a notebook wants them. For people,
:func:`for_people` adds the short fixture id and the angle in degrees and puts the units
into the column names; :func:`write_tables` writes CSV or XLSX (one sheet per table).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from enumerator.fixture_types import TYPE_OF_KIND

if TYPE_CHECKING:
    import pandas as pd

    from enumerator.keys import Canonical
    from enumerator.model import Kit

#: Columns that are lengths in the kit's units.
LENGTHS = ("x", "y", "gap_x", "gap", "sigma", "radius")
TABLE_SUFFIXES = (".csv", ".xlsx")


def configurations_frame(
    cc: Canonical,
    units: str,
    part: str | None = None,
    values: Mapping[str, np.ndarray] | None = None,
    rank: Sequence[int | None] | None = None,
) -> pd.DataFrame:
    """One row per configuration of ``cc`` (N,), in its order (best first for ranked
    ones), ranked or not.

    Columns: ``key, type, theta, x, y, gap_x, pegs`` (the pegs as ``jaw(i,j) r`` text),
    and for ranked configurations ``rank`` (N,) (``None`` for an unranked one) and
    ``F_<metric>`` per metric of ``values`` (name -> (N,) values, NaN where none).
    """
    import pandas as pd

    metrics = list(values or {})
    n = len(cc)
    cols: dict[str, Any] = {}
    if metrics:
        cols["rank"] = list(rank) if rank is not None else [None] * n
    cols["key"] = [str(k) for k in cc.key]
    cols["type"] = [TYPE_OF_KIND[int(k)] for k in cc.kind]
    for f in ("theta", "x", "y", "gap_x"):
        cols[f] = getattr(cc, f).tolist()
    for name in metrics:
        assert values is not None
        cols[f"F_{name}"] = np.asarray(values[name], dtype=float).tolist()
    jaw = np.where(cc.right, "R", "L").tolist()
    hole, radius, edge = cc.hole.tolist(), cc.radius.tolist(), cc.edge.tolist()
    cols["pegs"] = [
        " ".join(
            f"{jaw[q][k]}({hole[q][k][0]},{hole[q][k][1]}) r={radius[q][k]:g} e{edge[q][k]}"
            for k in range(4)
        )
        for q in range(n)
    ]
    order = (["rank"] if metrics else []) + ["key", "type", "theta", "x", "y", "gap_x"]
    order += [f"F_{m}" for m in metrics] + ["pegs"]
    frame = pd.DataFrame(
        [dict(zip(cols, row, strict=True)) for row in zip(*cols.values(), strict=True)],
        columns=order,
    )
    frame.attrs["units"] = units
    frame.attrs["part"] = part
    return frame


def result_frame(result: Mapping[str, Any]) -> pd.DataFrame:
    """:func:`configurations_frame` of a SPEC 8 result, ranked or not: the edge for
    result files and the command line's output."""
    from formats.spec8 import from_spec, ranked_metrics

    configs = result["configurations"]
    metrics = ranked_metrics(result)
    values = {
        m: np.array([c["metrics"][m].get("value", math.nan) for c in configs], dtype=float)
        for m in metrics
    }
    rank = [c.get("rank") for c in configs] if metrics else None
    units = result.get("units") or result["kit"]["units"]
    return configurations_frame(from_spec(configs), units, result.get("part"), values, rank)


def plan_document_frame(plan: Mapping[str, Any]) -> pd.DataFrame:
    """:func:`ranking.family.plan_frame` of a stored plan (the ``"plan"`` of
    :meth:`ranking.family.Family.document`): row per part, ``configuration_id`` (the
    store's row) in place of the result index ``config``."""
    import pandas as pd

    rows = []
    for k, f in enumerate(plan["fixtures"]):
        for name, h in f["parts"].items():
            rows.append(
                {
                    "step": k + 1,
                    "key": f["key"],
                    "m": f["m"],
                    "m_max": f["m_max"],
                    "worst": f["worst"],
                    "part": name,
                    "configuration_id": h.get("configuration_id"),
                    **{c: h[c] for c in ("theta", "x", "y", "gap_x", "sigma", "metric")},
                    "pegs_moved_before": plan["moves"][k]["pegs_moved"] if k else 0,
                }
            )
    cols = ["step", "key", "m", "m_max", "worst", "part", "configuration_id", "theta", "x"]
    cols += ["y", "gap_x", "sigma", "metric", "pegs_moved_before"]
    return pd.DataFrame(rows, columns=cols)


def for_people(frame: pd.DataFrame, kit: Kit | Mapping[str, Any]) -> pd.DataFrame:
    """A copy with the fixture id beside each key, theta in degrees beside radians and
    the units in the length columns' names (``x [mm]``)."""
    from ranking.ids import fixture_id

    units = kit.units if hasattr(kit, "units") else kit["units"]
    out = frame.copy()
    for col in ("key", "to_key"):
        if col in out.columns:
            ids = [fixture_id(kit, k) for k in out[col]]  # type: ignore[arg-type]
            name = "fixture_id" if col == "key" else "to_fixture_id"
            out.insert(int(out.columns.get_loc(col)), name, ids)  # type: ignore[arg-type]
    if "theta" in out.columns:
        at = int(out.columns.get_loc("theta"))  # type: ignore[arg-type]
        out.insert(at + 1, "theta [deg]", np.degrees(out["theta"].to_numpy(dtype=float)))
        out = out.rename(columns={"theta": "theta [rad]"})
    return out.rename(columns={c: f"{c} [{units}]" for c in LENGTHS if c in out.columns})


def check_table_path(path: str) -> None:
    """Refuse a table file that is neither CSV nor XLSX, before any work is done."""
    from fixvise.errors import InputError

    if Path(path).suffix.lower() not in TABLE_SUFFIXES:
        raise InputError(f"--table {path!r}: the file must end in .csv or .xlsx")
    if not Path(path).parent.is_dir():
        raise InputError(f"--table {path!r}: directory {str(Path(path).parent)!r} does not exist")


def write_tables(path: str | Path, tables: Mapping[str, pd.DataFrame]) -> list[Path]:
    """Write ``tables`` (sheet name -> frame): XLSX one sheet each; CSV the first table
    to ``path`` and each further one beside it as ``<stem>.<name>.csv``. The files
    written, in order."""
    p = Path(path)
    items = list(tables.items())
    if p.suffix.lower() == ".xlsx":
        import pandas as pd

        with pd.ExcelWriter(p, engine="openpyxl") as xl:
            for name, frame in items:
                frame.to_excel(xl, sheet_name=name[:31], index=False)
        return [p]
    written = []
    for k, (name, frame) in enumerate(items):
        target = p if k == 0 else p.with_name(f"{p.stem}.{name}{p.suffix}")
        frame.to_csv(target, index=False)
        written.append(target)
    return written
