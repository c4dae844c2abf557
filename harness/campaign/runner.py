"""Campaigns: many perturbed runs of one scenario, one table (``uavform campaign``).

Seeding. Run i (0 .. N-1) has seed ``scenario.seed + i``. Its ``Disturbances`` are drawn from
the ``[campaign]`` ranges (``contract.flight.CampaignParams``) by generators seeded from that run
seed only, one stream per drawn value; the run then flies ``scenario.replace(seed=seed + i,
disturbances=drawn)``, so the flight's own random draws (gusts, sensor noise, start offsets,
which derive from ``scenario.seed``) differ from run to run too. The world does not: every run
flies over the base scenario's terrain (seeded terrain would otherwise change with the seed):
``run_setup(setup, i)`` is the base ``Setup``'s world and airframe under that run's scenario
(``run_scenario(scenario, i)``), to reproduce one row on its own. A row depends only on the scenario and its index: the same
seeds give the same rows on either backend and for any number of workers, bit for bit, except
``wall_s``.

Plans. The plan depends only on the fields of ``PLAN_FIELDS`` and the world, none of which a
run changes (the flight applies every disturbance, start jitter included, to the flown
vehicles, not to the plan), so a campaign plans once per distinct ``plan_key`` (once, today)
and ships the plan to each worker once. A plan that fails makes each of its runs an "error".

Status of a run: "error" (it raised; the message's first line is kept), "timeout" (it went past
``[campaign] timeout`` s of wall time), "crashed" (a UAV crashed), "bound_failed" (a bound of
the bounds table failed), else "ok". A run's failure never stops the campaign.

Files in ``out``: ``scenario.json`` (the base scenario), ``runs.csv`` (a row per run, ordered by
index, rewritten atomically as each run ends: an interruption leaves only whole rows),
``summary.json``, ``figures/error_distribution.png``, ``figures/error_vs_wind.png``.
``resume=True`` keeps the rows already in ``out`` and runs only the missing indices.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import time
import zlib
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from contract.atomic import save_json
from contract.errors import ScenarioError
from contract.flight import Disturbances
from contract.scenario import Scenario, scenario_to_dict
from contract.setup import Setup
from harness.run_folder import RunDirError, RunFolder

from .backends import (
    RAY_MISSING,
    RunTask,
    WorkerContext,
    default_workers,
    execute,
    failure,
    import_ray,
    one_line,
)
from .table import classify, columns, make_row, numeric, read_rows, summarise, write_rows

log = logging.getLogger("uavform")

Progress = Callable[[str, float], None]
BACKENDS = ("local", "ray")
# The Scenario fields the planner reads (besides the world, which every run shares).
PLAN_FIELDS = ("world", "terrain", "zones", "uav", "target", "formation", "limits", "planner")
FILES = (RunFolder.SCENARIO, "runs.csv", "summary.json")


class CampaignError(ScenarioError):
    """Bad campaign input or set-up: the backend, the output folder, resuming."""


# ---- seeds and perturbations --------------------------------------------------------------------


def run_seed(scenario: Scenario, index: int) -> int:
    """The seed of run ``index``: ``scenario.seed + index``."""
    return scenario.seed + index


def draw_disturbances(scenario: Scenario, index: int) -> Disturbances:
    """The ``Disturbances`` of run ``index``: ``[disturbances]`` with the ``[campaign]`` draws."""
    seed = run_seed(scenario, index)

    def uniform(name: str, lo_hi: tuple[float, float]) -> float:
        stream = np.random.SeedSequence(seed, spawn_key=(zlib.crc32(f"campaign/{name}".encode()),))
        lo, hi = lo_hi
        return lo if lo == hi else float(np.random.default_rng(stream).uniform(lo, hi))

    ranges = scenario.campaign.ranges()
    changes: dict[str, Any] = {}
    for name, lo_hi in ranges.items():
        if name not in ("wind_speed", "wind_direction"):
            changes[name] = uniform(name, lo_hi)
    if "wind_speed" in ranges:
        speed = uniform("wind_speed", ranges["wind_speed"])
        heading = math.radians(uniform("wind_direction", ranges["wind_direction"]))
        vertical = scenario.disturbances.wind[2]
        changes["wind"] = (speed * math.cos(heading), speed * math.sin(heading), vertical)
    return dataclasses.replace(scenario.disturbances, **changes)


def run_setup(setup: Setup, index: int) -> Setup:
    """What run ``index`` flies: its scenario over the base setup's world and airframe."""
    return setup.with_scenario(run_scenario(setup.scenario, index))


