"""The main job: plan, fly in MuJoCo, score, draw, render and report, into one run directory.

``run`` is what ``uavform run`` does and what users' scripts and pytest checks call. Stages
report progress through ``progress(stage, fraction)``; the library itself never prints.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from contract.atomic import save_json, save_npz
from contract.digest import plan_digest
from contract.scenario import Scenario, scenario_to_dict
from harness.inputs import load_scenario
from terrain.scenario_world import world_of

from .metrics import all_pass, compute_metrics
from .rundir import claim_dir, fresh_run_dir

log = logging.getLogger("uavform")

Progress = Callable[[str, float], None]

WORLD_FILES = ("scenario.json", "terrain.npz")
PLAN_FILES = ("plan.npz",)
FLIGHT_FILES = ("flight.npz", "metrics.json")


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


@dataclass(frozen=True)
class RunResult:
    """What a run produced. ``metrics`` is the content of ``metrics.json``."""

    out: Path  # the run directory
    scenario: Scenario
    plan: Any  # planner.api.Plan
    flight: Any  # flight.loop.Flight
    metrics: dict[str, Any]
    timings: dict[str, float] = field(default_factory=dict)  # s of wall time per stage

    @property
    def passed(self) -> bool:
        """Every bound held (the exit code 0 case)."""
        return all_pass(self.metrics)

    def failed_bounds(self) -> list[dict[str, Any]]:
        return [row for row in self.metrics["bounds"] if not row["pass"]]


def as_scenario(scenario: Scenario | str | Path) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def _stage(progress: Progress | None, name: str) -> Callable[[float], None] | None:
    """The stage's progress callable; its 0 % is reported now, so that the stage's clock counts
    what comes before its first fraction (numba's compile, the scene's build)."""
    if progress is None:
        return None
    progress(name, 0.0)
    return lambda fraction: progress(name, fraction)


def _flight_warmup():
    """The flight's kernels compiled in the background while the planner runs
    (``harness.jit_warm``), if the flight is compiled."""
    from flight import loop

    from . import jit_warm

    return jit_warm.start("flight") if loop.COMPILED else jit_warm.Warmup(None)


def write_world(scenario: Scenario, out: Path) -> None:
    """``scenario.json`` (every default filled in) and ``terrain.npz`` (the surface grid)."""
    save_json(out / "scenario.json", scenario_to_dict(scenario))
    surface = world_of(scenario).surface
    save_npz(out / "terrain.npz", x=surface.x, y=surface.y, z=surface.z)


def plan_stage(
    scenario: Scenario, out: Path, progress: Progress | None = None, planner: str | None = None
):
    """Plan with ``planner`` (a name for ``planner.plugins.load_planner``; None: the built-in
    of the scenario's ``[planner] method``), write ``plan.npz``."""
    from planner.plugins import load_planner, plan_with, with_planner

    chosen = load_planner(planner or scenario.planner.method)
    scenario = with_planner(scenario, chosen)
    result = plan_with(chosen, scenario, progress=_stage(progress, "plan"))
    result = dataclasses.replace(result, digest=plan_digest(scenario))  # the scenario it is for
    result.save(out / "plan.npz")
    return result


def planned_scenario(scenario: Scenario, planner: str | None) -> Scenario:
    """The scenario as ``planner`` runs it (a built-in's ``[planner] method`` set)."""
    if planner is None:
        return scenario
    from planner.plugins import load_planner, with_planner

    return with_planner(scenario, load_planner(planner))


def fly_stage(scenario: Scenario, plan, out: Path, progress: Progress | None = None):
    from flight.loop import fly

    flight = fly(scenario, plan, progress=_stage(progress, "fly"))
    flight.save(out / "flight.npz")
    metrics = compute_metrics(scenario, plan, flight)
    metrics["planner"] = getattr(plan, "provenance", None)  # which planner made the plan
    save_json(out / "metrics.json", metrics)
    return flight, metrics


def outputs_stage(
    scenario: Scenario,
    plan,
    flight,
    metrics: dict,
    out: Path,
    *,
    video: bool = True,
    video_options: VideoOptions | None = None,
    progress: Progress | None = None,
) -> dict[str, float]:
    """Figures, renders, video and the report; returns the wall time of each part."""
    from .figures import draw_figures
    from .report import write_report

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    figures = list(draw_figures(scenario, plan, flight, metrics, out / "figures"))
    timings["figures"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        from .render import render_views

        figures += list(render_views(scenario, plan, flight, out / "figures"))
    except Exception as err:  # a missing OpenGL is reported, not fatal to the scores
        log.warning("3-D views not rendered: %s", err)
    timings["views"] = time.perf_counter() - t0
    if video:
        from .render import render_video

        t0 = time.perf_counter()
        options = video_options or VideoOptions()
        try:
            render_video(
                scenario,
                plan,
                flight,
                out / "flight.mp4",
                progress=_stage(progress, "video"),
                **options.kwargs(),
            )
        except Exception as err:  # the scores stand; a missing OpenGL costs the video only
            log.warning("flight.mp4 not rendered: %s", err)
            video = False
        timings["video"] = time.perf_counter() - t0
    write_report(scenario, metrics, out, figures=figures, video=video)
    return timings


def run(
    scenario: Scenario | str | Path,
    out: str | Path | None = None,
    *,
    video: bool = True,
    video_options: VideoOptions | None = None,
    progress: Progress | None = None,
    runs_root: str | Path = "runs",
    planner: str | None = None,
) -> RunResult:
    """Plan, fly, score, draw, render and report ``scenario`` into ``out``.

    out: a folder that does not exist or is empty; None picks ``runs_root/<name>-<UTC time>``.
    planner: a built-in, an entry point of ``uavform.planners`` or ``module:function``
    (``planner.plugins``); None: the scenario's ``[planner] method``.
    Raises ``ScenarioError`` (bad input), ``RunDirError`` (would overwrite), ``PlanningError``.
    A failed bound is not an exception: see ``RunResult.passed``.
    """
    scenario = planned_scenario(as_scenario(scenario), planner)
    files = (*WORLD_FILES, *PLAN_FILES, *FLIGHT_FILES)
    out = (
        fresh_run_dir(scenario.name, runs_root)
        if out is None
        else claim_dir(out, files, must_be_empty=True)
    )
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    write_world(scenario, out)
    timings["world"] = time.perf_counter() - t0  # the terrain and scenario.json
    with _flight_warmup() as warm:  # the flight's JIT on the idle core (harness.jit_warm)
        t0 = time.perf_counter()
        plan = plan_stage(scenario, out, progress, planner)
        timings["plan"] = time.perf_counter() - t0
        warm.wait()
        timings["jit_wait"] = warm.waited_s
    t0 = time.perf_counter()
    flight, metrics = fly_stage(scenario, plan, out, progress)
    timings["fly"] = time.perf_counter() - t0
    timings.update(
        outputs_stage(
            scenario,
            plan,
            flight,
            metrics,
            out,
            video=video,
            video_options=video_options,
            progress=progress,
        )
    )
    return RunResult(
        out=out, scenario=scenario, plan=plan, flight=flight, metrics=metrics, timings=timings
    )


def load_run(out: str | Path) -> RunResult:
    """A finished run read back from its directory (for ``uavform render`` and analysis)."""
    import json

    from flight.loop import Flight
    from planner.api import Plan

    out = Path(out)
    scenario = load_scenario(out / "scenario.json")
    plan = Plan.load(out / "plan.npz")
    flight = Flight.load(out / "flight.npz")
    metrics = json.loads((out / "metrics.json").read_text())
    return RunResult(out=out, scenario=scenario, plan=plan, flight=flight, metrics=metrics)
