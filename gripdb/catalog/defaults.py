"""The default data set (issue 2). **Illustrative**: the paper's measured nGOI and leakage
values are not published in its text, so these numbers are plausible placeholders chosen to
exercise the method, not measurements. Every row says so in ``source``; replace them through
the API or ``gripdb data import``.
"""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from gripdb.catalog import rows
from gripdb.catalog.tables import (EJECTOR_CURVE_POINTS, EJECTORS, GRIPPERS, HOLDING_FACTORS, LEAKAGE_RATES,
                                   SURFACE_CLASSES)
from gripdb.core.pneumatics import DEFAULT_LEAK_REFERENCE_VOLUME_CM3
from gripdb.core.pneumatics.curve import NORMAL_PRESSURE_MBAR
from gripdb.models import Gripper

ILLUSTRATIVE = ("ILLUSTRATIVE default data set of gripdb, not measured values: the measurements of "
                "Gabriel et al., Machines 2021, 9(8):149 are not published in the paper's text. "
                "Replace with your own measurements.")

SURFACE_CLASS_ROWS = [
    ("plane", "flat surface"),
    ("gable", "135° gable, 5 mm round"),
    ("convex_dome", "convex dome, r 125 mm"),
    ("concave_dome", "concave dome, r 111 mm"),
    ("convex_arc", "convex arc (cylinder), r 125 mm"),
    ("concave_arc", "concave arc (cylinder), r 125 mm"),
]
#: (diameter mm, internal volume cm³) of the SAB bellows cups, 1.5 folds, NBR
GRIPPER_ROWS = [(30, 1.9), (40, 4.4), (50, 8.7), (60, 15.0)]
NGOI = {"plane": 1.00, "convex_arc": 0.90, "concave_arc": 0.90, "convex_dome": 0.85,
        "concave_dome": 0.85, "gable": 0.60}
RZ_RANGES_UM = [(0, 4), (4, 9), (9, 14), (14, 18)]
#: leak rate in mbar/s at 85 cm³ per diameter, per range of RZ_RANGES_UM
LEAK_MBAR_S = {30: (18, 20, 22, 24), 40: (12.6, 14, 15.4, 16.8), 50: (7.2, 8, 8.8, 9.6),
               60: (14.4, 16, 17.6, 19.2)}
#: (name, suction l/min, air consumption l/min, max vacuum mbar)
EJECTOR_ROWS = [("compact-1.0", 30, 45, 850), ("compact-1.5", 60, 90, 850), ("compact-2.5", 116, 180, 850)]
#: the valve of every default ejector (docs/model.md §8.4): t_sw s, h_min mbar, f_max Hz
VALVE = {"switching_time_s": 0.010, "min_hysteresis_mbar": 10.0, "max_switching_hz": 2.0}
#: The shape of an ejector characteristic from a Pneumax table (docs/model.md §8.1): suction flow in
#: Nl/s at a vacuum given in percent of p_n; the flow at the maximum vacuum (80 %) is 0.
CURVE_SHAPE_VACUUM_PERCENT = (0, 10, 20, 30, 40, 50, 60, 70, 80)
CURVE_SHAPE_NL_S = (10.9, 5.7, 3.8, 2.5, 1.4, 1.1, 0.8, 0.48, 0.0)
#: (name, suction at 0 mbar Nl/min, air consumption l/min): ejectors with that shape, scaled to
#: their suction at 0 mbar; the maximum vacuum is the shape's last point
CURVE_EJECTOR_ROWS = [("compact-1.5-curve", 60, 90)]
CURVE_NOTE = ("Curve: the shape of a Pneumax table (docs/model.md §8.1) scaled to this ejector's suction "
              "at 0 mbar.")


