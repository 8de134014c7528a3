"""Write keys: configured via ``GRIPDB_API_KEYS`` or, in the embedded default, created once and
kept in the data directory."""

from __future__ import annotations

import hmac
import os
import secrets
from pathlib import Path

from gripdb.settings import Settings

KEY_FILE = "api-key"


def ensure_api_keys(settings: Settings, *, announce: bool = True) -> list[str]:
    """The configured keys, else the key stored in ``data_dir/api-key`` (created on first start,
    mode 0600, its path printed so the operator can find it)."""
    if settings.api_key_list:
        return settings.api_key_list
    path = Path(settings.data_dir) / KEY_FILE
    if path.exists():
        key = path.read_text().strip()
        if key:
            return [key]
    path.parent.mkdir(parents=True, exist_ok=True)
    key = secrets.token_urlsafe(32)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(key + "\n")
    if announce:
        print(f"gripdb: created a write API key in {path.resolve()} (send it as X-API-Key)")
    return [key]


def key_matches(candidate: str, keys: list[str]) -> bool:
    """Constant-time comparison against every key (no early exit on the first match)."""
    ok = False
    for key in keys:
        ok |= hmac.compare_digest(candidate.encode(), key.encode())
    return ok
