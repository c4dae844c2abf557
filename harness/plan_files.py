"""Plans from files: ``load_plan(path, scenario)``, what ``uavform fly --plan`` reads.

``path`` is one of:

- a ``plan.npz`` written by ``uavform plan`` / ``run`` (``planner.api.Plan``);
- one CSV file with a ``uav`` column naming each row's UAV (or, for a one-UAV scenario, no
  ``uav`` column);
- a folder holding one CSV per UAV, ``<name>.csv`` for every UAV of the scenario.

CSV columns (a header row, comma separated, SI units, world ENU): ``t`` s, ``x, y, z`` m are
required; ``vx, vy, vz`` m/s and ``ax, ay, az`` m/s^2 are optional (all three of a group or none);
``yaw`` (rad, written by ``uavform export``) is accepted and not read: the controller points the
UAV along its velocity. A missing velocity is the finite-difference slope
(``numpy.gradient``, second order), the tangents of the cubic Hermite the flight follows
(``flight.reference.hermite``); a missing acceleration is that Hermite's second derivative at
the samples. UAVs with different time columns are brought onto the union of their times through
the same Hermite, which leaves every UAV's reference curve unchanged.

A CSV plan carries no digest of the scenario it was made for (a ``plan.npz`` does): it is
checked against the scenario instead: the same UAV names, each UAV's first sample within
``START_TOLERANCE`` of its ``[[uav]] start``, every sample inside the ``[world]`` box, times
strictly increasing, every value a finite number. A malformed file is refused with one line
(``ScenarioError``, exit 2); a plan that breaks ``[limits]`` or the terrain is flown and scored
(exit 1), as any planner's plan is. The scored targets of a CSV plan: the mission target for the
leader, the rigid Eq. 8 slot on the leader's velocity (``rigid_slots``) for a wingman; no step is
excused by an obstacle's influence.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from contract.errors import ScenarioError

__all__ = ["CSV_COLUMNS", "START_TOLERANCE", "load_csv_plan", "load_plan", "rigid_slots"]

START_TOLERANCE = 1.0  # m, a CSV plan's first sample from its UAV's [[uav]] start
CSV_COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "yaw")
_REQUIRED = ("t", "x", "y", "z")
_GROUPS = (("vx", "vy", "vz"), ("ax", "ay", "az"))
_KEY = "--plan"


def load_plan(path: str | Path, scenario):
    """The plan at ``path`` (``plan.npz``, a CSV file or a folder of per-UAV CSVs) for
    ``scenario``; raises ``ScenarioError`` naming the file and ``--plan``."""
    from flight.reference import check_plan
    from planner.api import Plan

    from .run_files import load_npz
    from .run_folder import RunFolder

    path = Path(path)
    if path.is_dir() or path.suffix.lower() == ".csv":
        return load_csv_plan(path, scenario)
    try:
        plan = load_npz(path, Plan, RunFolder.PLAN, check_plan)
    except ScenarioError as err:
        raise ScenarioError(err.problem, file=str(path), key=_KEY) from None
    if tuple(plan.names) != scenario.names:
        raise ScenarioError(
            f"the plan's UAVs {list(plan.names)} are not the scenario's {list(scenario.names)}",
            file=str(path),
            key=_KEY,
        )
    return plan


def _err(path: Path, message: str) -> ScenarioError:
    return ScenarioError(message, file=str(path), key=_KEY)


def _read_csv(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header and (line number, fields) rows of a CSV file; blank lines skipped."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise _err(path, "no such file") from None
    except UnicodeDecodeError:
        raise _err(path, "not a text file (not UTF-8)") from None
    except OSError as err:
        raise _err(path, f"cannot read: {err.strerror}") from None
    try:
        lines = [(i + 1, row) for i, row in enumerate(csv.reader(text.splitlines()))]
    except csv.Error as err:
        raise _err(path, f"not a CSV file ({err})") from None
    lines = [(n, [f.strip() for f in row]) for n, row in lines if any(f.strip() for f in row)]
    if not lines:
        raise _err(path, "empty file: expected a header row t, x, y, z, ...")
    return lines[0][1], lines[1:]


def _columns(path: Path, header: list[str], with_uav: bool) -> dict[str, int]:
    allowed = (*CSV_COLUMNS, "uav") if with_uav else CSV_COLUMNS
    index: dict[str, int] = {}
    for i, name in enumerate(header):
        if name not in allowed:
            raise _err(path, f"unknown column {name!r} (allowed: {', '.join(allowed)})")
        if name in index:
            raise _err(path, f"column {name!r} appears twice")
        index[name] = i
    missing = [c for c in _REQUIRED if c not in index]
    if missing:
        raise _err(path, f"missing column {missing[0]!r} (required: {', '.join(_REQUIRED)})")
    for group in _GROUPS:
        have = [c for c in group if c in index]
        if have and len(have) != 3:
            lack = next(c for c in group if c not in index)
            raise _err(path, f"column {lack!r} missing: give all of {', '.join(group)} or none")
    return index


def _numbers(path: Path, header, rows, index) -> dict[str, list[tuple[int, np.ndarray]]]:
    """uav name (or "") -> [(line, values in CSV_COLUMNS order, NaN where absent)]."""
    out: dict[str, list[tuple[int, np.ndarray]]] = {}
    for line, fields in rows:
        if len(fields) != len(header):
            raise _err(path, f"line {line}: {len(fields)} fields, the header has {len(header)}")
        values = np.full(len(CSV_COLUMNS), np.nan)
        for k, name in enumerate(CSV_COLUMNS):
            if name not in index:
                continue
            text = fields[index[name]]
            try:
                values[k] = float(text)
            except ValueError:
                raise _err(path, f"line {line}, column {name!r}: not a number ({text!r})") from None
            if not math.isfinite(values[k]):
                raise _err(path, f"line {line}, column {name!r}: not finite ({text!r})")
        uav = fields[index["uav"]] if "uav" in index else ""
        out.setdefault(uav, []).append((line, values))
    return out


def _track(path: Path, name: str, rows, index) -> tuple[np.ndarray, ...]:
    """t (N,), p, v, a (N, 3) of one UAV's rows, v and a derived where absent."""
    from flight.reference import hermite

    if len(rows) < 2:
        raise _err(path, f"UAV {name!r}: {len(rows)} row, at least 2 are needed")
    data = np.array([v for _, v in rows])
    t = data[:, 0]
    step = np.diff(t)
    if np.any(step <= 0):
        k = int(np.argmax(step <= 0)) + 1
        raise _err(
            path,
            f"UAV {name!r}, line {rows[k][0]}: t = {t[k]:g} s after {t[k - 1]:g} s: times must "
            "increase strictly",
        )
    p = data[:, 1:4]
    order = 2 if len(t) > 2 else 1
    v = data[:, 4:7] if "vx" in index else np.gradient(p, t, axis=0, edge_order=order)
    if "ax" in index:
        a = data[:, 7:10]
    else:
        a = hermite(t, p[None], v[None], t)[2][:, 0]
    return t, p, v, a


