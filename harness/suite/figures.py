"""A suite's figures: ``leaderboard.png`` and each planner's worst cell drawn in its folder.

``leaderboard.png``, three panels read at a glance:

- success by mission kind: a planner per row, a kind per column (and ``all``), each square's
  colour the share of its cells that held every bound, its text ``ok/cells``;
- the flown formation error's distribution per planner: the share of its cells that flew with
  the error at most x (an empirical CDF, x logarithmic); cells whose wingmen never formed never
  count as within any x, so the curve ends below 1 by their share;
- the mission time's distribution per planner, the same way (x linear).

``draw_worst`` draws the figures, the 3-D views and the report of one cell (``harness.pipeline
.outputs``, no video) in its own folder, as ``uavform render --no-video`` would.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from harness.figures.style import FONT, PALETTE, new_figure, save_figure

from .leaderboard import kinds, planners, success, value

log = logging.getLogger("uavform")


def draw_leaderboard(rows: list[dict[str, Any]], path: Path) -> Path:
    names, ks = planners(rows), [*kinds(rows), "all"]
    fig = new_figure(max(13.0, 5.0 + 0.55 * len(ks)), 4.2 + 0.25 * len(names))
    grid = fig.add_gridspec(1, 3, width_ratios=[max(1.2, 0.16 * len(ks)), 1.0, 1.0])
    _success(fig.add_subplot(grid[0]), rows, names, ks)
    _ecdf(fig.add_subplot(grid[1]), rows, names, "flown_formation_error_max",
          "flown formation error max [m] (log)", log_x=True)  # fmt: skip
    _ecdf(fig.add_subplot(grid[2]), rows, names, "mission_time", "mission time [s]", log_x=False)
    return save_figure(fig, path)


def _success(ax, rows, names, ks) -> None:
    share = np.full((len(names), len(ks)), np.nan)
    for i, p in enumerate(names):
        for j, k in enumerate(ks):
            ok, n = success(rows, p, None if k == "all" else k)
            if n:
                share[i, j] = ok / n
                ax.text(j, i, f"{ok}/{n}", ha="center", va="center", fontsize=FONT["note"],
                        color="black" if 0.25 < ok / n < 0.85 else "white")  # fmt: skip
    image = ax.imshow(share, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
    ax.set_xticks(range(len(ks)), ks, rotation=45, ha="right", fontsize=FONT["tick"])
    ax.set_yticks(range(len(names)), names, fontsize=FONT["tick"])
    ax.set_title("success (every bound held) by mission kind", fontsize=FONT["title"])
    ax.figure.colorbar(image, ax=ax, shrink=0.8, label="share of cells ok")


def _ecdf(ax, rows, names, column: str, label: str, *, log_x: bool) -> None:
    for i, p in enumerate(names):
        flew = [r for r in rows if r["planner"] == p and r.get("mission_time") is not None]
        values = np.array([value(r, column) for r in flew], float)
        values = values[~np.isnan(values)]
        if values.size == 0:
            continue
        finite = np.sort(values[np.isfinite(values)])
        if log_x:
            finite = np.maximum(finite, 1e-3)
        y = np.arange(1, finite.size + 1) / values.size
        never = values.size - finite.size
        tag = f"{p} ({values.size} flew" + (f", {never} never formed)" if never else ")")
        if finite.size == 0:  # none formed: the legend says so, at zero
            ax.plot([], [], color=PALETTE[i % len(PALETTE)], label=tag)
            continue
        ax.step(np.r_[finite[:1], finite], np.r_[0.0, y], where="post",
                color=PALETTE[i % len(PALETTE)], label=tag)  # fmt: skip
    if log_x:
        _decades(ax, rows, names, column)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel(label, fontsize=FONT["label"])
    ax.set_ylabel("share of the cells that flew, at most x", fontsize=FONT["label"])
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=FONT["legend"], loc="lower right")


def _decades(ax, rows, names, column: str) -> None:
    """A log x axis over whole decades, labelled at the decades alone (no crowded minor ticks)."""
    from matplotlib.ticker import LogLocator, NullFormatter

    values = np.array([value(r, column) for r in rows if r["planner"] in names], float)
    values = np.maximum(values[np.isfinite(values)], 1e-3)
    ax.set_xscale("log")
    if values.size:
        lo, hi = np.floor(np.log10(values.min())), np.ceil(np.log10(values.max()))
        ax.set_xlim(10.0**lo, 10.0 ** max(hi, lo + 1))
    ax.xaxis.set_major_locator(LogLocator(base=10.0))
    ax.xaxis.set_minor_formatter(NullFormatter())


def draw_worst(out: Path, cell: dict[str, Any] | None) -> Path | None:
    """The cell's figures, views and report in its folder; the report's path (None: no cell,
    or it could not be drawn, which is logged and costs the drawing only)."""
    if cell is None:
        return None
    from harness import pipeline
    from harness.run_folder import RunFolder

    folder = RunFolder(Path(out) / cell["folder"])
    try:
        files = RunFolder(folder.path).read(airframe=True)
        pipeline.outputs(files.setup, files.plan, files.flight, files.metrics, folder, video=False)
    except Exception as err:
        log.warning("suite: the worst cell %s not drawn: %s", cell["folder"], err)
        return None
    return folder / RunFolder.REPORT
