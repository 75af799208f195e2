"""``fixvise rank``: quality metrics of every configuration of a result, best first.

The command reads an enumeration result (SPEC 8), computes the requested metrics of
SPEC 4 with :func:`ranking.metrics.rank_configs` on the columnar configurations and
writes the same result with ``"metrics"`` on each configuration, best first. Where the
configurations come from is this module's business only; SPEC 8 dictionaries are
parsed and written here, at the edge (:mod:`formats.spec8`).

With ``--db [URL] --part NAME`` the configurations are the stored ones of the part's
current revision with ``--kit`` (:func:`db.reads.stored_result`, with their row ids),
and the metrics are
stored too (:func:`db.store.store_metrics`, one row per configuration and metric).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from fixvise.commands.options import add_db_option
from fixvise.io import add_indent_argument
from ranking.options import METHODS
from ranking.registry import (
    BY_NAME,
    DEFAULT_METRICS,
    METRICS,
    REGISTRY,
    STORED_NAMES,
    TASK_METRICS,
)

# The store and the solvers are imported where they are used (fast ``--help``).
if TYPE_CHECKING:
    from db.store import Metric
    from enumerator.keys import Canonical
    from enumerator.model import Kit, Part
    from ranking.worst import Ranking

EXAMPLES = """examples:
  fixvise rank part.result.json
  fixvise rank part.result.json --metric ball --out part.ranked.json
  fixvise rank part.result.json --metric task --task cut.json --mu 0.2 --json
  fixvise rank --db --part bracket-41 --kit kit.json     # stored part; stores the metrics
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "rank",
        help="rank the configurations of a result JSON by worst-case contact force (SPEC 4)",
        description="Compute worst-case contact force metrics (lower is better) for every "
        "configuration of RESULT.json and list them best first. The ranked result JSON goes "
        "to --out and/or stdout (--json); otherwise a table of the best goes to stdout.\n\n"
        "metrics:\n" + "\n".join(f"  {m.name:<8} {m.stored}: {m.summary}" for m in REGISTRY),
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "result",
        metavar="RESULT.json",
        nargs="?",
        help="enumeration result (SPEC 8); or a stored part with --db and --part",
    )
    add_db_option(p, "rank a stored part revision and store its metrics", optional=True)
    p.add_argument("--part", metavar="NAME", help="with --db: the stored part (current revision)")
    p.add_argument(
        "--kit",
        metavar="KIT.json|ID",
        help="with --db: a kit JSON file or stored kit id (default: the only kit the part "
        "was planned with)",
    )
    p.add_argument(
        "--metric",
        action="append",
        choices=list(METRICS),
        help="metric to compute; repeat for several, the first orders the list "
        f"(default: {' and '.join(DEFAULT_METRICS)}, and {' and '.join(TASK_METRICS)} "
        "when --task is given)",
    )
    p.add_argument(
        "--task",
        metavar="PATH.json",
        help='task wrenches in the part frame: [{"point": [x, y], "force": [fx, fy], '
        '"torque": t}, ...] (torque optional)',
    )
    p.add_argument(
        "--mu",
        type=float,
        default=0.0,
        help="Coulomb friction coefficient at every contact, for the task metric (default 0)",
    )
    p.add_argument(
        "--method",
        choices=list(METHODS),
        default="fast",
        help="'fast': exact closed forms (default); 'conic': linear programs (Clarabel)",
    )
    p.add_argument("--out", metavar="FILE", help="write the ranked result JSON here")
    p.add_argument("--json", action="store_true", help="print the ranked result JSON to stdout")
    p.add_argument(
        "--top",
        type=int,
        default=None,
        metavar="N",
        help="the best N configurations: rows of the table (default 10), or of --json "
        "(default all); --out always gets all",
    )
    add_indent_argument(p)
    p.add_argument(
        "--table",
        metavar="FILE.csv|.xlsx",
        help="also write the configurations as a table (fixture id, degrees, units, metrics)",
    )
    p.set_defaults(func=run)


def chosen_metrics(args: argparse.Namespace) -> list[str]:
    if args.metric:
        return list(args.metric)
    return [*DEFAULT_METRICS, *(TASK_METRICS if args.task else ())]


