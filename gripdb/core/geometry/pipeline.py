"""The geometry pipeline's entry points (docs/model.md §6.1–§6.7, §6.10).

::

    geometry = analyse_part(vertices, faces, GeometryParams())       # once per (part, params)
    grid = placement_grid(geometry, 40.0, {"plane": 0.95, "gable": 0.7})  # per diameter
    variants = segment_part(geometry, grid, n_segments=4, n_variants=3)
    points, normals = to_original(geometry, cups_xy_mm)

Everything here is array-in / array-out; :class:`PartGeometry` is a bundle of a few rasters
(≈ 25 bytes per pixel) that is cached per (part, params) and sent to workers as
:meth:`PartGeometry.to_bytes`: an npz archive of plain arrays and JSON, read back without
unpickling anything (a cache row is data, never code).
Frame coordinates are those of the grip frame: origin at the centre of mass, z towards the
gripper (docs/model.md §6.3), raster convention of :mod:`gripdb.core.types`.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import MultiPolygon

from gripdb.core.geometry import classify as _classify
from gripdb.core.geometry.frame import Frame, pca_frame_from_points, pca_frame_from_triangles
from gripdb.core.geometry.mass import SurfaceMoments, distinct_vertices, sample_surface, surface_moments
from gripdb.core.geometry.mesh_io import checked_face_areas, degenerate_area_limit
from gripdb.core.geometry.outline import mask_to_polygons, polygons_to_geojson, ring_counts
from gripdb.core.geometry.params import GeometryParams
from gripdb.core.geometry.raster import choose_raster, zbuffer
from gripdb.core.geometry.segmentation import Segmentation, segmentation_variants
from gripdb.core.geometry.surface import EXCLUSION_NAMES, SideView, edge_distance, side_view
from gripdb.core.types import SURFACE_CLASSES, UNGRASPABLE, PlacementGrid, RasterFrame
from gripdb.core.errors import InvalidInput


_MAX_FINE_PIXELS = 16_000_000   # cap of the supersampled coverage raster (edge distances)
#: format tag of :meth:`PartGeometry.to_bytes`; bytes of another format are refused, not guessed at
STORED_FORMAT = "gripdb.PartGeometry/1"
_STORED_ARRAYS = ("frame_origin_mm", "frame_axes", "pca_origin_mm", "pca_axes", "centroid_mm", "center_of_mass_mm",
                  "principal_variances_mm2", "height_mm", "normal", "exclusion", "boundary_distance_mm",
                  "gable_line", "mass_points_xy_mm", "outline_wkb", "meta_json")


class StoredGeometryError(ValueError):
    """Bytes that are not a :meth:`PartGeometry.to_bytes` archive of this format (a corrupt or
    foreign cache row, a pickle): the caller computes the geometry instead."""


@dataclass(frozen=True, eq=False)
class PartGeometry:
    """Derived geometry of one part under one :class:`GeometryParams` (docs/model.md §6.1–§6.5).

    params : GeometryParams             what produced it
    frame : Frame                       grip frame (origin = centre of mass, z towards the gripper)
    pca_frame : Frame                   the PCA frame before the grip-side choice (z = +z side)
    grip_side : str                     ``"+z"`` or ``"-z"`` of the PCA frame (resolved from ``auto``)
    side_graspable_area_mm2 : dict      graspable area seen from each side evaluated
    surface_area_mm2 : float            3D surface area of the mesh
    centroid_mm : (3,) float            area centroid, original coordinates
    center_of_mass_mm : (3,) float      centre of mass used (centroid or the caller's override)
    principal_variances_mm2 : (3,)      variances along the frame axes (decreasing)
    n_faces, n_degenerate_faces : int   input faces; zero-area faces ignored
    view : SideView                     height map, normals, exclusions, boundary distance
    outline : MultiPolygon              projected outline with holes (frame xy, mm)
    mass_points_xy_mm : (M, 2) float32  equal-mass points projected to the frame xy
    """

    params: GeometryParams
    frame: Frame
    pca_frame: Frame
    grip_side: str
    side_graspable_area_mm2: dict[str, float]
    surface_area_mm2: float
    centroid_mm: npt.NDArray[np.float64]
    center_of_mass_mm: npt.NDArray[np.float64]
    principal_variances_mm2: npt.NDArray[np.float64]
    n_faces: int
    n_degenerate_faces: int
    view: SideView
    outline: MultiPolygon
    mass_points_xy_mm: npt.NDArray[np.float32]
    extra: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ storage
    def to_bytes(self) -> bytes:
        """The geometry as an uncompressed npz archive (``np.savez``): every array as it is (the
        rasters, frames, mass points), the outline as WKB (exact doubles) and the scalars, the
        params and ``extra`` as one JSON document. Inverse: :meth:`from_bytes`. Uncompressed: the
        rasters are mostly distinct floats, so zlib saves little and costs a second per 10 M
        pixels on every cache write."""
        view, raster = self.view, self.view.raster
        meta = {"format": STORED_FORMAT, "params": self.params.to_dict(), "grip_side": self.grip_side,
                "side_graspable_area_mm2": self.side_graspable_area_mm2, "surface_area_mm2": self.surface_area_mm2,
                "n_faces": self.n_faces, "n_degenerate_faces": self.n_degenerate_faces,
                "raster": {"origin_mm": list(raster.origin_mm), "pitch_mm": raster.pitch_mm,
                           "shape": list(raster.shape)},
                "crease_angle_deg": view.crease_angle_deg, "extra": self.extra}
        arrays = {"frame_origin_mm": self.frame.origin_mm, "frame_axes": self.frame.axes,
                  "pca_origin_mm": self.pca_frame.origin_mm, "pca_axes": self.pca_frame.axes,
                  "centroid_mm": self.centroid_mm, "center_of_mass_mm": self.center_of_mass_mm,
                  "principal_variances_mm2": self.principal_variances_mm2,
                  "height_mm": view.height_mm, "normal": view.normal, "exclusion": view.exclusion,
                  "boundary_distance_mm": view.boundary_distance_mm, "gable_line": view.gable_line,
                  "mass_points_xy_mm": self.mass_points_xy_mm,
                  "outline_wkb": np.frombuffer(shapely.to_wkb(self.outline), dtype=np.uint8),
                  "meta_json": np.frombuffer(json.dumps(meta, allow_nan=False).encode(), dtype=np.uint8)}
        # Any: numpy's stub types **kwds as the arrays but also offers allow_pickle by keyword
        entries: dict[str, Any] = {name: np.asarray(value) for name, value in arrays.items()}
        buffer = io.BytesIO()
        np.savez(buffer, **entries)
        return buffer.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes) -> "PartGeometry":
        """Inverse of :meth:`to_bytes`. Reads with ``allow_pickle=False``: a payload that is not
        plain arrays (a pickle, an object array) raises :class:`StoredGeometryError` and nothing in
        it is executed; so do a missing entry, another format tag and rasters whose shapes differ
        from the recorded raster's."""
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as archive:
                if not isinstance(archive, np.lib.npyio.NpzFile) or set(archive.files) != set(_STORED_ARRAYS):
                    raise StoredGeometryError("not a stored PartGeometry archive")
                a = {name: archive[name] for name in _STORED_ARRAYS}
            meta = json.loads(a["meta_json"].tobytes().decode())
            if meta.get("format") != STORED_FORMAT:
                raise StoredGeometryError(f"stored geometry of format {meta.get('format')!r}, not {STORED_FORMAT}")
            r = meta["raster"]
            raster = RasterFrame(origin_mm=(float(r["origin_mm"][0]), float(r["origin_mm"][1])),
                                 pitch_mm=float(r["pitch_mm"]), shape=(int(r["shape"][0]), int(r["shape"][1])))
            for name in ("height_mm", "exclusion", "boundary_distance_mm", "gable_line"):
                if a[name].shape != raster.shape:
                    raise StoredGeometryError(f"{name} has shape {a[name].shape}, the raster {raster.shape}")
            if a["normal"].shape != (*raster.shape, 3):
                raise StoredGeometryError(f"normal has shape {a['normal'].shape}, the raster {raster.shape}")
            outline = shapely.from_wkb(a["outline_wkb"].tobytes())
            if not isinstance(outline, MultiPolygon):
                raise StoredGeometryError(f"the outline is a {outline.geom_type}, not a MultiPolygon")
            view = SideView(raster=raster, height_mm=a["height_mm"], normal=a["normal"], exclusion=a["exclusion"],
                            boundary_distance_mm=a["boundary_distance_mm"], gable_line=a["gable_line"],
                            crease_angle_deg=float(meta["crease_angle_deg"]))
            return cls(params=GeometryParams.from_dict(meta["params"]),
                       frame=Frame(a["frame_origin_mm"], a["frame_axes"]),
                       pca_frame=Frame(a["pca_origin_mm"], a["pca_axes"]), grip_side=str(meta["grip_side"]),
                       side_graspable_area_mm2={str(k): float(v) for k, v in meta["side_graspable_area_mm2"].items()},
                       surface_area_mm2=float(meta["surface_area_mm2"]), centroid_mm=a["centroid_mm"],
                       center_of_mass_mm=a["center_of_mass_mm"], principal_variances_mm2=a["principal_variances_mm2"],
                       n_faces=int(meta["n_faces"]), n_degenerate_faces=int(meta["n_degenerate_faces"]), view=view,
                       outline=outline, mass_points_xy_mm=a["mass_points_xy_mm"], extra=dict(meta["extra"]))
        except StoredGeometryError:
            raise
        except (ValueError, KeyError, TypeError, IndexError, OSError, EOFError, zipfile.BadZipFile,
                shapely.errors.GEOSException, InvalidInput) as exc:
            raise StoredGeometryError(f"not a stored PartGeometry ({type(exc).__name__}: {exc})") from None

    # ------------------------------------------------------------------ shortcuts
    @property
    def raster(self) -> RasterFrame:
        return self.view.raster

    @property
    def pitch_mm(self) -> float:
        return float(self.view.raster.pitch_mm)

    @property
    def graspable(self) -> npt.NDArray[np.bool_]:
        """(H, W) bool graspable area (docs/model.md §6.5) at the params' edge margin."""
        return self.view.graspable(self.params.edge_margin_mm)

    @property
    def projected_area_mm2(self) -> float:
        """Area of the covered raster (projection into the grip plane)."""
        return float(self.view.covered.sum()) * self.pitch_mm**2

    @property
    def outline_area_mm2(self) -> float:
        return float(self.outline.area)

    @property
    def graspable_area_mm2(self) -> float:
        return float(self.graspable.sum()) * self.pitch_mm**2

    @property
    def hole_count(self) -> int:
        return ring_counts(self.outline)[1]

    def summary(self) -> dict[str, Any]:
        """JSON-able numbers of the analysis (for an API response / provenance)."""
        ex = self.view.exclusion
        p2 = self.pitch_mm**2
        return {
            "surface_area_mm2": self.surface_area_mm2,
            "projected_area_mm2": self.projected_area_mm2,
            "outline_area_mm2": self.outline_area_mm2,
            "graspable_area_mm2": self.graspable_area_mm2,
            "center_of_mass_mm": [float(v) for v in self.center_of_mass_mm],
            "centroid_mm": [float(v) for v in self.centroid_mm],
            "frame_axes": [[float(v) for v in row] for row in self.frame.axes],
            "grip_side": self.grip_side,
            "side_graspable_area_mm2": dict(self.side_graspable_area_mm2),
            "pitch_mm": self.pitch_mm,
            "raster_shape": list(self.raster.shape),
            "outer_boundaries": ring_counts(self.outline)[0],
            "holes": self.hole_count,
            "n_faces": self.n_faces,
            "n_degenerate_faces": self.n_degenerate_faces,
            "gable_crease_angle_deg": self.view.crease_angle_deg,
            "excluded_area_mm2": {name: float((ex == code).sum()) * p2
                                  for code, name in EXCLUSION_NAMES.items() if name != "uncovered"},
        }


# ---------------------------------------------------------------------------------- analysis
@dataclass(frozen=True, eq=False)
class _Framed:
    """A mesh in its PCA frame with the raster it is projected on (§6.2–§6.4 up to the z-buffer).

    faces : (F, 3) int64 and areas : (F,) float mm² without the degenerate faces (n_degenerate);
    tri : (F, 3, 3) float mm original corners; tri_f : the same in the PCA frame; vertex_points :
    (V, 3) the distinct vertices under ``mass_model="vertices"``, else None."""

    faces: npt.NDArray[np.int64]
    areas: npt.NDArray[np.float64]
    n_degenerate: int
    tri: npt.NDArray[np.float64]
    moments: SurfaceMoments
    pca: Frame
    variances: npt.NDArray[np.float64]
    centroid_mm: npt.NDArray[np.float64]
    vertex_points: npt.NDArray[np.float64] | None
    tri_f: npt.NDArray[np.float64]
    raster: RasterFrame


def _frame_and_raster(vertices: npt.ArrayLike, faces: npt.ArrayLike, params: GeometryParams) -> _Framed:
    """§6.2 mass moments, §6.3 PCA frame and the §6.4 raster of a mesh; an asked pitch below the
    part's floor is refused here (:meth:`GeometryParams.pitch_below_floor`)."""
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces)
    areas, extent = checked_face_areas(vertices, faces)
    faces = faces.astype(np.int64, copy=False)
    good = areas > degenerate_area_limit(extent)
    n_degenerate = int((~good).sum())
    if n_degenerate:
        faces, areas = faces[good], areas[good]
    tri = vertices[faces]                                        # (F, 3, 3)

    # §6.2 mass and §6.3 frame
    moments = surface_moments(tri, areas)
    override = None if params.center_of_mass_mm is None else np.asarray(params.center_of_mass_mm, dtype=float)
    pts3 = None
    if params.mass_model == "vertices":
        pts3 = distinct_vertices(vertices, faces)
        pca, variances = pca_frame_from_points(pts3, origin_mm=override)
        centroid = pts3.mean(axis=0)
        tri_f = pca.to_frame(tri)
    else:
        pca, variances, tri_f = pca_frame_from_triangles(tri, areas, moments.centroid_mm, moments.covariance_mm2,
                                                         origin_mm=override)
        centroid = moments.centroid_mm

    # §6.4 projection: the raster of the part's box in the PCA frame
    lo = np.array([tri_f[..., 0].min(), tri_f[..., 1].min()])
    hi = np.array([tri_f[..., 0].max(), tri_f[..., 1].max()])
    raster = choose_raster(lo, hi, params.pitch_mm, params.max_raster_pixels)
    # raised only if the asked pitch did not fit: the raised pitch is then the part's floor
    refused = params.pitch_below_floor(raster.pitch_mm)
    if refused is not None:
        raise refused
    return _Framed(faces=faces, areas=areas, n_degenerate=n_degenerate, tri=tri, moments=moments, pca=pca,
                   variances=np.asarray(variances, dtype=float), centroid_mm=np.asarray(centroid, dtype=float),
                   vertex_points=pts3, tri_f=tri_f, raster=raster)


