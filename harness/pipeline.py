"""The one pipeline: its stages assembled here, and every command picks from them.

    setup (harness.setup) -> world -> plan -> fly -> score -> outputs

``uavform run`` and ``harness.run.run`` take them all; ``uavform plan`` the world and the plan;
``uavform fly`` the world (when the folder has none), the flight and the score; ``render`` the
outputs of a finished run; ``compare`` and ``campaign`` the plan, the flight and the score of
each cell or run. A stage takes the checked ``contract.setup.Setup`` and what the stages before
it made, writes its files into the ``RunFolder`` when it is given one, and reports its progress
through ``progress(stage, fraction)`` (its 0 % said when it starts, so that its clock counts
what comes before its first fraction: numba's compile, the scene's build).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from contract.setup import Setup

from .run_folder import RunFolder

__all__ = [
    "Progress",
    "VideoOptions",
    "choose",
    "fly",
    "outputs",
    "plan",
    "prepare",
    "score",
    "stage_progress",
    "world",
]

log = logging.getLogger("uavform")

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class VideoOptions:
    """How ``flight.mp4`` is rendered (see ``harness.render.video.render_video``)."""

    seconds: float = 60.0  # s, length of the video: the mission is sped up to fit
    fps: int | None = None  # frames per second (None: the video module's default)
    width: int | None = None  # pixels (None: default)
    height: int | None = None  # pixels (None: default)

    def kwargs(self) -> dict[str, Any]:
        out: dict[str, Any] = {"seconds": self.seconds}
        out.update(
            {k: v for k in ("fps", "width", "height") if (v := getattr(self, k)) is not None}
        )
        return out


def stage_progress(progress: Progress | None, name: str) -> Callable[[float], None] | None:
    """The stage's progress callable, its 0 % reported now."""
    if progress is None:
        return None
    progress(name, 0.0)
    return lambda fraction: progress(name, fraction)


def choose(planner: Any, scenario: Any) -> Any:
    """The ``planner.plugins.Planner`` of ``planner``: one already loaded as it is, else the one
    of that name (None: the built-in of the scenario's ``[planner] method``). A ``file.py``
    plug-in is executed by each load, so a caller that needs it twice loads it once, here."""
    from planner.plugins import Planner, load_planner

    return (
        planner
        if isinstance(planner, Planner)
        else load_planner(planner or scenario.planner.method)
    )


def prepare(source: Any, planner: Any = None, *, airframe: bool = True) -> Setup:
    """The checked setup of ``source`` (a file, a dict, a ``Scenario`` or a ``Setup``), its
    scenario as ``planner`` (a name or a loaded ``Planner``; None: as it is) runs it (a
    built-in's ``[planner] method`` set)."""
    from .setup import load_setup

    setup = source if isinstance(source, Setup) else load_setup(source, airframe=airframe)
    if planner is None:
        return setup
    from planner.plugins import with_planner

    return setup.with_scenario(with_planner(setup.scenario, choose(planner, setup.scenario)))


def world(setup: Setup, folder: RunFolder) -> None:
    """``scenario.json`` and ``terrain.npz``."""
    folder.write_world(setup)


def plan(
    setup: Setup,
    folder: RunFolder | None = None,
    progress: Progress | None = None,
    planner: Any = None,
):
    """Plan with ``planner`` (a loaded ``Planner``, or a name for
    ``planner.plugins.load_planner``; None: the built-in of the scenario's ``[planner]
    method``); ``plan.npz``, its digest naming the scenario."""
    from contract.digest import plan_digest
    from planner.plugins import plan_with

    s = setup.scenario
    chosen = choose(planner, s)
    result = plan_with(chosen, s, world=setup.world, progress=stage_progress(progress, "plan"))
    result = dataclasses.replace(result, digest=plan_digest(s))  # the scenario it is for
    if folder is not None:
        folder.write_plan(result)
    return result


def fly(setup: Setup, plan: Any, folder: RunFolder | None = None, progress: Progress | None = None):
    """The flight of ``plan`` in MuJoCo (``flight.loop.fly``); ``flight.npz``."""
    from flight.loop import fly as fly_plan

    flight = fly_plan(
        setup.scenario, plan, world=setup.world, progress=stage_progress(progress, "fly")
    )
    if folder is not None:
        folder.write_flight(flight)
    return flight


def score(setup: Setup, plan: Any, flight: Any, folder: RunFolder | None = None) -> dict:
    """The scores (``scoring``), from the scenario, the world, the plan's and the flight's
    arrays alone, and the planner that made the plan; ``metrics.json``."""
    from scoring import compute_metrics

    metrics = compute_metrics(setup.scenario, setup.world, plan, flight).to_json()
    if folder is not None:
        folder.write_metrics(metrics)
    return metrics


def outputs(
    setup: Setup,
    plan: Any,
    flight: Any,
    metrics: dict,
    folder: RunFolder,
    *,
    video: bool = True,
    video_options: VideoOptions | None = None,
    progress: Progress | None = None,
) -> dict[str, float]:
    """Figures, renders, video and the report; the wall time of each part."""
    from .figures import draw_figures
    from .report import write_report

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    figures = list(draw_figures(setup, plan, flight, metrics, folder / folder.FIGURES))
    timings["figures"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    figures += _views(setup, plan, flight, folder)
    timings["views"] = time.perf_counter() - t0
    if video:
        t0 = time.perf_counter()
        video = _video(setup, plan, flight, folder, video_options, progress)
        timings["video"] = time.perf_counter() - t0
    write_report(setup.scenario, metrics, folder.path, figures=figures, video=video)
    return timings


def _views(setup: Setup, plan: Any, flight: Any, folder: RunFolder) -> list[Path]:
    try:
        from .render import render_views

        return list(render_views(setup, plan, flight, folder / folder.FIGURES))
    except Exception as err:  # a missing OpenGL is reported, not fatal to the scores
        log.warning("3-D views not rendered: %s", err)
        return []


def _video(setup, plan, flight, folder: RunFolder, options, progress) -> bool:
    from .render import render_video

    options = options or VideoOptions()
    try:
        render_video(
            setup,
            plan,
            flight,
            folder / folder.VIDEO,
            progress=stage_progress(progress, "video"),
            **options.kwargs(),
        )
    except Exception as err:  # the scores stand; a missing OpenGL costs the video only
        log.warning("%s not rendered: %s", folder.VIDEO, err)
        return False
    return True
