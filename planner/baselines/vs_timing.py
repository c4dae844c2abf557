"""The virtual structure's timing: a speed profile along a path that keeps every slot of the rigid
structure within ``[limits]``, and the slot frame the scorer judges the structure in.

Along the path p(s) (arc length s) the structure's bodies (its origin, the leader, and each slot
q_i(s) = p(s) + R(s) S_i, R the frame of the path's tangent) move with velocity q_i' sdot and
acceleration q_i'' sdot^2 + q_i' sddot. The profile is a forward-backward pass in u = sdot^2
over a fine resampling (every ``ds`` m): u is capped where a slot's horizontal or vertical speed
would pass ``speed_share`` of its limit, and where the curvature term q_i'' u would take more
than ``normal_share`` of ``accel_share`` of an acceleration limit; the speed changes (q_i' sddot)
get the rest, so the sum keeps the share whatever the sign of either part. Near a wall of the
box a slot's speed across it is also capped (``band_speed``): a wingman whose slot leaves the
box is held inside it by a smooth clamp (``planner.baselines.virtual_structure``), which needs
the slot to cross the band slowly. s(t) is then smoothed by two moving averages of ``smooth``
seconds (a bounded jerk, at rest at both ends) and the result checked on the plan's own samples
in the scorer's frame; where a slot still passes its share by more than ``REPAIR_SLACK``, the
caps there are lowered and the profile computed again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from contract.hermite import intervals
from contract.slots import FRAME_SPEED, frame_directions, frame_rotations, rigid_slots

__all__ = [
    "FRAME_SPEED",
    "Timed",
    "TimingParams",
    "frame_directions",
    "frame_rotations",
    "rigid_slots",
    "time_curve",
    "time_structure",
]  # fmt: skip

REPAIR_SLACK = 0.02  # -, a slot may pass its share of a limit by this much before a repair
REPAIR_REACH = 20.0  # m, a repair lowers the caps this far either side of the sample


@dataclass(frozen=True)
class TimingParams:
    """How much of ``[limits]`` the structure uses, and how smoothly."""

    # -, of v_horizontal and v_vertical, for every slot: with the repairs' slack the curve keeps
    # under 0.97 of the limits (0.99 passed the speed limit by 0.4 % after the smoothing)
    speed_share: float = 0.95
    accel_share: float = 0.8  # -, of a_horizontal and a_vertical, for every slot
    normal_share: float = 0.5  # -, of that acceleration the path's curvature may take
    smooth: float = 1.0  # s, width of each of the two moving averages of s(t)
    ds: float = 0.5  # m, resolution of the profile along the path
    fine: float = 0.02  # s, at most this time step while the profile is smoothed
    band: float = 2.0  # m, width of the box clamp's band (virtual_structure.clamp_into_box)
    band_accel_share: float = 0.25  # -, of a_horizontal / a_vertical the clamp may take
    repairs: int = 8  # -, repair rounds at most


@dataclass(frozen=True)
class Timed:
    """The structure origin's trajectory, sampled at the plan's dt from 0."""

    t: np.ndarray  # (N,) s
    p: np.ndarray  # (N, 3) m
    v: np.ndarray  # (N, 3) m/s
    a: np.ndarray  # (N, 3) m/s^2
    s: np.ndarray  # (N,) m, the arc length reached


def _spline(curve: np.ndarray) -> tuple[CubicSpline, float]:
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
    return CubicSpline(arc, curve, axis=0), float(arc[-1])


def _bodies(spline, s: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(B, M, 3) m: the origin and each slot along the path at the arc lengths s (M,)."""
    tangent = spline(s, 1)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    p = spline(s)
    return np.concatenate([p[None], rigid_slots(p, frame_rotations(tangent), offsets)])


def _caps(q, ds, limits, params: TimingParams, box) -> tuple[np.ndarray, np.ndarray]:
    """(u_max (M,), sddot_max (M,)): the caps on sdot^2 and |sddot| along the path, from the
    bodies q (B, M, 3) sampled every ds m (module doc)."""
    d1 = np.gradient(q, ds, axis=1)
    d2 = np.gradient(d1, ds, axis=1)
    tiny = 1e-12
    v_lim = params.speed_share * np.array([limits.v_horizontal, limits.v_vertical])
    a_lim = params.accel_share * np.array([limits.a_horizontal, limits.a_vertical])

    def parts(x):
        return np.hypot(x[..., 0], x[..., 1]) + tiny, np.abs(x[..., 2]) + tiny

    (h1, z1), (h2, z2) = parts(d1), parts(d2)
    n = params.normal_share
    u_max = np.min(
        np.stack(
            [(v_lim[0] / h1) ** 2, (v_lim[1] / z1) ** 2, n * a_lim[0] / h2, n * a_lim[1] / z2]
        ),
        axis=(0, 1),
    )
    sdd = np.min(np.stack([(1 - n) * a_lim[0] / h1, (1 - n) * a_lim[1] / z1]), axis=(0, 1))
    if q.shape[0] > 1 and box is not None:
        u_max = np.minimum(u_max, _band_caps(q[1:], d1[1:], limits, params, box))
    return u_max, sdd


