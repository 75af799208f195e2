"""PLM drops and the local runner (issue 7): manifest checks, kits, reports, skips."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from sqlalchemy import func, select

import fixvise.progress
from db.migrate import upgrade
from db.models import JobChunkRow, JobPartRow, RunRow
from db.store import open_store
from enumerator.plan import enumerate_part
from enumerator.result import counts
from fixvise.cli import main
from fixvise.errors import InputError
from fixvise.settings import load_settings
from formats.manifest import read_manifest
from jobs.demo import write_demo_drop
from jobs.drop import load_drop, load_part
from jobs.submit import job_status, submit_drop

REPO = Path(__file__).resolve().parent.parent
DEMO = REPO / "examples" / "drop-demo"
HEADER = "part_number,revision,family,geometry,units,accessible_edges\n"


def _drop(tmp_path: Path, manifest: str, kit: bool = True) -> Path:
    d = tmp_path / "drop"
    d.mkdir(exist_ok=True)
    (d / "manifest.csv").write_text(manifest)
    if kit:
        (d / "kit.json").write_text('{"units": "mm", "lx": 10, "ly": 10, "radii": [2.5]}')
    return d


def test_missing_and_unknown_columns_reject_the_drop(tmp_path: Path) -> None:
    d = _drop(tmp_path, "part_number,family,geometry,colour\nA,F,a.dxf,red\n")
    with pytest.raises(InputError, match=r"line 1: missing column\(s\) revision; unknown .*colour"):
        read_manifest(d)


def test_row_errors_carry_line_numbers(tmp_path: Path) -> None:
    d = _drop(
        tmp_path,
        HEADER
        + "A,1,F,a.dxf,mm,\n"
        + "B,1,F,b.dxf,cm,\n"  # line 3: bad unit
        + "A,1,F,c.dxf,mm,\n"  # line 4: duplicate of line 2
        + "C,1,F,../outside.dxf,mm,\n"  # line 5: outside the drop
        + "D,1,F,d.dxf,mm,0;x\n"  # line 6: bad edge list
        + "E,,F,e.dxf,mm,\n",  # line 7: no revision
    )
    drop = load_drop(d)
    errors = {e.line: e.error for e in drop.entries}
    assert errors[2] is not None and "also line 4" in errors[2]
    assert "line 3: units 'cm'" in (errors[3] or "")
    assert "line 4: part A revision 1 is listed more than once (also line 2)" == errors[4]
    assert "line 5" in (errors[5] or "") and "outside the drop folder" in (errors[5] or "")
    assert "line 6: accessible_edges '0;x'" in (errors[6] or "")
    assert "line 7: empty revision" == errors[7]


def test_missing_geometry_file_rejects_that_part(tmp_path: Path) -> None:
    d = _drop(tmp_path, HEADER + "A,1,F,a.dxf,mm,\n")
    (entry,) = load_drop(d).entries
    with pytest.raises(InputError, match=r"line 2: a.dxf: file does not exist"):
        load_part(entry)


def test_kit_choice(tmp_path: Path) -> None:
    d = _drop(tmp_path, HEADER, kit=False)
    with pytest.raises(InputError, match="has no kit"):
        load_drop(d)
    other = tmp_path / "k.json"
    other.write_text('{"units": "in", "lx": 0.5, "ly": 0.5, "radii": [0.125]}')
    assert load_drop(d, default_kit=other).kit.units == "in"
    (d / "kit.json").write_text('{"units": "mm", "lx": 10, "ly": 10, "radii": [2.5]}')
    assert load_drop(d, default_kit=other).kit.units == "mm"  # kit.json beats FIXVISE_KIT
    assert load_drop(d, other, default_kit=None).kit.units == "in"  # --kit beats kit.json


def test_cli_rejects_a_drop_without_kit_with_status_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("FIXVISE_KIT", raising=False)
    d = _drop(tmp_path, HEADER + "A,1,F,a.dxf,mm,\n", kit=False)
    url = f"sqlite:///{tmp_path / 's.sqlite3'}"
    upgrade(url)
    assert main(["plan", str(d), "--db", url]) == 2
    assert "has no kit" in capsys.readouterr().err


def test_settings_from_the_environment() -> None:
    s = load_settings(
        {
            "FIXVISE_DATABASE_URL": "sqlite:///x.db",
            "FIXVISE_CHORD_TOL": "0.01",
            "FIXVISE_PROFILE_LAYER": "OUTLINE",
            "FIXVISE_CHUNK_ITEMS": "3",
        }
    )
    assert (
        s.store.database_url,
        s.jobs.chord_tol_mm,
        s.jobs.profile_layer,
        s.jobs.chunk_items,
    ) == (
        "sqlite:///x.db",
        0.01,
        "OUTLINE",
        3,
    )
    with pytest.raises(InputError, match="FIXVISE_CHORD_TOL"):
        load_settings({"FIXVISE_CHORD_TOL": "-1"})


def test_shipped_demo_drop_is_current(tmp_path: Path) -> None:
    """examples/drop-demo is what jobs.demo writes (regenerate with python -m jobs.demo)."""
    fresh = write_demo_drop(tmp_path / "demo")
    assert sorted(p.name for p in DEMO.iterdir()) == sorted(p.name for p in fresh.iterdir())
    for name in ("manifest.csv", "kit.json", "DEMO-130_A.json"):
        assert (DEMO / name).read_text() == (fresh / name).read_text()


def _runs(url: str) -> int:
    with open_store(url) as store, store.session() as s:
        return int(s.scalar(select(func.count()).select_from(RunRow)) or 0)


def test_demo_drop_local_runner_end_to_end(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """README's command on the embedded default store: plans the good parts, reports the
    bad one, skips unchanged revisions the second time, re-plans a changed family."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.delenv("FIXVISE_DATABASE_URL", raising=False)
    monkeypatch.setattr(fixvise.progress, "HEARTBEAT_SECONDS", 0.0)  # a line per poll
    drop = tmp_path / "drop-demo"
    shutil.copytree(DEMO, drop)
    assert main(["plan", str(drop), "--json", "--workers", "2"]) == 0
    cap = capsys.readouterr()
    r1 = json.loads(cap.out)
    assert r1["summary"] == {"planned": 4, "skipped": 0, "rejected": 1, "failed": 0, "pending": 0}
    by = {p["part_number"]: p for p in r1["parts"]}
    assert by["DEMO-900"]["status"] == "rejected"
    assert "DEMO-900_A.dxf: profile on layer PROFILE is not closed" in by["DEMO-900"]["reason"]
    settings = load_settings()
    assert settings.store.database_url.startswith("sqlite:///" + str(tmp_path / "data"))
    # heartbeat lines in the log, and the first run says which database it wrote to
    assert re.search(r"^plan: \d+%, ", cap.err, re.M), cap.err
    assert re.search(r"^plan: 100%", cap.err, re.M), cap.err
    assert "/100 %" not in cap.err  # the percentage is said once
    assert f"job {r1['job']} stored in {settings.store.database_url}" in cap.err
    # the stored counts are the enumerator's
    d = load_drop(drop)
    for e in d.entries[:2]:
        want = counts(enumerate_part(load_part(e), d.kit))
        got = by[e.part_number]
        assert (got["fixtures"], got["configurations"]) == (
            want["fixtures"],
            want["configurations"],
        )
    (fam,) = r1["families"]
    assert fam["family"] == "DEMO" and fam["plan"]["fixtures"] and fam["shared_count"] >= 1
    runs = _runs(settings.store.database_url)
    assert runs == 4
    # the store's tables name the manifest's revision, not a database id
    assert main(["db", "fixtures", "DEMO-100", "--limit", "1"]) == 0
    assert "(revision A)" in capsys.readouterr().out.splitlines()[0]

    # the same drop again: nothing is enumerated, the family plan is reused
    job2 = submit_drop(None, drop, wait=True, workers=1)
    r2 = job_status(None, job2)["report"]
    assert r2["summary"]["planned"] == 0 and r2["summary"]["skipped"] == 4
    assert _runs(settings.store.database_url) == runs
    with open_store(settings.store.database_url) as store, store.session() as s:
        n_chunks = s.scalar(
            select(func.count())
            .select_from(JobChunkRow)
            .join(JobPartRow, JobPartRow.id == JobChunkRow.job_part_id)
            .where(JobPartRow.job_id == job2)
        )
    assert n_chunks == 0
    assert r2["families"][0]["plan_id"] == fam["plan_id"]

    # a changed member: only it is enumerated, and the family is planned again
    part = json.loads((drop / "DEMO-130_A.json").read_text())
    part["outer"][2] = [37, 13]
    (drop / "DEMO-130_A.json").write_text(json.dumps(part))
    assert main(["plan", str(drop), "--workers", "2"]) == 0
    text = capsys.readouterr().out
    assert "parts: 1 planned, 3 skipped, 1 rejected" in text
    assert "changeover plan" in text and "unchanged: no member changed" not in text
    assert _runs(settings.store.database_url) == runs + 1


