"""``fixvise family`` on two small real parts with the metric-10 kit (fast enumerator, the default).

The two parts are enumerated once per session (about 10-15 s each on a quiet machine);
one more run enumerates a raw part through the command line itself.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from enumerator.layout import parse_key
from enumerator.plan import enumerate_part
from fixvise.cli import main
from fixvise.io import write_json_atomic
from fixvise.members import family_from_results
from formats.jsonfile import load_kit, load_part
from formats.spec8 import build_result

ROOT = Path(__file__).resolve().parents[1]
KIT = ROOT / "examples" / "kits" / "metric-10.json"
PARTS = [ROOT / "examples" / "parts" / f"{n}.json" for n in ("wedge", "plate-with-hole")]


@pytest.fixture(scope="session")
def result_files(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    kit = load_kit(KIT)
    out = []
    d = tmp_path_factory.mktemp("family")
    for path in PARTS:
        part = load_part(path)
        res = build_result(part, kit, enumerate_part(part, kit, "fast"))
        target = d / f"{path.stem}.result.json"
        write_json_atomic(target, res)
        out.append(target)
    return out


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["family", *argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def check_entry(entry: dict[str, Any], names: set[str]) -> None:
    assert set(entry) == {"key", "m", "worst", "parts"}
    layout = parse_key(entry["key"])
    lx, sigma_min = 10.0, 10.0
    assert set(entry["parts"]) <= names
    worst = -math.inf
    for held in entry["parts"].values():
        assert set(held) == {"theta", "x", "y", "gap_x", "sigma", "metric"}
        # sigma = V7 gap - m lx, the gap from the key-frame pegs
        gap = held["gap_x"] + lx * min(p.i for p in layout.right)
        gap -= lx * max(p.i for p in layout.left)
        assert held["sigma"] == pytest.approx(gap - entry["m"] * lx, abs=1e-9)
        assert held["sigma"] >= sigma_min - 1e-6
        worst = max(worst, held["metric"])
    assert entry["worst"] == pytest.approx(worst)


def test_family_json_on_results(
    result_files: list[Path], capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(capsys, "plan", "--kit", str(KIT), *map(str, result_files), "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == {"shared", "plan"}
    assert set(doc["plan"]) == {"fixtures", "moves", "unfixturable"}
    names = {"wedge", "plate-with-hole"}
    for entry in doc["shared"]:
        check_entry(entry, names)
        assert set(entry["parts"]) == names
    worsts = [e["worst"] for e in doc["shared"]]
    assert worsts == sorted(worsts)
    plan = doc["plan"]
    assert plan["unfixturable"] == []
    seen: list[str] = []
    for entry in plan["fixtures"]:
        check_entry(entry, names)
        seen += list(entry["parts"])
    assert sorted(seen) == sorted(names)  # every part runs on exactly one fixture
    if doc["shared"]:
        assert len(plan["fixtures"]) == 1
        assert plan["fixtures"][0]["worst"] == pytest.approx(doc["shared"][0]["worst"])
    assert len(plan["moves"]) == len(plan["fixtures"])
    assert "proven" in err
    # the Python API gives the same answers
    results = [json.loads(p.read_text()) for p in result_files]
    fam = family_from_results(results)
    frame = fam.shared_frame()
    assert len(frame) == 2 * len(doc["shared"])
    assert fam.to_json() == doc


def test_family_text_tables(result_files: list[Path], capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "shared", "--kit", str(KIT), *map(str, result_files), "--top", "3")
    assert code == 0
    assert "hold all 2" in out and "F_com" in out
    code, out, _ = run(
        capsys, "plan", "--kit", str(KIT), *map(str, result_files), "--metric", "ball"
    )
    assert code == 0
    assert "plan for 2 part(s), metric F_ball" in out and "operator moves:" in out
    assert "1. set up to" in out


def test_family_enumerates_raw_parts(
    result_files: list[Path], capsys: pytest.CaptureFixture[str]
) -> None:
    """A part file is enumerated by the command; the answer equals the cached result's."""
    args = ["plan", "--kit", str(KIT), "--json"]
    code, out_raw, err = run(capsys, *args, str(PARTS[0]), str(result_files[1]))
    assert code == 0, err
    assert "wedge:" in err  # the enumeration report
    code, out_cached, _ = run(capsys, *args, *map(str, result_files))
    assert json.loads(out_raw) == json.loads(out_cached)


def test_family_bad_input(
    result_files: list[Path], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, _, err = run(capsys, "shared", "--kit", str(tmp_path / "nokit.json"), str(PARTS[0]))
    assert code == 2 and "does not exist" in err
    code, _, err = run(
        capsys, "plan", "--kit", str(KIT), str(result_files[0]), str(result_files[0])
    )
    assert code == 2 and "distinct" in err
    code, _, err = run(capsys, "plan", "--kit", str(KIT), str(PARTS[0]), "--task", str(KIT))
    assert code == 2 and "--metric is not task" in err
    code, _, err = run(capsys, "plan", "--kit", str(KIT), str(PARTS[0]), "--metric", "task")
    assert code == 2 and "needs --task" in err
    other = tmp_path / "kit12.json"
    other.write_text(json.dumps({"units": "mm", "lx": 12.0, "ly": 12.0, "radii": [2.5]}))
    code, _, err = run(capsys, "plan", "--kit", str(other), str(result_files[0]))
    assert code == 2 and "another kit" in err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"name": "bad", "outer": [[0, 0], [1, 1], [2, 2]]}))
    code, _, err = run(capsys, "plan", "--kit", str(KIT), str(bad), str(result_files[0]))
    assert code == 2 and "bad" in err
