"""A suite's cells: one mission under one planner and one controller, one run; their folders.

A cell's folder, ``OUT/cells/<mission>--<planner>--<controller>--r<run>``, is a whole run folder
(``harness.run_folder``: scenario.json, terrain.npz, plan.npz, flight.npz, metrics.json, what
``uavform run --no-video`` writes but figures) plus ``cell.json``, written last: the cell's
outcome, its timings, and what it is. A cell is done exactly when its ``cell.json`` is there; a
folder without one is what a killed suite left, and is cleared and run again.

Outcomes, worst first: ``error`` (the planner raised or returned no plan of the scenario; the
scenario refused, its pre-flight check included), ``timeout``, ``crashed`` (a UAV crashed),
``bound_failed`` (a bound of the bounds table failed), ``ok`` (every bound held: the run's exit
code 0). They are decided by ``harness.campaign.table.classify`` from ``metrics.json`` alone.
"""

from __future__ import annotations

import contextlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from contract.atomic import save_json
from harness.run_folder import RunFolder, folder_name

CELLS_DIR = "cells"
CELL = "cell.json"  # written last: the cell is done
OUTCOMES = ("error", "timeout", "crashed", "bound_failed", "ok")  # worst first
SCENARIO_CONTROLLER = "scenario"  # the folder word of "the scenario's own [flight] controller"


@dataclass(frozen=True)
class CellKey:
    """What a cell is: a mission under a planner and a controller, one run."""

    mission: str
    planner: str  # as named on the command line
    controller: str | None  # None: the scenario's own [flight] controller
    run: int  # 0 .. runs - 1

    @property
    def folder(self) -> str:
        words = (self.mission, self.planner, self.controller or SCENARIO_CONTROLLER)
        return "--".join(folder_name(w) for w in words) + f"--r{self.run}"

    def as_row(self) -> dict[str, Any]:
        return {
            "mission": self.mission,
            "planner": self.planner,
            "controller": self.controller or SCENARIO_CONTROLLER,
            "run": self.run,
        }


def cell_folder(out: Path, key: CellKey) -> Path:
    return Path(out) / CELLS_DIR / key.folder


def read_cell(folder: Path) -> dict[str, Any] | None:
    """The cell's record (``cell.json``), None while it is not done."""
    path = Path(folder) / CELL
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None


def write_cell(folder: Path, record: dict[str, Any]) -> None:
    save_json(Path(folder) / CELL, record)


def clear_unfinished(folder: Path) -> None:
    """Remove what an unfinished attempt left in a cell's folder (the run's files and any
    temporary ``.part`` file), never anything else; the folder stays."""
    folder = Path(folder)
    if not folder.is_dir():
        return
    for name in (*RunFolder.RUN_FILES, RunFolder.INTERRUPTED, CELL):
        with contextlib.suppress(FileNotFoundError):
            (folder / name).unlink()
    for part in folder.glob(".*.part*"):
        with contextlib.suppress(FileNotFoundError):
            part.unlink()
    with contextlib.suppress(OSError):
        (folder / RunFolder.CLAIM).rmdir()
