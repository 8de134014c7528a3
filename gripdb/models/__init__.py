"""All ORM models, importable from one place so Alembic sees the whole metadata."""

from gripdb.models.base import Base
from gripdb.models.data import (DatasetState, Ejector, Gripper, HoldingFactor, LeakageRate, RowRevision,
                                SurfaceClass)

__all__ = ["Base", "DatasetState", "Ejector", "Gripper", "HoldingFactor", "LeakageRate", "RowRevision",
           "SurfaceClass"]
