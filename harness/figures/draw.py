"""``draw_figures``: all of a run's figures (Chen et al. 2014, Secs. 5-7) into its ``figures/`` folder."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from scoring.results import Scores, as_scores

from .paths import draw_paths_3d, draw_paths_topdown
from .series import bound_limit, field_of
from .timeseries import draw_flying_state, draw_formation_error, draw_tracking_error

__all__ = ["draw_figures"]


def draw_figures(
    setup: Any, plan: Any, flight: Any, scores: Scores | Mapping | None, out_dir: str | Path
) -> list[Path]:
    """Draw the run's figures into ``out_dir`` (created); return the paths written.

    setup: the ``contract.setup.Setup`` (the scenario and its world). flight may be None (a
    plan alone): tracking_error.png is then skipped and the flying state is the plan's. Bound
    lines come from the bounds rows of ``scores`` (a ``Scores``, or a metrics.json dict; else
    the scenario's ``[bounds]``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenario = field_of(setup, "scenario")
    names = tuple(str(n) for n in np.asarray(field_of(plan, "names", field_of(scenario, "names"))))
    bounds = field_of(scenario, "bounds")
    scores = as_scores(scores) if scores else None
    form_bound = bound_limit(scores, "formation_error_max", field_of(bounds, "formation_error_max"))
    track_bound = bound_limit(scores, "tracking_error_max", field_of(bounds, "tracking_error_max"))
    paths = [draw_formation_error(plan, form_bound, out / "formation_error.png", setup, scores)]
    if flight is not None:
        paths.append(draw_tracking_error(flight, track_bound, names, out / "tracking_error.png"))
    paths.append(
        draw_flying_state(
            plan, flight, field_of(scenario, "limits"), names, out / "flying_state.png"
        )
    )
    paths.append(draw_paths_topdown(setup, plan, flight, names, out / "paths_topdown.png"))
    paths.append(draw_paths_3d(setup, plan, flight, names, out / "paths_3d.png"))
    return paths