def curve_points(suction_at_zero_nl_min: float) -> list[tuple[float, float]]:
    """(Δp_j mbar, Q_j Nl/min) of :data:`CURVE_SHAPE_NL_S` scaled so that Q_0 is
    ``suction_at_zero_nl_min``: Δp_j = percent_j·p_n/100, Q_j = Q_0·shape_j/shape_0 (rounded to
    1e-3, which keeps the shape's strict order)."""
    return [(round(percent * NORMAL_PRESSURE_MBAR / 100.0, 3),
             round(suction_at_zero_nl_min * shape / CURVE_SHAPE_NL_S[0], 3))
            for percent, shape in zip(CURVE_SHAPE_VACUUM_PERCENT, CURVE_SHAPE_NL_S)]


def is_empty(session: Session) -> bool:
    return session.execute(select(func.count()).select_from(Gripper)).scalar_one() == 0


def load_defaults(session: Session) -> dict[str, int]:
    """Insert the default data set through the versioned write path (so it has revisions and a
    data-set version like any user data). Refuses to run on a non-empty catalogue."""
    counts = {"grippers": 0, "surface_classes": 0, "holding_factors": 0, "leakage_rates": 0, "ejectors": 0,
              "ejector_curve_points": 0}
    existing_classes = {row.name for row in session.execute(select(SURFACE_CLASSES.model)).scalars()}
    for name, description in SURFACE_CLASS_ROWS:
        if name not in existing_classes:
            rows.create_row(session, SURFACE_CLASSES, {"name": name, "description": description})
            counts["surface_classes"] += 1
    if not is_empty(session):
        return counts
    for diameter_mm, volume_cm3 in GRIPPER_ROWS:
        gripper = rows.create_row(session, GRIPPERS, {
            "name": f"SAB {diameter_mm}", "family": "SAB", "shape": "circular",
            "diameter_mm": float(diameter_mm), "effective_area_mm2": None,
            "internal_volume_cm3": float(volume_cm3), "material": "NBR",
            "notes": f"bellows suction cup, 1.5 folds, NBR. {ILLUSTRATIVE}"})
        counts["grippers"] += 1
        for surface_class, ngoi in NGOI.items():
            rows.create_row(session, HOLDING_FACTORS, {
                "gripper_id": gripper.id, "surface_class": surface_class, "ngoi": ngoi,
                "sample_count": None, "std_dev": None, "source": ILLUSTRATIVE})
            counts["holding_factors"] += 1
        for (rz_min, rz_max), rate in zip(RZ_RANGES_UM, LEAK_MBAR_S[diameter_mm]):
            rows.create_row(session, LEAKAGE_RATES, {
                "gripper_id": gripper.id, "rz_min_um": float(rz_min), "rz_max_um": float(rz_max),
                "leak_rate_mbar_s": float(rate), "reference_volume_cm3": DEFAULT_LEAK_REFERENCE_VOLUME_CM3, "source": ILLUSTRATIVE})
            counts["leakage_rates"] += 1
    for name, suction, air, vacuum in EJECTOR_ROWS:
        rows.create_row(session, EJECTORS, {
            "name": name, "suction_flow_l_min": float(suction), "air_consumption_l_min": float(air),
            "max_vacuum_mbar": float(vacuum), **VALVE, "source": ILLUSTRATIVE})
        counts["ejectors"] += 1
    for name, suction, air in CURVE_EJECTOR_ROWS:
        points = curve_points(float(suction))
        # suction_flow_l_min is Q_0, what the constant model of a caller ignoring the curve uses
        ejector = rows.create_row(session, EJECTORS, {
            "name": name, "suction_flow_l_min": float(suction), "air_consumption_l_min": float(air),
            "max_vacuum_mbar": points[-1][0], **VALVE, "source": f"{ILLUSTRATIVE} {CURVE_NOTE}"})
        counts["ejectors"] += 1
        for vacuum_mbar, flow_nl_min in points:
            rows.create_row(session, EJECTOR_CURVE_POINTS, {
                "ejector_id": ejector.id, "vacuum_mbar": vacuum_mbar, "suction_flow_nl_min": flow_nl_min,
                "source": f"{ILLUSTRATIVE} {CURVE_NOTE}"})
            counts["ejector_curve_points"] += 1
    return counts