def part_raster(vertices: npt.ArrayLike, faces: npt.ArrayLike, params: GeometryParams | None = None) -> RasterFrame:
    """The raster :func:`analyse_part` would project the mesh on (docs/model.md §6.4), found
    without the z-buffer and what follows: a check of ``params`` against the part before a job
    runs. Raises :class:`InvalidInput` (field ``pitch_mm``, limit ``{"ge": floor,
    "max_raster_pixels": …}``) for an asked pitch below the part's floor, as :func:`analyse_part`
    does, and for meshes :func:`~gripdb.core.geometry.mesh_io.validate_mesh_arrays` rejects."""
    return _frame_and_raster(vertices, faces, params or GeometryParams()).raster


def analyse_part(vertices: npt.ArrayLike, faces: npt.ArrayLike, params: GeometryParams | None = None) -> PartGeometry:
    """Run docs/model.md §6.2–§6.5 on a mesh.

    vertices : (V, 3) float mm (original coordinates); faces : (F, 3) int indices.
    Returns a :class:`PartGeometry`. Raises :class:`InvalidInput` for meshes
    :func:`~gripdb.core.geometry.mesh_io.validate_mesh_arrays` rejects and for a pitch below the
    part's floor (:func:`part_raster`).
    """
    params = params or GeometryParams()
    framed = _frame_and_raster(vertices, faces, params)
    faces, moments, pca, raster, tri_f = framed.faces, framed.moments, framed.pca, framed.raster, framed.tri_f
    mass_pts = (framed.vertex_points if framed.vertex_points is not None
                else sample_surface(framed.tri, framed.areas, params.mass_points, params.seed))
    com = pca.origin_mm.copy()
    centroid, variances, n_degenerate = framed.centroid_mm, framed.variances, framed.n_degenerate
    del framed    # the original corners (F, 3, 3) are not needed past here
    zbuf = zbuffer(tri_f, raster)
    h, w = raster.shape
    factor = max(1, min(params.edge_supersample, int(np.sqrt(_MAX_FINE_PIXELS / (h * w)))))
    edge = edge_distance(tri_f, raster, factor) if factor > 1 else None
    fn = np.cross(tri_f[:, 1] - tri_f[:, 0], tri_f[:, 2] - tri_f[:, 0])
    norm = np.linalg.norm(fn, axis=1, keepdims=True)
    fn = np.divide(fn, norm, out=np.zeros_like(fn), where=norm > 0)   # slivers: no normal, never graspable
    del tri_f

    sides = ("+z", "-z") if params.grip_side == "auto" else (params.grip_side,)
    views = {s: side_view(zbuf, fn, raster, s, params, edge_distance_mm=edge) for s in sides}
    areas_by_side = {s: float(v.graspable(params.edge_margin_mm).sum()) * raster.pitch_mm**2
                     for s, v in views.items()}
    if params.grip_side == "auto":
        a_plus, a_minus = areas_by_side["+z"], areas_by_side["-z"]
        tie = params.auto_side_tie_rel * max(a_plus, a_minus)
        side = "-z" if a_minus > a_plus + tie else "+z"
    else:
        side = params.grip_side
    view = views[side]
    frame = pca if side == "+z" else pca.flipped()

    outline = mask_to_polygons(view.covered, view.raster, simplify_mm=params.outline_simplify_mm,
                               min_ring_area_mm2=params.min_ring_area_mm2)
    mass_xy = frame.to_frame(mass_pts)[:, :2].astype(np.float32)
    return PartGeometry(
        params=params, frame=frame, pca_frame=pca, grip_side=side, side_graspable_area_mm2=areas_by_side,
        surface_area_mm2=moments.area_mm2, centroid_mm=centroid, center_of_mass_mm=com,
        principal_variances_mm2=variances, n_faces=int(len(faces)) + n_degenerate,
        n_degenerate_faces=n_degenerate, view=view, outline=outline, mass_points_xy_mm=mass_xy,
    )


