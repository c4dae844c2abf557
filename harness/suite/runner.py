"""``run_suite``: every mission x planner x controller (x run) planned, flown and scored, on a
local process pool or on Ray, resumable; then the leaderboard.

Order of work. Every input is checked before anything is written: the planners and controllers
resolve (``planner.plugins``, ``flight.controllers``), the missions exist or are drawn
(``harness.suite.missions``), the cells' folder names are distinct. Then ``OUT`` is claimed:
a new or empty folder gets ``suite.json`` (what the suite is); a folder holding ``suite.json``
is resumed, or grown (another planner, more missions), when the two suites fly the same runs
and every mission name they share is the same mission (``_merged``), and refused otherwise
(exit 2): its cells are never run twice nor overwritten. The leaderboard is this call's cells:
those done before are read back. Then the
generated missions are written under ``OUT/missions``, the cells not done yet are run, one task
per mission (``harness.suite.worker``: the mission loaded once, each planner's plan shared by
its runs), at most ``workers`` at a time, and ``leaderboard.csv`` is rewritten (atomically) as
each task ends; at the end ``leaderboard.md``, ``leaderboard.png`` and the worst cell of each
planner's figures and report (``harness.suite.leaderboard``, ``harness.suite.figures``).

Rows are read from the cells' files alone, so a resumed suite, a local one and a Ray one give
the same rows (their timing columns aside, ``TIMING_COLUMNS``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from contract.atomic import save_json, save_text
from harness.campaign.backends import RAY_MISSING, execute, import_ray, start_forkserver
from harness.run_folder import RunDirError

from .cells import CellKey, cell_folder, read_cell
from .figures import draw_leaderboard, draw_worst
from .leaderboard import CSV, MD, PNG, markdown, read_row, read_rows, worst_cell, write_csv
from .leaderboard import planners as planners_of
from .missions import SuiteError, SuiteMission, expand, write_generated
from .worker import PRELOAD, SuiteContext, SuiteTask, write_failure

BACKENDS = ("local", "ray")
SUITE_FILE = "suite.json"
TIMEOUT = 3600.0  # s of wall time per cell (a task's limit is this times its cells)


@dataclass(frozen=True)
class SuiteProgress:
    """Where a suite stands, for its one progress line."""

    done: int  # cells done (this session's and earlier ones')
    total: int
    failed: int  # cells done whose outcome is not "ok"
    elapsed: float  # s since this session started
    left: float | None  # s, the estimate for the cells still to do (None: none done yet)


@dataclass(frozen=True)
class SuiteResult:
    out: Path
    rows: list[dict[str, Any]]
    files: tuple[Path, ...]  # the leaderboard's files
    ran: int  # cells run by this call (the others were done already)
    wall_s: float  # s of wall time of the cells' execution (the backend's loop)
    workers: int  # tasks run at once

    @property
    def passed(self) -> bool:
        return all(r["outcome"] == "ok" for r in self.rows)


def run_suite(
    missions: list[str],
    planners: list[str],
    *,
    out: str | Path,
    controllers: list[str] | None = None,
    runs: int = 1,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    timeout: float = TIMEOUT,
    progress: Callable[[SuiteProgress], None] | None = None,
    figures: bool = True,
) -> SuiteResult:
    """Run the suite into ``out`` (the module's text). Raises ``SuiteError`` (bad input, or
    ``out`` holds another suite), ``RunDirError`` (``out`` holds other files), the planners'
    ``PlannerNotFound`` and the controllers' ``ControllerNotFound``."""
    out = Path(out)
    planners = [_absolute(p) for p in (planners or ["uavform"])]
    conts: list[str | None] = [_absolute(c) for c in controllers] if controllers else [None]
    if backend == "local":  # its imports overlap the checks, the missions' drawing, the claim
        start_forkserver(PRELOAD)
    _check(planners, conts, runs, backend)
    suite = expand(missions, out)
    keys = [CellKey(m.name, p, c, r) for m in suite for p in planners for c in conts
            for r in range(runs)]  # fmt: skip
    _distinct(keys)
    _claim(out, _description(suite, planners, conts, runs))
    write_generated(suite)
    todo = [k for k in keys if read_cell(cell_folder(out, k)) is None]
    tasks = _tasks(suite, todo, runs, out)
    t0 = time.perf_counter()
    used = 0
    if tasks:
        record = _recorder(out, keys, progress)
        context = SuiteContext(timeout=timeout * max(len(t.cells) for t in tasks))
        used = execute(context, tasks, backend, workers, address, record)
    wall = time.perf_counter() - t0
    rows, files = finish(out, keys, figures=figures)
    return SuiteResult(out, rows, files, len(todo), wall, used)


