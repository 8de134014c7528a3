"""Pipeline plumbing: parameters, caching-friendliness, grids, GeoJSON, preview, example part."""

from __future__ import annotations

import io
import json
import pickle
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from gripdb.core.geometry import (
    GeometryParams,
    analyse_part,
    footprint_grid,
    graspable_geojson,
    load_mesh,
    outline_geojson,
    placement_grid,
    sha256_hex,
    surface_class_areas,
)
from gripdb.core.geometry.example_part import FEATURES, build_car_door, door_to_vehicle, example_part_stl_bytes
from gripdb.core.geometry.outline import ring_counts
from gripdb.reports.preview import render_preview_png, render_preview_svg
from gripdb.core.types import SURFACE_CLASSES, PlacementGrid
from gripdb.errors import InvalidInput

from .meshes import gable_sheet, plate_with_hole

ALL_NGOI = {name: 0.8 for name in SURFACE_CLASSES}


@pytest.fixture(scope="module")
def plate():
    v, f = plate_with_hole()
    return analyse_part(v, f)


@pytest.fixture(scope="module")
def door():
    v, f = load_mesh(example_part_stl_bytes(), "stl")
    return analyse_part(v, f)


# ------------------------------------------------------------------------------- parameters
def test_params_hashable_and_round_trip():
    p = GeometryParams(pitch_mm=1.5, center_of_mass_mm=[1, 2, 3], grip_side="-z")
    assert p.center_of_mass_mm == (1.0, 2.0, 3.0)
    assert hash(p) == hash(GeometryParams.from_dict(p.to_dict()))
    assert GeometryParams.from_dict(json.loads(json.dumps(p.to_dict()))) == p
    assert p.replace(pitch_mm=2.0).pitch_mm == 2.0 and p.replace(pitch_mm=2.0) != p
    assert {p: 1}[GeometryParams.from_dict(p.to_dict())] == 1


@pytest.mark.parametrize("field, value", [
    ("pitch_mm", 0.0), ("pitch_mm", float("nan")), ("tilt_limit_deg", 95.0), ("grip_side", "top"),
    ("mass_model", "voxels"), ("mass_points", 3), ("edge_margin_mm", -1.0), ("center_of_mass_mm", (1, 2)),
    ("min_footprint_coverage", 0.0), ("gable_tolerance_deg", 50.0), ("max_raster_pixels", 10),
])
def test_params_reject_bad_values(field, value):
    with pytest.raises(InvalidInput) as e:
        GeometryParams(**{field: value})
    assert field in [err["field"] for err in e.value.errors]


def test_params_reject_unknown_keys():
    with pytest.raises(InvalidInput, match="unknown"):
        GeometryParams.from_dict({"pitch": 2})


# ------------------------------------------------------------------------------- analysis
def test_analyse_rejects_bad_arrays():
    v, f = plate_with_hole()
    bad = v.copy()
    bad[3] = np.nan
    with pytest.raises(InvalidInput, match="non-finite"):
        analyse_part(bad, f)
    with pytest.raises(InvalidInput):
        analyse_part(v, f[:1])


def test_geometry_is_picklable_and_small(plate):
    blob = pickle.dumps(plate)
    g2 = pickle.loads(blob)
    h, w = plate.raster.shape
    assert len(blob) < 40 * h * w + 16 * len(plate.mass_points_xy_mm) + 200_000
    np.testing.assert_array_equal(g2.view.boundary_distance_mm, plate.view.boundary_distance_mm)
    assert g2.outline.equals(plate.outline)
    assert json.dumps(plate.summary())


def test_raster_convention(plate):
    from gripdb.core.geometry.raster import LATTICE_OFFSET

    r = plate.raster
    # pixel centres at (k + offset)·pitch from the centre of mass: round-number edges of CAD parts
    # never fall on a pixel centre
    k = (np.asarray(r.origin_mm) / r.pitch_mm) - LATTICE_OFFSET
    np.testing.assert_allclose(k, np.rint(k), atol=1e-9)
    # pixel [i, j] is at x = ox + j p, y = oy + i p: the covered rows span the plate's short side
    rows = np.flatnonzero(plate.view.covered.any(axis=1))
    cols = np.flatnonzero(plate.view.covered.any(axis=0))
    assert (cols[-1] - cols[0]) > (rows[-1] - rows[0])


