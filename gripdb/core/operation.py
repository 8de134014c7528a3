"""What a configuration costs in a year (docs/model.md §10).

From the compressed air one handling cycle takes, C (normal litres, Eq. 10 / §8.4), and how the
gripper is operated::

    cycles per year  N   = cycles_per_hour · hours_per_year · grippers
    air per year     air = C · N / 1000                          (Nl → normal m³)
    energy           E   = air · e_air                           (kWh; e_air in kWh per normal m³)
    cost                 = E · price_per_kwh                     (the caller's price and currency)
    CO₂                  = E · co2_kg_per_kwh                    (the caller's grid factor)

Price and CO₂ factor have no default (they are the caller's figures); where not given, cost and
CO₂ are None. Savings are the same figures of a difference of air per cycle (the reference's best,
or continuous suction, minus the chosen configuration's), which the linearity makes equal to the
difference of the two annual figures. A module of its own, not of :mod:`gripdb.core.pneumatics`:
it takes C from whichever model computed it and knows nothing of pressures.
"""

from __future__ import annotations

from dataclasses import dataclass

from gripdb.core.errors import InvalidInput
from gripdb.core.pneumatics.common import CM3_PER_L, limit, scalar

#: e_air, kWh per normal m³ of compressed air (docs/model.md §4, §10: fixed-speed screw compressors
#: are 0.08–0.11, typical 0.10–0.12). The one default of this computation; price and CO₂ have none.
DEFAULT_AIR_SPECIFIC_ENERGY_KWH_PER_M3 = 0.11
#: A year has at most 366 · 24 hours.
MAX_HOURS_PER_YEAR = 8784.0
#: Normal litres per normal m³.
L_PER_M3 = CM3_PER_L


def _non_negative(name: str, value: float) -> float:
    return scalar(name, limit(name, value, ge=0.0))


@dataclass(frozen=True)
class Operation:
    """How a gripper is used over a year (docs/model.md §10); validated on construction.

    cycles_per_hour : handling cycles per hour and gripper (≥ 0);  hours_per_year : operating hours
    (0 … 8784);  grippers : identical grippers in the fleet (integer ≥ 1);
    air_specific_energy_kwh_per_m3 : e_air (≥ 0, default :data:`DEFAULT_AIR_SPECIFIC_ENERGY_KWH_PER_M3`);
    price_per_kwh : energy price (≥ 0) in ``currency`` (required with a price), or None;
    co2_kg_per_kwh : grid emission factor (≥ 0), or None.
    Errors name the API's fields (``operation.cycles_per_hour``, ...).
    """

    cycles_per_hour: float
    hours_per_year: float
    grippers: int = 1
    air_specific_energy_kwh_per_m3: float = DEFAULT_AIR_SPECIFIC_ENERGY_KWH_PER_M3
    price_per_kwh: float | None = None
    currency: str | None = None
    co2_kg_per_kwh: float | None = None

    def __post_init__(self) -> None:
        _non_negative("operation.cycles_per_hour", self.cycles_per_hour)
        hours = _non_negative("operation.hours_per_year", self.hours_per_year)
        if hours > MAX_HOURS_PER_YEAR:
            raise InvalidInput(f"a year has at most {MAX_HOURS_PER_YEAR:g} hours",
                               errors=[{"field": "operation.hours_per_year", "value": hours,
                                        "limit": {"le": MAX_HOURS_PER_YEAR}}])
        if isinstance(self.grippers, bool) or not isinstance(self.grippers, int) or self.grippers < 1:
            raise InvalidInput("grippers must be a whole number ≥ 1",
                               errors=[{"field": "operation.grippers", "value": self.grippers,
                                        "problem": "integer ≥ 1", "limit": {"ge": 1}}])
        _non_negative("operation.air_specific_energy_kwh_per_m3", self.air_specific_energy_kwh_per_m3)
        if self.price_per_kwh is not None:
            _non_negative("operation.price_per_kwh", self.price_per_kwh)
            if not (isinstance(self.currency, str) and self.currency.strip()):
                raise InvalidInput("a price needs its currency",
                                   errors=[{"field": "operation.currency", "value": self.currency,
                                            "problem": "required with price_per_kwh"}])
        if self.co2_kg_per_kwh is not None:
            _non_negative("operation.co2_kg_per_kwh", self.co2_kg_per_kwh)

    @property
    def cycles_per_year(self) -> float:
        """N = cycles_per_hour · hours_per_year · grippers."""
        return float(self.cycles_per_hour) * float(self.hours_per_year) * self.grippers


@dataclass(frozen=True)
class AnnualFigures:
    """Air, energy, cost and CO₂ over a year (docs/model.md §10), or of a saving over a year.

    air_m3 : normal m³;  energy_kwh : kWh;  cost : in ``currency`` (None without a price);
    co2_kg : kg (None without a grid factor). A saving may be negative (the chosen configuration
    takes more than its baseline).
    """

    air_m3: float
    energy_kwh: float
    cost: float | None
    currency: str | None
    co2_kg: float | None


@dataclass(frozen=True)
class AnnualSavings:
    """Savings per year against the reference design's best setting and against continuous suction.

    vs_reference : None when there is no admissible reference cell;  vs_continuous : the chosen
    configuration sucking throughout the holding time (C_EJ·t_P) minus its cycle's C.
    """

    vs_reference: AnnualFigures | None
    vs_continuous: AnnualFigures


def annual_figures(air_per_cycle_l: float, operation: Operation) -> AnnualFigures:
    """§10 for one configuration: its C (normal litres per cycle, ≥ 0) over the year of ``operation``."""
    return _per_year(scalar("air_per_cycle_l", limit("air_per_cycle_l", air_per_cycle_l, ge=0.0)), operation)


def _per_year(air_per_cycle_l: float, operation: Operation) -> AnnualFigures:
    # any sign: also the figures of a difference of two C
    air_m3 = air_per_cycle_l * operation.cycles_per_year / L_PER_M3
    energy = air_m3 * operation.air_specific_energy_kwh_per_m3
    return AnnualFigures(air_m3=air_m3, energy_kwh=energy,
                         cost=None if operation.price_per_kwh is None else energy * operation.price_per_kwh,
                         currency=operation.currency,
                         co2_kg=None if operation.co2_kg_per_kwh is None else energy * operation.co2_kg_per_kwh)


def savings_per_year(air_per_cycle_l: float, operation: Operation, *, reference_air_per_cycle_l: float | None,
                     continuous_air_per_cycle_l: float) -> AnnualSavings:
    """§10's savings: the annual figures of (baseline C − chosen C) for both baselines.

    air_per_cycle_l : the chosen configuration's C;  reference_air_per_cycle_l : the reference's
    best admissible C (None: no such cell, ``vs_reference`` None);  continuous_air_per_cycle_l :
    C_EJ·t_P of the chosen configuration. All normal litres per cycle.
    """
    c = scalar("air_per_cycle_l", limit("air_per_cycle_l", air_per_cycle_l, ge=0.0))
    continuous = scalar("continuous_air_per_cycle_l",
                        limit("continuous_air_per_cycle_l", continuous_air_per_cycle_l, ge=0.0))
    vs_reference = None
    if reference_air_per_cycle_l is not None:
        reference = scalar("reference_air_per_cycle_l",
                           limit("reference_air_per_cycle_l", reference_air_per_cycle_l, ge=0.0))
        vs_reference = _per_year(reference - c, operation)
    return AnnualSavings(vs_reference=vs_reference, vs_continuous=_per_year(continuous - c, operation))
