"""Planners as plug-ins: anything that takes a validated scenario and its world and returns a
``Plan``.

A planner is a callable ``planner(scenario, world) -> planner.api.Plan`` (``world`` the
``terrain.world.World`` of ``terrain.build_scenario_world(scenario)``; it may also accept a keyword
``progress``, a callable(fraction in [0, 1])). It is named, on the command line
(``--planner NAME``) and here, by one of:

- a built-in: ``paper`` (the method as printed) or ``uavform`` (with the remedies of
  ``[planner.remedies]``); naming one sets the scenario's ``[planner] method``;
- an entry point of the group ``uavform.planners`` (a package declares, in its
  ``pyproject.toml``: ``[project.entry-points."uavform.planners"] mine = "pkg.mod:plan"``);
- ``module:function`` (an importable module), or ``path/to/file.py:function``.

``plan_with`` runs it, checks what it returned (a ``Plan`` of the scenario's UAVs, uniform in
time, finite, inside the box) and records its provenance in the plan: the built-in's name and
remedy set, or the plug-in's ``module:function`` and its package's version.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points

import numpy as np

from contract.plugins import PluginKind, find_plugin, package_version

from . import api
from .api import Plan, PlanningError

GROUP = "uavform.planners"
BUILTINS = ("paper", "uavform")


@dataclass(frozen=True)
class Planner:
    """A planner found by name (``load_planner``)."""

    name: str  # as given: a built-in, an entry point's name, or "module:function"
    function: Callable  # (scenario, world[, progress]) -> Plan
    target: str  # "module:function" it resolves to ("planner.api:plan" for the built-ins)
    version: str  # its package's version ("unknown" where there is none)
    method: str | None = None  # the built-in's [planner] method; None for a plug-in


class PlannerNotFound(LookupError):
    """No planner of that name: the message says which names were tried."""


_KIND = PluginKind("planner", GROUP, BUILTINS, "function", "function", callable, PlannerNotFound)


def load_planner(name: str) -> Planner:
    """The planner called ``name`` (a built-in, an entry point of ``uavform.planners``, or
    ``module:function`` / ``file.py:function``, ``contract.plugins``). Raises
    ``PlannerNotFound``."""
    if name in BUILTINS:
        return Planner(name, _builtin, "planner.api:plan", package_version("planner"), name)
    found = find_plugin(name, _KIND, entry_points)  # entry_points looked up now (tests patch it)
    return Planner(name, found.obj, found.target, found.version)


def _builtin(scenario, world, *, progress=None) -> Plan:
    return api.plan(scenario, world, progress=progress)  # looked up now (tests patch it)


def with_planner(scenario, planner: Planner):
    """The scenario as the planner runs it: a built-in's ``[planner] method`` set."""
    if planner.method is None or scenario.planner.method == planner.method:
        return scenario
    return scenario.replace(planner=dataclasses.replace(scenario.planner, method=planner.method))


def plan_with(planner: Planner, scenario, world, *, progress=None) -> Plan:
    """Run ``planner`` on ``scenario`` (already ``with_planner``'s) over ``world`` (required:
    ``terrain.build_scenario_world(scenario)``, built once by the caller) and check its plan.

    Raises ``PlanningError`` naming the planner when it fails or returns something that is
    not a plan of this scenario.
    """
    kwargs = {}
    if progress is not None and "progress" in _parameters(planner.function):
        kwargs["progress"] = progress
    try:
        result = planner.function(scenario, world, **kwargs)
    except PlanningError:
        raise
    except Exception as err:
        raise PlanningError(f"planner {planner.name}: {type(err).__name__}: {err}") from err
    check_plan(result, scenario, planner.name)
    recorded = provenance(planner, scenario)
    if planner.method is None and result.provenance:  # a plug-in's own account of its run
        recorded["reported"] = _as_json(result.provenance)
    return dataclasses.replace(result, provenance=recorded)


def _as_json(value):
    """``value`` as ``plan.npz`` can write it: JSON, anything else in words (``str``)."""
    try:
        return json.loads(json.dumps(value, default=str, allow_nan=True))
    except (TypeError, ValueError):
        return str(value)


