"""``fixvise rank``: quality metrics of every configuration of a result, best first.

The command reads an enumeration result (SPEC 8), computes the requested metrics of
SPEC 4 with :func:`ranking.rank_result` and writes the same result with
``"metrics"`` on each configuration, best first. Where the configurations come from
is this module's business only: the ranking package takes a result dictionary (or,
for other sources, a :class:`ranking.ContactSet`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from enumerator.model import InputError
from fixvise.io import load_json, write_json_atomic
from ranking import METRICS, rank_result
from ranking.metrics import DEFAULT_METRICS, METHODS

EXAMPLES = """examples:
  fixvise rank part.result.json
  fixvise rank part.result.json --metric ball --out part.ranked.json
  fixvise rank part.result.json --metric task --task cut.json --mu 0.2 --json
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "rank",
        help="rank the configurations of a result JSON by worst-case contact force (SPEC 4)",
        description="Compute F_com, F_ball and/or F_task (lower is better) for every "
        "configuration of RESULT.json and list them best first. The ranked result JSON "
        "goes to --out and/or stdout (--json); otherwise a table of the best goes to stdout.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("result", metavar="RESULT.json", help="enumeration result (SPEC 8)")
    p.add_argument(
        "--metric",
        action="append",
        choices=list(METRICS),
        help="metric to compute; repeat for several, the first orders the list "
        "(default: com and ball, and task when --task is given)",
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
        "--top", type=int, default=10, metavar="N", help="rows in the table (default 10)"
    )
    p.set_defaults(func=run)


def chosen_metrics(args: argparse.Namespace) -> list[str]:
    if args.metric:
        return list(args.metric)
    return [*DEFAULT_METRICS, *(["task"] if args.task else [])]


def table(ranked: dict[str, Any], top: int) -> str:
    """The best ``top`` configurations as text, then the counts."""
    info = ranked["ranking"]
    names = info["metrics"]
    lines = [
        f"{ranked.get('part', '?')}: {info['ranked']} ranked, {info['unranked']} unranked; "
        f"{info['order']}",
        "rank  " + "".join(f"{'F_' + n:>12}" for n in names) + "  theta      key",
    ]
    for cfg in ranked["configurations"][: max(top, 0)]:
        cells = []
        for n in names:
            v = cfg["metrics"][n].get("value")
            cells.append(f"{v:12.6g}" if v is not None else f"{'-':>12}")
        rank = cfg["rank"] if cfg["rank"] is not None else "-"
        lines.append(f"{rank!s:>4}  " + "".join(cells) + f"  {cfg['theta']:+.6f}  {cfg['key']}")
        if cfg["rank"] is None:
            lines.append(f"      unranked: {cfg['unranked']}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if not math.isfinite(args.mu) or args.mu < 0:
        raise InputError(f"--mu must be a finite number >= 0, got {args.mu}")
    metrics = chosen_metrics(args)
    if args.task and "task" not in metrics:
        raise InputError("--task is given but --metric task is not")
    result = load_json(args.result, "result")
    task = load_json(args.task, "task") if args.task else None
    ranked = rank_result(result, metrics, task=task, mu=args.mu, method=args.method)
    if args.out:
        write_json_atomic(args.out, ranked)
    if args.json:
        json.dump(ranked, sys.stdout, indent=1, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(table(ranked, args.top))
    return 0
