"""What the commands hand a script: compact result JSON with normal permissions,
``--indent``, ``--out`` also for stored parts, ``rank --top`` with ``--json``, and a
quiet end when the reader of stdout goes away (issue 17)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fixvise.cli import main

REPO = Path(__file__).resolve().parent.parent
WEDGE = REPO / "examples" / "parts" / "wedge.json"
KIT = REPO / "examples" / "kits" / "metric-10.json"


@pytest.fixture(scope="module")
def wedge_result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wedge") / "wedge.result.json"
    assert main(["enumerate", str(WEDGE), "--kit", str(KIT), "--out", str(out)]) == 0
    return out


def test_result_json_is_compact_unless_indent_is_asked(wedge_result: Path, tmp_path: Path) -> None:
    compact = wedge_result.read_text()
    assert compact.count("\n") == 1 and ", " not in compact and '": ' not in compact
    pretty = tmp_path / "pretty.json"
    args = ["enumerate", str(WEDGE), "--kit", str(KIT), "--out", str(pretty), "--indent", "2"]
    assert main(args) == 0
    text = pretty.read_text()
    assert text.count("\n") > 100 and '\n  "counts": {' in text
    assert json.loads(text) == json.loads(compact)
    assert len(compact) < 0.8 * len(text)


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o027, 0o640)])
def test_out_file_has_the_permissions_of_the_umask(
    wedge_result: Path, tmp_path: Path, umask: int, mode: int
) -> None:
    out = tmp_path / "ranked.json"
    old = os.umask(umask)
    try:
        assert main(["rank", str(wedge_result), "--out", str(out)]) == 0
    finally:
        os.umask(old)
    assert out.stat().st_mode & 0o777 == mode


def test_out_is_written_also_when_the_part_is_already_stored(tmp_path: Path, capsys) -> None:
    db = f"sqlite:///{tmp_path / 'store.sqlite3'}"
    first, second = tmp_path / "first.json", tmp_path / "second.json"
    assert main(["db", "upgrade", "--db", db]) == 0
    base = ["enumerate", str(WEDGE), "--kit", str(KIT), "--db", db]
    assert main([*base, "--out", str(first)]) == 0
    capsys.readouterr()
    assert main([*base, "--out", str(second)]) == 0
    assert "already planned" in capsys.readouterr().err
    a, b = json.loads(first.read_text()), json.loads(second.read_text())
    assert b["counts"] == a["counts"]
    keys = sorted((c["key"], round(c["theta"], 6)) for c in a["configurations"])
    assert sorted((c["key"], round(c["theta"], 6)) for c in b["configurations"]) == keys
    # and without --out the stored result goes to stdout, as a new one would
    assert main(base) == 0
    assert json.loads(capsys.readouterr().out)["counts"] == a["counts"]


def test_rank_top_applies_to_json(wedge_result: Path, capsys) -> None:
    assert main(["rank", str(wedge_result), "--json", "--top", "3"]) == 0
    top3 = json.loads(capsys.readouterr().out)
    assert [c["rank"] for c in top3["configurations"]] == [1, 2, 3]
    assert main(["rank", str(wedge_result), "--json"]) == 0
    everything = json.loads(capsys.readouterr().out)
    assert len(everything["configurations"]) == everything["counts"]["configurations"] > 3
    assert everything["configurations"][:3] == top3["configurations"]


def test_rank_json_into_a_closed_pipe_ends_quietly(wedge_result: Path) -> None:
    # ``fixvise rank R --json | head -c 100``: the reader leaves long before the end
    proc = subprocess.Popen(
        [sys.executable, "-m", "fixvise.cli", "rank", str(wedge_result), "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    assert proc.stdout.read(100).startswith(b'{"part":')
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait()
    assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_db_fixtures_shows_ids_degrees_units_and_metrics_sorted_by_quality(
    tmp_path: Path, capsys
) -> None:
    from ranking.ids import fixture_id

    db = f"sqlite:///{tmp_path / 'store.sqlite3'}"
    assert main(["db", "upgrade", "--db", db]) == 0
    assert main(["enumerate", str(WEDGE), "--kit", str(KIT), "--db", db]) == 0
    ranked_file = tmp_path / "ranked.json"
    args = ["rank", "--db", db, "--part", "wedge", "--kit", str(KIT), "--out", str(ranked_file)]
    assert main(args) == 0
    ranked = json.loads(ranked_file.read_text())
    best = ranked["configurations"][0]
    capsys.readouterr()
    assert main(["db", "fixtures", "wedge", "--db", db, "--sort", "com", "--limit", "2"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert "(revision #" in lines[0]  # stored without a manifest: the store's id
    assert "theta [deg]" in lines[1] and "x [mm]" in lines[1] and "F_com" in lines[1]
    kit = json.loads(KIT.read_text())
    assert lines[2].split() == [
        "I" if best["type"] == "I" else "II",
        fixture_id(kit, best["key"]),
        best["key"],
    ]
    assert f"{best['metrics']['com']['value']:.6g}" in lines[3]
    assert sum(1 for line in lines if line.startswith((" I", "II"))) == 2
    assert main(["db", "fixtures", "wedge", "--db", db, "--sort", "com", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    first = doc["fixtures"][0]
    assert first["key"] == best["key"] and first["id"] == fixture_id(kit, best["key"])
    values = [v["F_com"] for v in first["metrics"].values()]
    assert min(values) == pytest.approx(best["metrics"]["com"]["value"])
    # --sort key keeps paging; --after does not go with a quality order
    assert main(["db", "fixtures", "wedge", "--db", db, "--sort", "ball", "--after", "L"]) == 2


def test_show_draws_a_result_json_as_it_is(wedge_result: Path, tmp_path: Path, capsys) -> None:
    result = json.loads(wedge_result.read_text())
    keys = sorted({c["key"] for c in result["configurations"]})
    kept, dropped = keys[0], keys[1]
    result["configurations"] = [c for c in result["configurations"] if c["key"] == kept]
    small = tmp_path / "one-key.result.json"
    small.write_text(json.dumps(result))
    svg = tmp_path / "p.svg"
    assert main(["show", str(small), "--out", str(svg)]) == 0
    assert svg.read_text().startswith("<svg") or "<svg" in svg.read_text()[:200]
    assert kept in capsys.readouterr().err
    # a key of the part that the result file does not hold: the file was used, not the part
    assert main(["show", str(small), "--key", dropped, "--out", str(svg)]) == 2
    assert "no configuration with this key" in capsys.readouterr().err


def test_show_a_stored_part_without_naming_its_only_kit(tmp_path: Path, capsys) -> None:
    db = f"sqlite:///{tmp_path / 'store.sqlite3'}"
    assert main(["db", "upgrade", "--db", db]) == 0
    assert main(["enumerate", str(WEDGE), "--kit", str(KIT), "--db", db]) == 0
    png = tmp_path / "w.png"
    assert main(["show", "--db", db, "--part", "wedge", "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wedge: F-" in capsys.readouterr().err


def test_plan_report_names_fixtures_by_their_short_id() -> None:
    from jobs.report import format_report

    kit = json.loads(KIT.read_text())
    key = "L:0,0,2500000;0,1,2500000|R:0,0,2500000;0,1,2500000"
    report = {
        "drop": "d",
        "job": "j",
        "status": "done",
        "kit": kit,
        "kit_source": "kit.json",
        "summary": {"planned": 1, "skipped": 0, "rejected": 0},
        "parts": [],
        "families": [
            {
                "family": "F",
                "members": [{"part": "a"}],
                "shared_count": 1,
                "metric": "com",
                "shared": [{"key": key, "m": 0, "worst": 1.5}],
                "plan": {"fixtures": [{"key": key, "m": 0, "parts": {"a": {}}}]},
            }
        ],
    }
    fid = fixture_id_of(kit, key)
    text = format_report(report)
    assert f"    {fid}  {key}  m=0  worst com 1.5" in text
    assert f"    1. {fid}  {key}  m=0  runs a" in text


def fixture_id_of(kit: dict, key: str) -> str:
    from ranking.ids import fixture_id

    return fixture_id(kit, key)
