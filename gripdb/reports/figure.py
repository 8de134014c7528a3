"""The report figure of a finished dimensioning (docs/model.md §5–§6), SVG or PNG.

:func:`render_report_svg` / :func:`render_report_png` — one matplotlib figure, two encodings:

  (a) the chosen layout on the part's projected outline (grip frame, mm): holes, one circle of
      diameter d per cup at its ``frame_xy_mm``, coloured by surface class, the centre of mass
      (the frame origin), the mean of the cup centres (paper Eq. 2) and a scale bar;
  (b) the paper's Fig. 11 for the chosen configuration: air consumption C per cycle over
      (Δp, Δp − Δp_min), the inadmissible cells greyed out by reason, the line Δp_min = Δp_req
      and the best cell;
  (c) the least C of every (n, d) at the best's ejector (each configuration's ``best_cell``).

  SVG elements carry ids a client can address: ``part-outline``, ``hole-<k>``, ``cup-<i>``
  (1-based, in the order of ``placement.cups``), ``center-of-mass``, ``best-cell``,
  ``air-consumption``, ``inadmissible-<reason>``, ``bar-<n>x<d>``.

Pure functions of the stored result (no web framework, no ORM); deterministic: the same input
gives the same bytes.
"""

from __future__ import annotations

import io
import math
import threading
from typing import Any

import numpy as np

from gripdb.reports.colours import (
    AIR_CONSUMPTION_CMAP,
    CANDIDATE_RGB,
    CHOSEN_RGB,
    HATCH_RGB,
    INADMISSIBLE_STYLES,
    PART_EDGE_RGB,
    PART_RGB,
    REFERENCE_RGB,
    WARNING_RGB,
    hex_colour,
    inadmissible_style,
    surface_class_rgb,
)

#: at most this many bars in panel (c): more would not leave a tick label its line at 8 pt
MAX_BARS = 20
_MIN_BAR_SLOTS = 6
_FIGSIZE_IN = (19.0, 6.6)
_PNG_DPI = 100
# rcParams are process-global; the SVG id salt must be fixed while a figure is saved
_RC_LOCK = threading.Lock()
_RC = {"svg.hashsalt": "gripdb-report", "svg.fonttype": "none", "font.size": 9.0}


# ---------------------------------------------------------------------------------- selection
def best_configuration(result: dict[str, Any]) -> dict[str, Any] | None:
    """The entry of ``result["configurations"]`` the result's ``best`` was chosen from, or None."""
    best = result.get("best")
    if not best:
        return None
    for cfg in result.get("configurations") or []:
        if (cfg.get("feasible") and cfg.get("cup_count") == best["cup_count"]
                and cfg.get("gripper_id") == best["gripper_id"] and cfg.get("diameter_mm") == best["diameter_mm"]
                and cfg.get("ejector_id") == best["ejector_id"]):
            return cfg
    return None


def least_per_configuration(result: dict[str, Any]) -> list[dict[str, Any]]:
    """The least C of every (n, gripper) at the best's ejector, sorted by (d, n).

    Returns [{cup_count, gripper_id, diameter_mm, air_consumption_l (None: no feasible cell),
    placed (bool), chosen (bool)}]. Without a best (nothing feasible) the least over all ejectors.
    """
    best = result.get("best")
    ejector = best["ejector_id"] if best else None
    rows: dict[tuple[int, Any], dict[str, Any]] = {}
    for cfg in result.get("configurations") or []:
        key = (cfg["cup_count"], cfg["gripper_id"])
        row = rows.setdefault(key, {"cup_count": cfg["cup_count"], "gripper_id": cfg["gripper_id"],
                                    "diameter_mm": cfg["diameter_mm"], "air_consumption_l": None,
                                    "placed": False, "chosen": False})
        if not cfg.get("feasible"):           # the placement failed: no ejector, no grid
            continue
        if ejector is not None and cfg.get("ejector_id") != ejector:
            continue
        row["placed"] = True
        air = (cfg.get("best_cell") or {}).get("air_consumption_l")
        if air is not None and (row["air_consumption_l"] is None or air < row["air_consumption_l"]):
            row["air_consumption_l"] = float(air)
        if best and key == (best["cup_count"], best["gripper_id"]):
            row["chosen"] = True
    return sorted(rows.values(), key=lambda r: (r["diameter_mm"], r["cup_count"], str(r["gripper_id"])))


