"""All ORM models, importable from one place so Alembic sees the whole metadata."""

from gripdb.models.base import Base
from gripdb.models.data import (DatasetState, Ejector, EjectorCurvePoint, Gripper, HoldingFactor, LeakageRate,
                                RowRevision, SurfaceClass)
from gripdb.models.jobs import Dimensioning, DimensioningResult, DimensioningTask, Recalculation
from gripdb.models.parts import GeometryCache, Part, PartFile

__all__ = ["Base", "DatasetState", "Ejector", "EjectorCurvePoint", "Gripper", "HoldingFactor", "LeakageRate", "RowRevision",
           "SurfaceClass", "Part", "PartFile", "GeometryCache",
           "Dimensioning", "DimensioningResult", "DimensioningTask", "Recalculation"]