# -, the largest curvature of the box clamp times its band (a smoothstep's slope: 6 x 1/4)
CLAMP_CURVATURE = 1.5


def band_speed(limits, params: TimingParams, axis: int) -> float:
    """m/s, the largest speed of a slot across a wall's band of the box: the clamp's curvature
    (at most CLAMP_CURVATURE / band) then asks at most band_accel_share of the axis's
    acceleration limit."""
    a = limits.a_vertical if axis == 2 else limits.a_horizontal
    return math.sqrt(params.band * params.band_accel_share * a / CLAMP_CURVATURE)


def _band_caps(q, d1, limits, params: TimingParams, box) -> np.ndarray:
    """(M,) caps on sdot^2 where a slot lies within a band's width of a wall of the box."""
    lo, hi = (np.asarray(b, float) for b in box)
    cap = np.full(q.shape[1], np.inf)
    for j in range(3):
        near = (np.abs(q[..., j] - lo[j]) < params.band) | (np.abs(q[..., j] - hi[j]) < params.band)
        rate = np.where(near, np.abs(d1[..., j]), 0.0).max(axis=0)
        cap = np.minimum(cap, band_speed(limits, params, j) ** 2 / np.maximum(rate, 1e-12) ** 2)
    return cap


def forward_backward(u_max: np.ndarray, sdd: np.ndarray, ds: float) -> np.ndarray:
    """(M,) u = sdot^2: the fastest profile from rest to rest under the caps (the classic
    forward-backward pass of time-optimal path parameterisation)."""
    u = np.minimum(u_max, np.inf)
    u[0] = u[-1] = 0.0
    for k in range(len(u) - 1):
        u[k + 1] = min(u[k + 1], u[k] + 2.0 * sdd[k] * ds)
    for k in range(len(u) - 1, 0, -1):
        u[k - 1] = min(u[k - 1], u[k] + 2.0 * sdd[k] * ds)
    return u


def _retime(u: np.ndarray, ds: float, length: float, h: float, params: TimingParams):
    """(M,) s on a fine time grid h s apart: the profile's s(t), smoothed (module doc)."""
    w = np.sqrt(np.maximum(u, 0.0))
    s = np.linspace(0.0, length, len(u))
    dt = 2.0 * np.diff(s) / np.maximum(w[:-1] + w[1:], 1e-9)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    fine = np.interp(np.arange(0.0, t[-1] + h, h), t, s)
    n = max(1, round(params.smooth / h))
    for _ in range(2):  # padded so that each pass ends on n samples at exactly L: at rest
        pad = np.concatenate([np.zeros(n), fine, np.full(2 * n, length)])
        c = np.concatenate([[0.0], np.cumsum(pad)])
        fine = (c[n:] - c[:-n]) / n
        fine[-n:] = length
    return np.clip(fine, 0.0, length)


def time_curve(curve, offsets, limits, dt, *, box=None, params: TimingParams | None = None):
    """The ``Timed`` trajectory of a structure's origin along ``curve`` (M, 3) m, at rest at
    both ends, every slot (offsets (W, 3) m; none: the origin alone) within its shares of
    ``limits``, sampled every dt s from 0; box (lo, hi): the walls of ``band_speed``."""
    params = params or TimingParams()
    spline, length = _spline(np.asarray(curve, float))
    offsets = np.asarray(offsets, float).reshape(-1, 3)
    m = max(3, math.ceil(length / params.ds) + 1)
    s = np.linspace(0.0, length, m)
    ds = float(s[1] - s[0])
    u_max, sdd = _caps(_bodies(spline, s, offsets), ds, limits, params, box)
    sub = max(1, math.ceil(dt / params.fine))
    for _ in range(params.repairs + 1):
        fine = _retime(forward_backward(u_max, sdd, ds), ds, length, dt / sub, params)
        timed = _sample(spline, fine, dt / sub, sub)
        ratio = _ratios(timed, offsets, limits, params)
        bad = ratio > 1.0 + REPAIR_SLACK
        if not bad.any():
            break
        u_max, sdd = _repair(s, u_max, sdd, timed.s[bad], ratio[bad])
    return timed


