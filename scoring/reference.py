"""The plan judged as it is flown: the limits of its curve and the consistency of its arrays.

The flight follows the cubic Hermite of the plan's saved p and v (``contract.hermite``), not
its saved ``a``; so the plan's speeds and accelerations are scored on that curve:

- ``reference_kinematics``: the largest horizontal and vertical speed and acceleration of the
  curve, sampled at the control rate (``[flight] control_dt``, from t_0 to t_N-1, the end
  included) and at every knot from both sides. The speed at a knot is the saved v (the curve's
  velocity is continuous); the acceleration is linear on each interval, so its extremes (of
  |a_xy| and |a_z|, both convex along a line) are the one-sided values at the two ends of an
  interval, all of which are taken: the acceleration maxima are exact, the speed maxima those
  of the control-rate samples and the knots. The samples are taken a chunk at a time (memory
  bounded by ``CHUNK_VALUES``, whatever the mission's length).
- ``plan_consistency``: how far the saved arrays are from one curve. ``velocity``: the largest
  |(p_k+1 - p_k) / h - (v_k + v_k+1) / 2| (0 for a plan integrated with a constant acceleration
  per step, as the shipped planner's Eq. 1 is); ``acceleration``: the largest distance
  |a_k - A_k|, A_k the nearer of the curve's two one-sided accelerations at knot k (0 whether
  a_k is the step's acceleration from knot k on, as the shipped planner saves it, or the one
  that reached knot k; the first and last knots have one side). Not the distance from the range
  the two span: an acceleration that jumps from 0 to 16 m/s^2 at a knot would then pass a saved
  a clipped to 10. Tolerances: ``VELOCITY_TOLERANCE`` of ``[limits] v_horizontal`` and
  ``ACCELERATION_TOLERANCE`` of ``[limits] a_horizontal``.

Non-finite values never raise: a NaN anywhere in what a number reads makes that number NaN
(``to_json`` writes None) and the plan inconsistent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from contract.hermite import hermite_many, intervals

__all__ = [
    "ACCELERATION_TOLERANCE",
    "CHUNK_VALUES",
    "VELOCITY_TOLERANCE",
    "Kinematics",
    "PlanConsistency",
    "acceleration_error",
    "curve_chunks",
    "curve_intervals",
    "curve_velocity",
    "plan_consistency",
    "reference_kinematics",
    "sample_times",
    "velocity_error",
]

# Share of [limits] v_horizontal / a_horizontal a plan's arrays may stray from one curve. The
# shipped planner's plans of the shipped scenarios stray by at most 2e-12 and 3e-9 of them, a
# smooth path sampled every 1 s by 0.6 % and 0.4 % (docs/scoring.md, "The reference's limits,
# consistency, smoothness and energy"): 5 % leaves honest plans a tenfold margin and fails a
# saved a that hides a limit's violation (16 m/s^2 clipped to 10: 60 % of a_horizontal).
VELOCITY_TOLERANCE = 0.05
ACCELERATION_TOLERANCE = 0.05
CHUNK_VALUES = 1 << 21  # floats of one chunk of curve samples (3 x K x U x 3): 16 MiB


@dataclass(frozen=True)
class Kinematics:
    """The plan's largest speeds and accelerations (m/s, m/s^2)."""

    v_horizontal_max: float
    v_vertical_max: float
    a_horizontal_max: float
    a_vertical_max: float


@dataclass(frozen=True)
class PlanConsistency:
    """How far a plan's saved p, v and a are from one cubic Hermite curve."""

    velocity: float  # m/s, max |(p_k+1 - p_k) / h - (v_k + v_k+1) / 2|
    acceleration: float  # m/s^2, max |a_k - the nearer one-sided acceleration at knot k|
    velocity_tolerance: float  # m/s, VELOCITY_TOLERANCE * [limits] v_horizontal
    acceleration_tolerance: float  # m/s^2, ACCELERATION_TOLERANCE * [limits] a_horizontal
    consistent: bool  # both within their tolerance (False for NaN)

    def to_json(self) -> dict[str, Any]:
        """``{"plan_consistency_error": {...}}``, a non-finite number as None."""
        return {
            "plan_consistency_error": {
                "velocity": _finite_or_none(self.velocity),
                "acceleration": _finite_or_none(self.acceleration),
                "velocity_tolerance": self.velocity_tolerance,
                "acceleration_tolerance": self.acceleration_tolerance,
                "consistent": self.consistent,
            }
        }

    @classmethod
    def from_json(cls, data: dict[str, Any] | None) -> PlanConsistency | None:
        """The ``plan_consistency_error`` block read back (None: not in the file); None
        numbers (not finite when written) read as NaN."""
        if data is None:
            return None
        nan = float("nan")
        return cls(
            velocity=nan if data["velocity"] is None else data["velocity"],
            acceleration=nan if data["acceleration"] is None else data["acceleration"],
            velocity_tolerance=data["velocity_tolerance"],
            acceleration_tolerance=data["acceleration_tolerance"],
            consistent=bool(data["consistent"]),
        )


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _arrays(plan) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The plan's t (N,), p, v, a (U, N, 3) as contiguous floats; ValueError if N < 2."""
    t = np.ascontiguousarray(plan.t, float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"plan.t must be (N,) with N >= 2, got shape {t.shape}")
    p, v, a = (np.ascontiguousarray(getattr(plan, k), float) for k in ("p", "v", "a"))
    return t, p, v, a


