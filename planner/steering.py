"""The references of one step: the point each UAV is steered to, and how that point moves.

- The leader's reference (``LeaderReference``): a point running along the guide path
  (``planner.guide``, the dead-zone remedy) at the path's speed cap, slowed while the leader
  lags it or while a wingman is behind its slot, so the formation forms before the group
  cruises (``advance_leader_reference``).
- The wingmen's references (``wingman_targets``): the virtual targets T*_i of Eq. 8 on the
  slot frame, their arm folded out of the weather cylinders by a second-order follower with
  bounded speed and acceleration of its tip (``follow_fold``; ``[planner] fold_*``), then
  moved out of the domes,
  above the terrain and into the box (``planner.targets``, Remark 1).
- The references' velocity and acceleration (``reference_motion``): finite differences of the
  reference, the acceleration low-passed (``[planner] ff_tau``); the additional force's
  feed-forward.

Frame: world ENU, metres; arrays with the UAV axis first (row 0 the leader).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from contract.planning import PlannerParams

from . import formation, targets
from .guide import GuidePath


@dataclass(frozen=True)
class LeaderReference:
    """The leader's reference: a point at arc length ``s`` on the guide path."""

    s: float  # m, arc length along the guide path
    speed: float  # m/s, ds/dt
    point: np.ndarray  # (3,) m, the guide path's point at s
    tangent: np.ndarray  # (3,) unit, the guide path's direction at s

    @classmethod
    def start(cls, guide: GuidePath) -> LeaderReference:
        """At rest at the start of the guide path."""
        point, tangent, _ = guide.at(0.0)
        return cls(0.0, 0.0, point, tangent)

    def at_end(self, guide: GuidePath) -> bool:
        """Whether the reference has reached the end of the path (the mission target)."""
        return self.s >= guide.length - 1e-9


def ramp_down(x: float, x0: float) -> float:
    """1 for x <= x0/2, falling linearly to 0 at x = x0."""
    return min(1.0, max(0.0, 2.0 - 2.0 * x / x0))


def wingmen_lag(
    ref: np.ndarray, p: np.ndarray, frame: formation.FrameState, moved: np.ndarray
) -> float:
    """m, the farthest any wingman is behind its reference along the frame's horizontal
    forward axis (0 for a wingman whose target was moved out of an obstacle, and with no
    wingmen). ref, p (U, 3) with row 0 the leader; moved (W,) bool."""
    fwd = formation.rotation(frame.psi, 0.0)[:, 0]
    lag = (ref[1:] - p[1:]) @ fwd
    lag = np.where(moved, 0.0, lag)
    return float(lag.max()) if lag.size else 0.0


def advance_leader_reference(
    lead: LeaderReference,
    guide: GuidePath,
    dt: float,
    wingman_lag: float,
    leader_error: float,
    params: PlannerParams,
) -> LeaderReference:
    """One step of the leader's reference along the guide path.

    It moves by speed dt (not past the end); its speed then changes by at most ref_accel dt
    toward the path's cap times ``ramp_down(wingman_lag, wait_lag)`` (the formation forms before
    the group cruises) times ``ramp_down(leader_error, leash)`` (the leader's own lag |p_0 - r_0|
    m), never above the cap; at the end of the path it stops.
    """
    wait = ramp_down(wingman_lag, params.wait_lag)
    leash = ramp_down(leader_error, params.leash)
    s_next = min(lead.s + lead.speed * dt, guide.length)
    point, tangent, cap = guide.at(s_next)
    speed, dv = lead.speed, params.ref_accel * dt
    speed = min(cap, max(speed - dv, min(speed + dv, cap * wait * leash)))
    moved = LeaderReference(s_next, speed, point, tangent)
    return LeaderReference(s_next, 0.0, point, tangent) if moved.at_end(guide) else moved


@dataclass(frozen=True)
class Arms:
    """The arms of the V (``targets.arms``: the wingmen on one ray from the leader) and how
    they fold out of the weather cylinders (``[planner] fold_*``)."""

    slot: np.ndarray  # (W, 3) m, the slots in the slot frame (``formation.slots``)
    groups: list[np.ndarray]  # A arrays of wingman indices, each from the leader outward
    length: np.ndarray  # (A,) m, horizontal distance of each arm's outermost slot (>= 1)
    own: np.ndarray  # (A,) rad, each arm's unfolded half-angle from the backward axis
    fold_min: float  # rad, the farthest an arm folds (from the backward axis; < 0: past it)
    omega: float  # rad/s, bandwidth of the fold's follower
    tip_speed: float  # m/s, the outermost slot's largest speed while folding
    tip_accel: float  # m/s^2, and its largest acceleration

    @classmethod
    def of(cls, slot: np.ndarray, params: PlannerParams) -> Arms:
        """For slots (W, 3) m, with the fold of the scenario's ``[planner]``."""
        groups = targets.arms(slot)
        length = np.array([max(np.hypot(*slot[g[-1], :2]), 1.0) for g in groups])
        return cls(
            slot,
            groups,
            length,
            targets.arm_angles(slot, groups),
            fold_min=math.radians(params.fold_min_deg),
            omega=params.fold_omega,
            tip_speed=params.fold_speed,
            tip_accel=params.fold_accel,
        )


@dataclass(frozen=True)
class ArmFold:
    """The arms' fold: each arm's half-angle (A,) rad and its rate (A,) rad/s."""

    angle: np.ndarray
    rate: np.ndarray

    @classmethod
    def unfolded(cls, arms: Arms) -> ArmFold:
        return cls(arms.own.copy(), np.zeros_like(arms.own))


