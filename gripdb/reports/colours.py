"""The one colour table of every picture gripdb draws: the part preview (SVG, PNG), the report
figure (SVG, PNG) and the 3D layout (GLB face colours).

A reader who has learnt that blue is a plane cup position in the preview finds a blue cup on a
plane in the report and in the CAD viewer. The table is chosen so that no two meanings that can
appear in one picture share a hue:

- surface classes (docs/model.md §1) are the only saturated hues, one per class;
- what excludes a cup centre (margin zone, tilted, step, sharp crease) is a grey ramp, darker for
  the harsher exclusion, so an exclusion never reads as a class;
- red marks what was chosen (the best cell, the chosen configuration, the preview's cups), and no
  class is red;
- the cells of the (Δp, Δp_min) grid that are not admissible are greys told apart by hatching,
  keyed by the reason's name (``gripdb.core.pneumatics.REASONS``), with styles also for reasons the
  model does not give yet, so the figure needs no change when it does.

All colours are 8-bit sRGB triples; :func:`hex_colour` gives the form SVG and matplotlib take,
:func:`rgba` the form trimesh's face colours take, :func:`pale` the preview's pale variant.
"""

from __future__ import annotations

from dataclasses import dataclass

RGB = tuple[int, int, int]

#: fill per surface class (docs/model.md §1), plus ``ungraspable`` (a footprint no class fits)
SURFACE_CLASS_RGB: dict[str, RGB] = {
    "plane": (78, 121, 167),
    "gable": (242, 142, 43),
    "convex_dome": (89, 161, 79),
    "concave_dome": (118, 183, 178),
    "convex_arc": (237, 201, 72),
    "concave_arc": (156, 117, 95),
    "ungraspable": (176, 122, 161),
}
#: a cup whose surface class the result does not name
UNCLASSIFIED_RGB: RGB = (127, 127, 127)
#: what excludes a cup centre, in the preview: a grey ramp, darker = harsher
EXCLUSION_RGB: dict[str, RGB] = {
    "margin zone": (236, 236, 236),
    "tilted": (172, 172, 172),
    "step": (110, 110, 110),
    "sharp crease": (25, 25, 25),
}
#: the crease line of a gable: a darker gable orange, read as part of the gable
GABLE_CREASE_RGB: RGB = (160, 80, 0)
#: the part: its fill in the report's layout panel and its faces in the 3D layout
PART_RGB: RGB = (214, 214, 214)
PART_EDGE_RGB: RGB = (64, 64, 64)
#: what was chosen: the best cell, the chosen configuration's bar, the preview's cups
CHOSEN_RGB: RGB = (214, 39, 40)
#: the other configurations' bars
CANDIDATE_RGB: RGB = (150, 150, 150)
#: the reference design's line
REFERENCE_RGB: RGB = (70, 70, 70)
#: text that says something is missing (no feasible cell, not placeable)
WARNING_RGB: RGB = (160, 0, 0)
#: the grip frame's axes (the CAD convention: x red, y green)
FRAME_X_RGB: RGB = (192, 0, 0)
FRAME_Y_RGB: RGB = (0, 128, 0)
#: matplotlib colour map of the admissible cells' air consumption: perceptually uniform, and its
#: dark blue … yellow never meets the greys of the inadmissible cells
AIR_CONSUMPTION_CMAP = "viridis"


@dataclass(frozen=True)
class CellStyle:
    """How the cells of one inadmissibility reason are drawn: a grey ``face``, a matplotlib
    ``hatch`` pattern (None: plain) in :data:`HATCH_RGB`, and the legend's ``label``."""

    face: RGB
    hatch: str | None
    label: str


HATCH_RGB: RGB = (80, 80, 80)
#: every reason a cell can be inadmissible, by name (``ok`` cells are coloured by C instead). The
#: first four are ``gripdb.core.pneumatics.REASONS``; the last three are the reasons the model is
#: to add (leakage beyond the ejector's suction, hysteresis under a gauge's minimum, more switching
#: than a valve allows). ``minimum_not_below_target`` cells (Δp_min ≥ Δp) lie on or below the
#: hysteresis axis' zero and are not drawn; the style is there for a figure that draws them.
INADMISSIBLE_STYLES: dict[str, CellStyle] = {
    "minimum_not_below_target": CellStyle((245, 245, 245), "--", "no hysteresis (Δp_min ≥ Δp)"),
    "above_ejector_max": CellStyle((140, 140, 140), None, "Δp above the ejector's maximum vacuum"),
    "target_not_reached_in_process_time": CellStyle((190, 190, 190), "//", "Δp not reached within t_P"),
    "below_required_minimum": CellStyle((222, 222, 222), None, "part not held (Δp_min < Δp_req)"),
    "leak_exceeds_suction": CellStyle((125, 125, 125), "xx", "leakage exceeds the ejector's suction"),
    "hysteresis_below_minimum": CellStyle((205, 205, 205), "\\\\", "hysteresis below the minimum"),
    "switching_too_frequent": CellStyle((165, 165, 165), "..", "switching too frequent"),
}


def inadmissible_style(reason: str) -> CellStyle:
    """The style of ``reason``; a name not in :data:`INADMISSIBLE_STYLES` (a reason newer than this
    table) gets a light cross-hatch labelled with the name itself, so it is still told apart."""
    style = INADMISSIBLE_STYLES.get(reason)
    return style if style is not None else CellStyle((235, 235, 235), "++", reason.replace("_", " "))


def surface_class_rgb(name: str | None) -> RGB:
    """The colour of a surface class name; None or an unknown name (a class added to the data but
    never produced by the geometry) is :data:`UNCLASSIFIED_RGB`."""
    return SURFACE_CLASS_RGB.get(name, UNCLASSIFIED_RGB) if name is not None else UNCLASSIFIED_RGB


def hex_colour(rgb: RGB) -> str:
    """``#rrggbb``, for SVG and matplotlib."""
    return "#%02x%02x%02x" % tuple(rgb)


def rgba(rgb: RGB) -> tuple[int, int, int, int]:
    """(r, g, b, 255), for trimesh face colours."""
    return (*rgb, 255)


def pale(rgb: RGB, share: float = 0.45) -> RGB:
    """``share`` of ``rgb`` over white: the preview's "graspable, but not a feasible centre"."""
    return tuple(int(share * c + (1.0 - share) * 255) for c in rgb)
