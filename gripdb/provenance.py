"""The code version a result is computed with.

The package version alone does not change between commits, so a nightly recalculation could
not tell that the computation changed. ``code_version()`` is the package version plus a digest of
the source of everything that computes a result (the numeric core, the job computation and the
load model): any edit there makes earlier results stale and cached geometry invalid."""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

from gripdb import __version__

_PACKAGE = Path(__file__).resolve().parent
COMPUTING_SOURCES = ("core", "jobs/compute.py", "loads.py")


@lru_cache(maxsize=1)
def code_version() -> str:
    digest = hashlib.sha256()
    for entry in COMPUTING_SOURCES:
        path = _PACKAGE / entry
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for file in files:
            digest.update(str(file.relative_to(_PACKAGE)).encode())
            digest.update(file.read_bytes())
    return f"{__version__}+{digest.hexdigest()[:12]}"
