"""The 400 × 300 mm plate with a 100 mm hole (docs/model.md §6.2–§6.5), against hand-derived numbers,
as meshed and after an arbitrary rotation + translation, evenly and very unevenly meshed.

Raster tolerance: the raster resolves a boundary to ±pitch/2, so an area bounded by a curve of
length P may be off by at most P · pitch / 2. Distances to the outline and holes come from a
4× supersampled coverage, so areas the outline and holes bound are held to P · pitch / 4.
"""

from __future__ import annotations

import numpy as np
import pytest

from gripdb.core.geometry import (GeometryParams, analyse_part, feasible_centres, footprint_grid, placement_grid,
                                  to_original)
from gripdb.core.geometry.outline import ring_counts

from .meshes import HOLE_C, HOLE_R, PLATE_H, PLATE_W, moved, plate_facts, plate_with_hole

FACTS = plate_facts()


def shrunk_plate(c: float) -> tuple[float, float]:
    """(area, boundary length) of the plate region at least c from every edge and the hole."""
    w, h, r = PLATE_W - 2 * c, PLATE_H - 2 * c, HOLE_R + c
    return w * h - np.pi * r * r, 2 * (w + h) + 2 * np.pi * r


@pytest.fixture(scope="module")
def plates():
    """{name: (geometry, rotation, translation)} for even / uneven meshes, as is / moved."""
    out = {}
    for uneven in (False, True):
        v, f = plate_with_hole(uneven)
        out[("uneven" if uneven else "even", "as-is")] = (analyse_part(v, f), np.eye(3), np.zeros(3))
        vm, rot, t = moved(v)
        out[("uneven" if uneven else "even", "moved")] = (analyse_part(vm, f), rot, t)
    return out


KEYS = [("even", "as-is"), ("even", "moved"), ("uneven", "as-is"), ("uneven", "moved")]


def test_uneven_mesh_is_really_uneven():
    _, f_even = plate_with_hole(False)
    v, f = plate_with_hole(True)
    tri = v[f]
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert len(f) > 4 * len(f_even)
    assert areas.max() / areas[areas > 0].min() > 1000
    # it even holds zero-area slivers (two rays at the same angle): the analysis drops them
    assert (areas == 0).sum() > 0
    assert analyse_part(v, f).n_degenerate_faces == (areas == 0).sum()
    # the paper's vertex-count mass model is fooled by it (the centre of mass moves by > 20 mm),
    # which is why the surface model is the default
    g = analyse_part(v, f, GeometryParams(mass_model="vertices"))
    assert np.linalg.norm(g.center_of_mass_mm - FACTS["com"]) > 20


@pytest.mark.parametrize("key", KEYS)
def test_area_and_centre_of_mass(plates, key):
    g, rot, t = plates[key]
    # the hole is a 360-gon at most (uneven: 640-gon): its area is π r² to 1e-4 relative
    assert g.surface_area_mm2 == pytest.approx(FACTS["area"], abs=1e-4 * np.pi * HOLE_R**2)
    np.testing.assert_allclose(g.center_of_mass_mm, rot @ FACTS["com"] + t, atol=0.01)


@pytest.mark.parametrize("key", KEYS)
def test_frame(plates, key):
    g, rot, _ = plates[key]
    axes = g.frame.axes @ rot            # frame axes expressed in the plate's own coordinates
    np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(axes) == pytest.approx(1.0)
    assert abs(axes[2, 2]) == pytest.approx(1.0, abs=1e-9)          # z = the plate normal
    # x = the long side, up to the small tilt the off-centre hole gives the principal axes
    assert abs(axes[0, 0]) > 0.99


def test_frame_is_the_same_for_a_moved_copy(plates):
    """The off-centre hole fixes the sign of x by skew; a flat plate has no bulge and no skew
    along z, so z may come out either way: the frames agree up to that mirror."""
    g, _, _ = plates[("even", "as-is")]
    gm, rot, _ = plates[("even", "moved")]
    back = gm.frame.axes @ rot
    np.testing.assert_allclose(back[0], g.frame.axes[0], atol=1e-9)
    np.testing.assert_allclose(np.abs(back[1:]), np.abs(g.frame.axes[1:]), atol=1e-9)


@pytest.mark.parametrize("key", KEYS)
def test_outline_has_one_hole_and_the_right_area(plates, key):
    g, _, _ = plates[key]
    assert ring_counts(g.outline) == (1, 1)
    assert g.hole_count == 1
    tol = FACTS["perimeter"] * g.pitch_mm / 2
    assert abs(g.outline_area_mm2 - FACTS["area"]) < tol
    assert abs(g.projected_area_mm2 - FACTS["area"]) < tol
    hole = g.outline.geoms[0].interiors[0]
    # the hole's ring sits at the hole: its centroid at the hole centre (frame coordinates)
    centre = np.asarray(hole.centroid.coords[0])
    expect = g.frame.to_frame(_hole_centre_original(key, plates))[:2]
    np.testing.assert_allclose(centre, expect, atol=g.pitch_mm / 2)


def _hole_centre_original(key, plates):
    _, rot, t = plates[key]
    return rot @ np.array([HOLE_C[0], HOLE_C[1], 0.0]) + t


