"""The suite's own fixtures: the default data set written back in bulk (conftest.session_factory)
reads back exactly as ``defaults.load_defaults`` left it, and rows added afterwards get fresh ids."""

from __future__ import annotations

from sqlalchemy import select

from gripdb.catalog import defaults
from gripdb.db import make_session_factory
from gripdb.models import Base, Ejector
from tests.conftest import restore_rows, wipe


def _contents(engine):
    with engine.connect() as conn:
        return [(table, [dict(row._mapping) for row in conn.execute(select(table).order_by(*table.primary_key))])
                for table in Base.metadata.sorted_tables]


def test_the_default_data_set_written_back_reads_back_as_loaded(engine, session_factory):
    wipe(engine)
    with make_session_factory(engine)() as session, session.begin():
        defaults.load_defaults(session)
    loaded = _contents(engine)
    assert {table.name for table, rows in loaded if rows} >= {"grippers", "holding_factors", "leakage_rates",
                                                              "ejectors", "surface_classes"}
    wipe(engine)
    assert all(not rows for _, rows in _contents(engine))
    restore_rows(engine, loaded)
    assert _contents(engine) == loaded           # ids, versions, history and clock values alike


def test_a_row_added_after_the_restore_gets_a_fresh_id(session_factory):
    with session_factory() as session, session.begin():
        highest = max(session.execute(select(Ejector.id)).scalars())
        row = Ejector(name="fresh", suction_flow_l_min=10.0, air_consumption_l_min=20.0, max_vacuum_mbar=800.0)
        session.add(row)
        session.flush()
        assert row.id > highest
