"""Plan one part: every valid configuration of a part with a kit (SPEC 2), as arrays.

The one "plan a part" function of the library; the CLI, the notebook API and the
tests call it, and make SPEC 8 dictionaries of its answer where they need them
(:func:`formats.spec8.build_result`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from enumerator.budget import check_work, estimate_part
from enumerator.fast import run_items, work_items
from enumerator.keys import Canonical
from enumerator.model import Kit, Part
from enumerator.reference import make_slots, reference_work, run_reference_item
from enumerator.result import collect
from fixvise.settings import Limits

#: wraps a stage's work items (and may report progress); given the items and a label
Progress = Callable[[Sequence[Any], str], Iterable[Any]]


def _quiet(items: Sequence[Any], label: str) -> Iterable[Any]:
    return items


def enumerate_part(
    part: Part,
    kit: Kit,
    method: str = "fast",
    *,
    limit: float | None = None,
    progress: Progress = _quiet,
) -> Canonical:
    """Every configuration of ``part`` (in any units; planned in the kit's) with ``kit``,
    canonical and de-duplicated, sorted by key, then theta.

    ``method`` is ``"fast"`` or ``"reference"`` (the slow oracle). A part whose
    estimated work is above ``limit`` (default: :class:`fixvise.settings.Limits`') is refused before
    any work (:class:`enumerator.budget.WorkLimitError`). ``progress`` wraps the work items.
    """
    limit = Limits.max_work if limit is None else limit
    part = part.in_units(kit.units)
    check_work(estimate_part(part, kit), kit, limit, f"part {part.name!r}")
    label = f"enumerate {part.name}"
    if method == "fast":
        slots = make_slots(part, kit)
        fitems = work_items(part, kit, slots)
        batches = run_items(part, kit, progress(fitems, label), slots)
    else:
        items = reference_work(part, kit)
        batches = (run_reference_item(part, kit, it) for it in progress(items, label))
    return collect(part, kit, batches)
