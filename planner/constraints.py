"""The hard constraints of a planner step (paper Sec. 2.2.2), vectorised over UAVs.

Order within a step, for the commanded accelerations a (U, 3) at positions p and velocities v:

1. Overload: horizontal |a_xy| <= a_horizontal, vertical |a_z| <= a_vertical.
2. Velocity after the step, v + dt a: kept inside each obstacle's braking envelope
   v . n >= -sqrt(2 b (gap - floor)) (n the obstacle's outward normal, b a braking budget of
   half the smaller acceleration limit), so a UAV can always stop before the floor gap; kept
   within the box's per-axis braking bounds; and finally scaled into the speed limits
   (horizontal norm, vertical magnitude). The scaling moves v toward 0, which lies inside every
   envelope, so it keeps them all.
3. The acceleration is re-derived from that velocity and clipped to the overload limits again
   (the velocity projection only ever shortens a's excess, so this rarely changes anything).

After integrating (Eq. 1), a last resort: a position inside a floor (terrain + clearance +
floor, zone + floor) or outside the box is projected back and its inward velocity removed. The
number of such events is counted; in the shipped scenarios it is zero.
"""

from __future__ import annotations

import numpy as np


def clip_acceleration(a: np.ndarray, a_h: float, a_v: float) -> np.ndarray:
    """a (U, 3) m/s^2 within |a_xy| <= a_h and |a_z| <= a_v."""
    out = a.copy()
    h = np.linalg.norm(out[:, :2], axis=1)
    out[:, :2] *= np.minimum(1.0, a_h * (1.0 - 1e-12) / np.maximum(h, 1e-12))[:, None]
    out[:, 2] = np.clip(out[:, 2], -a_v, a_v)
    return out


def clip_velocity(v: np.ndarray, v_h: float, v_v: float) -> np.ndarray:
    """v (U, 3) m/s scaled (toward 0) so that |v_xy| <= v_h and |v_z| <= v_v."""
    h = np.linalg.norm(v[:, :2], axis=1)
    # (1 - 1e-12): the rescaled norm, recomputed in floating point, stays within the limit
    scale = np.minimum(1.0, v_h * (1.0 - 1e-12) / np.maximum(h, 1e-12))
    scale = np.minimum(scale, v_v * (1.0 - 1e-12) / np.maximum(np.abs(v[:, 2]), 1e-12))
    return v * scale[:, None]


def govern_speed(a: np.ndarray, v: np.ndarray, limits, tau: float) -> np.ndarray:
    """The command a (U, 3) with its speed-raising part eased off near the speed limits.

    Along the horizontal velocity, and vertically, the acceleration may raise the speed by at
    most (limit - speed) / tau: the speed approaches its limit exponentially instead of hitting
    the hard clip (which would stop the acceleration in one step, a jerk of a / dt).
    """
    out = a.copy()
    vh = v[:, :2]
    sh = np.sqrt(np.sum(vh * vh, axis=1))
    moving = sh > 1e-9
    if moving.any():
        unit = np.where(moving[:, None], vh / np.maximum(sh, 1e-9)[:, None], 0.0)
        along = np.sum(out[:, :2] * unit, axis=1)
        room = (limits.v_horizontal - sh) / tau
        excess = np.where(moving, np.maximum(along - np.maximum(room, 0.0), 0.0), 0.0)
        out[:, :2] -= excess[:, None] * unit
    out[:, 2] = np.clip(
        out[:, 2], (-limits.v_vertical - v[:, 2]) / tau, (limits.v_vertical - v[:, 2]) / tau
    )
    return out


def constrain_step(
    a: np.ndarray,
    v: np.ndarray,
    p: np.ndarray,
    *,
    dt: float,
    limits,
    gaps: np.ndarray,
    normals: np.ndarray,
    floor: float,
    lo: np.ndarray,
    hi: np.ndarray,
) -> np.ndarray:
    """The acceleration (U, 3) m/s^2 to apply from state (p, v), within the hard constraints.

    gaps (K, U) m and normals (K, U, 3): each obstacle's gap and outward normal at p (terrain
    first, measured from terrain + clearance). lo, hi (3,): the box.
    """
    a = clip_acceleration(a, limits.a_horizontal, limits.a_vertical)
    brake = 0.5 * min(limits.a_horizontal, limits.a_vertical)
    v_new = v + dt * a
    v_top = np.hypot(limits.v_horizontal, limits.v_vertical)  # m/s, the fastest a UAV flies
    slack = v_top * v_top / (2.0 * brake) + 2.0 * v_top * dt  # m: envelopes farther are slack
    for k, u in zip(*np.nonzero(gaps - floor < slack), strict=True):
        allowed = np.sqrt(2.0 * brake * max(gaps[k, u] - floor, 0.0))
        n = normals[k, u]
        short = -allowed - v_new[u] @ n
        if short > 0.0:
            v_new[u] = v_new[u] + short * n
    if np.any(p - lo < slack) or np.any(hi - p < slack):
        up = np.sqrt(2.0 * brake * np.maximum(hi - p, 0.0))
        down = np.sqrt(2.0 * brake * np.maximum(p - lo, 0.0))
        v_new = np.clip(v_new, -down, up)
    v_new = clip_velocity(v_new, limits.v_horizontal, limits.v_vertical)
    return clip_acceleration((v_new - v) / dt, limits.a_horizontal, limits.a_vertical)


SAFETY_BAND = 10.0  # m: positions whose predicted gap exceeds floor + this are not re-queried


def enforce_positions(
    p_new: np.ndarray,
    v_new: np.ndarray,
    world,
    predicted: np.ndarray,
    *,
    clearance: float,
    floor: float,
    lo: np.ndarray,
    hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Last resort after a step: positions (U, 3) back above terrain + clearance + floor, out
    of every zone by floor, into the box; inward velocity removed. Returns (p, v, events).

    predicted (K, U) m: the gaps at p_new to first order (from the step's nearest query);
    only the UAVs with a predicted gap under floor + SAFETY_BAND are checked exactly (one
    step moves a UAV about a metre, so the first-order error is far below the band).
    """
    events = 0
    p_new, v_new = p_new.copy(), v_new.copy()
    low_t = np.flatnonzero(predicted[0] < floor + SAFETY_BAND)
    if low_t.size:
        above = world.height_above_surface(p_new[low_t]) - clearance
        low = low_t[above < floor]
        if low.size:
            events += low.size
            p_new[low, 2] += floor - above[above < floor]
            v_new[low, 2] = np.maximum(v_new[low, 2], 0.0)
    near_z = (
        np.flatnonzero((predicted[1:] < floor + SAFETY_BAND).any(axis=0))
        if predicted.shape[0] > 1
        else np.zeros(0, int)
    )
    if near_z.size:
        near = world.nearest(p_new[near_z])
        for z in range(1, predicted.shape[0]):
            hit = near.distance[z] < floor
            if hit.any():
                idx = near_z[hit]
                events += idx.size
                n = near.normal[z][hit]
                p_new[idx] = near.point[z][hit] + floor * n
                inward = np.minimum(np.einsum("ij,ij->i", v_new[idx], n), 0.0)
                v_new[idx] -= inward[:, None] * n
    out = (p_new < lo) | (p_new > hi)
    if out.any():
        events += int(out.any(axis=1).sum())
        p_new = np.clip(p_new, lo, hi)
        v_new = np.where(out, 0.0, v_new)
    return p_new, v_new, events