def test_axis_aligned_round_number_plate_within_half_a_pixel():
    """A 400 × 300 × 2 mm closed box (both skins, walls parallel to the grip direction): the
    edges at round numbers are the raster's worst case (every edge pixel ties)."""
    import trimesh

    box = trimesh.creation.box(extents=(400.0, 300.0, 2.0))
    g = analyse_part(box.vertices, box.faces)
    assert g.surface_area_mm2 == pytest.approx(2 * 120000 + 2 * 2 * 700)
    assert g.projected_area_mm2 == pytest.approx(120000.0, abs=1400 * g.pitch_mm / 2)
    m = g.params.edge_margin_mm
    w, h = 400 - 2 * m, 300 - 2 * m
    assert abs(g.graspable_area_mm2 - w * h) <= 2 * (w + h) * g.pitch_mm / 4
    assert g.summary()["excluded_area_mm2"]["step"] == 0.0
    # the supersampled coverage holds the coarse one at every coarse pixel centre
    from gripdb.core.geometry.raster import coverage, supersampled

    assert g.grip_side == "+z"                  # a tie: the raster is the PCA frame's own
    tri = g.pca_frame.to_frame(box.vertices[box.faces])
    fine = coverage(tri, supersampled(g.raster, 4))
    np.testing.assert_array_equal(fine[::4, ::4], g.view.covered)