# ------------------------------------------------------------------------- per diameter
def _check_diameter(diameter_mm: float) -> float:
    try:
        d = float(diameter_mm)
    except (TypeError, ValueError):
        d = float("nan")
    if not (np.isfinite(d) and d > 0):
        raise InvalidInput("diameter_mm must be a finite number > 0",
                           errors=[{"field": "diameter_mm", "value": repr(diameter_mm), "problem": "must be > 0"}])
    return d


def feasible_centres(geometry: PartGeometry, diameter_mm: float, params: GeometryParams | None = None
                     ) -> npt.NDArray[np.bool_]:
    """(H, W) bool: centres where a cup of ``diameter_mm`` fits the graspable area
    (eroded by d/2 + tolerance zone, docs/model.md §6.5), regardless of surface class."""
    params = params or geometry.params
    return geometry.view.feasible(params.feasible_clearance_mm(_check_diameter(diameter_mm)))


def surface_class_map(geometry: PartGeometry, diameter_mm: float, params: GeometryParams | None = None,
                      where: npt.NDArray[np.bool_] | None = None) -> npt.NDArray[np.int8]:
    """(H, W) int8 class code (``SURFACE_CLASSES`` index, -1 ungraspable) of a cup of
    ``diameter_mm`` centred at each pixel of ``where`` (default: the feasible centres). §6.6."""
    params = params or geometry.params
    d = _check_diameter(diameter_mm)
    if where is None:
        where = feasible_centres(geometry, d, params)
    v = geometry.view
    return _classify.classify_surface(v.height_mm, v.covered, v.gable_line, geometry.pitch_mm, d, params, where=where)


