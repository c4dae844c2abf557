"""The figures read back from their matplotlib artists (not pixels): labelled axes with units,
one legend entry per meaning, no legend or inset over data, no degenerate colour bar, linear
bar axes, and the formation-shape figure's markers where the closed forms put them.

The run is small.toml, planned and flown once for the module (a few seconds); a compare's
cells and a campaign's columns are written out here, so the figures are tested alone.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import Collection
from matplotlib.colors import to_rgb
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.text import Annotation

from contract.slots import slot_offsets
from harness.campaign.figures import campaign_figures
from harness.compare import Cell
from harness.figures import formation_error_series, run_figures
from harness.figures.bars import compare_figure
from harness.figures.paths import paths_topdown_figure
from harness.figures.shape import snapshot_indices
from harness.figures.style import EXCUSE_STYLES, FLAT_TERRAIN
from harness.setup import load_setup

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
UNIT = re.compile(r"\([^()]+\)")  # a unit (or what the axis counts) in parentheses
COLORBAR = "<colorbar>"  # matplotlib's label of a colour bar's axes


@pytest.fixture(scope="module")
def small():
    import uavform
    from scoring import compute_metrics

    setup = load_setup(SCENARIOS / "small.toml")
    plan = uavform.plan(setup)
    flight = uavform.fly(setup, plan)
    return setup, plan, flight, compute_metrics(setup.scenario, setup.world, plan, flight)


@pytest.fixture(scope="module")
def figures(small):
    figs = run_figures(*small)
    for fig in figs.values():
        fig.canvas.draw()  # lay out: window extents are final
    return figs


def _plot_axes(fig):
    return [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != COLORBAR]


def _legends(fig):
    return [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + fig.legends


def _style_key(h) -> tuple:
    """What tells a legend entry apart: colour, hatch, line style, marker (None where none)."""
    if isinstance(h, Line2D):
        color = h.get_color() if h.get_linestyle() not in ("", "None") else h.get_markeredgecolor()
        mfc = h.get_markerfacecolor() if h.get_marker() not in ("", "None", None) else None
        return ("line", str(color), str(mfc), h.get_linestyle(), str(h.get_marker()))
    if isinstance(h, Patch):
        return ("patch", tuple(np.round(h.get_facecolor(), 3)), h.get_hatch(),
                tuple(np.round(h.get_edgecolor(), 3)))  # fmt: skip
    if isinstance(h, Collection):
        return ("coll", tuple(np.round(h.get_facecolor()[0], 3)), h.get_hatch(),
                str(getattr(h, "get_paths", lambda: None)()[:1]))  # fmt: skip
    return (type(h).__name__, id(h))


def assert_readable(fig, name: str) -> None:
    """Labels with units, unique legends of distinct styles, legends outside every axes."""
    renderer = fig.canvas.get_renderer()
    axes = _plot_axes(fig)
    assert axes, name
    for ax in axes:
        labels = [ax.get_xlabel(), ax.get_ylabel()]
        if ax.name == "3d":
            labels.append(ax.get_zlabel())
        for label in labels:
            assert UNIT.search(label), f"{name}: axis label {label!r} lacks a unit"
    boxes = [ax.get_window_extent(renderer) for ax in axes]
    for leg in _legends(fig):
        texts = [t.get_text() for t in leg.get_texts()]
        assert len(texts) == len(set(texts)), f"{name}: repeated legend labels {texts}"
        keys = [_style_key(h) for h in leg.legend_handles]
        assert len(keys) == len(set(keys)), f"{name}: two meanings drawn alike in {texts}"
        box = leg.get_window_extent(renderer)
        for ax, ab in zip(axes, boxes, strict=True):
            assert not box.overlaps(ab.shrunk(0.99, 0.99)), (
                f"{name}: legend over {ax.get_title()!r}"
            )
    for cbar in (ax for ax in fig.axes if ax.get_label() == COLORBAR):
        lo, hi = sorted(cbar.get_xlim() if cbar.get_xlabel() else cbar.get_ylim())
        assert hi - lo > FLAT_TERRAIN, f"{name}: colour bar of range {hi - lo}"


def test_every_run_figure_reads_back(figures):
    assert list(figures) == ["formation_error.png", "formation_shape.png", "tracking_error.png",
                             "flying_state.png", "paths_topdown.png", "paths_3d.png"]  # fmt: skip
    for name, fig in figures.items():
        assert_readable(fig, name)


def test_formation_error_has_no_inset_and_distinct_spans(figures):
    fig = figures["formation_error.png"]
    renderer = fig.canvas.get_renderer()
    axes = _plot_axes(fig)
    assert len(axes) == 4  # two wingmen: the whole error and the scored samples, side by side
    boxes = [ax.get_window_extent(renderer) for ax in axes]
    for i, a in enumerate(boxes):  # no axes drawn over another: no inset hides data
        assert not any(a.overlaps(b.shrunk(0.99, 0.99)) for b in boxes[i + 1 :])
    left = axes[0]
    spans = {c.get_label(): c for c in left.collections if not c.get_label().startswith("_")}
    grey = tuple(spans["before formed (+ hold)"].get_facecolor()[0][:3])
    assert all(to_rgb(c) != pytest.approx(grey) for c, _, _ in EXCUSE_STYLES.values())
    assert len({h for _, h, _ in EXCUSE_STYLES.values()}) == len(EXCUSE_STYLES)
    assert axes[1].get_xlim()[0] > left.get_xlim()[0]  # the scored panel: from forming on


def test_tracking_axes_in_three_colours(figures):
    lower = _plot_axes(figures["tracking_error.png"])[1]
    colours = {ln.get_color() for ln in lower.get_lines() if ln.get_label().endswith("error")}
    assert len(colours) == 3


def test_paths_3d_draws_paths_above_the_surface(figures):
    ax = _plot_axes(figures["paths_3d.png"])[0]
    assert ax.computed_zorder is False
    surface = max(c.get_zorder() for c in ax.collections if type(c).__name__ == "Poly3DCollection")
    lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]
    assert lines and min(ln.get_zorder() for ln in lines) > surface
    styles = {ln.get_linestyle() for ln in lines}
    assert styles == {"--", "-"}  # planned dashed, flown solid
    assert ax.zaxis.label.get_rotation() == 90


def test_flat_terrain_has_no_colour_bar_but_a_note(small):
    _, plan, _, _ = small
    flat = load_setup(SCENARIOS / "simple.toml", airframe=False)
    assert np.ptp(flat.world.surface.z) <= FLAT_TERRAIN
    fig = paths_topdown_figure(flat, plan, None, ("lead", "wingman1", "wingman2"))
    fig.canvas.draw()
    assert not [ax for ax in fig.axes if ax.get_label() == COLORBAR]
    assert any(t.get_text().startswith("flat terrain at z = ") for t in fig.axes[0].texts)
    assert_readable(fig, "flat paths_topdown.png")


def test_formation_shape_markers_at_the_slots_and_the_uavs(small, figures):
    """Slots against an independent top-view closed form: T*_i = p_L + R(psi, theta) S_i, with
    psi, theta from the leader's central-difference velocity, where it moves at 1 m/s or more."""
    setup, plan, _, _ = small
    p, t = np.asarray(plan.p), np.asarray(plan.t)
    idx, formed = snapshot_indices(formation_error_series(plan, setup).before_formed)
    assert formed and len(idx) == 5
    S = slot_offsets(setup.scenario.formation, len(p) - 1)
    v = np.gradient(p[0], t, axis=0)
    axes = _plot_axes(figures["formation_shape.png"])
    assert len(axes) == len(idx)
    checked = 0
    for ax, k in zip(axes, idx, strict=True):
        assert ax.get_title() == f"t = {t[k]:.0f} s"
        uavs = np.array([ln.get_xydata()[0] for ln in ax.get_lines() if ln.get_gid() == "uav"])
        np.testing.assert_allclose(uavs, p[:, k, :2], atol=1e-9)
        arrow = next(a for a in ax.texts if isinstance(a, Annotation) and a.get_gid() == "heading")
        np.testing.assert_allclose(arrow.xyann, p[0, k, :2], atol=1e-9)
        d = np.subtract(arrow.xy, arrow.xyann)
        along = d @ v[k, :2] / (np.linalg.norm(d) * np.linalg.norm(v[k, :2]))
        assert along == pytest.approx(1.0, abs=1e-9)  # the arrow points along the velocity
        if np.linalg.norm(v[k]) < 1.0:
            continue
        psi, th = np.arctan2(v[k, 1], v[k, 0]), np.arctan2(v[k, 2], np.hypot(*v[k, :2]))
        fwd, left = np.array([np.cos(psi), np.sin(psi)]), np.array([-np.sin(psi), np.cos(psi)])
        want = (
            p[0, k, :2]
            + S[:, :1] * np.cos(th) * fwd
            + S[:, 1:2] * left
            - S[:, 2:] * np.sin(th) * fwd
        )
        slots = np.array([ln.get_xydata()[0] for ln in ax.get_lines() if ln.get_gid() == "slot"])
        np.testing.assert_allclose(slots, want, atol=1e-6)
        checked += 1
    assert checked >= 3


