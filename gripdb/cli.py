"""The ``gripdb`` command line."""

from __future__ import annotations

import argparse
import io
import os
import sys
from pathlib import Path

from gripdb import __version__


def _settings(args):
    """The settings, with ``--data-dir`` applied (imported lazily to keep ``--help`` fast)."""
    from gripdb.settings import get_settings

    if getattr(args, "data_dir", None):
        os.environ["GRIPDB_DATA_DIR"] = str(args.data_dir)
        get_settings.cache_clear()
    settings = get_settings()
    Path(settings.data_dir).mkdir(parents=True, exist_ok=True)
    return settings


def _session(settings):
    from gripdb.db import make_engine, make_session_factory

    engine = make_engine(settings.resolved_database_url)
    return engine, make_session_factory(engine)


def prepare_database(settings, *, seed: bool = True, quiet: bool = False) -> None:
    """Migrate to head and, when the catalogue is empty, load the default data set (and let
    later issues' hooks add the example part)."""
    from gripdb import migrate
    from gripdb.catalog import defaults

    migrate.upgrade(settings.resolved_database_url)
    if not seed:
        return
    engine, factory = _session(settings)
    try:
        with factory() as session, session.begin():
            if defaults.is_empty(session):
                counts = defaults.load_defaults(session)
                if not quiet:
                    print(f"gripdb: loaded the illustrative default data set {counts}")
        for hook in _seed_hooks():
            hook(settings, factory, quiet=quiet)
    finally:
        engine.dispose()


def _seed_hooks():
    """Further seeding steps (e.g. the example part) registered by optional modules."""
    hooks = []
    try:
        from gripdb.parts.seed import seed_example_part
    except ModuleNotFoundError:
        pass
    else:
        hooks.append(seed_example_part)
    return hooks


def cmd_serve(args) -> int:
    import uvicorn

    settings = _settings(args)
    prepare_database(settings)
    from service.app import create_app

    print(f"gripdb {__version__}: database {settings.resolved_database_url}")
    print(f"gripdb: API docs at http://{args.host}:{args.port}/docs")
    # one process only: the embedded Dask cluster must not be started once per worker (ENGINEERING.md)
    uvicorn.run(create_app(settings), host=args.host, port=args.port, workers=1, log_level=args.log_level)
    return 0


def cmd_db_upgrade(args) -> int:
    from gripdb import migrate

    settings = _settings(args)
    migrate.upgrade(settings.resolved_database_url, args.revision)
    print(f"gripdb: database at {args.revision}: {settings.resolved_database_url}")
    return 0


def cmd_load_defaults(args) -> int:
    from gripdb.catalog import defaults
    from gripdb import migrate

    settings = _settings(args)
    migrate.upgrade(settings.resolved_database_url)
    engine, factory = _session(settings)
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

    settings = _settings(args)
    spec = rows.spec_for(args.table)     # an unknown table: main() prints the one-line error
    engine, factory = _session(settings)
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
        _error(f"export failed: {exc}")
        return 2
    return 0


def cmd_import(args) -> int:
    from gripdb.catalog import csv_io, rows
    from gripdb.errors import GripdbError

    settings = _settings(args)
    try:
        # newline="": the CSV's own line ends and a CR quoted inside a text reach the parser as
        # written (universal-newline reading turned the CR into a LF)
        if args.file == "-":
            text = io.TextIOWrapper(sys.stdin.buffer, encoding="utf-8-sig", newline="").read()
        else:
            with open(args.file, encoding="utf-8-sig", newline="") as fh:
                text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:   # no such file, not UTF-8
        _error(f"import failed, nothing changed: cannot read {args.file}: {exc}")
        return 2
    engine, factory = _session(settings)
    try:
        spec = rows.spec_for(args.table)
        with factory() as session, session.begin():
            summary = csv_io.import_csv(session, spec, text, args.mode, cascade=args.cascade,
                                         cascade_option="--cascade")
    except GripdbError as exc:
        _error(f"import failed, nothing changed: {exc.detail}")
        return 2
    finally:
        engine.dispose()
    print(f"gripdb: imported {spec.name}: {summary}")
    return 0


def _error(message: str) -> None:
    """Print ``gripdb: message`` to stderr on one line (a CSV value quoted in it may hold a line end)."""
    print("gripdb: " + message.replace("\r", "\\r").replace("\n", "\\n"), file=sys.stderr)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gripdb", description="Dimension energy-efficient vacuum grippers")
    parser.add_argument("--version", action="version", version=f"gripdb {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def data_dir(p):
        p.add_argument("--data-dir", type=Path, default=None,
                       help="data directory (default $GRIPDB_DATA_DIR or ./gripdb-data)")

    p = sub.add_parser("serve", help="migrate, seed an empty database, serve the API")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--log-level", default="info")
    data_dir(p)
    p.set_defaults(func=cmd_serve)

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
    p.add_argument("table", help="grippers, surface-classes, holding-factors, leakage-rates, ejectors")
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

    for extra in _extra_commands():
        extra(sub)
    return parser


def _extra_commands():
    found = []
    for module_name in ("gripdb.jobs.cli",):
        module = __import__(module_name, fromlist=["register"])
        found.append(module.register)
    return found


def main(argv: list[str] | None = None) -> int:
    """Run one command; a domain error (``gripdb.errors``) a command does not report itself is
    printed as one line and exits 2, like a usage error: it is the input's fault, not a crash."""
    from gripdb.errors import GripdbError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args) or 0
    except GripdbError as exc:
        _error(exc.detail)
        return 2


if __name__ == "__main__":
    sys.exit(main())