def load_csv_plan(path: str | Path, scenario):
    """The ``planner.api.Plan`` of a CSV file or a folder of per-UAV CSVs (module docstring)."""
    path = Path(path)
    names = scenario.names
    tracks: dict[str, tuple[np.ndarray, ...]] = {}
    if path.is_dir():
        missing = [n for n in names if not (path / f"{n}.csv").is_file()]
        if missing:
            raise _err(
                path,
                f"no {missing[0]}.csv: a folder plan needs one CSV per UAV, named "
                f"{', '.join(n + '.csv' for n in names)}",
            )
        for n in names:
            file = path / f"{n}.csv"
            header, rows = _read_csv(file)
            index = _columns(file, header, with_uav=False)
            tracks[n] = _track(file, n, _numbers(file, header, rows, index).get("", []), index)
    else:
        header, rows = _read_csv(path)
        index = _columns(path, header, with_uav=True)
        if "uav" not in index and len(names) > 1:
            raise _err(
                path,
                f"no 'uav' column: {len(names)} UAVs need a 'uav' column, or a folder "
                "with one CSV per UAV",
            )
        if not rows:
            raise _err(path, "no data rows under the header")
        groups = _numbers(path, header, rows, index)
        if "uav" not in index:
            groups = {names[0]: groups[""]}
        if set(groups) != set(names):
            raise _err(
                path,
                f"the plan's UAVs {sorted(groups)} are not the scenario's {list(names)}",
            )
        tracks = {n: _track(path, n, groups[n], index) for n in names}
    return _plan_of(path, scenario, tracks)