def surface_class_areas(geometry: PartGeometry, diameter_mm: float, params: GeometryParams | None = None,
                        class_map: npt.NDArray[np.int8] | None = None) -> dict[str, float]:
    """Area (mm², projected) of the feasible centres of ``diameter_mm`` in each surface class,
    plus ``"ungraspable"`` for feasible-by-size centres of class -1 (docs/model.md §6.6)."""
    params = params or geometry.params
    feas = feasible_centres(geometry, diameter_mm, params)
    cls = surface_class_map(geometry, diameter_mm, params, where=feas) if class_map is None else class_map
    return _class_areas(cls, feas, geometry.pitch_mm)


def _class_areas(cls: npt.NDArray[np.int8], feas: npt.NDArray[np.bool_], pitch_mm: float) -> dict[str, float]:
    """Area (mm²) of the centres ``feas`` (H, W) in each class of ``cls`` (H, W), and ungraspable."""
    p2 = pitch_mm**2
    out = {name: float(((cls == k) & feas).sum()) * p2 for k, name in enumerate(SURFACE_CLASSES)}
    out["ungraspable"] = float(((cls == UNGRASPABLE) & feas).sum()) * p2
    return out


def placement_grid(geometry: PartGeometry, diameter_mm: float, ngoi_by_class: dict[str, float],
                   params: GeometryParams | None = None, *,
                   class_map: npt.NDArray[np.int8] | None = None) -> PlacementGrid:
    """The GA's view of the part for one cup diameter (docs/model.md §6.5–§6.6, §1).

    ngoi_by_class : nGOI of the gripper per surface class name; a class without an entry (or
    with nGOI 0) is not graspable for this gripper (docs/model.md §1).
    params : per-diameter parameters (tolerance zone, curvature and gable settings); the
    raster-level ones are those the geometry was analysed with. Default ``geometry.params``.
    class_map : (H, W) int8 surface classes of this diameter already computed on a superset of
    the feasible centres (:func:`footprint_grid`'s ``surface_class``), so the footprints are not
    classified twice; a pixel's class does not depend on where else the classifier runs.

    Returns a :class:`~gripdb.core.types.PlacementGrid` whose ``feasible`` = fits by size AND
    has a graspable class AND that class has nGOI > 0. ``extra`` holds
    ``class_areas_mm2`` (by size-feasible centres), ``classes_without_ngoi`` (classes present
    but missing from ``ngoi_by_class``), ``classes_not_detectable`` (keys of ``ngoi_by_class``
    the classifier never assigns, e.g. user-added classes; ignored) and ``size_feasible_area_mm2``.
    """
    params = params or geometry.params
    d = _check_diameter(diameter_mm)
    return _grid(geometry, d, ngoi_by_class, params, feasible_centres(geometry, d, params), class_map)


