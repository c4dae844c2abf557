"""How the figures look: the UAV palette (shared with the renders and the video), the line
styles of bounds and limits, the terrain colour map, and the figure, shading and saving helpers.

No pyplot: each figure is a ``matplotlib.figure.Figure`` on its own Agg canvas (``new_figure``),
so nothing global changes and drawing is safe off the main thread. Every file is written through
``contract.atomic.atomic_path`` (``save_figure``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from contract.atomic import atomic_path

__all__ = [
    "AXIS_COLORS",
    "BEFORE_FORMED",
    "BOUND_STYLE",
    "DPI",
    "EXCUSE_STYLES",
    "FLAT_TERRAIN",
    "FLOWN_STYLE",
    "FONT",
    "LIMIT_STYLE",
    "PALETTE",
    "PLANNED_STYLE",
    "STALL_STYLE",
    "STATUS_COLORS",
    "TERRAIN_CMAP",
    "add_bound_line",
    "legend_outside",
    "new_figure",
    "save_figure",
    "shade_spans",
    "uav_color",
]

# matplotlib's tab10: distinct on white, on terrain and on a dark sky. UAV i gets PALETTE[i % 10].
PALETTE = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)
DPI = 100
BOUND_STYLE = {"color": "crimson", "linestyle": "--", "linewidth": 1.3}
LIMIT_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.0}
# planned and flown, in every path view: a thin dashed line over a wide translucent band, so the
# dashes stay visible where the flight follows the plan to centimetres
PLANNED_STYLE = {"linestyle": "--", "linewidth": 1.0}
FLOWN_STYLE = {"linestyle": "-", "linewidth": 3.2, "alpha": 0.45}
FONT = {"title": 10, "label": 9, "legend": 8, "tick": 8, "note": 8}  # points
# spans of the formation error: none of these colours is a UAV's, and each has its own hatch
BEFORE_FORMED = {"color": "0.86", "label": "before formed (+ hold)"}
EXCUSE_STYLES = {  # reason -> (colour, hatch, legend label)
    "terrain": ("#a6761d", "..", "excused: near the terrain"),
    "zone": ("#e7298a", "xx", "excused: near a no-fly zone"),
    "uav": ("#7570b3", "\\\\", "excused: near another UAV"),
    "box": ("#1b9e77", "||", "excused: slot outside the box"),
}
STALL_STYLE = {"facecolor": "none", "edgecolor": "#b2182b", "hatch": "//", "linewidth": 0.0}
# the per-axis error of the leader: x, y, z (the renders' axis colours)
AXIS_COLORS = ("#d62728", "#2ca02c", "#1f77b4")
# run statuses of a campaign or a compare
STATUS_COLORS = {
    "ok": "tab:green",
    "bound_failed": "tab:orange",
    "crashed": "tab:red",
    "error": "tab:gray",
    "timeout": "tab:purple",
}
# m: a terrain whose heights span less than this is flat (a float-noise range is no colour bar)
FLAT_TERRAIN = 1e-6
# matplotlib's "terrain" without its blue (sea) end: the lowest ground is green, not water
TERRAIN_CMAP = ListedColormap(colormaps["terrain"](np.linspace(0.25, 1.0, 256)), name="land")


def uav_color(i: int) -> tuple[float, float, float]:
    """RGB in [0, 1] of UAV ``i`` (0 = the leader), the same in every figure, render and video."""
    h = PALETTE[i % len(PALETTE)]
    return tuple(int(h[k : k + 2], 16) / 255.0 for k in (1, 3, 5))  # type: ignore[return-value]


def new_figure(width_in: float, height_in: float) -> Figure:
    """A constrained-layout figure of the given size (inches) on its own Agg canvas."""
    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: Path, *, dpi: int = DPI) -> Path:
    """Write ``fig`` as a PNG at ``path`` (atomically) at ``dpi`` pixels per inch; return the path."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return path


def shade_spans(ax, t: np.ndarray, mask: np.ndarray, **style) -> None:
    """Shade the full height of ``ax`` over the times t (N,) where ``mask`` (N,) is True."""
    if mask.any():
        ax.fill_between(
            t,
            0,
            1,
            where=mask,
            transform=ax.get_xaxis_transform(),
            step="mid",
            linewidth=0,
            **style,
        )


def add_bound_line(ax, value: float | None, label: str) -> None:
    """A horizontal line at a bound (none if ``value`` is None)."""
    if value is not None:
        ax.axhline(value, label=label, **BOUND_STYLE)


def legend_outside(ax, **kw):
    """The legend of ``ax`` to the right of it, outside the axes, so it never covers data."""
    kw = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
          "fontsize": FONT["legend"], **kw}  # fmt: skip
    return ax.legend(**kw)
