"""``fixvise enumerate``: output, counts, bad input (exit 2, one line, nothing written)."""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from enumerator import reference
from enumerator.model import parse_kit, parse_part
from enumerator.result import collect, revalidate
from fixvise.cli import EXIT_BAD_INPUT, build_parser, main
from formats.spec8 import build_result, from_spec

TRI = {"name": "tri", "outer": [[0, 0], [30, 0], [12, 22]]}
KIT = {"lx": 13, "ly": 11, "radii": [2.5]}


def write(path: Path, data) -> Path:
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return path


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path]:
    return write(tmp_path / "tri.json", TRI), write(tmp_path / "kit.json", KIT)


def test_writes_result_to_out_and_counts_to_stderr(files, tmp_path: Path, capsys) -> None:
    part_f, kit_f = files
    out = tmp_path / "tri.result.json"
    args = ["enumerate", str(part_f), "--kit", str(kit_f), "--method", "reference"]
    assert main([*args, "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert cap.out == ""
    result = json.loads(out.read_text())
    c = result["counts"]
    assert c["configurations"] == len(result["configurations"]) > 0
    assert (
        f"tri: {c['fixtures']} fixtures (Type I {c['type_i']}, Type II {c['type_ii']}), "
        f"{c['configurations']} configurations" in cap.err
    )
    # the same as the library's reference result
    part, kit = parse_part(TRI), parse_kit(KIT)
    lib = build_result(part, kit, collect(part, kit, reference.enumerate_reference(part, kit)))
    assert result == json.loads(json.dumps(lib))
    assert revalidate(part, kit, from_spec(result["configurations"])).all()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp left


def test_writes_result_to_stdout_without_out(files, capsys) -> None:
    part_f, kit_f = files
    assert main(["enumerate", str(part_f), "--kit", str(kit_f), "--method", "reference"]) == 0
    cap = capsys.readouterr()
    result = json.loads(cap.out)
    assert set(result) == {
        "part",
        "units",
        "geometry",
        "edge_map",
        "kit",
        "counts",
        "configurations",
    }
    assert result["part"] == "tri" and result["units"] == "mm"
    assert result["kit"] == {
        "units": "mm",
        "lx": 13.0,
        "ly": 11.0,
        "radii": [2.5],
        "nx": None,
        "ny": None,
        "sigma_min": 13.0,
        "sigma_max": None,
    }
    for cfg in result["configurations"]:
        assert set(cfg) == {"key", "type", "theta", "x", "y", "gap_x", "pegs"}
        for peg in cfg["pegs"]:
            assert set(peg) == {"jaw", "i", "j", "radius", "edge"}
    assert "configurations in" in cap.err


FILE = None  # the error names the file at fault

BAD = [
    # (which input is bad, its content, the defect named, where: part name or the file)
    (
        "part",
        {"name": "bow", "outer": [[0, 0], [10, 10], [10, 0], [0, 10]]},
        "self-intersection",
        "bow",
    ),
    ("part", {"name": "z", "outer": [[0, 0], [1, 0], [2, 0]]}, "zero area", "z"),
    (
        "part",
        '{"name": "n", "outer": [[0, 0], [1, 0], [NaN, 1]]}',
        "vertex 2 has a non-finite",
        "n",
    ),
    ("part", {"name": "a", "outer": TRI["outer"], "accessible": [3]}, "accessible edge 3", "a"),
    ("part", {"name": "u", "outer": TRI["outer"], "units": "ft"}, "units must be", "u"),
    (
        "part",
        {"name": "h", "outer": TRI["outer"], "holes": [[[40, 1], [41, 1], [41, 2]]]},
        "hole 0: vertex 0",
        "h",
    ),
    ("part", '{"name": "x", "outer": [[0, 0], [1, 0]', "is not valid JSON", FILE),
    ("kit", {"lx": 0, "ly": 10, "radii": [2]}, "lx must be positive", FILE),
    ("kit", {"lx": 10, "ly": 10, "radii": [-2]}, "radii[0] must be positive", FILE),
    ("kit", {"lx": 10, "ly": 10, "radii": [2], "nx": 3}, "nx and ny are given together", FILE),
    (
        "kit",
        {"lx": 10, "ly": 10, "radii": [2], "sigma_min": 50, "sigma_max": 55},
        "sigma_max",
        FILE,
    ),
    ("kit", {"lx": 10, "ly": 10, "radii": [2], "units": "cm"}, "units must be", FILE),
]


@pytest.mark.parametrize(("which", "data", "message", "where"), BAD, ids=[b[2] for b in BAD])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(
    files, tmp_path: Path, capsys, which: str, data, message: str, where: str | None
) -> None:
    part_f, kit_f = files
    bad = write(tmp_path / f"bad-{which}.json", data)
    args = ["enumerate", str(bad if which == "part" else part_f)]
    args += ["--kit", str(bad if which == "kit" else kit_f)]
    out = tmp_path / "result.json"
    assert main([*args, "--out", str(out)]) == EXIT_BAD_INPUT
    cap = capsys.readouterr()
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted({part_f.name, kit_f.name, bad.name})
    assert cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fixvise: error: ")
    assert message in lines[0]
    if where is FILE:
        assert str(bad) in lines[0]
    else:
        assert f"part {where!r}: " in lines[0]
    # without --out: nothing on stdout either
    assert main(args) == EXIT_BAD_INPUT
    cap = capsys.readouterr()
    assert cap.out == "" and len(cap.err.strip().splitlines()) == 1


def test_missing_files(files, tmp_path: Path, capsys) -> None:
    part_f, kit_f = files
    out = tmp_path / "r.json"
    for args in (
        [str(tmp_path / "nope.json"), "--kit", str(kit_f)],
        [str(part_f), "--kit", str(tmp_path / "nokit.json")],
    ):
        assert main(["enumerate", *args, "--out", str(out)]) == EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert "does not exist" in err and len(err.strip().splitlines()) == 1
        assert not out.exists()


def test_unwritable_out_is_bad_input(files, tmp_path: Path, capsys) -> None:
    part_f, kit_f = files
    for out in (tmp_path / "no-such-dir" / "r.json", tmp_path):
        code = main(["enumerate", str(part_f), "--kit", str(kit_f), "--out", str(out)])
        assert code == EXIT_BAD_INPUT
        cap = capsys.readouterr()
        assert len(cap.err.strip().splitlines()) == 1 and "--out" in cap.err
        assert "configurations in" not in cap.err  # refused before any work
    assert not (tmp_path / "no-such-dir").exists()


def test_console_script_exit_status(files, tmp_path: Path) -> None:
    """The real process: exit status 2, one line on stderr, no file."""
    part_f, _ = files
    bad_kit = write(tmp_path / "k.json", {"lx": 10, "ly": -1, "radii": [2]})
    out = tmp_path / "r.json"
    cmd = [sys.executable, "-m", "fixvise.cli", "enumerate", str(part_f)]
    proc = subprocess.run(
        [*cmd, "--kit", str(bad_kit), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "ly must be positive" in proc.stderr
    assert not out.exists()


def test_help_documents_every_option(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["enumerate", "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    sub = next(
        a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)
    ).choices["enumerate"]
    actions = [a for a in sub._actions if not isinstance(a, argparse._HelpAction)]
    assert {a.dest for a in actions} >= {"part", "kit", "method", "out"}
    for a in actions:
        assert a.help and a.help.strip(), a.dest
        names = a.option_strings or [a.metavar or a.dest]
        assert any(n in text for n in names), a.dest
        if a.choices:
            assert all(str(c) in text for c in a.choices), a.dest
    for needle in ("PART.json", "--kit", "KIT.json", "--method", "reference", "--out"):
        assert needle in text
    for word in ("RESULT.json", "stdout", "stderr"):
        assert word in text


def test_inch_part_with_mm_kit_reports_mm(tmp_path: Path, capsys) -> None:
    inch = {**TRI, "units": "in", "outer": [[x / 25.4, y / 25.4] for x, y in TRI["outer"]]}
    part_f = write(tmp_path / "p.json", inch)
    kit_f = write(tmp_path / "k.json", KIT)
    assert main(["enumerate", str(part_f), "--kit", str(kit_f), "--method", "reference"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["units"] == "mm" and result["geometry"]["units"] == "mm"
    for got, want in zip(result["geometry"]["outer"], TRI["outer"], strict=True):
        assert math.isclose(got[0], want[0], abs_tol=1e-12)
        assert math.isclose(got[1], want[1], abs_tol=1e-12)
