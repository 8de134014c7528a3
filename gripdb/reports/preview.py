"""A preview an engineer can check at a glance: SVG (vector overlay on an embedded raster) and PNG.

Shows, in the grip frame seen from the gripper (x right, y up): the outline and its holes, the
graspable area coloured by the surface class a cup of the preview diameter would see there
(full colour = feasible cup centres of that diameter, pale = graspable but too close to a
boundary for that cup), the exclusions (tilted, steps, sharp creases), gable crease lines, the
centre of mass and the frame axes, optional cups, axes with ticks in frame mm (origin at the
centre of mass, as every frame coordinate of the API), a scale bar and a legend.
"""

from __future__ import annotations

import base64
import functools
import io
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from gripdb.core.geometry.surface import SHARP_CREASE, STEP, TILTED, UNCOVERED
from gripdb.core.types import SURFACE_CLASSES, UNGRASPABLE
from gripdb.reports.colours import (
    CHOSEN_RGB,
    EXCLUSION_RGB,
    FRAME_X_RGB,
    FRAME_Y_RGB,
    GABLE_CREASE_RGB,
    SURFACE_CLASS_RGB,
    hex_colour,
    pale,
)

DEFAULT_PREVIEW_DIAMETER_MM = 40.0
_LEGEND_W = 230
_MARGIN = 24
_TITLE_H = 34
_AXIS_W = 46        # left of the picture: the y axis' mm labels
_AXIS_H = 22        # under it: the x axis' mm labels
_TICK_PX = 5


