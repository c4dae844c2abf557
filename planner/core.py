"""The planner's time loop: all UAVs advance together, arrays with the UAV axis first.

One step k, for positions p (U, 3) and velocities v (U, 3) (row 0 the leader). Each remedy of
``method = "uavform"`` is a switch of ``[planner.remedies]`` (``contract.planning.Remedies``);
with all of them off (``method = "paper"``) the step is the paper's method as printed
(docs/method.md, "As printed"):

1. References r (U, 3) (``planner.steering``): the leader's is the mission target T, or (the
   ``guide_path`` remedy) a point running along the guide path (``planner.guide``); wingman
   i's is its virtual target T*_i(k) of Eq. 8, or (``target_relocation``) that target with its
   arm folded out of the weather cylinders and moved out of the obstacles and into the box
   (``planner.targets``, Remark 1). Their velocity and acceleration come from finite
   differences of r (the acceleration low-passed): the ``feed_forward`` remedy's input.
2. At most one nearest-point query of the world, for the UAVs near an obstacle, all at once
   (``planner.proximity``).
3. The force of Eq. 1 (``planner.dynamics``): q = repulsion (terrain, zones; other UAVs on
   wingmen; held at its peak below A with ``repulsion_cap``) + attraction toward r, plus the
   additional control u of the Riccati solution (clipped per Eq. 24): with ``frozen_gain`` one
   constant gain (``planner.riccati``), else G(k) of the whole force recomputed every step
   (``planner.gain_schedule``); minus the drag kz v.
4. The speed governor and the jerk bound (remedies), the hard constraints of Sec. 2.2.2
   (``planner.constraints``), then Eq. 1.
5. The leader's reference advances (``guide_path``; slower while the leader lags it, or while a
   wingman is behind its slot, with ``formation_wait``), and the slot frame follows the
   leader's velocity: directly (Eqs. 5-7, held below frame_speed_min) or, with
   ``frame_smoothing``, with a bounded rate (``formation.follow_leader``).

Oscillation remedy: the guide path keeps the leader clear of the repulsion bands; the wingmen's
targets are moved out of obstacles instead of leaving attraction and repulsion to fight at a
wall; the repulsion is held at its peak below A and its stiffness is small against 1/dt^2; the
Riccati feedback damps the relative velocity; and the frame turns with bounded rate and
angular acceleration. Together they give bounded jerk and no chattering of the acceleration.

This loop is the reference; ``run`` plans with its compiled twin (``planner.compiled``, numba,
the same steps to 1e-6 m) where that covers the mission (``method = "uavform"`` with
frozen_gain on, frame_smoothing off and, with target_relocation, ``fold_arms = false``), unless
``compiled=False`` or ``COMPILED = False``; other configurations (``method = "paper"``, the gain
schedule, frame_smoothing, fold_arms) always run here.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from contract.planning import Limits, PlannerParams, Remedies

from . import fields, formation, targets
from .dynamics import (
    HardBounds,
    additional_force,
    constrained_acceleration,
    force_jacobian_diagonal,
    integrate,
    potential_force,
    scheduled_force,
)
from .guide import GuidePath, NoPathError, build_guide
from .proximity import Proximity
from .riccati import Gains, receding_gains
from .steering import (
    ArmFold,
    Arms,
    LeaderReference,
    ReferenceHistory,
    TargetSpace,
    WingmanTargets,
    advance_leader_reference,
    reference_motion,
    wingman_targets,
    wingmen_lag,
)
from .trace import LoopError, Recorder, Trace

__all__ = ["LoopError", "NoPathError", "Trace", "run"]


@dataclass(frozen=True)
class Mission:
    """What every step reads and none changes: the scenario's mission, prepared once."""

    params: PlannerParams
    remedies: Remedies  # the remedies in force (none for method = "paper")
    limits: Limits
    target: np.ndarray  # (3,) m, the mission target T
    guide: GuidePath | None  # the leader's global path (the guide_path remedy), or None
    arms: Arms  # the slots and the arms of the V
    space: TargetSpace  # where the wingmen's targets may lie
    gains: Gains  # the receding-horizon Riccati feedback with G frozen, per axis
    paper_steps: int  # n of the paper's state-dependent gain (no frozen_gain)
    frame: formation.FrameLimits  # how the slot frame may turn
    hard: HardBounds  # where the hard constraints stand
    heading: np.ndarray  # (3,) unit, from the leader's start to T: the frame's first direction

    @classmethod
    def of(cls, scenario, world) -> Mission:
        """The guide path, the slots, the gains and the bounds of ``scenario`` on ``world``."""
        lim, clearance = scenario.limits, scenario.terrain.clearance
        prm = scenario.planner.at_scale(lim)  # the lengths at the scenario's scale
        rem = prm.active
        target = np.asarray(scenario.target.position, float)
        lo, hi = np.array(scenario.world.lo, float), np.array(scenario.world.hi, float)
        heading = target - scenario.starts[0]
        heading = heading / max(float(np.linalg.norm(heading)), 1e-9)
        slot = formation.slots(scenario.formation, scenario.starts.shape[0] - 1)
        reach = float(np.max(np.linalg.norm(slot, axis=1))) if len(slot) else 0.0
        guide = (
            None
            if not rem.guide_path
            else build_guide(
                world,
                scenario.world,
                clearance,
                scenario.starts[0],
                target,
                h_xy=prm.grid_xy,
                h_z=prm.grid_z,
                margin=prm.d_safe + reach if prm.guide_margin is None else prm.guide_margin,
                radius=prm.guide_radius,
                cruise_h=prm.cruise_fraction * lim.v_horizontal,
                cruise_v=prm.cruise_fraction * lim.v_vertical,
                accel=prm.ref_accel,
                reach=reach if prm.turn_slowdown else 0.0,
                v_h=lim.v_horizontal,
                v_v=lim.v_vertical,
            )
        )
        space = TargetSpace(
            zones=targets.ZoneSolids.of(world.zones),
            surface_height=world.surface_height,
            clearance=clearance,
            margin=prm.target_margin,
            lo=lo + prm.box_margin,
            hi=hi - prm.box_margin,
        )
        floor = 1.0 / math.sqrt(2.0 * prm.l_rep)  # A: the UAVs stay outside it (docs/method.md)
        return cls(
            params=prm,
            remedies=rem,
            limits=lim,
            target=target,
            guide=guide,
            arms=Arms.of(slot, prm),
            space=space,
            gains=receding_gains(prm),
            paper_steps=max(3, round(prm.paper_horizon / prm.dt)),
            frame=formation.FrameLimits.of(slot, lim, prm),
            hard=HardBounds(world=world, clearance=clearance, floor=floor, lo=lo, hi=hi),
            heading=heading,
        )

    def tangent(self, lead: LeaderReference | None) -> np.ndarray:
        """(3,) the direction the leader's reference is about to move: the guide path's tangent
        at it, or (no guide path) the direction from the leader's start to T."""
        return self.heading if lead is None else lead.tangent


