"""What the figures plot, read from a run's arrays with the definitions of ``scoring``.

A plan or a flight is a result object or a mapping (an ``np.load`` of plan.npz, a dict):
``field_of`` reads either. The renders and the video read runs through it too.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from contract.setup import Setup
from scoring.results import Scores
from scoring.rigid import judge_plan

__all__ = [
    "FormationSeries",
    "bound_limit",
    "field_of",
    "flying_state_series",
    "formation_error_series",
    "tracking_error_series",
]


def field_of(obj: Any, name: str, default: Any = None) -> Any:
    """A field of a result object or a mapping (an ``np.load`` of plan.npz, a dict)."""
    if obj is None:
        return default
    if isinstance(obj, Mapping) or hasattr(obj, "files"):
        return obj[name] if name in obj else default
    return getattr(obj, name, default)


@dataclass(frozen=True)
class FormationSeries:
    """The formation error of the wingmen (W = U-1 rows), as ``scoring`` scores it.

    With a setup (the scenario and its world): ``error`` is the distance to the scorer's rigid
    Eq. 8 slot (``scoring.rigid``; ``slots`` holds them), ``before_formed`` the samples before the end of the forming hold,
    ``excused`` the geometric exclusions by reason, and ``steering`` the planner's own
    diagnostic |p_i - plan.target_i| (None where the plan has no ``target``). Without one (a plan
    alone, nothing to rebuild the slots from): ``error`` is that steering error, nothing is
    excused and ``rigid`` is False, so no caller can mistake one for the other.
    """

    t: np.ndarray  # (N,) s, plan time
    names: tuple[str, ...]  # the wingmen
    error: np.ndarray  # (W, N) m, see above
    before_formed: np.ndarray  # (W, N) bool, before the end of the forming hold
    excused: dict[str, np.ndarray]  # reason -> (W, N) bool
    scored: np.ndarray  # (W, N) bool, what the bound applies to
    steering: np.ndarray | None  # (W, N) m, |plan.p[i] - plan.target[i]| (diagnostic)
    rigid: bool  # error is the distance to the rigid slot
    slots: np.ndarray | None = None  # (W, N, 3) m, the rigid Eq. 8 slots (None: not rebuilt)

    @property
    def any_excused(self) -> np.ndarray:
        if not self.excused:
            return np.zeros_like(self.scored)
        return np.any(np.stack(list(self.excused.values())), axis=0)


def formation_error_series(plan: Any, setup: Setup | None = None) -> FormationSeries:
    """The wingmen's formation error over plan time, with the masks of what is not scored;
    ``setup`` (``contract.setup.Setup``) gives the scenario and the world to judge on."""
    t = np.asarray(field_of(plan, "t"), float)
    p = np.asarray(field_of(plan, "p"), float)
    if p.ndim != 3 or p.shape[1] != t.shape[0]:
        raise ValueError(f"plan.p {p.shape} must be (U, N={t.shape[0]}, 3)")
    names = tuple(
        str(n) for n in np.asarray(field_of(plan, "names", [f"uav{i}" for i in range(len(p))]))
    )
    target = field_of(plan, "target")
    steering = None
    if target is not None:
        target = np.asarray(target, float)
        if target.shape != p.shape:
            raise ValueError(f"plan.p {p.shape} and plan.target {target.shape} must match")
        steering = np.linalg.norm(p - target, axis=-1)[1:]
    if not isinstance(setup, Setup):
        if steering is None:
            raise ValueError("a plan without `target` needs its scenario to draw the formation")
        none = np.zeros(steering.shape, bool)
        return FormationSeries(t, names[1:], steering, none, {}, ~none, steering, False)
    j = judge_plan(setup.scenario, setup.world, _Arrays(t, p))
    before = ~j.after_hold
    return FormationSeries(
        t, names[1:], j.distance, before, j.excused, j.scored, steering, True, j.slots
    )


@dataclass(frozen=True)
class _Arrays:
    t: np.ndarray
    p: np.ndarray


def tracking_error_series(flight: Any) -> tuple[np.ndarray, np.ndarray]:
    """(M,) s and (U, M) m: |flight.p - flight.ref_p|, NaN after a UAV's crash."""
    t = np.asarray(field_of(flight, "t"), float)
    err = np.linalg.norm(
        np.asarray(field_of(flight, "p"), float) - np.asarray(field_of(flight, "ref_p"), float),
        axis=-1,
    )
    crash = field_of(flight, "crash_time")
    if crash is not None:
        crash = np.asarray(crash, float)
        err = np.where(t[None, :] > np.where(np.isnan(crash), np.inf, crash)[:, None], np.nan, err)
    return t, err


def flying_state_series(source: Any) -> dict[str, np.ndarray]:
    """Speeds and accelerations of a plan or a flight: keys t (T,), vh, vz, ah, az (U, T).

    vh = |v_xy|, vz = v_z (m/s); ah = |a_xy|, az = a_z (m/s², kinematic: no gravity). A plan
    carries ``a``; a flight's acceleration is the time derivative of its logged velocity.
    """
    t = np.asarray(field_of(source, "t"), float)
    v = np.asarray(field_of(source, "v"), float)
    a = field_of(source, "a")
    a = np.gradient(v, t, axis=1) if a is None else np.asarray(a, float)
    return {
        "t": t,
        "vh": np.linalg.norm(v[..., :2], axis=-1),
        "vz": v[..., 2],
        "ah": np.linalg.norm(a[..., :2], axis=-1),
        "az": a[..., 2],
    }


def bound_limit(scores: Scores | None, name: str, fallback: float | None = None) -> float | None:
    """The ``limit`` of the bounds row that judges ``name`` in ``scores``, else ``fallback``."""
    row = None if scores is None else scores.bound(name)
    return fallback if row is None or row.limit is None else float(row.limit)
