"""``draw_figures``: all of a run's figures (Chen et al. 2014, Secs. 5-7) into its ``figures/`` folder.

``run_figures`` builds them (file name -> ``matplotlib.figure.Figure``) without writing, so a
test reads each figure's artists back; ``draw_figures`` writes them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from scoring.results import Scores, as_scores

from .paths import paths_3d_figure, paths_topdown_figure
from .series import bound_limit, field_of
from .shape import formation_shape_figure
from .style import save_figure
from .timeseries import flying_state_figure, formation_error_figure, tracking_error_figure

__all__ = ["draw_figures", "run_figures"]


def run_figures(
    setup: Any, plan: Any, flight: Any, scores: Scores | Mapping | None
) -> dict[str, Figure]:
    """The run's figures by file name, in drawing order (see ``draw_figures``)."""
    scenario = field_of(setup, "scenario")
    names = tuple(str(n) for n in np.asarray(field_of(plan, "names", field_of(scenario, "names"))))
    bounds = field_of(scenario, "bounds")
    scores = as_scores(scores) if scores else None
    form_bound = bound_limit(scores, "formation_error_max", field_of(bounds, "formation_error_max"))
    track_bound = bound_limit(scores, "tracking_error_max", field_of(bounds, "tracking_error_max"))
    out = {"formation_error.png": formation_error_figure(plan, form_bound, setup, scores)}
    if len(names) > 1:
        out["formation_shape.png"] = formation_shape_figure(setup, plan, flight, names)
    if flight is not None:
        out["tracking_error.png"] = tracking_error_figure(flight, track_bound, names)
    limits = field_of(scenario, "limits")
    out["flying_state.png"] = flying_state_figure(plan, flight, limits, names)
    out["paths_topdown.png"] = paths_topdown_figure(setup, plan, flight, names)
    out["paths_3d.png"] = paths_3d_figure(setup, plan, flight, names)
    return out


def draw_figures(
    setup: Any, plan: Any, flight: Any, scores: Scores | Mapping | None, out_dir: str | Path
) -> list[Path]:
    """Draw the run's figures into ``out_dir`` (created); return the paths written.

    setup: the ``contract.setup.Setup`` (the scenario and its world). flight may be None (a
    plan alone): tracking_error.png is then skipped and the flying state is the plan's; a lone
    leader has no formation_shape.png. Bound lines come from the bounds rows of ``scores`` (a
    ``Scores``, or a metrics.json dict; else the scenario's ``[bounds]``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [
        save_figure(fig, out / name)
        for name, fig in run_figures(setup, plan, flight, scores).items()
    ]
