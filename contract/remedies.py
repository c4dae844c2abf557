"""``[planner.remedies]``: the switches of ``method = "uavform"``, each an addition to the
paper's method (``contract.planning.PlannerParams.remedies``; docs/method.md has each one's
measured effect)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Remedies"]


@dataclass(frozen=True)
class Remedies:
    """``[planner.remedies]``: the additions of ``method = "uavform"`` to the paper's method.

    Each is a switch (true: on). With every one off, ``uavform`` plans exactly what
    ``method = "paper"`` plans (Chen et al. 2014 as printed); ``method = "paper"`` ignores
    this table. Every default but ``frame_smoothing`` is on. What each one replaces:

    - ``guide_path``: the leader is attracted to a point running along a global guide path
      (``planner.guide``, the dead-zone remedy) instead of straight to the target T.
    - ``formation_wait``: that point slows while the leader lags it or a wingman is behind its
      slot (needs ``guide_path``).
    - ``target_relocation``: a wingman's virtual target T*_i is moved out of the obstacles and
      into the box, its arm of the V folded out of weather cylinders (Remark 1), instead of
      left where Eq. 8 puts it (repulsion and attraction then fight, as the paper says).
    - ``feed_forward``: the additional force adds the reference's acceleration and the drag at
      its velocity (a moving target's motion), instead of seeing only the error.
    - ``speed_governor``: the speed approaches its limit exponentially (``speed_tau``) instead
      of being clipped at it.
    - ``jerk_bound``: the command's change per step is bounded (``jerk_max``).
    - ``repulsion_cap``: below A = 1/sqrt(2 l) the repulsion is held at its peak, instead of
      the paper's exponential field that weakens to 0 at the obstacle.
    - ``slot_equilibrium``: a pair of UAVs repel each other only inside their designed
      distance (their slots' distance), by the paper's field less its value there, instead of
      the field of Sec. 3.3 out to separation + ``d_safe_uav``, which pushes wingmen whose slots
      lie inside that range off their slots for the whole mission (a steady bias).
    - ``widest_passage``: where the guide margin leaves no path, the guide path keeps the
      largest margin that has one no more than 5 % longer (bisected: through the middle of a
      gate, not round a ridge's farther saddle), instead of the
      first halving of it that has one (a path along one side of the gate, the slots of that
      side in the cylinders).
    - ``descent_cap``: the plan's downward acceleration is at most g (1 - ``descent_margin``),
      besides ``[limits] a_vertical``, instead of ``a_vertical`` alone: the paper's 10 m/s^2 is
      more than g, more than a quadrotor can give downward (its rotors would stop: a wingman
      flipped at 486 s under a ceiling when its rotors fell to 1-40 rad/s).
    - ``goal_aware``: the obstacles' repulsion on a UAV fades as (|p - r| / ``goal_radius``)^2
      within ``goal_radius`` of its own reference r (Ge and Cui 2000, the goals non-reachable
      with obstacles nearby problem), instead of acting in full there: a target inside the
      repulsion band is reached, and a wingman whose target was moved out of an obstacle's
      way sits on it instead of the repulsion's equilibrium beside it.
    - ``frozen_gain``: the Riccati gain is one constant gain (G frozen at the quadratic
      attraction, horizon ``horizon``, the error saturated at d_att), instead of the paper's
      state-dependent G(k) of the whole potential force, recomputed every step
      (``planner.gain_schedule``, horizon ``paper_horizon``).
    - ``frame_smoothing``: the slot frame turns with bounded rate and angular acceleration,
      blended with the guide path's tangent at low speed, instead of lying along the
      leader's velocity (held below ``frame_speed_min``) as Eqs. 5-8 have it. Off by default:
      the guide path is smooth and slows in turns (``turn_slowdown``), so the rigid frame of
      Eqs. 5-8 is flyable, and it is the frame the harness scores against.
    """

    guide_path: bool = True
    formation_wait: bool = True
    target_relocation: bool = True
    feed_forward: bool = True
    speed_governor: bool = True
    jerk_bound: bool = True
    repulsion_cap: bool = True
    slot_equilibrium: bool = True
    goal_aware: bool = True
    widest_passage: bool = True
    descent_cap: bool = True
    frozen_gain: bool = True
    frame_smoothing: bool = False

    @classmethod
    def all(cls) -> Remedies:
        """Every remedy on."""
        return cls(**{f: True for f in cls.__dataclass_fields__})

    @classmethod
    def none(cls) -> Remedies:
        """Every remedy off: the paper's method."""
        return cls(**{f: False for f in cls.__dataclass_fields__})
