"""PLM drops: a folder with ``manifest.csv``, geometry files and (usually) ``kit.json``.

The manifest's format is :mod:`formats.manifest`; here a drop is loaded as a whole.

- Whole-drop rejection (:class:`~fixvise.errors.InputError`, exit status 2): no
  folder, no or unreadable manifest, missing or unknown columns, no kit at all, a bad
  kit file.
- Row rejection (that part only, with its line number; the rest is planned): the
  manifest's row problems and, when the part is loaded, a missing, unreadable or
  invalid geometry file.

Kit: ``--kit`` (the caller's override) beats the drop's ``kit.json``, which beats the
configured default (``FIXVISE_KIT``); none of them rejects the drop.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from enumerator.model import Kit, Part, parse_part
from enumerator.tolerance import DXF_CHORD_MM
from fixvise.errors import InputError
from formats import PROFILE_LAYER
from formats.dxf import read_dxf
from formats.jsonfile import load_kit, read_json
from formats.manifest import Entry, read_manifest, resolve_geometry

KIT_FILE = "kit.json"


@dataclass(frozen=True)
class Drop:
    folder: Path
    kit: Kit
    kit_source: str  # "--kit PATH", "kit.json", "FIXVISE_KIT PATH" or "given"
    entries: tuple[Entry, ...]
    content_key: str = ""
    warnings: tuple[str, ...] = field(default_factory=tuple)


def choose_kit(
    folder: Path, override: Kit | str | Path | None, default: str | Path | None
) -> tuple[Kit, str]:
    """The drop's kit and where it came from (see the module's docstring)."""
    if isinstance(override, Kit):
        return override, "given"
    if override is not None:
        return load_kit(override, "--kit"), f"--kit {override}"
    own = folder / KIT_FILE
    if own.exists():
        return load_kit(own, "drop kit"), KIT_FILE
    if default:
        return load_kit(default, "FIXVISE_KIT"), f"FIXVISE_KIT {default}"
    raise InputError(
        f"drop {str(folder)!r} has no kit: no {KIT_FILE} in the drop, no --kit and no "
        "FIXVISE_KIT default kit"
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
    resolved = tuple(resolve_geometry(f, e) for e in entries)
    return Drop(f.resolve(), the_kit, source, resolved, drop_content_key(f))


def load_part(
    entry: Entry, *, profile_layer: str = PROFILE_LAYER, chord_tol_mm: float = DXF_CHORD_MM
) -> Part:
    """The part of a manifest row (its geometry file read and validated); InputError
    names the line and the file."""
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
    data = read_json(entry.path, where)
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
