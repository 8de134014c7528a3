"""One typed settings object for the service and the CLI (environment prefix ``GRIPDB_``)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

#: key of ``Session.info`` holding the geometry cache's bound in bytes: the app sets it from its
#: settings; a session without it (the command line) uses ``GRIPDB_GEOMETRY_CACHE_MAX_BYTES``
CACHE_LIMIT_INFO = "geometry_cache_max_bytes"


class Settings(BaseSettings):
    """Runtime configuration.

    ``database_url`` defaults to a SQLite file inside ``data_dir``; set
    ``GRIPDB_DATABASE_URL=postgresql+psycopg://user@host/db`` for PostgreSQL.
    ``api_keys`` are the write keys (comma-separated in the environment); when empty, the
    embedded default creates one key on first start and stores it in ``data_dir/api-key``.
    ``compute_keys`` may run the synchronous computations but write nothing (a front end's key);
    ``compute_rate_per_min`` and ``compute_concurrency`` limit each key's compute requests
    (``service.limits.ComputeLimiter``; keyless callers of the open geometry reads share one
    such limit).
    """

    model_config = SettingsConfigDict(env_prefix="GRIPDB_", extra="ignore")

    data_dir: Path = Field(default=Path("gripdb-data"))
    database_url: str | None = None
    api_keys: str = ""
    dask_address: str | None = None
    dask_workers: int | None = None
    dask_processes: bool = True
    max_body_bytes: int = 1_000_000
    max_upload_bytes: int = 200_000_000
    max_mesh_faces: int = 4_000_000
    cors_origins: str = ""
    compute_keys: str = ""
    compute_rate_per_min: int = Field(default=30, ge=1, le=1_000_000)
    compute_concurrency: int = Field(default=1, ge=1, le=1000)
    #: bound of the geometry cache table (sum of its rows' bytes); least recently used rows go first
    geometry_cache_max_bytes: int = Field(default=512 * 2**20, ge=0)

    @field_validator("api_keys", "compute_keys")
    @classmethod
    def _no_placeholder(cls, value: str, info) -> str:
        for key in _split(value):
            if key.lower() in {"changeme", "change-me", "secret", "apikey"} or len(key) < 16:
                raise ValueError(f"GRIPDB_{info.field_name.upper()} holds a placeholder or a key shorter than "
                                 "16 characters")
        return value

    @property
    def resolved_database_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'gripdb.sqlite3').resolve()}"

    @property
    def api_key_list(self) -> list[str]:
        return _split(self.api_keys)

    @property
    def compute_key_list(self) -> list[str]:
        return _split(self.compute_keys)


def _split(value: str) -> list[str]:
    return [part.strip() for part in value.split(",") if part.strip()]


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    return Settings()
