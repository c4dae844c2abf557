"""Parameters of the planner: the ``[formation]``, ``[limits]`` and ``[planner]`` tables.

Pure data, validated once by the scenario loader (``contract.scenario``): field metadata states
each key's unit and physical range (``contract.ranges``) and the "ordered" pairs. The coefficients are those of the method of
Chen et al. 2014: its potential fields (Sec. 2.1) and its optimal control (Eqs. 3, 9-26).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

from .ranges import (
    ACCEL,
    COORD,
    DISTANCE,
    DURATION,
    LENGTH,
    MAX_LENGTH,
    SPEED,
    WAIT,
    Range,
)
from .remedies import Remedies

# The ranges of the keys of these tables that are theirs alone (contract.ranges has the shared
# ones). The field coefficients have no physical bound of their own: theirs keep the forces
# finite over every length of the frame.
V_ANGLE = Range("deg", "the angle between two arms of a V", gt=0.0, lt=180.0)
# factor: the planner's 20 m-scale lengths (REFERENCE_SEPARATION) stay within MAX_LENGTH
SCALE = Range("factor", "20 m scaled to at most 1e7 m", gt=0.0, le=MAX_LENGTH / 20.0)
PLAN_DT = Range(
    "s", "a plan sampled more coarsely than every 10 s misses a multirotor's turns", gt=0.0, le=10.0
)
DRAG = Range("1/s", "a drag time constant 1/kz under 10 ms is no air's", ge=0.0, le=100.0)
FIELD_K = Range("m^2/s^2", "sqrt(k), a speed, of at most 1e5 m/s", gt=0.0, le=1.0e10)
FIELD_L = Range("1/m^2", "a decay length 1/sqrt(2 l) of at least 7 mm", gt=0.0, le=1.0e4)
ATTRACTION = Range("1/s^2", "a natural frequency sqrt(2 k) of at most 141 rad/s", gt=0.0, le=1.0e4)
_WEIGHTS = "only beta / alpha matters: 1e-12 ... 1e12 keeps it within double precision"
ALPHA = Range("1/m^2", _WEIGHTS, ge=1.0e-12, le=1.0e12)
BETA = Range("s^4/m^2", _WEIGHTS, ge=1.0e-12, le=1.0e12)
JERK = Range(
    "m/s^3", "300 m/s^2 built up within 3 ms: no rotor's thrust changes faster", gt=0.0, le=1.0e5
)
CRUISE = Range("fraction", "a share of the speed limits", gt=0.0, le=1.0)
TURN_RATE = Range(
    "rad/s", "racing quadrotors turn at up to about 35 rad/s (2000 deg/s)", gt=0.0, le=100.0
)
TURN_ACCEL = Range("rad/s^2", "100 rad/s reached within 10 ms", gt=0.0, le=1.0e4)
BAND_SHARE = Range("fraction", "a share of a length or a thrust", gt=0.0, le=1.0)
FOLD_ANGLE = Range("deg", "a fold at most a right angle either way", ge=-90.0, lt=90.0)


@dataclass(frozen=True)
class FormationSpec:
    """``[formation]``: slots of the wingmen in the leader's virtual velocity frame.

    Frame of the slots: x forward along the leader's velocity, y left, z up (Chen et al. 2014,
    Eqs. 5-8).
    "herringbone": the V of the paper's Fig. 2, wingmen alternating left and right arms, each
    arm ``spacing`` apart, the arms ``angle_deg`` apart. "custom": ``slots`` given explicitly.
    """

    shape: Literal["herringbone", "custom"] = "herringbone"  # the paper's V, or slots as given
    # the distance between neighbours on an arm of the V
    spacing: float = field(default=200.0, metadata={"range": LENGTH})
    # the angle between the V's arms
    angle_deg: float = field(default=120.0, metadata={"range": V_ANGLE})
    # one [x, y, z] offset from the leader per wingman, in slot order, in the slot frame;
    # shape = "custom" only (and needed there)
    slots: tuple[tuple[float, float, float], ...] | None = field(
        default=None, metadata={"range": COORD}
    )


@dataclass(frozen=True)
class Limits:
    """``[limits]``: performance bounds of every UAV (paper Sec. 6.1, 7.1)."""

    v_horizontal: float = field(default=10.0, metadata={"range": SPEED})  # largest horiz. speed
    v_vertical: float = field(default=5.0, metadata={"range": SPEED})  # largest vertical speed
    # largest horizontal acceleration
    a_horizontal: float = field(default=10.0, metadata={"range": ACCEL})
    # largest vertical acceleration
    a_vertical: float = field(default=10.0, metadata={"range": ACCEL})
    # the inter-UAV safe radius: no two UAVs closer, once they have been this far apart
    separation: float = field(default=20.0, metadata={"range": LENGTH})


@dataclass(frozen=True)
class PlannerParams:
    """``[planner]``: time step and the field and cost coefficients (Chen et al. 2014).

    Groups: the point-mass model (Eq. 1), the potential fields (Sec. 2.1), the cost and the
    Riccati horizon (Eqs. 3, 9-26), the smoothness of the command, the mission logic (cruise,
    waiting for the wingmen, the virtual velocity frame of Eqs. 5-8), the folding of the V's
    arms out of weather cylinders (Remark 1) and the global guide path (our dead-zone remedy,
    see ``planner.guide``). Every default is tuned on the paper's two scenarios. The numerical
    internals of the methods (search resolutions, tolerances) are module constants of
    ``planner``, each with the reason for its value.
    """

    # "paper": the method as printed in Chen et al. 2014, nothing added; "uavform": the paper's
    # method with the remedies switched on in [planner.remedies]
    method: Literal["paper", "uavform"] = "uavform"
    remedies: Remedies = field(default_factory=Remedies)  # the switches, read by "uavform" only

    # The lengths below are those of a formation whose separation is REFERENCE_SEPARATION
    # (20 m, the paper's): the planner multiplies each by length_scale (SCALED says which and
    # how; the field strengths follow, so the peak forces stay the same).

    # multiplies the planner's lengths (SCALED: d_safe, d_att, grid_xy, ...; the field
    # strengths follow); None: [limits] separation / 20 m, so a 300 m world with 5 m separation
    # gets a quarter of every range; 1: the values as written
    length_scale: float | None = field(default=None, metadata={"range": SCALE})
    dt: float = field(default=0.1, metadata={"range": PLAN_DT})  # planner time step; at most t_max
    # the plan fails if not done by then
    t_max: float = field(default=4000.0, metadata={"range": DURATION})

    # Point-mass model, Eq. 1: a = q + u - kz v.
    kz: float = field(default=0.02, metadata={"range": DRAG})  # the drag coefficient kz of Eq. 1

    # Repulsion of terrain and zones (Sec. 2.1): F = 2 k_rep l_rep d exp(-l_rep d^2) along the
    # outward normal, d the gap to the obstacle (to terrain + clearance for the terrain), acting
    # for d < d_safe. Peak at A = 1/sqrt(2 l_rep) = 20 m, of 0.607 k_rep / A = 8 m/s^2.

    # strength of the obstacles' repulsion (k_phi)
    k_rep: float = field(default=264.0, metadata={"range": FIELD_K})
    # descent_cap: the share of the hover thrust a descent keeps (its rotors turning, its
    # attitude held): the downward acceleration is at most g (1 - this)
    descent_margin: float = field(default=0.3, metadata={"range": BAND_SHARE})
    # goal_aware: the obstacles' repulsion on a UAV fades within this distance of its reference
    goal_radius: float = field(default=20.0, metadata={"range": LENGTH})
    # goal_aware: a wingman's target is moved out of an obstacle's way (target_relocation) only
    # while its slot lies within this share of d_safe of it, not the whole d_safe: its
    # repulsion faded at its target, the wingman flies its own slot through the rest of the band
    # and is on it as the band (and the scorer's exclusion) ends
    relocation_share: float = field(default=0.5, metadata={"range": BAND_SHARE})
    # decay of the obstacles' repulsion (l_phi)
    l_rep: float = field(default=1.25e-3, metadata={"range": FIELD_L})
    # range of the obstacles' repulsion
    d_safe: float = field(default=80.0, metadata={"range": LENGTH})

    # Inter-UAV repulsion (Sec. 3.3), on wingmen only, same form in the gap d = |p_i - p_j| -
    # separation, acting for d < d_safe_uav. Peak at A = 10 m, of 8 m/s^2.

    # strength of the inter-UAV repulsion
    k_rep_uav: float = field(default=132.0, metadata={"range": FIELD_K})
    # decay of the inter-UAV repulsion
    l_rep_uav: float = field(default=5.0e-3, metadata={"range": FIELD_L})
    # range of the inter-UAV repulsion, beyond the separation
    d_safe_uav: float = field(default=40.0, metadata={"range": LENGTH})

    # Attraction: F = 2 k_att (T - p) within d_att of the target, constant magnitude
    # 2 k_att d_att (conic) outside it (our choice: the paper's formula is garbled). With the
    # Riccati gain a far UAV closes in at about d_att / horizon = 8 m/s (riccati.approach_speed).

    # strength of the attraction (k_y)
    k_att: float = field(default=2.0e-3, metadata={"range": ATTRACTION})
    # the attraction's quadratic-to-conic radius
    d_att: float = field(default=80.0, metadata={"range": LENGTH})

    # Cost of Eq. 3 and its Riccati solution (Eqs. 9-26): receding horizon of `horizon` seconds
    # with the terminal condition p(n) = target (hard, as a terminal weight), G frozen. Only
    # beta / alpha matters: the larger, the gentler the additional force (more APF-like).

    # cost weight of |p(k+1) - p(k)|^2
    alpha: float = field(default=1.0, metadata={"range": ALPHA})
    beta: float = field(default=0.05, metadata={"range": BETA})  # cost weight of |u(k)|^2
    # the Riccati horizon n dt of the frozen gain (frozen_gain)
    horizon: float = field(default=10.0, metadata={"range": DURATION})
    # per-axis bound of the additional control force (Eq. 24)
    u_max: float = field(default=2.5, metadata={"range": ACCEL})
    # the receding horizon of the paper's state-dependent gain (no frozen_gain), with
    # P(n)^-1 = 0 at its end (planner.gain_schedule): it sets the position gain where the field
    # is weak, about 0.44 s^-1 / horizon (doubling it halves that gain; the velocity gain moves
    # by < 0.2 %; tests/test_gain_schedule.py)
    paper_horizon: float = field(default=800.0, metadata={"range": DURATION})

    # Smoothness of the command (planner.dynamics) and of the references' feed-forward
    # (planner.steering.reference_motion): the speed approaches a limit exponentially instead
    # of hitting the hard clip; the finite-difference acceleration of the references is
    # low-passed (0: not filtered).

    # per-axis bound of the command's rate of change (jerk_bound)
    jerk_max: float = field(default=5.0, metadata={"range": JERK})
    # time constant of the speed's approach to its limit (speed_governor)
    speed_tau: float = field(default=1.0, metadata={"range": DURATION})
    # time constant of the low-pass on the references' acceleration (feed_forward; 0: none)
    ff_tau: float = field(default=0.3, metadata={"range": WAIT})

    # Mission logic: the leader's reference runs along the guide path at a fraction of the
    # limits, slows while it lags or while a wingman is behind its slot, and stops at T.

    # the leader's reference cruises at this share of the speed limits
    cruise_fraction: float = field(default=0.5, metadata={"range": CRUISE})
    # how fast the leader's reference changes its speed
    ref_accel: float = field(default=0.1, metadata={"range": ACCEL})
    # the leader's own lag behind its reference: from half of it the reference slows, at it
    # the reference halts (formation_wait)
    leash: float = field(default=15.0, metadata={"range": LENGTH})
    # the farthest wingman's lag behind its slot: from half of it the leader's reference
    # slows, at it the reference halts (formation_wait)
    wait_lag: float = field(default=150.0, metadata={"range": LENGTH})
    # below this leader speed the slot frame holds its last direction (frame_smoothing:
    # blends in the guide path's tangent)
    frame_speed_min: float = field(default=1.0, metadata={"range": SPEED})
    # the slot frame's largest angular acceleration (frame_smoothing)
    frame_accel: float = field(default=2.0e-4, metadata={"range": TURN_ACCEL})
    # the slot frame's rate never exceeds this (frame_smoothing; a small formation's
    # bound, a large one's is set by its slots' extra speed, planner.formation.frame_rate_max)
    frame_rate_cap: float = field(default=0.2, metadata={"range": TURN_RATE})
    # frame's final approach (smoothing)
    frame_tau: float = field(default=20.0, metadata={"range": DURATION})
    # how far moved virtual targets keep from zones and above terrain + clearance: d_safe +
    # the 20 m of planner.targets.soft_floor, so a wingman at its target feels no repulsion
    target_margin: float = field(default=100.0, metadata={"range": DISTANCE})
    # -, the relocation of target_relocation: false (default) moves a target only while its slot
    # lies within d_safe of an obstacle (planner.targets.band_targets); true folds whole arms
    # past weather cylinders and keeps moved targets target_margin away (targets.fold_arms)
    fold_arms: bool = False
    # targets kept this far inside the box: room for a wingman's overshoot of its clamped
    # target, so that it never meets the box's hard envelope (or the last resort's projection,
    # planner.constraints) at the wall
    box_margin: float = field(default=1.25, metadata={"range": DISTANCE})

    # Arm folding (planner.targets.fold_arms, Remark 1): an arm of the V that would cut into a
    # weather cylinder folds back toward the leader's wake, at most to fold_min_deg from the
    # backward axis (negative: past it, onto the other side; the default is 30 deg short of
    # the herringbone's other arm), following with a critically damped second-order response
    # of bandwidth fold_omega whose outermost slot moves with at most fold_speed, fold_accel.

    # bandwidth of an arm's fold (fold_arms)
    fold_omega: float = field(default=0.5, metadata={"range": TURN_RATE})
    # top speed of a folding arm's outermost slot (fold_arms)
    fold_speed: float = field(default=4.0, metadata={"range": SPEED})
    # top acceleration of a folding arm's outermost slot (fold_arms)
    fold_accel: float = field(default=0.5, metadata={"range": ACCEL})
    # the farthest an arm folds, from the backward axis (negative: past it; fold_arms)
    fold_min_deg: float = field(default=-30.0, metadata={"range": FOLD_ANGLE})

    # Global guide path (planner.guide): Dijkstra on a 3-D grid, then string pulling; the
    # margin is halved until a path exists (narrow passages).

    # the guide grid's horizontal cell
    grid_xy: float = field(default=50.0, metadata={"range": LENGTH})
    grid_z: float = field(
        default=25.0, metadata={"range": LENGTH}
    )  # the guide grid's vertical cell
    # the guide path's gap to obstacles; None: d_safe + the formation's reach (its largest
    # slot distance), so that the whole rigid formation passes clear of the repulsion bands
    # where there is room
    guide_margin: float | None = field(default=None, metadata={"range": DISTANCE})
    # -, slow the leader's reference in the guide path's turns so that the outermost slot of the
    # rigid formation stays within 80 % of the speed limits (planner.guide.turn_cap)
    turn_slowdown: bool = True
    # radius of the arcs at the guide path's corners
    guide_radius: float = field(default=300.0, metadata={"range": LENGTH})

    # Ends of the mission.

    # the plan ends once the leader has arrived and every UAV is slower than this
    settle_speed: float = field(default=0.05, metadata={"range": SPEED})
    arrive_tol: float = field(
        default=1.0, metadata={"range": LENGTH}
    )  # the leader arrives this close
    # The planner's own "in its slot" test (Plan.formed_time; the harness scores with its own
    # [bounds] formed_within and formed_hold instead).

    # a wingman is in its slot this close to its target (Plan.formed_time)
    settle_tol: float = field(default=0.1, metadata={"range": LENGTH})
    # ... for this long (Plan.formed_time)
    settle_hold: float = field(default=20.0, metadata={"range": WAIT})

    def at_scale(self, limits: Limits) -> PlannerParams:
        """These parameters with the lengths of SCALED multiplied by ``length_scale`` (None:
        separation / REFERENCE_SEPARATION) and ``length_scale`` set to 1 (what the planner
        reads; ``scale_of`` the factor)."""
        k = scale_of(self, limits)
        if k == 1.0:
            return self
        changes = {
            name: getattr(self, name) * k**power
            for name, power in SCALED.items()
            if getattr(self, name) is not None
        }
        return dataclasses.replace(self, length_scale=1.0, **changes)

    @property
    def active(self) -> Remedies:
        """The remedies in force: none for ``method = "paper"``, else ``remedies``."""
        return Remedies.none() if self.method == "paper" else self.remedies


# m: the separation the [planner] lengths are written for (the paper's safe radius, Sec. 3.3)
REFERENCE_SEPARATION = 20.0
# The [planner] fields scaled by length_scale, with the power of the scale: lengths 1; the
# repulsion's l 1/m^2 -2 and k m^2/s^2 1 (its peak 0.607 k sqrt(2 l) m/s^2 stays the same); the
# attraction's k_att -1 (its far pull 2 k_att d_att m/s^2 stays the same); the reference's
# acceleration -1 (it reaches the cruise speed in a distance that scales).
SCALED = {
    "k_rep": 1,
    "l_rep": -2,
    "d_safe": 1,
    "k_rep_uav": 1,
    "l_rep_uav": -2,
    "d_safe_uav": 1,
    "k_att": -1,
    "d_att": 1,
    "ref_accel": -1,
    "leash": 1,
    "wait_lag": 1,
    "target_margin": 1,
    "box_margin": 1,
    "grid_xy": 1,
    "grid_z": 1,
    "guide_margin": 1,
    "guide_radius": 1,
    "arrive_tol": 1,
    "settle_tol": 1,
    "goal_radius": 1,
}


def scale_of(params: PlannerParams, limits: Limits) -> float:
    """The factor of the [planner] lengths: length_scale, or separation / 20 m."""
    if params.length_scale is not None:
        return params.length_scale
    return limits.separation / REFERENCE_SEPARATION
