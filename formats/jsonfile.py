"""JSON files: parts, kits and other documents read from disk (SPEC 8).

The file's bytes become a JSON value here; what the value means is validated where the
concept lives (:func:`enumerator.model.parse_part` and :func:`~enumerator.model.parse_kit`
also take HTTP bodies, which are no files). Every error is an
:class:`~fixvise.errors.InputError` that starts with the file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fixvise.errors import InputError

if TYPE_CHECKING:
    from enumerator.model import Kit, Part


def read_json(path: str | Path, where: str) -> Any:
    """The JSON value in the file at ``path``; errors start with ``where``."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{where} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{where} cannot be read: {exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{where} is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None


def load_json(path: str | Path, what: str) -> Any:
    """The JSON value of a ``what`` file (``"part"``, ``"result"``, ``"--kit"``)."""
    return read_json(path, f"{what} file {str(path)!r}")


def load_part(path: str | Path, what: str = "part") -> Part:
    from enumerator.model import parse_part

    where = f"{what} file {str(path)!r}"
    return parse_part(read_json(path, where), where=where)


def load_kit(path: str | Path, what: str = "kit") -> Kit:
    from enumerator.model import parse_kit

    where = f"{what} file {str(path)!r}"
    return parse_kit(read_json(path, where), where=where)
