"""The PLM drop manifest: ``manifest.csv``, one row per part revision to plan.

Columns (``../shared/examples/plm-drop-2026-12-01``): ``part_number``, ``revision``,
``geometry`` (required), ``family``, ``units``, ``accessible_edges`` (optional:
``0;2;5``, empty for every straight outline edge). Read with pandas, every column as a
string (explicit types; nothing is guessed), line numbers as in the file (the header is
line 1).

- The whole manifest is refused (:class:`~fixvise.errors.InputError`) when it is missing
  or unreadable, or has missing, unknown or repeated columns.
- A row is refused (that row only, its :attr:`Entry.error` names its line) for a
  duplicate (part number, revision), a bad unit name, an empty required field, a bad
  accessible-edge list, and (:func:`resolve_geometry`) a geometry path outside the drop
  folder or of an unknown format.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd

from enumerator.model import UNITS
from fixvise.errors import InputError

MANIFEST = "manifest.csv"
REQUIRED = ("part_number", "revision", "geometry")
OPTIONAL = ("family", "units", "accessible_edges")
COLUMNS = REQUIRED + OPTIONAL
FORMATS = (".dxf", ".json")


@dataclass(frozen=True)
class Entry:
    """One manifest row: a part revision to plan, or the reason it is rejected."""

    line: int
    part_number: str
    revision: str
    family: str | None
    geometry: str
    units: str | None
    accessible: tuple[int, ...] | None
    path: Path | None = None  # resolved, inside the drop folder
    error: str | None = None

    @property
    def label(self) -> str:
        rev = f" rev {self.revision}" if self.revision else ""
        return f"{self.part_number or '(no part number)'}{rev}"


def _accessible(raw: str, line: int) -> tuple[int, ...] | None:
    raw = raw.strip()
    if not raw:
        return None
    out = []
    for tok in raw.replace(",", ";").split(";"):
        tok = tok.strip()
        if not tok.isdigit():
            raise ValueError(
                f"line {line}: accessible_edges {raw!r}: {tok!r} is not an edge number "
                "(write them as 0;2;5)"
            )
        out.append(int(tok))
    return tuple(out)


def read_manifest(folder: Path) -> list[Entry]:
    """The manifest's rows; column problems reject the drop (InputError)."""
    path = folder / MANIFEST
    where = f"manifest {str(path)!r}"
    if not path.is_file():
        raise InputError(f"drop {str(folder)!r} has no {MANIFEST}")
    try:
        header = pd.read_csv(path, nrows=0, dtype="string").columns
    except pd.errors.EmptyDataError:
        raise InputError(f"{where} is empty (line 1 must name the columns)") from None
    except (OSError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        raise InputError(f"{where} cannot be read: {exc}") from None
    cols = [str(c).strip() for c in header]
    dup_cols = sorted({c for c in cols if cols.count(c) > 1})
    unknown = [c for c in cols if c not in COLUMNS]
    missing = [c for c in REQUIRED if c not in cols]
    problems = []
    if missing:
        problems.append(f"missing column(s) {', '.join(missing)}")
    if unknown:
        problems.append(f"unknown column(s) {', '.join(unknown)} (known: {', '.join(COLUMNS)})")
    if dup_cols:
        problems.append(f"repeated column(s) {', '.join(dup_cols)}")
    if problems:
        raise InputError(f"{where}, line 1: {'; '.join(problems)}")
    try:
        df = pd.read_csv(
            path,
            dtype={c: "string" for c in cols},
            keep_default_na=False,
            na_filter=False,
            skipinitialspace=True,
            skip_blank_lines=True,
        )
    except (OSError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        raise InputError(f"{where} cannot be read: {exc}") from None
    df.columns = pd.Index(cols)
    # line numbers: the header is line 1; blank lines are skipped by pandas, so count them
    lines = _data_lines(path)
    if len(lines) != len(df):  # quoted newlines: fall back to row order
        lines = [k + 2 for k in range(len(df))]
    entries: list[Entry] = []
    for k, row in enumerate(df.to_dict("records")):
        line = lines[k]
        vals = {c: str(row.get(c, "") or "").strip() for c in COLUMNS}
        err = None
        empty = [c for c in REQUIRED if not vals[c]]
        units = vals["units"] or None
        accessible = None
        if empty:
            err = f"line {line}: empty {', '.join(empty)}"
        elif units is not None and units not in UNITS:
            err = f"line {line}: units {units!r} is not a unit name (use 'mm' or 'in')"
        else:
            try:
                accessible = _accessible(vals["accessible_edges"], line)
            except ValueError as exc:
                err = str(exc)
        entries.append(
            Entry(
                line,
                vals["part_number"],
                vals["revision"],
                vals["family"] or None,
                vals["geometry"],
                units if units in UNITS else None,
                accessible,
                error=err,
            )
        )
    seen: dict[tuple[str, str], list[int]] = {}
    for e in entries:
        if e.part_number:
            seen.setdefault((e.part_number, e.revision), []).append(e.line)
    out = []
    for e in entries:
        dups = seen.get((e.part_number, e.revision), [])
        if e.error is None and len(dups) > 1:
            others = ", ".join(str(n) for n in dups if n != e.line)
            e = replace(
                e,
                error=f"line {e.line}: part {e.part_number} revision {e.revision} is listed more "
                f"than once (also line {others})",
            )
        out.append(e)
    return out


def _data_lines(path: Path) -> list[int]:
    try:
        text = path.read_text(encoding="utf-8-sig").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    return [n + 1 for n, t in enumerate(text) if n > 0 and t.strip()]


def resolve_geometry(folder: Path, e: Entry) -> Entry:
    """``e`` with its geometry file resolved inside ``folder``, or the reason it is not."""
    if e.error is not None:
        return e
    raw = Path(e.geometry)
    if raw.is_absolute():
        return replace(
            e,
            error=f"line {e.line}: geometry {e.geometry!r} is an absolute path "
            "(must be in the drop)",
        )
    root = folder.resolve()
    target = (root / raw).resolve()
    if not target.is_relative_to(root):
        return replace(
            e, error=f"line {e.line}: geometry {e.geometry!r} is outside the drop folder"
        )
    if target.suffix.lower() not in FORMATS:
        return replace(
            e,
            error=f"line {e.line}: geometry {e.geometry!r}: unknown format {target.suffix!r} "
            "(use .dxf or .json)",
        )
    return replace(e, path=target)
