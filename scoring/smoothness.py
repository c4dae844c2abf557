"""How smooth the plan and the flight are, and what the flight cost the rotors.

Per UAV, and for the formation (the largest of the UAVs' peaks; the RMS of all UAVs' time
pooled; the sum of their energies):

- reference jerk: the jerk of the plan's curve (``contract.hermite``) measured as the flight's is
  (below): the second difference of the curve's velocity sampled at the log times (t_0,
  t_0 + ``[flight] log_dt``, ..., t_N-1): ``reference_jerk_rms``, ``reference_jerk_peak``. One
  estimator for both, so that no representation of a plan sets it: a curve of constant
  acceleration per step (the shipped planner's) has no jerk inside its intervals, all its change
  of acceleration sits in jumps at the knots, which the samples see as they see a flight's. The
  largest jump itself, exact: ``reference_acceleration_jump_max`` = max_k |a(t_k+) - a(t_k-)|
  (m/s^2).
- flown jerk: the second difference of the logged true body velocity ``flight.v``,
  j_m = 2 ((v_m+1 - v_m) / h_m+1 - (v_m - v_m-1) / h_m) / (h_m + h_m+1) (exact for a quadratic
  velocity, so for a constant jerk) at the interior log samples up to a crash (t_m <= crash
  time): ``flown_jerk_rms`` = sqrt(mean |j_m|^2), ``flown_jerk_peak`` = max |j_m|; None with
  fewer than 3 such samples or a non-finite velocity among them. Its resolution is the log rate
  (``[flight] log_dt``): what varies faster is averaged out.
- ``rotor_energy``: the mechanical energy the rotors turned against their drag torque,
  E = sum_r integral d_r w_r^3 dt (the drag torque tau = d w^2 times w), the trapezoid over the
  logged ``flight.rotor_speed`` samples up to a crash, d_r ``flight.rotor_torque_coefficient``;
  None, with ``rotor_energy_reason``, where it cannot be computed. No motor, ESC or battery
  losses are in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .reference import curve_intervals, curve_velocity, sample_times
from .rigid import after_crash

__all__ = ["Smoothness", "flown_jerk", "reference_jerk", "rotor_energy", "smoothness"]

NO_COEFFICIENT = "the flight log has no rotor_torque_coefficient (flown before it was logged)"
NO_THRUST_COEFFICIENT = "the model gives no thrust_coefficient"
SPEED_NOT_FINITE = "a logged rotor speed before the crash is not finite"
BAD_SHAPE = "rotor_torque_coefficient is not (U, 4) or rotor_speed not (U, M, 4)"


@dataclass(frozen=True)
class Smoothness:
    """One UAV's smoothness and rotor energy, or the formation's (module doc)."""

    reference_jerk_rms: float  # m/s^3, of the plan's curve at the log rate (NaN: not finite)
    reference_jerk_peak: float  # m/s^3
    reference_acceleration_jump_max: float  # m/s^2, the curve's largest jump at a knot
    flown_jerk_rms: float | None  # m/s^3, at the log rate, up to a crash
    flown_jerk_peak: float | None  # m/s^3
    rotor_energy: float | None  # J, sum over the rotors of integral d w^3 dt
    rotor_energy_reason: str | None  # why rotor_energy is None (None when it is a number)

    def to_json(self) -> dict[str, Any]:
        """The fields by name, a non-finite number as None."""
        out: dict[str, Any] = {}
        for key, value in vars(self).items():
            finite = not isinstance(value, float) or math.isfinite(value)
            out[key] = value if finite else None
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Smoothness:
        """The fields read back from a ``metrics.json`` block (None numbers as written)."""
        nan = float("nan")
        always = ("reference_jerk_rms", "reference_jerk_peak", "reference_acceleration_jump_max")
        return cls(**{
            f: (nan if data[f] is None and f in always else data[f])
            for f in cls.__dataclass_fields__
        })  # fmt: skip


def reference_jerk(plan, log_dt: float) -> tuple[list[np.ndarray | None], np.ndarray]:
    """Per UAV: |j_m| of the plan's curve at the interior log samples (``jerk_of``; None for a
    non-finite curve or under 3 samples), and the largest acceleration jump at a knot (m/s^2)."""
    t = np.ascontiguousarray(plan.t, float)
    p, v = np.ascontiguousarray(plan.p, float), np.ascontiguousarray(plan.v, float)
    with np.errstate(invalid="ignore", over="ignore"):
        start, end, _ = curve_intervals(t, p, v)
        jump = np.linalg.norm(start[:, 1:] - end[:, :-1], axis=-1)  # (U, N - 2)
        jumps = np.max(jump, axis=1) if jump.shape[1] else np.zeros(p.shape[0])
        times = sample_times(float(t[0]), float(t[-1]), log_dt)
        vel = curve_velocity(t, p, v, times)
    return [jerk_of(times, vel[i]) for i in range(p.shape[0])], jumps


def jerk_of(t: np.ndarray, v: np.ndarray) -> np.ndarray | None:
    """(K - 2,) m/s^3, |j_m| of velocities v (K, 3) at times t (K,) (module doc); None with
    fewer than 3 samples or a non-finite velocity."""
    if t.size < 3 or not np.all(np.isfinite(v)):
        return None
    with np.errstate(over="ignore", invalid="ignore"):  # 1e308 m/s: an infinite jerk, said
        h = np.diff(t)[:, None]
        slope = np.diff(v, axis=0) / h
        jerk = 2.0 * (slope[1:] - slope[:-1]) / (h[1:] + h[:-1])
        return np.linalg.norm(jerk, axis=-1)


def flown_jerk(flight, i: int) -> np.ndarray | None:
    """(K,) m/s^3, |j_m| of UAV i's logged velocity at the interior samples up to its crash
    (module doc); None with fewer than 3 samples, a non-finite velocity or v not (U, M, 3)."""
    t, v = np.asarray(flight.t, float), np.asarray(getattr(flight, "v", np.zeros(0)))
    if v.shape != (len(flight.names), t.size, 3):
        return None
    keep = ~after_crash(flight)[i]
    return jerk_of(t[keep], v[i, keep].astype(float))


def rotor_energy(flight, i: int) -> tuple[float | None, str | None]:
    """(J, None) of UAV i's rotors up to its crash (module doc), or (None, the reason)."""
    coefficient = getattr(flight, "rotor_torque_coefficient", None)
    if coefficient is None:
        return None, NO_COEFFICIENT
    u, t = len(flight.names), np.asarray(flight.t, float)
    coefficient = np.asarray(coefficient)
    speed = np.asarray(getattr(flight, "rotor_speed", np.zeros(0)))
    if coefficient.shape != (u, 4) or speed.shape != (u, t.size, 4):
        return None, BAD_SHAPE
    d = coefficient[i].astype(float)
    if not np.all(np.isfinite(d)):
        return None, NO_THRUST_COEFFICIENT
    keep = ~after_crash(flight)[i]
    t, w = t[keep], speed[i, keep].astype(float)
    if not np.all(np.isfinite(w)):
        return None, SPEED_NOT_FINITE
    power = (np.abs(w) ** 3) @ d  # (K,) W, sum_r d_r |w_r|^3
    return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))), None


