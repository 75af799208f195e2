"""``scripts/services``: brings up the test servers, leaves running ones alone, fails loudly.

Integration: it runs the real script against the real servers ``.ci/run`` started, and
starts and stops a Redis of its own on a free port (state in a temporary folder). It
never installs anything (``FIXVISE_SERVICES_NO_INSTALL=1``). Without ``redis-server`` or
PostgreSQL on the machine: with ``CI=true`` the tests fail, else they are skipped loudly.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import threading
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "services"
BASH = shutil.which("bash") or "/bin/bash"


def _need(condition: bool, reason: str) -> None:
    if condition:
        return
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true and {reason}", pytrace=False)
    msg = f"!!! SKIPPING THE SERVICES SCRIPT TEST: {reason} !!!"
    warnings.warn(msg, stacklevel=2)
    pytest.skip(msg)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _open(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=1).close()
        return True
    except OSError:
        return False


def services(tmp_path: Path, *args: str, **env: str) -> subprocess.CompletedProcess[str]:
    full = {
        **os.environ,
        "FIXVISE_SERVICES_DIR": str(tmp_path / "state"),
        "FIXVISE_SERVICES_NO_INSTALL": "1",
        **env,
    }
    return subprocess.run(
        [BASH, str(SCRIPT), *args], env=full, capture_output=True, text=True, timeout=120
    )


@pytest.fixture
def impostor() -> Iterator[int]:
    """A port whose listener accepts connections and answers garbage to anything."""
    srv = socket.create_server(("127.0.0.1", 0))
    srv.settimeout(0.2)
    stop = threading.Event()

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except OSError:
                continue
            with conn:
                try:
                    conn.sendall(b"HELLO I AM NOT A DATABASE\r\n")
                except OSError:
                    pass

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        yield int(srv.getsockname()[1])
    finally:
        stop.set()
        t.join()
        srv.close()


def test_running_servers_are_left_alone(tmp_path: Path) -> None:
    _need(_open(5432) and _open(6379), "PostgreSQL or Redis is not up (bash scripts/services)")
    out = services(tmp_path, "postgres", "redis")
    assert out.returncode == 0, out.stderr
    assert "postgres: already running on 127.0.0.1:5432, left alone" in out.stdout
    assert "redis: already running on 127.0.0.1:6379, left alone" in out.stdout
    assert not (tmp_path / "state" / "redis-6379.pid").exists()  # nothing of its own to stop


def test_starts_and_stops_a_redis_of_its_own(tmp_path: Path) -> None:
    _need(shutil.which("redis-server") is not None, "redis-server is not installed")
    import redis

    port = _free_port()
    env = {"FIXVISE_REDIS_PORT": str(port)}
    out = services(tmp_path, "redis", **env)
    try:
        assert out.returncode == 0, out.stderr
        assert f"redis: started on 127.0.0.1:{port}" in out.stdout
        pid_file = tmp_path / "state" / f"redis-{port}.pid"
        assert f"stop: kill $(cat {pid_file})" in out.stdout
        client = redis.Redis(port=port, socket_connect_timeout=3)
        assert client.ping()
        assert client.config_get("save") == {"save": ""}
        assert client.config_get("appendonly") == {"appendonly": "no"}

        again = services(tmp_path, "redis", **env)
        assert again.returncode == 0 and "left alone" in again.stdout
        assert pid_file.read_text().strip() == str(client.info("server")["process_id"])
    finally:
        stopped = services(tmp_path, "stop", "redis", **env)
    assert stopped.returncode == 0, stopped.stderr
    assert "redis: stopped" in stopped.stdout
    assert not _open(port)
    assert not pid_file.exists()


def test_a_port_taken_by_something_else_fails_naming_the_server(
    tmp_path: Path, impostor: int
) -> None:
    out = services(tmp_path, "redis", FIXVISE_REDIS_PORT=str(impostor))
    assert out.returncode == 1
    assert f"FAILED: Redis: something listens on 127.0.0.1:{impostor}" in out.stderr

    _need(shutil.which("pg_isready") is not None, "pg_isready is not installed")
    out = services(tmp_path, "postgres", FIXVISE_PG_PORT=str(impostor))
    assert out.returncode == 1
    assert "FAILED: PostgreSQL: something listens on" in out.stderr


def test_unknown_service_and_missing_package_are_named(tmp_path: Path) -> None:
    out = services(tmp_path, "mysql")
    assert out.returncode == 1 and "unknown command or service 'mysql'" in out.stderr
    port = str(_free_port())
    out = services(tmp_path, "start", "redis", "mysql", FIXVISE_REDIS_PORT=port)
    # the Redis it may have started before naming mysql is stopped on the same port
    # (a stop without the port looked for 6379 and left that server running)
    services(tmp_path, "stop", "redis", FIXVISE_REDIS_PORT=port)
    assert out.returncode == 1 and "unknown service 'mysql'" in out.stderr
    assert not _open(int(port))

    # A PATH without redis-server: with installing forbidden, it says what is missing.
    bare = tmp_path / "bin"
    bare.mkdir()
    (bare / "mkdir").symlink_to(shutil.which("mkdir") or "/bin/mkdir")
    out = services(tmp_path, "redis", FIXVISE_REDIS_PORT=str(_free_port()), PATH=str(bare))
    assert out.returncode == 1
    assert "redis-server is not installed (FIXVISE_SERVICES_NO_INSTALL=1)" in out.stderr


def _cluster_on(port: int) -> tuple[str, str, Path] | None:
    rows = subprocess.run(["pg_lsclusters", "-h"], capture_output=True, text=True).stdout
    for row in rows.splitlines():
        ver, name, p, _status, _owner, data, *_ = row.split()
        if int(p) == port:
            return ver, name, Path(data)
    return None


def test_stale_lock_files_of_a_stopped_cluster_do_not_stop_it_starting(tmp_path: Path) -> None:
    """A machine restored from a snapshot keeps a stopped cluster's lock files, and their
    PID can belong to a live process by then: PostgreSQL refuses to start ("lock file
    already exists") unless the script clears them. That failed a CI run."""
    _need(shutil.which("pg_createcluster") is not None, "PostgreSQL is not installed")
    if os.geteuid() != 0:
        pytest.skip("needs root: it creates, stops and drops a cluster of its own")
    if any(Path("/etc/postgresql").glob("*/fixvise")):
        pytest.skip("a cluster named fixvise exists; this test makes and drops its own")
    port = _free_port()
    env = {"FIXVISE_PG_PORT": str(port)}
    squatter = None
    try:
        first = services(tmp_path, "postgres", **env)
        assert first.returncode == 0, first.stderr
        found = _cluster_on(port)
        assert found is not None
        ver, name, data = found
        stop = ["pg_ctlcluster", "--skip-systemctl-redirect", ver, name, "stop"]
        subprocess.run(stop, check=True)
        assert not _open(port)
        # A live process the server may signal (the postgres user's), as after a restore.
        squatter = subprocess.Popen(
            ["runuser", "-u", "postgres", "--", "sleep", "300"], start_new_session=True
        )
        lock = Path("/var/run/postgresql") / f".s.PGSQL.{port}.lock"
        for stale in (data / "postmaster.pid", lock):
            stale.write_text(f"{squatter.pid}\n{data}\n0\n{port}\n/var/run/postgresql\n")
            shutil.chown(stale, "postgres", "postgres")

        again = services(tmp_path, "postgres", **env)
        assert again.returncode == 0, again.stdout + again.stderr
        assert f"removed stale lock file {lock} (PID {squatter.pid} is not a running postgres)" in (
            again.stdout
        )
        assert _open(port)
    finally:
        if squatter is not None:
            os.killpg(squatter.pid, signal.SIGKILL)  # runuser's child too
            squatter.wait()
        found = _cluster_on(port)
        if found is not None:
            subprocess.run(["pg_dropcluster", "--stop", found[0], found[1]], check=False)
            # the script's conf.d file is not the cluster's own, so the drop leaves it
            shutil.rmtree(Path("/etc/postgresql") / found[0] / found[1], ignore_errors=True)