def _sample(spline, fine: np.ndarray, h: float, sub: int) -> Timed:
    """The trajectory at every sub-th sample of the fine s(t) (h s apart)."""
    sd = np.gradient(fine, h)
    sdd = np.gradient(sd, h)
    keep = slice(None, None, sub)
    s, sd, sdd = fine[keep], sd[keep], sdd[keep]
    d1, d2 = spline(s, 1), spline(s, 2)
    t = np.arange(len(s)) * (h * sub)
    return Timed(t, spline(s), d1 * sd[:, None], d2 * (sd**2)[:, None] + d1 * sdd[:, None], s)


def structure_positions(timed: Timed, offsets: np.ndarray) -> np.ndarray:
    """(1 + W, N, 3) m: the origin and its rigid slots in the scorer's frame, from the sampled
    positions alone (their central differences; before the origin moves, its first heading)."""
    v = np.gradient(timed.p, timed.t, axis=0) if len(timed.t) > 1 else np.zeros_like(timed.p)
    rot = frame_rotations(frame_directions(v, first_heading(timed)))
    return np.concatenate([timed.p[None], rigid_slots(timed.p, rot, offsets)])


def first_heading(timed: Timed) -> np.ndarray:
    """(3,) the unit direction the origin first moves in: to its first sample a metre away
    (the path's first segment is straight at least that far; a shorter step would leave the
    direction to the positions' rounding)."""
    away = np.linalg.norm(timed.p - timed.p[0], axis=1)
    step = timed.p[np.argmax(away >= min(1.0, 0.5 * float(away.max())))] - timed.p[0]
    norm = float(np.linalg.norm(step))
    return step / norm if norm > 0 else np.array([1.0, 0.0, 0.0])


def kinematics(t: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(speeds (B, N, 2), accelerations (B, N - 1, 2)): horizontal and vertical, of positions
    q (B, N, 3) at times t (N,) on the flight's curve: the cubic Hermite of q and its central
    differences, its acceleration's largest one-sided value on each interval."""
    v = np.gradient(q, t, axis=1)
    out = np.zeros((3, q.shape[0], len(t) - 1, 3))
    intervals(np.ascontiguousarray(t), np.ascontiguousarray(q), np.ascontiguousarray(v), out)

    def hv(x):
        return np.stack([np.hypot(x[..., 0], x[..., 1]), np.abs(x[..., 2])], -1)

    return hv(v), np.maximum(hv(out[0]), hv(out[1]))


def _ratios(timed: Timed, offsets, limits, params: TimingParams) -> np.ndarray:
    """(N,) the largest share of its budget any body uses at each sample."""
    speed, accel = kinematics(timed.t, structure_positions(timed, offsets))
    v_lim = params.speed_share * np.array([limits.v_horizontal, limits.v_vertical])
    a_lim = params.accel_share * np.array([limits.a_horizontal, limits.a_vertical])
    r = (speed / v_lim).max(axis=(0, 2))
    ra = (accel / a_lim).max(axis=(0, 2))
    r[:-1] = np.maximum(r[:-1], ra)
    r[1:] = np.maximum(r[1:], ra)
    return r


def _repair(s, u_max, sdd, where, ratio):
    """The caps lowered within REPAIR_REACH of each arc length ``where`` by its ratio (the
    largest ratio in reach where several overlap)."""
    factor = np.ones_like(s)
    lo = np.searchsorted(s, where - REPAIR_REACH)
    hi = np.searchsorted(s, where + REPAIR_REACH, side="right")
    for a, b, r in zip(lo, hi, ratio, strict=True):
        factor[a:b] = np.maximum(factor[a:b], r)
    return u_max / factor**2, sdd / factor


def time_structure(scenario, curve, *, params: TimingParams | None = None) -> Timed:
    """The leader's ``Timed`` trajectory along ``curve`` for the scenario's rigid structure."""
    from contract.slots import slot_offsets

    offsets = slot_offsets(scenario.formation, len(scenario.uav) - 1)
    box = (scenario.world.lo, scenario.world.hi)
    return time_curve(curve, offsets, scenario.limits, scenario.planner.dt, box=box, params=params)