def _scene(geometry: Any, diameter_mm: float | None, cups: Sequence[Sequence[float]] | None,
           width_px: int) -> dict[str, Any]:
    """Everything both renderers draw, in canvas pixels."""
    from gripdb.core.geometry.pipeline import feasible_centres, surface_class_map

    view = geometry.view
    raster = view.raster
    h, w = raster.shape
    p = raster.pitch_mm
    d_show = float(diameter_mm) if diameter_mm is not None else DEFAULT_PREVIEW_DIAMETER_MM
    graspable = geometry.graspable
    cls = surface_class_map(geometry, d_show, where=graspable)
    feasible = feasible_centres(geometry, d_show) if diameter_mm is not None else np.zeros_like(graspable)

    # Each pixel gets the index of the last layer painted over it; the palette turns indices into
    # colours, and the indices left visible are what the legend lists.
    ex = view.exclusion
    names = list(SURFACE_CLASSES) + ["ungraspable"]
    codes = list(range(len(SURFACE_CLASSES))) + [UNGRASPABLE]
    layers: list[tuple[str, tuple[int, int, int], np.ndarray]] = [
        ("margin zone", EXCLUSION_RGB["margin zone"], ex != UNCOVERED),
        ("tilted", EXCLUSION_RGB["tilted"], ex == TILTED),
        ("step", EXCLUSION_RGB["step"], ex == STEP),
    ]
    for name, code in zip(names, codes):
        m = graspable & (cls == code)
        layers.append((name, pale(SURFACE_CLASS_RGB[name]), m & ~feasible))
        layers.append((name, SURFACE_CLASS_RGB[name], m & feasible))
    layers.append(("gable crease line", GABLE_CREASE_RGB, view.gable_line))
    layers.append(("sharp crease", EXCLUSION_RGB["sharp crease"], ex == SHARP_CREASE))
    layer_of = np.zeros((h, w), dtype=np.uint8)                     # 0: not covered, white
    for k, (_, _, mask) in enumerate(layers, start=1):
        layer_of[mask] = k
    palette = np.array([(255, 255, 255)] + [colour for _, colour, _ in layers], dtype=np.uint8)
    rgb = palette[layer_of]
    shown = {layers[k - 1][0] for k in np.unique(layer_of) if k}
    rgb = rgb[::-1]                                     # row 0 = highest y (image convention)

    span_x, span_y = w * p, h * p
    scale = (width_px - _LEGEND_W - 2 * _MARGIN - _AXIS_W) / span_x  # canvas px per mm
    height_px = int(math.ceil(span_y * scale)) + 2 * _MARGIN + _TITLE_H + _AXIS_H
    x0_mm = raster.origin_mm[0] - p / 2
    y1_mm = raster.origin_mm[1] + (h - 0.5) * p
    left_px = _MARGIN + _AXIS_W

    def to_px(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return left_px + (np.asarray(x) - x0_mm) * scale, _MARGIN + _TITLE_H + (y1_mm - np.asarray(y)) * scale

    # mm ticks on both axes, one step (1, 2 or 5 × 10^k) for both
    tick_mm = _nice(max(span_x, span_y) / 6)
    x_ticks = [(float(t), float(to_px(t, 0.0)[0])) for t in _multiples(x0_mm, x0_mm + span_x, tick_mm)]
    y_ticks = [(float(t), float(to_px(0.0, t)[1])) for t in _multiples(y1_mm - span_y, y1_mm, tick_mm)]

    rings = []
    for poly in getattr(geometry.outline, "geoms", []):
        for ring in [poly.exterior, *poly.interiors]:
            c = np.asarray(ring.coords)
            rings.append(np.column_stack(to_px(c[:, 0], c[:, 1])))
    cup_list = []
    if cups is not None and len(cups):
        cxy = np.asarray(cups, dtype=float).reshape(-1, 2)
        px, py = to_px(cxy[:, 0], cxy[:, 1])
        cup_list = list(zip(px, py))
    axis_len = _nice(0.15 * span_x)
    bar = _nice(0.2 * span_x)
    return {
        "width": width_px, "height": height_px, "rgb": rgb, "scale": scale, "to_px": to_px,
        "image_box": (left_px, _MARGIN + _TITLE_H, span_x * scale, span_y * scale),
        "x_ticks": x_ticks, "y_ticks": y_ticks,
        "rings": rings, "cups": cup_list, "cup_r_px": 0.5 * d_show * scale, "d_show": d_show,
        "diameter_given": diameter_mm is not None, "shown": shown, "axis_len": axis_len, "bar": bar,
        "com": to_px(0.0, 0.0), "x_tip": to_px(axis_len, 0.0), "y_tip": to_px(0.0, axis_len),
        "title": (f"grip side {geometry.grip_side} · pitch {p:g} mm · "
                  f"surface {geometry.surface_area_mm2 / 1e6:.3f} m² · "
                  f"graspable {geometry.graspable_area_mm2 / 1e6:.3f} m² · classes for d = {d_show:g} mm"),
    }


def _nice(x: float) -> float:
    """1, 2 or 5 × 10^k at or below x."""
    if x <= 0:
        return 1.0
    e = 10 ** math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * e <= x:
            return float(m * e)
    return float(e)


def _multiples(lo: float, hi: float, step: float) -> list[float]:
    """The multiples of step in [lo, hi], mm."""
    first = math.ceil(lo / step - 1e-9)
    return [k * step for k in range(first, math.floor(hi / step + 1e-9) + 1)]


def _tick_label(value_mm: float) -> str:
    return f"{value_mm:g}".replace("-", "\u2212")


def _legend_items(sc: dict[str, Any]) -> list[tuple[str, tuple[int, int, int]]]:
    """(label, colour) of what the picture shows: classes (full colour; pale without a diameter,
    when the picture has no full colour), the gable crease line, the exclusions; nothing the part
    does not have."""
    tone = (lambda col: col) if sc["diameter_given"] else pale
    items = [(name.replace("_", " "), tone(col)) for name, col in SURFACE_CLASS_RGB.items() if name in sc["shown"]]
    if "gable crease line" in sc["shown"]:
        items.append(("gable crease line", GABLE_CREASE_RGB))
    return items + [(name, col) for name, col in EXCLUSION_RGB.items() if name in sc["shown"]]


def _notes(sc: dict[str, Any]) -> list[str]:
    d = f'{sc["d_show"]:g} mm'
    if sc["diameter_given"]:
        return [f"class = what a cup of d = {d}", "centred there would touch", "full colour: feasible centres",
                "pale: graspable, too near a", "boundary for this cup"]
    return [f"class = what a cup of d = {d}", "centred there would touch", "(pale: no diameter given)"]


def render_preview_svg(geometry: Any, diameter_mm: float | None = None,
                       cups: Sequence[Sequence[float]] | None = None, width_px: int = 1100) -> str:
    """SVG preview of a :class:`~gripdb.core.geometry.pipeline.PartGeometry`.

    diameter_mm : cup diameter whose feasible centres are drawn in full colour (None: classes for
    a 40 mm footprint, no feasible region); cups : (n, 2) cup centres, frame mm.
    """
    from PIL import Image

    sc = _scene(geometry, diameter_mm, cups, width_px)
    buf = io.BytesIO()
    Image.fromarray(sc["rgb"]).save(buf, format="PNG", optimize=True)
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    ix, iy, iw, ih = sc["image_box"]
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{sc["width"]}" height="{sc["height"]}" '
           f'viewBox="0 0 {sc["width"]} {sc["height"]}" font-family="DejaVu Sans, sans-serif" font-size="13">',
           '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="{_MARGIN}" y="22" font-size="14">{_esc(sc["title"])}</text>',
           f'<image x="{ix:.1f}" y="{iy:.1f}" width="{iw:.1f}" height="{ih:.1f}" preserveAspectRatio="none" '
           f'style="image-rendering:pixelated" href="data:image/png;base64,{data}"/>']
    for ring in sc["rings"]:
        pts = " ".join(f"{x:.1f},{y:.1f}" for x, y in ring)
        out.append(f'<polygon points="{pts}" fill="none" stroke="black" stroke-width="1.2"/>')
    # the axes in mm: a frame round the picture, ticks and labels left and below
    bottom = iy + ih
    out.append(f'<rect x="{ix:.1f}" y="{iy:.1f}" width="{iw:.1f}" height="{ih:.1f}" fill="none" stroke="#555"/>')
    for value, x in sc["x_ticks"]:
        out.append(f'<path d="M{x:.1f},{bottom:.1f}v{_TICK_PX}" stroke="#555"/><text x="{x:.1f}" y="{bottom + 18:.1f}" '
                   f'text-anchor="middle" font-size="11">{_tick_label(value)}</text>')
    for value, y in sc["y_ticks"]:
        out.append(f'<path d="M{ix:.1f},{y:.1f}h{-_TICK_PX}" stroke="#555"/><text x="{ix - 8:.1f}" y="{y + 4:.1f}" '
                   f'text-anchor="end" font-size="11">{_tick_label(value)}</text>')
    out.append(f'<text x="{ix + iw + 8:.1f}" y="{bottom + 18:.1f}" font-size="11">x / mm</text>'
               f'<text x="{ix - 8:.1f}" y="{iy - 6:.1f}" text-anchor="end" font-size="11">y / mm</text>')
    cup, x_axis, y_axis = hex_colour(CHOSEN_RGB), hex_colour(FRAME_X_RGB), hex_colour(FRAME_Y_RGB)
    for k, (x, y) in enumerate(sc["cups"]):
        out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{sc["cup_r_px"]:.1f}" fill="none" stroke="{cup}" '
                   f'stroke-width="2"/><text x="{x:.1f}" y="{y + 4:.1f}" text-anchor="middle" '
                   f'fill="{cup}">{k + 1}</text>')
    (cx, cy), (xx, xy), (yx, yy) = sc["com"], sc["x_tip"], sc["y_tip"]
    # the frame axes on a white halo: they cross every class colour
    for tx, ty in ((xx, xy), (yx, yy)):
        out.append(f'<line x1="{cx:.1f}" y1="{cy:.1f}" x2="{tx:.1f}" y2="{ty:.1f}" stroke="white" stroke-width="5"/>')
    out.append(f'<line x1="{cx:.1f}" y1="{cy:.1f}" x2="{xx:.1f}" y2="{xy:.1f}" stroke="{x_axis}" stroke-width="2"/>'
               f'<text x="{xx + 4:.1f}" y="{xy + 4:.1f}" fill="{x_axis}">x</text>')
    out.append(f'<line x1="{cx:.1f}" y1="{cy:.1f}" x2="{yx:.1f}" y2="{yy:.1f}" stroke="{y_axis}" stroke-width="2"/>'
               f'<text x="{yx + 4:.1f}" y="{yy - 4:.1f}" fill="{y_axis}">y</text>')
    out.append(f'<circle cx="{cx:.1f}" cy="{cy:.1f}" r="7" fill="white" stroke="black" stroke-width="2"/>'
               f'<path d="M{cx - 7:.1f},{cy:.1f}H{cx + 7:.1f}M{cx:.1f},{cy - 7:.1f}V{cy + 7:.1f}" stroke="black"/>')
    # scale bar
    bx, by = _MARGIN, sc["height"] - 10
    blen = sc["bar"] * sc["scale"]
    out.append(f'<path d="M{bx},{by}h{blen:.1f}" stroke="black" stroke-width="3"/>'
               f'<text x="{bx + blen + 6:.1f}" y="{by + 4}">{sc["bar"]:g} mm</text>')
    # legend
    lx = sc["width"] - _LEGEND_W + 10
    ly = _MARGIN + _TITLE_H
    out.append(f'<text x="{lx}" y="{ly}" font-weight="bold">legend</text>')
    items = _legend_items(sc)
    for k, (label, col) in enumerate(items):
        y = ly + 20 + 20 * k
        out.append(f'<rect x="{lx}" y="{y - 11}" width="14" height="14" fill="{hex_colour(col)}" stroke="#555"/>'
                   f'<text x="{lx + 20}" y="{y}">{_esc(label)}</text>')
    y = ly + 20 + 20 * len(items)
    out.append(f'<circle cx="{lx + 7}" cy="{y - 4}" r="6" fill="white" stroke="black" stroke-width="2"/>'
               f'<text x="{lx + 20}" y="{y}">centre of mass</text>')
    y += 20
    for k, note in enumerate(_notes(sc)):
        out.append(f'<text x="{lx}" y="{y + 15 * k}" font-size="11">{_esc(note)}</text>')
    out.append("</svg>")
    return "\n".join(out)