def _parameters(func) -> set[str]:
    try:
        return set(inspect.signature(func).parameters)
    except (TypeError, ValueError):
        return set()


def provenance(planner: Planner, scenario) -> dict:
    """What ``plan.npz`` records of the planner that made it: its name, target and version as
    the harness found them (whatever the plan says), a built-in's method and remedies; for a
    plug-in, what its plan said of itself is kept beside, under ``reported`` (``plan_with``),
    for reading: no score reads it."""
    if planner.method is not None:
        return {
            "planner": planner.name,
            "target": planner.target,
            "version": planner.version,
            "method": scenario.planner.method,
            "remedies": dataclasses.asdict(scenario.planner.active),
        }
    return {
        "planner": planner.name,
        "target": planner.target,
        "version": planner.version,
        "method": None,
        "remedies": None,
    }


def check_plan(result, scenario, name: str) -> None:
    """Raise ``PlanningError`` unless ``result`` is a ``Plan`` of the scenario's UAVs: (U, N, 3)
    arrays, t uniform from 0, finite, inside the world box."""
    if not isinstance(result, Plan):
        raise PlanningError(f"planner {name}: returned {type(result).__name__}, not a Plan")
    n_uav, t = len(scenario.uav), np.asarray(result.t, float)
    if tuple(result.names) != scenario.names:
        raise PlanningError(
            f"planner {name}: its UAVs {list(result.names)} are not {list(scenario.names)}"
        )
    if t.ndim != 1 or len(t) < 2 or t[0] != 0.0 or np.ptp(np.diff(t)) > 1e-6 * np.diff(t).max():
        raise PlanningError(f"planner {name}: t must be uniform from 0 with at least 2 samples")
    for key in ("p", "v", "a", "target"):
        arr = np.asarray(getattr(result, key))
        if arr.shape != (n_uav, len(t), 3):
            raise PlanningError(
                f"planner {name}: {key} has shape {arr.shape}, not {(n_uav, len(t), 3)}"
            )
        if not np.all(np.isfinite(arr)):
            raise PlanningError(f"planner {name}: {key} is not finite")
    lo, hi = np.array(scenario.world.lo), np.array(scenario.world.hi)
    outside = np.any((result.p < lo - 1e-9) | (result.p > hi + 1e-9), axis=-1)
    if outside.any():
        i, k = np.argwhere(outside)[0]
        raise PlanningError(
            f"planner {name}: {scenario.names[i]} leaves the world box at t = {t[k]:.1f} s"
        )


def make_plan(scenario, t, p, *, target=None, reached=None) -> Plan:
    """A ``Plan`` from positions alone, for users' planners: p (U, N, 3) m at the uniform
    times t (N,) s from 0. v and a are finite differences of p (a[k] carries v[k] to v[k+1],
    Eq. 1); ``target`` (U, N, 3) defaults to the mission target for the leader and the
    wingman's own position for a wingman (the harness scores formation to its own rigid slots
    anyway); ``reached`` defaults to the leader ending within ``[planner] arrive_tol`` of T.
    """
    t = np.asarray(t, float)
    p = np.asarray(p, float)
    v = np.gradient(p, t, axis=1) if len(t) > 1 else np.zeros_like(p)
    a = np.zeros_like(p)
    a[:, :-1] = np.diff(v, axis=1) / np.diff(t)[None, :, None]
    goal = np.asarray(scenario.target.position, float)
    if target is None:
        target = p.copy()
        target[0] = goal
    if reached is None:
        reached = bool(np.linalg.norm(p[0, -1] - goal) <= scenario.planner.arrive_tol)
    n_uav = p.shape[0]
    return Plan(
        t=t,
        names=tuple(scenario.names),
        p=p,
        v=v,
        a=a,
        target=np.asarray(target, float),
        influence=np.zeros((n_uav, len(t)), bool),
        formed_time=np.concatenate([[0.0], np.full(n_uav - 1, np.nan)]),
        reached=reached,
    )
