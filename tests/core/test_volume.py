"""Dead volume (docs/model.md §2) against hand-derived numbers."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gripdb.core import volume
from gripdb.errors import InvalidInput

SQUARE = np.array([[100.0, 100.0], [-100.0, 100.0], [-100.0, -100.0], [100.0, -100.0]])


def test_hose_cross_section_6mm_is_28_3_cm3_per_m():
    # π · 6² / 4 = 9π = 28.2743 mm²; over 1000 mm: 28274.3 mm³ = 28.27 cm³ per metre
    assert_allclose(volume.hose_cross_section_mm2(6.0), 28.27433, rtol=1e-6)


def test_paper_reference_volume_is_three_metres_of_6mm_hose():
    # No cups, no distributor, no extra length, one "cup" 3 m away: 28.27433 · 3000 / 1000 = 84.82 cm³,
    # the paper's 85 cm³ (3 m of 8/6 mm tubing).
    v = volume.dead_volume_cm3([[3000.0, 0.0]], 0.0, extra_hose_length_mm=0.0, distributor_volume_cm3=0.0)
    assert_allclose(v, 84.823, rtol=1e-5)


def test_dead_volume_four_cups_by_hand():
    # Each cup at distance √(100² + 100²) = 141.4214 mm from the distributor at the origin.
    # Hose per cup: (100 + 141.4214) mm · 28.27433 mm² = 6826.02 mm³ = 6.82602 cm³
    # Per cup: 5 (cup) + 0 (fitting) + 6.82602 = 11.82602 cm³; four: 47.30408; + 40 distributor
    # = 87.30408 cm³
    v = volume.dead_volume_cm3(SQUARE, 5.0)
    assert isinstance(v, float)
    assert_allclose(v, 87.30408, rtol=1e-6)


def test_dead_volume_with_fittings_and_per_cup_volumes():
    # Per-cup volumes 1, 2, 3, 4 (sum 10) and 0.5 cm³ fittings (4 · 0.5 = 2):
    # 40 + 10 + 2 + 4 · 6.82602 = 79.30408 cm³
    v = volume.dead_volume_cm3(SQUARE, np.array([1.0, 2.0, 3.0, 4.0]), fitting_volume_cm3=0.5)
    assert_allclose(v, 79.30408, rtol=1e-6)


def test_three_dimensional_positions_and_offset_distributor():
    # Cup at (0, 0, 100), distributor at (0, 0, 0): hose 100 + 100 = 200 mm → 5.654867 cm³
    # Cup at (30, 40, 0) with the distributor there: hose 100 mm → 2.827433 cm³
    assert_allclose(volume.dead_volume_cm3([[0.0, 0.0, 100.0]], 0.0, distributor_volume_cm3=0.0), 5.654867,
                    rtol=1e-6)
    assert_allclose(volume.dead_volume_cm3([[30.0, 40.0, 0.0]], 0.0, distributor_position_mm=[30.0, 40.0, 0.0],
                                           distributor_volume_cm3=0.0), 2.827433, rtol=1e-6)


def test_2d_and_3d_in_plane_agree():
    flat = np.column_stack([SQUARE, np.zeros(4)])
    assert_allclose(volume.dead_volume_cm3(flat, 5.0), volume.dead_volume_cm3(SQUARE, 5.0))


def test_batch_of_layouts():
    # (B=2, n=4, 2): the square, and the square scaled to zero (all cups at the distributor:
    # hose 100 mm each, 4 · (5 + 2.827433) + 40 = 71.30973 cm³)
    batch = np.stack([SQUARE, np.zeros_like(SQUARE)])
    v = volume.dead_volume_cm3(batch, 5.0)
    assert v.shape == (2,)
    assert_allclose(v, [87.30408, 71.30973], rtol=1e-6)


def test_hose_lengths():
    assert_allclose(volume.hose_lengths_mm([[3.0, 4.0]], extra_hose_length_mm=10.0), [15.0])


@pytest.mark.parametrize("kwargs, field", [
    ({"cup_internal_volume_cm3": -1.0}, "cup_internal_volume_cm3"),
    ({"cup_internal_volume_cm3": 1.0, "distributor_volume_cm3": -5.0}, "distributor_volume_cm3"),
    ({"cup_internal_volume_cm3": 1.0, "hose_inner_diameter_mm": float("nan")}, "hose_inner_diameter_mm"),
    ({"cup_internal_volume_cm3": 1.0, "extra_hose_length_mm": -1.0}, "extra_hose_length_mm"),
])
def test_rejects_negative_or_non_finite_volumes(kwargs, field):
    with pytest.raises(InvalidInput) as err:
        volume.dead_volume_cm3(SQUARE, **kwargs)
    assert err.value.errors[0]["field"] == field


def test_rejects_bad_positions():
    with pytest.raises(InvalidInput):
        volume.dead_volume_cm3(np.array([1.0, 2.0]), 1.0)
    with pytest.raises(InvalidInput):
        volume.dead_volume_cm3([[np.inf, 0.0]], 1.0)
