"""What every command of the command line shares: its settings, its database, its way of saying
what went wrong."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from gripdb.settings import Settings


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


def prepare_database(settings: Settings, *, seed: bool = True, quiet: bool = False) -> None:
    """Migrate to head and, when the catalogue is empty, load the default data set; load the
    example part when there is none."""
    from gripdb import migrate
    from gripdb.catalog import defaults
    from gripdb.parts.seed import seed_example_part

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
        seed_example_part(settings, factory, quiet=quiet)
    finally:
        engine.dispose()




def print_error(message: str) -> None:
    """Print ``gripdb: message`` to stderr on one line (a CSV value quoted in it may hold a line end)."""
    print("gripdb: " + message.replace("\r", "\\r").replace("\n", "\\n"), file=sys.stderr)