def curve_intervals(t: np.ndarray, p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, U, N - 1, 3): on each interval of the curve, its acceleration at the start and at
    the end (one-sided) and its jerk (m/s^2, m/s^2, m/s^3; ``contract.hermite.intervals``)."""
    out = np.zeros((3, p.shape[0], t.size - 1, 3))
    intervals(t, p, v, out)
    return out


def sample_times(t0: float, t1: float, dt: float) -> np.ndarray:
    """t0, t0 + dt, ... up to t1, and t1 itself (the control ticks of [t0, t1], s); empty if
    the span is not finite."""
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 >= t0):
        return np.zeros(0)
    n = math.floor((t1 - t0) / dt + 1e-9)
    times = t0 + dt * np.arange(n + 1)
    return times if t1 - times[-1] <= 1e-9 * max(1.0, abs(t1)) else np.append(times, t1)


def _peaks(x: np.ndarray) -> np.ndarray:
    """[max |x_xy|, max |x_z|] over all but the last axis (NaN if any is NaN)."""
    flat = x.reshape(-1, 3)
    if not flat.shape[0]:
        return np.zeros(2)
    return np.array([np.max(np.hypot(flat[:, 0], flat[:, 1])), np.max(np.abs(flat[:, 2]))])


def reference_kinematics(scenario, plan) -> Kinematics:
    """The largest speeds and accelerations of the curve the flight follows (module doc)."""
    t, p, v, _ = _arrays(plan)
    with np.errstate(invalid="ignore", over="ignore"):
        speed = _peaks(v)  # at the knots
        accel = _peaks(curve_intervals(t, p, v)[:2])  # both ends of every interval
        times = sample_times(float(t[0]), float(t[-1]), scenario.flight.control_dt)
        for _, view in curve_chunks(t, p, v, times):
            speed = np.maximum(speed, _peaks(view[1]))
            accel = np.maximum(accel, _peaks(view[2]))
        if not np.all(np.isfinite(t)):
            speed, accel = np.full(2, np.nan), np.full(2, np.nan)
    return Kinematics(
        v_horizontal_max=float(speed[0]),
        v_vertical_max=float(speed[1]),
        a_horizontal_max=float(accel[0]),
        a_vertical_max=float(accel[1]),
    )


def curve_chunks(t: np.ndarray, p: np.ndarray, v: np.ndarray, times: np.ndarray):
    """(k0, view) for successive chunks of the times (K,): view (3, k, U, 3) the curve's
    position, velocity and acceleration at times[k0 : k0 + k], at most ``CHUNK_VALUES``
    numbers at once (one buffer, overwritten by the next chunk)."""
    step = max(1, CHUNK_VALUES // (9 * p.shape[0]))
    buf = np.zeros((3, min(step, times.size), p.shape[0], 3))
    for k0 in range(0, times.size, step):
        chunk = np.ascontiguousarray(times[k0 : k0 + step])
        view = buf[:, : chunk.size]
        hermite_many(t, p, v, chunk, view)
        yield k0, view


def curve_velocity(t: np.ndarray, p: np.ndarray, v: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(U, K, 3) m/s, the curve's velocity at the times (K,), sampled a chunk at a time."""
    out = np.zeros((p.shape[0], times.size, 3))
    for k0, view in curve_chunks(t, p, v, times):
        out[:, k0 : k0 + view.shape[1]] = np.moveaxis(view[1], 0, 1)
    return out


def velocity_error(t: np.ndarray, p: np.ndarray, v: np.ndarray) -> float:
    """m/s, max over UAVs and intervals of |(p_k+1 - p_k) / h - (v_k + v_k+1) / 2|."""
    h = np.diff(t)[None, :, None]
    gap = (p[:, 1:] - p[:, :-1]) / h - 0.5 * (v[:, 1:] + v[:, :-1])
    return float(np.max(np.linalg.norm(gap, axis=-1)))


def acceleration_error(ends: np.ndarray, a: np.ndarray) -> float:
    """m/s^2, max over UAVs and knots of |a_k - A_k|, A_k the nearer of the curve's two
    one-sided accelerations at knot k (ends: ``curve_intervals``' first two)."""
    start, end = ends[0], ends[1]  # (U, N - 1, 3): right-hand limit at k, left-hand at k + 1
    after = np.concatenate([start, end[:, -1:]], axis=1)  # (U, N, 3), the last knot one-sided
    before = np.concatenate([start[:, :1], end], axis=1)  # ... the first knot one-sided
    off = np.minimum(np.linalg.norm(a - after, axis=-1), np.linalg.norm(a - before, axis=-1))
    return float(np.max(off))


def plan_consistency(scenario, plan) -> PlanConsistency:
    """How far the plan's saved p, v, a are from one curve (module doc)."""
    t, p, v, a = _arrays(plan)
    lim = scenario.limits
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        dv = velocity_error(t, p, v)
        da = acceleration_error(curve_intervals(t, p, v)[:2], a)
    tol_v, tol_a = VELOCITY_TOLERANCE * lim.v_horizontal, ACCELERATION_TOLERANCE * lim.a_horizontal
    return PlanConsistency(
        velocity=dv,
        acceleration=da,
        velocity_tolerance=tol_v,
        acceleration_tolerance=tol_a,
        consistent=bool(dv <= tol_v and da <= tol_a),
    )
