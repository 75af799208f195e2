"""Pictures (``viz``), ``fixvise show`` and the DXF upload endpoint."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from conftest_api import EXAMPLES, WRITE
from fastapi.testclient import TestClient

from enumerator.keys import Canonical
from enumerator.model import Kit, Part
from fixvise.cli import main
from formats.spec8 import metrics_from_spec, parse_result
from ranking.metrics import rank_result
from ranking.worst import WorstCase
from viz import Scene, configuration_scene, family_scene, to_png, to_svg

pytest_plugins = ["conftest_db", "conftest_api"]

MakeClient = Callable[..., TestClient]


@dataclass(frozen=True)
class Ranked:
    """A ranked result (its dicts) and what parsing it gives, once."""

    result: dict[str, Any]
    part: Part
    kit: Kit
    configs: Canonical
    worst: dict[str, WorstCase] | None


@pytest.fixture(scope="module")
def ranked(planned: list[tuple[Any, dict[str, Any]]]) -> list[Ranked]:
    """The first three planned parts' results, each ranked and parsed once (the edge)."""
    out = []
    for _, result in planned[:3]:
        r = rank_result(result)
        part, kit, cc = parse_result(r)
        worst = metrics_from_spec(r["configurations"], r["ranking"]["metrics"], part.rho)
        out.append(Ranked(r, part, kit, cc, worst))
    return out


def scene_of(r: Ranked, q: int = 0, **kw: Any) -> Scene:
    """The picture of a ranked result's configuration ``q`` with the result's metrics."""
    return configuration_scene(r.part, r.kit, r.configs, q, worst=r.worst, **kw)


def test_configuration_picture(ranked: list[Ranked], tmp_path: Path) -> None:
    result = ranked[0]
    best = result.result["configurations"][0]
    scene = scene_of(result)
    info = scene.info
    assert info["forces"] == best["metrics"]["com"]["forces"]
    assert info["sigma"] == pytest.approx(info["gap"])
    svg = to_svg(scene)
    root = ET.fromstring(svg)  # well-formed
    assert root.tag.endswith("svg")
    classes = [e.get("class", "") for e in root.iter()]
    assert classes.count("peg peg-L") + classes.count("peg peg-R") == 4
    assert classes.count("normal") == 4 and classes.count("part") == 1
    assert sum(c == "force" for c in classes) == sum(f > 0 for f in info["forces"])
    assert "plate plate-left" in classes and "plate plate-right" in classes
    assert sum(c == "hole" for c in classes) > 8 and "sigma-label" in classes
    png = to_png(scene_of(result, metric="ball", m=1))
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    (tmp_path / "best.png").write_bytes(png)


def test_family_picture(planned: list[tuple[Any, dict[str, Any]]]) -> None:
    from fixvise.members import family_from_results

    results = [r for _, r in planned[:3]]
    fam = family_from_results(results)
    f = fam.shared()[0]
    parsed = [parse_result(results[fam.names.index(h.part)]) for h in f.parts]
    members = [(part, cc, h.config) for (part, _, cc), h in zip(parsed, f.parts, strict=True)]
    scene = family_scene(fam.kit, members, m=f.m)
    assert [p["sigma"] for p in scene.info["parts"]] == pytest.approx([h.sigma for h in f.parts])
    root = ET.fromstring(to_svg(scene))
    assert sum(e.get("class") == "part" for e in root.iter()) == 3


