"""Run the Alembic migrations from code (``gripdb db upgrade``, ``gripdb serve``, the tests)."""

from __future__ import annotations

import os
from pathlib import Path

from alembic import command
from alembic.config import Config

#: the checkout's migrations; an installed (non-editable) package, as in the Docker image, is told
#: where they are by GRIPDB_MIGRATIONS_DIR
MIGRATIONS_DIR = Path(os.environ.get("GRIPDB_MIGRATIONS_DIR") or Path(__file__).resolve().parent.parent / "migrations")


def alembic_config(url: str) -> Config:
    if not MIGRATIONS_DIR.is_dir():
        raise RuntimeError(f"migrations not found at {MIGRATIONS_DIR}: install gripdb from a checkout "
                           "(pip install -e .) or set GRIPDB_MIGRATIONS_DIR")
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    cfg.set_main_option("file_template", "%%(year)d%%(month).2d%%(day).2d_%%(rev)s_%%(slug)s")
    cfg.attributes["url"] = url
    return cfg


def upgrade(url: str, revision: str = "head") -> None:
    command.upgrade(alembic_config(url), revision)


def downgrade(url: str, revision: str) -> None:
    command.downgrade(alembic_config(url), revision)


def revisions(url: str) -> tuple[str | None, str | None]:
    """(the database's current migration, this version's head); current None: not migrated."""
    from alembic.runtime.migration import MigrationContext
    from alembic.script import ScriptDirectory
    from sqlalchemy import create_engine

    head = ScriptDirectory.from_config(alembic_config(url)).get_current_head()
    engine = create_engine(url)
    try:
        with engine.connect() as conn:
            current = MigrationContext.configure(conn).get_current_revision()
    finally:
        engine.dispose()
    return current, head
