"""A cheap upper count of the enumeration's work, computed before enumerating.

The paper bounds the work by ``n^4 (D / lambda)^5``; this module counts the same
thing explicitly, for one part and kit, in well under a millisecond, and never
builds anything the enumerator would build. Every peg centre lies within
``r_max`` of the part, so no two centres are farther apart than the *reach*
``R = D + 2 r_max``. With peg 1 in hole (0, 0) (lattice translations):

- Type I: an ordered driver pair of slots ``S (S - 1)``, the second peg in one of
  the ``H`` holes within ``R``, a right pair of slots ``S^2``, each right peg in one
  of the ``2 floor(R / ly) + 1`` rows within ``R``, and their column offset ``k``
  among ``2 floor(R / lx) + 1``.
- Type II: the driver pair, the second peg's ``H`` holes, a third slot and its
  ``H`` holes, a fourth slot and its rows.

``S`` is the number of slots (accessible edges times radii). The fast enumerator
visits a subset of these candidates (its rules only discard), so this is an upper
count; it is loose by orders of magnitude on ordinary parts, and that is fine: the
kits it exists to refuse are off by tens of orders of magnitude.

:func:`check_work` refuses an estimate above a limit with an error that names the
kit field at fault and how to raise the limit. Every entry point that enumerates
(CLI, HTTP, jobs) calls it before the enumerator with the limit of its settings
(:attr:`fixvise.settings.Limits.max_work`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from enumerator.model import MM_PER_UNIT, Kit, Part
from fixvise.errors import WorkLimitError
from fixvise.settings import MAX_WORK_VAR

MIN_EDGES = 3  # the fewest accessible edges a part can have: the floor of any kit
_EXACT_COLUMNS = 100_000  # count disk holes exactly up to this many columns


#: estimates above this get a notice before enumerating: on the example parts, about a
#: minute of one core or more (the count is loose: 1e4 to 1e5 times the candidates solved)
NOTICE_WORK = 1e11
#: a unit conversion that multiplies the estimate by at least this much is worth a word
CONVERSION_GROWTH = 1e3


@dataclass(frozen=True)
class WorkEstimate:
    """Upper counts of the candidates the enumerator could visit."""

    slots: int  # accessible edges x radii
    edges: int  # accessible edges
    reach: float  # D + 2 r_max, in the kit's unit
    holes: int  # holes within the reach of a peg (the second peg's candidates)
    rows: int  # rows within the reach
    columns: int  # column offsets within the reach
    type_i: float
    type_ii: float

    @property
    def total(self) -> float:
        return self.type_i + self.type_ii

    @property
    def lattice_factor(self) -> float:
        """The part of the Type I count that grows with ``(D / lambda)^5``."""
        return float(self.holes) * self.rows * self.rows * self.columns


def holes_in_disk(lx: float, ly: float, radius: float) -> int:
    """Lattice holes ``(i lx, j ly)`` with ``|.| <= radius``, (0, 0) included.

    Exact up to _EXACT_COLUMNS columns, else the bounding rectangle (larger).
    """
    ni = math.floor(radius / lx)
    nj = math.floor(radius / ly)
    if ni > _EXACT_COLUMNS:
        return (2 * ni + 1) * (2 * nj + 1)
    x = np.arange(-ni, ni + 1) * lx
    half = np.floor(np.sqrt(np.maximum(radius * radius - x * x, 0.0)) / ly)
    return int((2 * half + 1).sum())


def estimate(kit: Kit, diameter: float, edges: int) -> WorkEstimate:
    """The work bound for a part of ``diameter`` (kit units) with ``edges`` accessible."""
    s = edges * len(kit.radii)
    reach = diameter + 2 * max(kit.radii)
    holes = holes_in_disk(kit.lx, kit.ly, reach)
    rows = 2 * math.floor(reach / kit.ly) + 1
    columns = 2 * math.floor(reach / kit.lx) + 1
    if kit.ny is not None:
        rows = min(rows, 2 * kit.ny - 1)
    if kit.nx is not None and kit.ny is not None:
        columns = min(columns, 2 * kit.nx - 1)
        holes = min(holes, (2 * kit.nx - 1) * (2 * kit.ny - 1))
    drivers = float(s) * max(s - 1, 0)
    type_i = drivers * holes * float(s) ** 2 * rows * rows * columns
    type_ii = drivers * holes * float(s) * holes * s * rows
    return WorkEstimate(s, edges, reach, holes, rows, columns, type_i, type_ii)


def estimate_part(part: Part, kit: Kit) -> WorkEstimate:
    """The work bound of ``part`` (in any units) with ``kit``."""
    factor = MM_PER_UNIT[part.units] / MM_PER_UNIT[kit.units]
    return estimate(kit, part.diameter * factor, len(part.accessible_edges))


def kit_floor(kit: Kit) -> WorkEstimate:
    """The bound for the smallest part (a point with three accessible edges): what every
    part planned with ``kit`` costs at least, by this count."""
    return estimate(kit, 0.0, MIN_EDGES)


def _why(kit: Kit, est: WorkEstimate) -> str:
    s4 = float(est.slots) ** 4
    if s4 >= est.lattice_factor:
        return (
            f"kit field 'radii': {len(kit.radii)} radii on {est.edges} accessible edges "
            f"make {est.slots} peg slots (the count grows as slots^4)"
        )
    field = "lx" if kit.lx <= kit.ly else "ly"
    return (
        f"kit field '{field}': hole spacing lx = {kit.lx:g}, ly = {kit.ly:g} against a peg "
        f"reach of {est.reach:g} {kit.units} (part diameter + 2 x largest radius) puts "
        f"{est.holes:.3g} holes within reach (the count grows as (D / spacing)^5)"
    )


def check_work(
    est: WorkEstimate, kit: Kit, limit: float, where: str, option: str | None = "--max-work"
) -> WorkEstimate:
    """``est`` if it is within ``limit``; else :class:`WorkLimitError` naming the cause.

    ``option`` is the caller's way to raise the limit (a CLI option), ``None`` where
    only the environment sets it (a server).
    """
    if est.total <= limit:
        return est
    n = _round_up(est.total)
    how = f"{option} {n} or {MAX_WORK_VAR}={n}" if option else f"{MAX_WORK_VAR}={n} on the server"
    raise WorkLimitError(
        f"{where}: too much enumeration work: up to {est.total:.3g} candidate peg quartets, "
        f"above the limit of {limit:.3g}; {_why(kit, est)}. Use a coarser kit, or raise the "
        f"limit ({how})"
    )


def _round_up(x: float) -> str:
    """A limit just above ``x`` written short (``4e+15`` for 3.2e15)."""
    e = math.floor(math.log10(x))
    m = math.ceil(x / 10.0**e)
    return f"{m}e{e}" if m < 10 else f"1e{e + 1}"


def notices(part: Part, kit: Kit, est: WorkEstimate, limit: float) -> list[str]:
    """What a person should read before a large enumeration of ``part`` (any units).

    Nothing for an estimate up to :data:`NOTICE_WORK`. Above it: the estimate against the
    limit and, when the part's units differ from the kit's and the conversion multiplies
    the work by :data:`CONVERSION_GROWTH` or more, the sizes before and after it (an inch
    part on a millimetre kit spans 25.4 times as many holes: (25.4)^5 times the work).
    """
    if est.total <= NOTICE_WORK:
        return []
    out = [
        f"part {part.name!r}: a large enumeration: up to {est.total:.3g} candidate peg "
        f"quartets (the limit is {limit:.3g}); this can take minutes to hours"
    ]
    if part.units != kit.units:
        factor = MM_PER_UNIT[part.units] / MM_PER_UNIT[kit.units]
        unconverted = estimate(kit, part.diameter, len(part.accessible_edges))
        growth = est.total / max(unconverted.total, 1.0)
        if growth >= CONVERSION_GROWTH:
            d = part.diameter * factor
            spacing = min(kit.lx, kit.ly)
            out.append(
                f"warning: part {part.name!r} is in {part.units} and the kit in {kit.units}: "
                f"converted, the part spans {d:.4g} {kit.units} = {d / spacing:.3g} hole "
                f"spacings (read as {kit.units} it would span "
                f"{part.diameter / spacing:.3g}), which multiplies the work by {growth:.2g}; "
                "check the part's 'units' and the kit"
            )
    return out
