"""The files of a run folder checked one by one and against each other (``RunFolder.read``).

Every refusal is a ``ScenarioError`` naming the file and what is wrong: a file that is missing,
not regular or too large, not of its kind (an ``.npz`` that is not a zip archive, holds Python
objects or lacks arrays; a ``metrics.json`` without its bounds list), a ``scenario.json`` that is
another scenario's than the one being added, a plan whose digest names another scenario, or a
flight with other UAVs or another time span than its plan.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any
from zipfile import BadZipFile

import numpy as np

from contract.digest import check_plan_matches
from contract.errors import ScenarioError
from contract.scenario import MAX_SCENARIO_BYTES, read_regular_file, scenario_to_dict
from flight.reference import check_plan

__all__ = [
    "check_plan_fits",
    "check_same_scenario",
    "load_flight",
    "load_metrics",
    "load_npz",
    "load_run_plan",
]

MAX_RUN_FILE_BYTES = 4 * 1024**3  # a plan or flight file larger than this is refused unread


def _tables(data: dict) -> dict:
    return json.loads(json.dumps(data))  # tuples as lists, as in the JSON file


def check_same_scenario(path: Path, scenario: Any) -> None:
    """Refuse when the ``scenario.json`` at ``path`` is another scenario's than ``scenario``."""
    file = str(path)
    raw = read_regular_file(path, max_bytes=MAX_SCENARIO_BYTES, file=file)
    try:
        theirs = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise ScenarioError(f"not valid JSON: not a run folder's {path.name}", file=file) from None
    ours = _tables(scenario_to_dict(scenario))
    if not isinstance(theirs, dict):
        raise ScenarioError(f"not a run folder's {path.name}", file=file)
    differ = [name for name in ours if theirs.get(name) != ours[name]]
    if differ:
        shown = ", ".join(differ[:4]) + (" ..." if len(differ) > 4 else "")
        raise ScenarioError(
            f"the folder holds another scenario ({shown} "
            f"{'differs' if len(differ) == 1 else 'differ'} from {scenario.source}'s); "
            "fly it into another --out",
            file=file,
        )


def load_npz(path: Path, cls: Any, what: str, check: Any = None) -> Any:
    """``cls.load(path)``, then ``check`` of it (a plan's: ``flight.reference.check_plan``: t
    increasing, p, v, a (U, N, 3) and finite), every failure as one line naming the file."""
    file = str(path)
    read_regular_file_stat(path, file)
    try:
        with open(path, "rb") as fh:
            magic = fh.read(4)
    except OSError as err:
        raise ScenarioError(f"cannot read: {err.strerror}", file=file) from None
    if magic != b"PK\x03\x04":  # every .npz is a zip archive
        raise ScenarioError(f"not a {what} (not a NumPy .npz archive)", file=file)
    try:
        loaded = cls.load(path)
        if check is not None:
            check(loaded)  # t increasing, p, v, a (U, N, 3) and finite
        return loaded
    except (ValueError, KeyError, OSError, EOFError, TypeError, IndexError, BadZipFile) as err:
        problem = " ".join(str(err).split()) or type(err).__name__
        if "pickle" in problem:
            problem = "it holds Python objects, which uavform never loads"
        raise ScenarioError(f"not a {what} ({problem[:200]})", file=file) from None


def check_plan_fits(plan: Any, scenario: Any, path: str | Path) -> None:
    """A plan whose flight stays within the scenario's ``[caps] flight_steps``."""
    t = np.asarray(plan.t, float)
    span = float(t[-1] - t[0])
    steps = span / scenario.flight.physics_dt * len(plan.names)
    if steps > scenario.caps.flight_steps:
        raise ScenarioError(
            f"it spans {span:.3g} s: {steps:.3g} physics steps x UAVs to fly, above the cap of "
            f"{scenario.caps.flight_steps:.3g} (raise [caps] flight_steps to fly it on purpose)",
            file=str(path),
            key="--plan",
        )


def read_regular_file_stat(path: Path, file: str) -> None:
    """A regular file of at most ``MAX_RUN_FILE_BYTES`` (nothing read)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ScenarioError("no such file", file=file) from None
    except OSError as err:
        raise ScenarioError(f"cannot read: {err.strerror}", file=file) from None
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError("is not a regular file", file=file)
    if st.st_size > MAX_RUN_FILE_BYTES:
        raise ScenarioError(f"is {st.st_size} bytes, larger than a run's file may be", file=file)


def load_run_plan(path: Path, scenario: Any) -> Any:
    """A run's plan: an ``.npz`` plan whose digest names ``scenario`` and whose UAVs are its."""
    from planner.api import Plan

    plan = load_npz(path, Plan, path.name, check_plan)
    check_plan_matches(getattr(plan, "digest", None), scenario, path, key=None)
    if tuple(plan.names) != scenario.names:
        raise ScenarioError(
            f"the plan's UAVs {list(plan.names)} are not the scenario's {list(scenario.names)}: "
            "files of different runs",
            file=str(path),
        )
    return plan


def load_flight(path: Path, scenario: Any, plan: Any) -> Any:
    """A run's flight: the plan's UAVs over the plan's time span (to one log sample)."""
    from flight.record import Flight

    flight = load_npz(path, Flight, path.name)
    file = str(path)
    if tuple(flight.names) != tuple(plan.names):
        raise ScenarioError(
            f"its UAVs {list(flight.names)} are not the plan's {list(plan.names)} and the "
            f"scenario's {list(scenario.names)}: files of different runs",
            file=file,
        )
    t_plan, t_flight = np.asarray(plan.t, float), np.asarray(flight.t, float)
    slack = scenario.flight.log_dt + 1e-6
    if t_flight.size == 0 or not (
        abs(t_flight[0] - t_plan[0]) <= 1e-6
        and t_plan[-1] - slack <= t_flight[-1] <= t_plan[-1] + 1e-6
    ):
        raise ScenarioError(
            f"it spans {t_flight[0] if t_flight.size else 0:.1f}-"
            f"{t_flight[-1] if t_flight.size else 0:.1f} s, the plan "
            f"{t_plan[0]:.1f}-{t_plan[-1]:.1f} s: not the flight of this plan",
            file=file,
        )
    return flight


def load_metrics(path: Path) -> dict[str, Any]:
    """A run's scores as written (a JSON object with its list of bounds)."""
    file = str(path)
    raw = read_regular_file(path, max_bytes=MAX_SCENARIO_BYTES, file=file)
    try:
        metrics = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise ScenarioError("not valid JSON", file=file) from None
    if not isinstance(metrics, dict) or not isinstance(metrics.get("bounds"), list):
        raise ScenarioError(f"not a run's {path.name} (no bounds list)", file=file)
    return metrics
