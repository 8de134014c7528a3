"""Annual air, energy, cost and CO₂ (docs/model.md §10), against numbers worked out by hand."""

from __future__ import annotations

import pytest

from gripdb.core import operation as op
from gripdb.core.errors import InvalidInput

# 120 cycles/h · 4000 h · 3 grippers = 1.44e6 cycles a year
FLEET = op.Operation(cycles_per_hour=120.0, hours_per_year=4000.0, grippers=3, price_per_kwh=0.20,
                     currency="EUR", co2_kg_per_kwh=0.4)


def test_annual_figures_by_hand():
    # 0.25 Nl per cycle · 1.44e6 = 360 000 Nl = 360 m³; · 0.11 kWh/m³ = 39.6 kWh;
    # · 0.20 EUR/kWh = 7.92 EUR; · 0.4 kg/kWh = 15.84 kg CO₂
    year = op.annual_figures(0.25, FLEET)
    assert FLEET.cycles_per_year == 1.44e6
    assert year.air_m3 == pytest.approx(360.0, rel=1e-12)
    assert year.energy_kwh == pytest.approx(39.6, rel=1e-12)
    assert year.cost == pytest.approx(7.92, rel=1e-12) and year.currency == "EUR"
    assert year.co2_kg == pytest.approx(15.84, rel=1e-12)


def test_default_energy_and_no_price_or_co2():
    # one gripper, 60 cycles/h, 8000 h: 4.8e5 cycles; 2 Nl each → 960 m³ · 0.11 = 105.6 kWh
    plain = op.Operation(cycles_per_hour=60.0, hours_per_year=8000.0)
    assert op.DEFAULT_AIR_SPECIFIC_ENERGY_KWH_PER_M3 == 0.11 and plain.grippers == 1
    year = op.annual_figures(2.0, plain)
    assert year.air_m3 == pytest.approx(960.0) and year.energy_kwh == pytest.approx(105.6)
    assert year.cost is None and year.currency is None and year.co2_kg is None
    # a different compressor: 0.08 kWh/m³ → 76.8 kWh
    frugal = op.Operation(cycles_per_hour=60.0, hours_per_year=8000.0, air_specific_energy_kwh_per_m3=0.08)
    assert op.annual_figures(2.0, frugal).energy_kwh == pytest.approx(76.8)


def test_savings_by_hand():
    # reference 0.40 Nl, chosen 0.25 Nl: 0.15 Nl · 1.44e6 = 216 m³, 23.76 kWh, 4.752 EUR, 9.504 kg;
    # continuous 1.0 Nl: 0.75 Nl · 1.44e6 = 1080 m³, 118.8 kWh, 23.76 EUR, 47.52 kg
    saved = op.savings_per_year(0.25, FLEET, reference_air_per_cycle_l=0.40, continuous_air_per_cycle_l=1.0)
    ref, cont = saved.vs_reference, saved.vs_continuous
    assert ref is not None
    assert (ref.air_m3, ref.energy_kwh, ref.cost, ref.co2_kg) == pytest.approx((216.0, 23.76, 4.752, 9.504))
    assert (cont.air_m3, cont.energy_kwh, cont.cost, cont.co2_kg) == pytest.approx((1080.0, 118.8, 23.76, 47.52))
    assert ref.currency == cont.currency == "EUR"
    # no admissible reference cell; a "saving" that is a loss stays negative
    alone = op.savings_per_year(0.25, FLEET, reference_air_per_cycle_l=None, continuous_air_per_cycle_l=0.2)
    assert alone.vs_reference is None
    assert alone.vs_continuous.air_m3 == pytest.approx(-72.0)


@pytest.mark.parametrize("kwargs, field", [
    (dict(cycles_per_hour=-1.0), "operation.cycles_per_hour"),
    (dict(hours_per_year=8785.0), "operation.hours_per_year"),
    (dict(hours_per_year=float("nan")), "operation.hours_per_year"),
    (dict(grippers=0), "operation.grippers"), (dict(grippers=2.5), "operation.grippers"),
    (dict(grippers=True), "operation.grippers"),
    (dict(air_specific_energy_kwh_per_m3=-0.1), "operation.air_specific_energy_kwh_per_m3"),
    (dict(price_per_kwh=0.3), "operation.currency"), (dict(price_per_kwh=0.3, currency=" "), "operation.currency"),
    (dict(price_per_kwh=-0.3, currency="EUR"), "operation.price_per_kwh"),
    (dict(co2_kg_per_kwh=-1.0), "operation.co2_kg_per_kwh")])
def test_impossible_operation_is_refused(kwargs, field):
    args = dict(cycles_per_hour=100.0, hours_per_year=2000.0) | kwargs
    with pytest.raises(InvalidInput) as err:
        op.Operation(**args)
    assert err.value.errors[0]["field"] == field


def test_negative_air_per_cycle_is_refused():
    with pytest.raises(InvalidInput) as err:
        op.annual_figures(-0.1, FLEET)
    assert err.value.errors[0]["field"] == "air_per_cycle_l"
