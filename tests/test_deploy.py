"""The deployment files: compose (checked as YAML here: no docker engine in the test
environment), .dockerignore, API keys (``fixvise keys new``) and the healthcheck route."""

from __future__ import annotations

import hashlib
import re
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from fastapi.testclient import TestClient

from fixvise.cli import main

pytest_plugins = ["conftest_db", "conftest_api"]

REPO = Path(__file__).resolve().parent.parent
DEPLOY = REPO / "deploy"
MakeClient = Callable[..., TestClient]


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    return yaml.safe_load((DEPLOY / "docker-compose.yml").read_text())


def _default(value: str) -> str:
    """``${NAME:-default}`` as compose reads it without NAME set."""
    return re.sub(r"\$\{[A-Z_]+:-([^}]*)\}", r"\1", value)


def test_compose_file_is_consistent(compose: dict[str, Any]) -> None:
    services, volumes = compose["services"], set(compose["volumes"])
    assert {"redis", "postgres", "migrate", "api", "worker", "beat"} <= set(services)
    for name, svc in services.items():
        assert "image" in svc or "build" in svc, name
        if "build" in svc:
            assert (DEPLOY / svc["build"]["context"] / svc["build"]["dockerfile"]).is_file()
        for dep in svc.get("depends_on", {}):
            assert dep in services, (name, dep)
        for vol in svc.get("volumes", []):
            src = _default(vol).split(":")[0]
            if not src.startswith((".", "/")):
                assert src in volumes, (name, src)  # a named volume is declared


def test_compose_api_has_keys_from_an_env_file_and_a_healthcheck(compose: dict[str, Any]) -> None:
    api = compose["services"]["api"]
    (env,) = api["env_file"]
    assert env == {"path": "./api.env", "required": False}  # starts without keys too
    test = " ".join(api["healthcheck"]["test"])
    assert "http://127.0.0.1:8000/healthz" in test


def test_compose_mounts_the_kits_and_keeps_beats_schedule_on_a_volume(
    compose: dict[str, Any],
) -> None:
    env = compose["x-fixvise-env"]
    kit = _default(env["FIXVISE_KIT"])
    for name in ("api", "worker", "beat"):
        mounts = [_default(v).split(":") for v in compose["services"][name]["volumes"]]
        kits = [m for m in mounts if m[1] == "/kits"]
        assert kits and kit.startswith("/kits/"), name
        host = DEPLOY / kits[0][0]
        assert (host / Path(kit).name).is_file()  # the default kit exists in the repo
    beat = compose["services"]["beat"]
    sched = next(a for a in beat["command"] if a.startswith("--schedule="))
    folder = str(Path(sched.split("=", 1)[1]).parent)
    assert f"beat-data:{folder}" in beat["volumes"] and "beat-data" in compose["volumes"]


def test_compose_leaves_the_visibility_timeout_to_follow_the_time_limit(
    compose: dict[str, Any],
) -> None:
    """A fixed visibility timeout (it was 3600 s) would stall a dead worker's job for an hour."""
    from fixvise.settings import load_settings

    env = compose["x-fixvise-env"]
    assert "FIXVISE_VISIBILITY_TIMEOUT" not in env
    limit = env["FIXVISE_TASK_TIME_LIMIT"].split(":-")[1].rstrip("}")
    s = load_settings({"FIXVISE_TASK_TIME_LIMIT": limit}).jobs
    assert s.visibility_timeout <= float(limit) + 300


def test_dockerignore_keeps_the_venv_git_and_caches_out() -> None:
    lines = set((REPO / ".dockerignore").read_text().split())
    assert {".git", ".venv", "**/__pycache__", ".pytest_cache", ".mypy_cache"} <= lines
    assert "deploy/*.env" in lines  # key digests stay out of the image


def test_keys_new_prints_a_key_and_its_digest(tmp_path: Path, capsys) -> None:
    assert main(["keys", "new"]) == 0
    out = capsys.readouterr().out
    key = re.search(r"^key:\s+(\S+)$", out, re.M).group(1)  # type: ignore[union-attr]
    digest = re.search(r"^digest:\s+([0-9a-f]{64})", out, re.M).group(1)  # type: ignore[union-attr]
    assert hashlib.sha256(key.encode()).hexdigest() == digest and len(key) >= 40
    env = tmp_path / "api.env"
    assert main(["keys", "new", "--env-file", str(env)]) == 0
    d1 = re.search(r"^digest:\s+(\S+)", capsys.readouterr().out, re.M).group(1)  # type: ignore[union-attr]
    assert stat.S_IMODE(env.stat().st_mode) == 0o600
    assert main(["keys", "new", "--env-file", str(env)]) == 0
    d2 = re.search(r"^digest:\s+(\S+)", capsys.readouterr().out, re.M).group(1)  # type: ignore[union-attr]
    assert main(["keys", "new", "--read", "--env-file", str(env)]) == 0
    d3 = re.search(r"^digest:\s+(\S+)", capsys.readouterr().out, re.M).group(1)  # type: ignore[union-attr]
    assert env.read_text().splitlines() == [
        f"FIXVISE_API_KEYS_SHA256={d1},{d2}",
        f"FIXVISE_API_READ_KEYS_SHA256={d3}",
    ]


def test_healthz_needs_no_key_while_reads_do(sqlite_api_url: str, make_client: MakeClient) -> None:
    c = make_client(sqlite_api_url, open_reads=False)
    assert c.get("/healthz").json() == {"status": "ok"}
    assert c.get("/api/health").status_code == 401