def test_pitch_grows_for_huge_parts():
    # a 20 m × 10 m sheet in two triangles; 2 mm would need 50 M pixels
    v = np.array([[0, 0, 0], [20000, 0, 0], [20000, 10000, 0], [0, 10000, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    g = analyse_part(v, f, GeometryParams(max_raster_pixels=100_000))
    h, w = g.raster.shape
    assert h * w <= 100_000 and g.pitch_mm > 2.0
    assert g.projected_area_mm2 == pytest.approx(2e8, rel=0.02)


def test_centre_of_mass_override(plate):
    v, f = plate_with_hole()
    g = analyse_part(v, f, GeometryParams(center_of_mass_mm=(50.0, 20.0, 0.0)))
    np.testing.assert_allclose(g.center_of_mass_mm, [50.0, 20.0, 0.0])
    np.testing.assert_allclose(g.frame.origin_mm, [50.0, 20.0, 0.0])
    np.testing.assert_allclose(np.abs(g.frame.axes), np.abs(plate.frame.axes), atol=1e-12)
    # the mass points are now centred on the old centre of mass, seen from the new one
    shift = g.frame.to_frame(plate.center_of_mass_mm)[:2]
    np.testing.assert_allclose(g.mass_points_xy_mm.mean(axis=0), shift, atol=2.0)


def test_auto_side_takes_the_side_with_more_graspable_area():
    v, f = gable_sheet()
    g = analyse_part(v, f)                      # ridge side: all graspable; valley side: minus the crease
    assert g.grip_side == "+z"
    assert g.side_graspable_area_mm2["+z"] > g.side_graspable_area_mm2["-z"]
    flipped = analyse_part(v * np.array([1, 1, -1]), f)   # the same gable upside down
    assert flipped.side_graspable_area_mm2[flipped.grip_side] == pytest.approx(g.side_graspable_area_mm2["+z"])


# ----------------------------------------------------------------------------- placement grid
def test_placement_grid_contract(plate):
    grid = placement_grid(plate, 40.0, {"plane": 0.9})
    assert isinstance(grid, PlacementGrid)
    assert grid.frame == plate.raster and grid.diameter_mm == 40.0
    h, w = plate.raster.shape
    assert grid.feasible.shape == grid.ngoi.shape == grid.surface_class.shape == (h, w)
    assert grid.feasible.dtype == bool and grid.surface_class.dtype == np.int8
    assert np.all(grid.ngoi[grid.feasible] == 0.9)
    assert grid.extra["classes_without_ngoi"] == []
    assert grid.extra["feasible_area_mm2"] == pytest.approx(grid.feasible.sum() * plate.pitch_mm**2)
    # a gripper without a 'plane' row cannot hold the plate at all, and the grid says why
    other = placement_grid(plate, 40.0, {"gable": 0.9})
    assert not other.feasible.any()
    assert other.extra["classes_without_ngoi"] == ["plane"]
    assert other.extra["size_feasible_area_mm2"] == grid.extra["size_feasible_area_mm2"]


@pytest.mark.parametrize("diameter", [30.0, 50.0])
def test_one_classification_serves_the_placement_and_the_footprint_grid(door, diameter):
    # the footprint grid's classes (computed on a superset of the GA's centres) give the GA's
    # grid exactly, class by class, on a part that has every class
    footprint = footprint_grid(door, diameter, ALL_NGOI)
    shared = placement_grid(door, diameter, ALL_NGOI, class_map=footprint.surface_class)
    alone = placement_grid(door, diameter, ALL_NGOI)
    assert len(set(np.unique(alone.surface_class[alone.feasible]).tolist())) == len(SURFACE_CLASSES)
    for name in ("feasible", "ngoi", "surface_class"):
        np.testing.assert_array_equal(getattr(shared, name), getattr(alone, name))
    assert shared.extra == alone.extra
    assert footprint.feasible.sum() > alone.feasible.sum() and not (alone.feasible & ~footprint.feasible).any()


def test_placement_grid_rejects_bad_input(plate):
    # A class the classifier never assigns (a user-added one, or a typo) is not an error: its
    # nGOI never applies, and the grid says so. The grid is the one without it.
    with_unknown = placement_grid(plate, 40.0, {"flat": 1.0, "plane": 1.0})
    plain = placement_grid(plate, 40.0, {"plane": 1.0})
    assert with_unknown.extra["classes_not_detectable"] == ["flat"] and plain.extra["classes_not_detectable"] == []
    assert (with_unknown.feasible == plain.feasible).all() and (with_unknown.ngoi == plain.ngoi).all()
    assert not placement_grid(plate, 40.0, {"flat": 1.0}).feasible.any()
    with pytest.raises(InvalidInput):
        placement_grid(plate, 40.0, {"plane": float("nan")})
    with pytest.raises(InvalidInput):
        placement_grid(plate, -5.0, {"plane": 1.0})


def test_placement_grid_feeds_the_ga(plate):
    from gripdb.core.geometry import segment_part
    from gripdb.core.placement import place_cups

    grid = placement_grid(plate, 40.0, {"plane": 0.9})
    seg = segment_part(plate, grid, 3)[0]
    result = place_cups(grid, seg.grasp_points_mm, seg.r_max_mm, population=30, generations=20, seed=1)
    assert result is not None


# ------------------------------------------------------------------------------------ GeoJSON
def test_geojson(plate):
    o = outline_geojson(plate)
    assert o["type"] == "Feature" and o["geometry"]["type"] == "MultiPolygon"
    assert len(o["geometry"]["coordinates"]) == 1 and len(o["geometry"]["coordinates"][0]) == 2  # shell + hole
    assert o["properties"]["holes"] == 1
    fc = graspable_geojson(plate, diameter_mm=40.0)
    json.dumps(fc)
    kinds = [(f["properties"]["kind"], f["properties"].get("surface_class")) for f in fc["features"]]
    assert kinds == [("graspable", None), ("feasible_centres", "plane")]
    assert fc["features"][0]["properties"]["area_mm2"] == pytest.approx(plate.graspable_area_mm2)


# ------------------------------------------------------------------------------------ preview
def test_preview_svg_and_png(plate):
    cups = np.array([[0.0, 0.0], [120.0, -60.0]])
    svg = render_preview_svg(plate, diameter_mm=40.0, cups=cups)
    root = ET.fromstring(svg)
    ns = "{http://www.w3.org/2000/svg}"
    assert len(root.findall(f"{ns}polygon")) == 2                  # outer boundary and the hole
    assert len(root.findall(f"{ns}image")) == 1
    texts = " ".join(t.text or "" for t in root.iter(f"{ns}text"))
    for word in ("plane", "centre of mass", "mm", "legend"):
        assert word in texts
    from PIL import Image

    png = render_preview_png(plate, diameter_mm=40.0, cups=cups)
    img = Image.open(io.BytesIO(png))
    assert img.format == "PNG" and img.size[0] == 1100
    assert len(render_preview_png(plate)) > 1000


# -------------------------------------------------------------------------------- example part
def test_example_part_is_deterministic_and_moderate():
    a = example_part_stl_bytes()
    assert sha256_hex(a) == sha256_hex(example_part_stl_bytes())
    v, f = build_car_door()
    assert 50_000 <= len(f) <= 200_000
    assert len(a) == 84 + 50 * len(f)


def test_example_part_has_every_class_and_its_holes(door):
    assert ring_counts(door.outline) == (1, 5)          # window + four holes
    assert 0.9e6 > door.surface_area_mm2 > 0.5e6
    assert door.view.crease_angle_deg == pytest.approx(45.0, abs=3.0)
    areas = surface_class_areas(door, 30.0)
    for name in SURFACE_CLASSES:
        assert areas[name] > 500.0, name
    assert door.summary()["excluded_area_mm2"]["sharp_crease"] > 0    # the character line
    assert door.summary()["excluded_area_mm2"]["step"] > 0            # the ends of the strips


def test_example_part_classes_sit_where_they_were_built(door):
    """The feasible centre nearest to each feature's centre has that feature's class."""
    from gripdb.core.geometry import surface_class_map
    from gripdb.core.geometry.classify import CLASS_CODE

    cls = surface_class_map(door, 30.0)
    where = {
        "convex_dome": FEATURES["convex_dome"]["center"],
        "concave_dome": FEATURES["concave_dome"]["center"],
        "convex_arc": (FEATURES["convex_arc"]["axis_u"], 230.0),
        "concave_arc": (FEATURES["concave_arc"]["axis_u"], 230.0),
        "gable": (FEATURES["gable"]["axis_u"], 230.0),
        "plane": (850.0, 220.0),
    }
    from gripdb.core.geometry.example_part import door_height

    for name, (u, v) in where.items():
        p = door_to_vehicle(np.array([u, v, float(door_height(np.array(u), np.array(v)))]))
        (i, j), = door.raster.to_index(door.frame.to_frame(p)[None, :2])   # to_index wants (n, 2)
        assert cls[i, j] == CLASS_CODE[name], name
