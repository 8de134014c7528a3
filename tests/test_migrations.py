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
    migrate.upgrade(database_url, "0004")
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
    migrate.upgrade(database_url)
    wipe(engine)


def _rows(conn, table: str, columns: str) -> list[tuple]:
    from sqlalchemy import text

    return [tuple(r) for r in conn.execute(text(f"SELECT {columns} FROM {table} ORDER BY id"))]


EJECTOR_COLUMNS = "id, name, suction_flow_l_min, air_consumption_l_min, max_vacuum_mbar, source, version"


def test_0005_keeps_every_row_and_result_and_switches_the_new_rules_off(database_url, engine):
    # A database at 0004 with ejectors, a part, a job and its stored result: the upgrade adds the
    # valve columns as NULL (rules off, so the stored numbers stay what the model computes) and an
    # empty curve table, and changes no row; the downgrade drops both again and keeps the rest.
    from sqlalchemy import inspect, insert, text

    from gripdb.catalog import defaults
    from gripdb.db import make_session_factory

    wipe(engine)
    engine.dispose()
    migrate.downgrade(database_url, "0004")
    old = make_engine(database_url)
    result = {"best": {"ejector_id": 2, "air_consumption_l": 1.2345678901234567}, "configurations": []}
    try:
        assert "ejector_curve_points" not in inspect(old).get_table_names()
        with old.begin() as conn:
            for i, (name, suction, air, vacuum) in enumerate(defaults.EJECTOR_ROWS, start=1):
                conn.execute(text("INSERT INTO ejectors (id, name, suction_flow_l_min, air_consumption_l_min, "
                                  "max_vacuum_mbar, source, version) VALUES (:i, :n, :s, :a, :v, 'lab', 2)"),
                             {"i": i, "n": name, "s": suction, "a": air, "v": vacuum})
            conn.execute(text(
                "INSERT INTO parts (id, name, sha256, file_type, units, size_bytes, face_count, vertex_count, "
                "grip_side, summary, created_at) VALUES (7, 'door', :sha, 'stl', 'mm', 10, 1, 3, 'auto', '{}', "
                ":now)"), {"sha": "ab" * 32, "now": "2026-12-12 10:00:00+00:00"})
            # the jobs tables at 0004 are head's but for progress_stage (0006), which these inserts leave out
            conn.execute(insert(Base.metadata.tables["dimensionings"]).values(
                id="job-1", part_id=7, status="succeeded", request={"ejector_ids": None}, request_sha256="0" * 64,
                revision=1, progress_done=1, progress_total=1, attempts=1))
            conn.execute(insert(Base.metadata.tables["dimensioning_results"]).values(
                dimensioning_id="job-1", revision=1, result=result, provenance={"data_versions": {}}))
            ejectors_before = _rows(conn, "ejectors", EJECTOR_COLUMNS)
    finally:
        old.dispose()

    migrate.upgrade(database_url, "0005")
    new = make_engine(database_url)
    try:
        with new.connect() as conn:
            assert _rows(conn, "ejectors", EJECTOR_COLUMNS) == ejectors_before
            assert _rows(conn, "ejectors", "switching_time_s, min_hysteresis_mbar, max_switching_hz") == \
                [(None, None, None)] * len(defaults.EJECTOR_ROWS)
            assert conn.execute(text("SELECT count(*) FROM ejector_curve_points")).scalar_one() == 0
            assert conn.execute(text("SELECT name FROM parts WHERE id = 7")).scalar_one() == "door"
            stored = conn.execute(Base.metadata.tables["dimensioning_results"].select()).one()
            assert stored.result == result and stored.dimensioning_id == "job-1"
            assert conn.execute(text("SELECT version_num FROM alembic_version")).scalar_one() == "0005"
    finally:
        new.dispose()

    # at head the new data is written; the downgrade removes it and nothing else
    factory = make_session_factory(new)
    with factory() as session, session.begin():
        from gripdb.catalog import rows
        from gripdb.catalog.tables import EJECTOR_CURVE_POINTS, EJECTORS

        ejector = rows.get_row(session, EJECTORS, 1)
        rows.update_row(session, EJECTORS, ejector, {"switching_time_s": 0.01}, 2)
        for vacuum, flow in ((0.0, 30.0), (800.0, 0.0)):
            rows.create_row(session, EJECTOR_CURVE_POINTS, {"ejector_id": 1, "vacuum_mbar": vacuum,
                                                             "suction_flow_nl_min": flow, "source": ""})
    new.dispose()
    migrate.downgrade(database_url, "0004")
    old = make_engine(database_url)
    try:
        assert "ejector_curve_points" not in inspect(old).get_table_names()
        assert "switching_time_s" not in {c["name"] for c in inspect(old).get_columns("ejectors")}
        with old.connect() as conn:
            assert [r[:2] for r in _rows(conn, "ejectors", EJECTOR_COLUMNS)] == [r[:2] for r in ejectors_before]
            assert conn.execute(text("SELECT count(*) FROM row_revisions WHERE table_name = "
                                     "'ejector_curve_points'")).scalar_one() == 0
            assert conn.execute(text("SELECT count(*) FROM row_revisions WHERE table_name = "
                                     "'ejectors'")).scalar_one() == 1     # the update's revision is kept
            assert conn.execute(Base.metadata.tables["dimensioning_results"].select()).one().result == result
    finally:
        old.dispose()
    migrate.upgrade(database_url)
    wipe(engine)


