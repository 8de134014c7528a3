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
from sqlalchemy import Table, create_engine, select, text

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


#: the backend of the tests marked ``one_backend``: PostgreSQL, the deployed topology's
#: (docker-compose.yml), when it is selected
ONE_BACKEND = "postgresql" if "postgresql" in BACKENDS else BACKENDS[0]


def pytest_collection_modifyitems(config, items):
    """A test marked ``one_backend`` runs against :data:`ONE_BACKEND` only; its runs against the
    other backends are deselected (the summary counts them)."""
    keep, drop = [], []
    for item in items:
        callspec = getattr(item, "callspec", None)
        backend = callspec.params.get("database_url") if callspec else None
        if item.get_closest_marker("one_backend") and backend not in (None, ONE_BACKEND):
            drop.append(item)
        else:
            keep.append(item)
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep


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


@pytest.fixture(scope="session")
def default_rows(engine) -> list[tuple[Table, list[dict]]]:
    """Every row the default data set's loader writes (rows, history, data-set version), table by
    table in dependency order, as read back from a database it was loaded into once per backend.
    ``load_defaults`` goes through the versioned write path row by row, 0.6–1.2 s on a loaded
    2-core machine; writing its rows back in bulk takes milliseconds, for the hundreds of tests
    that start from the default data set."""
    wipe(engine)
    with make_session_factory(engine)() as session, session.begin():
        defaults.load_defaults(session)
    with engine.connect() as conn:
        return [(table, [dict(row._mapping) for row in conn.execute(select(table))])
                for table in Base.metadata.sorted_tables]


def restore_rows(engine, tables: list[tuple[Table, list[dict]]]) -> None:
    """Write ``tables``' rows, ids included, into an empty database. PostgreSQL's sequences do not
    follow explicit ids: each is moved past the highest id written, so that the next row a test
    adds gets a fresh one (a sequence never moves back, as ``wipe`` leaves it; after a migration
    round trip it starts again at 1)."""
    with engine.begin() as conn:
        for table, rows in tables:
            if rows:
                conn.execute(table.insert(), rows)
        if conn.dialect.name != "postgresql":
            return
        for table, rows in tables:
            if rows and "id" in table.c and table.c.id.autoincrement in (True, "auto"):
                sequence = conn.execute(text("SELECT pg_get_serial_sequence(:t, 'id')"), {"t": table.name}).scalar()
                if sequence is not None:
                    last, called = conn.execute(text(f"SELECT last_value, is_called FROM {sequence}")).one()
                    highest = max(row["id"] for row in rows)
                    if (last + 1 if called else last) <= highest:     # the id nextval would hand out
                        conn.execute(text("SELECT setval(:s, :v)"), {"s": sequence, "v": highest})


@pytest.fixture
def session_factory(engine, default_rows):
    """A clean database holding the default data set, as ``defaults.load_defaults`` writes it."""
    wipe(engine)
    restore_rows(engine, default_rows)
    return make_session_factory(engine)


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