def footprint_grid(geometry: PartGeometry, diameter_mm: float, ngoi_by_class: dict[str, float],
                   params: GeometryParams | None = None) -> PlacementGrid:
    """The grid a perturbed cup is judged on (docs/model.md §6.9): as :func:`placement_grid`, but
    a centre fits by size when the cup's footprint lies in the graspable area, i.e. the graspable
    area eroded by d/2 only (:meth:`GeometryParams.footprint_clearance_mm`). The tolerance zone
    the placement keeps on top is the margin for exactly that placement error; judging a
    perturbed cup by it again would count a cup moved 1 mm inside that margin as off the part.
    Its feasible set contains :func:`placement_grid`'s."""
    params = params or geometry.params
    d = _check_diameter(diameter_mm)
    return _grid(geometry, d, ngoi_by_class, params, geometry.view.feasible(params.footprint_clearance_mm(d)), None)


def _grid(geometry: PartGeometry, d: float, ngoi_by_class: dict[str, float], params: GeometryParams,
          feas_size: npt.NDArray[np.bool_], class_map: npt.NDArray[np.int8] | None) -> PlacementGrid:
    """A placement grid of diameter ``d`` whose centres fit by size at ``feas_size`` (H, W)."""
    # The surface-class table is extensible (users add classes and their nGOI), but the
    # classifier recognises only SURFACE_CLASSES: no footprint is ever of another class, so its
    # nGOI never applies. Listed in ``extra``, not refused: refusing would make every gripper
    # with such a row unusable for placement and dimensioning.
    undetectable = sorted(str(k) for k in ngoi_by_class if k not in SURFACE_CLASSES)
    table = np.zeros(len(SURFACE_CLASSES) + 1)        # last slot: class -1
    for k, name in enumerate(SURFACE_CLASSES):
        value = ngoi_by_class.get(name)
        if value is None:
            continue
        value = float(value)
        if not (np.isfinite(value) and value >= 0):
            raise InvalidInput(f"nGOI of {name} must be finite and >= 0",
                               errors=[{"field": f"ngoi_by_class.{name}", "value": repr(value), "problem": ">= 0"}])
        table[k] = value
    if class_map is None:
        cls = surface_class_map(geometry, d, params, where=feas_size)
    else:
        cls = np.where(feas_size, np.asarray(class_map, dtype=np.int8), np.int8(UNGRASPABLE)).astype(np.int8)
    ngoi = table[np.where(cls >= 0, cls, len(SURFACE_CLASSES))]
    ngoi = np.where(feas_size, ngoi, 0.0)
    feasible = feas_size & (cls >= 0) & (ngoi > 0)
    p2 = geometry.pitch_mm**2
    areas = _class_areas(cls, feas_size, geometry.pitch_mm)
    missing = [name for name in SURFACE_CLASSES if areas[name] > 0 and name not in ngoi_by_class]
    return PlacementGrid(
        frame=geometry.raster, feasible=feasible, ngoi=ngoi, surface_class=cls, diameter_mm=d,
        center_of_mass_xy_mm=(0.0, 0.0),
        extra={"class_areas_mm2": areas, "classes_without_ngoi": missing, "classes_not_detectable": undetectable,
               "size_feasible_area_mm2": float(feas_size.sum()) * p2,
               "feasible_area_mm2": float(feasible.sum()) * p2},
    )