def test_0006_adds_the_progress_stage_as_null_and_keeps_every_job(database_url, engine):
    # A database at 0005 with a finished and a running job: the upgrade adds progress_stage as
    # NULL (no stage was recorded) and changes nothing else; the engine then writes stages, and
    # the downgrade drops the column and keeps the jobs.
    from sqlalchemy import text

    wipe(engine)
    engine.dispose()
    migrate.downgrade(database_url, "0005")
    old = make_engine(database_url)
    columns = "id, status, progress_done, progress_total, revision"
    try:
        assert "progress_stage" not in {c["name"] for c in inspect(old).get_columns("dimensionings")}
        with old.begin() as conn:
            conn.execute(text(
                "INSERT INTO parts (id, name, sha256, file_type, units, size_bytes, face_count, vertex_count, "
                "grip_side, summary, created_at) VALUES (7, 'door', :sha, 'stl', 'mm', 10, 1, 3, 'auto', '{}', "
                ":now)"), {"sha": "ab" * 32, "now": "2026-12-12 10:00:00+00:00"})
            for job_id, status, done in (("job-1", "succeeded", 4), ("job-2", "running", 1)):
                conn.execute(text(
                    "INSERT INTO dimensionings (id, part_id, status, request, request_sha256, revision, progress_done, "
                    "progress_total, attempts, created_at) VALUES (:id, 7, :status, '{}', :sha, 1, :done, 4, 1, :now)"),
                    {"id": job_id, "status": status, "done": done, "sha": "0" * 64, "now": "2026-12-12 10:00:00+00:00"})
            before = _rows(conn, "dimensionings", columns)
    finally:
        old.dispose()

    migrate.upgrade(database_url, "0006")
    new = make_engine(database_url)
    try:
        with new.begin() as conn:
            assert _rows(conn, "dimensionings", columns) == before
            assert _rows(conn, "dimensionings", "progress_stage") == [(None,), (None,)]
            conn.execute(text("UPDATE dimensionings SET progress_stage = 'placement' WHERE id = 'job-2'"))
            assert conn.execute(text("SELECT version_num FROM alembic_version")).scalar_one() == "0006"
    finally:
        new.dispose()
    migrate.downgrade(database_url, "0005")
    old = make_engine(database_url)
    try:
        assert "progress_stage" not in {c["name"] for c in inspect(old).get_columns("dimensionings")}
        with old.connect() as conn:
            assert _rows(conn, "dimensionings", columns) == before
    finally:
        old.dispose()
    migrate.upgrade(database_url)
    wipe(engine)