def _absolute(name: str) -> str:
    """A ``file.py:thing`` plug-in named from the working folder, made absolute (a worker may
    start elsewhere: Ray's do); any other name as it is."""
    path, sep, thing = name.rpartition(":")
    if sep and path.endswith(".py") and not Path(path).is_absolute():
        return f"{Path(path).resolve()}:{thing}"
    return name


def _check(planners: list[str], controllers: list, runs: int, backend: str) -> None:
    from flight.controllers import load_controller
    from planner.plugins import load_planner

    if backend not in BACKENDS:
        raise SuiteError(f"--backend: {backend!r} is not one of {', '.join(BACKENDS)}")
    if backend == "ray" and import_ray() is None:
        raise SuiteError(f"--backend ray: {RAY_MISSING}")
    if not isinstance(runs, int) or runs < 1:
        raise SuiteError(f"--runs: {runs!r} is not a whole number of at least 1")
    for name in dict.fromkeys(planners):
        load_planner(name)  # PlannerNotFound: one line, exit 2
    for name in dict.fromkeys(c for c in controllers if c is not None):
        load_controller(name)  # ControllerNotFound


def _distinct(keys: list[CellKey]) -> None:
    seen: dict[str, CellKey] = {}
    for k in keys:
        other = seen.setdefault(k.folder, k)
        if other != k:
            raise SuiteError(
                f"cells {other} and {k} would share the folder {k.folder}: name the planners "
                "or controllers apart"
            )


def _description(suite: list[SuiteMission], planners, controllers, runs: int) -> dict:
    return {
        "missions": [
            {"name": m.name, "kind": m.kind, "seed": m.seed, "file": str(m.path)} for m in suite
        ],
        "planners": planners,
        "controllers": controllers,
        "runs": runs,
    }


def _claim(out: Path, description: dict) -> None:
    """``out`` for this suite: new or empty (``suite.json`` written), or a suite's whose cells
    this one may share (``_merged``: ``suite.json`` then lists both)."""
    path = out / SUITE_FILE
    if path.is_file():
        held = json.loads(path.read_text(encoding="utf-8"))
        merged = _merged(held, json.loads(json.dumps(description)), path)
        if merged != held:
            save_json(path, merged)
        return
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise RunDirError(f"{out}: exists and is not empty (and holds no {SUITE_FILE})")
    out.mkdir(parents=True, exist_ok=True)
    save_json(path, description)


def _merged(held: dict, new: dict, path: Path) -> dict:
    """The suite of ``held`` grown by ``new``'s missions, planners and controllers: allowed
    when both fly the same runs and every mission name they share is the same mission (its
    kind, seed and file), so that a cell's folder means one thing; else ``SuiteError``."""
    if held.get("runs") != new["runs"]:
        raise SuiteError(
            f"{path}: the suite there flies --runs {held.get('runs')}, this one {new['runs']}: "
            "give a new --out"
        )
    missions = {m["name"]: m for m in held.get("missions", [])}
    for m in new["missions"]:
        if missions.setdefault(m["name"], m) != m:
            raise SuiteError(
                f"{path}: mission {m['name']!r} there is {missions[m['name']]['file']} "
                f"(seed {missions[m['name']]['seed']}), here {m['file']} (seed {m['seed']}): "
                "give a new --out"
            )

    def union(key: str) -> list:
        return list(dict.fromkeys([*held.get(key, []), *new[key]]))

    return {"missions": list(missions.values()), "planners": union("planners"),
            "controllers": union("controllers"), "runs": new["runs"]}  # fmt: skip