def center_of_mass_feasible(geometry: PartGeometry, grid_or_mask: PlacementGrid | npt.ArrayLike) -> bool:
    """Whether the centre of mass (frame origin) is a feasible centre of ``grid`` (§6.7)."""
    mask = grid_or_mask.feasible if isinstance(grid_or_mask, PlacementGrid) else np.asarray(grid_or_mask, bool)
    raster = geometry.raster
    ij = np.rint((0.0 - np.asarray(raster.origin_mm)) / raster.pitch_mm).astype(int)[::-1]
    if not (0 <= ij[0] < raster.shape[0] and 0 <= ij[1] < raster.shape[1]):
        return False
    return bool(mask[ij[0], ij[1]])


def segment_part(geometry: PartGeometry, grid_or_mask: PlacementGrid | npt.ArrayLike | None, n_segments: int,
                 n_variants: int = 1) -> list[Segmentation]:
    """docs/model.md §6.7 on the part's mass points; the centre disc is used when the centre of
    mass is feasible in ``grid_or_mask`` (None: never)."""
    feasible = False if grid_or_mask is None else center_of_mass_feasible(geometry, grid_or_mask)
    return segmentation_variants(geometry.mass_points_xy_mm.astype(np.float64), n_segments, n_variants,
                                 center_xy_mm=(0.0, 0.0), center_feasible=feasible,
                                 total_area_mm2=geometry.surface_area_mm2)


