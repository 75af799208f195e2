"""The project's own example drops, generated with ezdxf (``examples/drop-demo``).

:func:`write_demo_drop` writes the shipped demo drop: four small parts for the
``metric-10``-like kit (lx = ly = 10 mm, one 2.5 mm peg radius) in one family, one
with a circle hole, one with an arc (a bulge), one with a polyline hole, one part
JSON, and one deliberately bad DXF (an open profile). :func:`write_family_drop`
writes a generated family of ``n`` parts for tests and benchmarks.

Regenerate the shipped drop with ``python -m jobs.demo examples/drop-demo``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from formats.dxf import write_profile

DEMO_KIT = {"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5]}
HEADER = "part_number,revision,family,geometry,units,accessible_edges\n"


def write_demo_drop(folder: str | Path) -> Path:
    d = Path(folder)
    d.mkdir(parents=True, exist_ok=True)
    # a plate with a chamfer and a bolt hole (circle on layer HOLES)
    write_profile(
        d / "DEMO-100_A.dxf",
        [(0, 0), (32, 0), (32, 18), (26, 24), (0, 24)],
        circles=[(9.0, 8.0, 2.0)],
    )
    # a bracket with a rounded corner: the bulge makes an exact arc (SPEC 9); the
    # manifest leaves it (segment 4) out of the accessible edges
    write_profile(
        d / "DEMO-110_A.dxf",
        [
            (0, 0),
            (34, 0),
            (34, 9, 0.0),
            (14, 9, 0.0),
            (14, 22, 0.4142135623730951),
            (8, 28),
            (0, 28),
        ],
    )
    # a five-sided plate with a window (a closed polyline hole), drawn in inches
    write_profile(
        d / "DEMO-120_B.dxf",
        [(0, 0), (1.3, 0), (1.5, 0.55), (0.85, 1.15), (0.05, 0.9)],
        holes=[[(0.45, 0.3), (0.85, 0.3), (0.85, 0.6), (0.45, 0.6)]],
        insunits=1,
    )
    # a part in the part JSON format of SPEC 8
    (d / "DEMO-130_A.json").write_text(
        json.dumps(
            {
                "name": "DEMO-130",
                "units": "mm",
                "outer": [[0, 0], [30, 0], [36, 12], [20, 26], [4, 20]],
            }
        )
        + "\n"
    )
    # deliberately bad: the profile is not closed
    write_profile(d / "DEMO-900_A.dxf", [(0, 0), (30, 0), (30, 20), (0, 20)], closed=False)
    (d / "manifest.csv").write_text(
        HEADER
        + "DEMO-100,A,DEMO,DEMO-100_A.dxf,mm,\n"
        + "DEMO-110,A,DEMO,DEMO-110_A.dxf,mm,0;1;5;6\n"
        + "DEMO-120,B,DEMO,DEMO-120_B.dxf,in,\n"
        + "DEMO-130,A,DEMO,DEMO-130_A.json,mm,\n"
        + "DEMO-900,A,DEMO,DEMO-900_A.dxf,mm,\n"
    )
    (d / "kit.json").write_text(json.dumps(DEMO_KIT, indent=1) + "\n")
    return d


def family_outline(k: int) -> list[tuple[float, float]]:
    """Part ``k`` of a generated bracket family: the same base, growing arm and height."""
    w = 28.0 + 1.5 * k
    h = 18.0 + 0.7 * (k % 7)
    return [(0, 0), (w, 0), (w, 7.5), (12.0 + 0.3 * k, 7.5), (10.0, h), (0, h)]


def write_family_drop(
    folder: str | Path, n: int, *, family: str = "GEN", bad: bool = False, kit: bool = True
) -> Path:
    """A drop of ``n`` generated brackets (DXF, one bolt hole each) in one family."""
    d = Path(folder)
    d.mkdir(parents=True, exist_ok=True)
    rows = [HEADER]
    for k in range(n):
        name = f"{family}-{k:03d}"
        write_profile(d / f"{name}_A.dxf", family_outline(k), circles=[(4.5, 3.8, 1.6)])
        rows.append(f"{name},A,{family},{name}_A.dxf,mm,\n")
    if bad:
        write_profile(d / "BAD_A.dxf", [(0, 0), (30, 0), (30, 20), (0, 20)], closed=False)
        rows.append(f"BAD,A,{family},BAD_A.dxf,mm,\n")
    (d / "manifest.csv").write_text("".join(rows))
    if kit:
        (d / "kit.json").write_text(json.dumps(DEMO_KIT, indent=1) + "\n")
    return d


if __name__ == "__main__":  # pragma: no cover
    print(write_demo_drop(sys.argv[1] if len(sys.argv) > 1 else "examples/drop-demo"))
