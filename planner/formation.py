"""The formation of Chen et al. 2014, Sec. 3: slots, the virtual velocity rigid body, virtual targets.

Slot frame (the virtual velocity rigid body, Eqs. 5-7): x forward along the leader's velocity,
y left (horizontal: no roll), z up, built from the yaw psi and the inclination theta of the
leader's velocity. Virtual target of wingman i (Eq. 8): T*_i = p_lead + R(psi, theta) S_i.

Herringbone slots (Fig. 2): wingmen alternate between the arms, wingman 1 on the right arm,
wingman 2 on the left, 3 right, 4 left, ...; the j-th on an arm sits j * spacing from the leader
along that arm, the arms angle_deg apart and symmetric about the backward axis. So wingman 1 is
right-front, 2 left-front, 3 right-rear, 4 left-rear.

The frame at rest and its smoothness (choices of ours; the paper leaves them open): the frame
follows the direction b = v_lead + max(0, v0 - |v_lead|) t, with t the direction in which the
leader's reference is about to move (the guide path's tangent at it: toward T at the start,
the last heading at the end), so it is defined when the leader is at rest and holds its last
heading after the leader stops. The frame's angles then follow b with a bounded rate and a
bounded angular acceleration (``FrameState.follow``), so T*_i never jumps and its velocity and
acceleration stay within what a wingman can fly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from contract.planning import FormationSpec, Limits, PlannerParams
from contract.slots import slot_offsets


def slots(spec: FormationSpec, n_wingmen: int) -> np.ndarray:
    """(W, 3) m, the slot of each wingman in the slot frame (x forward, y left, z up): the
    contract's definition (``contract.slots``), the same one the harness judges against."""
    return slot_offsets(spec, n_wingmen)


def rotation(psi: float, theta: float) -> np.ndarray:
    """(3, 3) R(psi, theta): columns are the slot frame's x, y, z axes in world ENU (Eqs. 5-7).

    psi: yaw of the leader's velocity from east, counter-clockwise; theta: its inclination above
    the horizontal; no roll (y stays horizontal).
    """
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(theta), math.sin(theta)
    return np.array([[ct * cp, -sp, -st * cp], [ct * sp, cp, -st * sp], [st, 0.0, ct]])


def frame_direction(v_lead: np.ndarray, tangent: np.ndarray, v0: float) -> np.ndarray:
    """(3,) the direction the frame follows: v + max(0, v0 - |v|) t (never zero if |t| = 1)."""
    speed = float(np.linalg.norm(v_lead))
    return v_lead + max(0.0, v0 - speed) * tangent


def angles_of(direction: np.ndarray, theta_max: float) -> tuple[float, float]:
    """(psi, theta) rad of a direction (3,), theta clipped to +-theta_max."""
    psi = math.atan2(direction[1], direction[0])
    theta = math.atan2(direction[2], math.hypot(direction[0], direction[1]))
    return psi, max(-theta_max, min(theta_max, theta))


def _wrap_angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class FrameState:
    """The slot frame's angles (rad) and their rates (rad/s)."""

    psi: float
    theta: float
    psi_rate: float = 0.0
    theta_rate: float = 0.0

    def follow(
        self,
        psi_des: float,
        theta_des: float,
        *,
        dt: float,
        rate_max: float,
        accel_max: float,
        tau: float,
    ) -> FrameState:
        """One step toward (psi_des, theta_des): |rate| <= rate_max, |d rate/dt| <= accel_max.

        The commanded rate is BRAKING_SHARE of the braking curve sqrt(2 a |d|) (so the frame
        stops on the desired angle without overshoot), capped by rate_max and by |d| / tau
        (tau s, the time constant of the final approach).
        """
        out = []
        for ang, rate, des, wrap in (
            (self.psi, self.psi_rate, psi_des, True),
            (self.theta, self.theta_rate, theta_des, False),
        ):
            d = _wrap_angle(des - ang) if wrap else des - ang
            cmd = math.copysign(
                min(rate_max, BRAKING_SHARE * math.sqrt(2.0 * accel_max * abs(d)), abs(d) / tau), d
            )
            rate = rate + max(-accel_max * dt, min(accel_max * dt, cmd - rate))
            rate = max(-rate_max, min(rate_max, rate))
            ang = ang + rate * dt
            out.append((_wrap_angle(ang) if wrap else ang, rate))
        return FrameState(out[0][0], out[1][0], out[0][1], out[1][1])


