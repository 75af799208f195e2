"""Warm-up of the local runner's fork server: importing this module does the work.

The local runner (:mod:`jobs.local`) forks its worker processes from a fork server
that preloads this module (``set_forkserver_preload`` takes module names only,
hence the import side effect). It imports what the pipeline's steps use and plans
one tiny part end to end (fast enumerator, SPEC-8 result, contact wrenches, the
fast metrics), so that the numba functions are loaded from their cache (or
compiled, after the enumerator changed) *once*, in the server, and every forked
worker starts with them ready instead of loading them on its first step. The
modules the steps import lazily (the DXF reader, the family planner) are imported
here too: workers are forked anew for every job, and the last step of a job (the
family plan) would otherwise start with a fifth of a second of imports.

Last, everything the server holds is moved out of the garbage collector's sight
(``gc.freeze()``): a forked worker's full collections would otherwise walk the whole
inherited heap (numba, scipy, SQLAlchemy: a tenth of a second each, several per job
and worker).

Nothing here touches a store. A failure is swallowed: the warm-up only saves time,
a worker that finds something cold loads it itself.
"""

from __future__ import annotations

import contextlib
import gc
import time

import jobs.pipeline  # noqa: F401  (what every step imports)

#: seconds the last :func:`warm` took (for timelines), None before it ran
SECONDS: float | None = None


def warm() -> None:
    global SECONDS
    t0 = time.perf_counter()
    with contextlib.suppress(Exception):
        import formats.dxf  # noqa: F401  (ingest_part: ezdxf, shapely)
        import ranking.family  # noqa: F401  (plan_family: scipy.optimize, pandas)
        from db.ingest import prepare_chunk
        from enumerator.fast import enumerate_chunks, run_chunk
        from enumerator.keys import Canonical
        from enumerator.model import parse_kit, parse_part
        from formats.spec8 import build_result
        from ranking.contacts import contacts_from_result
        from ranking.metrics import compute_metrics
        from ranking.registry import DEFAULT_METRICS

        kit = parse_kit({"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5]}, where="warm-up")
        part = parse_part(
            {
                "name": "WARM-UP",
                "units": "mm",
                "outer": [[0, 0], [28, 0], [28, 7.5], [12, 7.5], [10, 18], [0, 18]],
                "holes": [[[3.0, 2.5], [6.0, 2.5], [6.0, 5.0], [3.0, 5.0]]],
            },
            where="warm-up",
        )
        items = enumerate_chunks(part, kit)
        cc = Canonical.concat([run_chunk(part, kit, it) for it in items])
        prepare_chunk(cc)
        result = build_result(part, kit, cc)
        if result["configurations"]:
            cs, _ = contacts_from_result(result)
            compute_metrics(cs, DEFAULT_METRICS, method="fast")
    gc.collect()
    gc.freeze()  # the workers inherit these objects: their collections skip them
    SECONDS = time.perf_counter() - t0


warm()