def _plan_of(path: Path, scenario, tracks):
    from flight.reference import hermite
    from planner.api import Plan, formed_times

    names = scenario.names
    times = [tracks[n][0] for n in names]
    same = all(t.shape == times[0].shape and np.array_equal(t, times[0]) for t in times)
    t = times[0] if same else np.unique(np.concatenate(times))
    p, v, a = (np.empty((len(names), t.size, 3)) for _ in range(3))
    for i, n in enumerate(names):
        ti, pi, vi, ai = tracks[n]
        if same:
            p[i], v[i], a[i] = pi, vi, ai
        else:  # the UAV's own cubic Hermite at the union of the times
            hp, hv, ha = hermite(ti, pi[None], vi[None], t)
            p[i], v[i], a[i] = hp[:, 0], hv[:, 0], ha[:, 0]
    _check_against(path, scenario, p)
    target = rigid_slots(scenario, p[0], v[0])
    prm = scenario.planner
    goal = np.asarray(scenario.target.position, float)
    return Plan(
        t=t,
        names=tuple(names),
        p=p,
        v=v,
        a=a,
        target=target,
        influence=np.zeros(p.shape[:2], bool),
        formed_time=formed_times(t, p, target, prm.settle_tol, prm.settle_hold),
        reached=bool(np.linalg.norm(p[0, -1] - goal) <= prm.arrive_tol),
    )


def _check_against(path: Path, scenario, p: np.ndarray) -> None:
    for i, u in enumerate(scenario.uav):
        gap = float(np.linalg.norm(p[i, 0] - np.asarray(u.start, float)))
        if gap > START_TOLERANCE:
            x, y, z = p[i, 0]
            raise _err(
                path,
                f"UAV {u.name!r} starts at ({x:g}, {y:g}, {z:g}), {gap:.3g} m from its [[uav]] "
                f"start {list(u.start)}: more than {START_TOLERANCE:g} m",
            )
    lo, hi = np.array(scenario.world.lo), np.array(scenario.world.hi)
    outside = np.any((p < lo - 1e-9) | (p > hi + 1e-9), axis=-1)
    if outside.any():
        i, k = np.argwhere(outside)[0]
        x, y, z = p[i, k]
        raise _err(
            path,
            f"UAV {scenario.uav[i].name!r} at sample {k}: ({x:g}, {y:g}, {z:g}) is outside the "
            "[world] box",
        )


def rigid_slots(scenario, p_lead: np.ndarray, v_lead: np.ndarray) -> np.ndarray:
    """(U, N, 3) m: the mission target for the leader; for wingman i the rigid Eq. 8 slot the
    harness judges against (``scoring.rigid``), from the leader's positions and velocities."""
    from scoring.rigid import frame_directions, frame_rotations, offsets_of
    from scoring.rigid import rigid_slots as slots_along

    n = p_lead.shape[0]
    goal = np.asarray(scenario.target.position, float)
    rot = frame_rotations(frame_directions(v_lead, scenario.uav[0].start, goal))
    wing = slots_along(p_lead, rot, offsets_of(scenario))
    return np.concatenate([np.broadcast_to(goal, (1, n, 3)), wing], axis=0)
