"""The web viewer end to end in headless Chromium (Debian's ``chromium`` package).

The test serves the API with uvicorn on a free port, opens the viewer on the ``trio``
family with its first shared fixture clicked (the page's own click handler), dumps the
DOM after the page's scripts ran, and checks that the picture loaded and the numbers on
the page equal the API's. A screenshot is kept in ``tests/artifacts/`` (ignored by git).

Chromium missing (``bash scripts/services chromium`` installs it): with ``CI=true`` the
test fails, else it is skipped loudly.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import socket
import subprocess
import threading
import time
import warnings
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import uvicorn
from conftest_api import settings_for

from api.app import create_app

pytest_plugins = ["conftest_db", "conftest_api"]

ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def chromium_or_skip() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is not None:
        return found
    reason = "chromium is not installed (bash scripts/services chromium)"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true and {reason}", pytrace=False)
    msg = f"!!! SKIPPING THE VIEWER TEST IN CHROMIUM: {reason} !!!"
    warnings.warn(msg, stacklevel=2)
    pytest.skip(msg)


class Server(uvicorn.Server):
    def install_signal_handlers(self) -> None:  # a thread cannot
        pass


@pytest.fixture
def served(sqlite_api_url: str) -> Any:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    app = create_app(settings_for(sqlite_api_url))
    server = Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    t = threading.Thread(target=server.run, daemon=True)
    t.start()
    base = f"http://127.0.0.1:{port}"
    for _ in range(200):
        if server.started:
            break
        time.sleep(0.05)
    assert server.started, "uvicorn did not start"
    yield base
    server.should_exit = True
    t.join(10)


class Dom(HTMLParser):
    """Elements by id and the data-field cells, in document order."""

    def __init__(self) -> None:
        super().__init__()
        self.by_id: dict[str, dict[str, str | None]] = {}
        self.fields: list[tuple[str, str]] = []
        self.body: dict[str, str | None] = {}
        self.stack: list[str | None] = []
        self.section: list[str | None] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "body":
            self.body = a
        if a.get("id"):
            self.by_id[str(a["id"])] = a
        if "data-field" in a:
            where = next((s for s in reversed(self.section) if s), None)
            self.fields.append((f"{where}:{a['data-field']}", str(a.get("data-value"))))
        self.section.append(a.get("id"))

    def handle_endtag(self, tag: str) -> None:
        if self.section:
            self.section.pop()


def chromium(binary: str, profile: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [binary, *FLAGS, f"--user-data-dir={profile}", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_viewer_in_chromium(served: str, tmp_path: Path) -> None:
    binary = chromium_or_skip()
    api = httpx.Client(base_url=served)
    shared = api.get("/api/families/trio/shared?limit=50").json()
    fixture = shared["fixtures"][0]
    first_part = next(iter(fixture["parts"]))
    config = api.get(f"/api/configurations/{fixture['parts'][first_part]['configuration_id']}")
    config_json = config.json()
    url = f"{served}/viewer#family=trio&fixture=0"
    out = chromium(binary, tmp_path / "profile1", "--virtual-time-budget=20000", "--dump-dom", url)
    assert out.returncode == 0, out.stderr[-2000:]
    dom = Dom()
    dom.feed(out.stdout)
    assert dom.body.get("data-error") is None, dom.by_id.get("error")
    assert dom.body.get("data-ready") == "1", out.stdout[-3000:]
    img = dom.by_id["picture"]
    assert img.get("data-loaded") == "1"
    assert img.get("data-src", "").startswith("/api/families/trio/picture.svg?key=")
    fields = dom.fields
    # the shared-fixture table: one row per fixture, the worst value first column
    table_worst = [json.loads(v) for k, v in fields if k == "shared:worst"]
    assert table_worst == [f["worst"] for f in shared["fixtures"]]
    got = {k: json.loads(v) for k, v in fields if k.startswith(("numbers:", "config-numbers:"))}
    assert got["numbers:worst"] == fixture["worst"]
    assert got["numbers:m"] == fixture["m"]
    cfg = config_json["configuration"]
    for name in ("theta", "x", "y", "gap_x"):
        assert got[f"config-numbers:{name}"] == cfg[name], name
    assert got["config-numbers:gap"] == config_json["gap"]
    assert got["config-numbers:F_com"] == config_json["metrics"]["com"]["value"]
    assert got["config-numbers:F_ball"] == config_json["metrics"]["ball"]["value"]
    forces = [json.loads(v) for k, v in fields if k == "contacts:force_com"]
    assert forces == [c["forces"]["com"] for c in config_json["contacts"]]
    assert fixture["parts"][first_part]["metric"] == pytest.approx(
        config_json["metrics"]["com"]["value"], rel=1e-12
    )
    # a screenshot of the same state, kept as an artifact
    ARTIFACTS.mkdir(exist_ok=True)
    shot = ARTIFACTS / "viewer.png"
    out = chromium(
        binary,
        tmp_path / "profile2",
        "--virtual-time-budget=20000",
        "--window-size=1400,1000",
        f"--screenshot={shot}",
        url,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert shot.stat().st_size > 10_000
    shutil.copy(shot, tmp_path / "viewer.png")


def _visible(html: str) -> str:
    return re.sub(r"<script.*?</script>", "", html, flags=re.S)


def test_viewer_part_browser_in_chromium(served: str, tmp_path: Path) -> None:
    """A part's fixtures best first by the chosen metric, its plots, downloads and the
    picture of the first fixture's best configuration; the screenshot shows the picture."""
    from matplotlib.image import imread

    binary = chromium_or_skip()
    api = httpx.Client(base_url=served)
    page = api.get("/api/parts/wedge/fixtures?limit=200&metric=ball").json()
    for off in range(200, page["total"], 200):
        more = api.get(f"/api/parts/wedge/fixtures?limit=200&offset={off}&metric=ball").json()
        page["fixtures"] += more["fixtures"]
    parts = api.get("/api/parts").json()["parts"]
    url = f"{served}/viewer#part=wedge&metric=ball&fixture=0"
    size = "--window-size=1400,1000"
    out = chromium(binary, tmp_path / "p1", "--virtual-time-budget=20000", size, "--dump-dom", url)
    assert out.returncode == 0, out.stderr[-2000:]
    dom = Dom()
    dom.feed(out.stdout)
    err = re.search(r'<div id="error" class="error">(.*?)</div>', out.stdout, re.S)
    assert dom.body.get("data-error") is None, err and err.group(1)
    assert dom.body.get("data-ready") == "1" and dom.body.get("data-part-shown") == "wedge"
    assert dom.body.get("data-parts") == str(len(parts))
    assert "undefined" not in _visible(out.stdout) and "NaN" not in _visible(out.stdout)
    fields = dom.fields

    def values(name: str) -> list[Any]:
        return [json.loads(v) for k, v in fields if k == name]

    assert values("part-fixtures:fixture_id") == [f["fixture_id"] for f in page["fixtures"]]
    ball = values("part-fixtures:F_ball")
    assert ball == [f["metrics"]["ball"] for f in page["fixtures"]] and ball == sorted(ball)
    assert sum(values("part-hist:count")) == sum(v is not None for v in ball)
    c = page["counts"]
    assert values("part-types:count") == [c["type_i"], c["type_ii"]]
    hrefs = values("part-downloads:download")
    assert len(hrefs) == 3
    for href in hrefs:
        r = api.get(href)
        assert r.status_code == 200, href
    assert api.get(hrefs[0]).content.startswith(b"%PDF")
    assert "fixture_id" in api.get(hrefs[2]).text.splitlines()[0]
    img = dom.by_id["picture"]
    best = page["fixtures"][0]["best_configuration_id"]
    assert img.get("data-loaded") == "1"
    assert img.get("data-src", "").startswith(f"/api/configurations/{best}/picture.svg")
    got = {k: json.loads(v) for k, v in fields if k.startswith("config-numbers:")}
    assert got["config-numbers:F_ball"] == page["fixtures"][0]["metrics"]["ball"]
    assert got["config-numbers:theta_deg"] == pytest.approx(
        math.degrees(got["config-numbers:theta"])
    )
    # the screenshot of the same page: the picture is drawn where the page put it
    ARTIFACTS.mkdir(exist_ok=True)
    shot = ARTIFACTS / "viewer-part.png"
    out = chromium(
        binary, tmp_path / "p2", "--virtual-time-budget=20000", size, f"--screenshot={shot}", url
    )
    assert out.returncode == 0, out.stderr[-2000:]
    pixels = imread(str(shot))[..., :3]
    x, y, w, h = json.loads(str(img.get("data-rect")))
    crop = (pixels[y : y + h, x : x + w] * 255).round()
    plate = np.all(np.abs(crop - [228, 231, 235]) <= 3, axis=2).mean()  # the plates' grey
    peg = np.all(np.abs(crop - [90, 90, 90]) <= 6, axis=2).sum()  # the pegs' dark grey
    assert plate > 0.1 and peg > 50, (plate, peg)


def test_viewer_shows_a_family_that_is_not_planned(served: str, tmp_path: Path) -> None:
    binary = chromium_or_skip()
    url = f"{served}/viewer#family=unplanned"
    out = chromium(binary, tmp_path / "p3", "--virtual-time-budget=15000", "--dump-dom", url)
    assert out.returncode == 0, out.stderr[-2000:]
    dom = Dom()
    dom.feed(out.stdout)
    assert dom.body.get("data-error") is None, dom.by_id.get("error")
    state = {k: json.loads(v) for k, v in dom.fields if k.endswith("state")}
    assert state["family:state"] == "not planned"
    assert "no member is planned with the kit yet" in _visible(out.stdout)
    assert "undefined" not in _visible(out.stdout)
