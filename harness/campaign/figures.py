"""The figures of a campaign, drawn with matplotlib's Agg canvas (no pyplot, no display).

``error_distribution.png``: histograms of the worst tracking error and of the worst formation
error of each run, and box plots of the four error metrics side by side. ``error_vs_wind.png``:
each run's worst and rms tracking error against its steady wind speed (against its direction
when every run has the same speed), coloured by status, the legend outside the axes.
``campaign_figures`` builds them (file name -> ``matplotlib.figure.Figure``) unsaved, for a
test to read back; ``draw_campaign_figures`` writes them. Colours and fonts: ``harness.figures.style``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from harness.figures.style import FONT, STATUS_COLORS, legend_outside, new_figure, save_figure

DPI = 120  # pixels per inch of the campaign's PNGs
ERRORS = (  # (column, label)
    ("tracking_error_max", "tracking, max"),
    ("tracking_error_rms", "tracking, rms"),
    ("formation_error_max", "formation, planned max"),
    ("flown_formation_error_max", "formation, flown max"),
)


def _finite(columns: dict[str, Any], name: str) -> np.ndarray:
    values = np.asarray(columns.get(name, ()), dtype=float)
    return values[np.isfinite(values)]


def _hist(ax, values: np.ndarray, label: str) -> None:
    if values.size:
        ax.hist(values, bins=max(5, min(30, values.size)), color="tab:blue", alpha=0.8)
    else:
        ax.text(0.5, 0.5, "no finished run", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel(f"{label} (m)")
    ax.set_ylabel("runs (count)")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # runs are whole
    ax.xaxis.set_major_locator(MaxNLocator(5))  # tick labels that do not run into each other


def error_distribution_figure(columns: dict[str, Any]) -> Figure:
    fig = new_figure(14, 4.6)
    ax_t, ax_f, ax_b = fig.subplots(1, 3)
    _hist(ax_t, _finite(columns, "tracking_error_max"), "worst tracking error")
    _hist(ax_f, _finite(columns, "flown_formation_error_max"), "worst flown formation error")
    data = [(label, _finite(columns, name)) for name, label in ERRORS]
    data = [(label, v) for label, v in data if v.size]
    if data:
        ax_b.boxplot([v for _, v in data], tick_labels=[label for label, _ in data])
        ax_b.tick_params(axis="x", labelrotation=20, labelsize=FONT["tick"])
    else:
        ax_b.text(0.5, 0.5, "no finished run", ha="center", va="center", transform=ax_b.transAxes)
    ax_b.set_xlabel("error metric (box: quartiles, whiskers: 1.5 IQR)")
    ax_b.set_ylabel("error (m)")
    ax_b.grid(True, axis="y", alpha=0.3)
    fig.suptitle(f"Campaign errors over {len(columns.get('status', ()))} runs",
                 fontsize=FONT["title"] + 1)  # fmt: skip
    return fig


def error_vs_wind_figure(columns: dict[str, Any]) -> Figure:
    fig = new_figure(8.5, 4.5)
    ax = fig.subplots()
    wind = np.asarray(columns.get("wind_speed", ()), dtype=float)
    status = np.asarray(columns.get("status", ()), dtype=object)
    xlabel = "steady wind speed (m/s)"
    speeds = wind[np.isfinite(wind)]
    if speeds.size > 1 and speeds[0] > 0.0 and np.ptp(speeds) <= 1e-9 * speeds[0]:  # one speed
        wind = np.asarray(columns.get("wind_direction", ()), dtype=float)
        xlabel = f"wind direction at {speeds[0]:g} m/s (deg towards, counter-clockwise from east)"
    for name, marker, label in (
        ("tracking_error_max", "o", "max"),
        ("tracking_error_rms", "x", "rms"),
    ):
        err = np.asarray(columns.get(name, np.full(wind.shape, np.nan)), dtype=float)
        for st, colour in STATUS_COLORS.items():
            pick = (status == st) & np.isfinite(err)
            if pick.any():
                ax.scatter(
                    wind[pick], err[pick], marker=marker, color=colour, label=f"{label}, {st}"
                )
    if xlabel.startswith("steady"):  # a speed is >= 0; all calm: say so rather than span -0.05
        finite = wind[np.isfinite(wind)]
        ax.set_xlim(0.0, max(1.0, 1.1 * float(finite.max(initial=0.0))))
        if not finite.any():
            xlabel += ": no wind in any run"
    ax.set_xlabel(xlabel)
    ax.set_ylabel("tracking error (m)")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        legend_outside(ax, title="error, status", title_fontsize=FONT["legend"])
    ax.set_title("Tracking error against wind", fontsize=FONT["title"] + 1)
    return fig


def campaign_figures(columns: dict[str, Any]) -> dict[str, Figure]:
    """Both figures by file name; ``columns`` as ``harness.campaign.table.numeric`` gives."""
    return {
        "error_distribution.png": error_distribution_figure(columns),
        "error_vs_wind.png": error_vs_wind_figure(columns),
    }


def draw_campaign_figures(columns: dict[str, Any], folder: Path) -> list[Path]:
    """Both figures into ``folder``; ``columns`` as ``harness.campaign.table.numeric`` gives."""
    folder = Path(folder)
    return [
        save_figure(fig, folder / name, dpi=DPI) for name, fig in campaign_figures(columns).items()
    ]