# ------------------------------------------------------------------------------------ figure
def render_report_svg(result: dict[str, Any], outline, *, title: str, footnote: str | None = None) -> str:
    """The report figure as an SVG document (text kept as ``<text>``, ids as in the module doc).

    result : a job result (``gripdb.jobs.compute.assemble``)
    outline : shapely (Multi)Polygon of the part's projection, grip frame, mm (``PartGeometry.outline``)
    """
    return _save(build_figure(result, outline, title=title, footnote=footnote), "svg").decode("utf-8")


def render_report_png(result: dict[str, Any], outline, *, title: str, footnote: str | None = None,
                      dpi: int = _PNG_DPI) -> bytes:
    """The same figure as :func:`render_report_svg`, PNG (1900 × 660 px at the default dpi)."""
    return _save(build_figure(result, outline, title=title, footnote=footnote), "png", dpi=dpi)


def _save(fig, fmt: str, dpi: int = _PNG_DPI) -> bytes:
    import matplotlib

    buf = io.BytesIO()
    with _RC_LOCK, matplotlib.rc_context(_RC):
        # no date / software version in the file: the same result gives the same bytes
        metadata = {"Date": None} if fmt == "svg" else {"Software": None}
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata)
    return buf.getvalue()


def build_figure(result: dict[str, Any], outline, *, title: str, footnote: str | None = None):
    """The report as a ``matplotlib.figure.Figure`` on an Agg canvas (not yet drawn); its axes are
    panels (a), (b), (c) in that order, then (b)'s colour bar."""
    import matplotlib

    # Figure + Agg canvas directly, never pyplot: no global figure manager, safe in worker threads
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    with _RC_LOCK, matplotlib.rc_context(_RC):
        fig = Figure(figsize=_FIGSIZE_IN, layout="constrained")
        FigureCanvasAgg(fig)
        ax_layout, ax_grid, ax_bars = fig.subplots(1, 3, width_ratios=[1.0, 1.15, 0.95])
        best = result.get("best")
        config = best_configuration(result)
        _panel_layout(ax_layout, outline, best, config)
        _panel_grid(fig, ax_grid, best, config)
        _panel_bars(ax_bars, result)
        fig.suptitle(title + "\n" + _summary_line(result), fontsize=11)
        notes = [n for n in [footnote, *(result.get("warnings") or [])] if n]
        if notes:
            fig.get_layout_engine().set(rect=(0, 0.05, 1, 0.95))
            fig.text(0.005, 0.005, "\n".join(notes), fontsize=7.5, color="#444444", va="bottom", ha="left",
                     wrap=True)
    return fig


