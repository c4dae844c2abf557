"""What a suite's worker does with one task: one mission, every cell of it still to do.

A task is a mission and its missing cells (``harness.suite.cells.CellKey``). The worker loads
the mission once (``harness.setup.load_setup``: its world, its airframe), once per controller,
plans it once per planner (``harness.pipeline.plan``, the plan shared by the cell's runs, as a
campaign's runs share theirs) and flies and scores every run into its cell's folder as
``uavform run --no-video`` would (``harness.pipeline``), without figures. What a worker keeps
warm between tasks, in its own process: the planners loaded (a plug-in imported once), the
numba kernels (compiled or read from numba's cache once), and the pre-flight verdicts
(``flight.preflight``: one per airframe, controller, plant and sensing, whatever the mission),
and each mission's compiled MuJoCo scene, built once and copied by each of its flights.

Each cell's ``cell.json`` (written last) holds its outcome and its costs: ``plan_cpu_s`` (process
CPU seconds of the planner, shared by the runs of a cell), ``fly_loop_s`` / ``fly_loop_cpu_s``
(the flight's compiled loop), ``fly_setup_s`` (its scene built), ``score_cpu_s`` (the scorer),
``flown_s`` (simulated seconds) and ``physics_dt``: what ``uavform bench`` holds the suite's
wall time to. A failure of one cell (the planner raised, the scenario or its pre-flight check
refused, the flight raised) is that cell's ``error`` record and the task goes on; a task that
runs past its timeout records ``timeout`` for the cells it did not finish.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from contract.memo import kept
from harness.campaign.backends import RunTimeout, failure, one_line, soft_timeout

from .cells import CellKey, cell_folder, clear_unfinished, write_cell
from .missions import SuiteMission

SETUPS_KEPT = 4  # (mission, controller) setups a worker keeps loaded
# missions a worker runs before a fresh one (forked from the preloaded forkserver: a fraction of a
# second, and one pre-flight check) replaces it: a bound on what a plug-in planner or controller
# may keep between missions. (The flight itself once kept each flight's MuJoCo model and data,
# about 6 MB a flight, in flight.seam's registry; a worker's memory is now flat over 24 missions.)
RECYCLE = 40
# the modules the local pool's forkserver imports before forking the workers
PRELOAD = ("harness.suite.preload",)


@dataclass(frozen=True)
class SuiteTask:
    """One mission and its cells still to do."""

    index: int
    mission: SuiteMission  # without its generated draw (the file is written)
    cells: tuple[CellKey, ...]
    runs: int  # the suite's runs per cell: 1 flies the scenario as it is, more are perturbed
    out: str  # the suite's folder


@dataclass(frozen=True)
class SuiteContext:
    """What every task of a suite shares (shipped once to each worker)."""

    timeout: float  # s of wall time per task
    preload: tuple[str, ...] = PRELOAD  # what the local pool's forkserver imports first
    recycle: int = RECYCLE  # tasks (missions) a worker runs before a fresh one replaces it

    def execute(self, task: SuiteTask) -> dict[str, Any]:
        return run_task(task, self.timeout)


_SETUPS: dict = {}  # (path, controller) -> Setup, the most recent last (contract.memo.kept)
_MODELS: dict = {}  # (path, controller) -> its compiled scene (MjModel), the same way
_PLANNERS: dict[str, Any] = {}  # name -> planner.plugins.Planner
_VERDICTS: dict[str, Any] = {}  # flight.preflight digest -> PreflightResult


def run_task(task: SuiteTask, timeout: float) -> dict[str, Any]:
    """Run the task's cells; never raises: every cell gets its ``cell.json``."""
    t0 = time.perf_counter()
    pending = list(task.cells)
    try:
        with soft_timeout(timeout):
            _run_mission(task, pending)
    except RunTimeout as err:
        for key in pending:
            write_failure(task, key, "timeout", str(err))
        return failure("timeout", str(err), time.perf_counter() - t0)
    return {"status": "ok", "error": "", "values": {}, "wall_s": time.perf_counter() - t0}


def write_failure(task: SuiteTask, key: CellKey, outcome: str, message: str) -> None:
    """A cell that did not fly: its record alone (what the folder holds stays, for reading)."""
    folder = cell_folder(Path(task.out), key)
    folder.mkdir(parents=True, exist_ok=True)
    write_cell(folder, {**_identity(task, key), "outcome": outcome, "error": message})


