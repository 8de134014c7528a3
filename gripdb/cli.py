"""The ``gripdb`` command line of the domain: database, data tables and (through
:mod:`gripdb.jobs.cli`) dimensioning without a server. The console script is ``service.cli``,
which adds ``serve``."""

from __future__ import annotations

import argparse
import io
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from gripdb import __version__
from gripdb.commands import (EXIT_BAD_INPUT, EXIT_FAULT, OneLineParser, open_database, print_error,
                             require_current_schema, settings_for)
from gripdb.jobs import cli as jobs_cli


def cmd_db_upgrade(args) -> int:
    from gripdb import migrate

    settings = settings_for(args)
    migrate.upgrade(settings.resolved_database_url, args.revision)
    print(f"gripdb: database at {args.revision}: {settings.resolved_database_url}")
    return 0


def cmd_load_defaults(args) -> int:
    from gripdb.catalog import defaults
    from gripdb import migrate

    settings = settings_for(args)
    migrate.upgrade(settings.resolved_database_url)
    engine, factory = open_database(settings)
    with factory() as session, session.begin():
        if not defaults.is_empty(session):
            print("gripdb: the catalogue is not empty; defaults not loaded (delete the rows or import "
                  "with --mode replace)", file=sys.stderr)
            return 1
        print(f"gripdb: loaded {defaults.load_defaults(session)}")
    engine.dispose()
    return 0


def cmd_export(args) -> int:
    from gripdb.catalog import csv_io, rows

    settings = settings_for(args)
    spec = rows.spec_for(args.table)     # an unknown table: main() prints the one-line error
    require_current_schema(settings)
    engine, factory = open_database(settings)
    try:
        with factory() as session:
            text = csv_io.export_csv(session, spec)
    finally:
        engine.dispose()
    if args.file in (None, "-"):
        sys.stdout.write(text)
        return 0
    try:
        Path(args.file).write_text(text, encoding="utf-8", newline="")   # the CSV's line ends as made
    except OSError as exc:
        print_error(f"export failed: {exc}")
        return 2
    return 0


def cmd_import(args) -> int:
    from gripdb.catalog import csv_io, rows
    from gripdb.errors import GripdbError

    settings = settings_for(args)
    try:
        # newline="": the CSV's own line ends and a CR quoted inside a text reach the parser as
        # written (universal-newline reading turned the CR into a LF)
        if args.file == "-":
            text = io.TextIOWrapper(sys.stdin.buffer, encoding="utf-8-sig", newline="").read()
        else:
            with open(args.file, encoding="utf-8-sig", newline="") as fh:
                text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:   # no such file, not UTF-8
        print_error(f"import failed, nothing changed: cannot read {args.file}: {exc}")
        return 2
    try:
        require_current_schema(settings)
    except GripdbError as exc:
        print_error(f"import failed, nothing changed: {exc.detail}")
        return 2
    engine, factory = open_database(settings)
    try:
        spec = rows.spec_for(args.table)
        with factory() as session, session.begin():
            summary = csv_io.import_csv(session, spec, text, args.mode, cascade=args.cascade,
                                         cascade_option="--cascade")
    except GripdbError as exc:
        print_error(f"import failed, nothing changed: {exc.detail}")
        return 2
    finally:
        engine.dispose()
    print(f"gripdb: imported {spec.name}: {summary}")
    return 0


def build_parser(extra_commands: Sequence[Callable[[Any], None]] = ()) -> argparse.ArgumentParser:
    """The parser of every command: the data and database commands here, the job commands of
    :mod:`gripdb.jobs.cli`, and ``extra_commands`` (``register(subparsers)`` functions of the
    front ends above the domain, such as the service's ``serve``)."""
    parser = OneLineParser(prog="gripdb", description="Dimension energy-efficient vacuum grippers")
    parser.add_argument("--version", action="version", version=f"gripdb {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def data_dir(p: argparse.ArgumentParser) -> None:
        p.add_argument("--data-dir", type=Path, default=None,
                       help="data directory (default $GRIPDB_DATA_DIR or ./gripdb-data)")

    db = sub.add_parser("db", help="database maintenance").add_subparsers(dest="db_command", required=True)
    p = db.add_parser("upgrade", help="apply the migrations")
    p.add_argument("revision", nargs="?", default="head")
    data_dir(p)
    p.set_defaults(func=cmd_db_upgrade)

    data = sub.add_parser("data", help="the measured-data tables").add_subparsers(dest="data_command",
                                                                                  required=True)
    p = data.add_parser("load-defaults", help="load the illustrative default data set into an empty database")
    data_dir(p)
    p.set_defaults(func=cmd_load_defaults)
    p = data.add_parser("export", help="write a table as CSV")
    p.add_argument("table", help="grippers, surface-classes, holding-factors, leakage-rates, ejectors, "
                                 "ejector-curve-points")
    p.add_argument("file", nargs="?", default=None)
    data_dir(p)
    p.set_defaults(func=cmd_export)
    p = data.add_parser("import", help="import a CSV atomically (one bad row and nothing changes)")
    p.add_argument("table")
    p.add_argument("file", help="CSV file or - for standard input")
    p.add_argument("--mode", choices=["upsert", "replace"], default="upsert")
    p.add_argument("--cascade", action="store_true",
                   help="with --mode replace: also delete the rows that reference the rows it deletes")
    data_dir(p)
    p.set_defaults(func=cmd_import)

    jobs_cli.register(sub)
    for register in extra_commands:
        register(sub)
    return parser


def main(argv: list[str] | None = None, extra_commands: Sequence[Callable[[Any], None]] = ()) -> int:
    """Run one command; a domain error (``gripdb.errors``) a command does not report itself is
    printed as one line and exits 2, like a usage error: it is the input's fault, not a crash.
    Anything else is a fault: one line and exit 3 (``GRIPDB_DEBUG=1``: the traceback)."""
    import os

    from gripdb.errors import GripdbError

    args = build_parser(extra_commands).parse_args(argv)
    try:
        return args.func(args) or 0
    except GripdbError as exc:
        print_error(exc.detail)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print_error("interrupted")
        return 130
    except Exception as exc:
        if os.environ.get("GRIPDB_DEBUG"):
            raise
        first = (str(exc).strip().splitlines() or [""])[0]
        print_error(f"failed: {type(exc).__name__}: {first} (GRIPDB_DEBUG=1 shows the traceback)")
        return EXIT_FAULT
