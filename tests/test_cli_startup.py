"""Start-up: help and argument errors do not load the heavy libraries (issue 17).

Timing is not asserted (the machine's load decides it); what makes help slow is
importing numba, cvxpy and SQLAlchemy, and that is what these tests check, in a fresh
interpreter each.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("numba", "cvxpy", "sqlalchemy", "scipy", "pandas", "alembic")

PROBE = """
import json, sys
from fixvise.cli import main
try:
    main(json.loads(sys.argv[1]))
except SystemExit:
    pass
heavy = json.loads(sys.argv[2])
print(json.dumps(sorted({m.split(".")[0] for m in sys.modules} & set(heavy))))
"""


def loaded_heavy(argv: list[str]) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(argv), json.dumps(HEAVY)],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["enumerate", "--help"],
        ["rank", "--help"],
        ["family", "plan", "--help"],
        ["db", "fixtures", "--help"],
        ["plan", "--help"],
        ["serve", "--help"],
        ["show", "--help"],
        ["sheet", "plan", "--help"],
        ["enumerate"],  # an argument error: PART.json and --kit are missing
        ["rank", "--metric", "nonsense"],
    ],
)
def test_help_and_argument_errors_import_no_heavy_library(argv: list[str]) -> None:
    assert loaded_heavy(argv) == []


def test_the_probe_sees_heavy_imports_when_a_command_runs() -> None:
    # the check above can fail: running a command that ranks does import the solvers
    assert "numba" in loaded_heavy(["rank", "/nonexistent/result.json"])


EXPLODING_KITS = {  # issue 15: each is refused before any heavy import
    "spacing": {"units": "mm", "lx": 1e-6, "ly": 1e-6, "radii": [2.5]},
    "radii": {"units": "mm", "lx": 10, "ly": 10, "radii": [0.01 * (k + 1) for k in range(2000)]},
    "holes": {"units": "mm", "lx": 10, "ly": 10, "radii": [2.5], "nx": 100_000, "ny": 100_000},
}


@pytest.mark.parametrize("name", sorted(EXPLODING_KITS))
def test_an_exploding_kit_is_refused_before_heavy_imports(name: str, tmp_path: Path) -> None:
    kit = tmp_path / "kit.json"
    kit.write_text(json.dumps(EXPLODING_KITS[name]))
    wedge = str(Path(__file__).resolve().parent.parent / "examples" / "parts" / "wedge.json")
    argv = ["enumerate", wedge, "--kit", str(kit), "--out", str(tmp_path / "r.json")]
    assert loaded_heavy(argv) == []
    assert not (tmp_path / "r.json").exists()