@pytest.mark.parametrize("key", KEYS)
def test_graspable_area_shrinks_by_the_margin(plates, key):
    g, _, _ = plates[key]
    m = g.params.edge_margin_mm
    area, length = shrunk_plate(m)
    assert abs(g.graspable_area_mm2 - area) < length * g.pitch_mm / 4
    assert g.summary()["excluded_area_mm2"] == {"graspable": pytest.approx(g.projected_area_mm2),
                                                "tilted": 0.0, "step": 0.0, "sharp_crease": 0.0}


@pytest.mark.parametrize("key", KEYS)
@pytest.mark.parametrize("diameter", [30.0, 50.0])
def test_feasible_centres_and_all_plane(plates, key, diameter):
    g, _, _ = plates[key]
    c = g.params.edge_margin_mm + diameter / 2 + g.params.tolerance_zone_mm
    area, length = shrunk_plate(c)
    grid = placement_grid(g, diameter, {"plane": 1.0})
    p2 = g.pitch_mm**2
    assert abs(grid.feasible.sum() * p2 - area) < length * g.pitch_mm / 4
    assert grid.extra["class_areas_mm2"]["plane"] == pytest.approx(grid.feasible.sum() * p2)
    assert set(np.unique(grid.surface_class[grid.feasible])) == {0}
    assert np.all(grid.ngoi[grid.feasible] == 1.0) and np.all(grid.ngoi[~grid.feasible] == 0.0)


@pytest.mark.parametrize("key", KEYS)
@pytest.mark.parametrize("diameter", [30.0, 50.0])
def test_a_perturbed_footprint_is_judged_without_the_tolerance_zone(plates, key, diameter):
    # docs/model.md §6.9: a perturbed cup fits while its footprint lies in the graspable area,
    # i.e. its centre is margin + d/2 from every boundary (the tolerance zone is the margin kept
    # for that very error); the GA's centres keep the tolerance zone on top, a subset
    g, _, _ = plates[key]
    area, length = shrunk_plate(g.params.edge_margin_mm + diameter / 2)
    footprint = footprint_grid(g, diameter, {"plane": 1.0})
    p2 = g.pitch_mm**2
    assert abs(footprint.feasible.sum() * p2 - area) < length * g.pitch_mm / 4
    placement = placement_grid(g, diameter, {"plane": 1.0})
    assert not (placement.feasible & ~footprint.feasible).any()
    # the band between them is the tolerance zone: ≈ its width times the boundary's length
    band = (footprint.feasible & ~placement.feasible).sum() * p2
    outer, _ = shrunk_plate(g.params.edge_margin_mm + diameter / 2 + g.params.tolerance_zone_mm)
    assert abs(band - (area - outer)) < length * g.pitch_mm / 2


def test_frame_invariant_answers_agree(plates):
    ref = plates[("even", "as-is")][0]
    for key in KEYS[1:]:
        g = plates[key][0]
        assert g.graspable_area_mm2 == pytest.approx(ref.graspable_area_mm2, rel=0.01)
        assert g.outline_area_mm2 == pytest.approx(ref.outline_area_mm2, rel=0.005)
        f30 = feasible_centres(g, 30.0).sum()
        assert f30 == pytest.approx(feasible_centres(ref, 30.0).sum(), rel=0.01)


def test_finer_pitch_and_no_supersampling():
    v, f = plate_with_hole()
    g1 = analyse_part(v, f, GeometryParams(pitch_mm=1.0))
    assert g1.pitch_mm == 1.0
    area, length = shrunk_plate(g1.params.edge_margin_mm)
    assert abs(g1.graspable_area_mm2 - area) < length * 1.0 / 4
    # without the supersampled edge distances the raster's own half-pixel bound holds
    g0 = analyse_part(v, f, GeometryParams(edge_supersample=1))
    assert abs(g0.graspable_area_mm2 - area) < length * g0.pitch_mm / 2
    assert abs(g0.graspable_area_mm2 - area) > abs(analyse_part(v, f).graspable_area_mm2 - area)


def test_margins_are_parameters():
    v, f = plate_with_hole()
    g = analyse_part(v, f, GeometryParams(edge_margin_mm=12.0, tolerance_zone_mm=0.0))
    area, length = shrunk_plate(12.0)
    assert abs(g.graspable_area_mm2 - area) < length * g.pitch_mm / 4
    area, length = shrunk_plate(12.0 + 20.0)
    assert abs(feasible_centres(g, 40.0).sum() * g.pitch_mm**2 - area) < length * g.pitch_mm / 4


def test_to_original_lands_on_the_plate(plates):
    g, rot, t = plates[("even", "moved")]
    xy = np.array([[0.0, 0.0], [100.0, -50.0], [-150.0, 100.0], [37.3, 11.1]])
    pts, normals = to_original(g, xy)
    local = (pts - t) @ rot                      # back to the plate's own coordinates
    np.testing.assert_allclose(local[:, 2], 0.0, atol=1e-6)
    # the frame xy of the returned point is the asked xy
    np.testing.assert_allclose(g.frame.to_frame(pts)[:, :2], xy, atol=1e-9)
    n_local = normals @ rot
    np.testing.assert_allclose(np.abs(n_local[:, 2]), 1.0, atol=1e-6)
    # towards the gripper: the frame's z
    np.testing.assert_allclose(normals, np.tile(g.frame.axes[2], (4, 1)), atol=1e-6)