@dataclass(frozen=True)
class LoopState:
    """What one step hands the next."""

    p: np.ndarray  # (U, 3) m
    v: np.ndarray  # (U, 3) m/s
    a: np.ndarray  # (U, 3) m/s^2, applied the step before (the jerk bound's reference)
    lead: LeaderReference | None  # the leader's reference on the guide path (None: no guide)
    frame: formation.FrameState  # the slot frame (virtual velocity rigid body, Eqs. 5-7)
    fold: ArmFold  # the arms' fold out of the weather cylinders
    history: ReferenceHistory  # the last references (their finite differences)

    @classmethod
    def start(cls, mission: Mission, starts: np.ndarray) -> LoopState:
        """At rest at the starts (U, 3) m, the frame along the guide path's first tangent (or,
        without it, from the leader's start to T)."""
        lead = None if mission.guide is None else LeaderReference.start(mission.guide)
        theta_max = mission.frame.theta_max if mission.remedies.frame_smoothing else math.pi / 2
        frame = formation.FrameState(*formation.angles_of(mission.tangent(lead), theta_max))
        p = starts.copy()
        zero = np.zeros_like(p)  # the UAVs start at rest, with no acceleration
        fold, history = ArmFold.unfolded(mission.arms), ReferenceHistory.at_rest(p.shape[0])
        return cls(p, zero, zero.copy(), lead, frame, fold, history)


