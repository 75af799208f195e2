"""PLM drops: a folder with ``manifest.csv``, geometry files and (usually) ``kit.json``.

Manifest columns (``../shared/examples/plm-drop-2026-12-01``): ``part_number``,
``revision``, ``geometry`` (required), ``family``, ``units``, ``accessible_edges``
(optional: ``0;2;5``, empty for every straight outline edge). Read with pandas, every
column as a string (explicit types; nothing is guessed), line numbers as in the file
(the header is line 1).

- Whole-drop rejection (:class:`~fixvise.errors.InputError`, exit status 2): no
  folder, no or unreadable manifest, missing or unknown columns, no kit at all, a bad
  kit file.
- Row rejection (that part only, with its line number; the rest is planned):
  duplicate (part number, revision), bad unit names, empty required fields, bad
  accessible-edge lists, geometry paths outside the drop folder, and, when the part
  is loaded, a missing, unreadable or invalid geometry file.

Kit: ``--kit`` (the caller's override) beats the drop's ``kit.json``, which beats the
configured default (``FIXVISE_KIT``); none of them rejects the drop.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from enumerator.model import UNITS, Kit, Part, parse_kit, parse_part
from fixvise.errors import InputError

MANIFEST = "manifest.csv"
KIT_FILE = "kit.json"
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


@dataclass(frozen=True)
class Drop:
    folder: Path
    kit: Kit
    kit_source: str  # "--kit PATH", "kit.json", "FIXVISE_KIT PATH" or "given"
    entries: tuple[Entry, ...]
    content_key: str = ""
    warnings: tuple[str, ...] = field(default_factory=tuple)


def _load_kit_file(path: Path, what: str) -> Kit:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{what} {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{what} {str(path)!r} cannot be read: {exc}") from None
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{what} {str(path)!r} is not valid JSON: {exc.msg} at line {exc.lineno}"
        ) from None
    return parse_kit(data, where=f"{what} {str(path)!r}")


def choose_kit(
    folder: Path, override: Kit | str | Path | None, default: str | Path | None
) -> tuple[Kit, str]:
    """The drop's kit and where it came from (see the module's docstring)."""
    if isinstance(override, Kit):
        return override, "given"
    if override is not None:
        return _load_kit_file(Path(override), "--kit file"), f"--kit {override}"
    own = folder / KIT_FILE
    if own.exists():
        return _load_kit_file(own, "drop kit file"), KIT_FILE
    if default:
        return _load_kit_file(Path(default), "FIXVISE_KIT file"), f"FIXVISE_KIT {default}"
    raise InputError(
        f"drop {str(folder)!r} has no kit: no {KIT_FILE} in the drop, no --kit and no "
        "FIXVISE_KIT default kit"
    )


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
            e = _with_error(
                e,
                f"line {e.line}: part {e.part_number} revision {e.revision} is listed more "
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


def _with_error(e: Entry, error: str) -> Entry:
    return Entry(
        e.line,
        e.part_number,
        e.revision,
        e.family,
        e.geometry,
        e.units,
        e.accessible,
        e.path,
        error,
    )


def _resolve(folder: Path, e: Entry) -> Entry:
    if e.error is not None:
        return e
    raw = Path(e.geometry)
    if raw.is_absolute():
        return _with_error(
            e, f"line {e.line}: geometry {e.geometry!r} is an absolute path (must be in the drop)"
        )
    root = folder.resolve()
    target = (root / raw).resolve()
    if not target.is_relative_to(root):
        return _with_error(e, f"line {e.line}: geometry {e.geometry!r} is outside the drop folder")
    if target.suffix.lower() not in FORMATS:
        return _with_error(
            e,
            f"line {e.line}: geometry {e.geometry!r}: unknown format {target.suffix!r} "
            "(use .dxf or .json)",
        )
    return Entry(
        e.line, e.part_number, e.revision, e.family, e.geometry, e.units, e.accessible, target
    )


def drop_content_key(folder: Path) -> str:
    """SHA-256 over the drop's files (relative names and bytes): the same drop, the same key."""
    h = hashlib.sha256()
    root = folder.resolve()
    for p in sorted(q for q in root.rglob("*") if q.is_file()):
        rel = p.relative_to(root).as_posix()
        h.update(rel.encode() + b"\0")
        try:
            h.update(hashlib.sha256(p.read_bytes()).digest())
        except OSError:
            h.update(b"unreadable")
    return h.hexdigest()


def load_drop(
    folder: str | Path, kit: Kit | str | Path | None = None, default_kit: str | Path | None = None
) -> Drop:
    """Validate a drop's folder, manifest and kit (whole-drop problems raise InputError)."""
    f = Path(folder)
    if not f.is_dir():
        raise InputError(f"drop {str(f)!r} is not a folder")
    entries = read_manifest(f)
    the_kit, source = choose_kit(f, kit, default_kit)
    resolved = tuple(_resolve(f, e) for e in entries)
    return Drop(f.resolve(), the_kit, source, resolved, drop_content_key(f))


def load_part(entry: Entry, *, profile_layer: str = "PROFILE", chord_tol_mm: float = 0.05) -> Part:
    """The part of a manifest row (its geometry file read and validated); InputError
    names the line and the file."""
    from formats.dxf import read_dxf

    if entry.error is not None:
        raise InputError(entry.error)
    assert entry.path is not None
    where = f"line {entry.line}: {entry.geometry}"
    if not entry.path.is_file():
        raise InputError(f"{where}: file does not exist")
    name = entry.part_number
    meta = {"revision": entry.revision, "line": entry.line, "family": entry.family}
    if entry.path.suffix.lower() == ".dxf":
        part = read_dxf(
            entry.path,
            name,
            units=entry.units,
            accessible=entry.accessible,
            profile_layer=profile_layer,
            chord_tol_mm=chord_tol_mm,
            where=where,
        )
        part.meta.update(meta)
        return part
    return _json_part(entry, where, meta)


def _json_part(entry: Entry, where: str, meta: dict[str, Any]) -> Part:
    assert entry.path is not None
    try:
        data = json.loads(entry.path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{where}: cannot be read: {exc}") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{where}: not valid JSON: {exc.msg} at line {exc.lineno}") from None
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a part object")
    data = dict(data)
    file_units = data.get("units")
    if entry.units and file_units and file_units != entry.units:
        raise InputError(
            f"{where}: units disagree: the manifest says {entry.units!r}, the file says "
            f"{file_units!r}"
        )
    data["units"] = entry.units or file_units or "mm"
    data["name"] = entry.part_number
    if entry.accessible is not None:
        data["accessible"] = list(entry.accessible)
    try:
        p = parse_part(data, where=where)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    p.meta.update({"source": entry.path.name, "format": "json", **meta})
    return p
