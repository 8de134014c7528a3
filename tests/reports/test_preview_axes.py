"""The part preview has axes in mm (issue 17: the configurator shows the preview "with axes in
mm"): ticks under and left of the picture, labelled in grip-frame mm, whose origin is the centre of
mass. Checked against two other marks of the same drawing: the centre-of-mass marker (drawn at
frame (0, 0)) and the scale bar (its length in px is its mm times the drawing's scale)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import pytest

from gripdb.core.geometry.pipeline import analyse_part
from gripdb.reports import preview
from tests.reports.test_colours import plate_with_hole

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def svg():
    v, f = plate_with_hole()
    geometry = analyse_part(v, f)
    return geometry, ET.fromstring(preview.render_preview_svg(geometry, diameter_mm=40.0))


def _ticks(root, anchor: str) -> list[tuple[float, float, float]]:
    """(value mm, x px, y px) of the tick labels with this text-anchor."""
    out = []
    for t in root.iter(SVG + "text"):
        if t.get("text-anchor") == anchor and t.get("font-size") == "11" and re.fullmatch(r"−?\d+", t.text or ""):
            out.append((float(t.text.replace("−", "-")), float(t.get("x")), float(t.get("y"))))
    return out


def test_the_preview_has_mm_ticks_on_both_axes_consistent_with_the_centre_of_mass_and_the_scale_bar(svg):
    geometry, root = svg
    x_ticks = _ticks(root, "middle")
    y_ticks = _ticks(root, "end")
    # the plate is 400 × 300 mm: ticks every 50 mm (a 1-2-5 step, about 6 per side) span it
    assert [v for v, _, _ in x_ticks] == [-200, -150, -100, -50, 0, 50, 100, 150, 200]
    assert [v for v, _, _ in y_ticks] == [-150, -100, -50, 0, 50, 100, 150]
    # the scale bar: "M{x},{y}h{length}" drawn with its label "50 mm"
    bar = next(p for p in root.iter(SVG + "path") if p.get("stroke-width") == "3")
    bar_px = float(re.search(r"h([\d.]+)", bar.get("d")).group(1))
    bar_label = next(t.text for t in root.iter(SVG + "text") if t.text and t.text.endswith(" mm") and "·" not in t.text
                     and "/" not in t.text and "d =" not in t.text)
    px_per_mm = bar_px / float(bar_label.split()[0])
    for ticks, coordinate in ((x_ticks, 1), (y_ticks, 2)):
        for (v0, *p0), (v1, *p1) in zip(ticks, ticks[1:]):
            # y grows downwards on the canvas while frame y grows upwards
            step_px = (p1[coordinate - 1] - p0[coordinate - 1]) * (1 if coordinate == 1 else -1)
            assert step_px == pytest.approx((v1 - v0) * px_per_mm, abs=0.15)
    # the 0 ticks lie on the centre-of-mass marker, the frame's origin (y labels sit 4 px below their tick)
    com = next(c for c in root.iter(SVG + "circle") if c.get("r") == "7")
    zero_x = next(x for v, x, _ in x_ticks if v == 0)
    zero_y = next(y for v, _, y in y_ticks if v == 0) - 4
    assert zero_x == pytest.approx(float(com.get("cx")), abs=0.15)
    assert zero_y == pytest.approx(float(com.get("cy")), abs=0.15)


def test_the_png_preview_is_as_tall_as_the_svg(svg):
    from io import BytesIO

    from PIL import Image

    geometry, root = svg
    png = Image.open(BytesIO(preview.render_preview_png(geometry, diameter_mm=40.0)))
    assert png.size == (int(root.get("width")), int(root.get("height")))
