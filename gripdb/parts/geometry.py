"""Derived geometry of stored parts, cached per (part, parameters, code version), and the
synchronous placement of one (n, d) for the placements endpoint."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from sqlalchemy import delete, select, update
from sqlalchemy.exc import IntegrityError, OperationalError
from sqlalchemy.orm import Session

from gripdb.provenance import geometry_version
from gripdb.core.geometry import pipeline
from gripdb.core.geometry.params import GeometryParams
from gripdb.errors import InvalidInput
from gripdb.models import GeometryCache, Part
from gripdb.models.base import utcnow
from gripdb.parts import service as parts
from gripdb.settings import CACHE_LIMIT_INFO, get_settings

log = logging.getLogger(__name__)


def params_for(part: Part, overrides: dict[str, Any]) -> GeometryParams:
    """The part's stored defaults (grip side, centre of mass) with the caller's overrides."""
    values = {k: v for k, v in overrides.items() if v is not None}
    values.setdefault("grip_side", part.grip_side)
    if part.center_of_mass_mm is not None:
        values.setdefault("center_of_mass_mm", tuple(part.center_of_mass_mm))
    return GeometryParams(**values)


def cache_max_bytes(session: Session) -> int:
    """Bound on the summed ``size_bytes`` of every geometry cache row of the database."""
    limit = session.info.get(CACHE_LIMIT_INFO)
    return get_settings().geometry_cache_max_bytes if limit is None else int(limit)


def _cache_row(session: Session, part: Part, params: GeometryParams) -> tuple[str, GeometryCache | None]:
    """The cache key of ``part`` under ``params`` and its row, if any."""
    key = parts.params_key(params.to_dict())
    row = session.execute(select(GeometryCache).where(GeometryCache.part_id == part.id,
                                                      GeometryCache.params_key == key)).scalars().first()
    return key, row


#: longest wait for the lock that marking a cache row used needs (a best-effort write)
_TOUCH_LOCK_TIMEOUT_MS = 1000


def _touch(session: Session, row_id: int) -> None:
    """Mark a cache row used now (the eviction order), best effort, in a short transaction of its
    own: in the request's transaction the row lock would be held until that request ends, and
    concurrent placements of the same part (seconds of GA each) would queue behind one another
    on it. Waits at most :data:`_TOUCH_LOCK_TIMEOUT_MS` for the lock (a SQLite file another
    connection is writing, a row a transaction is rewriting), then leaves the older time."""
    bind = session.get_bind()
    try:
        with bind.connect() as conn:
            sqlite = conn.dialect.name == "sqlite"
            if sqlite:
                busy_timeout_ms = int(conn.exec_driver_sql("PRAGMA busy_timeout").scalar())
                conn.exec_driver_sql(f"PRAGMA busy_timeout = {_TOUCH_LOCK_TIMEOUT_MS}")
            else:
                conn.exec_driver_sql(f"SET LOCAL lock_timeout = {_TOUCH_LOCK_TIMEOUT_MS}")
            try:
                conn.execute(update(GeometryCache).where(GeometryCache.id == row_id).values(last_used_at=utcnow()))
                conn.commit()
            finally:
                if sqlite:   # the pooled connection's own timeout again
                    conn.rollback()
                    conn.exec_driver_sql(f"PRAGMA busy_timeout = {busy_timeout_ms}")
                    conn.commit()
    except OperationalError as exc:
        log.warning("geometry cache row %s not marked used (%s)", row_id, exc.orig)


def _cached(session: Session, part: Part, params: GeometryParams) -> tuple[bytes, pipeline.PartGeometry] | None:
    """The cached bytes of ``part`` under ``params`` by this code version and the geometry they
    decode to, or None. Bytes that do not decode (a row of another format, a pickle, tampered
    with) are a miss: they are read with ``allow_pickle=False`` and never executed."""
    _, row = _cache_row(session, part, params)
    if row is None or row.code_version != geometry_version():
        return None
    try:
        geometry = pipeline.PartGeometry.from_bytes(row.data)
    except pipeline.StoredGeometryError as exc:
        log.warning("geometry cache row %s of part %s ignored: %s", row.id, part.id, exc)
        return None
    _touch(session, row.id)
    return row.data, geometry


def cached_geometry_blob(session: Session, part: Part, params: GeometryParams) -> bytes | None:
    """The stored geometry (:meth:`~gripdb.core.geometry.pipeline.PartGeometry.to_bytes`) of
    ``part`` under ``params`` computed by this code version, if cached and readable."""
    cached = _cached(session, part, params)
    return None if cached is None else cached[0]


def _evict(session: Session, limit_bytes: int) -> None:
    """Delete the least recently used rows until the rows left sum to at most ``limit_bytes``."""
    rows = session.execute(select(GeometryCache.id, GeometryCache.size_bytes)
                           .order_by(GeometryCache.last_used_at.desc(), GeometryCache.id.desc())).all()
    kept, evicted = 0, []
    for row_id, size in rows:
        if kept + size <= limit_bytes:
            kept += size
        else:
            evicted.append(row_id)
    if evicted:
        session.execute(delete(GeometryCache).where(GeometryCache.id.in_(evicted)))
        log.info("geometry cache: %d least recently used rows evicted (bound %d bytes)", len(evicted), limit_bytes)


def store_geometry_blob(session: Session, part: Part, params: GeometryParams, blob: bytes) -> bool:
    """Cache stored geometry bytes, best effort: True when they were stored. The least recently
    used rows are evicted so that the cache stays within :func:`cache_max_bytes`; bytes larger
    than the whole bound are not stored. A concurrent writer of the same key wins harmlessly. A
    database that refuses the write (SQLite refuses at once a transaction that has read and wants
    to write while another connection writes) costs only
    the cache: the geometry is computed and answered."""
    limit = cache_max_bytes(session)
    if len(blob) > limit:
        log.info("geometry of part %s (%d bytes) not cached: above the cache bound of %d bytes",
                 part.id, len(blob), limit)
        return False
    try:
        with session.begin_nested():
            key, row = _cache_row(session, part, params)
            if row is not None:
                row.data, row.code_version, row.size_bytes, row.last_used_at = blob, geometry_version(), len(blob), utcnow()
            else:
                session.add(GeometryCache(part_id=part.id, params_key=key, code_version=geometry_version(), data=blob,
                                          size_bytes=len(blob), last_used_at=utcnow()))
            session.flush()
            _evict(session, limit)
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
    cached = _cached(session, part, params)
    if cached is not None:
        return cached[1]
    vertices, faces = parts.load_mesh(session, part)
    geometry = pipeline.analyse_part(vertices, faces, params)
    store_geometry_blob(session, part, params, geometry.to_bytes())
    return geometry


def check_params(session: Session, part: Part, params: GeometryParams) -> None:
    """Refuse, before any analysis runs, ``params`` that :func:`analysed` would refuse only after
    reading the mesh: an asked pitch below the part's floor (docs/model.md §6.4), by the rule the
    geometry endpoints apply (:func:`~gripdb.core.geometry.pipeline.part_raster`). Costs loading
    the mesh and its PCA frame (0.4–0.6 s for the example door), so it runs only for an asked
    pitch: the default is raised to the floor, never refused."""
    if not params.pitch_is_asked:
        return
    vertices, faces = parts.load_mesh(session, part)
    pipeline.part_raster(vertices, faces, params)


def require_graspable(grid, diameter_mm: float) -> None:
    if not grid.feasible.any():
        raise InvalidInput(
            f"the part has no feasible cup centre for diameter {diameter_mm:g} mm "
            f"(graspable area eroded by d/2 + tolerance zone is empty)",
            errors=[{"field": "diameter_mm", "value": diameter_mm, "problem": "no graspable area for this diameter"}])


def pitch_warnings(geometry: pipeline.PartGeometry) -> list[str]:
    """A warning when the raster pitch used is coarser than the one asked for: the pitch is raised
    so the part's raster stays within ``max_raster_pixels`` (docs/model.md §6.4), and a caller who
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

        # the caller's α shifts the standard variant angles α_k = k·2π/(N·P) (docs/model.md §6.7)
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
