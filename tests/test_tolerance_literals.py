"""Every numeric threshold lives in a tolerance module (issue 14, style guide).

A scan of the production packages for small float literals (|v| < 1e-3) and for any
literal written with a negative exponent (``1e-3``, ``5E-7``): those are thresholds,
and their one home is :mod:`enumerator.tolerance` (geometry, poses, input) or
:mod:`ranking.tolerance` (solvers, ranking). Large literals in scientific notation
(work budgets such as ``1e11``) and structural sizes are not thresholds.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("enumerator", "ranking", "formats", "db", "fixvise", "jobs", "api", "viz")
HOMES = {Path("enumerator/tolerance.py"), Path("ranking/tolerance.py")}
_NEG_EXP = re.compile(r"[eE]-")


def raw_thresholds(root: Path) -> list[str]:
    """``path:line: literal`` for every threshold-like literal outside the homes."""
    found = []
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            rel = path.relative_to(root)
            if rel in HOMES:
                continue
            src = path.read_text()
            hits = []
            for node in ast.walk(ast.parse(src)):
                if not isinstance(node, ast.Constant) or type(node.value) is not float:
                    continue
                text = ast.get_source_segment(src, node) or repr(node.value)
                if 0 < abs(node.value) < 1e-3 or _NEG_EXP.search(text):
                    hits.append((node.lineno, node.col_offset, text))
            found += [f"{rel}:{line}: {text}" for line, _, text in sorted(hits)]
    return found


def test_no_raw_threshold_outside_the_tolerance_modules() -> None:
    found = raw_thresholds(ROOT)
    assert not found, "thresholds belong in enumerator/ or ranking/tolerance.py:\n" + "\n".join(
        found
    )


def test_the_scan_sees_a_threshold(tmp_path: Path) -> None:
    """The scan itself works: a planted literal (in either notation) is reported."""
    for pkg in PACKAGES:
        (tmp_path / pkg).mkdir()
    (tmp_path / "enumerator" / "planted.py").write_text(
        "A = 1.0\nB = 2 * x if x > 1e-12 else 0.5\nC = 0.0001\nD = 1e11\n"
    )
    assert raw_thresholds(tmp_path) == [
        "enumerator/planted.py:2: 1e-12",
        "enumerator/planted.py:3: 0.0001",
    ]
