"""The arms of the V: the wingmen on one ray from the leader, and how they fold.

``Arms`` groups the slots into arms (``targets.arms``) and holds the fold's limits; its
``record`` is what the compiled planner reads (``planner.kernel_fold``: the arm folding of
``[planner] fold_arms``; ``planner.kernel_frame``: the leader's reference on the guide path;
``planner.kernel``: the references' finite-difference motion, the feed-forward's input).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from contract.planning import PlannerParams

from . import targets


class ArmRecord(NamedTuple):
    """``Arms`` for numba: the slots (W, 3), each wingman's arm (W,), each arm's outermost
    wingman (A,), its length (A,) m and own half-angle (A,) rad, and the fold's limits."""

    slot: np.ndarray
    arm_of: np.ndarray
    outer: np.ndarray
    length: np.ndarray
    own: np.ndarray
    fold_min: float
    omega: float
    tip_speed: float
    tip_accel: float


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

    def record(self) -> ArmRecord:
        """The arms as the compiled planner reads them (``planner.kernel_fold``)."""
        n_w = self.slot.shape[0]
        arm_of = np.zeros(n_w, np.int64)
        for a, g in enumerate(self.groups):
            arm_of[g] = a
        outer = np.array([g[-1] for g in self.groups], np.int64)
        slot = np.ascontiguousarray(self.slot, dtype=float).reshape(-1, 3)
        floats = (np.ascontiguousarray(x, dtype=float) for x in (self.length, self.own))
        return ArmRecord(slot, arm_of, outer, *floats, self.fold_min, self.omega,
                         self.tip_speed, self.tip_accel)  # fmt: skip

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