def test_shared_plm_drop_with_bad_open_part(shared_examples: Path, tmp_path: Path) -> None:
    drop = shared_examples / "plm-drop-2026-12-01"
    if not drop.is_dir():
        pytest.skip(f"{drop} does not exist")
    url = f"sqlite:///{tmp_path / 's.sqlite3'}"
    upgrade(url)
    job = submit_drop(url, drop, wait=True, workers=2)
    st = job_status(url, job)
    assert st["status"] == "done" and st["progress"] == 1.0
    r = st["report"]
    by = {p["part_number"]: p for p in r["parts"]}
    assert by["BAD-OPEN"]["status"] == "rejected"
    assert "profile on layer PROFILE is not closed" in by["BAD-OPEN"]["reason"]
    assert all(
        by[n]["status"] == "planned" and by[n]["fixtures"] > 0 for n in by if n != "BAD-OPEN"
    )
    assert r["families"][0]["family"] == "BRACKETS" and r["families"][0]["plan"]["fixtures"]


def test_family_members_read_straight_from_the_store_match_their_results(
    tmp_path: Path,
) -> None:
    """plan_family's one-query member arrays equal those of the stored results' files."""
    from dataclasses import replace

    import numpy as np

    from db.models import FamilyRow, PartRevisionRow
    from db.queries import current_revision_id, metric_values
    from db.reads import STORED_METRICS, members_configs, stored_result
    from db.reads import family_members as _members
    from db.store import find_completed_run, register_part_revision
    from enumerator.model import parse_part
    from fixvise.members import member_of_result

    url = f"sqlite:///{tmp_path / 'f.sqlite3'}"
    upgrade(url)
    submit_drop(url, write_demo_drop(tmp_path / "demo"), wait=True, workers=1)
    with open_store(url) as store, store.session() as s:
        fam_id = s.scalar(select(FamilyRow.id).where(FamilyRow.name == "DEMO"))
        kit_id = s.scalar(select(RunRow.kit_id).limit(1))
        assert fam_id is not None and kit_id is not None
        members = [
            (n, r) for n, r, run in _members(s, fam_id, kit_id) if run is not None and r is not None
        ]
        assert len(members) >= 3
        for metric in ("com", "ball"):
            for _name, rev in members:
                assert rev is not None
                fast = members_configs(s, [rev], kit_id, metric)[0]
                st = stored_result(s, rev, kit_id)
                res, ids = st.to_spec(ids=True), st.configs.ids.tolist()
                name = STORED_METRICS[metric]
                stored = metric_values(s, ids, [name])
                for cfg, cid in zip(res["configurations"], ids, strict=True):
                    cfg["metrics"] = {metric: {"value": stored[cid][name]}}
                slow = member_of_result(res, metric)
                assert fast is not None and len(fast) == len(slow) > 0
                assert (fast.name, fast.key, fast.eps, fast.kit) == (
                    slow.name,
                    slow.key,
                    slow.eps,
                    slow.kit,
                )
                for f in ("theta", "x", "y", "gap_x", "gap", "metric", "ids"):
                    np.testing.assert_array_equal(getattr(fast, f), getattr(slow, f), f)
        # an unknown metric is not stored: the caller falls back to the results
        first = members[0][1]
        assert first is not None and members_configs(s, [first], kit_id, "task") == [None]
        # the batch loader keeps the order asked for, repeats included
        revs = [r for _n, r in members]
        both = members_configs(s, [*revs, revs[0]], kit_id, "com")
        assert [pc.name for pc in both if pc is not None] == [n for n, _r in members] + [
            members[0][0]
        ]

    # family_members (one query for the family) agrees with the per-part lookups, also
    # once a member has a newer revision that is not planned yet
    with open_store(url) as store, store.unit_of_work() as s:
        rev = s.get(PartRevisionRow, members[0][1])
        assert rev is not None
        newer = parse_part(dict(rev.geometry), where="test").scaled(1.01, "mm")
        register_part_revision(s, replace(newer, name=rev.part.name))
    with open_store(url) as store, store.session() as s:
        got = _members(s, fam_id, kit_id)
        want = []
        for n, _r, _run in got:
            cur = current_revision_id(s, n)
            done = None if cur is None else find_completed_run(s, cur, kit_id)
            want.append((n, cur, None if done is None else done.id))
        assert got == want
        assert got[0][1] != members[0][1] and got[0][2] is None
        assert all(run is not None for _n, _r, run in got[1:])


