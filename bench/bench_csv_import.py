"""CSV import and export of a 100 000-row table, on SQLite and PostgreSQL.

For each backend, a fresh migrated, empty database (SQLite: a temporary file; PostgreSQL: a
database ``gripdb_bench_<random>`` created on ``--pg-url`` and dropped afterwards), then, each in its own committed transaction through ``gripdb.catalog.csv_io`` as the API
and the CLI call it:

- create: an upsert of ``--rows`` new grippers (at most 100 000: the import's limit per file);
- export: the whole table streamed (``iter_csv``);
- unchanged: that export imported back (nothing written);
- update: the export with every row's ``internal_volume_cm3`` changed;
- replace: a one-row file with ``mode=replace``, deleting every other gripper;

and, as the baseline, the row-at-a-time write path the import used before (one
``rows.create_row`` per row, as ``import_csv`` called it) on ``--baseline-rows`` rows. The
ratio compares rows per second. Goal (issue 18): 100 000 rows ≤ 30 s per import on each backend.

Run: ``python -m bench.bench_csv_import [--rows 100000] [--baseline-rows 2000] [--backends sqlite postgresql]``.
"""

from __future__ import annotations

import argparse
import csv
import io
import tempfile
import time
import uuid
from pathlib import Path

from sqlalchemy import create_engine, text

from gripdb import migrate
from gripdb.catalog import csv_io, rows
from gripdb.catalog.tables import GRIPPERS
from gripdb.db import make_engine, make_session_factory

PG_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/postgres"


def grippers_csv(count: int, volume_cm3: float = 1.0) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\r\n")
    writer.writerow(["name", "family", "diameter_mm", "internal_volume_cm3", "notes"])
    for i in range(count):
        writer.writerow([f"B {i:06d}", "bench", 10.0 + i % 90, volume_cm3, "=formula-looking note"])
    return buf.getvalue()


def timed(factory, action) -> tuple[float, object]:
    start = time.perf_counter()
    with factory() as session, session.begin():
        result = action(session)
    return time.perf_counter() - start, result


def run_backend(url: str, count: int, baseline_count: int) -> list[tuple[str, int, float]]:
    migrate.upgrade(url)
    engine = make_engine(url)
    factory = make_session_factory(engine)
    results = []
    created = grippers_csv(count)
    seconds, summary = timed(factory, lambda s: csv_io.import_csv(s, GRIPPERS, created))
    assert summary["created"] == count, summary
    results.append(("create (upsert)", count, seconds))
    seconds, exported = timed(factory, lambda s: "".join(csv_io.iter_csv(s, GRIPPERS)))
    results.append(("export (streamed)", count, seconds))
    seconds, summary = timed(factory, lambda s: csv_io.import_csv(s, GRIPPERS, exported))
    assert summary["unchanged"] == count, summary
    results.append(("re-import unchanged", count, seconds))
    edited = exported.replace(",1.0,,'=formula", ",2.0,,'=formula")
    seconds, summary = timed(factory, lambda s: csv_io.import_csv(s, GRIPPERS, edited))
    assert summary["updated"] == count, summary
    results.append(("update", count, seconds))
    one = grippers_csv(1, 2.0)
    seconds, summary = timed(factory, lambda s: csv_io.import_csv(s, GRIPPERS, one, "replace"))
    assert summary["deleted"] == count - 1, summary
    results.append(("replace (deletes)", count - 1, seconds))

    def row_at_a_time(session):
        for i in range(baseline_count):
            rows.create_row(session, GRIPPERS, {"name": f"R {i:06d}", "family": "bench", "shape": "circular",
                                                "diameter_mm": 20.0, "effective_area_mm2": None,
                                                "internal_volume_cm3": 1.0, "material": "", "notes": ""})
    seconds, _ = timed(factory, row_at_a_time)
    results.append(("baseline: create_row per row", baseline_count, seconds))
    engine.dispose()
    return results


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rows", type=int, default=100_000)
    parser.add_argument("--baseline-rows", type=int, default=2000)
    parser.add_argument("--backends", nargs="+", default=["sqlite", "postgresql"])
    parser.add_argument("--pg-url", default=PG_URL, help="a PostgreSQL database to create the bench database from")
    args = parser.parse_args(argv)
    print("| backend | operation | rows | time s | rows/s | vs row-at-a-time |\n|---|---|---|---|---|---|")
    for backend in args.backends:
        with tempfile.TemporaryDirectory() as tmp:
            if backend == "sqlite":
                url, drop = f"sqlite:///{Path(tmp) / 'bench.sqlite3'}", (lambda: None)
            else:
                name = f"gripdb_bench_{uuid.uuid4().hex[:12]}"
                admin = create_engine(args.pg_url, isolation_level="AUTOCOMMIT")
                with admin.connect() as conn:
                    conn.execute(text(f'CREATE DATABASE "{name}"'))
                url = args.pg_url.rsplit("/", 1)[0] + f"/{name}"

                def drop(admin=admin, name=name):
                    with admin.connect() as conn:
                        conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
                    admin.dispose()
            try:
                results = run_backend(url, args.rows, args.baseline_rows)
            finally:
                drop()
        baseline_rate = results[-1][1] / results[-1][2]
        for operation, count, seconds in results:
            rate = count / seconds
            print(f"| {backend} | {operation} | {count} | {seconds:.2f} | {rate:,.0f} | {rate / baseline_rate:.1f}× |",
                  flush=True)


if __name__ == "__main__":
    main()
