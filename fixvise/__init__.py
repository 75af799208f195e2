"""fixvise: modular fixture-vise planning for product families.

The notebook API (see :mod:`fixvise.notebook`)::

    import fixvise
    r = fixvise.enumerate("part.json", "kit.json").rank()
    r.configurations_frame()                 # pandas DataFrame, best first
    fam = fixvise.family([r, r2])            # shared fixtures, plan, moves
    with fixvise.store() as st:              # the SQL store
        st.fixtures("bracket-41")

Names load on first use, so that ``import fixvise`` (and ``fixvise --help``) stays quick.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from fixvise.notebook import FamilyView, Result, StoreHandle, enumerate, family, store

__all__ = ["FamilyView", "Result", "StoreHandle", "enumerate", "family", "store"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from fixvise import notebook

        return getattr(notebook, name)
    raise AttributeError(f"module 'fixvise' has no attribute {name!r}")
