"""Segmentation and initial grasp points (docs/model.md §6.7)."""

from __future__ import annotations

import numpy as np
import pytest

from gripdb.core.geometry import (
    analyse_part,
    center_of_mass_feasible,
    placement_grid,
    segment_mass_points,
    segment_part,
    segmentation_variants,
    variant_start_angles,
)
from gripdb.errors import InvalidInput

from .meshes import plate_facts, plate_with_hole


@pytest.fixture(scope="module")
def points():
    rng = np.random.default_rng(11)
    return rng.uniform([-200, -150], [200, 150], size=(6001, 2))


@pytest.mark.parametrize("n", [1, 3, 4, 6])
def test_equal_count_sectors_in_angle_order(points, n):
    alpha = 0.7
    s = segment_mass_points(points, n, start_angle_rad=alpha)
    assert s.counts.sum() == len(points)
    assert s.counts.max() - s.counts.min() <= 1
    assert s.disc_radius_mm is None
    ang = np.mod(np.arctan2(points[:, 1], points[:, 0]) - alpha, 2 * np.pi)
    order = np.argsort(ang)
    # walking round from alpha, the labels never go back: segment k is the k-th run of angles
    assert np.all(np.diff(s.labels[order]) >= 0)
    for k in range(n):
        np.testing.assert_allclose(s.grasp_points_mm[k], points[s.labels == k].mean(axis=0))


def test_areas_and_r_max(points):
    s = segment_mass_points(points, 4, total_area_mm2=120000.0)
    np.testing.assert_allclose(s.areas_mm2, 120000.0 * s.counts / len(points))
    np.testing.assert_allclose(s.r_max_mm, 0.5 * np.sqrt(s.areas_mm2 / np.pi))


def test_variants_differ_and_spread_over_one_sector(points):
    n, p = 4, 3
    angles = variant_start_angles(n, p, center_feasible=False)
    np.testing.assert_allclose(angles, [0, 2 * np.pi / 12, 4 * np.pi / 12])
    vs = segmentation_variants(points, n, p)
    assert [v.start_angle_rad for v in vs] == pytest.approx(list(angles))
    for a in range(p):
        for b in range(a + 1, p):
            assert np.any(vs[a].labels != vs[b].labels)
            assert not np.allclose(vs[a].grasp_points_mm, vs[b].grasp_points_mm)
    # with the centre disc there are N - 1 sectors to spread over
    np.testing.assert_allclose(variant_start_angles(n, p, center_feasible=True), np.arange(3) * 2 * np.pi / 9)


def test_turning_by_a_whole_sector_repeats_the_cut():
    # points symmetric under a quarter turn, none on a sector boundary
    rng = np.random.default_rng(2)
    base = rng.uniform(1, 100, size=(500, 2))
    pts = np.concatenate([base @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
                          for a in np.arange(4) * np.pi / 2])
    a = segment_mass_points(pts, 4, start_angle_rad=0.1)
    b = segment_mass_points(pts, 4, start_angle_rad=0.1 + np.pi / 2)
    groups_a = {frozenset(np.flatnonzero(a.labels == k)) for k in range(4)}
    groups_b = {frozenset(np.flatnonzero(b.labels == k)) for k in range(4)}
    assert groups_a == groups_b


def test_centre_disc_holds_one_nth_of_the_mass(points):
    n = 5
    s = segment_mass_points(points, n, center_xy_mm=(10.0, -5.0), center_feasible=True)
    r = np.hypot(points[:, 0] - 10.0, points[:, 1] + 5.0)
    k = round(len(points) / n)
    assert s.counts[0] == k
    assert set(np.flatnonzero(s.labels == 0)) == set(np.argsort(r, kind="stable")[:k])
    assert s.disc_radius_mm == pytest.approx(np.sort(r)[k - 1])
    np.testing.assert_allclose(s.grasp_points_mm[0], [10.0, -5.0])
    assert s.counts.max() - s.counts.min() <= 1
    assert r[s.labels == 0].max() <= s.disc_radius_mm < r[s.labels != 0].min()


def test_deterministic(points):
    a = segment_mass_points(points, 4, start_angle_rad=0.3)
    b = segment_mass_points(points.copy(), 4, start_angle_rad=0.3)
    np.testing.assert_array_equal(a.labels, b.labels)


def test_bad_arguments(points):
    with pytest.raises(InvalidInput):
        segment_mass_points(points, 0)
    with pytest.raises(InvalidInput):
        segment_mass_points(points[:3], 4)
    with pytest.raises(InvalidInput):
        segment_mass_points(points[:, :1], 2)
    with pytest.raises(InvalidInput):
        variant_start_angles(3, 0, False)


# --------------------------------------------------------------------------------- on parts
def test_disc_only_when_the_centre_of_mass_is_feasible():
    # off-centre hole: the centre of mass (−6.3, −2.8) is 55 mm from the hole's edge
    v, f = plate_with_hole()
    g = analyse_part(v, f)
    grid = placement_grid(g, 40.0, {"plane": 1.0})
    assert center_of_mass_feasible(g, grid)
    variants = segment_part(g, grid, n_segments=4, n_variants=3)
    assert len(variants) == 3
    for s in variants:
        assert s.disc_radius_mm is not None
        np.testing.assert_allclose(s.grasp_points_mm[0], [0.0, 0.0])
        # every segment holds a quarter of the plate: r_max = ½ √(A / 4π)
        area = plate_facts()["area"]
        np.testing.assert_allclose(s.areas_mm2, area / 4, rtol=1e-3)
        np.testing.assert_allclose(s.r_max_mm, 0.5 * np.sqrt(area / 4 / np.pi), rtol=1e-3)
    # a nGOI table without 'plane' makes the plate ungraspable for that gripper: no disc
    bare = placement_grid(g, 40.0, {"gable": 1.0})
    assert not bare.feasible.any()
    assert segment_part(g, bare, 4)[0].disc_radius_mm is None

    # a centred hole: the centre of mass lies in the hole, no disc
    v, f = plate_with_hole(hole_c=(0.0, 0.0))
    g = analyse_part(v, f)
    np.testing.assert_allclose(g.center_of_mass_mm, [0, 0, 0], atol=1e-6)
    grid = placement_grid(g, 40.0, {"plane": 1.0})
    assert grid.feasible.any() and not center_of_mass_feasible(g, grid)
    s = segment_part(g, grid, 4)[0]
    assert s.disc_radius_mm is None
    assert s.counts.max() - s.counts.min() <= 1
    # a sector's centroid on a symmetric ring sits away from the centre
    assert np.all(np.hypot(*s.grasp_points_mm.T) > 50)
