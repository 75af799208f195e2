"""How numbers read in human output (tables, sheets): one place for the conventions.

Angles are shown in degrees (JSON keeps radians, SPEC 8), lengths with the kit's
units in the column header, metrics as forces per unit wrench (lower is better).
"""

from __future__ import annotations

import math

#: What the F_* metrics measure, for table headers and legends.
METRIC_UNIT = "contact force per unit load"


def degrees(theta: float) -> str:
    """An angle in radians as signed degrees, e.g. ``+12.345``."""
    return f"{math.degrees(theta):+.3f}"


def number(x: float | None) -> str:
    """A metric or length to six significant digits; ``-`` when missing."""
    return f"{x:.6g}" if x is not None and math.isfinite(x) else "-"


def revision_text(label: str | None, revision_id: int) -> str:
    """``revision A`` (the manifest's), else the store's id as ``revision #12``."""
    return f"revision {label}" if label else f"revision #{revision_id}"
