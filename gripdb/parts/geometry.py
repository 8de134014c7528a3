"""Derived geometry of stored parts, cached per (part, parameters, code version), and the
synchronous placement of one (n, d) for the placements endpoint."""

from __future__ import annotations

import logging
import pickle
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError, OperationalError
from sqlalchemy.orm import Session

from gripdb.provenance import geometry_version
from gripdb.core.geometry import pipeline
from gripdb.core.geometry.params import GeometryParams
from gripdb.errors import InvalidInput
from gripdb.models import GeometryCache, Part
from gripdb.parts import service as parts

log = logging.getLogger(__name__)


def params_for(part: Part, overrides: dict[str, Any]) -> GeometryParams:
    """The part's stored defaults (grip side, centre of mass) with the caller's overrides."""
    values = {k: v for k, v in overrides.items() if v is not None}
    values.setdefault("grip_side", part.grip_side)
    if part.center_of_mass_mm is not None:
        values.setdefault("center_of_mass_mm", tuple(part.center_of_mass_mm))
    return GeometryParams(**values)


def _cache_row(session: Session, part: Part, params: GeometryParams) -> tuple[str, GeometryCache | None]:
    """The cache key of ``part`` under ``params`` and its row, if any."""
    key = parts.params_key(params.to_dict())
    row = session.execute(select(GeometryCache).where(GeometryCache.part_id == part.id,
                                                      GeometryCache.params_key == key)).scalars().first()
    return key, row


def cached_geometry_blob(session: Session, part: Part, params: GeometryParams) -> bytes | None:
    """The pickled geometry of ``part`` under ``params`` computed by this code version, if cached."""
    _, row = _cache_row(session, part, params)
    return row.data if row is not None and row.code_version == geometry_version() else None


def store_geometry_blob(session: Session, part: Part, params: GeometryParams, blob: bytes) -> bool:
    """Cache pickled geometry, best effort: True when it was stored. A concurrent writer of the
    same key wins harmlessly. A database that refuses the write (SQLite refuses at once a
    transaction that has read and wants to write while another connection writes; found by
    fuzzing as a 503 on a GET) costs only the cache: the geometry is computed and answered."""
    try:
        with session.begin_nested():
            key, row = _cache_row(session, part, params)
            if row is not None:
                row.data, row.code_version = blob, geometry_version()
            else:
                session.add(GeometryCache(part_id=part.id, params_key=key, code_version=geometry_version(), data=blob))
    except IntegrityError:  # the same key was cached concurrently: theirs is as good
        return False
    except OperationalError as exc:
        if exc.connection_invalidated:   # the connection is gone: the request cannot commit either (503)
            raise
        log.warning("geometry of part %s not cached (%s); it will be computed again next time", part.id, exc.orig)
        return False
    return True


def analysed(session: Session, part: Part, params: GeometryParams) -> pipeline.PartGeometry:
    """The part's geometry under ``params``, from the cache or computed and cached."""
    blob = cached_geometry_blob(session, part, params)
    if blob is not None:
        return pickle.loads(blob)  # our own bytes, written below or by the job engine
    vertices, faces = parts.load_mesh(session, part)
    geometry = pipeline.analyse_part(vertices, faces, params)
    store_geometry_blob(session, part, params, pickle.dumps(geometry, protocol=pickle.HIGHEST_PROTOCOL))
    return geometry


def require_graspable(grid, diameter_mm: float) -> None:
    if not grid.feasible.any():
        raise InvalidInput(
            f"the part has no feasible cup centre for diameter {diameter_mm:g} mm "
            f"(graspable area eroded by d/2 + tolerance zone is empty)",
            errors=[{"field": "diameter_mm", "value": diameter_mm, "problem": "no graspable area for this diameter"}])


def pitch_warnings(geometry: pipeline.PartGeometry) -> list[str]:
    """A warning when the raster pitch used is coarser than the one asked for: the pitch is raised
    so the part's raster stays within ``max_raster_pixels`` (MODEL.md §6.4), and a caller who
    asked for 0.25 mm must not read the answer as resolved to 0.25 mm."""
    asked, used = float(geometry.params.pitch_mm), float(geometry.pitch_mm)
    if used <= asked * (1 + 1e-9):
        return []
    return [f"pitch_mm raised from {asked:g} to {used:g} mm: at {asked:g} mm the part's raster would exceed "
            f"max_raster_pixels ({geometry.params.max_raster_pixels}); areas and edges are resolved to {used:g} mm"]


def geometry_document(geometry: pipeline.PartGeometry, diameter_mm: float | None) -> dict[str, Any]:
    """The JSON of ``GET /v1/parts/{id}/geometry``."""
    summary = geometry.summary()
    doc = {
        "frame": {"origin_mm": [float(v) for v in geometry.frame.origin_mm],
                  "axes": [[float(v) for v in row] for row in geometry.frame.axes]},
        "grip_side": geometry.grip_side,
        "surface_area_mm2": geometry.surface_area_mm2,
        "center_of_mass_mm": [float(v) for v in geometry.center_of_mass_mm],
        "projected_area_mm2": summary["projected_area_mm2"],
        "graspable_area_mm2": summary["graspable_area_mm2"],
        "holes": summary["holes"],
        "pitch_mm": geometry.pitch_mm,
        "outline": pipeline.outline_geojson(geometry),
        "graspable": pipeline.graspable_geojson(geometry, diameter_mm),
        "parameters": geometry.params.to_dict(),
        "summary": summary,
        "warnings": pitch_warnings(geometry),
    }
    if diameter_mm is not None:
        areas = pipeline.surface_class_areas(geometry, diameter_mm)
        doc["diameter_mm"] = diameter_mm
        doc["surface_classes"] = areas
        doc["feasible_area_mm2"] = float(sum(v for k, v in areas.items() if k != "ungraspable"))
        if doc["feasible_area_mm2"] <= 0:
            raise InvalidInput(
                f"the part has no graspable area for a cup of diameter {diameter_mm:g} mm",
                errors=[{"field": "diameter_mm", "value": diameter_mm,
                         "problem": "no feasible centre with a graspable surface class"}])
    return doc


def segmentation_document(geometry, grid, cup_count: int, variants: int, start_angle_deg: float | None):
    segs = pipeline.segment_part(geometry, grid, cup_count, variants)
    if start_angle_deg is not None:
        from gripdb.core.geometry.segmentation import segment_mass_points, variant_start_angles

        # the caller's α shifts the standard variant angles α_k = k·2π/(N·P) (MODEL.md §6.7)
        feasible = grid is not None and pipeline.center_of_mass_feasible(geometry, grid)
        angles = variant_start_angles(cup_count, variants, feasible) + np.deg2rad(start_angle_deg)
        segs = [segment_mass_points(geometry.mass_points_xy_mm.astype(np.float64), cup_count,
                                    start_angle_rad=float(a), center_feasible=feasible,
                                    total_area_mm2=geometry.surface_area_mm2)
                for a in angles]
    out = []
    for s in segs:
        out.append({"start_angle_deg": float(np.rad2deg(s.start_angle_rad)),
                    "initial_points_mm": s.grasp_points_mm.tolist(), "counts": s.counts.tolist(),
                    "areas_mm2": s.areas_mm2.tolist(), "r_max_mm": s.r_max_mm.tolist(),
                    "center_disc": s.disc_radius_mm is not None, "disc_radius_mm": s.disc_radius_mm})
    return out
