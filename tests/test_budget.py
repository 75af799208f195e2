"""Bounded work (issue 15, item 2): the work estimate, its limit, and kit size limits,
at every entry point (library, CLI, HTTP, jobs)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import pytest
from conftest_api import WRITE, example_part
from fastapi.testclient import TestClient

from db.migrate import upgrade
from enumerator.budget import (
    check_work,
    estimate_part,
    holes_in_disk,
    kit_floor,
)
from enumerator.fast import ItemStats, enumerate_fast
from enumerator.model import MAX_PLATE_HOLES, MAX_RADII, parse_kit
from enumerator.plan import enumerate_part
from fixvise.cli import main
from fixvise.errors import InputError, WorkLimitError
from fixvise.settings import DEFAULT_MAX_WORK, load_settings
from jobs.drop import load_drop, load_part

pytest_plugins = ["conftest_db", "conftest_api"]

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"
DEMO = EXAMPLES / "drop-demo"
TINY = {"lx": 1e-6, "ly": 1e-6, "radii": [2.5]}  # the exploding kit
MANY_RADII = {"lx": 10, "ly": 10, "radii": [round(0.01 * (k + 1), 2) for k in range(2000)]}
HUGE_PLATES = {"lx": 10, "ly": 10, "radii": [2.5], "nx": 100_000, "ny": 100_000}
SIXTY_RADII = {"lx": 10, "ly": 10, "radii": [round(0.5 + 0.01 * k, 2) for k in range(60)]}


def _kit(name: str) -> Any:
    return parse_kit(json.loads((EXAMPLES / "kits" / name).read_text()))


# ----------------------------------------------------------------- the estimate


def test_holes_in_disk_counts_exactly() -> None:
    for lx, ly, r in ((10, 10, 25), (8, 12.5, 49.9), (0.5, 0.5, 3.1), (10, 10, 9.99)):
        brute = sum(
            1 for i in range(-200, 201) for j in range(-200, 201) if math.hypot(i * lx, j * ly) <= r
        )
        assert holes_in_disk(lx, ly, r) == brute


@pytest.mark.parametrize("kit_name", ["metric-10.json", "metric-8-bounded.json"])
@pytest.mark.parametrize("part_name", ["wedge", "lbracket", "plate-with-hole"])
def test_estimate_bounds_the_candidates_the_enumerator_solves(
    kit_name: str, part_name: str
) -> None:
    kit = _kit(kit_name)
    part = example_part(part_name).in_units(kit.units)
    stats = ItemStats()
    for _ in enumerate_fast(part, kit, stats):
        pass
    est = estimate_part(part, kit)
    assert 0 < stats.candidates <= est.total <= DEFAULT_MAX_WORK
    assert kit_floor(kit).total <= est.total


def test_tiny_spacing_is_refused_naming_the_field_and_the_way_out() -> None:
    kit = parse_kit(TINY)
    part = example_part("wedge")
    est = estimate_part(part, kit)
    with pytest.raises(WorkLimitError) as err:
        check_work(est, kit, DEFAULT_MAX_WORK, "part 'wedge'")
    msg = str(err.value)
    assert "part 'wedge'" in msg and "kit field 'lx'" in msg
    assert f"{est.total:.3g}" in msg and "--max-work" in msg and "FIXVISE_MAX_WORK=" in msg
    # the same kit is refused for every part: its floor is already above the limit
    with pytest.raises(WorkLimitError, match="kit field 'lx'"):
        check_work(kit_floor(kit), kit, DEFAULT_MAX_WORK, "kit")
    # the library entry point refuses before it enumerates (no MemoryError)
    with pytest.raises(WorkLimitError):
        enumerate_part(part, kit)


def test_many_radii_are_refused_naming_radii() -> None:
    kit = parse_kit(SIXTY_RADII)
    with pytest.raises(WorkLimitError, match="kit field 'radii': 60 radii on 4 accessible edges"):
        check_work(estimate_part(example_part("wedge"), kit), kit, DEFAULT_MAX_WORK, "x")


def test_kit_size_limits() -> None:
    with pytest.raises(InputError, match=f"radii has 2000 entries; a kit has at most {MAX_RADII}"):
        parse_kit(MANY_RADII)
    with pytest.raises(InputError, match=f"nx = 100000 holes; .* at most {MAX_PLATE_HOLES}"):
        parse_kit(HUGE_PLATES)
    parse_kit({**HUGE_PLATES, "nx": MAX_PLATE_HOLES, "ny": MAX_PLATE_HOLES})


def test_the_limit_is_a_setting() -> None:
    assert load_settings({}).limits.max_work == DEFAULT_MAX_WORK
    assert load_settings({"FIXVISE_MAX_WORK": "2.5e9"}).limits.max_work == 2.5e9
    for bad in ("lots", "-1", "inf", "0"):
        with pytest.raises(InputError, match="FIXVISE_MAX_WORK"):
            load_settings({"FIXVISE_MAX_WORK": bad})


# ----------------------------------------------------------------- the CLI


def _write(tmp_path: Path, name: str, data: Any) -> str:
    p = tmp_path / name
    p.write_text(json.dumps(data))
    return str(p)


def test_cli_enumerate_refuses_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    wedge = str(EXAMPLES / "parts" / "wedge.json")
    out = tmp_path / "r.json"
    for kit, field in ((TINY, "kit field 'lx'"), (MANY_RADII, "radii has 2000 entries")):
        kit_path = _write(tmp_path, "kit.json", kit)
        assert main(["enumerate", wedge, "--kit", kit_path, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("fixvise: error: ") and field in err
        assert not out.exists()
    # the environment's limit applies, and --max-work overrides it
    kit10 = str(EXAMPLES / "kits" / "metric-10.json")
    monkeypatch.setenv("FIXVISE_MAX_WORK", "1000")
    assert main(["enumerate", wedge, "--kit", kit10, "--out", str(out)]) == 2
    assert "above the limit of 1e+03" in capsys.readouterr().err
    assert main(["enumerate", wedge, "--kit", kit10, "--out", str(out), "--max-work", "1e12"]) == 0
    assert out.exists()
    assert main(["enumerate", wedge, "--kit", kit10, "--max-work", "many"]) == 2
    assert "--max-work='many'" in capsys.readouterr().err


def test_cli_plan_rejects_the_part_over_the_limit_and_plans_the_rest(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    drop = tmp_path / "drop"
    shutil.copytree(DEMO, drop)
    d = load_drop(drop)
    good = [e for e in d.entries if e.error is None]
    work = {}
    for e in good:
        try:
            work[e.part_number] = estimate_part(load_part(e), d.kit).total
        except InputError:
            pass  # a part the drop rejects anyway
    limit = min(work.values())  # every part but the smallest is over it
    over = sorted(n for n, w in work.items() if w > limit)
    assert over and len(over) < len(work)
    url = f"sqlite:///{tmp_path / 'plan.sqlite3'}"
    upgrade(url)
    args = ["plan", str(drop), "--db", url, "--json", "--workers", "1", "--max-work", str(limit)]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    by = {p["part_number"]: p for p in report["parts"]}
    for name in over:
        assert by[name]["status"] == "rejected"
        assert "too much enumeration work" in by[name]["reason"]
    for name in set(work) - set(over):
        assert by[name]["status"] == "planned", by[name]
    # a kit that no part fits refuses the whole drop, before a job is stored
    (drop / "kit.json").write_text(json.dumps(TINY))
    assert main(["plan", str(drop), "--db", url]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "kit (kit.json): too much enumeration work" in err


# ----------------------------------------------------------------- HTTP


@pytest.fixture
def client(sqlite_api_url: str, make_client: Any) -> TestClient:
    c: TestClient = make_client(sqlite_api_url)
    return c


@pytest.mark.parametrize(
    ("kit", "reason"),
    [
        (TINY, "kit: too much enumeration work"),
        (MANY_RADII, "radii has 2000 entries"),
        (HUGE_PLATES, "nx = 100000 holes"),
    ],
)
def test_api_refuses_exploding_kits(client: TestClient, kit: Any, reason: str) -> None:
    before = client.get("/api/kits").json()["kits"]
    r = client.post("/api/kits", json=kit, headers=WRITE)
    assert r.status_code == 422, r.text
    assert reason in r.json()["detail"]
    assert client.get("/api/kits").json()["kits"] == before
    r = client.post("/api/plan/part", json={"part": "wedge", "kit": kit}, headers=WRITE)
    assert r.status_code == 422 and reason.removeprefix("kit: ") in r.json()["detail"]


def test_api_limit_is_the_servers_setting(sqlite_api_url: str, make_client: Any) -> None:
    client: TestClient = make_client(sqlite_api_url, max_work=1000.0)
    kit = _kit("metric-10.json").to_dict()
    r = client.post("/api/plan/part", json={"part": "wedge", "kit": kit}, headers=WRITE)
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert "part 'wedge': too much enumeration work" in detail
    assert "FIXVISE_MAX_WORK=" in detail and "--max-work" not in detail
    r = client.post("/api/plan/family", json={"family": "trio", "kit": kit}, headers=WRITE)
    assert r.status_code == 422 and "too much enumeration work" in r.json()["detail"]


def test_diameter_of_a_fine_part_needs_bounded_memory() -> None:
    """D is the largest vertex distance; it is found without all pairs at once (a part
    of 3000 vertices took 144 MB for D alone; the pairs now go in blocks)."""
    import tracemalloc

    import numpy as np

    from enumerator.model import build_part

    t = np.linspace(0, 2 * np.pi, 3000, endpoint=False)
    part = build_part("disc", "mm", np.c_[50 * np.cos(t), 50 * np.sin(t)])
    tracemalloc.start()
    try:
        d = part.diameter
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert d == pytest.approx(100.0, rel=1e-12)
    assert peak < 64e6


def test_max_work_help_states_the_default() -> None:
    from fixvise.commands.enumerate_cmd import MAX_WORK_HELP

    assert f"$FIXVISE_MAX_WORK or {DEFAULT_MAX_WORK:g})" in MAX_WORK_HELP


def _inch_plate() -> Any:
    from enumerator.model import parse_part

    outer = [[0, 0], [1.6, 0], [1.6, 0.9], [0.7, 1.2], [0, 0.8]]
    return parse_part({"name": "inch-plate", "units": "in", "outer": outer})


def test_notices_announce_a_large_enumeration_and_a_unit_conversion() -> None:
    from enumerator.budget import NOTICE_WORK, estimate_part, notices

    part = _inch_plate()
    fine_mm = parse_kit({"units": "mm", "lx": 0.5, "ly": 0.5, "radii": [0.2]})
    est = estimate_part(part, fine_mm)
    assert est.total > NOTICE_WORK
    lines = notices(part, fine_mm, est, 1e14)
    assert len(lines) == 2
    assert "a large enumeration: up to" in lines[0] and "the limit is 1e+14" in lines[0]
    assert (
        "is in in and the kit in mm" in lines[1]
        and "= 93.3 hole spacings (read as mm it would span 3.67)" in lines[1]
    )
    # the same part on an inch kit of the same lattice: large, but no conversion to flag
    fine_in = parse_kit({"units": "in", "lx": 0.02, "ly": 0.02, "radii": [0.008]})
    lines = notices(part, fine_in, estimate_part(part, fine_in), 1e14)
    assert len(lines) == 1 and "a large enumeration" in lines[0]
    # an ordinary enumeration says nothing
    kit10 = parse_kit({"units": "mm", "lx": 10, "ly": 10, "radii": [2.5]})
    assert notices(part, kit10, estimate_part(part, kit10), 1e14) == []


def test_cli_enumerate_prints_the_notices_before_enumerating(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import enumerator.budget as budget

    monkeypatch.setattr(budget, "NOTICE_WORK", 0.0)  # the example is small: announce anyway
    part = _write(
        tmp_path, "p.json", {"name": "clip", "units": "in", "outer": [[0, 0], [1, 0], [0.5, 0.8]]}
    )
    kit = _write(tmp_path, "k.json", {"units": "mm", "lx": 6, "ly": 6, "radii": [1.5]})
    assert main(["enumerate", part, "--kit", kit, "--out", str(tmp_path / "r.json")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("part 'clip': a large enumeration: up to")
    assert err[1].startswith("warning: part 'clip' is in in and the kit in mm")