def _summary_line(result: dict[str, Any]) -> str:
    best = result.get("best")
    if not best:
        return "No feasible configuration: no (n, d, Δp, Δp_min) holds the part within the pressure grid."
    hose = best.get("hose_inner_diameter_mm")
    parts = [f"best: n = {best['cup_count']} × d = {best['diameter_mm']:g} mm, "
             f"ejector {best.get('ejector_name') or ''} (id {best['ejector_id']})"
             + (f", hoses ⌀{hose:g} mm" if hose is not None else ""),
             f"Δp = {best['target_mbar']:g} mbar, Δp_min = {best['minimum_mbar']:g} mbar",
             f"C = {best['air_consumption_l']:.4g} l per cycle, ejector on {best['ejector_on_time_s']:.3g} s"]
    if best.get("pulses") == 0:
        parts.append("no re-evacuation in the holding time")
    elif best.get("switching_frequency_hz") is not None:
        parts.append(f"{best.get('pulses')} re-evacuation pulses at {best['switching_frequency_hz']:.2g} Hz")
    savings = result.get("savings") or {}
    for key, against in (("vs_reference_percent", "the reference"), ("vs_continuous_percent", "continuous suction")):
        pct = savings.get(key)
        if pct is not None:  # the reference is not a candidate, so the best may use more than it
            parts.append(f"{abs(pct):.0f} % {'less' if pct >= 0 else 'more'} than {against}")
    line = _wrap(parts)
    year = best.get("per_year")
    if year:        # docs/model.md §10, the caller's operation
        figures = [f"{year['air_m3']:.4g} m³ air", f"{year['energy_kwh']:.4g} kWh"]
        if year.get("cost") is not None:
            figures.append(f"{year['cost']:.4g} {year.get('currency') or ''}".rstrip())
        if year.get("co2_kg") is not None:
            figures.append(f"{year['co2_kg']:.4g} kg CO₂")
        saved = (best.get("savings_per_year") or {}).get("vs_reference")
        tail = ""
        if saved:
            # a negative saving is more, said as such ("-32.66 kWh a year less" read as a typo)
            tail = f" ({abs(saved['energy_kwh']):.4g} kWh" + (
                f", {abs(saved['cost']):.4g} {saved.get('currency') or ''}".rstrip() if saved.get("cost") is not None
                else "") + f" a year {'less' if saved['energy_kwh'] >= 0 else 'more'} than the reference)"
        line += "\nper year: " + ", ".join(figures) + tail
    return line


#: characters of one line of the title's summary: 11 pt DejaVu Sans averages ≈ 6.5 pt a character,
#: so the 19 in (1368 pt) wide figure holds about 200; a longer line was cut off at both edges
_SUMMARY_LINE_CHARS = 150


def _wrap(parts: list[str], width: int = _SUMMARY_LINE_CHARS) -> str:
    """``parts`` joined by "; ", a line break instead wherever the line would exceed ``width``."""
    lines: list[str] = []
    for part in parts:
        if lines and len(lines[-1]) + 2 + len(part) <= width:
            lines[-1] += "; " + part
        else:
            lines.append(part)
    return "\n".join(lines)


def _no_data(ax, text: str, *, blank: bool = False) -> None:
    if blank:  # nothing plotted: no meaningless 0…1 ticks
        ax.set_xticks([])
        ax.set_yticks([])
    ax.text(0.5, 0.5 if blank else 0.8, text, transform=ax.transAxes, ha="center", va="center", fontsize=11,
            color=hex_colour(WARNING_RGB), wrap=True, gid="no-data")


# --- (a) layout -----------------------------------------------------------------------------
def _polygons(outline) -> list:
    if outline is None or outline.is_empty:
        return []
    return list(outline.geoms) if hasattr(outline, "geoms") else [outline]


def _ring_path(polygon):
    """A compound matplotlib Path of a polygon with holes (exterior CCW, holes CW → holes stay empty)."""
    from matplotlib.path import Path
    from shapely.geometry.polygon import orient

    polygon = orient(polygon, 1.0)
    verts, codes = [], []
    for ring in [polygon.exterior, *polygon.interiors]:
        xy = np.asarray(ring.coords)[:, :2]
        verts.extend(xy.tolist())
        codes.extend([Path.MOVETO] + [Path.LINETO] * (len(xy) - 2) + [Path.CLOSEPOLY])
    return Path(np.asarray(verts), codes)


def _nice_length(span: float) -> float:
    """1, 2 or 5 × 10^k, about a quarter of ``span``."""
    target = max(span, 1e-9) / 4
    exp = 10 ** math.floor(math.log10(target))
    return max(m * exp for m in (1, 2, 5) if m * exp <= target)


