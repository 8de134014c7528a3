"""gripdb: energy-efficient dimensioning of vacuum (suction-cup) gripping systems.

The package splits into the domain (ORM models, repositories, services) and the numeric
core in :mod:`gripdb.core`, which imports neither FastAPI nor SQLAlchemy.
"""

from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("gripdb")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+source"

__all__ = ["__version__"]
