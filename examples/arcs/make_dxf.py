"""Writes the arc example DXFs of examples/arcs (run from the repository root):

.venv/bin/python examples/arcs/make_dxf.py
"""

import math
import sys
from pathlib import Path

import ezdxf

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from formats.dxf import write_profile

t8 = math.tan(math.pi / 8)
# the filleted bracket of filleted-bracket.json as one LWPOLYLINE with bulges
write_profile(
    "examples/arcs/filleted-bracket.dxf",
    [(0, 0), (52, 0, t8), (60, 8), (60, 16), (22, 16, -t8), (16, 22), (16, 40), (0, 40)],
)
# a 50 x 30 plate with a round right end (radius 15) and a bolt hole, drawn as
# separate LINE and ARC entities (the outline) and a CIRCLE (the hole)
doc = ezdxf.new("R2013")
doc.header["$INSUNITS"] = 4
msp = doc.modelspace()
at = {"layer": "PROFILE"}
msp.add_line((0, 0), (50, 0), dxfattribs=at)
msp.add_arc((50, 15), 15, -90, 90, dxfattribs=at)
msp.add_line((50, 30), (0, 30), dxfattribs=at)
msp.add_line((0, 30), (0, 0), dxfattribs=at)
msp.add_circle((14, 15), 4, dxfattribs={"layer": "HOLES"})
doc.saveas("examples/arcs/round-end-plate.dxf")
