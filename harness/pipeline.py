"""The one pipeline: its stages assembled here, and every command picks from them.

    setup (harness.setup) -> world -> plan -> fly -> score -> outputs

``uavform run`` and ``harness.run.run`` take them all; ``uavform plan`` the world and the plan;
``uavform fly`` the world (when the folder has none), the flight and the score; ``render`` the
outputs of a finished run; ``compare`` and ``campaign`` the plan, the flight and the score of
each cell or run. A stage takes the checked ``contract.setup.Setup`` and what the stages before
it made, writes its files into the ``RunFolder`` when it is given one, and reports its progress
through ``progress(stage, fraction)`` (its 0 % said when it starts, so that its clock counts
what comes before its first fraction: numba's compile, the scene's build).

Every command that flies calls ``preflight(setup)`` before it writes or flies anything (``uavform
run`` after planning, its verdict computed in the background while the planner plans:
``harness.run``): the pre-flight check of the controller on its airframe (``flight.preflight``,
docs/preflight.md), whose refusal is a ``ScenarioError`` (exit 2).

Each stage runs inside ``stage(name)``, its name one of ``STAGES``: an interrupt (Ctrl-C, or
SIGTERM / SIGHUP as ``harness.cli_guard`` delivers them) leaving it carries the name as
``err.stage``. A command writing into a run folder runs its stages inside ``marking(folder,
stages)``, which leaves ``interrupted.json`` there when one is interrupted and settles it when
they finish (``harness.interrupted``).

Test hook: with ``UAVFORM_TEST_SIGNAL_AT=STAGE`` (or ``STAGE:SIGNAME``, e.g. ``video:SIGHUP``;
SIGTERM by default) in the environment, the process sends itself that signal as the stage
``STAGE`` starts, so that the tests stop a real run at a fixed point. Nothing else reads it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import signal
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from contract.setup import Setup

from .run_folder import RunFolder

__all__ = [
    "STAGES",
    "Progress",
    "VideoOptions",
    "choose",
    "fly",
    "marking",
    "output_stages",
    "outputs",
    "plan",
    "preflight",
    "prepare",
    "score",
    "stage",
    "stage_progress",
    "world",
]

log = logging.getLogger("uavform")

Progress = Callable[[str, float], None]

# the stages, in order: "setup" (harness.setup's checks, the planner's load) writes nothing;
# RunFolder.STAGE_FILES names what each of the others writes
STAGES = ("setup", "world", "plan", "fly", "score", "figures", "views", "video", "report")
TEST_SIGNAL = "UAVFORM_TEST_SIGNAL_AT"  # the test hook (see the module's text)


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


@contextlib.contextmanager
def stage(name: str) -> Iterator[None]:
    """The block as the stage ``name``: an interrupt leaving it carries ``err.stage`` (the
    innermost stage's name: an outer one leaves it)."""
    try:
        _test_signal(name)
        yield
    except KeyboardInterrupt as err:
        if getattr(err, "stage", None) is None:
            err.stage = name
        raise


def _test_signal(name: str) -> None:
    where, _, sig = os.environ.get(TEST_SIGNAL, "").partition(":")
    if where == name:
        os.kill(os.getpid(), signal.Signals[sig or "SIGTERM"])


@contextlib.contextmanager
def marking(folder: RunFolder, stages: Sequence[str]) -> Iterator[None]:
    """Run a command's ``stages`` (names of ``STAGES``) into ``folder``: an interrupt leaves
    ``interrupted.json`` (``harness.interrupted.mark``) and carries ``err.stage``,
    ``err.folder``, ``err.missing`` and ``err.renderable`` (whether ``uavform render``
    finishes it) for the command's line; finishing settles an earlier marker."""
    from . import interrupted

    try:
        yield
    except KeyboardInterrupt as err:
        try:
            marker = interrupted.mark(folder, err, stages)
        except OSError:  # the folder cannot take it (full, removed): the interrupt stands
            raise err from None
        err.stage, err.missing = marker["stage"], marker["missing"]
        err.folder, err.renderable = folder.path, interrupted.renderable(folder, marker)
        raise
    interrupted.settle(folder, stages)


def output_stages(video: bool) -> tuple[str, ...]:
    """The stages of ``outputs``: figures, views, the video when asked for, the report."""
    return ("figures", "views", *(("video",) if video else ()), "report")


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

    with stage("setup"):
        setup = source if isinstance(source, Setup) else load_setup(source, airframe=airframe)
        if planner is None:
            return setup
        from planner.plugins import with_planner

        return setup.with_scenario(with_planner(setup.scenario, choose(planner, setup.scenario)))


def preflight(setup: Setup, verdict: Any = None):
    """The pre-flight check of the setup's controller on its airframe (``flight.preflight``):
    its ``PreflightResult`` when it passes; its refusal raised when it does not
    (``ScenarioError`` naming ``[flight] controller``, the scenario's file, and what failed:
    exit 2). verdict: a ``PreflightResult`` computed elsewhere (the background process of
    ``harness.jit_warm``), taken only when it is for this very scenario (its ``inputs``), else
    the check runs here. Writes nothing."""
    from flight.preflight import digest_for
    from flight.preflight import preflight as check

    s = setup.scenario
    if verdict is None or verdict.inputs != digest_for(s):
        verdict = check(s)
    refusal = verdict.refusal()
    if refusal is not None:
        raise refusal if s.source == "<memory>" else refusal.with_file(s.source)
    return verdict


def world(setup: Setup, folder: RunFolder) -> None:
    """``scenario.json`` and ``terrain.npz``."""
    with stage("world"):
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
    with stage("plan"):
        chosen = choose(planner, s)
        result = plan_with(chosen, s, world=setup.world, progress=stage_progress(progress, "plan"))
        result = dataclasses.replace(result, digest=plan_digest(s))  # the scenario it is for
        if folder is not None:
            folder.write_plan(result)
    return result


def fly(
    setup: Setup,
    plan: Any,
    folder: RunFolder | None = None,
    progress: Progress | None = None,
    *,
    timings: dict | None = None,
    model: Any = None,
):
    """The flight of ``plan`` in MuJoCo (``flight.loop.fly``); ``flight.npz``. timings: filled
    with the flight's seconds; model: the scene compiled already (each flight flies a copy)."""
    from flight.loop import fly as fly_plan

    with stage("fly"):
        flight = fly_plan(
            setup.scenario, plan, world=setup.world, progress=stage_progress(progress, "fly"),
            controller=getattr(setup, "controller", None), timings=timings, model=model,
        )  # fmt: skip
        if folder is not None:
            folder.write_flight(flight)
    return flight


def score(setup: Setup, plan: Any, flight: Any, folder: RunFolder | None = None) -> dict:
    """The scores (``scoring``), from the scenario, the world, the plan's and the flight's
    arrays alone, and the planner that made the plan; ``metrics.json``."""
    from scoring import compute_metrics

    with stage("score"):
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
    """Figures, renders, the video (when ``video``) and the report; the wall time of each
    part. The report links ``flight.mp4`` when it was rendered, or, not asked for, is there
    already (the same flight's, from an earlier render)."""
    from .figures import draw_figures
    from .report import write_report

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    with stage("figures"):
        figures = list(draw_figures(setup, plan, flight, metrics, folder / folder.FIGURES))
    timings["figures"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    with stage("views"):
        figures += _views(setup, plan, flight, folder)
    timings["views"] = time.perf_counter() - t0
    linked = folder.has(folder.VIDEO)
    if video:
        t0 = time.perf_counter()
        with stage("video"):
            linked = _video(setup, plan, flight, folder, video_options, progress)
        timings["video"] = time.perf_counter() - t0
    with stage("report"):
        write_report(setup.scenario, metrics, folder.path, figures=figures, video=linked)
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