def test_stored_contacts_equal_the_contacts_of_the_stored_result(tmp_path: Path) -> None:
    """rank_part's contacts from the store's columns are those of the SPEC-8 result."""
    import numpy as np

    from db.reads import stored_contacts, stored_result
    from ranking.contacts import contacts_from_result

    url = f"sqlite:///{tmp_path / 'c.sqlite3'}"
    upgrade(url)
    submit_drop(url, write_demo_drop(tmp_path / "demo"), wait=True, workers=1)
    with open_store(url) as store, store.session() as s:
        pairs = s.execute(select(RunRow.part_revision_id, RunRow.kit_id)).all()
        assert len(pairs) >= 3
        for rev, kit_id in pairs:
            fast, ids = stored_contacts(s, rev, kit_id)
            st = stored_result(s, rev, kit_id)
            result, slow_ids = st.to_spec(), st.configs.ids.tolist()
            slow, _ = contacts_from_result(result)
            assert sorted(ids) == sorted(slow_ids) and ids == sorted(ids) and len(ids) > 0
            at = np.argsort(slow_ids)
            np.testing.assert_array_equal(fast.points, slow.points[at])
            np.testing.assert_array_equal(fast.normals, slow.normals[at])
            np.testing.assert_array_equal(fast.o, slow.o)
            assert fast.rho == slow.rho
