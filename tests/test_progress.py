"""Heartbeat progress lines for logs (stderr not a terminal), issue 17."""

from __future__ import annotations

import io
import re
from pathlib import Path

import pytest

import fixvise.progress
from fixvise.cli import main
from fixvise.progress import Heartbeat, progress, ticking

REPO = Path(__file__).resolve().parent.parent


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_heartbeat_lines_come_once_per_interval_with_rate_and_eta() -> None:
    clock, out = Clock(), io.StringIO()
    beat = Heartbeat("enumerate p", 100, "chunks", interval=10, stream=out, clock=clock)
    clock.t = 5
    beat.update(10)  # too early: nothing
    assert out.getvalue() == ""
    clock.t = 20
    beat.update(40)
    clock.t = 25
    beat.update(50)  # within 10 s of the last line
    clock.t = 30
    beat.update(60)
    assert out.getvalue().splitlines() == [
        "enumerate p: 40/100 chunks (40%), 2 chunks/s, ETA 30 s, 20 s elapsed",
        "enumerate p: 60/100 chunks (60%), 2 chunks/s, ETA 20 s, 30 s elapsed",
    ]


def test_heartbeat_without_total_and_long_durations() -> None:
    clock, out = Clock(), io.StringIO()
    beat = Heartbeat("s", None, "items", interval=1, stream=out, clock=clock)
    clock.t = 7300
    beat.update(73)
    assert out.getvalue() == "s: 73 items, 0.01 items/s, 2 h 01 min elapsed\n"
    beat = Heartbeat("s", 10, "parts", interval=1, stream=out, clock=clock)
    clock.t += 90
    beat.update(1)
    assert (
        out.getvalue().splitlines()[-1]
        == "s: 1/10 parts (10%), 0.0111 parts/s, ETA 13 min 30 s, 1 min 30 s elapsed"
    )


def test_progress_in_a_log_writes_heartbeats(capsys: pytest.CaptureFixture[str]) -> None:
    assert list(progress(range(3), "stage", interval=0)) == [0, 1, 2]
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(",")[0] for line in lines] == [
        "stage: 1/3 chunks (33%)",
        "stage: 2/3 chunks (67%)",
        "stage: 3/3 chunks (100%)",
    ]
    assert list(progress(range(3), "quiet", show=False, interval=0)) == [0, 1, 2]
    assert capsys.readouterr().err == ""


HEARTBEAT = re.compile(r"^enumerate wedge: \d+/\d+ chunks \(\d+%\), .* chunks/s, ETA .*$", re.M)


def test_enumerate_command_writes_heartbeats_to_a_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(fixvise.progress, "HEARTBEAT_SECONDS", 0.0)
    part = REPO / "examples" / "parts" / "wedge.json"
    kit = REPO / "examples" / "kits" / "metric-10.json"
    assert main(["enumerate", str(part), "--kit", str(kit), "--out", str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err
    assert HEARTBEAT.search(err), err
    assert "(100%)" in err


def test_family_command_writes_heartbeats_per_part(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(fixvise.progress, "HEARTBEAT_SECONDS", 0.0)
    parts = [str(REPO / "examples" / "parts" / f"{p}.json") for p in ("wedge", "lbracket")]
    kit = str(REPO / "examples" / "kits" / "metric-10.json")
    assert main(["family", "plan", "--kit", kit, *parts]) == 0
    err = capsys.readouterr().err
    assert "family: 0/2 parts (0%)" in err and "family: 1/2 parts (50%)" in err
    assert "enumerate lbracket: " in err


def test_ticking_writes_heartbeats_while_a_block_runs(capsys: pytest.CaptureFixture[str]) -> None:
    import time

    seen = ""
    with ticking("rank p: 5 configurations", interval=0.01):
        deadline = time.monotonic() + 60
        while "running" not in seen and time.monotonic() < deadline:
            time.sleep(0.01)
            seen += capsys.readouterr().err
    assert re.match(r"rank p: 5 configurations: running, \d+ s elapsed\n", seen), seen
    capsys.readouterr()  # lines written before the block ended
    time.sleep(0.05)
    assert capsys.readouterr().err == ""  # the ticker stopped with the block


def test_heartbeat_in_percent_says_the_percentage_once() -> None:
    clock, out = Clock(), io.StringIO()
    beat = Heartbeat("plan", 100, "%", interval=1, stream=out, clock=clock)
    clock.t = 10
    beat.update(28)
    assert out.getvalue() == "plan: 28%, 2.8 %/s, ETA 26 s, 10 s elapsed\n"