def _panel_layout(ax, outline, best, config) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch, PathPatch
    from matplotlib.patches import Polygon as PolygonPatch

    hole = 0
    polygons = _polygons(outline)
    for k, poly in enumerate(polygons):
        ax.add_patch(PathPatch(_ring_path(poly), facecolor=hex_colour(PART_RGB), edgecolor=hex_colour(PART_EDGE_RGB),
                               lw=1.0, gid="part-outline" if k == 0 else f"part-outline-{k + 1}"))
        for ring in poly.interiors:
            hole += 1
            ax.add_patch(PolygonPatch(np.asarray(ring.coords)[:, :2], closed=True, facecolor="white",
                                      edgecolor=hex_colour(PART_EDGE_RGB), lw=0.8, hatch="//", gid=f"hole-{hole}"))
    cups = (config or {}).get("placement", {}).get("cups", []) if config else []
    d = float(best["diameter_mm"]) if best else 0.0
    classes_seen: list[str | None] = []
    for i, cup in enumerate(cups, start=1):
        x, y = cup["frame_xy_mm"]
        cls = cup.get("surface_class")
        if cls not in classes_seen:
            classes_seen.append(cls)
        ax.add_patch(Circle((x, y), d / 2, facecolor=hex_colour(surface_class_rgb(cls)), alpha=0.85,
                            edgecolor="black", lw=1.0, gid=f"cup-{i}"))
        ax.text(x, y, str(i), ha="center", va="center", fontsize=8, color="white", fontweight="bold")
    ax.plot([0.0], [0.0], marker="P", ms=11, color="black", mec="white", ls="none", gid="center-of-mass")
    handles = [Patch(facecolor=hex_colour(surface_class_rgb(c)), edgecolor="black",
                     label=f"cup on {c or 'unclassified'} surface") for c in classes_seen]
    handles.append(Line2D([], [], marker="P", ms=9, color="black", mec="white", ls="none", label="centre of mass"))
    if cups:
        xy = np.array([c["frame_xy_mm"] for c in cups], dtype=float)
        mx, my = xy.mean(axis=0)
        ax.plot([mx], [my], marker="x", ms=8, mew=1.6, color=hex_colour(CHOSEN_RGB), ls="none", gid="cup-centre")
        handles.append(Line2D([], [], marker="x", ms=7, mew=1.6, color=hex_colour(CHOSEN_RGB), ls="none",
                              label="mean of cup centres (Eq. 2)"))

    # limits: the outline and every cup, with a margin
    bounds = [p.bounds for p in polygons]
    bounds += [(c["frame_xy_mm"][0] - d / 2, c["frame_xy_mm"][1] - d / 2,
                c["frame_xy_mm"][0] + d / 2, c["frame_xy_mm"][1] + d / 2) for c in cups]
    if bounds:
        b = np.array(bounds)
        x0, y0, x1, y1 = b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max()
    else:
        x0 = y0 = -100.0
        x1 = y1 = 100.0
    span = max(x1 - x0, y1 - y0, 1.0)
    pad = 0.06 * span
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - 2.2 * pad, y1 + pad)  # room for the scale bar below the part
    ax.set_aspect("equal", adjustable="box")
    # scale bar, bottom left
    length = _nice_length(x1 - x0)
    sx, sy = x0, y0 - 1.4 * pad
    ax.plot([sx, sx + length], [sy, sy], color="black", lw=3, solid_capstyle="butt", gid="scale-bar")
    ax.text(sx + length / 2, sy + 0.25 * pad, f"{length:g} mm", ha="center", va="bottom", fontsize=8)
    ax.set_xlabel("x, grip frame / mm")
    ax.set_ylabel("y, grip frame / mm")
    ax.grid(True, color="#f0f0f0", lw=0.6)
    ax.set_axisbelow(True)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=7.5,
              frameon=False)
    if best:
        ax.set_title(f"(a) Layout: {len(cups)} cups × Ø{d:g} mm on the part (seen from the gripper)")
    else:
        ax.set_title("(a) Part outline (seen from the gripper)")
        _no_data(ax, "no feasible configuration:\nno layout to show")


