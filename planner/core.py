"""The planner's time loop: all UAVs advance together, arrays with the UAV axis first.

One step k, for positions p (U, 3) and velocities v (U, 3) (row 0 the leader):

1. References r (U, 3): the leader's is a point running along the guide path (``planner.guide``,
   the dead-zone remedy); wingman i's is its virtual target T*_i(k) of Eq. 8, moved out of the
   obstacles and into the box where needed (``planner.targets``, Remark 1). Their
   velocity and acceleration come from finite differences of r (the acceleration low-passed).
2. At most one nearest-point query of the world, for the UAVs near an obstacle, all at once
   (``planner.proximity``).
3. The force of Eq. 1: q = repulsion (terrain, zones; other UAVs on wingmen) + attraction
   toward r, plus the additional control u of the Riccati solution (``planner.riccati``,
   clipped per Eq. 24) with the reference's acceleration and drag as feed-forward, minus the
   drag kz v.
4. The hard constraints (``planner.constraints``), then Eq. 1.
5. The leader's reference advances (slower while the leader lags it, or while a wingman is
   behind its slot: the formation forms before the group cruises), and the slot frame follows
   the leader's velocity with a bounded rate (``formation.FrameState``).

Oscillation remedy: the guide path keeps the leader clear of the repulsion bands; the wingmen's
targets are moved out of obstacles instead of leaving attraction and repulsion to fight at a
wall; the repulsion is held at its peak below A and its stiffness is small against 1/dt^2; the
Riccati feedback damps the relative velocity; and the frame turns with bounded rate and
angular acceleration. Together they give bounded jerk and no chattering of the acceleration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import fields, formation, targets
from .constraints import constrain_step, enforce_positions, govern_speed
from .guide import GuidePath, NoPathError, build_guide
from .proximity import Proximity
from .riccati import receding_gains

__all__ = ["LoopError", "NoPathError", "Trace", "run"]

SPEED_TAU = 1.0  # s, time constant of the approach to a speed limit (constraints.govern_speed)
FF_TAU = 0.3  # s, low-pass time constant of the references' finite-difference acceleration
FOLD_OMEGA = 0.5  # rad/s, bandwidth of an arm's fold out of the weather cylinders
FOLD_SPEED = 4.0  # m/s, the outermost slot's largest speed while folding
FOLD_ACCEL = 0.5  # m/s^2, and its largest acceleration


@dataclass(frozen=True)
class Trace:
    """What the loop produced: the arrays of ``planner.api.Plan`` plus diagnostics."""

    t: np.ndarray  # (N,) s
    p: np.ndarray  # (U, N, 3) m
    v: np.ndarray  # (U, N, 3) m/s
    a: np.ndarray  # (U, N, 3) m/s^2
    target: np.ndarray  # (U, N, 3) m
    raw_target: np.ndarray  # (U, N, 3) m, T*_i before it was moved out of obstacles
    influence: np.ndarray  # (U, N) bool
    reached: bool
    settled: bool
    guide: GuidePath
    hard_events: int  # last-resort position projections (see planner.constraints)
    queries: int  # world.nearest calls (planner.proximity)


class LoopError(RuntimeError):
    """A failure inside the loop: (message, UAV index, time s, position (3,))."""

    def __init__(self, message: str, uav: int, time: float, where: np.ndarray):
        super().__init__(message)
        self.uav, self.time, self.where = uav, time, where


def run(scenario, world, *, progress=None) -> Trace:
    """Plan the scenario on ``world`` (a ``terrain.world.World``)."""
    prm, lim = scenario.planner, scenario.limits
    dt, clearance = prm.dt, scenario.terrain.clearance
    p = scenario.starts.copy()
    n_uav = p.shape[0]
    target = np.asarray(scenario.target.position, float)
    lo, hi = np.array(scenario.world.lo, float), np.array(scenario.world.hi, float)
    t_lo, t_hi = lo + prm.box_margin, hi - prm.box_margin
    cruise_h, cruise_v = (
        prm.cruise_fraction * lim.v_horizontal,
        prm.cruise_fraction * lim.v_vertical,
    )
    guide = build_guide(
        world,
        scenario.world,
        clearance,
        p[0],
        target,
        h_xy=prm.grid_xy,
        h_z=prm.grid_z,
        margin=prm.guide_margin,
        cruise_h=cruise_h,
        cruise_v=cruise_v,
        accel=prm.ref_accel,
    )
    slot = formation.slots(scenario.formation, n_uav - 1)
    rate_max = formation.frame_rate_max(slot, lim.v_horizontal, lim.v_vertical, prm.cruise_fraction)
    theta_max = math.atan2(lim.v_vertical, lim.v_horizontal)
    gains = receding_gains(prm)
    ks_e, ks_w = gains.k_sub
    l_e, l_w = gains.l
    floor = 1.0 / math.sqrt(2.0 * prm.l_rep)  # A: the UAVs stay outside it (PAPER.md sec. 1)

    bounds = targets.ZoneBounds.of(scenario.zones, world.surface_height)
    groups = targets.arms(slot)
    arm_len = np.array([max(np.hypot(*slot[g[-1], :2]), 1.0) for g in groups])
    own_angles = targets.arm_angles(slot, groups)

    s_ref, sdot = 0.0, 0.0
    _, tan0, _ = guide.at(0.0)
    frame = formation.FrameState(*formation.angles_of(tan0, theta_max))
    fold = fold_rate = None
    prox = Proximity(world, clearance, n_uav, 1 + len(scenario.zones), prm.d_safe)
    n_max = math.ceil(prm.t_max / dt) + 1
    out_p = np.empty((n_max, n_uav, 3))
    out_v, out_a = np.empty_like(out_p), np.empty_like(out_p)
    out_r, out_raw = np.empty_like(out_p), np.empty_like(out_p)
    out_inf = np.zeros((n_max, n_uav), bool)
    v = np.zeros_like(p)
    hist1 = hist2 = None
    acc_ff = np.zeros_like(p)
    a_prev = np.zeros_like(p)  # the UAVs start at rest, with no acceleration
    events = 0
    every = max(1, n_max // 200)
    blend = dt / (FF_TAU + dt)
    reached = settled = False
    k = 0
    for k in range(n_max):
        r_lead, _tan_lead, _ = guide.at(s_ref)
        rot = formation.rotation(frame.psi, frame.theta)
        if fold is None:
            fold, fold_rate = own_angles.copy(), np.zeros_like(own_angles)
        want = targets.fold_arms(bounds, p[0], rot, slot, groups, prm.target_margin, fold)
        # second-order follower: the arm folds with bounded speed and acceleration of its tip
        acc = np.clip(
            FOLD_OMEGA**2 * (want - fold) - 2.0 * FOLD_OMEGA * fold_rate,
            -FOLD_ACCEL / arm_len,
            FOLD_ACCEL / arm_len,
        )
        fold_rate = np.clip(fold_rate + dt * acc, -FOLD_SPEED / arm_len, FOLD_SPEED / arm_len)
        fold = fold + dt * fold_rate
        if (
            np.array_equal(want, own_angles)
            and np.all(np.abs(fold - own_angles) < 1e-6)
            and np.all(np.abs(fold_rate) < 1e-6)
        ):
            fold, fold_rate = own_angles.copy(), np.zeros_like(fold)  # unfolded: exactly
        raw = p[0] + slot @ rot.T  # T*_i of Eq. 8
        ref, moved = targets.place_targets(
            p[0],
            targets.folded_slots(slot, groups, fold) @ rot.T,
            raw,
            bounds=bounds,
            surface_height=world.surface_height,
            clearance=clearance,
            margin=prm.target_margin,
            lo=t_lo,
            hi=t_hi,
        )
        ref = np.vstack([r_lead, ref])
        gaps, normals, fresh = prox.update(p)  # at most one nearest query, all UAVs at once
        if hist1 is None:
            hist1 = hist2 = ref
        acc_fd = (ref - 2.0 * hist1 + hist2) / (dt * dt)
        acc_ff = acc_ff + blend * (acc_fd - acc_ff)
        v_ref = (ref - hist1) / dt + 0.5 * dt * acc_ff

        e = p - ref
        e_s = fields.saturate(e, prm.d_att)
        w = v - v_ref
        q = (
            fields.obstacle_repulsion(gaps, normals, prm.k_rep, prm.l_rep, prm.d_safe)
            if fresh.any()
            else 0.0
        )
        f_uav, nearest_uav = fields.uav_repulsion(
            p,
            separation=lim.separation,
            k=prm.k_rep_uav,
            l=prm.l_rep_uav,
            d_safe=prm.d_safe_uav,
            fallback=ref - p,
        )
        q = q + f_uav + gains.g * e_s  # attraction: G e_sat (Eq. 11)
        u_sub = np.clip(-(ks_e * e_s + ks_w * w), -prm.u_max, prm.u_max)  # Eqs. 24-25
        u = u_sub - (l_e * e_s + l_w * w) + acc_ff + prm.kz * v_ref  # Eq. 22, feed-forward
        a_cmd = govern_speed(q + u - prm.kz * v, v, lim, SPEED_TAU)
        # jerk bound on the command (the hard constraints below still act at once)
        a_cmd = a_prev + np.clip(a_cmd - a_prev, -prm.jerk_max * dt, prm.jerk_max * dt)
        a = constrain_step(
            a_cmd, v, p, dt=dt, limits=lim, gaps=gaps, normals=normals, floor=floor, lo=lo, hi=hi
        )
        a_prev = a

        infl = (gaps < prm.d_safe).any(axis=0)
        infl[1:] |= (nearest_uav[1:] - lim.separation < prm.d_safe_uav) | moved
        out_p[k], out_v[k], out_a[k], out_r[k], out_inf[k] = p, v, a, ref, infl
        out_raw[k] = np.vstack([r_lead, raw])
        if not np.all(np.isfinite(a)):
            i = int(np.flatnonzero(~np.isfinite(a).all(axis=1))[0])
            raise LoopError("non-finite acceleration", i, k * dt, p[i])

        at_end = s_ref >= guide.length - 1e-9
        reached = bool(np.linalg.norm(p[0] - target) <= prm.arrive_tol)
        if at_end and reached and np.all(np.linalg.norm(v, axis=1) < prm.settle_speed):
            settled = True
            break
        if k == n_max - 1:
            break

        p_new = p + dt * v + 0.5 * dt * dt * a
        v_new = v + dt * a
        step = p_new - p
        predicted = np.where(
            fresh,
            gaps + np.einsum("kui,ui->ku", normals, step),
            gaps - np.sqrt(np.sum(step * step, axis=1)),
        )
        p_new, v_new, n_ev = enforce_positions(
            p_new, v_new, world, predicted, clearance=clearance, floor=floor, lo=lo, hi=hi
        )
        events += n_ev

        # The leader's reference: cruise, slowed by the leader's own lag and the wingmen's.
        fwd = formation.rotation(frame.psi, 0.0)[:, 0]
        lag = (ref[1:] - p[1:]) @ fwd
        lag = np.where(moved, 0.0, lag)
        wait = _ramp(float(lag.max()) if lag.size else 0.0, prm.wait_lag)
        leash = _ramp(float(np.linalg.norm(e[0])), prm.leash)
        s_next = min(s_ref + sdot * dt, guide.length)
        _, tan_next, cap = guide.at(s_next)
        sdot = min(
            cap, max(sdot - prm.ref_accel * dt, min(sdot + prm.ref_accel * dt, cap * wait * leash))
        )
        s_ref = s_next
        if s_ref >= guide.length - 1e-9:
            sdot = 0.0

        direction = formation.frame_direction(v_new[0], tan_next, prm.frame_speed_min)
        psi_d, theta_d = formation.angles_of(direction, theta_max)
        frame = frame.follow(psi_d, theta_d, dt=dt, rate_max=rate_max, accel_max=prm.frame_accel)
        hist2, hist1 = hist1, ref
        p, v = p_new, v_new
        if progress is not None and k % every == 0:
            progress(min(1.0, s_ref / max(guide.length, 1e-9)))

    n = k + 1
    if progress is not None:
        progress(1.0)
    return Trace(
        t=np.arange(n) * dt,
        p=_uav_first(out_p[:n]),
        v=_uav_first(out_v[:n]),
        a=_uav_first(out_a[:n]),
        target=_uav_first(out_r[:n]),
        raw_target=_uav_first(out_raw[:n]),
        influence=out_inf[:n].T.copy(),
        reached=reached,
        settled=settled,
        guide=guide,
        hard_events=events,
        queries=prox.queries,
    )


def _ramp(x: float, x0: float) -> float:
    """1 for x <= x0/2, falling linearly to 0 at x = x0."""
    return min(1.0, max(0.0, 2.0 - 2.0 * x / x0))


def _uav_first(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.swapaxes(a, 0, 1))
