"""Parameters of the geometry pipeline (docs/model.md §6.1–§6.7), one frozen, hashable object.

Every number the pipeline uses that is not a physical fact of the part is a named field here,
with its unit in the name. The object is hashable (cache key of derived geometry per
(part, params)) and round-trips through :meth:`GeometryParams.to_dict` /
:meth:`GeometryParams.from_dict` (provenance records).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from gripdb.core.errors import InvalidInput

GRIP_SIDES = ("+z", "-z", "auto")
#: the pitch the pipeline uses when none is asked for; raised, not refused, on huge parts
DEFAULT_PITCH_MM = 2.0
MASS_MODELS = ("surface", "vertices")


@dataclass(frozen=True)
class GeometryParams:
    """Settings of the geometry pipeline. All lengths in mm, angles in degrees.

    Raster (docs/model.md §6.4)
        pitch_mm = 2.0 (``DEFAULT_PITCH_MM``)
            Raster pitch. The part's pitch floor is the finest pitch at which the raster of its
            bounding box in the PCA frame stays within ``max_raster_pixels``
            (≈ √(box area / max_raster_pixels)). The default pitch is raised to the floor when
            it is finer (a huge part); any other pitch below the floor is refused
            (:meth:`pitch_below_floor`): it asked for a resolution this part cannot have.
        max_raster_pixels = 500_000
            Cap on H·W of the height map. Time and memory grow with it: on the example door
            (1000 × 800 mm) 500 k pixels cost 5–10 s of analysis, an 11 MB cached geometry and
            1–1.8 s per preview or surface-class query; 2 M pixels cost 14–17 s, 43 MB and
            6–13 s (``bench/bench_limits.py``, docs/benchmarks.md § Compute limits).
        edge_supersample = 4
            The distances to the outline and holes come from a coverage raster this many times
            finer (capped at 16 M pixels), so edge margins are resolved to pitch/(2·factor)
            instead of pitch/2; 1 = off.
    Mass (docs/model.md §6.2)
        mass_model = "surface"
            ``"surface"``: uniform sheet thickness, the centre of mass and principal axes are the
            exact area moments of the triangles and the mass points are area-weighted samples.
            ``"vertices"``: the paper's assumption, every distinct mesh vertex is one equal mass.
        mass_points = 20_000
            Number of equal-mass surface samples used for the segmentation (step 7).
        seed = 0
            Seed of the sampler (the only randomness of the pipeline).
        center_of_mass_mm = None
            Caller's override of the centre of mass, original coordinates (x, y, z) mm. The
            frame origin moves there; the axes stay the part's principal axes.
    Frame (docs/model.md §6.3)
        grip_side = "auto"
            ``"+z"`` / ``"-z"``: the side of the PCA frame the cups approach from;
            ``"auto"``: the side with the larger graspable area (ties within
            ``auto_side_tie_rel`` go to ``+z``, which the sign rule points at the convex side).
        auto_side_tie_rel = 0.01
    Graspable area (docs/model.md §6.5)
        tilt_limit_deg = 30.0
            Largest angle between the surface normal and the grip direction.
        edge_margin_mm = 5.0
            Margin kept from every boundary of the graspable surface: outer edge, holes,
            steep flanks, height steps and sharp creases.
        tolerance_zone_mm = 2.0
            Added to d/2 when eroding the graspable area into the feasible cup centres.
        step_tolerance_mm = 0.5
            A height difference between 4-neighbour pixels that differs by more than this from
            the one their normals predict (pitch · mean slope) is a step (both pixels excluded):
            walls parallel to the grip direction, overlaps, scan tears.
        normal_smoothing_mm = 2.0
            Gaussian sigma used to smooth the per-pixel face normals (scan noise); 0 = off.
    Creases (docs/model.md §6.5–§6.6)
        crease_probe_mm = 6.0
            Creases are found by comparing normals at ±probe across each pixel (4 directions);
            must exceed the half-width of the crease's round (5 mm round at 45° → 1.9 mm).
        gable_dihedral_deg = 45.0
            Normal change across the crease of the paper's gable (α = 135° → 180° − 135°).
        gable_tolerance_deg = 15.0
            Creases with a normal change in ``gable_dihedral ± tolerance`` are gables; sharper
            ones are boundaries of the graspable area; gentler ones are left to the quadric fit.
        valley_is_gable = False
            Whether a concave crease (valley, seen from the grip side) in the gable range counts
            as a gable. The paper's test object is a ridge, so by default a valley is a sharp
            crease (excluded).
        gable_reach = 1.0
            A cup centre is on a gable when a gable crease line passes within
            ``gable_reach · d/2`` of it (1.0: the footprint straddles the crease).
    Surface class (docs/model.md §6.6)
        curvature_threshold_per_mm = 0.002
            A principal curvature below this (radius above 500 mm) counts as flat.
        fit_residual_max_mm = 0.5
            RMS residual of the quadric fit over the footprint above which the surface is
            neither plane, arc nor dome (steps, bumps, kinks): ungraspable.
        min_footprint_coverage = 0.9
            Share of the footprint's pixels that must carry surface for a fit.
    Outline (docs/model.md §6.4)
        outline_simplify_mm = 0.5
            Douglas–Peucker tolerance for the outline polygons.
        min_ring_area_mm2 = 0.0
            Rings (islands or holes) smaller than this are dropped; 0 = keep all rings of at
            least 2 pixels (single-pixel specks are always dropped).
    """

    pitch_mm: float = DEFAULT_PITCH_MM
    max_raster_pixels: int = 500_000
    edge_supersample: int = 4
    mass_model: str = "surface"
    mass_points: int = 20_000
    seed: int = 0
    center_of_mass_mm: tuple[float, float, float] | None = None
    grip_side: str = "auto"
    auto_side_tie_rel: float = 0.01
    tilt_limit_deg: float = 30.0
    edge_margin_mm: float = 5.0
    tolerance_zone_mm: float = 2.0
    step_tolerance_mm: float = 0.5
    normal_smoothing_mm: float = 2.0
    crease_probe_mm: float = 6.0
    gable_dihedral_deg: float = 45.0
    gable_tolerance_deg: float = 15.0
    valley_is_gable: bool = False
    gable_reach: float = 1.0
    curvature_threshold_per_mm: float = 0.002
    fit_residual_max_mm: float = 0.5
    min_footprint_coverage: float = 0.9
    outline_simplify_mm: float = 0.5
    min_ring_area_mm2: float = 0.0

    def __post_init__(self) -> None:
        errors: list[dict[str, Any]] = []

        def positive(name: str, allow_zero: bool = False) -> None:
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) \
                and math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
            if not ok:
                errors.append({"field": name, "value": _jsonable(value),
                               "problem": "must be a finite number " + (">= 0" if allow_zero else "> 0")})

        for name in ("pitch_mm", "crease_probe_mm", "gable_dihedral_deg", "curvature_threshold_per_mm",
                     "fit_residual_max_mm", "gable_reach"):
            positive(name)
        for name in ("edge_margin_mm", "tolerance_zone_mm", "step_tolerance_mm", "normal_smoothing_mm",
                     "gable_tolerance_deg", "outline_simplify_mm", "min_ring_area_mm2", "auto_side_tie_rel"):
            positive(name, allow_zero=True)
        if not (isinstance(self.tilt_limit_deg, (int, float)) and 0 < self.tilt_limit_deg < 90):
            errors.append({"field": "tilt_limit_deg", "value": _jsonable(self.tilt_limit_deg),
                           "problem": "must lie in (0, 90)"})
        if not (isinstance(self.min_footprint_coverage, (int, float))
                and 0 < self.min_footprint_coverage <= 1):
            errors.append({"field": "min_footprint_coverage", "value": _jsonable(self.min_footprint_coverage),
                           "problem": "must lie in (0, 1]"})
        for name, low in (("max_raster_pixels", 1024), ("mass_points", 16), ("edge_supersample", 1)):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
                errors.append({"field": name, "value": _jsonable(value), "limit": low,
                               "problem": f"must be an integer >= {low}"})
        if not (isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0):
            errors.append({"field": "seed", "value": _jsonable(self.seed), "problem": "must be an integer >= 0"})
        if self.grip_side not in GRIP_SIDES:
            errors.append({"field": "grip_side", "value": _jsonable(self.grip_side),
                           "problem": f"must be one of {list(GRIP_SIDES)}"})
        if self.mass_model not in MASS_MODELS:
            errors.append({"field": "mass_model", "value": _jsonable(self.mass_model),
                           "problem": f"must be one of {list(MASS_MODELS)}"})
        if not isinstance(self.valley_is_gable, bool):
            errors.append({"field": "valley_is_gable", "value": _jsonable(self.valley_is_gable),
                           "problem": "must be a boolean"})
        if self.center_of_mass_mm is not None:
            try:
                com = tuple(float(c) for c in self.center_of_mass_mm)
            except (TypeError, ValueError):
                com = ()
            if len(com) != 3 or not all(math.isfinite(c) for c in com):
                errors.append({"field": "center_of_mass_mm", "value": _jsonable(self.center_of_mass_mm),
                               "problem": "must be three finite numbers (x, y, z) in mm"})
            else:
                object.__setattr__(self, "center_of_mass_mm", com)  # lists -> hashable tuple
        if not errors and self.gable_tolerance_deg >= self.gable_dihedral_deg:
            errors.append({"field": "gable_tolerance_deg", "value": self.gable_tolerance_deg,
                           "limit": self.gable_dihedral_deg, "problem": "must be below gable_dihedral_deg"})
        if errors:
            raise InvalidInput("invalid geometry parameters: " + ", ".join(e["field"] for e in errors),
                               errors=errors)

    # ------------------------------------------------------------------ derived values
    @property
    def gable_range_deg(self) -> tuple[float, float]:
        """(low, high) normal change across a crease that counts as a gable, degrees."""
        return (self.gable_dihedral_deg - self.gable_tolerance_deg,
                self.gable_dihedral_deg + self.gable_tolerance_deg)

    def feasible_clearance_mm(self, diameter_mm: float) -> float:
        """Distance a feasible cup centre keeps from every graspable-area boundary:
        margin + d/2 + tolerance zone (docs/model.md §6.5)."""
        return self.edge_margin_mm + 0.5 * float(diameter_mm) + self.tolerance_zone_mm

    def footprint_clearance_mm(self, diameter_mm: float) -> float:
        """Distance a cup centre keeps from every graspable-area boundary when the cup's footprint
        (radius d/2) just lies in the graspable area: margin + d/2, without the tolerance zone
        (docs/model.md §6.9). A cup placed by the GA with an error up to the tolerance zone still
        lies there: that zone is the margin kept for the placement error, so a perturbed cup is
        judged by this clearance, not by :meth:`feasible_clearance_mm` again."""
        return self.edge_margin_mm + 0.5 * float(diameter_mm)

    @property
    def pitch_is_asked(self) -> bool:
        """Whether ``pitch_mm`` is a caller's pitch, one a part's floor can refuse: any but the
        default, which is raised to the floor instead (:meth:`pitch_below_floor`)."""
        return self.pitch_mm != DEFAULT_PITCH_MM

    def pitch_below_floor(self, floor_mm: float) -> InvalidInput | None:
        """The 422 for an asked pitch finer than the part's floor ``floor_mm`` (the finest pitch
        whose raster fits ``max_raster_pixels``), or None when the pitch stands or is the
        default (which is raised to the floor instead)."""
        if self.pitch_mm >= floor_mm or not self.pitch_is_asked:
            return None
        return InvalidInput(
            f"pitch_mm {self.pitch_mm:g} is finer than this part can be rasterised at: its raster would exceed "
            f"max_raster_pixels ({self.max_raster_pixels}); the finest pitch for this part is {floor_mm:g} mm",
            errors=[{"field": "pitch_mm", "value": self.pitch_mm, "problem": "below the part's pitch floor",
                     "limit": {"ge": floor_mm, "max_raster_pixels": self.max_raster_pixels}}])

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict of every field (provenance, cache keys)."""
        out = asdict(self)
        if out["center_of_mass_mm"] is not None:
            out["center_of_mass_mm"] = list(out["center_of_mass_mm"])
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> "GeometryParams":
        """Inverse of :meth:`to_dict`; unknown keys are an :class:`InvalidInput`."""
        data = dict(data or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InvalidInput("unknown geometry parameters: " + ", ".join(unknown),
                               errors=[{"field": k, "value": _jsonable(data[k]), "problem": "unknown parameter"}
                                       for k in unknown])
        return cls(**data)

    def replace(self, **changes: Any) -> "GeometryParams":
        """A copy with some fields changed (validated)."""
        data = self.to_dict()
        data.update(changes)
        return type(self).from_dict(data)


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)
