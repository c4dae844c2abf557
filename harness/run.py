"""The main job: plan, fly in MuJoCo, score, draw, render and report, into one run folder.

``run`` is what ``uavform run`` does and what users' scripts and pytest checks call: every stage
of ``harness.pipeline``, in order, into one claimed ``RunFolder``. Stages report progress
through ``progress(stage, fraction)``; the library itself never prints.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from contract.scenario import Scenario
from contract.setup import Setup

from . import pipeline
from .pipeline import Progress, VideoOptions
from .run_folder import RunFolder

__all__ = ["RunResult", "VideoOptions", "load_run", "run"]


@dataclass(frozen=True)
class RunResult:
    """What a run produced. ``metrics`` is the content of ``metrics.json``."""

    out: Path  # the run folder
    scenario: Scenario
    plan: Any  # planner.api.Plan
    flight: Any  # flight.record.Flight
    metrics: dict[str, Any]
    timings: dict[str, float] = field(default_factory=dict)  # s of wall time per stage
    setup: Setup | None = None  # the scenario's world and airframe, as flown

    @property
    def passed(self) -> bool:
        """Every bound held (the exit code 0 case)."""
        return all(row["pass"] for row in self.metrics["bounds"])

    def failed_bounds(self) -> list[dict[str, Any]]:
        return [row for row in self.metrics["bounds"] if not row["pass"]]


def _flight_warmup():
    """The flight's kernels compiled in the background while the planner runs
    (``harness.jit_warm``)."""
    from . import jit_warm

    return jit_warm.start("flight")


def run(
    scenario: Setup | Scenario | str | Path,
    out: str | Path | None = None,
    *,
    video: bool = True,
    video_options: VideoOptions | None = None,
    progress: Progress | None = None,
    runs_root: str | Path = "runs",
    planner: str | None = None,
) -> RunResult:
    """Plan, fly, score, draw, render and report ``scenario`` into ``out``.

    scenario: a scenario file, a ``Scenario`` or a checked ``Setup`` (``harness.setup``).
    out: a folder that does not exist or is empty; None picks ``runs_root/<name>-<UTC time>``.
    planner: a built-in, an entry point of ``uavform.planners`` or ``module:function``
    (``planner.plugins``); None: the scenario's ``[planner] method``.
    Raises ``ScenarioError`` (bad input), ``RunDirError`` (would overwrite), ``PlanningError``;
    every check runs before ``out`` is claimed. An interrupt (``KeyboardInterrupt``) leaves
    ``interrupted.json`` in the folder (``harness.pipeline.marking``) and is raised on.
    A failed bound is not an exception: see ``RunResult.passed``.
    """
    setup = pipeline.prepare(scenario)
    with pipeline.stage("setup"):
        t0 = time.perf_counter()
        chosen = None if planner is None else pipeline.choose(planner, setup.scenario)  # once
        load_s = time.perf_counter() - t0  # part of the plan stage's time
        setup = pipeline.prepare(setup, chosen)
    folder = (
        RunFolder.fresh(setup.scenario.name, runs_root)
        if out is None
        else RunFolder.claim(out, RunFolder.RUN_FILES, whole=True)
    )
    stages = ("world", "plan", "fly", "score", *pipeline.output_stages(video))
    timings: dict[str, float] = {}
    with pipeline.marking(folder, stages):  # an interrupt leaves interrupted.json
        t0 = time.perf_counter()
        pipeline.world(setup, folder)
        timings["world"] = time.perf_counter() - t0  # the terrain and scenario.json
        with _flight_warmup() as warm:  # the flight's JIT on the idle core (harness.jit_warm)
            t0 = time.perf_counter()
            plan = pipeline.plan(setup, folder, progress, chosen)
            timings["plan"] = load_s + time.perf_counter() - t0
            warm.wait()
            timings["jit_wait"] = warm.waited_s
        t0 = time.perf_counter()
        flight = pipeline.fly(setup, plan, folder, progress)
        metrics = pipeline.score(setup, plan, flight, folder)
        timings["fly"] = time.perf_counter() - t0
        timings.update(
            pipeline.outputs(
                setup, plan, flight, metrics, folder,
                video=video, video_options=video_options, progress=progress,
            )
        )  # fmt: skip
    return RunResult(
        out=folder.path, scenario=setup.scenario, plan=plan, flight=flight, metrics=metrics,
        timings=timings, setup=setup,
    )  # fmt: skip


def load_run(out: str | Path) -> RunResult:
    """A finished run read back from its folder, checked (``RunFolder.read``)."""
    files = RunFolder(out).read()
    return RunResult(
        out=files.folder, scenario=files.scenario, plan=files.plan, flight=files.flight,
        metrics=files.metrics, setup=files.setup,
    )  # fmt: skip
