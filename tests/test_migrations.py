"""Migrations: upgrade from empty, downgrade/upgrade round trip, no drift from the models."""

from __future__ import annotations

from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect

from gripdb import migrate
from gripdb.db import make_engine
from gripdb.models import Base
from tests.conftest import wipe


def _tables(url):
    engine = make_engine(url)
    try:
        return set(inspect(engine).get_table_names()) - {"alembic_version"}
    finally:
        engine.dispose()


def test_upgrade_from_empty_creates_every_model_table(database_url):
    # the session fixture already upgraded this database from empty
    assert _tables(database_url) == set(Base.metadata.tables)


def test_no_drift_between_models_and_migrations(engine):
    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"compare_type": True})
        diff = compare_metadata(ctx, Base.metadata)
    assert diff == []


def test_downgrade_to_base_and_upgrade_again(database_url, engine):
    wipe(engine)
    engine.dispose()
    migrate.downgrade(database_url, "base")
    assert _tables(database_url) == set()
    migrate.upgrade(database_url)
    assert _tables(database_url) == set(Base.metadata.tables)
