"""File input and output for the CLI: JSON parts, kits and results."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from enumerator.model import InputError, Kit, Part, parse_kit, parse_part


def load_json(path: str | Path, what: str) -> Any:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{what} file {str(p)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{what} file {str(p)!r} cannot be read: {exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{what} file {str(p)!r} is not valid JSON: {exc.msg} at line {exc.lineno} "
            f"column {exc.colno}"
        ) from None


def load_part(path: str | Path) -> Part:
    return parse_part(load_json(path, "part"), where=f"part file {str(path)!r}")


def load_kit(path: str | Path) -> Kit:
    return parse_kit(load_json(path, "kit"), where=f"kit file {str(path)!r}")


def write_json_atomic(path: str | Path, data: Any) -> None:
    """Write JSON to ``path`` all at once: a failure leaves no partial file behind."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", dir=p.parent or Path("."))
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=1, allow_nan=False)
            fh.write("\n")
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
