"""The SQLite write gate (db.writelock): exclusive across processes and threads,
reentrant in a thread, its own lock in a forked child, and taken by unit_of_work."""

from __future__ import annotations

import multiprocessing as mp
import os
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import text

from db.migrate import upgrade
from db.store import open_store
from db.writelock import SUFFIX, WriteGate, write_gate

pytestmark = pytest.mark.skipif(os.name != "posix", reason="the gate needs flock (POSIX)")


def _hold_in_child(url: str, held: Any, release: Any, out: Any) -> None:
    gate = write_gate(url)
    assert gate is not None
    with gate.hold():
        held.set()
        release.wait(10)
        out.put(time.monotonic())


def test_urls_that_get_a_gate(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'a.sqlite3'}"
    gate = write_gate(url)
    assert gate is not None and gate.path == tmp_path / f"a.sqlite3{SUFFIX}"
    assert write_gate(url) is gate  # one per file and process
    assert write_gate("sqlite://") is None
    assert write_gate("sqlite:///:memory:") is None
    assert write_gate("postgresql+psycopg://localhost/test") is None


def test_gate_excludes_another_process(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'g.sqlite3'}"
    ctx = mp.get_context("spawn")
    held, release, out = ctx.Event(), ctx.Event(), ctx.Queue()
    p = ctx.Process(target=_hold_in_child, args=(url, held, release, out))
    p.start()
    try:
        assert held.wait(60)
        gate = write_gate(url)
        assert gate is not None
        got: list[float] = []

        def take() -> None:
            with gate.hold():
                got.append(time.monotonic())

        t = threading.Thread(target=take)
        t.start()
        t.join(0.3)
        assert t.is_alive() and not got  # waiting for the child
        release.set()
        t.join(10)
        released = out.get(timeout=10)
        assert got and got[0] >= released
    finally:
        release.set()
        p.join(10)


def test_gate_is_reentrant_in_a_thread_and_exclusive_between_threads(tmp_path: Path) -> None:
    gate = WriteGate(tmp_path / "x-writers")
    order: list[str] = []

    def other() -> None:
        with gate.hold():
            order.append("other")

    with gate.hold():
        with gate.hold():  # the same thread does not wait for itself
            order.append("nested")
        t = threading.Thread(target=other)
        t.start()
        t.join(0.2)
        assert t.is_alive()
        order.append("outer")
    t.join(10)
    assert order == ["nested", "outer", "other"]


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_forked_child_does_not_share_the_parents_lock(tmp_path: Path) -> None:
    gate = WriteGate(tmp_path / "f-writers")
    ctx = mp.get_context("fork")
    result = ctx.Queue()

    def child() -> None:
        t0 = time.monotonic()
        with gate.hold():  # must wait for the parent, not walk through its lock
            result.put(time.monotonic() - t0)

    with gate.hold():
        p = ctx.Process(target=child)
        p.start()
        time.sleep(0.3)
    waited = result.get(timeout=10)
    p.join(10)
    assert waited >= 0.25


def test_unit_of_work_takes_the_gate_and_counts_stay_exact(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'u.sqlite3'}"
    upgrade(url)
    ctx = mp.get_context("spawn")
    held, release, out = ctx.Event(), ctx.Event(), ctx.Queue()
    p = ctx.Process(target=_hold_in_child, args=(url, held, release, out))
    p.start()
    with open_store(url, migrate_schema=False) as store:
        with store.unit_of_work() as s:
            s.execute(text("CREATE TABLE counter (n INTEGER)"))
            s.execute(text("INSERT INTO counter VALUES (0)"))
        assert held.wait(60)
        done: list[float] = []

        def bump() -> None:
            for _ in range(20):
                with store.unit_of_work() as s:
                    n = s.execute(text("SELECT n FROM counter")).scalar_one()
                    s.execute(text("UPDATE counter SET n = :n"), {"n": n + 1})
            done.append(time.monotonic())

        threads = [threading.Thread(target=bump) for _ in range(3)]
        for t in threads:
            t.start()
        time.sleep(0.3)
        assert not done  # every writer waits for the gate the child holds
        release.set()
        for t in threads:
            t.join(60)
        released = out.get(timeout=10)
        assert len(done) == 3 and min(done) >= released
        with store.session() as s:
            assert s.execute(text("SELECT n FROM counter")).scalar_one() == 60
    p.join(10)
