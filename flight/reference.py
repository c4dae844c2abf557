"""The reference fed to the controller: the plan, interpolated smoothly in time.

Cubic Hermite interpolation on each interval of the plan's samples, from the positions and the
velocities at both ends: the interpolated position passes through every sample with the
sample's velocity, and the reference velocity is exactly the derivative of the reference
position (the two agree, which a separate linear interpolation of p and v would not).
The reference acceleration is the second derivative of the same cubic (piecewise linear in
time, continuous inside an interval, it may jump at a sample). Outside the plan's time span the
reference holds the end point at rest.

Also here: the yaw reference (``heading``) and ``SimplePlan``/``straight_plan``, a smooth
synthetic plan with the planner's attributes, for tests and benchmarks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SimplePlan", "check_plan", "heading", "hermite", "straight_plan"]


def check_plan(plan) -> None:
    """Raise ValueError unless ``plan`` has t (N,) increasing, and p, v, a (U, N, 3)."""
    t = np.asarray(plan.t, float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"plan.t must be (N,) with N >= 2, got shape {t.shape}")
    if not np.all(np.diff(t) > 0):
        raise ValueError("plan.t must be strictly increasing")
    u = len(plan.names)
    for key in ("p", "v", "a"):
        arr = np.asarray(getattr(plan, key))
        if arr.shape != (u, t.size, 3):
            raise ValueError(f"plan.{key} must be (U, N, 3) = ({u}, {t.size}, 3), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"plan.{key} holds non-finite values")


def hermite(
    t_plan: np.ndarray, p: np.ndarray, v: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration of the cubic Hermite through (p, v) at times t
    (``contract.hermite``, the curve the flight follows and the scores judge).

    t_plan: (N,) s increasing; p, v: (U, N, 3) m, m/s; t: (K,) s.
    Returns three (K, U, 3) arrays (time first: one slice per controller tick).
    """
    from contract.hermite import hermite_many

    t_plan = np.ascontiguousarray(t_plan, float)
    p, v = np.ascontiguousarray(p, float), np.ascontiguousarray(v, float)
    t = np.ascontiguousarray(np.atleast_1d(np.asarray(t, float)))
    out = np.zeros((3, t.size, p.shape[0], 3))
    hermite_many(t_plan, p, v, t, out)
    return out[0], out[1], out[2]


def heading(
    v: np.ndarray, a: np.ndarray, *, last: np.ndarray, min_speed: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Yaw along the horizontal reference velocity, held where it is slower than min_speed.

    v, a: (K, U, 3) reference velocity and acceleration; last: (U,) rad, the yaw before the
    first of these ticks (for the hold and for unwrapping).
    Returns yaw (K, U) rad, continuous (unwrapped from ``last``), and its rate (K, U) rad/s
    psi' = (vx ay - vy ax) / (vx^2 + vy^2) (zero where held).
    """
    vx, vy = v[..., 0], v[..., 1]
    speed2 = vx * vx + vy * vy
    moving = speed2 > min_speed**2
    raw = np.arctan2(vy, vx)
    k = np.arange(v.shape[0])[:, None]
    # Index of the latest moving tick at or before each tick (-1: none yet: hold ``last``).
    idx = np.maximum.accumulate(np.where(moving, k, -1), axis=0)
    held = np.where(idx >= 0, np.take_along_axis(raw, np.maximum(idx, 0), axis=0), last)
    yaw = np.unwrap(np.concatenate([last[None], held]), axis=0)[1:]
    rate = np.where(moving, (vx * a[..., 1] - vy * a[..., 0]) / np.maximum(speed2, 1e-12), 0.0)
    return yaw, rate


@dataclass(frozen=True, eq=False)
class SimplePlan:
    """A plan with the planner's attributes (see ``planner.api.Plan``), for tests and benches."""

    t: np.ndarray  # (N,) s
    names: tuple[str, ...]  # (U,)
    p: np.ndarray  # (U, N, 3) m, world ENU
    v: np.ndarray  # (U, N, 3) m/s
    a: np.ndarray  # (U, N, 3) m/s^2


def straight_plan(
    names,
    starts: np.ndarray,
    ends: np.ndarray,
    *,
    duration: float,
    ramp: float = 60.0,
    dt: float = 0.1,
) -> SimplePlan:
    """Each UAV along the straight line from its start to its end, at rest at both ends.

    The speed along the line rises as a raised cosine over ``ramp`` s, cruises, and falls the
    same way (velocity C1, acceleration continuous, peak acceleration pi V / (2 ramp)).
    starts, ends: (U, 3) m. Sampled every dt s over [0, duration].
    """
    starts, ends = np.asarray(starts, float), np.asarray(ends, float)
    if not 0 < 2 * ramp <= duration:
        raise ValueError(f"need 0 < 2 ramp <= duration, got ramp {ramp}, duration {duration}")
    n = round(duration / dt) + 1
    t = np.linspace(0.0, duration, n)
    # Normalised speed profile sigma'(t) with integral 1 over [0, duration].
    cruise = 1.0 / (duration - ramp)
    up = np.clip(t / ramp, 0, 1)
    down = np.clip((duration - t) / ramp, 0, 1)
    shape = 0.5 * (1 - np.cos(np.pi * np.minimum(up, down)))
    rate = cruise * shape

    # Integral of the raised cosine ramp: (x - sin(pi x)/pi) * ramp / 2.
    def ramp_int(x):
        return 0.5 * ramp * (x - np.sin(np.pi * x) / np.pi)

    dist = np.where(t <= ramp, ramp_int(up), ramp_int(1.0) + np.clip(t - ramp, 0, None))
    tail = t > duration - ramp
    dist = np.where(tail, (duration - ramp) - ramp_int(down), dist)
    sigma = cruise * dist
    slope = np.where(up < down, np.pi / ramp, -np.pi / ramp)
    accel = cruise * 0.5 * np.sin(np.pi * np.minimum(up, down)) * slope
    delta = (ends - starts)[:, None, :]  # (U, 1, 3)
    p = starts[:, None, :] + sigma[None, :, None] * delta
    v = rate[None, :, None] * delta
    a = accel[None, :, None] * delta
    return SimplePlan(t=t, names=tuple(names), p=p, v=v, a=a)
