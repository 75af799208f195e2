"""Start-up: help and argument errors do not load the heavy libraries (issue 17).

Timing is not asserted (the machine's load decides it); what makes help slow is
importing numba, cvxpy and SQLAlchemy, and that is what these tests check, in a fresh
interpreter each.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("numba", "cvxpy", "sqlalchemy")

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