def _cells():
    never = "wingman1 never formed, closest 5.481 m at 1872 s"
    return [
        Cell("small", "paper", "bound failed", 1.3, {"mission_time": 1870.0}, False, never),
        Cell("small", "uavform", "ok", 0.3, {"formation_error_max": 0.267, "mission_time": 351.0}, True),
        Cell("small", "other", "ok", 0.3, {"formation_error_max": (0.3, 0.354, 0.4), "mission_time": 352.0}, True),
    ]  # fmt: skip


def test_compare_bars_linear_valued_and_never_formed_marked():
    fig = compare_figure(_cells())
    fig.canvas.draw()
    assert_readable(fig, "compare.png")
    error_ax = _plot_axes(fig)[0]
    assert all(ax.get_yscale() == "linear" for ax in _plot_axes(fig))
    heights = sorted(p.get_height() for p in error_ax.patches if p.get_gid() == "value")
    assert heights == pytest.approx([0.267, 0.354])  # the bar of several flights: the median
    texts = {t.get_gid(): [] for t in error_ax.texts}
    for t in error_ax.texts:
        texts[t.get_gid()].append(t.get_text())
    assert texts["value_text"][0] == "0.267" and texts["value_text"][1].startswith("0.354\n[0.3")
    assert texts["placeholder_text"] == ["never formed"]
    holder = next(p for p in error_ax.patches if p.get_gid() == "placeholder")
    assert holder.get_hatch() and holder.get_x() + holder.get_width() / 2 == pytest.approx(0.0)
    renderer = fig.canvas.get_renderer()  # the title is inside the figure, not clipped
    title = next(t for t in fig.texts if t.get_text().startswith("Compare"))
    tb = title.get_window_extent(renderer)
    assert tb.x0 >= 0 and tb.x1 <= fig.bbox.width and tb.y1 <= fig.bbox.height


def test_campaign_figures_read_back():
    statuses = ["ok", "ok", "bound_failed"]
    columns = {
        "status": statuses,
        "wind_speed": np.array([0.0, 2.0, 4.0]),
        "tracking_error_max": np.array([0.03, 0.05, 0.2]),
        "tracking_error_rms": np.array([0.01, 0.02, 0.05]),
        "formation_error_max": np.array([0.2, 0.3, np.nan]),
        "flown_formation_error_max": np.array([0.25, 0.32, 1.5]),
    }
    for name, fig in campaign_figures(columns).items():
        fig.canvas.draw()
        assert_readable(fig, name)
    calm = campaign_figures({**columns, "wind_speed": np.zeros(3)})["error_vs_wind.png"]
    assert calm.axes[0].get_xlim()[0] == 0.0
