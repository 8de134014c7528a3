"""What every command of the command line shares: its settings, its database, its way of saying
what went wrong."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from gripdb.settings import Settings

#: exit status of bad input, every command's (argparse's own for a usage error): nothing changed
EXIT_BAD_INPUT = 2
#: exit status of a fault of the program or its environment, not of the input
EXIT_FAULT = 3


def settings_for(args: Any) -> Settings:
    """The settings, with ``--data-dir`` applied (imported lazily to keep ``--help`` fast)."""
    from gripdb.settings import get_settings

    if getattr(args, "data_dir", None):
        os.environ["GRIPDB_DATA_DIR"] = str(args.data_dir)
        get_settings.cache_clear()
    settings = get_settings()
    Path(settings.data_dir).mkdir(parents=True, exist_ok=True)
    return settings


def open_database(settings: Settings) -> tuple[Engine, sessionmaker[Session]]:
    from gripdb.db import make_engine, make_session_factory

    engine = make_engine(settings.resolved_database_url)
    return engine, make_session_factory(engine)


def prepare_database(settings: Settings, *, seed: bool = True, quiet: bool = False,
                     precompute_example: bool = False) -> None:
    """Migrate to head and, when the catalogue is empty, load the default data set; load the
    example part when there is none (and with ``precompute_example`` cache its default geometry
    then, so its first preview needs no analysis: what ``gripdb serve`` does)."""
    from gripdb import migrate
    from gripdb.catalog import defaults
    from gripdb.parts.seed import precompute_example_geometry, seed_example_part

    migrate.upgrade(settings.resolved_database_url)
    if not seed:
        return
    engine, factory = open_database(settings)
    try:
        with factory() as session, session.begin():
            if defaults.is_empty(session):
                counts = defaults.load_defaults(session)
                if not quiet:
                    print(f"gripdb: loaded the illustrative default data set {counts}")
        example_id = seed_example_part(settings, factory, quiet=quiet)
        if example_id is not None and precompute_example:
            precompute_example_geometry(factory, example_id, quiet=quiet)
    finally:
        engine.dispose()




def print_error(message: str) -> None:
    """Print ``gripdb: message`` to stderr on one line (a CSV value quoted in it may hold a line end)."""
    print("gripdb: " + message.replace("\r", "\\r").replace("\n", "\\n"), file=sys.stderr)


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr, exit 2, naming the command and
    where its options are listed (argparse's own prints the whole usage first, for ``dimension``
    forty lines)."""

    def error(self, message: str):  # type: ignore[override]
        print_error(f"{self.prog.removeprefix('gripdb ')}: {message} (see {self.prog} --help)")
        raise SystemExit(EXIT_BAD_INPUT)


def require_current_schema(settings: Settings) -> None:
    """:class:`GripdbError` when the database is not migrated to this version's head (an empty data
    directory, or one of an older version): a command reading the tables would end in a traceback
    of a missing table."""
    from gripdb import migrate
    from gripdb.errors import GripdbError

    current, head = migrate.revisions(settings.resolved_database_url)
    if current is None:
        raise GripdbError(f"the database {settings.resolved_database_url} has no gripdb tables yet: run "
                          "`gripdb db upgrade` (and `gripdb data load-defaults` for the default data set) first")
    if current != head:
        raise GripdbError(f"the database {settings.resolved_database_url} is at migration {current}, this version "
                          f"needs {head}: run `gripdb db upgrade` first")
