"""docker-compose.yml parses and wires the services together (no Docker engine here)."""

from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent


def test_compose_file_names_and_wires_its_services():
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    services = compose["services"]
    assert {"postgres", "migrate", "api", "dask-scheduler", "dask-worker-1", "dask-worker-2"} <= set(services)
    assert services["api"]["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
    assert services["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    assert services["migrate"]["command"] == ["gripdb", "db", "upgrade"]
    for name in ("postgres", "api", "dask-scheduler", "dask-worker-1"):
        assert "healthcheck" in services[name], name
    env = services["api"]["environment"]
    assert env["GRIPDB_DATABASE_URL"].startswith("postgresql+psycopg://")
    assert env["GRIPDB_DASK_ADDRESS"] == "tcp://dask-scheduler:8786"
    assert services["dask-worker-2"]["command"][:2] == ["dask", "worker"]
    assert (ROOT / "Dockerfile").exists()
