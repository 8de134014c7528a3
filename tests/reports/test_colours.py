"""The one colour table: what it promises (every class and exclusion has a colour, no two meanings of
one picture share it, exclusions are greys) and that every picture draws with it — the preview PNG
and SVG, the report figure's cups, the 3D layout's faces."""

from __future__ import annotations

import io
import itertools
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh
from PIL import Image

from gripdb.core.geometry import analyse_part
from gripdb.core.types import SURFACE_CLASSES
from gripdb.reports import colours, layout, preview
from tests.core.geometry.meshes import plate_with_hole
from tests.meshes import plate

SVG = "{http://www.w3.org/2000/svg}"


def test_every_surface_class_and_exclusion_has_its_own_colour():
    assert set(colours.SURFACE_CLASS_RGB) == set(SURFACE_CLASSES) | {"ungraspable"}
    class_colours = list(colours.SURFACE_CLASS_RGB.values())
    exclusion_colours = list(colours.EXCLUSION_RGB.values())
    marks = [colours.GABLE_CREASE_RGB, colours.CHOSEN_RGB, colours.FRAME_X_RGB, colours.FRAME_Y_RGB]
    pales = [colours.pale(c) for c in class_colours]
    preview_colours = class_colours + pales + exclusion_colours + marks
    assert len(set(preview_colours)) == len(preview_colours)
    # any two colours of one preview at least 40 apart in RGB, but two pale ones (the secondary
    # "graspable, not for this cup"; 0.45 of the full colours' distance) at least 25
    for a, b in itertools.combinations(preview_colours, 2):
        assert np.linalg.norm(np.subtract(a, b)) >= (25 if a in pales and b in pales else 40), (a, b)
    # exclusions are a grey ramp, darker for the harsher: margin zone, tilted, step, sharp crease
    assert all(r == g == b for r, g, b in exclusion_colours)
    assert [c[0] for c in exclusion_colours] == sorted((c[0] for c in exclusion_colours), reverse=True)
    # nothing that marks a class is grey, and no class is the red of "chosen"
    assert all(max(c) - min(c) >= 40 for c in class_colours)


def test_helpers():
    assert colours.hex_colour((78, 121, 167)) == "#4e79a7"
    assert colours.rgba((1, 2, 3)) == (1, 2, 3, 255)
    assert colours.pale((0, 100, 255)) == (140, 185, 255)            # 0.45·c + 0.55·255, floored
    assert colours.surface_class_rgb(None) == colours.UNCLASSIFIED_RGB
    assert colours.surface_class_rgb("a_class_the_geometry_never_gives") == colours.UNCLASSIFIED_RGB
    unknown = colours.inadmissible_style("some_future_reason")
    assert unknown.label == "some future reason" and unknown.hatch
    assert unknown not in colours.INADMISSIBLE_STYLES.values()


@pytest.fixture(scope="module")
def plate_geometry():
    v, f = plate_with_hole()
    return analyse_part(v, f)


def legend_swatches(svg: str) -> dict[str, str]:
    """{label: fill} of the preview's legend: each 14 px swatch <rect> precedes its label."""
    elements = list(ET.fromstring(svg))
    return {label.text: rect.get("fill") for rect, label in itertools.pairwise(elements)
            if rect.tag == SVG + "rect" and label.tag == SVG + "text" and rect.get("width") == "14"}


def test_preview_draws_with_the_table(plate_geometry):
    """A flat plate with a hole is one plane: its feasible centres (most of it) are the plane's
    colour, the ring too near a boundary for a 40 mm cup the plane's pale colour."""
    png = Image.open(io.BytesIO(preview.render_preview_png(plate_geometry, diameter_mm=40.0))).convert("RGB")
    pixels = np.asarray(png).reshape(-1, 3)
    found, counts = np.unique(pixels, axis=0, return_counts=True)
    by_count = [tuple(int(v) for v in c) for c in found[np.argsort(counts)[::-1]]]
    non_white = [c for c in by_count if c != (255, 255, 255)]
    assert non_white[0] == colours.SURFACE_CLASS_RGB["plane"]
    assert colours.pale(colours.SURFACE_CLASS_RGB["plane"]) in by_count
    for name in ("gable", "convex_dome", "concave_arc"):               # classes a plate does not have
        assert colours.SURFACE_CLASS_RGB[name] not in by_count, name
    # the SVG's legend: a swatch of the table's colour per class shown, none for absent ones
    swatch = legend_swatches(preview.render_preview_svg(plate_geometry, diameter_mm=40.0))
    assert swatch["plane"] == colours.hex_colour(colours.SURFACE_CLASS_RGB["plane"])
    assert "gable" not in swatch and "gable crease line" not in swatch
    # without a diameter nothing is drawn in full colour, and the legend's swatches are pale too
    swatch = legend_swatches(preview.render_preview_svg(plate_geometry))
    assert swatch["plane"] == colours.hex_colour(colours.pale(colours.SURFACE_CLASS_RGB["plane"]))


def test_layout_faces_use_the_table():
    part = plate(100, 100)
    cups = [{"position_mm": [10.0, -5.0, 0.0], "normal": [0.0, 0.0, 1.0], "surface_class": "gable"},
            {"position_mm": [-20.0, 30.0, 0.0], "normal": [0.0, 0.0, 1.0], "surface_class": None}]
    mesh = layout.layout_mesh(part.vertices, part.faces, cups, 30.0)
    n_part, n_cup = len(part.faces), 4 * 48
    faces = mesh.visual.face_colors
    assert (faces[:n_part] == colours.rgba(colours.PART_RGB)).all()
    assert (faces[n_part:n_part + n_cup] == colours.rgba(colours.SURFACE_CLASS_RGB["gable"])).all()
    assert (faces[n_part + n_cup:] == colours.rgba(colours.UNCLASSIFIED_RGB)).all()
    scene = trimesh.load(io.BytesIO(layout.layout_glb(part.vertices, part.faces, cups, 30.0)), file_type="glb",
                         process=False)
    assert (scene.geometry["cup-1"].visual.vertex_colors == colours.rgba(colours.SURFACE_CLASS_RGB["gable"])).all()
    assert (scene.geometry["part"].visual.vertex_colors == colours.rgba(colours.PART_RGB)).all()