def run_scenario(scenario: Scenario, index: int) -> Scenario:
    """Run ``index``'s scenario (what a task ships; the worker adds the base world)."""
    return scenario.replace(
        seed=run_seed(scenario, index), disturbances=draw_disturbances(scenario, index)
    )


def plan_key(scenario: Scenario) -> str:
    """A digest of the plan-relevant fields: equal keys, equal plans."""
    text = repr(tuple(getattr(scenario, name) for name in PLAN_FIELDS)) + scenario.base_dir
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---- the default run: plan once, fly and score each run -----------------------------------------


def plan_scenario(setup: Setup, progress: Callable[[float], None] | None = None) -> Any:
    from planner.api import plan

    return plan(setup.scenario, setup.world, progress=progress)


def fly_and_score(setup: Setup, plan: Any) -> dict[str, Any]:
    """Fly ``plan`` under the scenario's disturbances; its scores (``harness.pipeline``)."""
    from harness import pipeline

    return pipeline.score(setup, plan, pipeline.fly(setup, plan))


def _claim(scenario: Scenario, out, resume: bool) -> Path:
    if out is None:
        if resume:
            raise CampaignError("--resume needs the --out of the campaign to resume")
        return RunFolder.fresh(f"{scenario.name}-campaign").path
    out = Path(out)
    if not resume or not (out / RunFolder.SCENARIO).exists():
        return RunFolder.claim(out, FILES, whole=not resume).path
    stored = json.loads((out / RunFolder.SCENARIO).read_text())
    if stored != json.loads(json.dumps(scenario_to_dict(scenario))):
        raise CampaignError(f"{out} holds a campaign of another scenario; --resume refused")
    return out


# ---- the campaign -------------------------------------------------------------------------------


def run_campaign(
    scenario: Setup | Scenario | str | Path,
    *,
    runs: int,
    backend: str = "local",
    out: str | Path | None = None,
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    progress: Progress | None = None,
    _run_fn: Callable[[Setup, Any], dict] = fly_and_score,
    _plan_fn: Callable[[Setup], Any] | None = None,
) -> dict[str, Any]:
    """Run ``runs`` perturbed runs of ``scenario`` (see the module docstring); the summary.

    backend: "local" (a process pool of ``workers`` processes, default: the cores) or "ray"
    (the cluster at ``address``, e.g. "auto" or "ray://host:10001", or a local one of
    ``workers`` CPUs). Raises ``CampaignError`` (bad arguments, ray missing, --out refused).
    ``_run_fn(setup, plan) -> metrics`` and ``_plan_fn(setup) -> plan`` replace the real
    pipeline (``fly_and_score``, ``plan_scenario``) in tests; ``_run_fn`` must be a top-level
    (picklable) function.
    """
    from harness.pipeline import preflight, prepare

    setup = prepare(scenario)
    scenario = setup.scenario
    _check_arguments(runs, backend, workers, address)
    preflight(setup)  # the controller on its airframe, before anything is written
    header = columns(scenario)
    out, rows = _open(scenario, out, resume, header)
    save_json(out / RunFolder.SCENARIO, scenario_to_dict(scenario))
    t_start = time.perf_counter()
    tasks = _tasks(scenario, runs, rows)
    plans, t_plan = _plan_all(tasks, _plan_fn, setup, progress)
    for task in tasks.values():  # the runs of a failed plan are finished already
        if isinstance(plans[task.key], str):
            rows[task.index] = make_row(header, task, failure("error", plans[task.key], 0.0))
    todo = [t for t in tasks.values() if t.index not in rows]
    write_rows(out / "runs.csv", header, rows)
    slots = workers or default_workers()
    if todo:
        context = WorkerContext(
            run_fn=_run_fn,
            setup=setup,
            timeout=scenario.campaign.timeout,
            plans={k: p for k, p in plans.items() if not isinstance(p, str)},
            classify=classify,
        )
        record = _recorder(out, header, rows, len(todo), progress)
        slots = execute(context, todo, backend, workers, address, record)
    summary = summarise(rows, backend=backend, workers=slots, out=out)
    summary.update(runs_this_call=len(todo), plan_s=t_plan, wall_s=time.perf_counter() - t_start)
    save_json(out / "summary.json", summary)
    from .figures import draw_campaign_figures

    draw_campaign_figures(numeric(rows), out / "figures")
    return summary


