"""A job's run report: JSON (:func:`build_report`) and a readable summary (:func:`format_report`).

The report lists every part (planned, skipped, rejected or failed, with the reason
and its fixture counts), every family (shared fixtures, the changeover plan) and
the time taken.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from db.models import FamilyPlanRow, JobFamilyRow, JobPartRow, JobRow, KitRow, RunRow

SHARED_IN_REPORT = 5  # best shared fixtures listed per family (all are in the stored plan)
PART_STATUS = {"done": "planned", "skipped": "skipped", "rejected": "rejected", "failed": "failed"}


def _utc(t: datetime | None) -> datetime | None:
    return t.replace(tzinfo=UTC) if t is not None and t.tzinfo is None else t


def _finite(v: Any) -> Any:
    return v if not isinstance(v, float) or math.isfinite(v) else None


def build_report(s: Session, job: JobRow) -> dict[str, Any]:
    kit = s.get(KitRow, job.kit_id)
    parts = []
    summary = {"planned": 0, "skipped": 0, "rejected": 0, "failed": 0, "pending": 0}
    for jp in s.scalars(
        select(JobPartRow).where(JobPartRow.job_id == job.id).order_by(JobPartRow.line)
    ):
        status = PART_STATUS.get(jp.status, "pending")
        summary[status] += 1
        run = None if jp.run_id is None else s.get(RunRow, jp.run_id)
        parts.append(
            {
                "line": jp.line,
                "part_number": jp.part_number,
                "revision": jp.revision,
                "family": jp.family,
                "geometry": jp.geometry,
                "status": status,
                "reason": jp.reason,
                "revision_id": jp.revision_id,
                "run_id": jp.run_id,
                "fixtures": None if run is None else run.n_fixtures,
                "type_i": None if run is None else run.n_type_i,
                "type_ii": None if run is None else run.n_type_ii,
                "configurations": None if run is None else run.n_configurations,
                "chunks": jp.n_chunks,
                "best_f_com": jp.best_metric,
            }
        )
    families = []
    for jf in s.scalars(
        select(JobFamilyRow).where(JobFamilyRow.job_id == job.id).order_by(JobFamilyRow.family)
    ):
        entry: dict[str, Any] = {
            "family": jf.family,
            "status": jf.status,
            "note": jf.error,
            "plan_id": jf.plan_id,
        }
        row = None if jf.plan_id is None else s.get(FamilyPlanRow, jf.plan_id)
        if row is not None:
            doc = row.plan
            shared = doc.get("shared", [])
            entry.update(
                {
                    "members": row.members,
                    "metric": row.metric,
                    "shared_count": len(shared),
                    "shared": shared[:SHARED_IN_REPORT],
                    "plan": doc.get("plan"),
                    "planned_at": row.created_at.isoformat() if row.created_at else None,
                }
            )
        families.append(entry)
    created = _utc(job.created_at)
    finished = _utc(job.finished_at)
    seconds = (finished - created).total_seconds() if created and finished else None
    return {
        "job": job.id,
        "kind": job.kind,
        "backend": job.backend,
        "status": job.status,
        "drop": job.drop_dir,
        "kit": None if kit is None else kit.definition,
        "kit_source": job.kit_source,
        "summary": summary,
        "parts": parts,
        "families": families,
        "started_at": None if created is None else created.isoformat(),
        "finished_at": None if finished is None else finished.isoformat(),
        "seconds": seconds,
    }


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _fixture_id(r: dict[str, Any], key: str) -> str:
    """The short fixture id and two spaces, shown before the key (none without a kit)."""
    from ranking.ids import fixture_id

    return f"{fixture_id(r['kit'], key)}  " if r.get("kit") else ""


def format_report(r: dict[str, Any]) -> str:
    """The readable summary of a report."""
    out = []
    sm = r["summary"]
    where = r.get("drop") or "(one part)"
    out.append(f"drop {where}: job {r['job']} {r['status']}")
    if r.get("kit"):
        k = r["kit"]
        out.append(
            f"kit ({r.get('kit_source')}): {k['units']}, lx={k['lx']:g}, ly={k['ly']:g}, "
            f"radii={','.join(f'{x:g}' for x in k['radii'])}"
        )
    out.append(
        f"parts: {sm['planned']} planned, {sm['skipped']} skipped, {sm['rejected']} rejected"
        + (f", {sm['failed']} failed" if sm.get("failed") else "")
    )
    for p in r["parts"]:
        name = f"{p['part_number']} rev {p['revision']}" if p["revision"] else p["part_number"]
        if p["status"] == "skipped" and p["run_id"] is None:  # e.g. in progress elsewhere
            out.append(f"  {p['status']:8} {name}: {p['reason']}")
        elif p["status"] in ("planned", "skipped"):
            extra = "  (unchanged, not enumerated again)" if p["status"] == "skipped" else ""
            out.append(
                f"  {p['status']:8} {name}: {_fmt(p['fixtures'])} fixtures (Type I "
                f"{_fmt(p['type_i'])}, Type II {_fmt(p['type_ii'])}), "
                f"{_fmt(p['configurations'])} configurations, best F_com "
                f"{_fmt(p['best_f_com'])}{extra}"
            )
        else:
            out.append(f"  {p['status']:8} {name}: {p['reason']}")
    for f in r["families"]:
        head = f"family {f['family']}"
        if "plan" not in f or f.get("plan") is None:
            out.append(f"{head}: not planned ({f.get('note') or f['status']})")
            continue
        members = ", ".join(m["part"] for m in f.get("members", []))
        note = f"  [{f['note']}]" if f.get("note") else ""
        out.append(f"{head} ({members}){note}")
        out.append(f"  shared fixtures (hold every member): {f['shared_count']}")
        for sf in f.get("shared", [])[:3]:
            fid = _fixture_id(r, sf["key"])
            out.append(
                f"    {fid}{sf['key']}  m={sf['m']}  worst {f['metric']} {_fmt(sf['worst'])}"
            )
        plan = f["plan"]
        fx = plan.get("fixtures", [])
        out.append(f"  changeover plan: {len(fx)} fixture(s)")
        for k, pf in enumerate(fx):
            parts = ", ".join(pf.get("parts", {}))
            out.append(
                f"    {k + 1}. {_fixture_id(r, pf['key'])}{pf['key']}  m={pf['m']}  runs {parts}"
            )
        for u in plan.get("unfixturable", []):
            out.append(f"    cannot be fixtured: {u['part']}: {u['reason']}")
    if r.get("seconds") is not None:
        out.append(f"time taken: {r['seconds']:.1f} s")
    return "\n".join(out)
