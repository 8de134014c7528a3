"""Engine and session factory. SQLite (embedded default) and PostgreSQL (production, tests)."""

from __future__ import annotations

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session, sessionmaker

#: how long a SQLite statement waits for another connection's write lock
SQLITE_BUSY_TIMEOUT_S = 30


def make_engine(url: str, **kwargs) -> Engine:
    """Create an engine; ``pool_pre_ping`` so a database restart does not fail the first request
    on every pooled connection (docs/engineering.md)."""
    if url.startswith("sqlite"):
        kwargs.setdefault("connect_args", {"check_same_thread": False, "timeout": SQLITE_BUSY_TIMEOUT_S})
        engine = create_engine(url, pool_pre_ping=True, **kwargs)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn, _record):  # pragma: no cover - exercised by every SQLite test
            # foreign keys are off by default in SQLite; WAL lets readers run beside one writer
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA journal_mode=WAL")
            cur.close()

        return engine
    return create_engine(url, pool_pre_ping=True, **kwargs)


def make_session_factory(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(bind=engine, expire_on_commit=False, autoflush=False)


def is_lock_timeout(exc: OperationalError) -> bool:
    """Whether the database refused ``exc``'s statement because another transaction held a lock
    too long: SQLite's SQLITE_BUSY ("database is locked"), PostgreSQL's lock_not_available. The
    database is there, just busy: "retry", not "unreachable"."""
    orig = exc.orig
    return (getattr(orig, "sqlite_errorname", None) in ("SQLITE_BUSY", "SQLITE_LOCKED")
            or getattr(orig, "sqlstate", None) == "55P03")