def _open(scenario: Scenario, out, resume: bool, header: list[str]) -> tuple[Path, dict]:
    """The campaign's folder claimed (or the one to resume) and the rows it holds."""
    try:
        out = _claim(scenario, out, resume)
    except RunDirError as err:
        raise CampaignError(str(err)) from None
    try:
        rows = read_rows(out / "runs.csv", header) if resume else {}
    except ValueError as err:
        raise CampaignError(f"{err}; --resume refused", file=str(out / "runs.csv")) from None
    return out, rows


def _check_arguments(runs: int, backend: str, workers: int | None, address: str | None) -> None:
    """The campaign's own arguments, refused before anything is claimed."""
    if runs < 1:
        raise CampaignError(f"must be at least 1 (got {runs})", key="--runs")
    if backend not in BACKENDS:
        raise CampaignError(
            f"must be one of {', '.join(BACKENDS)} (got {backend!r})", key="--backend"
        )
    if workers is not None and workers < 1:
        raise CampaignError(f"must be at least 1 (got {workers})", key="--workers")
    if backend == "ray" and import_ray() is None:
        raise CampaignError(RAY_MISSING, key="--backend")
    if backend == "local" and address is not None:
        raise CampaignError("is read by --backend ray only", key="--address")


def _tasks(scenario: Scenario, runs: int, rows: dict) -> dict[int, RunTask]:
    """The runs still to do (those without a row), each with its scenario and plan key."""
    tasks = {}
    for index in range(runs):
        if index not in rows:
            run = run_scenario(scenario, index)
            tasks[index] = RunTask(index=index, scenario=run, key=plan_key(run))
    return tasks


def _plan_all(tasks: dict[int, RunTask], plan_fn, setup: Setup, progress) -> tuple[dict, float]:
    """One plan per distinct key (a ``str``: the failure message of a plan that raised)."""
    t0 = time.perf_counter()
    plans: dict[str, Any] = {}
    first = {}
    for task in tasks.values():
        first.setdefault(task.key, task.scenario)
    for n, (key, scenario) in enumerate(first.items()):
        if progress:
            progress("plan", n / len(first))
        fn = plan_fn or partial(plan_scenario, progress=_part(progress, n, len(first)))
        try:
            plans[key] = fn(setup.with_scenario(scenario))
        except Exception as err:
            plans[key] = f"planning failed: {one_line(err)}"
    if progress and first:
        progress("plan", 1.0)
    t_plan = time.perf_counter() - t0
    log.info("campaign: %d plan(s) in %.1f s", len(first), t_plan)
    return plans, t_plan


def _part(progress: Progress | None, n: int, total: int) -> Callable[[float], None] | None:
    """The "plan" progress of plan ``n`` of ``total``, as a fraction of that plan."""
    if progress is None:
        return None
    return lambda fraction: progress("plan", (n + min(fraction, 0.999)) / total)


def _recorder(out: Path, header: list[str], rows: dict, total: int, progress: Progress | None):
    """``record(task, outcome)``: add the run's row and rewrite ``runs.csv`` at once."""
    done = 0

    def record(task: RunTask, outcome: dict[str, Any]) -> None:
        nonlocal done
        rows[task.index] = make_row(header, task, outcome)
        write_rows(out / "runs.csv", header, rows)
        done += 1
        if progress:
            progress("runs", done / total)

    return record