# --- (b) the paper's Fig. 11 ----------------------------------------------------------------
def _edges(axis: np.ndarray) -> np.ndarray:
    """(K + 1,) cell edges around the (K,) cell centres ``axis`` (midpoints, ends mirrored)."""
    axis = np.asarray(axis, dtype=float)
    if len(axis) == 1:
        return np.array([axis[0] - 25.0, axis[0] + 25.0])
    mid = (axis[:-1] + axis[1:]) / 2
    return np.concatenate([[2 * axis[0] - mid[0]], mid, [2 * axis[-1] - mid[-1]]])


def _panel_grid(fig, ax, best, config) -> None:
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ax.set_xlabel("Δp (target vacuum) / mbar")
    ax.set_ylabel("Δp − Δp_min (hysteresis) / mbar")
    if not best or config is None:
        ax.set_title("(b) Air consumption over (Δp, Δp − Δp_min)")
        _no_data(ax, "no feasible configuration:\nevery cell of every grid is inadmissible", blank=True)
        return
    g = config["grid"]
    target = np.asarray(g["target_mbar"], dtype=float)                      # (T,)
    minimum = np.asarray(g["minimum_mbar"], dtype=float)                    # (M,)
    air = np.array([[np.nan if v is None else v for v in row] for row in g["air_consumption_l"]], dtype=float)
    feasible = np.asarray(g["feasible"], dtype=bool)                        # (T, M)
    reason = np.asarray(g["reason"], dtype=object)                          # (T, M)
    # cell (i, j) is drawn as the rectangle Δt_i × Δm_j centred on (Δp_i, Δp_i − Δp_min,j): with equal
    # steps on both axes (the usual grid) these tile the (Δp, hysteresis) plane exactly
    te, me = _edges(target), _edges(minimum)
    height = np.diff(me)                                                    # (M,)
    hyst = target[:, None] - minimum[None, :]                               # (T, M)
    in_design_space = hyst > 0                                              # Δp_min < Δp (else: not a cycle)

    def rectangles(mask):
        ii, jj = np.nonzero(mask)
        x0, x1 = te[ii], te[ii + 1]
        y0, y1 = hyst[ii, jj] - height[jj] / 2, hyst[ii, jj] + height[jj] / 2
        return np.stack([np.stack([x0, y0], -1), np.stack([x1, y0], -1), np.stack([x1, y1], -1),
                         np.stack([x0, y1], -1)], axis=1), (ii, jj)          # (K, 4, 2)

    handles = []
    # one style per reason, keyed by its name: the table's order first, then any name it lacks
    inadmissible = in_design_space & ~feasible
    found = set(reason[inadmissible].tolist())
    for name in [n for n in INADMISSIBLE_STYLES if n in found] + sorted(found - set(INADMISSIBLE_STYLES)):
        style = inadmissible_style(name)
        verts, _ = rectangles(inadmissible & (reason == name))
        face = hex_colour(style.face)
        # the face with edges of its own colour (no hairline seams between cells), then the hatch
        # alone on top: a hatch is drawn in the edge colour, which would otherwise outline every cell
        ax.add_collection(PolyCollection(verts, facecolors=face, edgecolors=face, linewidths=0.4,
                                         gid=f"inadmissible-{name}"))
        if style.hatch:
            ax.add_collection(PolyCollection(verts, facecolors="none", edgecolors=hex_colour(HATCH_RGB),
                                             linewidths=0.0, hatch=style.hatch, gid=f"inadmissible-{name}-hatch"))
        handles.append(Patch(facecolor=face, edgecolor=hex_colour(HATCH_RGB), lw=0.5, hatch=style.hatch,
                             label=f"inadmissible: {style.label}"))
    ok = feasible & np.isfinite(air)
    if not ok.any():  # cannot happen for the configuration the best came from; say so rather than fail
        _no_data(ax, "the chosen configuration has no feasible cell")
        return
    vmin, vmax = float(air[ok].min()), float(air[ok].max())
    if vmax <= vmin:
        vmax = vmin * 1.001 + 1e-12
    verts, (ii, jj) = rectangles(ok)
    cells = PolyCollection(verts, array=air[ii, jj], cmap=AIR_CONSUMPTION_CMAP, norm=Normalize(vmin, vmax),
                           edgecolors="face", linewidths=0.4, gid="air-consumption")
    ax.add_collection(cells)
    fig.colorbar(cells, ax=ax, label="air consumption C per cycle / l", pad=0.01)
    h_low = (hyst - height[None, :] / 2)[in_design_space]
    h_top = (hyst + height[None, :] / 2)[in_design_space]
    req = config.get("required_minimum_mbar")
    if req is not None and math.isfinite(req):
        xs = np.array([te[0], te[-1]])
        ax.plot(xs, xs - req, ls="--", color="black", lw=1.1, gid="required-minimum")
        handles.append(Line2D([], [], ls="--", color="black", label=f"Δp_min = Δp_req = {req:.4g} mbar"))
    bt, bm = float(best["target_mbar"]), float(best["minimum_mbar"])
    ax.plot([bt], [bt - bm], marker="*", ms=17, color=hex_colour(CHOSEN_RGB), mec="white", mew=1.2, ls="none",
            clip_on=False, gid="best-cell")  # unclipped: the best is often a corner cell
    ax.annotate(f"C = {best['air_consumption_l']:.4g} l", (bt, bt - bm), xytext=(12, 10), textcoords="offset points",
                fontsize=8.5, color=hex_colour(CHOSEN_RGB), fontweight="bold",
                bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "edgecolor": "none", "alpha": 0.85})
    handles.append(Line2D([], [], marker="*", ms=12, color=hex_colour(CHOSEN_RGB), mec="white", ls="none",
                          label=f"best: Δp = {bt:g}, Δp_min = {bm:g} mbar"))
    ax.set_xlim(te[0], te[-1])
    ax.set_ylim(max(0.0, float(h_low.min())), float(h_top.max()))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=7.5, frameon=False)
    ax.set_title(f"(b) C over (Δp, Δp − Δp_min): n = {best['cup_count']}, d = {best['diameter_mm']:g} mm, "
                 f"{best.get('ejector_name') or 'ejector ' + str(best['ejector_id'])}")


