"""A preview an engineer can check at a glance: SVG (vector overlay on an embedded raster) and PNG.

Shows, in the grip frame seen from the gripper (x right, y up): the outline and its holes, the
graspable area coloured by the surface class a cup of the preview diameter would see there
(full colour = feasible cup centres of that diameter, pale = graspable but too close to a
boundary for that cup), the exclusions (tilted, steps, sharp creases), gable crease lines, the
centre of mass and the frame axes, optional cups, a scale bar and a legend.
"""

from __future__ import annotations

import base64
import io
import math
from typing import Any, Sequence

import numpy as np

from gripdb.core.geometry.surface import SHARP_CREASE, STEP, TILTED, UNCOVERED
from gripdb.core.types import SURFACE_CLASSES, UNGRASPABLE

CLASS_COLORS: dict[str, tuple[int, int, int]] = {
    "plane": (78, 121, 167),
    "gable": (242, 142, 43),
    "convex_dome": (225, 87, 89),
    "concave_dome": (118, 183, 178),
    "convex_arc": (89, 161, 79),
    "concave_arc": (237, 201, 72),
    "ungraspable": (176, 122, 161),
}
EXCLUSION_COLORS: dict[str, tuple[int, int, int]] = {
    "margin zone": (222, 222, 222),
    "tilted": (190, 176, 160),
    "step": (140, 86, 75),
    "sharp crease": (30, 30, 30),
}
GABLE_LINE_COLOR = (160, 80, 0)
DEFAULT_PREVIEW_DIAMETER_MM = 40.0
_LEGEND_W = 230
_MARGIN = 24
_TITLE_H = 34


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

    rgb = np.full((h, w, 3), 255, dtype=np.uint8)
    ex = view.exclusion
    rgb[ex != UNCOVERED] = EXCLUSION_COLORS["margin zone"]
    rgb[ex == TILTED] = EXCLUSION_COLORS["tilted"]
    rgb[ex == STEP] = EXCLUSION_COLORS["step"]
    names = list(SURFACE_CLASSES) + ["ungraspable"]
    codes = list(range(len(SURFACE_CLASSES))) + [UNGRASPABLE]
    for name, code in zip(names, codes):
        col = np.array(CLASS_COLORS[name], dtype=float)
        pale = (0.45 * col + 0.55 * 255).astype(np.uint8)
        m = graspable & (cls == code)
        rgb[m & ~feasible] = pale
        rgb[m & feasible] = col.astype(np.uint8)
    rgb[view.gable_line] = GABLE_LINE_COLOR
    rgb[ex == SHARP_CREASE] = EXCLUSION_COLORS["sharp crease"]
    rgb = rgb[::-1]                                     # row 0 = highest y (image convention)

    span_x, span_y = w * p, h * p
    scale = (width_px - _LEGEND_W - 2 * _MARGIN) / span_x  # canvas px per mm
    height_px = int(math.ceil(span_y * scale)) + 2 * _MARGIN + _TITLE_H
    x0_mm = raster.origin_mm[0] - p / 2
    y1_mm = raster.origin_mm[1] + (h - 0.5) * p

    def to_px(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _MARGIN + (np.asarray(x) - x0_mm) * scale, _MARGIN + _TITLE_H + (y1_mm - np.asarray(y)) * scale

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
    present = {name: bool((graspable & (cls == code)).any()) for name, code in zip(names, codes)}
    present["gable crease line"] = bool(view.gable_line.any())
    axis_len = _nice(0.15 * span_x)
    bar = _nice(0.2 * span_x)
    return {
        "width": width_px, "height": height_px, "rgb": rgb, "scale": scale, "to_px": to_px,
        "image_box": (_MARGIN, _MARGIN + _TITLE_H, span_x * scale, span_y * scale),
        "rings": rings, "cups": cup_list, "cup_r_px": 0.5 * d_show * scale, "d_show": d_show,
        "diameter_given": diameter_mm is not None, "present": present, "axis_len": axis_len, "bar": bar,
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


def _legend_items(sc: dict[str, Any]) -> list[tuple[str, tuple[int, int, int]]]:
    items = [(name.replace("_", " "), col) for name, col in CLASS_COLORS.items() if sc["present"].get(name)]
    if sc["present"]["gable crease line"]:
        items.append(("gable crease line", GABLE_LINE_COLOR))
    items += list(EXCLUSION_COLORS.items())
    return items


def _notes(sc: dict[str, Any]) -> list[str]:
    d = f'{sc["d_show"]:g} mm'
    if sc["diameter_given"]:
        return [f"class = what a cup of d = {d}", "centred there would touch", "full colour: feasible centres",
                "pale: graspable, too near a", "boundary for this cup"]
    return [f"class = what a cup of d = {d}", "centred there would touch", "(pale: no diameter given)"]


def _hex(c: tuple[int, int, int]) -> str:
    return "#%02x%02x%02x" % c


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
           f'viewBox="0 0 {sc["width"]} {sc["height"]}" font-family="sans-serif" font-size="13">',
           '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="{_MARGIN}" y="22" font-size="14">{_esc(sc["title"])}</text>',
           f'<image x="{ix:.1f}" y="{iy:.1f}" width="{iw:.1f}" height="{ih:.1f}" preserveAspectRatio="none" '
           f'style="image-rendering:pixelated" href="data:image/png;base64,{data}"/>']
    for ring in sc["rings"]:
        pts = " ".join(f"{x:.1f},{y:.1f}" for x, y in ring)
        out.append(f'<polygon points="{pts}" fill="none" stroke="black" stroke-width="1.2"/>')
    for k, (x, y) in enumerate(sc["cups"]):
        out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{sc["cup_r_px"]:.1f}" fill="none" stroke="#d62728" '
                   f'stroke-width="2"/><text x="{x:.1f}" y="{y + 4:.1f}" text-anchor="middle" '
                   f'fill="#d62728">{k + 1}</text>')
    (cx, cy), (xx, xy), (yx, yy) = sc["com"], sc["x_tip"], sc["y_tip"]
    out.append(f'<line x1="{cx:.1f}" y1="{cy:.1f}" x2="{xx:.1f}" y2="{xy:.1f}" stroke="#c00000" stroke-width="2"/>'
               f'<text x="{xx + 4:.1f}" y="{xy + 4:.1f}" fill="#c00000">x</text>')
    out.append(f'<line x1="{cx:.1f}" y1="{cy:.1f}" x2="{yx:.1f}" y2="{yy:.1f}" stroke="#008000" stroke-width="2"/>'
               f'<text x="{yx + 4:.1f}" y="{yy - 4:.1f}" fill="#008000">y</text>')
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
        out.append(f'<rect x="{lx}" y="{y - 11}" width="14" height="14" fill="{_hex(col)}" stroke="#555"/>'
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
    from PIL import Image, ImageDraw, ImageFont

    sc = _scene(geometry, diameter_mm, cups, width_px)
    img = Image.new("RGB", (sc["width"], sc["height"]), "white")
    ix, iy, iw, ih = sc["image_box"]
    layer = Image.fromarray(sc["rgb"]).resize((max(1, int(round(iw))), max(1, int(round(ih)))), Image.NEAREST)
    img.paste(layer, (int(round(ix)), int(round(iy))))
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=13)
        small = ImageFont.load_default(size=11)
    except TypeError:  # Pillow < 10.1
        font = small = ImageFont.load_default()
    draw.text((_MARGIN, 8), sc["title"].replace("²", "^2"), fill="black", font=font)  # no ² glyph
    for ring in sc["rings"]:
        draw.line([tuple(pt) for pt in ring] + [tuple(ring[0])], fill="black", width=1)
    r = sc["cup_r_px"]
    for k, (x, y) in enumerate(sc["cups"]):
        draw.ellipse([x - r, y - r, x + r, y + r], outline=(214, 39, 40), width=2)
        draw.text((x - 4, y - 7), str(k + 1), fill=(214, 39, 40), font=font)
    (cx, cy), (xx, xy), (yx, yy) = sc["com"], sc["x_tip"], sc["y_tip"]
    draw.line([(cx, cy), (xx, xy)], fill=(192, 0, 0), width=2)
    draw.text((xx + 4, xy - 7), "x", fill=(192, 0, 0), font=font)
    draw.line([(cx, cy), (yx, yy)], fill=(0, 128, 0), width=2)
    draw.text((yx + 4, yy - 14), "y", fill=(0, 128, 0), font=font)
    draw.ellipse([cx - 7, cy - 7, cx + 7, cy + 7], fill="white", outline="black", width=2)
    draw.line([(cx - 7, cy), (cx + 7, cy)], fill="black")
    draw.line([(cx, cy - 7), (cx, cy + 7)], fill="black")
    bx, by = _MARGIN, sc["height"] - 10
    blen = sc["bar"] * sc["scale"]
    draw.line([(bx, by), (bx + blen, by)], fill="black", width=3)
    draw.text((bx + blen + 6, by - 8), f'{sc["bar"]:g} mm', fill="black", font=font)
    lx = sc["width"] - _LEGEND_W + 10
    ly = _MARGIN + _TITLE_H
    draw.text((lx, ly - 12), "legend", fill="black", font=font)
    items = _legend_items(sc)
    for k, (label, col) in enumerate(items):
        y = ly + 20 + 20 * k
        draw.rectangle([lx, y - 11, lx + 14, y + 3], fill=col, outline=(85, 85, 85))
        draw.text((lx + 20, y - 11), label, fill="black", font=font)
    y = ly + 20 + 20 * len(items)
    draw.ellipse([lx + 1, y - 10, lx + 13, y + 2], fill="white", outline="black", width=2)
    draw.text((lx + 20, y - 11), "centre of mass", fill="black", font=font)
    y += 20
    for k, note in enumerate(_notes(sc)):
        draw.text((lx, y - 10 + 15 * k), note, fill="black", font=small)
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def _esc(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
