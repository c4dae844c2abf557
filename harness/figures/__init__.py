"""The paper's figures of one run (Chen et al. 2014, Secs. 5-7), drawn with matplotlib's Agg backend.

``draw_figures(setup, plan, flight, scores, out_dir)`` writes into ``out_dir`` (a run's
``figures/`` folder) and returns the paths it wrote:

- ``formation_error.png``, ``tracking_error.png``, ``flying_state.png``: the time series
  (``harness.figures.timeseries``);
- ``formation_shape.png``: the UAVs and their rigid Eq. 8 slots from above at a few times after
  forming, with the leader's heading (``harness.figures.shape``);
- ``paths_topdown.png``, ``paths_3d.png``: the paths over the terrain (``harness.figures.paths``).

``run_figures`` returns the same figures as ``matplotlib.figure.Figure`` objects, unsaved.

The modules: ``series`` (what is plotted, from the run's arrays, with the definitions of
``scoring``; ``field_of`` reads a result object or a mapping), ``style`` (the palette
``uav_color``, shared with the MuJoCo renders and the video of ``harness.render``, the line
styles, the colours and hatches of each meaning, the fonts, the outside legends, the Agg figure
and atomic PNG helpers), ``surface`` (the terrain surface of the setup's world), ``timeseries``,
``shape``, ``paths`` and ``draw`` (``draw_figures``, ``run_figures``).
"""

from __future__ import annotations

from .draw import draw_figures, run_figures
from .series import (
    FormationSeries,
    bound_limit,
    flying_state_series,
    formation_error_series,
    tracking_error_series,
)
from .style import DPI, PALETTE, uav_color

__all__ = [
    "DPI",
    "PALETTE",
    "FormationSeries",
    "bound_limit",
    "draw_figures",
    "flying_state_series",
    "formation_error_series",
    "run_figures",
    "tracking_error_series",
    "uav_color",
]
