"""One step of the point-mass model of Eq. 1 for all UAVs at once: force, constraints, motion.

    a(k) = q(k) + u(k) - kz v(k),   q = repulsion + attraction,   u = the additional control

- ``potential_force``: q, the repulsion of the terrain and the zones (and, on the wingmen, of
  the other UAVs; paper Sec. 2.1, 3.3) plus the attraction G e_sat toward the reference (Eq. 11,
  ``planner.fields``).
- ``additional_force``: u, the receding-horizon Riccati feedback with G frozen
  (``planner.riccati``, the ``frozen_gain`` remedy): the substituted control u' of Eq. 25
  clipped per axis to u_max (Eq. 24), mapped back through Eq. 22, plus (the ``feed_forward``
  remedy) the reference's acceleration and the drag at its velocity.
- ``scheduled_force``: u as printed: G(k) = q / e of the whole potential force, recomputed every
  step, and the first gain of its hard-terminal receding horizon (``planner.gain_schedule``),
  clipped by Eq. 24 and mapped back by Eq. 22.
- ``constrained_acceleration``: the speed governor and the jerk bound on the command (remedies,
  each a switch), and the hard constraints of ``planner.constraints.constrain_step``.
- ``integrate``: Eq. 1, then the last-resort position enforcement.

Shapes: p, v, a (U, 3) with row 0 the leader; gaps (K, U) and normals (K, U, 3) for K = 1 + Z
obstacles (terrain first, ``planner.proximity``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contract.planning import Limits, PlannerParams

from . import fields
from .constraints import constrain_step, enforce_positions, govern_speed
from .gain_schedule import SINGULAR_ERROR, first_gain, state_map
from .proximity import Nearby
from .riccati import Gains


@dataclass(frozen=True)
class HardBounds:
    """Where the hard constraints stand (``planner.constraints``)."""

    world: object  # terrain.world.World, for the exact checks of the last resort
    clearance: float  # m, above the terrain
    floor: float  # m, the least gap to an obstacle: A = 1/sqrt(2 l_rep) (paper Sec. 2.1)
    lo: np.ndarray  # (3,) m, the world box
    hi: np.ndarray  # (3,) m


def potential_force(
    p: np.ndarray,
    ref: np.ndarray,
    e_sat: np.ndarray,
    near: Nearby,
    g: float,
    params: PlannerParams,
    limits: Limits,
    *,
    cap: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """q (U, 3) m/s^2: repulsion (obstacles; other UAVs on the wingmen) + attraction G e_sat.

    ref (U, 3) m: the references; e_sat (U, 3) m: the error p - ref saturated at d_att
    (``fields.saturate``); g 1/s^2: the frozen attraction G = g I. When no obstacle was
    queried this step (``near.fresh``), every gap is a lower bound beyond d_safe and no obstacle
    pushes. ``cap``: the ``repulsion_cap`` remedy (``fields.repulsion_magnitude``). Also
    returns each UAV's distance to its nearest other UAV (U,) m.
    """
    q = (
        fields.obstacle_repulsion(
            near.gaps, near.normals, params.k_rep, params.l_rep, params.d_safe, cap=cap
        )
        if near.fresh.any()
        else 0.0
    )
    f_uav, nearest_uav = fields.uav_repulsion(
        p,
        separation=limits.separation,
        k=params.k_rep_uav,
        l=params.l_rep_uav,
        d_safe=params.d_safe_uav,
        fallback=ref - p,
        cap=cap,
    )
    return q + f_uav + g * e_sat, nearest_uav  # attraction: G e_sat (Eq. 11)


def additional_force(
    e_sat: np.ndarray,
    w: np.ndarray,
    ref_velocity: np.ndarray,
    ref_acceleration: np.ndarray,
    gains: Gains,
    params: PlannerParams,
    *,
    feed_forward: bool = True,
) -> np.ndarray:
    """u (U, 3) m/s^2: the optimal additional force with G frozen, and its feed-forward.

    x = [e_sat, w] per axis (e_sat (U, 3) m, the relative velocity w = v - v_ref (U, 3) m/s):
    u' = clip(-k_sub x, +-u_max) (Eqs. 24-25), u = u' - L x (Eq. 22), plus the reference's
    acceleration and kz v_ref, so that the drag and the target's motion are compensated.
    """
    ks_e, ks_w = gains.k_sub
    l_e, l_w = gains.l
    u_sub = np.clip(-(ks_e * e_sat + ks_w * w), -params.u_max, params.u_max)  # Eqs. 24-25
    u = u_sub - (l_e * e_sat + l_w * w)
    return u + ref_acceleration + params.kz * ref_velocity if feed_forward else u


def scheduled_force(
    q: np.ndarray, e: np.ndarray, w: np.ndarray, jacobian, n: int, params: PlannerParams
) -> np.ndarray:
    """u (U, 3) m/s^2: the additional force as printed (docs/method.md, "As printed").

    G(k) = q / e per axis (Eq. 11, ``gain_schedule.state_map``) for the whole potential force
    q (U, 3) m/s^2 at the errors e = p - T (U, 3) m; ``jacobian``: a callable giving the force's
    Jacobian diagonal (U, 3) 1/s^2, called only where some |e| < SINGULAR_ERROR. The first
    gain of the n-step horizon with P(n)^-1 = 0 (``gain_schedule.first_gain``) acts on X =
    [e, w] (w (U, 3) m/s, the velocity, relative to the target's with the feed-forward): u' =
    clip(-K X, +-u_max) (Eqs. 24-25), u = u' - L X (Eq. 22).
    """
    jac = jacobian() if np.any(np.abs(e) < SINGULAR_ERROR) else np.zeros_like(e)
    g = state_map(q, e, jac).ravel()
    k_sub, l_map = first_gain(g, n, params.dt, params.kz, params.alpha, params.beta)
    x = np.stack([e.ravel(), w.ravel()], axis=-1)  # (3U, 2)
    u_sub = np.clip(-np.sum(k_sub * x, axis=1), -params.u_max, params.u_max)  # Eqs. 24-25
    return (u_sub - np.sum(l_map * x, axis=1)).reshape(e.shape)  # Eq. 22


def force_jacobian_diagonal(
    p: np.ndarray, e: np.ndarray, near: Nearby, params: PlannerParams, limits: Limits, cap: bool
) -> np.ndarray:
    """dq_j/dp_j (U, 3) 1/s^2, the Jacobian diagonal of the potential force at p (U, 3) m.

    The attraction's exactly (quadratic within d_att, conic beyond, e = p - T (U, 3) m); each
    repulsion's as that of a plane at its nearest point (|F|'(d) n_j^2; the curvature of the
    obstacle's surface is left out), the other UAVs' likewise along the line to each of them.
    Used by ``scheduled_force`` where q / e is singular.
    """
    r = np.linalg.norm(e, axis=1, keepdims=True)
    c = 2.0 * params.k_att
    far = r > params.d_att
    conic = -c * params.d_att * (1.0 / np.maximum(r, 1e-12) - e * e / np.maximum(r, 1e-12) ** 3)
    jac = np.where(far, conic, -c)
    slope = fields.repulsion_slope(near.gaps, params.k_rep, params.l_rep, params.d_safe, cap=cap)
    jac = jac + np.einsum("ku,kui->ui", np.where(near.fresh, slope, 0.0), near.normals**2)
    if p.shape[0] > 1:
        diff = p[:, None, :] - p[None, :, :]
        dist = np.linalg.norm(diff, axis=-1)
        np.fill_diagonal(dist, np.inf)
        s = fields.repulsion_slope(
            dist - limits.separation,
            params.k_rep_uav,
            params.l_rep_uav,
            params.d_safe_uav,
            cap=cap,
        )
        s[0, :] = 0.0  # the leader ignores the wingmen
        unit2 = (diff / np.where(np.isfinite(dist), np.maximum(dist, 1e-9), 1.0)[..., None]) ** 2
        jac = jac + np.einsum("ij,ijk->ik", s, unit2)
    return jac


def constrained_acceleration(
    q: np.ndarray,
    u: np.ndarray,
    p: np.ndarray,
    v: np.ndarray,
    a_prev: np.ndarray,
    near: Nearby,
    params: PlannerParams,
    limits: Limits,
    hard: HardBounds,
    *,
    governor: bool = True,
    jerk: bool = True,
) -> np.ndarray:
    """The acceleration (U, 3) m/s^2 applied from (p, v): a = q + u - kz v, constrained.

    In order: the speed governor (``govern_speed``, time constant speed_tau; the
    ``speed_governor`` remedy); the jerk bound |a - a_prev| <= jerk_max dt per axis on the
    command (a_prev: the acceleration applied the step before; the ``jerk_bound`` remedy); the
    hard constraints of ``constrain_step`` (overload, braking envelopes of the obstacles at the
    floor gap A and of the box, speed limits: paper Sec. 2.2.2), which act at once.
    """
    dt = params.dt
    a_cmd = q + u - params.kz * v
    if governor:
        a_cmd = govern_speed(a_cmd, v, limits, params.speed_tau)
    if jerk:  # on the command (the hard constraints below still act at once)
        a_cmd = a_prev + np.clip(a_cmd - a_prev, -params.jerk_max * dt, params.jerk_max * dt)
    return constrain_step(
        a_cmd,
        v,
        p,
        dt=dt,
        limits=limits,
        gaps=near.gaps,
        normals=near.normals,
        floor=hard.floor,
        lo=hard.lo,
        hi=hard.hi,
    )


def integrate(
    p: np.ndarray, v: np.ndarray, a: np.ndarray, near: Nearby, dt: float, hard: HardBounds
) -> tuple[np.ndarray, np.ndarray, int]:
    """Eq. 1 from (p, v) under a for dt, then ``enforce_positions`` (the last resort).

    The gaps at the new positions are predicted to first order for the UAVs queried this step
    (along each obstacle's normal) and as a lower bound (gap - |step|) for the others, so that
    only the UAVs that may have come near a floor are checked exactly. Returns the new
    positions (U, 3) m, velocities (U, 3) m/s and the number of projections made.
    """
    p_new = p + dt * v + 0.5 * dt * dt * a
    v_new = v + dt * a
    step = p_new - p
    predicted = np.where(
        near.fresh,
        near.gaps + np.einsum("kui,ui->ku", near.normals, step),
        near.gaps - np.sqrt(np.sum(step * step, axis=1)),
    )
    return enforce_positions(
        p_new,
        v_new,
        hard.world,
        predicted,
        clearance=hard.clearance,
        floor=hard.floor,
        lo=hard.lo,
        hi=hard.hi,
    )
