"""Response bodies of the parts (``/v1/parts``): the stored part, its geometry (docs/model.md
§6.1–6.6), segmentation (§6.7) and a synchronous placement (§6.8). Lengths in mm, areas in mm²,
coordinates in the part's grip frame (PCA) unless a field says otherwise."""

from __future__ import annotations

import dataclasses
import datetime as dt
import typing
from enum import StrEnum
from typing import Any, Literal

from pydantic import Field, create_model

from gripdb.core.geometry.params import GeometryParams
from gripdb.core.types import SURFACE_CLASSES
from service.schemas import Document, Output, Page

#: the surface geometries of docs/model.md §1 (the surface-classes table's names), from the core's list
SurfaceClass = StrEnum("SurfaceClass", {name.upper(): name for name in SURFACE_CLASSES})
SurfaceClass.__doc__ = "A surface geometry of docs/model.md §1 (the surface-classes table's names)."


# --------------------------------------------------------------------------------------------
# placement
# --------------------------------------------------------------------------------------------

class PlacedCup(Document):
    """One cup of a placement (docs/model.md §6.10)."""

    frame_xy_mm: list[float] = Field(description="(x, y) in the part's grip frame (PCA), mm")
    position_mm: list[float] = Field(description="(x, y, z) on the part, in the mesh's coordinates, mm")
    normal: list[float] = Field(description="unit surface normal at the cup, mesh coordinates")
    surface_class: SurfaceClass | None = Field(description="the class under the cup (null: none graspable)")
    ngoi: float = Field(description="holding factor nGOI of the gripper on that class")


class Placement(Document):
    """The constrained GA's placement of n cups of one diameter (docs/model.md §6.8): the cups,
    the objectives f1 (balance about the centre of mass), f2 (spread), f3 (nGOI), their weighted
    fitness, and why it is infeasible when it is."""

    cups: list[PlacedCup]
    f1: float | None
    f2: float | None
    f3: float | None
    fitness: float | None
    feasible: bool
    reason: str | None = Field(description="why no feasible placement was found (null when feasible)")
    variant: int = Field(description="the segmentation variant the placement started from")
    evaluations: int = Field(description="fitness evaluations the GA spent")
    generations: int
    diameter_mm: float
    clearance_mm: float



class PartOut(Output):
    id: int
    name: str
    sha256: str
    file_type: str
    units: str
    size_bytes: int
    face_count: int
    vertex_count: int
    roughness_rz_um: float | None
    mass_kg: float | None
    center_of_mass_mm: list[float] | None
    grip_side: str
    created_at: dt.datetime


class PartPage(Page[PartOut]):
    """A page of stored parts."""


def _as_json(annotation: Any) -> Any:
    """A dataclass field's type as JSON carries it, without its None: a tuple is an array."""
    if typing.get_origin(annotation) is tuple:
        return list[float]
    if any(typing.get_origin(a) is tuple for a in typing.get_args(annotation)):
        return list[float]
    return annotation


def _geometry_parameters_model() -> type[Document]:
    """The response model of :class:`GeometryParams` (every parameter of the geometry pipeline,
    as ``GeometryParams.to_dict`` gives them), built from the dataclass so that a parameter added
    there is declared here too. Each may be null: a result's provenance computed before a
    parameter existed does not name it."""
    hints = typing.get_type_hints(GeometryParams)
    fields: dict[str, Any] = {f.name: (_as_json(hints[f.name]) | None, None) for f in dataclasses.fields(GeometryParams)}
    return create_model("GeometryParameters", __base__=Document,
                        __doc__="The geometry pipeline's parameters (docs/model.md §6.2–6.6) a geometry was computed "
                                "with: the request's, else the part's, else the defaults.", **fields)


GeometryParameters = _geometry_parameters_model()


class Frame(Document):
    """The grip frame: origin and principal axes (rows) of the part, in the mesh's coordinates."""

    origin_mm: list[float]
    axes: list[list[float]]