# The share of the braking curve the commanded rate follows: the rate reaches the curve only
# in steps of accel_max dt, so a command on the curve itself would brake a step late and
# overshoot; 0.8 leaves a fifth of the rate as headroom (a numerical margin, not a tuning).
BRAKING_SHARE = 0.8
# The share of the margin between the cruise speed and the speed limit that a slot's extra
# speed r * rate may use when the frame turns; the other half is the wingman's own, to close
# in on its target and to react to the fields.
TURN_MARGIN_SHARE = 0.5


@dataclass(frozen=True)
class FrameLimits:
    """How the slot frame may move (``follow_leader``)."""

    rate_max: float  # rad/s, of each angle (``frame_rate_max``)
    accel_max: float  # rad/s^2, of each angle
    tau: float  # s, time constant of the final approach to the desired angles
    theta_max: float  # rad, the largest inclination (that of the limits' v_v / v_h)
    speed_min: float  # m/s, below it the guide path's tangent blends into the direction

    @classmethod
    def of(cls, slot: np.ndarray, limits: Limits, params: PlannerParams) -> FrameLimits:
        """For slots (W, 3) m under the scenario's ``[limits]`` and ``[planner]``."""
        v_h, v_v = limits.v_horizontal, limits.v_vertical
        return cls(
            rate_max=frame_rate_max(
                slot, v_h, v_v, params.cruise_fraction, cap=params.frame_rate_cap
            ),
            accel_max=params.frame_accel,
            tau=params.frame_tau,
            theta_max=math.atan2(v_v, v_h),
            speed_min=params.frame_speed_min,
        )


def follow_leader(
    frame: FrameState, v_lead: np.ndarray, tangent: np.ndarray, limits: FrameLimits, dt: float
) -> FrameState:
    """One step of the slot frame toward the leader's direction of flight.

    The direction is ``frame_direction(v_lead, tangent, speed_min)``: the leader's velocity
    (3,) m/s, blended at low speed with the guide path's ``tangent`` (3,) at the leader's
    reference; its inclination is clipped to +-theta_max, and the frame follows it with
    ``FrameState.follow`` at the limits' rate and angular acceleration.
    """
    direction = frame_direction(v_lead, tangent, limits.speed_min)
    psi_des, theta_des = angles_of(direction, limits.theta_max)
    return frame.follow(
        psi_des,
        theta_des,
        dt=dt,
        rate_max=limits.rate_max,
        accel_max=limits.accel_max,
        tau=limits.tau,
    )


def along_velocity(frame: FrameState, v_lead: np.ndarray, speed_min: float) -> FrameState:
    """The slot frame as Eqs. 5-8 have it (no ``frame_smoothing``): along the leader's velocity
    v_lead (3,) m/s, yaw and inclination, no roll; below ``speed_min`` m/s it holds its last
    direction (``frame``), as the harness's rigid slots do."""
    if float(np.linalg.norm(v_lead)) < speed_min:
        return FrameState(frame.psi, frame.theta)
    return FrameState(*angles_of(v_lead, math.pi / 2.0))


def frame_rate_max(
    slot: np.ndarray, v_h: float, v_v: float, cruise_fraction: float, *, cap: float
) -> float:
    """rad/s, the frame's rate bound: a slot's extra speed r * rate stays within
    TURN_MARGIN_SHARE of the margin between the cruise speed and the limit (horizontal and
    vertical alike), and the rate within ``cap`` rad/s (``[planner] frame_rate_cap``)."""
    r = float(np.max(np.linalg.norm(slot, axis=-1))) if len(slot) else 0.0
    margin = TURN_MARGIN_SHARE * (1.0 - cruise_fraction) * min(v_h, v_v)
    return min(cap, margin / max(r, 1.0))


def virtual_targets(p_lead: np.ndarray, frame: FrameState, slot: np.ndarray) -> np.ndarray:
    """Eq. 8: T*_i = p_lead + R(psi, theta) S_i. p_lead (3,), slot (W, 3). Returns (W, 3) m."""
    return p_lead + slot @ rotation(frame.psi, frame.theta).T
