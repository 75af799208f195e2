"""Setup sheets: a printable HTML page and a PDF per fixture and per plan (issue 17)."""

from __future__ import annotations

import io
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from enumerator.layout import parse_key
from enumerator.model import parse_kit
from fixvise.cli import main
from fixvise.members import family_from_results
from fixvise.sheets import fixture_sheet, member_of, plan_sheet, to_png_pages
from ranking.ids import fixture_id
from ranking.registry import DEFAULT_METRICS

REPO = Path(__file__).resolve().parent.parent
# a narrow jaw range makes parts of different sizes need different fixtures
KIT = {"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5], "sigma_min": 10.0, "sigma_max": 20.0}
NUT = {
    "name": "nut",
    "outer": [[7.449608, 0.914697], [2.932653, 6.908898], [-4.516955, 5.994202],
              [-7.449608, -0.914697], [-2.932653, -6.908898], [4.516955, -5.994202]],
}  # fmt: skip


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("sheets")
    kit = d / "kit.json"
    kit.write_text(json.dumps(KIT))
    nut = d / "nut.json"
    nut.write_text(json.dumps(NUT))
    out = {"kit": kit}
    for part in (
        REPO / "examples" / "parts" / "wedge.json",
        nut,
        REPO / "examples/parts/lbracket.json",
    ):
        r = d / f"{part.stem}.result.json"
        assert main(["enumerate", str(part), "--kit", str(kit), "--out", str(r)]) == 0
        out[part.stem] = r
    return out


def _family(files: dict[str, Path]) -> tuple:
    results = [json.loads(files[n].read_text()) for n in ("wedge", "nut", "lbracket")]
    fam = family_from_results(results, "com", kit=parse_kit(KIT))
    return fam, results


def test_plan_sheet_html_lists_order_moves_holes_poses_and_metrics(
    files: dict[str, Path], tmp_path: Path, capsys
) -> None:
    parts = [str(files[n]) for n in ("wedge", "nut", "lbracket")]
    out = tmp_path / "plan.html"
    assert main(["family", "plan", "--kit", str(files["kit"]), *parts, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)["plan"]
    assert len(doc["fixtures"]) >= 2  # the case this test is about: a real changeover
    assert main(["sheet", "plan", "--kit", str(files["kit"]), *parts, "--out", str(out)]) == 0
    html = out.read_text()
    assert html.startswith("<!DOCTYPE html>") and "undefined" not in html
    kit = parse_kit(KIT)
    assert "hole spacing lx = 10, ly = 10" in html and "Order of fixtures and peg moves" in html
    for k, f in enumerate(doc["fixtures"], 1):
        fid = fixture_id(kit, f["key"])
        assert f"Fixture {k}: {fid}" in html
        for peg in parse_key(f["key"]).pegs:
            x, y = peg.i * kit.lx, peg.j * kit.ly
            side = "left" if peg.jaw == "L" else "right"
            row = f'<td class="t">{side}</td><td>({peg.i},{peg.j})</td>'
            row += f"<td>{x:g}</td><td>{y:g}</td><td>2.5</td>"
            assert row in html
        for name, held in f["parts"].items():
            assert f'<td class="t">{name}</td><td>{math.degrees(held["theta"]):+.3f}</td>' in html
            assert f"<td>{held['sigma']:.4f}</td>" in html
    for mv in doc["moves"][1:]:
        for p in mv["remove"]:
            assert (
                f"remove {'left' if p['jaw'] == 'L' else 'right'} plate hole ({p['i']},{p['j']})"
                in html
            )
    assert html.count("<svg") == len(doc["fixtures"]) and "Datum L0" in html
    assert "then run" in html and "F_ball" in html and "Lengths in mm" in html


def test_plan_sheet_pdf_has_an_overview_and_a_page_per_fixture(
    files: dict[str, Path], tmp_path: Path
) -> None:
    parts = [str(files[n]) for n in ("wedge", "nut", "lbracket")]
    out = tmp_path / "plan.pdf"
    assert main(["sheet", "plan", "--kit", str(files["kit"]), *parts, "--out", str(out)]) == 0
    pdf = out.read_bytes()
    fam, _ = _family(files)
    n = len(fam.plan().fixtures)
    assert pdf.startswith(b"%PDF") and len(re.findall(rb"/Type /Page\b", pdf)) == 1 + n


def test_fixture_sheet_pages_render_with_ink_where_the_text_and_picture_are(
    files: dict[str, Path],
) -> None:
    from matplotlib.image import imread

    fam, results = _family(files)
    wedge = family_from_results(results[:1], "com", kit=fam.kit)
    sheet = fixture_sheet(wedge, [member_of(results[0])], wedge.shared()[0])
    (png,) = to_png_pages(sheet, dpi=40)
    img = imread(io.BytesIO(png))
    dark = img[..., :3].mean(axis=2) < 0.5
    h = dark.shape[0]
    assert dark[: h // 10].any()  # the title
    assert dark[h // 2 :].sum() > 200  # the picture and the legend
    assert sheet.pages[0].fixture_id == fixture_id(fam.kit, wedge.shared()[0].key)
    assert [h.plate for h in sheet.pages[0].holes].count("left") in (2, 3)
    p = sheet.pages[0].parts[0]
    held = wedge.shared()[0].parts[0]
    assert p.theta_deg == pytest.approx(np.degrees(held.theta))
    assert set(p.metrics) == set(DEFAULT_METRICS)


def test_plan_sheet_from_the_library(files: dict[str, Path]) -> None:
    fam, results = _family(files)
    plan = fam.plan()
    sheet = plan_sheet(fam, [member_of(r) for r in results], plan)
    assert [p.fixture_id for p in sheet.pages] == [
        fixture_id(fam.kit, f.key) for f in plan.fixtures
    ]
    assert [s.heading for s in sheet.steps] == [mv.heading(fam.kit) for mv in plan.moves]


def test_sheet_needs_html_or_pdf(files: dict[str, Path], tmp_path: Path, capsys) -> None:
    args = ["sheet", "fixture", "--kit", str(files["kit"]), str(files["wedge"])]
    assert main([*args, "--out", str(tmp_path / "s.docx")]) == 2
    assert "must end in .html or .pdf" in capsys.readouterr().err
