"""Test fixtures: a real database per backend (SQLite file and PostgreSQL), migrated with
Alembic so every run tests the migrations, and the app wired to it.

PostgreSQL: each run creates its own database ``gripdb_test_<random>`` on the server named by
``GRIPDB_TEST_PG_URL`` (default the machine's 127.0.0.1:5432, trust auth) and drops it at the
end, because CI and developers share that server. A PostgreSQL that cannot be reached is an
error, not a skip. ``GRIPDB_TEST_BACKENDS`` (default ``sqlite,postgresql``) selects backends.
"""

from __future__ import annotations

import os
import uuid

import pytest
from sqlalchemy import create_engine, text

from gripdb import migrate
from gripdb.catalog import defaults
from gripdb.db import make_engine, make_session_factory
from gripdb.models import Base
from gripdb.settings import Settings

API_KEY = "test-key-" + "0123456789abcdef"
WRITE = {"X-API-Key": API_KEY}
PG_ADMIN_URL = os.environ.get("GRIPDB_TEST_PG_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test")
BACKENDS = [b.strip() for b in os.environ.get("GRIPDB_TEST_BACKENDS", "sqlite,postgresql").split(",") if b.strip()]


def _create_pg_database() -> tuple[str, callable]:
    name = f"gripdb_test_{uuid.uuid4().hex[:12]}"
    admin = create_engine(PG_ADMIN_URL, isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as conn:
            conn.execute(text(f'CREATE DATABASE "{name}"'))
    except Exception as exc:  # make the cause obvious: the suite must run against PostgreSQL
        raise RuntimeError(f"cannot create a test database on {PG_ADMIN_URL}: {exc}. "
                           "Start PostgreSQL (.ci/run does) or set GRIPDB_TEST_BACKENDS=sqlite") from exc
    url = PG_ADMIN_URL.rsplit("/", 1)[0] + f"/{name}"

    def drop():
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()

    return url, drop


@pytest.fixture(scope="session", params=BACKENDS)
def database_url(request, tmp_path_factory):
    """A migrated, empty database of each backend, shared by the tests of this run."""
    if request.param == "sqlite":
        path = tmp_path_factory.mktemp("sqlite") / "gripdb.sqlite3"
        url, drop = f"sqlite:///{path}", (lambda: None)
    elif request.param == "postgresql":
        url, drop = _create_pg_database()
    else:
        raise ValueError(f"unknown backend {request.param}")
    migrate.upgrade(url)
    yield url
    drop()


@pytest.fixture(scope="session")
def engine(database_url):
    eng = make_engine(database_url)
    yield eng
    eng.dispose()


def wipe(engine) -> None:
    with engine.begin() as conn:
        for table in reversed(Base.metadata.sorted_tables):
            conn.execute(table.delete())


@pytest.fixture
def session_factory(engine):
    """A clean database seeded with the default data set."""
    wipe(engine)
    factory = make_session_factory(engine)
    with factory() as session, session.begin():
        defaults.load_defaults(session)
    return factory


@pytest.fixture
def settings(tmp_path) -> Settings:
    # threads instead of worker processes keep the suite fast; the fault tests use real processes.
    # The compute limits are out of the way (tests send one key, some in parallel); test_policy.py
    # tests them with its own settings.
    return Settings(data_dir=tmp_path / "data", api_keys=API_KEY, database_url="sqlite://", dask_processes=False,
                    dask_workers=2, compute_rate_per_min=1_000_000, compute_concurrency=1000)


@pytest.fixture
def app(settings, engine, session_factory):
    from service.app import create_app

    return create_app(settings, engine=engine)


@pytest.fixture
def client(app):
    from fastapi.testclient import TestClient

    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


@pytest.fixture
def backend(database_url) -> str:
    return "postgresql" if database_url.startswith("postgresql") else "sqlite"
