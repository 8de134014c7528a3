"""The report figure on synthetic results: panel (c) stays legible up to 100 configurations (no two
tick labels overlap, the least C on top, what is left out is counted), and panel (b) draws the
inadmissible cells of each reason with their own legend entry, for the reasons the model gives now
and those it is to add."""

from __future__ import annotations

import itertools
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from shapely.geometry import box

from gripdb.core.pneumatics import REASONS
from gripdb.reports import figure
from gripdb.reports.colours import INADMISSIBLE_STYLES

SVG = "{http://www.w3.org/2000/svg}"
OUTLINE = box(-200.0, -150.0, 200.0, 150.0)                    # a 400 × 300 mm plate, frame mm
NEW_REASONS = ("leak_exceeds_suction", "hysteresis_below_minimum", "switching_too_frequent")
TARGETS = [300.0, 400.0, 500.0, 600.0, 700.0, 800.0]           # (T,) Δp / mbar
MINIMA = [100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0]     # (M,) Δp_min / mbar


def grid(reason_of=None):
    """A (T, M) grid whose cell (i, j) has reason ``reason_of(i, j)`` where Δp_min < Δp (else
    ``minimum_not_below_target``; all ok without ``reason_of``); C = 0.1 l + Δp/10⁴ l/mbar where feasible, None elsewhere."""
    reason = [[(reason_of(i, j) if reason_of else "ok") if m < t else "minimum_not_below_target" for j, m in enumerate(MINIMA)]
              for i, t in enumerate(TARGETS)]
    feasible = [[r == "ok" for r in row] for row in reason]
    air = [[0.1 + t / 1e4 if ok else None for ok in row] for t, row in zip(TARGETS, feasible)]
    return {"target_mbar": TARGETS, "minimum_mbar": MINIMA, "air_consumption_l": air,
            "ejector_on_time_s": air, "feasible": feasible, "reason": reason}


def air_of(k: int) -> float:
    """The least C of synthetic configuration k: not monotonic in k, so ranking is tested."""
    return 0.05 + 0.001 * ((37 * k) % 101)


