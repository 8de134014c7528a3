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


def test_0004_deletes_the_pickled_geometry_cache_and_keeps_everything_else(database_url, engine):
    # Before 0004 the cache held pickles, read back with pickle.loads. The upgrade must drop
    # those rows (only a cache) and keep the parts, their files and the measured data.
    import pickle

    from sqlalchemy import text

    from gripdb.catalog import defaults
    from gripdb.db import make_session_factory

    wipe(engine)
    with make_session_factory(engine)() as session, session.begin():
        defaults.load_defaults(session)
    engine.dispose()
    migrate.downgrade(database_url, "0003")
    old = make_engine(database_url)
    try:
        with old.begin() as conn:
            grippers = conn.execute(text("SELECT count(*) FROM grippers")).scalar_one()
            conn.execute(text(
                "INSERT INTO parts (id, name, sha256, file_type, units, size_bytes, face_count, vertex_count, "
                "grip_side, summary, created_at) VALUES (7, 'door', :sha, 'stl', 'mm', 10, 1, 3, 'auto', '{}', "
                ":now)"), {"sha": "ab" * 32, "now": "2026-12-12 10:00:00+00:00"})
            conn.execute(text("INSERT INTO part_files (part_id, data, mesh_npz) VALUES (7, :data, :npz)"),
                         {"data": b"solid door", "npz": b"npz bytes"})
            conn.execute(text("INSERT INTO geometry_cache (part_id, params_key, code_version, data, created_at) "
                              "VALUES (7, :key, 'v', :data, :now)"),
                         {"key": "k" * 64, "data": pickle.dumps({"a": 1}), "now": "2026-12-12 10:00:00+00:00"})
    finally:
        old.dispose()
    migrate.upgrade(database_url)
    new = make_engine(database_url)
    try:
        with new.connect() as conn:
            assert conn.execute(text("SELECT count(*) FROM geometry_cache")).scalar_one() == 0
            assert conn.execute(text("SELECT name FROM parts WHERE id = 7")).scalar_one() == "door"
            assert bytes(conn.execute(text("SELECT data FROM part_files WHERE part_id = 7")).scalar_one()) \
                == b"solid door"
            assert conn.execute(text("SELECT count(*) FROM grippers")).scalar_one() == grippers > 0
            assert conn.execute(text("SELECT version_num FROM alembic_version")).scalar_one() == "0004"
    finally:
        new.dispose()
    wipe(engine)