def table(name: str, kit: Kit, cc: Canonical, rk: Ranking, top: int) -> str:
    """The best ``top`` configurations of ``cc`` ranked by ``rk`` as text, then the
    counts."""
    from fixvise.human import METRIC_UNIT, degrees
    from ranking.ids import fixture_id

    names = rk.names
    n_ranked = int(rk.ranked.sum())
    lines = [
        f"{name}: {n_ranked} ranked, {len(cc) - n_ranked} unranked; {rk.order_text}",
        f"F_*: {METRIC_UNIT} (dimensionless); theta in degrees",
        "rank  "
        + "".join(f"{'F_' + n:>12}" for n in names)
        + f"  {'theta [deg]':>11}  {'fixture':<8}  key",
    ]
    best = rk.order[: max(top, 0)]
    for q, r in zip(best.tolist(), rk.rank()[: len(best)].tolist(), strict=True):
        cells = [
            f"{float(rk.results[n].value[q]):12.6g}" if rk.results[n].ok[q] else f"{'-':>12}"
            for n in names
        ]
        key = str(cc.key[q])
        lines.append(
            f"{r or '-'!s:>4}  "
            + "".join(cells)
            + f"  {degrees(float(cc.theta[q])):>11}  {fixture_id(kit, key):<8}  {key}"
        )
        if not r:
            lines.append(f"      unranked: {rk.why_unranked(q)}")
    return "\n".join(lines)


def check_mode(args: argparse.Namespace) -> None:
    """Exactly one source: RESULT.json, or ``--db`` with ``--part``."""
    from fixvise.errors import InputError

    if (args.result is None) == (args.db is None):
        raise InputError("give either RESULT.json or --db (with --part), not both or neither")
    if args.db is None and (args.part is not None or args.kit is not None):
        raise InputError("--part and --kit need --db")
    if args.db is not None and not args.part:
        raise InputError("--db needs --part NAME")


def stored_metrics(rk: Ranking, ids: list[int], task: Any, mu: float) -> list[Metric]:
    """The metric rows of ``rk`` for configurations with row ``ids`` (input order).
    Unranked entries are not stored. The worst wrench is stored as the pipeline stores
    it, ``(fx, fy, torque / rho)``; ``F_task`` has ``{"task", "mu"}`` as its parameters,
    ``F_com`` and ``F_ball`` none.
    """
    import numpy as np

    from db.store import Metric

    out = []
    for name, w in rk.results.items():
        params = {"task": task, "mu": float(mu)} if BY_NAME[name].needs_task else None
        value, wrench, forces = w.value.tolist(), w.wrench.tolist(), w.forces.tolist()
        for q in np.flatnonzero(w.ok).tolist():
            out.append(Metric(ids[q], STORED_NAMES[name], value[q], params, wrench[q], forces[q]))
    return out