def synthetic_result(n_configs: int, *, best_grid=None, unplaced=(), no_cell=()):
    """A result of ``n_configs`` (n, d) at one ejector: n = 2 … 11 cups, d = 10, 15, … mm (one gripper
    per d). Configuration k has least C = :func:`air_of` (k), except those in ``unplaced`` (the
    placement failed) and ``no_cell`` (placed, no feasible cell). The best is the least C."""
    configs = []
    for k in range(n_configs):
        n, d, gripper = 2 + k % 10, 10.0 + 5.0 * (k // 10), 1 + k // 10
        placed = k not in unplaced
        cfg = {"role": "candidate", "cup_count": n, "gripper_id": gripper, "diameter_mm": d, "ejector_id": 1,
               "feasible": placed, "required_minimum_mbar": 250.0}
        if placed:
            cups = [{"frame_xy_mm": [-150.0 + 300.0 * c / max(n - 1, 1), 0.0], "surface_class": "plane"}
                    for c in range(n)]
            cfg |= {"placement": {"cups": cups}, "grid": grid(),
                    "best_cell": None if k in no_cell else {"air_consumption_l": air_of(k)}}
        configs.append(cfg)
    candidates = [k for k in range(n_configs) if k not in unplaced and k not in no_cell]
    k_best = min(candidates, key=air_of)
    chosen = configs[k_best]
    if best_grid is not None:
        chosen["grid"] = best_grid
    best = {"cup_count": chosen["cup_count"], "gripper_id": chosen["gripper_id"], "diameter_mm": chosen["diameter_mm"],
            "ejector_id": 1, "ejector_name": "ej-1", "target_mbar": 300.0, "minimum_mbar": 200.0,
            "air_consumption_l": air_of(k_best), "ejector_on_time_s": 0.1}
    reference = {"cup_count": 3, "diameter_mm": 30.0, "air_consumption_l": 0.12}
    return {"mode": "reference", "best": best, "configurations": configs, "reference": reference,
            "savings": {"vs_reference_percent": 10.0, "vs_continuous_percent": 90.0}, "warnings": []}, k_best


def drawn(result):
    fig = figure.build_figure(result, OUTLINE, title="synthetic")
    fig.canvas.draw()
    return fig, fig.canvas.get_renderer()


def drawn_tick_labels(axis):
    """The tick labels matplotlib draws: with text, and at a tick inside the view (the axis keeps
    labels of ticks just outside it, which it skips when drawing)."""
    low, high = sorted(axis.get_view_interval())
    slack = 1e-9 * max(high - low, 1.0)
    at = 0 if axis.axis_name == "x" else 1
    return [t for t in axis.get_ticklabels()
            if t.get_visible() and t.get_text() and low - slack <= t.get_position()[at] <= high + slack]


def label(k: int) -> str:
    return f"{2 + k % 10} × {10.0 + 5.0 * (k // 10):g} mm"


# ------------------------------------------------------------------------------- panel (c)
@pytest.mark.parametrize("n_configs", [12, 40, 100])
def test_bar_chart_labels_never_overlap(n_configs):
    unplaced, no_cell = {3, 7}, {5}
    result, k_best = synthetic_result(n_configs, unplaced=unplaced, no_cell=no_cell)
    fig, renderer = drawn(result)
    page = fig.bbox
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            labels = drawn_tick_labels(axis)
            boxes = [t.get_window_extent(renderer) for t in labels]
            for (a, ta), (b, tb) in itertools.combinations(zip(boxes, labels), 2):
                assert not a.overlaps(b), (ax.get_title(), ta.get_text(), tb.get_text())
            for a in boxes:                                             # and none is cut off by the page
                assert page.x0 <= a.x0 and a.x1 <= page.x1 and page.y0 <= a.y0 and a.y1 <= page.y1
    # titles, labels, legends: on the page (tick labels were checked above: some lie outside the view)
    ticks = {id(t) for ax in fig.axes for t in ax.get_xticklabels() + ax.get_yticklabels()}
    for text in fig.findobj(lambda a: hasattr(a, "get_text") and a.get_visible() and a.get_text()):
        if id(text) in ticks:
            continue
        a = text.get_window_extent(renderer)
        assert page.x0 <= a.x0 and a.x1 <= page.x1 and page.y0 <= a.y0 and a.y1 <= page.y1, text.get_text()
    ax_bars = fig.axes[2]
    texts = [t for t in ax_bars.texts if t.get_text()]
    for a, b in itertools.combinations(texts, 2):                       # the value labels neither
        assert not a.get_window_extent(renderer).overlaps(b.get_window_extent(renderer)), (a.get_text(), b.get_text())
    # the least C on top, in rank order; configurations without a C after those with one
    valued = sorted((k for k in range(n_configs) if k not in unplaced | no_cell), key=air_of)
    order = valued + sorted(no_cell) + sorted(unplaced)
    shown = order[:figure.MAX_BARS]
    ticks = [t.get_text() for t in ax_bars.get_yticklabels()]
    assert ticks == [label(k) for k in shown]
    assert ticks[0] == label(k_best)
    values = [t.get_text() for t in texts]
    assert values[0] == f"{air_of(k_best):.3g} l"
    left = n_configs - len(shown)
    title = ax_bars.get_title()
    if left:
        not_shown_valued = len(valued) - len(shown)                      # 3 configurations have no C: all ranked last
        assert title.splitlines()[1:] == [f"the {figure.MAX_BARS} least of {n_configs} configurations"]
        assert ax_bars.get_legend().get_title().get_text() == (
            f"not shown: {not_shown_valued} with a larger C, 1 without a feasible cell, 2 not placeable")
    else:
        assert len(title.splitlines()) == 1 and not ax_bars.get_legend().get_title().get_text()
        assert values.count("not placeable") == 2 and "no feasible cell" in values


def test_two_grippers_of_one_diameter_are_told_apart():
    result, _ = synthetic_result(4)
    twin = dict(result["configurations"][1], gripper_id=9, cup_count=2)   # 2 × 10 mm again, another gripper
    result["configurations"].append(twin)
    fig, _ = drawn(result)
    ticks = {t.get_text() for t in fig.axes[2].get_yticklabels()}
    assert {"2 × 10 mm (gripper 1)", "2 × 10 mm (gripper 9)"} <= ticks


# ------------------------------------------------------------------------------- panel (b)
def test_every_reason_has_a_distinct_style():
    assert set(REASONS) - {"ok"} <= set(INADMISSIBLE_STYLES)
    assert set(NEW_REASONS) <= set(INADMISSIBLE_STYLES)
    styles = [(s.face, s.hatch) for s in INADMISSIBLE_STYLES.values()]
    assert len(set(styles)) == len(styles)
    labels = [s.label for s in INADMISSIBLE_STYLES.values()]
    assert len(set(labels)) == len(labels)


DRAWABLE = [r for r in INADMISSIBLE_STYLES if r != "minimum_not_below_target"]   # Δp_min ≥ Δp is off the axes


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_heat_map_has_a_legend_entry_per_present_reason():
    # Cells with Δp_min < Δp, row by row, get ok or each drawable reason in turn: every reason is present.
    cycle = ["ok", *DRAWABLE, "some_future_reason"]
    cells = [(i, j) for i, t in enumerate(TARGETS) for j, m in enumerate(MINIMA) if m < t]
    assert len(cells) >= len(cycle)
    reason_at = {c: cycle[k % len(cycle)] for k, c in enumerate(cells)}
    result, _ = synthetic_result(3, best_grid=grid(lambda i, j: reason_at[(i, j)]))
    fig, _ = drawn(result)
    texts = legend_texts(fig.axes[1])
    for name in DRAWABLE:
        assert texts.count(f"inadmissible: {INADMISSIBLE_STYLES[name].label}") == 1, name
    assert texts.count("inadmissible: some future reason") == 1          # a name newer than the table
    assert len([t for t in texts if t.startswith("inadmissible: ")]) == len(DRAWABLE) + 1
    # the SVG names each reason's cells, and hatches those with a hatch
    root = ET.fromstring(figure.render_report_svg(result, OUTLINE, title="synthetic"))
    ids = {e.get("id") for e in root.iter() if e.get("id")}
    for name in [*DRAWABLE, "some_future_reason"]:
        assert f"inadmissible-{name}" in ids
        hatch = figure.inadmissible_style(name).hatch
        assert (f"inadmissible-{name}-hatch" in ids) == bool(hatch), name


def test_heat_map_legend_lists_only_present_reasons():
    # below Δp_req's line (hysteresis > Δp − 250) the part is not held; Δp = 800 is above the ejector
    def reason_of(i, j):
        if TARGETS[i] == 800.0:
            return "above_ejector_max"
        return "below_required_minimum" if MINIMA[j] < 250.0 else "ok"

    result, _ = synthetic_result(3, best_grid=grid(reason_of))
    fig, _ = drawn(result)
    inadmissible = [t for t in legend_texts(fig.axes[1]) if t.startswith("inadmissible: ")]
    assert inadmissible == ["inadmissible: Δp above the ejector's maximum vacuum",
                            "inadmissible: part not held (Δp_min < Δp_req)"]


def test_heat_map_cells_sit_where_their_reason_is():
    """The cells of one reason are drawn at (Δp, Δp − Δp_min) of the grid cells with that reason:
    here only Δp = 800 mbar is above the ejector's maximum, so its collection spans 750…850 mbar."""
    result, _ = synthetic_result(3, best_grid=grid(lambda i, _j: "above_ejector_max" if i == 5 else "ok"))
    fig, _ = drawn(result)
    [coll] = [c for c in fig.axes[1].collections if c.get_gid() == "inadmissible-above_ejector_max"]
    verts = np.concatenate([p.vertices for p in coll.get_paths()])
    assert verts[:, 0].min() == pytest.approx(750.0) and verts[:, 0].max() == pytest.approx(850.0)
    # hysteresis 800 − Δp_min for Δp_min = 100 … 700, each ± 50 mbar
    assert verts[:, 1].min() == pytest.approx(50.0) and verts[:, 1].max() == pytest.approx(750.0)


def test_chosen_bar_and_cup_colours_come_from_the_table():
    from gripdb.reports.colours import CHOSEN_RGB, SURFACE_CLASS_RGB, hex_colour

    result, _ = synthetic_result(12)
    root = ET.fromstring(figure.render_report_svg(result, OUTLINE, title="synthetic"))
    best = result["best"]

    def fill(gid):
        [group] = root.findall(f".//*[@id='{gid}']")
        style = group.find(f".//{SVG}path").get("style")
        return re.search(r"fill: (#[0-9a-f]{6})", style).group(1)

    assert fill(f"bar-{best['cup_count']}x{best['diameter_mm']:g}") == hex_colour(CHOSEN_RGB)
    assert fill("cup-1") == hex_colour(SURFACE_CLASS_RGB["plane"])


def test_a_long_summary_line_is_wrapped_onto_the_page():
    # the title's summary of a real job (hoses, pulses, both savings) was one line of 215 characters,
    # cut off at both edges of the PNG
    result, _ = synthetic_result(12)
    result["best"] |= {"ejector_name": "compact-1.0-with-a-longer-name", "hose_inner_diameter_mm": 6.0, "pulses": 3,
                       "switching_frequency_hz": 1.25}
    fig, renderer = drawn(result)
    page = fig.bbox
    title = fig._suptitle
    assert title.get_text().count("\n") >= 2          # the job's title, then the summary on two lines
    box = title.get_window_extent(renderer)
    assert page.x0 <= box.x0 and box.x1 <= page.x1 and page.y0 <= box.y0 and box.y1 <= page.y1
    for line in title.get_text().splitlines():
        assert len(line) <= figure._SUMMARY_LINE_CHARS
    assert "less than continuous suction" in title.get_text()


def test_an_unplaceable_reference_is_named_in_the_bar_legend():
    result, _ = synthetic_result(4)
    result["reference"] = None
    result["savings"]["vs_reference_percent"] = None
    result["reference_configurations"] = [{"role": "reference", "cup_count": 8, "diameter_mm": 50.0,
                                           "feasible": False, "reason": "too many cups"}]
    fig, _ = drawn(result)
    assert "reference 8 × 50 mm: not placeable" in legend_texts(fig.axes[2])
    assert "the reference" not in fig._suptitle.get_text() and "less than continuous suction" in fig._suptitle.get_text()
    assert not [line for line in fig.axes[2].get_lines() if line.get_gid() == "reference"]