# --- (c) least C per (n, d) -----------------------------------------------------------------
def ranked_bars(rows: list[dict[str, Any]], limit: int = MAX_BARS) -> list[dict[str, Any]]:
    """The rows of :func:`least_per_configuration` panel (c) draws: ranked by least C (those
    without a feasible cell last, the not placeable after them), at most ``limit``, and the
    chosen one always among them (it replaces the last when ties rank it further down)."""
    ranked = sorted(rows, key=lambda r: (r["air_consumption_l"] is None, not r["placed"],
                                         r["air_consumption_l"] or 0.0, r["diameter_mm"], r["cup_count"],
                                         str(r["gripper_id"])))
    shown = ranked[:limit]
    chosen = [r for r in ranked[limit:] if r["chosen"]]
    if chosen:
        shown[-1] = chosen[0]
    return shown


def _bar_label(row: dict[str, Any], rows: list[dict[str, Any]]) -> str:
    """``n × d mm``, with the gripper id when another gripper of the same diameter is a row too."""
    label = f"{row['cup_count']} × {row['diameter_mm']:g} mm"
    twins = [r for r in rows if (r["cup_count"], r["diameter_mm"]) == (row["cup_count"], row["diameter_mm"])]
    return label + (f" (gripper {row['gripper_id']})" if len(twins) > 1 else "")


