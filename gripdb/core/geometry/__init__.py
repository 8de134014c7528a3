"""Geometry pipeline (docs/model.md §6.1–§6.7, §6.10): mesh in -> frame, height map, graspable
area, surface classes, segmentation.

Public API::

    load_mesh(data, file_type, units="mm", max_faces=4_000_000) -> (vertices (V,3) mm, faces (F,3))
    load_mesh_in_subprocess(data, file_type, units, max_faces, *, memory_limit_bytes, timeout_s)
    sha256_hex(data) -> str
    GeometryParams(...)                                   frozen, hashable, to_dict()/from_dict()
    analyse_part(vertices, faces, params) -> PartGeometry
    placement_grid(geometry, diameter_mm, ngoi_by_class, params=None) -> PlacementGrid
    feasible_centres(geometry, diameter_mm) -> (H,W) bool
    footprint_grid(geometry, diameter_mm, ngoi_by_class, params=None) -> PlacementGrid   (§6.9)
    surface_class_map(geometry, diameter_mm) -> (H,W) int8
    surface_class_areas(geometry, diameter_mm) -> {class: mm²}
    segment_part(geometry, grid, n_segments, n_variants) -> [Segmentation]
    to_original(geometry, frame_xy) -> (points (n,3), normals (n,3)) original coordinates
    outline_geojson(geometry) / graspable_geojson(geometry, diameter_mm=None)
    build_car_door() -> (vertices, faces);  example_part_stl_bytes() -> bytes
"""

from gripdb.core.geometry.mesh_io import (
    SUPPORTED_FILE_TYPES,
    UNIT_TO_MM,
    load_mesh,
    load_mesh_in_subprocess,
    sha256_hex,
    validate_mesh_arrays,
)
from gripdb.core.geometry.params import GeometryParams
from gripdb.core.geometry.pipeline import (
    PartGeometry,
    analyse_part,
    center_of_mass_feasible,
    feasible_centres,
    footprint_grid,
    graspable_geojson,
    outline_geojson,
    placement_grid,
    segment_part,
    surface_class_areas,
    surface_class_map,
    to_original,
)
from gripdb.core.geometry.example_part import build_car_door, example_part_stl_bytes
from gripdb.core.geometry.segmentation import (
    Segmentation,
    segment_mass_points,
    segmentation_variants,
    variant_start_angles,
)

__all__ = [
    "SUPPORTED_FILE_TYPES",
    "UNIT_TO_MM",
    "GeometryParams",
    "PartGeometry",
    "Segmentation",
    "analyse_part",
    "build_car_door",
    "center_of_mass_feasible",
    "feasible_centres",
    "footprint_grid",
    "graspable_geojson",
    "example_part_stl_bytes",
    "load_mesh",
    "load_mesh_in_subprocess",
    "outline_geojson",
    "placement_grid",
    "segment_mass_points",
    "segment_part",
    "segmentation_variants",
    "sha256_hex",
    "surface_class_areas",
    "surface_class_map",
    "to_original",
    "validate_mesh_arrays",
    "variant_start_angles",
]