def render_preview_png(geometry: Any, diameter_mm: float | None = None,
                       cups: Sequence[Sequence[float]] | None = None, width_px: int = 1100) -> bytes:
    """PNG bytes of the same preview as :func:`render_preview_svg` (Pillow)."""
    from PIL import Image, ImageDraw

    sc = _scene(geometry, diameter_mm, cups, width_px)
    img = Image.new("RGB", (sc["width"], sc["height"]), "white")
    ix, iy, iw, ih = sc["image_box"]
    layer = Image.fromarray(sc["rgb"]).resize((max(1, int(round(iw))), max(1, int(round(ih)))), Image.NEAREST)
    img.paste(layer, (int(round(ix)), int(round(iy))))
    draw = ImageDraw.Draw(img)
    font, small = _png_font(13), _png_font(11)
    # text anchored at its baseline ("ls", "ms"), at the same points as the SVG's <text>
    draw.text((_MARGIN, 22), sc["title"], fill="black", font=_png_font(14), anchor="ls")
    for ring in sc["rings"]:
        draw.line([tuple(pt) for pt in ring] + [tuple(ring[0])], fill="black", width=1)
    # the axes in mm, as in the SVG
    bottom = iy + ih
    draw.rectangle([ix, iy, ix + iw, bottom], outline=(85, 85, 85))
    for value, x in sc["x_ticks"]:
        draw.line([(x, bottom), (x, bottom + _TICK_PX)], fill=(85, 85, 85))
        draw.text((x, bottom + 18), _tick_label(value), fill="black", font=small, anchor="ms")
    for value, y in sc["y_ticks"]:
        draw.line([(ix, y), (ix - _TICK_PX, y)], fill=(85, 85, 85))
        draw.text((ix - 8, y + 4), _tick_label(value), fill="black", font=small, anchor="rs")
    draw.text((ix + iw + 8, bottom + 18), "x / mm", fill="black", font=small, anchor="ls")
    draw.text((ix - 8, iy - 6), "y / mm", fill="black", font=small, anchor="rs")
    r = sc["cup_r_px"]
    for k, (x, y) in enumerate(sc["cups"]):
        draw.ellipse([x - r, y - r, x + r, y + r], outline=CHOSEN_RGB, width=2)
        draw.text((x, y + 4), str(k + 1), fill=CHOSEN_RGB, font=font, anchor="ms")
    (cx, cy), (xx, xy), (yx, yy) = sc["com"], sc["x_tip"], sc["y_tip"]
    for tip in ((xx, xy), (yx, yy)):                    # the frame axes on a white halo, as in the SVG
        draw.line([(cx, cy), tip], fill="white", width=5)
    draw.line([(cx, cy), (xx, xy)], fill=FRAME_X_RGB, width=2)
    draw.text((xx + 4, xy + 4), "x", fill=FRAME_X_RGB, font=font, anchor="ls")
    draw.line([(cx, cy), (yx, yy)], fill=FRAME_Y_RGB, width=2)
    draw.text((yx + 4, yy - 4), "y", fill=FRAME_Y_RGB, font=font, anchor="ls")
    draw.ellipse([cx - 7, cy - 7, cx + 7, cy + 7], fill="white", outline="black", width=2)
    draw.line([(cx - 7, cy), (cx + 7, cy)], fill="black")
    draw.line([(cx, cy - 7), (cx, cy + 7)], fill="black")
    bx, by = _MARGIN, sc["height"] - 10
    blen = sc["bar"] * sc["scale"]
    draw.line([(bx, by), (bx + blen, by)], fill="black", width=3)
    draw.text((bx + blen + 6, by + 4), f'{sc["bar"]:g} mm', fill="black", font=font, anchor="ls")
    lx = sc["width"] - _LEGEND_W + 10
    ly = _MARGIN + _TITLE_H
    draw.text((lx, ly), "legend", fill="black", font=_png_font(13, bold=True), anchor="ls")
    items = _legend_items(sc)
    for k, (label, col) in enumerate(items):
        y = ly + 20 + 20 * k
        draw.rectangle([lx, y - 11, lx + 14, y + 3], fill=col, outline=(85, 85, 85))
        draw.text((lx + 20, y), label, fill="black", font=font, anchor="ls")
    y = ly + 20 + 20 * len(items)
    draw.ellipse([lx + 1, y - 10, lx + 13, y + 2], fill="white", outline="black", width=2)
    draw.text((lx + 20, y), "centre of mass", fill="black", font=font, anchor="ls")
    y += 20
    for k, note in enumerate(_notes(sc)):
        draw.text((lx, y + 15 * k), note, fill="black", font=small, anchor="ls")
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=True)
    return buf.getvalue()


@functools.lru_cache(maxsize=8)
def _png_font(size_px: int, bold: bool = False):
    """DejaVu Sans, the font matplotlib ships and draws the report with: unlike Pillow's built-in
    font it has the ², Δ and Ø the labels use."""
    import matplotlib
    from PIL import ImageFont

    name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
    return ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / name), size_px)


def _esc(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
