"""docker-compose.yml, the Dockerfile, .dockerignore and constraints.txt, checked from the files
(there is no Docker engine here): the topology, and an image that is hygienic (no local state
in the build context, a non-root user, a regular install of pinned versions, secrets only from
the environment, the Dask ports not open to the network)."""

from __future__ import annotations

import fnmatch
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
#: a compose variable that must be set: ``${NAME:?message}`` (compose refuses to start without it)
REQUIRED_VARIABLE = re.compile(r"\$\{[A-Z][A-Z0-9_]*:\?[^}]+\}")
SECRET_NAME = re.compile(r"PASSWORD|SECRET|TOKEN|API_KEYS?$")


def _compose() -> dict:
    return yaml.safe_load((ROOT / "docker-compose.yml").read_text())


def _dockerfile() -> list[tuple[str, str]]:
    """(instruction, arguments) of the Dockerfile, continuation lines joined, comments dropped."""
    lines, current = [], ""
    for raw in (ROOT / "Dockerfile").read_text().splitlines():
        line = raw.strip()
        if not current and (not line or line.startswith("#")):
            continue
        if line.startswith("#"):
            continue
        current += " " + line.rstrip("\\").strip() if current else line.rstrip("\\").strip()
        if not line.endswith("\\"):
            lines.append(current)
            current = ""
    return [(ln.split(None, 1)[0].upper(), ln.split(None, 1)[1] if " " in ln else "") for ln in lines]


def _environment(service: dict) -> dict[str, str]:
    env = service.get("environment") or {}
    if isinstance(env, list):
        env = dict(item.split("=", 1) for item in env)
    return {k: str(v) for k, v in env.items()}