class GeoJsonGeometry(Document):
    """A GeoJSON (multi)polygon, grip-frame mm: ``coordinates`` nests rings of [x, y] points as
    RFC 7946 says (a MultiPolygon: polygons → rings → points)."""

    type: Literal["Polygon", "MultiPolygon"]
    coordinates: list[Any]


class GeoJsonFeature(Document):
    type: Literal["Feature"]
    geometry: GeoJsonGeometry
    properties: dict[str, Any] = Field(description="kind (outline, graspable, feasible_centres), area_mm2, …")


class GeoJsonFeatureCollection(Document):
    type: Literal["FeatureCollection"]
    features: list[GeoJsonFeature]
    properties: dict[str, Any]


class GeometrySummary(Document):
    """The numbers of the geometry analysis."""

    surface_area_mm2: float
    projected_area_mm2: float
    outline_area_mm2: float
    graspable_area_mm2: float
    center_of_mass_mm: list[float]
    centroid_mm: list[float]
    frame_axes: list[list[float]]
    grip_side: str
    side_graspable_area_mm2: dict[str, float] = Field(description="graspable area seen from +z and from -z")
    pitch_mm: float
    raster_shape: list[int]
    outer_boundaries: int
    holes: int
    n_faces: int
    n_degenerate_faces: int
    gable_crease_angle_deg: float | None
    excluded_area_mm2: dict[str, float] = Field(description="area left out of the graspable surface, per reason")


SurfaceClassAreas = create_model(
    "SurfaceClassAreas", __base__=Document,
    __doc__="Area of the feasible centres of a cup diameter in each surface class, and of those on no graspable "
            "class (ungraspable), mm² (docs/model.md §6.6).",
    **{name: (float, ...) for name in (*SURFACE_CLASSES, "ungraspable")})


class PartGeometry(Document):
    """A part's geometry (docs/model.md §6.1–6.6): frame, areas, centre of mass, outline and
    graspable area as GeoJSON and, for ``diameter_mm``, the area of each surface class where a cup
    centre of that diameter may go."""

    frame: Frame
    grip_side: str = Field(description="the side the cups approach from, +z or -z of the frame")
    surface_area_mm2: float
    center_of_mass_mm: list[float]
    projected_area_mm2: float
    graspable_area_mm2: float
    holes: int
    pitch_mm: float = Field(description="the raster pitch used (may be coarser than asked: see warnings)")
    outline: GeoJsonFeature
    graspable: GeoJsonFeatureCollection
    parameters: GeometryParameters  # type: ignore[valid-type]
    summary: GeometrySummary
    warnings: list[str]
    diameter_mm: float | None = None
    surface_classes: SurfaceClassAreas | None = Field(None, description="with diameter_mm")  # type: ignore[valid-type]
    feasible_area_mm2: float | None = None


class SegmentationVariant(Document):
    """One segmentation of the part into n segments and its initial grasp points P_I (§6.7)."""

    start_angle_deg: float
    initial_points_mm: list[list[float]]
    counts: list[int] = Field(description="mass points per segment")
    areas_mm2: list[float]
    r_max_mm: list[float] = Field(description="confinement radius of each cup around its initial point")
    center_disc: bool = Field(description="whether the centre of mass is a segment of its own (a disc)")
    disc_radius_mm: float | None


class Segmentation(Document):
    cup_count: int
    center_of_mass_feasible: bool
    variants: list[SegmentationVariant]


class PlacementRobustness(Document):
    """The share of perturbed layouts with every cup on a feasible centre (docs/model.md §6.9);
    holding at a chosen Δp_min is judged by a dimensioning job."""

    feasible_share: float
    samples: int
    tolerance_mm: float
    note: str


class PlacementOut(Placement):
    """A synchronous placement of n cups of one gripper, with its dead volume and holding capacity
    Σ nGOI·A when feasible."""

    cup_count: int
    gripper_id: int
    warnings: list[str]
    robustness: PlacementRobustness | None = None
    dead_volume_cm3: float | None = None
    capacity_mm2: float | None = None
