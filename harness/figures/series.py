"""What the figures plot, read from a run's arrays with the definitions of ``harness.metrics``.

A plan or a flight is a result object or a mapping (an ``np.load`` of plan.npz, a dict):
``field_of`` reads either. The renders and the video read runs through it too.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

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
    """The formation error of the wingmen (U-1 rows), as scored in ``harness.metrics``."""

    t: np.ndarray  # (N,) s, plan time
    names: tuple[str, ...]  # the wingmen
    error: np.ndarray  # (W, N) m, |plan.p[i] - plan.target[i]|
    before_formed: np.ndarray  # (W, N) bool, t < formed_time (all True if it never formed)
    influence: np.ndarray  # (W, N) bool, inside an obstacle's or a UAV's repulsion range
    scored: np.ndarray  # (W, N) bool, neither of the above: what the bound applies to


def formation_error_series(plan: Any) -> FormationSeries:
    """|p_i - T*_i| of each wingman over plan time, with the masks of what is not scored.

    A wingman whose ``formed_time`` is NaN never formed: every step counts as before forming
    for the shading (``harness.metrics`` then scores it from its start, so ``scored`` is
    ``~influence`` there). Missing ``influence`` / ``formed_time`` mean none / from the start.
    """
    t = np.asarray(field_of(plan, "t"), float)
    p = np.asarray(field_of(plan, "p"), float)
    target = np.asarray(field_of(plan, "target"), float)
    if p.shape != target.shape or p.ndim != 3 or p.shape[1] != t.shape[0]:
        raise ValueError(
            f"plan.p {p.shape} and plan.target {target.shape} must be (U, N={t.shape[0]}, 3)"
        )
    names = tuple(
        str(n) for n in np.asarray(field_of(plan, "names", [f"uav{i}" for i in range(len(p))]))
    )
    err = np.linalg.norm(p - target, axis=-1)[1:]
    influence = field_of(plan, "influence")
    influence = np.zeros(p.shape[:2], bool) if influence is None else np.asarray(influence, bool)
    formed = field_of(plan, "formed_time")
    formed = np.full(len(p), -np.inf) if formed is None else np.asarray(formed, float)
    before = t[None, :] < np.where(np.isnan(formed), np.inf, formed)[:, None]
    scored_from = np.where(np.isnan(formed), -np.inf, formed)
    scored = (t[None, :] >= scored_from[:, None]) & ~influence
    return FormationSeries(t, names[1:], err, before[1:], influence[1:], scored[1:])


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


def bound_limit(metrics: Mapping | None, name: str, fallback: float | None = None) -> float | None:
    """The ``limit`` of the row ``name`` of ``metrics["bounds"]``, else ``fallback``."""
    for row in (metrics or {}).get("bounds", []) or []:
        if row.get("name") == name and row.get("limit") is not None:
            return float(row["limit"])
    return fallback