def _tasks(suite: list[SuiteMission], todo: list[CellKey], runs: int, out: Path) -> list:
    """One task per mission with cells to do, the costliest first (``_cost``): the workers'
    last tasks are then short ones, and no worker idles long while another finishes."""
    by_mission: dict[str, list[CellKey]] = {}
    for key in todo:
        by_mission.setdefault(key.mission, []).append(key)
    chosen = [m for m in suite if m.name in by_mission]
    costs = {m.name: _cost(m) * len(by_mission[m.name]) for m in chosen}
    chosen.sort(key=lambda m: -costs[m.name])  # stable: the given order among equals
    tasks = []
    for m in chosen:
        shipped = replace(m, path=m.path.resolve(), generated=None)
        tasks.append(SuiteTask(len(tasks), shipped, tuple(by_mission[m.name]), runs, str(out)))
    return tasks


def _cost(mission: SuiteMission) -> float:
    """A mission's cost, roughly: its UAVs times its planning horizon ``[planner] t_max`` (a
    planner that never arrives flies that long), from its file's keys alone."""
    import tomllib

    from contract.planning import PlannerParams

    data = mission.generated.scenario if mission.generated is not None else None
    if data is None:
        try:
            data = tomllib.loads(mission.path.read_text(encoding="utf-8"))
        except (OSError, ValueError, UnicodeDecodeError):
            data = {}  # a run's scenario.json, or unreadable: the loader will say
    planner = data.get("planner") if isinstance(data.get("planner"), dict) else {}
    t_max = planner.get("t_max", PlannerParams().t_max)
    uavs = data.get("uav") if isinstance(data.get("uav"), list) else [None]
    return float(t_max) * max(1, len(uavs)) if isinstance(t_max, int | float) else 0.0


def _recorder(out: Path, keys: list[CellKey], progress):
    """``record(task, outcome)``: the task's cells that have no record get the failure's (a
    task abandoned by the parent), ``leaderboard.csv`` is rewritten from the rows (each cell's
    files read once), progress is told."""
    rows = read_rows(out, keys)
    done_before, t0, ran = len(rows), time.perf_counter(), 0

    def record(task: SuiteTask, outcome: dict[str, Any]) -> None:
        nonlocal ran
        for key in task.cells:
            row = read_row(out, key)
            if row is None:  # abandoned by the parent: the failure is the cell's record
                write_failure(task, key, outcome["status"], outcome["error"])
                row = read_row(out, key)
            rows[key] = row
            ran += 1
        write_csv(out, [rows[k] for k in keys if k in rows])
        if progress is not None:
            elapsed = time.perf_counter() - t0
            left = elapsed / ran * (len(keys) - done_before - ran)
            failed = sum(r["outcome"] != "ok" for r in rows.values())
            progress(SuiteProgress(len(rows), len(keys), failed, elapsed, left))

    return record


def finish(out: Path, keys: list[CellKey], *, figures: bool = True):
    """Every output of the suite from its cells' files: the rows and the files written."""
    rows = list(read_rows(out, keys).values())
    write_csv(out, rows)
    worst = {p: draw_worst(out, worst_cell(rows, p)) if figures else None
             for p in planners_of(rows)}  # fmt: skip
    save_text(out / MD, markdown(rows, worst))
    files = [out / CSV, out / MD]
    if figures and rows:
        files.append(draw_leaderboard(rows, out / PNG))
    return rows, tuple(files)
