"""A family's fixtures and plan as pandas DataFrames (one row per fixture and part)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import pandas as pd

if TYPE_CHECKING:
    from ranking.family.plan import Plan
    from ranking.family.table import Fixture


FRAME_COLUMNS = [
    "fixture",
    "key",
    "m",
    "m_max",
    "worst",
    "n_parts",
    "part",
    "config",
    "theta",
    "x",
    "y",
    "gap_x",
    "gap",
    "sigma",
    "metric",
]


def fixtures_frame(fixtures: Sequence[Fixture]) -> pd.DataFrame:
    """Row per fixture and part (``fixture``: position in ``fixtures``; inf = unranked)."""
    rows = [
        {
            "fixture": k,
            "key": f.key,
            "m": f.m,
            "m_max": f.m_max,
            "worst": f.worst,
            "n_parts": len(f.parts),
            "part": h.part,
            "config": h.config,
            "theta": h.theta,
            "x": h.x,
            "y": h.y,
            "gap_x": h.gap_x,
            "gap": h.gap,
            "sigma": h.sigma,
            "metric": h.metric,
        }
        for k, f in enumerate(fixtures)
        for h in f.parts
    ]
    return pd.DataFrame(rows, columns=FRAME_COLUMNS)


def plan_frame(plan: Plan) -> pd.DataFrame:
    """Row per fixturable part: ``step`` (operator order) and its fixture, pose, sigma."""
    rows = []
    for k, f in enumerate(plan.fixtures):
        for name in plan.parts_of(k):
            h = f.held(name)
            assert h is not None
            rows.append(
                {
                    "step": k + 1,
                    "key": f.key,
                    "m": f.m,
                    "m_max": f.m_max,
                    "worst": f.to_dict(plan.parts_of(k))["worst"],
                    "part": name,
                    "config": h.config,
                    "theta": h.theta,
                    "x": h.x,
                    "y": h.y,
                    "gap_x": h.gap_x,
                    "sigma": h.sigma,
                    "metric": h.metric,
                    "pegs_moved_before": plan.moves[k].count if k else 0,
                }
            )
    cols = ["step", "key", "m", "m_max", "worst", "part", "config", "theta", "x", "y"]
    cols += ["gap_x", "sigma", "metric", "pegs_moved_before"]
    return pd.DataFrame(rows, columns=cols)


def moves_frame(plan: Plan) -> pd.DataFrame:
    """Row per peg action of the plan: step, action (insert/remove), jaw, i, j, radius."""
    rows = [
        {
            "step": mv.step,
            "to_key": mv.target.key,
            "to_m": mv.target.m,
            "action": act,
            **p.to_dict(),
        }
        for mv in plan.moves
        for act, pegs in (("remove", mv.remove), ("insert", mv.insert))
        for p in pegs
    ]
    return pd.DataFrame(
        rows, columns=["step", "to_key", "to_m", "action", "jaw", "i", "j", "radius"]
    )