def _pooled_rms(squares, weights) -> float:
    """sqrt(sum of squares / sum of weights), NaN without weight."""
    total = float(np.sum(weights))
    return math.sqrt(float(np.sum(squares)) / total) if total > 0 else math.nan


def _flown(jerks: list[np.ndarray | None]) -> tuple[float | None, float | None]:
    """(pooled RMS, peak) of the UAVs' flown jerks, None if any is None."""
    if any(j is None for j in jerks):
        return None, None
    pooled = np.concatenate(jerks)
    if not pooled.size:
        return None, None
    return _pooled_rms(pooled**2, pooled.size), float(np.max(pooled))


def _nan(pair: tuple[float | None, float | None]) -> tuple[float, float]:
    """A (rms, peak) pair with None (not measurable) as NaN."""
    return tuple(math.nan if x is None else x for x in pair)  # type: ignore[return-value]


def smoothness(scenario, plan, flight) -> tuple[Smoothness, tuple[Smoothness, ...]]:
    """(the formation's, each UAV's in plan order) smoothness and rotor energy (module doc);
    the scenario gives the log rate. ValueError if the plan's and the flight's UAVs differ."""
    if tuple(plan.names) != tuple(flight.names):
        raise ValueError(f"plan.names {tuple(plan.names)} differ from flight.names {flight.names}")
    n = len(plan.names)
    curve, jump = reference_jerk(plan, scenario.flight.log_dt)
    jerks = [flown_jerk(flight, i) for i in range(n)]
    energies = [rotor_energy(flight, i) for i in range(n)]
    per_uav = [
        Smoothness(*_nan(_flown([curve[i]])), float(jump[i]), *_flown([jerks[i]]), *energies[i])
        for i in range(n)
    ]
    why = [f"UAV {plan.names[i]!r}: {e[1]}" for i, e in enumerate(energies) if e[0] is None]
    total = None if why else float(sum(e[0] for e in energies))
    overall = Smoothness(
        *_nan(_flown(curve)),
        float(np.max(jump)),
        *_flown(jerks),
        total,
        why[0] if why else None,
    )
    return overall, tuple(per_uav)
