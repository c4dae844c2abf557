"""The planner's public API: ``plan(scenario, world) -> Plan``, ``Plan.save``/``Plan.load``.

``plan`` runs the built-in planner of ``[planner] method`` (Chen et al. 2014, Secs. 2-4): every UAV a
point mass (Eq. 1) under the potential fields and the Riccati additional force, the wingmen
steered to their virtual targets on the leader's virtual velocity rigid body (Eqs. 5-8);
``"paper"`` as printed, ``"uavform"`` with the remedies of ``[planner.remedies]`` (the leader
along a global guide path, the dead-zone remedy of ``planner.guide``, and the others). See
``planner.core`` for one step of the loop, ``planner.plugins`` for other planners.

A plan whose leader did not reach the target within ``t_max`` is returned (``reached`` False),
not raised: the harness flies and scores it, and its ``leader_reached`` bound fails.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contract.atomic import save_npz

from . import core

_KEYS = ("t", "names", "p", "v", "a", "target", "influence", "formed_time", "reached")


class PlanningError(RuntimeError):
    """The planner failed: a UAV left the box or went non-finite, or there is no path for the
    guide. The message names the UAV, the time and the place. (A leader that did not reach
    the target is not an error: the plan says so, ``Plan.reached``.)"""


@dataclass(frozen=True)
class Plan:
    """Planned trajectories of U UAVs, sampled uniformly at ``dt``. World ENU, SI units.

    ``target`` holds the point each UAV was steered to at each step, as ``plan.npz`` defines it: the
    mission target T for the leader; for wingman i its virtual target T*_i(k) (moved out of
    obstacles and into the box where it fell outside, the paper's Remark 1). The leader's own
    moving reference on the global guide path (the dead-zone remedy, ``planner.guide``), which
    ends at T, is kept apart in ``guide``.
    """

    t: np.ndarray  # (N,) s, uniform at dt, from 0
    names: tuple[str, ...]  # (U,) leader first
    p: np.ndarray  # (U, N, 3) m
    v: np.ndarray  # (U, N, 3) m/s
    a: np.ndarray  # (U, N, 3) m/s^2, applied from step k to k + 1 (Eq. 1)
    target: np.ndarray  # (U, N, 3) m, the point each UAV was steered to
    influence: np.ndarray  # (U, N) bool, inside an obstacle's or another UAV's repulsion range,
    # or (wingmen) its virtual target moved out of an obstacle (Remark 1)
    formed_time: np.ndarray  # (U,) s, wingman first in its slot to stay (0 leader; NaN never)
    reached: bool  # the leader reached the mission target
    guide: np.ndarray | None = None  # (N, 3) m, the leader's reference point on the guide path
    digest: str | None = None  # the planning inputs it was made for (contract.digest)
    # which planner made it: {"planner": built-in name or "module:function", "version": its
    # package's version, "method", "remedies": {switch: bool}} (``planner.plugins.provenance``)
    provenance: dict | None = None

    def save(self, path: str | Path) -> None:
        """Write ``plan.npz`` (atomic) with exactly the keys of the fields."""
        save_npz(
            path,
            t=self.t,
            names=np.array(self.names, dtype=str),
            p=self.p,
            v=self.v,
            a=self.a,
            target=self.target,
            influence=self.influence,
            formed_time=self.formed_time,
            reached=np.array(self.reached),
            **({} if self.guide is None else {"guide": self.guide}),
            **({} if self.digest is None else {"digest": np.array(self.digest)}),
            **(
                {}
                if self.provenance is None
                else {"provenance": np.array(json.dumps(self.provenance, sort_keys=True))}
            ),
        )

    @classmethod
    def load(cls, path: str | Path) -> Plan:
        """Read a ``plan.npz`` written by ``save``."""
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in _KEYS if k not in data.files]
            if missing:
                raise ValueError(f"{path}: not a plan file, missing {', '.join(missing)}")
            return cls(
                t=data["t"],
                names=tuple(str(n) for n in data["names"]),
                p=data["p"],
                v=data["v"],
                a=data["a"],
                target=data["target"],
                influence=data["influence"].astype(bool),
                formed_time=data["formed_time"],
                reached=bool(data["reached"]),
                guide=data["guide"] if "guide" in data.files else None,
                digest=str(data["digest"]) if "digest" in data.files else None,
                provenance=(
                    json.loads(str(data["provenance"])) if "provenance" in data.files else None
                ),
            )

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0


def plan(scenario, world, *, progress=None) -> Plan:
    """Plan the scenario's mission on ``world`` (the ``terrain.world.World`` of
    ``terrain.scenario_world.build_scenario_world(scenario)``). Returns the ``Plan``; raises
    ``PlanningError``.

    progress: optional callable(fraction in [0, 1]), called at most about 200 times.
    """
    names = scenario.names
    try:
        trace = core.run(scenario, world, progress=progress)
    except core.LoopError as err:
        raise PlanningError(_message_at(names[err.uav], err.time, err.where, str(err))) from None
    except core.NoPathError as err:
        raise PlanningError(f"{names[0]}: no collision-free path to the target ({err})") from None
    lo, hi = np.array(scenario.world.lo), np.array(scenario.world.hi)
    outside = np.any((trace.p < lo - 1e-9) | (trace.p > hi + 1e-9), axis=-1)
    if outside.any():
        i, k = np.argwhere(outside)[0]
        raise PlanningError(_message_at(names[i], trace.t[k], trace.p[i, k], "left the world box"))
    target = np.array(trace.target, dtype=float)
    guide = None if trace.guide is None else target[0].copy()
    target[0] = np.asarray(scenario.target.position, dtype=float)  # plan.npz: T for the leader
    return Plan(
        t=trace.t,
        names=tuple(names),
        p=trace.p,
        v=trace.v,
        a=trace.a,
        target=target,
        guide=guide,
        influence=trace.influence,
        formed_time=formed_times(
            trace.t,
            trace.p,
            trace.target,
            scenario.planner.at_scale(scenario.limits).settle_tol,
            scenario.planner.settle_hold,
        ),
        reached=trace.reached,
        provenance=builtin_provenance(scenario.planner),
    )


def builtin_provenance(params) -> dict:
    """The provenance of a built-in plan: its method and the remedies in force."""
    from dataclasses import asdict

    return {
        "planner": params.method,
        "target": "planner.api:plan",
        "version": _version(),
        "method": params.method,
        "remedies": asdict(params.active),
    }


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("uavform")
    except PackageNotFoundError:
        return "unknown"


def unreached_message(plan: Plan, scenario) -> str | None:
    """Where the leader stopped short of the target, or None if it reached it."""
    if plan.reached:
        return None
    return _message_at(
        plan.names[0],
        float(plan.t[-1]),
        plan.p[0, -1],
        f"did not reach the target {tuple(scenario.target.position)} within "
        f"t_max = {scenario.planner.t_max:g} s",
    )


def formed_times(
    t: np.ndarray, p: np.ndarray, target: np.ndarray, tol: float, hold: float
) -> np.ndarray:
    """(U,) s: the first time from which wingman i stays within ``tol`` of its target for
    ``hold`` seconds (or to the end); 0 for the leader; NaN if never.

    t (N,), p and target (U, N, 3).
    """
    err = np.linalg.norm(p - target, axis=-1)
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    span = max(1, math.ceil(hold / dt))
    out = np.full(p.shape[0], np.nan)
    out[0] = 0.0
    for i in range(1, p.shape[0]):
        bad = np.concatenate([(err[i] > tol).astype(np.int64), [1]])
        # steps until the next bad step, from each k
        nxt = np.minimum.accumulate(np.where(bad == 1, np.arange(len(bad)), len(bad))[::-1])[::-1]
        run = nxt[:-1] - np.arange(len(t))
        ok = (run >= span) | (nxt[:-1] == len(t))
        ok &= err[i] <= tol
        if ok.any():
            out[i] = float(t[int(np.argmax(ok))])
    return out


def _message_at(name: str, time: float, p: np.ndarray, what: str) -> str:
    return f"{name} at t = {time:.1f} s, ({p[0]:.1f}, {p[1]:.1f}, {p[2]:.1f}): {what}"