def follow_fold(fold: ArmFold, want: np.ndarray, arms: Arms, dt: float) -> ArmFold:
    """One step of the second-order follower of the fold toward the wanted angles (A,) rad.

    Bandwidth ``arms.omega``, critically damped; the tip of each arm (at ``arms.length``)
    moves with at most ``arms.tip_speed`` and ``arms.tip_accel``. Once the arms want their
    own angles and have settled within 1e-6 rad (and rad/s) of them, they are set to them
    exactly (unfolded).
    """
    omega, tip_accel, tip_speed = arms.omega, arms.tip_accel, arms.tip_speed
    acc = np.clip(
        omega**2 * (want - fold.angle) - 2.0 * omega * fold.rate,
        -tip_accel / arms.length,
        tip_accel / arms.length,
    )
    rate = np.clip(fold.rate + dt * acc, -tip_speed / arms.length, tip_speed / arms.length)
    angle = fold.angle + dt * rate
    if (
        np.array_equal(want, arms.own)
        and np.all(np.abs(angle - arms.own) < 1e-6)
        and np.all(np.abs(rate) < 1e-6)
    ):
        return ArmFold.unfolded(arms)
    return ArmFold(angle, rate)


@dataclass(frozen=True)
class TargetSpace:
    """Where the wingmen's targets may lie (``targets.place_targets``)."""

    zones: targets.ZoneSolids  # the world's zones
    surface_height: Callable[[np.ndarray], np.ndarray]  # (..., 2) m -> (...,) m, the terrain
    clearance: float  # m, above the terrain
    margin: float  # m, kept from the zones and above terrain + clearance (target_margin)
    lo: np.ndarray  # (3,) m, the box less its margin (box_margin)
    hi: np.ndarray  # (3,) m


@dataclass(frozen=True)
class WingmanTargets:
    """The wingmen's references of one step (W wingmen)."""

    target: np.ndarray  # (W, 3) m, where each wingman is steered to
    raw: np.ndarray  # (W, 3) m, T*_i of Eq. 8 before it was moved out of obstacles
    moved: np.ndarray  # (W,) bool, target differs from T*_i by more than targets.MOVED_TOL
    fold: ArmFold  # the arms' fold after this step


def wingman_targets(
    p_lead: np.ndarray,
    frame: formation.FrameState,
    fold: ArmFold,
    arms: Arms,
    space: TargetSpace,
    dt: float,
) -> WingmanTargets:
    """The wingmen's targets for the leader at p_lead (3,) m and the slot frame ``frame``.

    The fold follows (``follow_fold``) the angles ``targets.fold_arms`` wants (each arm clear
    of the weather cylinders by ``space.margin``), and the folded virtual targets are placed
    out of the domes, above terrain + clearance + margin and inside the box
    (``targets.place_targets``).
    """
    rot = formation.rotation(frame.psi, frame.theta)
    want = targets.fold_arms(
        space.zones,
        p_lead,
        rot,
        arms.slot,
        arms.groups,
        space.margin,
        fold.angle,
        fold_min=arms.fold_min,
    )
    fold = follow_fold(fold, want, arms, dt)
    raw = formation.virtual_targets(p_lead, frame, arms.slot)  # T*_i of Eq. 8
    target, moved = targets.place_targets(
        p_lead,
        targets.folded_slots(arms.slot, arms.groups, fold.angle) @ rot.T,
        raw,
        zones=space.zones,
        surface_height=space.surface_height,
        clearance=space.clearance,
        margin=space.margin,
        lo=space.lo,
        hi=space.hi,
    )
    return WingmanTargets(target, raw, moved, fold)


@dataclass(frozen=True)
class ReferenceHistory:
    """The references of the last two steps and the low-passed acceleration (U, 3) each."""

    last: np.ndarray | None  # m, r(k-1); None before the first step
    before: np.ndarray | None  # m, r(k-2)
    acceleration: np.ndarray  # m/s^2, the low-passed finite-difference acceleration

    @classmethod
    def at_rest(cls, n_uav: int) -> ReferenceHistory:
        """Before the first step: the first reference counts as having been there at rest."""
        return cls(None, None, np.zeros((n_uav, 3)))


@dataclass(frozen=True)
class ReferenceMotion:
    """The references' velocity and (low-passed) acceleration at step k (U, 3) each."""

    velocity: np.ndarray  # m/s
    acceleration: np.ndarray  # m/s^2
    history: ReferenceHistory  # to hand to the next step


def reference_motion(
    history: ReferenceHistory, ref: np.ndarray, dt: float, tau: float
) -> ReferenceMotion:
    """Velocity and acceleration of the references ref (U, 3) m from finite differences.

    The second difference (r(k) - 2 r(k-1) + r(k-2)) / dt^2 is low-passed with time constant
    tau s (a first-order filter, blend dt / (tau + dt)); the velocity is the backward
    difference plus dt/2 of that acceleration (the velocity at the step's middle carried on).
    """
    last = ref if history.last is None else history.last
    before = ref if history.before is None else history.before
    blend = dt / (tau + dt)
    acc_fd = (ref - 2.0 * last + before) / (dt * dt)
    acc = history.acceleration + blend * (acc_fd - history.acceleration)
    velocity = (ref - last) / dt + 0.5 * dt * acc
    return ReferenceMotion(velocity, acc, ReferenceHistory(ref, last, acc))