def test_show_command(tmp_path: Path) -> None:
    part, kit = EXAMPLES / "parts" / "lbracket.json", EXAMPLES / "kits" / "metric-10.json"
    out = tmp_path / "b.svg"
    assert main(["show", str(part), "--kit", str(kit), "--out", str(out)]) == 0
    assert "<svg" in out.read_text()
    png = tmp_path / "b.png"
    assert main(["show", str(part), "--kit", str(kit), "--metric", "ball", "--out", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main(["show", str(part), "--kit", str(kit), "--key", "L:nope", "--out", str(out)]) == 2
    assert main(["show", str(part), "--kit", str(kit), "--out", str(tmp_path / "x.gif")]) == 2
    assert main(["show", "--db", "sqlite:///nowhere.db"]) == 2
    r = subprocess.run(
        [sys.executable, "-m", "fixvise.cli", "show", "--help"], capture_output=True, text=True
    )
    assert r.returncode == 0 and "examples:" in r.stdout


def test_show_stored_part(sqlite_api_url: str, tmp_path: Path) -> None:
    out = tmp_path / "w.svg"
    assert (
        main(["show", "--db", sqlite_api_url, "--part", "wedge", "--kit", "1", "--out", str(out)])
        == 0
    )
    assert out.read_text().count('class="peg ') == 4
    assert main(["show", "--db", sqlite_api_url, "--part", "nope", "--kit", "1"]) == 2


def test_serve_help_and_hash_key(capsys: pytest.CaptureFixture[str]) -> None:
    from fixvise.settings import hash_key

    assert main(["serve", "--hash-key", "k"]) == 0
    assert capsys.readouterr().out.strip() == hash_key("k")
    assert main(["serve", "--port", "0"]) == 2


def test_dxf_upload(sqlite_api_url: str, make_client: MakeClient, tmp_path: Path) -> None:
    client = make_client(sqlite_api_url)
    import ezdxf

    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4
    doc.modelspace().add_lwpolyline(
        [(0, 0), (40, 0), (40, 20), (0, 20)], close=True, dxfattribs={"layer": "PROFILE"}
    )
    path = tmp_path / "plate.dxf"
    doc.saveas(path)
    files = {"file": ("plate.dxf", path.read_bytes(), "application/dxf")}
    r = client.post("/api/parts/dxf", files=files, data={"name": "dxf-plate"}, headers=WRITE)
    assert r.status_code == 201, r.text
    assert r.json()["name"] == "dxf-plate" and r.json()["edges"] == 4
    bad = {"file": ("junk.dxf", b"this is not a dxf", "application/dxf")}
    r = client.post("/api/parts/dxf", files=bad, headers=WRITE)
    assert r.status_code == 422 and "DXF upload" in r.json()["detail"]
    big = {"file": ("big.dxf", b"0" * (300 * 1024), "application/dxf")}
    assert client.post("/api/parts/dxf", files=big, headers=WRITE).status_code == 413
    assert client.post("/api/parts/dxf", files=files).status_code == 401


def test_setup_sheets_from_the_api(sqlite_api_url: str, make_client: MakeClient) -> None:
    c = make_client(sqlite_api_url)
    plan = c.get("/api/families/trio/plan").json()
    r = c.get("/api/families/trio/sheet.html")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    html = r.text
    assert "Changeover plan" in html and "Order of fixtures and peg moves" in html
    for part in ("wedge", "lbracket", "plate-with-hole"):
        assert f'<td class="t">{part}</td>' in html
    assert html.count("<svg") == len(plan["fixtures"])
    pdf = c.get("/api/families/trio/sheet.pdf")
    assert pdf.status_code == 200 and pdf.headers["content-type"] == "application/pdf"
    assert pdf.content.startswith(b"%PDF")
    key = plan["fixtures"][0]["key"]
    one = c.get("/api/families/trio/sheet.html", params={"key": key, "m": plan["fixtures"][0]["m"]})
    assert one.status_code == 200 and "Setup sheet: fixture F-" in one.text
    part = c.get("/api/parts/wedge/sheet.html")
    assert part.status_code == 200 and "(wedge)" in part.text
    assert c.get("/api/families/unplanned/sheet.html").status_code == 404
    missing = c.get("/api/parts/wedge/sheet.html", params={"key": "L:9,9,1|R:0,0,1"})
    assert missing.status_code == 404


def test_configuration_picture_has_a_legend_and_a_closing_arrow(ranked: list[Ranked]) -> None:
    best = ranked[0].result["configurations"][0]
    root = ET.fromstring(to_svg(scene_of(ranked[0])))
    legend = [e.text or "" for e in root.iter() if e.get("class") == "legend"]
    value = best["metrics"]["com"]["value"]
    assert legend[0].startswith(f"F_com = {value:.4g} ")
    assert any("contact forces" in t for t in legend) and any("worst load" in t for t in legend)
    assert any(t.startswith("lengths in mm") for t in legend)
    holes = {f"({p['i']},{p['j']}) r {p['radius']:g}" for p in best["pegs"]}
    assert all(any(h in t for t in legend) for h in holes)
    assert sum(e.get("class") == "closing" for e in root.iter()) == 1


def test_peg_numbers_stay_clear_of_the_force_labels(ranked: list[Ranked]) -> None:
    import math

    for r in ranked:
        for q, cfg in enumerate(r.result["configurations"][:20]):
            scene = scene_of(r, q)
            pegs = [sh.points[0] for sh in scene.shapes if sh.css == "peg-label"]
            forces = [sh.points[0] for sh in scene.shapes if sh.css == "force-label"]
            x0, y0, x1, y1 = scene.bounds()
            room = 0.02 * max(x1 - x0, y1 - y0)
            assert len(pegs) == 4 and len(forces) == 4
            for p in pegs:
                assert min(math.dist(p, f) for f in forces) > room, cfg["key"]