def _identity(task: SuiteTask, key: CellKey) -> dict[str, Any]:
    m = task.mission
    return {**key.as_row(), "kind": m.kind, "seed": m.seed, "scenario_file": str(m.path)}


def _run_mission(task: SuiteTask, pending: list[CellKey]) -> None:
    groups: dict[tuple[str, str | None], list[CellKey]] = {}
    for key in pending:
        groups.setdefault((key.planner, key.controller), []).append(key)
    for (planner, controller), keys in groups.items():
        try:
            setup, plan, costs = _planned(task.mission.path, planner, controller)
        except Exception as err:  # the planner's, the scenario's or the check's refusal
            for key in keys:
                write_failure(task, key, "error", one_line(err))
                pending.remove(key)
            continue
        for key in keys:
            try:
                _fly_cell(task, key, setup, plan, costs)
            except Exception as err:  # the flight raised (a plug-in controller failed, ...)
                write_failure(task, key, "error", one_line(err))
            pending.remove(key)


def _planned(path: Path, planner: str, controller: str | None):
    """The setup as the planner runs it, its plan, and the planner's costs."""
    from harness import pipeline

    chosen = _PLANNERS.get(planner)
    if chosen is None:
        chosen = _PLANNERS[planner] = pipeline.choose(planner, None)
    setup = pipeline.prepare(_setup(path, controller), chosen)
    c0, w0 = time.process_time(), time.perf_counter()
    plan = pipeline.plan(setup, None, None, chosen)
    costs = {"plan_cpu_s": time.process_time() - c0, "plan_wall_s": time.perf_counter() - w0}
    _preflight(setup)
    return setup, plan, costs


def _setup(path: Path, controller: str | None):
    def load():
        from harness.compare import overridden
        from harness.setup import load_setup

        setup = load_setup(path)
        if controller is None:
            return setup
        return overridden(setup, (("flight.controller", controller),))

    return kept(_SETUPS, (str(path), controller), load, SETUPS_KEPT)


def _model(path: Path, controller: str | None, setup):
    """The mission's compiled scene (``mjcf.scene.build_model``), built once and copied by each
    flight of it (``flight.loop.fly``'s ``model``): every planner's and every run's."""

    def build():
        from mjcf.quadrotor import airframe
        from mjcf.scene import build_model

        s = setup.scenario
        return build_model(s, setup.world, frame=airframe(s.flight.quadrotor, resolve=s.resolve))

    return kept(_MODELS, (str(path), controller), build, SETUPS_KEPT)


def _preflight(setup) -> None:
    """The pre-flight check (``harness.pipeline.preflight``), each verdict computed once per
    worker: its refusal raised."""
    from flight.preflight import digest_for
    from harness import pipeline

    digest = digest_for(setup.scenario)
    verdict = pipeline.preflight(setup, _VERDICTS.get(digest))
    _VERDICTS[digest] = verdict


def _fly_cell(task: SuiteTask, key: CellKey, setup, plan, costs: dict[str, float]) -> None:
    from harness import pipeline
    from harness.campaign.runner import run_setup
    from harness.campaign.table import classify
    from harness.run_folder import RunFolder

    t0 = time.perf_counter()
    path = cell_folder(Path(task.out), key)
    clear_unfinished(path)
    folder = RunFolder.claim(path, RunFolder.RUN_FILES, whole=True)
    flown = setup if task.runs == 1 else run_setup(setup, key.run)
    folder.write_world(flown)
    folder.write_plan(plan)
    timings: dict[str, float] = {}
    model = _model(task.mission.path, key.controller, flown)
    flight = pipeline.fly(flown, plan, folder, timings=timings, model=model)
    c0 = time.process_time()
    metrics = pipeline.score(flown, plan, flight, folder)
    score_cpu = time.process_time() - c0
    outcome, _ = classify(metrics)
    with_setup = {k: timings[k] for k in ("setup", "loop", "loop_cpu")}
    write_cell(path, {
        **_identity(task, key), "outcome": outcome, "error": "", **costs,
        **{f"fly_{k}_s": v for k, v in with_setup.items()}, "score_cpu_s": score_cpu,
        "flown_s": float(flight.t[-1] - flight.t[0]),
        "physics_dt": float(flown.scenario.flight.physics_dt),
        "wall_s": time.perf_counter() - t0 + costs["plan_wall_s"],
    })  # fmt: skip
