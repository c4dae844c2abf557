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
bounded angular acceleration (``planner.kernel_frame.follow_leader``, the ``frame_smoothing``
remedy), so T*_i never jumps and its velocity and
acceleration stay within what a wingman can fly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from contract.planning import FormationSpec, Limits, PlannerParams
from contract.slots import slot_offsets


def slots(spec: FormationSpec, n_wingmen: int) -> np.ndarray:
    """(W, 3) m, the slot of each wingman in the slot frame (x forward, y left, z up): the
    contract's definition (``contract.slots``), the same one the harness judges against."""
    return slot_offsets(spec, n_wingmen)


# The share of the margin between the cruise speed and the speed limit that a slot's extra
# speed r * rate may use when the frame turns; the other half is the wingman's own, to close
# in on its target and to react to the fields.
TURN_MARGIN_SHARE = 0.5


class FrameRecord(NamedTuple):
    """``FrameLimits`` for numba."""

    rate_max: float
    accel_max: float
    tau: float
    theta_max: float
    speed_min: float


@dataclass(frozen=True)
class FrameLimits:
    """How the slot frame may move (``planner.kernel_frame.follow_leader``)."""

    rate_max: float  # rad/s, of each angle (``frame_rate_max``)
    accel_max: float  # rad/s^2, of each angle
    tau: float  # s, time constant of the final approach to the desired angles
    theta_max: float  # rad, the largest inclination (that of the limits' v_v / v_h)
    speed_min: float  # m/s, below it the guide path's tangent blends into the direction

    def record(self) -> FrameRecord:
        """The limits as the compiled planner reads them (``planner.kernel_frame``)."""
        return FrameRecord(self.rate_max, self.accel_max, self.tau, self.theta_max, self.speed_min)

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


def frame_rate_max(
    slot: np.ndarray, v_h: float, v_v: float, cruise_fraction: float, *, cap: float
) -> float:
    """rad/s, the frame's rate bound: a slot's extra speed r * rate stays within
    TURN_MARGIN_SHARE of the margin between the cruise speed and the limit (horizontal and
    vertical alike), and the rate within ``cap`` rad/s (``[planner] frame_rate_cap``)."""
    r = float(np.max(np.linalg.norm(slot, axis=-1))) if len(slot) else 0.0
    margin = TURN_MARGIN_SHARE * (1.0 - cruise_fraction) * min(v_h, v_v)
    return min(cap, margin / max(r, 1.0))