COMPILED = True  # run()'s default loop: planner.compiled (numba) where it applies; False: numpy


def run(scenario, world, *, progress=None, compiled: bool | None = None) -> Trace:
    """Plan the scenario on ``world`` (a ``terrain.world.World``).

    compiled: the loop compiled (``planner.compiled``, numba) where it covers the mission's
    remedies (``planner.compiled.supports``; elsewhere, silently, this numpy loop), or this
    numpy loop, the reference (False); None takes ``COMPILED``.
    """
    m = Mission.of(scenario, world)
    prm, rem, dt, n_uav = m.params, m.remedies, m.params.dt, scenario.starts.shape[0]
    s = LoopState.start(m, scenario.starts)
    if COMPILED if compiled is None else compiled:
        from . import compiled as fast  # numba: imported only when used

        if fast.supports(m):
            return fast.run(scenario, world, m, scenario.starts, s.lead, s.frame, progress=progress)
    prox = Proximity(world, m.hard.clearance, n_uav, 1 + len(scenario.zones), prm.d_safe)
    n_max = math.ceil(prm.t_max / dt) + 1
    rec, every, events = Recorder(n_max, n_uav), max(1, n_max // 200), 0
    start_gap = max(float(np.linalg.norm(s.p[0] - m.target)), 1e-9)
    for k in range(n_max):
        wing = wingmen_references(s, m, dt)
        ref = np.vstack([m.target if s.lead is None else s.lead.point, wing.target])
        near = prox.update(s.p)  # at most one nearest query, all UAVs at once
        motion = reference_motion(s.history, ref, dt, prm.ff_tau)
        e = s.p - ref
        e_sat = fields.saturate(e, prm.d_att)
        cap = rem.repulsion_cap
        q, nearest_uav = potential_force(s.p, ref, e_sat, near, m.gains.g, prm, m.limits, cap=cap)
        w = s.v - motion.velocity if rem.feed_forward else s.v
        if rem.frozen_gain:
            ff = rem.feed_forward
            u = additional_force(
                e_sat, w, motion.velocity, motion.acceleration, m.gains, prm, feed_forward=ff
            )
        else:
            jac = functools.partial(force_jacobian_diagonal, s.p, e, near, prm, m.limits, cap)
            u = scheduled_force(q, e, w, jac, m.paper_steps, prm)
        a = constrained_acceleration(
            q, u, s.p, s.v, s.a, near, prm, m.limits, m.hard,
            governor=rem.speed_governor, jerk=rem.jerk_bound,
        )  # fmt: skip
        infl = under_influence(near.gaps, nearest_uav, wing.moved, prm, m.limits)
        rec.record(k, s.p, s.v, a, ref, np.vstack([ref[0], wing.raw]), infl)
        check_finite(a, s.p, k * dt)
        reached = leader_arrived(s.p[0], m.target, prm.arrive_tol)
        settled = mission_complete(s.lead, m.guide, reached, s.v, prm.settle_speed)
        if settled or k == n_max - 1:
            break
        p, v, n_events = integrate(s.p, s.v, a, near, dt, m.hard)
        events += n_events
        lead = s.lead
        if lead is not None:
            lag = wingmen_lag(ref, s.p, s.frame, wing.moved) if rem.formation_wait else 0.0
            err = float(np.linalg.norm(e[0])) if rem.formation_wait else 0.0
            lead = advance_leader_reference(lead, m.guide, dt, lag, err, prm)
        if rem.frame_smoothing:
            frame = formation.follow_leader(s.frame, v[0], m.tangent(lead), m.frame, dt)
        else:
            frame = formation.along_velocity(s.frame, v[0], prm.frame_speed_min)
        s = LoopState(p, v, a, lead, frame, wing.fold, motion.history)
        if progress is not None and k % every == 0:
            done = 1.0 - float(np.linalg.norm(p[0] - m.target)) / start_gap
            progress(min(1.0, max(0.0, done if lead is None else lead.s / m.guide.length)))
    if progress is not None:
        progress(1.0)
    return rec.trace(
        k + 1,
        dt,
        reached=reached,
        settled=settled,
        guide=m.guide,
        hard_events=events,
        queries=prox.queries,
        zone_queries=prox.zone_queries,
    )


def wingmen_references(s: LoopState, m: Mission, dt: float) -> WingmanTargets:
    """The wingmen's targets of this step: T*_i of Eq. 8 as they are, or (the
    ``target_relocation`` remedy) moved out of the obstacles' band (``targets.band_targets``;
    with ``[planner] fold_arms`` their arms folded, ``steering.wingman_targets``)."""
    if m.remedies.target_relocation and m.params.fold_arms:
        return wingman_targets(s.p[0], s.frame, s.fold, m.arms, m.space, dt)
    raw = formation.virtual_targets(s.p[0], s.frame, m.arms.slot)
    if m.remedies.target_relocation:
        space = m.space
        target, moved = targets.band_targets(
            raw,
            zones=space.zones,
            surface_height=space.surface_height,
            clearance=space.clearance,
            band=m.params.d_safe,
            lo=space.lo,
            hi=space.hi,
        )
        return WingmanTargets(target, raw, moved, s.fold)
    return WingmanTargets(raw, raw, np.zeros(raw.shape[0], bool), s.fold)


def under_influence(
    gaps: np.ndarray,
    nearest_uav: np.ndarray,
    moved: np.ndarray,
    params: PlannerParams,
    limits: Limits,
) -> np.ndarray:
    """(U,) bool: within d_safe of an obstacle (gaps (K, U) m); a wingman also within
    d_safe_uav of another UAV's separation (nearest_uav (U,) m, the distance to the nearest
    other UAV), or with its target moved out of an obstacle (moved (W,) bool)."""
    infl = (gaps < params.d_safe).any(axis=0)
    infl[1:] |= (nearest_uav[1:] - limits.separation < params.d_safe_uav) | moved
    return infl


def check_finite(a: np.ndarray, p: np.ndarray, time: float) -> None:
    """Raise ``LoopError`` for the first UAV whose acceleration a (U, 3) is not finite."""
    if not np.all(np.isfinite(a)):
        i = int(np.flatnonzero(~np.isfinite(a).all(axis=1))[0])
        raise LoopError("non-finite acceleration", i, time, p[i])


def leader_arrived(p_lead: np.ndarray, target: np.ndarray, tol: float) -> bool:
    """Whether the leader at p_lead (3,) m is within ``tol`` m of the mission target (3,)."""
    return bool(np.linalg.norm(p_lead - target) <= tol)


def mission_complete(
    lead: LeaderReference | None,
    guide: GuidePath | None,
    reached: bool,
    v: np.ndarray,
    settle_speed: float,
) -> bool:
    """The stop test: the leader's reference at the end of the guide path (if there is one),
    the leader at the target (``reached``) and every UAV slower than ``settle_speed`` m/s
    (v (U, 3))."""
    at_end = lead is None or lead.at_end(guide)
    return at_end and reached and bool(np.all(np.linalg.norm(v, axis=1) < settle_speed))