# ---------------------------------------------------------------------------- back to the part
def to_original(geometry: PartGeometry, frame_xy_mm: npt.ArrayLike
                ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Surface points and normals under frame xy positions, in original coordinates (§6.10).

    frame_xy_mm : (n, 2) cup centres in the grip frame.
    Returns points (n, 3) on the touched surface (bilinear height of the surrounding covered
    pixels) and unit normals (n, 3) pointing from the part towards the gripper, both in the
    caller's original coordinates. A position off the covered area takes the nearest covered
    pixel's height and normal.
    """
    xy = np.asarray(frame_xy_mm, dtype=np.float64).reshape(-1, 2)
    v = geometry.view
    raster = v.raster
    h, w = raster.shape
    fx = (xy[:, 0] - raster.origin_mm[0]) / raster.pitch_mm
    fy = (xy[:, 1] - raster.origin_mm[1]) / raster.pitch_mm
    j0 = np.clip(np.floor(fx).astype(int), 0, w - 2)
    i0 = np.clip(np.floor(fy).astype(int), 0, h - 2)
    tx = np.clip(fx - j0, 0.0, 1.0)
    ty = np.clip(fy - i0, 0.0, 1.0)
    covered = v.covered
    height = np.nan_to_num(v.height_mm.astype(np.float64))
    normal = v.normal.astype(np.float64)
    z = np.zeros(len(xy))
    nrm = np.zeros((len(xy), 3))
    wsum = np.zeros(len(xy))
    for di, dj, wt in ((0, 0, (1 - tx) * (1 - ty)), (0, 1, tx * (1 - ty)), (1, 0, (1 - tx) * ty), (1, 1, tx * ty)):
        ii, jj = i0 + di, j0 + dj
        c = covered[ii, jj] * wt
        z += c * height[ii, jj]
        nrm += c[:, None] * normal[ii, jj]
        wsum += c
    missing = wsum <= 1e-12
    if missing.any():
        from scipy import ndimage

        _, (ni, nj) = ndimage.distance_transform_edt(~covered, return_indices=True)
        ij = raster.to_index(xy[missing])
        si, sj = ni[ij[:, 0], ij[:, 1]], nj[ij[:, 0], ij[:, 1]]
        z[missing] = height[si, sj]
        nrm[missing] = normal[si, sj]
        wsum[missing] = 1.0
    z /= wsum
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    pts = geometry.frame.to_original(np.column_stack([xy, z]))
    normals = geometry.frame.vectors_to_original(nrm)
    return pts, normals


# ------------------------------------------------------------------------------------ GeoJSON
def outline_geojson(geometry: PartGeometry) -> dict[str, Any]:
    """GeoJSON Feature of the projected outline with holes (grip frame xy, mm)."""
    outer, holes = ring_counts(geometry.outline)
    return polygons_to_geojson(geometry.outline, {"kind": "outline", "frame": "grip", "units": "mm",
                                                  "area_mm2": geometry.outline_area_mm2,
                                                  "outer_boundaries": outer, "holes": holes})


def graspable_geojson(geometry: PartGeometry, diameter_mm: float | None = None,
                      params: GeometryParams | None = None) -> dict[str, Any]:
    """GeoJSON FeatureCollection (grip frame xy, mm): the graspable area and, for a diameter,
    the feasible centres in each surface class (docs/model.md §6.5–§6.6)."""
    params = params or geometry.params
    feats = [polygons_to_geojson(mask_to_polygons(geometry.graspable, geometry.raster,
                                                  simplify_mm=params.outline_simplify_mm),
                                 {"kind": "graspable", "area_mm2": geometry.graspable_area_mm2,
                                  "edge_margin_mm": params.edge_margin_mm})]
    if diameter_mm is not None:
        d = _check_diameter(diameter_mm)
        feas = feasible_centres(geometry, d, params)
        cls = surface_class_map(geometry, d, params, where=feas)
        p2 = geometry.pitch_mm**2
        for k, name in [(k, n) for k, n in enumerate(SURFACE_CLASSES)] + [(UNGRASPABLE, "ungraspable")]:
            m = feas & (cls == k)
            if m.any():
                feats.append(polygons_to_geojson(
                    mask_to_polygons(m, geometry.raster, simplify_mm=params.outline_simplify_mm),
                    {"kind": "feasible_centres", "surface_class": name, "diameter_mm": d,
                     "area_mm2": float(m.sum()) * p2}))
    return {"type": "FeatureCollection", "features": feats,
            "properties": {"frame": "grip", "units": "mm"}}