def rank_stored(args: argparse.Namespace, metrics: list[str], task: Any) -> Ranked:
    """Rank ``--part``'s current revision with ``--kit`` from the store; store the metrics."""
    from sqlalchemy.exc import OperationalError

    from db.queries import current_revision_id, manifest_revision
    from db.reads import stored_result, stored_worst_cases
    from db.store import find_completed_run, open_store
    from db.store import store_metrics as store_metric_rows
    from enumerator.result import counts
    from fixvise.commands.db_cmd import _resolve_kit
    from fixvise.errors import InputError, StoreError
    from fixvise.human import revision_text
    from fixvise.progress import ticking
    from ranking.metrics import rank_configs, ranking_of

    try:
        with open_store(args.db or args.settings.store.database_url) as store:
            with store.session() as s:
                rev = current_revision_id(s, args.part)
                if rev is None:
                    raise StoreError(f"part {args.part!r} is not in the store")
                kit_id = _resolve_kit(s, args.kit, [rev])
                if find_completed_run(s, rev, kit_id) is None:
                    raise StoreError(
                        f"part {args.part!r} (revision {rev}) has no completed run with kit "
                        f"{kit_id}"
                    )
                read = stored_result(s, rev, kit_id)
                shown_rev = revision_text(manifest_revision(s, rev), rev)
                assert read.configs.ids is not None
                ids = read.configs.ids.tolist()
                # the metrics the jobs store (fast path, no task) are read, not computed
                stored = None
                if task is None and args.method == "fast":
                    stored = stored_worst_cases(s, rev, kit_id, ids, metrics)
            part, kit, cc = read.part(), read.kit(), read.configs
            if stored is not None:
                rk = ranking_of(stored, part.centroid, part.rho)
            else:
                with ticking(f"rank {args.part}: {len(cc)} configurations"):
                    rk = rank_configs(part, kit, cc, metrics, task, args.mu, args.method)
            rows = stored_metrics(rk, ids, task, args.mu)
            with store.unit_of_work() as s:
                new = store_metric_rows(s, rows)
    except StoreError as exc:
        raise InputError(f"--db: {exc}") from exc
    except OperationalError as exc:
        raise InputError(f"--db: cannot use the database: {exc.orig}") from exc
    print(
        f"{args.part}: stored {new} new metric(s) of {len(rows)} ({shown_rev}, kit {kit_id})",
        file=sys.stderr,
    )
    # the header as a result file has it: with the counts (SPEC 8), which a store's
    # header leaves to the configurations
    return Ranked({**read.header, "counts": counts(cc)}, part, kit, cc, rk)


def run(args: argparse.Namespace) -> int:
    from fixvise.errors import InputError
    from fixvise.io import dump_json, to_stdout, write_json_atomic
    from fixvise.progress import ticking
    from fixvise.tables import check_table_path, configurations_frame, for_people, write_tables
    from formats.jsonfile import load_json
    from formats.spec8 import parse_result, ranked_result_dict
    from ranking.metrics import rank_configs

    check_mode(args)
    if args.table:
        check_table_path(args.table)
    if args.top is not None and args.top < 0:
        raise InputError(f"--top must be >= 0, got {args.top}")
    if args.indent is not None and args.indent < 0:
        raise InputError(f"--indent must be >= 0, got {args.indent}")
    if not math.isfinite(args.mu) or args.mu < 0:
        raise InputError(f"--mu must be a finite number >= 0, got {args.mu}")
    metrics = chosen_metrics(args)
    if args.task and not any(BY_NAME[m].needs_task for m in metrics):
        raise InputError(f"--task is given but --metric {' or '.join(TASK_METRICS)} is not")
    task = load_json(args.task, "task") if args.task else None
    if args.db is not None:
        got = rank_stored(args, metrics, task)
    else:
        result = load_json(args.result, "result")
        part, kit, cc = parse_result(result)
        with ticking(f"rank {part.name}: {len(cc)} configurations"):
            rk = rank_configs(part, kit, cc, metrics, task, args.mu, args.method)
        got = Ranked(result, part, kit, cc, rk)
    rk, cc = got.ranking, got.configs
    if args.table:
        values = {n: w.value[rk.order] for n, w in rk.results.items()}  # NaN where not ok
        rank = [r or None for r in rk.rank().tolist()]
        frame = configurations_frame(cc.take(rk.order), got.kit.units, got.part.name, values, rank)
        write_tables(args.table, {"configurations": for_people(frame, got.kit)})
    if args.out or args.json:  # the SPEC 8 dicts: the output edge
        ranked = ranked_result_dict(got.header, cc, rk, ids=args.db is None)
        if args.out:
            write_json_atomic(args.out, ranked, args.indent)
        if args.json:
            shown = ranked
            if args.top is not None:
                shown = {**ranked, "configurations": ranked["configurations"][: args.top]}
            to_stdout(lambda fh: dump_json(shown, fh, args.indent))
    if not args.json:
        text = table(got.part.name, got.kit, cc, rk, 10 if args.top is None else args.top)
        to_stdout(lambda fh: fh.write(text + "\n"))
    return 0


@dataclass(frozen=True)
class Ranked:
    """What was ranked: the result's fields but its configurations (``header``), the
    part, kit and configurations, and their :class:`~ranking.worst.Ranking`."""

    header: Mapping[str, Any]
    part: Part
    kit: Kit
    configs: Canonical
    ranking: Ranking
