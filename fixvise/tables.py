"""Tables of configurations, fixtures and plans as pandas DataFrames, and their export.

The frames of :mod:`ranking.family` (fixtures, plan, moves) and
:func:`configurations_frame` (one row per configuration of a result) carry plain
column names in the kit's units and radians, as a notebook wants them. For people,
:func:`for_people` adds the short fixture id and the angle in degrees and puts the units
into the column names; :func:`write_tables` writes CSV or XLSX (one sheet per table).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd

    from enumerator.model import Kit

#: Columns that are lengths in the kit's units.
LENGTHS = ("x", "y", "gap_x", "gap", "sigma", "radius")
TABLE_SUFFIXES = (".csv", ".xlsx")


def configurations_frame(result: Mapping[str, Any]) -> pd.DataFrame:
    """One row per configuration of a result (SPEC 8), ranked or not.

    Columns: ``key, type, theta, x, y, gap_x, pegs`` (the pegs as ``jaw(i,j) r`` text),
    and for a ranked result ``rank`` and ``F_<metric>`` per metric; in the result's
    order (best first for a ranked one).
    """
    import pandas as pd

    configs = result["configurations"]
    metrics = list(result.get("ranking", {}).get("metrics", []))
    rows = []
    for c in configs:
        row: dict[str, Any] = {}
        if metrics:
            row["rank"] = c.get("rank")
        row.update(
            key=c["key"],
            type=c["type"],
            theta=c["theta"],
            x=c["x"],
            y=c["y"],
            gap_x=c["gap_x"],
        )
        for name in metrics:
            row[f"F_{name}"] = c["metrics"][name].get("value", math.nan)
        row["pegs"] = " ".join(
            f"{p['jaw']}({p['i']},{p['j']}) r={p['radius']:g} e{p['edge']}" for p in c["pegs"]
        )
        rows.append(row)
    cols = (["rank"] if metrics else []) + ["key", "type", "theta", "x", "y", "gap_x"]
    cols += [f"F_{n}" for n in metrics] + ["pegs"]
    frame = pd.DataFrame(rows, columns=cols)
    frame.attrs["units"] = result.get("units") or result["kit"]["units"]
    frame.attrs["part"] = result.get("part")
    return frame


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
    import numpy as np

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
