"""What a plan prepares once and the compiled loop reads: ``Mission`` (``Mission.of(scenario,
world)``: the guide path, the slots and arms, the gains, the frame's limits, the hard bounds) and
its typed record ``Mission.record`` (``planner.kernel_layout.StepParams``); ``HardBounds``, where
the hard constraints stand. ``planner.core.run`` plans with it (``planner.compiled``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from contract.planning import Limits, PlannerParams, Remedies

from . import formation
from .guide import GuidePath, build_guide
from .kernel_layout import StepParams
from .riccati import Gains, receding_gains
from .steering import Arms

__all__ = ["HardBounds", "HardRecord", "Mission"]


@dataclass(frozen=True)
class Mission:
    """What every step reads and none changes: the scenario's mission, prepared once."""

    params: PlannerParams
    remedies: Remedies  # the remedies in force (none for method = "paper")
    limits: Limits
    target: np.ndarray  # (3,) m, the mission target T
    guide: GuidePath | None  # the leader's global path (the guide_path remedy), or None
    arms: Arms  # the slots and the arms of the V
    space_lo: np.ndarray  # (3,) m, the box less box_margin: where the wingmen's targets may lie
    space_hi: np.ndarray  # (3,) m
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
                widest=rem.widest_passage,
            )
        )
        floor = 1.0 / math.sqrt(2.0 * prm.l_rep)  # A: the UAVs stay outside it (docs/method.md)
        return cls(
            params=prm,
            remedies=rem,
            limits=lim,
            target=target,
            guide=guide,
            arms=Arms.of(slot, prm),
            space_lo=lo + prm.box_margin,
            space_hi=hi - prm.box_margin,
            gains=receding_gains(prm),
            paper_steps=max(3, round(prm.paper_horizon / prm.dt)),
            frame=formation.FrameLimits.of(slot, lim, prm),
            hard=HardBounds(clearance=clearance, floor=floor, lo=lo, hi=hi),
            heading=heading,
        )

    def record(self, n_max: int, every: int) -> StepParams:
        """What the kernel reads, as its typed record (``kernel_layout.StepParams``)."""
        prm, rem, lim = self.params, self.remedies, self.limits
        return _typed(
            dt=prm.dt, n_max=n_max, every=every, k_rep=prm.k_rep, l_rep=prm.l_rep,
            d_safe=prm.d_safe, k_rep_uav=prm.k_rep_uav, l_rep_uav=prm.l_rep_uav,
            d_safe_uav=prm.d_safe_uav, separation=lim.separation, d_att=prm.d_att,
            k_att=prm.k_att, u_max=prm.u_max, kz=prm.kz, alpha=prm.alpha, beta=prm.beta,
            paper_steps=self.paper_steps, v_h=lim.v_horizontal, v_v=lim.v_vertical,
            a_h=lim.a_horizontal, a_v=lim.a_vertical,
            a_down=descent_limit(lim, prm, rem), speed_tau=prm.speed_tau,
            jerk_max=prm.jerk_max, ff_tau=prm.ff_tau, arrive_tol=prm.arrive_tol,
            settle_speed=prm.settle_speed, wait_lag=prm.wait_lag, leash=prm.leash,
            ref_accel=prm.ref_accel, frame_speed_min=prm.frame_speed_min,
            target_margin=prm.target_margin, guide=self.guide is not None,
            wait=rem.formation_wait, reloc=rem.target_relocation,
            fold=rem.target_relocation and prm.fold_arms, ff=rem.feed_forward,
            gov=rem.speed_governor, jerk=rem.jerk_bound, cap=rem.repulsion_cap,
            slot_eq=rem.slot_equilibrium, goal=rem.goal_aware, goal_radius=prm.goal_radius,
            reloc_band=prm.d_safe * (prm.relocation_share if rem.goal_aware else 1.0),
            frozen=rem.frozen_gain, smooth=rem.frame_smoothing, target=_vec(self.target),
            heading=_vec(self.heading), space_lo=_vec(self.space_lo),
            space_hi=_vec(self.space_hi), gains=self.gains.record(), hard=self.hard.record(),
            frame=self.frame.record(),
        )  # fmt: skip


G = 9.81  # m/s^2


def descent_limit(lim: Limits, prm: PlannerParams, rem: Remedies) -> float:
    """m/s^2, the largest downward acceleration the plan commands: ``[limits] a_vertical``, and
    with ``descent_cap`` at most g (1 - ``descent_margin``): a quadrotor falls at most at g with
    its rotors stopped, and keeps that share of its hover thrust to hold its attitude."""
    if not rem.descent_cap:
        return float(lim.a_vertical)
    return float(min(lim.a_vertical, G * (1.0 - prm.descent_margin)))


def _vec(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=float)


def _typed(**fields) -> StepParams:
    """The record with each scalar cast to its field's type (one compiled signature)."""
    kinds = {"float": float, "int": int, "bool": bool}
    hints = StepParams.__annotations__
    return StepParams(**{k: kinds.get(hints[k], lambda x: x)(x) for k, x in fields.items()})


@dataclass(frozen=True)
class HardBounds:
    """Where the hard constraints stand (Sec. 2.2.2; ``planner.kernel_hard``)."""

    clearance: float  # m, above the terrain
    floor: float  # m, the least gap to an obstacle: A = 1/sqrt(2 l_rep) (paper Sec. 2.1)
    lo: np.ndarray  # (3,) m, the world box
    hi: np.ndarray  # (3,) m

    def record(self) -> HardRecord:
        """The bounds as the compiled planner reads them."""
        return HardRecord(float(self.clearance), float(self.floor), _vec(self.lo), _vec(self.hi))


class HardRecord(NamedTuple):
    """``HardBounds`` for numba."""

    clearance: float
    floor: float
    lo: np.ndarray
    hi: np.ndarray