def test_compose_file_names_and_wires_its_services():
    services = _compose()["services"]
    assert {"postgres", "migrate", "api", "dask-scheduler", "dask-worker-1", "dask-worker-2"} <= set(services)
    assert services["api"]["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
    assert services["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    assert services["migrate"]["command"] == ["gripdb", "db", "upgrade"]
    for name in ("postgres", "api", "dask-scheduler", "dask-worker-1"):
        assert "healthcheck" in services[name], name
    env = _environment(services["api"])
    assert env["GRIPDB_DATABASE_URL"].startswith("postgresql+psycopg://")
    assert _environment(services["migrate"])["GRIPDB_DATABASE_URL"] == env["GRIPDB_DATABASE_URL"]
    assert env["GRIPDB_DASK_ADDRESS"] == "tcp://dask-scheduler:8786"
    assert services["dask-worker-2"]["command"][:2] == ["dask", "worker"]
    assert services["dask-worker-2"]["command"][2] == "tcp://dask-scheduler:8786"


def test_every_secret_comes_from_a_required_environment_variable():
    services = _compose()["services"]
    seen = []
    for name, service in services.items():
        for key, value in _environment(service).items():
            if SECRET_NAME.search(key):
                assert REQUIRED_VARIABLE.fullmatch(value), f"{name}.{key} is written in the file: {value!r}"
                seen.append(key)
            for password in re.findall(r"://[^:/@\s]+:(.+)@", value):   # a URL's user:password@
                assert REQUIRED_VARIABLE.fullmatch(password), f"{name}.{key} holds a password: {value!r}"
                seen.append(f"{key} password")
    assert {"POSTGRES_PASSWORD", "GRIPDB_API_KEYS", "GRIPDB_DATABASE_URL password"} <= set(seen)
    # the database's password and the one in the URLs are the same variable
    pg = _environment(services["postgres"])["POSTGRES_PASSWORD"]
    assert pg in _environment(services["api"])["GRIPDB_DATABASE_URL"]


def test_the_secret_check_catches_a_written_password():
    value = "postgresql+psycopg://gripdb:gripdb@postgres:5432/gripdb"
    (password,) = re.findall(r"://[^:/@\s]+:(.+)@", value)
    assert not REQUIRED_VARIABLE.fullmatch(password)
    assert not REQUIRED_VARIABLE.fullmatch("${GRIPDB_API_KEYS}")          # set or not, compose would start
    assert not REQUIRED_VARIABLE.fullmatch("${GRIPDB_API_KEYS:-changeme-changeme}")


def test_the_workers_hold_no_database_url_or_key():
    services = _compose()["services"]
    for name in ("dask-worker-1", "dask-worker-2", "dask-scheduler"):
        env = _environment(services[name])
        assert "GRIPDB_DATABASE_URL" not in env and "GRIPDB_API_KEYS" not in env, name


def test_the_dask_ports_stay_off_the_network():
    services = _compose()["services"]
    published = {name: [str(p) for p in service.get("ports", [])] for name, service in services.items()}
    # the scheduler's protocol is unauthenticated: 8786 is never published
    assert not [p for ports in published.values() for p in ports if p.split(":")[-1].split("/")[0] == "8786"]
    dashboard = [p for p in published["dask-scheduler"] if p.split(":")[-1] == "8787"]
    assert dashboard and all(p.startswith("127.0.0.1:") for p in dashboard)
    assert published["api"] == ["8000:8000"]


def test_the_image_runs_as_a_non_root_user():
    instructions = _dockerfile()
    users = [(i, args) for i, (name, args) in enumerate(instructions) if name == "USER"]
    assert users, "no USER: the processes would run as root"
    index, user = users[-1]
    assert user.split(":")[0] not in ("root", "0")
    cmd = [i for i, (name, _) in enumerate(instructions) if name in ("CMD", "ENTRYPOINT")]
    assert cmd and min(cmd) > index
    run = " ".join(args for name, args in instructions if name == "RUN")
    assert "useradd" in run and user in run
    assert f"chown {user}:{user} /data" in run          # the data volume is the user's to write


def test_the_image_installs_pinned_versions_and_not_editable():
    instructions = _dockerfile()
    installs = [args for name, args in instructions if name == "RUN" and "pip install" in args]
    assert len(installs) == 1
    words = installs[0].split("&&")[0].split()
    assert "-e" not in words and "--editable" not in words
    assert "--constraint" in words and words[words.index("--constraint") + 1] == "constraints.txt"
    copied = " ".join(args for name, args in instructions if name == "COPY")
    assert "constraints.txt" in copied
    base = next(args for name, args in instructions if name == "FROM")
    assert re.fullmatch(r"python:\d+\.\d+\.\d+-slim-\w+", base), base
    image = _compose()["services"]["postgres"]["image"]
    assert re.fullmatch(r"postgres:\d+\.\d+(-\w+)?", image), image


def test_the_installed_package_finds_the_image_s_migrations():
    instructions = _dockerfile()
    env = " ".join(args for name, args in instructions if name == "ENV")
    (directory,) = re.findall(r"GRIPDB_MIGRATIONS_DIR=(\S+)", env)
    workdir = next(args for name, args in instructions if name == "WORKDIR")
    assert any(args.split() == ["migrations", "./migrations"] for name, args in instructions if name == "COPY")
    assert directory == f"{workdir}/migrations"
    out = subprocess.run([sys.executable, "-c", "from gripdb import migrate; print(migrate.MIGRATIONS_DIR)"],
                         env={**os.environ, "GRIPDB_MIGRATIONS_DIR": directory}, capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == directory


def test_constraints_pin_every_dependency_but_not_gripdb():
    lines = [ln.strip() for ln in (ROOT / "constraints.txt").read_text().splitlines()
             if ln.strip() and not ln.startswith("#")]
    pins = {}
    for line in lines:
        match = re.fullmatch(r"([A-Za-z0-9_.\-]+)==([A-Za-z0-9_.+\-]+)", line)
        assert match, f"not a plain pin: {line!r}"
        pins[re.sub(r"[-_.]+", "-", match[1]).lower()] = match[2]
    assert "gripdb" not in pins
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    for requirement in project["dependencies"] + project["optional-dependencies"]["test"]:
        name = re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9_.\-]+", requirement)[0]).lower()
        assert name in pins, f"{requirement} is not pinned"


def _docker_ignores(patterns: list[str], path: str) -> bool:
    """Whether .dockerignore ``patterns`` exclude ``path`` (relative, '/'-separated), by Docker's
    rules: a pattern matches the path or one of its parent directories, segment by segment (``*``
    never crosses a '/'), and a leading ``**/`` matches any number of directories. No ``!``
    exceptions (the file has none)."""
    parts = path.split("/")
    for pattern in patterns:
        anywhere = pattern.startswith("**/")
        wanted = (pattern[3:] if anywhere else pattern).split("/")
        for end in range(1, len(parts) + 1):        # the path itself or one of its parents
            segments = parts[end - len(wanted):end] if anywhere else parts[:end]
            if len(segments) == len(wanted) and all(map(fnmatch.fnmatchcase, segments, wanted)):
                return True
    return False


@pytest.mark.parametrize("path, ignored", [
    (".venv/bin/python", True), (".git/HEAD", True), ("gripdb-data/api-key", True),
    ("gripdb-data/gripdb.sqlite3", True), ("api-key", True), ("elsewhere/api-key", True),
    ("service/__pycache__/app.cpython-311.pyc", True), ("gripdb.egg-info/PKG-INFO", True),
    ("gripdb/settings.py", False), ("migrations/env.py", False), ("constraints.txt", False),
    ("pyproject.toml", False), ("README.md", False), ("alembic.ini", False), ("service/app.py", False),
])
def test_the_build_context_leaves_out_local_state(path, ignored):
    patterns = [ln.strip() for ln in (ROOT / ".dockerignore").read_text().splitlines()
                if ln.strip() and not ln.startswith("#")]
    assert not [p for p in patterns if p.startswith("!")]
    assert _docker_ignores(patterns, path) is ignored