def _panel_bars(ax, result: dict[str, Any]) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    best = result.get("best")
    rows = least_per_configuration(result)
    ejector = (best.get("ejector_name") or f"ejector {best['ejector_id']}") if best else "any ejector"
    title = f"(c) Least C per (n, d), {ejector}"
    ax.set_xlabel("least air consumption C per cycle / l")
    ax.set_ylabel("configuration: n cups × diameter d, ranked by C")
    if not rows:
        ax.set_title(title)
        _no_data(ax, "no configurations", blank=True)
        return
    shown = ranked_bars(rows)
    left_out = None
    if len(shown) < len(rows):  # say what is left out, by kind, so no configuration silently vanishes
        left = [r for r in rows if r not in shown]
        kinds = [(sum(r["air_consumption_l"] is not None for r in left), "with a larger C"),
                 (sum(r["placed"] and r["air_consumption_l"] is None for r in left), "without a feasible cell"),
                 (sum(not r["placed"] for r in left), "not placeable")]
        title += f"\nthe {len(shown)} least of {len(rows)} configurations"
        left_out = "not shown: " + ", ".join(f"{k} {what}" for k, what in kinds if k)
    ax.set_title(title)
    values = np.array([r["air_consumption_l"] or 0.0 for r in shown])
    ref = result.get("reference")
    ref_air = (ref or {}).get("air_consumption_l")
    top = max(float(values.max()), float(ref_air or 0.0), 1e-9)
    y = np.arange(len(shown))                                               # rank 0 at the top
    warn = hex_colour(WARNING_RGB)
    for i, r in enumerate(shown):
        colour = CHOSEN_RGB if r["chosen"] else CANDIDATE_RGB
        ax.barh([i], [values[i]], height=0.7, color=hex_colour(colour), edgecolor="black", lw=0.6,
                gid=f"bar-{r['cup_count']}x{r['diameter_mm']:g}")
        if r["air_consumption_l"] is not None:
            ax.text(values[i] + 0.01 * top, i, f"{r['air_consumption_l']:.3g} l", ha="left", va="center", fontsize=8)
        else:
            ax.text(0.01 * top, i, "not placeable" if not r["placed"] else "no feasible cell", ha="left",
                    va="center", fontsize=8, color=warn)
    ax.set_yticks(y, [_bar_label(r, rows) for r in shown], fontsize=8)
    handles = [Patch(facecolor=hex_colour(CHOSEN_RGB), edgecolor="black", label="chosen"),
               Patch(facecolor=hex_colour(CANDIDATE_RGB), edgecolor="black", label="candidate")]
    if ref and ref_air is not None:
        ax.axvline(ref_air, ls="--", color=hex_colour(REFERENCE_RGB), lw=1.1, gid="reference")
        handles.append(Line2D([], [], ls="--", color=hex_colour(REFERENCE_RGB),
                              label=f"reference {ref['cup_count']} × {ref['diameter_mm']:g} mm: {ref_air:.3g} l"))
    unplaced = [r for r in result.get("reference_configurations") or [] if not r.get("feasible")]
    if unplaced and not ref:    # the reference design could not be placed: no line, said in the legend
        handles.append(Line2D([], [], ls="none", label=f"reference {unplaced[0]['cup_count']} × "
                                                       f"{unplaced[0]['diameter_mm']:g} mm: not placeable"))
    ax.set_xlim(0, 1.18 * top)                                              # room for the value labels
    # inverted, the least on top; at least _MIN_BAR_SLOTS slots, so a few bars are not drawn as blocks
    ax.set_ylim(max(len(shown), _MIN_BAR_SLOTS) - 0.4, -0.6)
    ax.grid(True, axis="x", color="#e6e6e6", lw=0.6)
    ax.set_axisbelow(True)
    # what is not shown heads the legend: under the chart, and as wide as the panel allows
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=7.5, frameon=False,
              title=left_out, title_fontsize=7.5)
    if not best:
        _no_data(ax, "no feasible configuration")
