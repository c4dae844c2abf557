"""The compiled planner's record and state layout (``planner.kernel``).

The mission's parameters reach the kernels as one typed record, ``StepParams`` (a
``typing.NamedTuple``) built by ``planner.mission.Mission.record`` and handed to the kernel as
the numpy record of the same fields (``as_record``: one pointer for numba); its nested records are built by the dataclasses that own
them: ``Gains.record`` (``planner.riccati``), ``HardBounds.record`` (``planner.mission``),
``FrameLimits.record`` (``planner.formation``). The world and the mission's arrays come as
their own records: ``Heightfield.record`` (``terrain.heightfield``), ``GuidePath.record``
(``planner.guide``), ``Arms.record`` (``planner.steering``) and the zones' table
(``terrain.zones.solid_table``).

The integer state ``ist`` (int64) is indexed by K_NEXT..INIT; a call returns with one of the
statuses PROGRESS, NEED_TERRAIN, DONE, BAD.
"""

from __future__ import annotations

import os
from typing import NamedTuple

import numpy as np


class StepParams(NamedTuple):
    """What every step of the kernel reads (``planner.mission.Mission.record``)."""

    dt: float  # s
    n_max: int  # steps at most (t_max / dt + 1)
    every: int  # steps between progress points (0: none)
    k_rep: float  # the obstacles' repulsion (planner.kernel._magnitude)
    l_rep: float
    d_safe: float  # m, its range (and the proximity's re-query bound)
    k_rep_uav: float  # the other UAVs' repulsion
    l_rep_uav: float
    d_safe_uav: float
    separation: float  # m
    d_att: float  # m, the attraction's saturation radius
    k_att: float  # the attraction's gain (the paper's Jacobian)
    u_max: float  # m/s^2, the clip of Eq. 24
    kz: float  # 1/s, the drag
    alpha: float  # the paper's cost weights (Eq. 3)
    beta: float
    paper_steps: int  # n of the paper's state-dependent gain
    v_h: float  # m/s, the limits
    v_v: float
    a_h: float  # m/s^2
    a_v: float
    a_down: float  # m/s^2, the largest downward acceleration (descent_cap: under g)
    speed_tau: float  # s, the speed governor
    jerk_max: float  # m/s^3, the jerk bound
    ff_tau: float  # s, the feed-forward's low pass
    arrive_tol: float  # m
    settle_speed: float  # m/s
    wait_lag: float  # m, formation_wait
    leash: float  # m
    ref_accel: float  # m/s^2, the guide reference's acceleration
    frame_speed_min: float  # m/s
    target_margin: float  # m, fold_arms' targets
    guide: bool  # the remedies in force
    wait: bool
    reloc: bool
    fold: bool  # target_relocation with [planner] fold_arms
    ff: bool
    gov: bool
    jerk: bool
    cap: bool
    slot_eq: bool  # slot_equilibrium
    goal: bool  # goal_aware
    goal_radius: float  # m, goal_aware's radius
    reloc_band: float  # m, a slot nearer an obstacle has its target moved (target_relocation)
    frozen: bool
    smooth: bool  # frame_smoothing
    target: np.ndarray  # (3,) m, the mission target T
    heading: np.ndarray  # (3,) unit, from the leader's start to T
    space_lo: np.ndarray  # (3,) m, the box less box_margin (the wingmen's targets)
    space_hi: np.ndarray  # (3,) m
    gains: NamedTuple  # planner.riccati.GainRecord
    hard: NamedTuple  # planner.mission.HardRecord
    frame: NamedTuple  # planner.formation.FrameRecord


# ist: the integer state a call leaves behind
def as_record(values: tuple) -> np.record:
    """``values`` (a NamedTuple of floats, ints, bools, float arrays and nested NamedTuples, such
    as ``StepParams``) as one numpy record of the same fields. numba passes a record as one
    pointer and a NamedTuple field by field (an array as seven values): StepParams passed to
    each kernel that way tripled the kernel's compile time. Both are read alike, ``prm.dt``,
    ``prm.hard.lo[0]``, compiled and interpreted (``numpy.record``)."""
    out = np.zeros(1, _dtype(values))
    _fill(out[0], values)
    return np.rec.array(out)[0]


def _dtype(values: tuple) -> np.dtype:
    fields = []
    for name, v in zip(values._fields, values, strict=True):
        if isinstance(v, tuple) and hasattr(v, "_fields"):
            fields.append((name, _dtype(v)))
        elif isinstance(v, np.ndarray):
            fields.append((name, np.float64, v.shape))
        elif isinstance(v, bool | np.bool_):
            fields.append((name, np.bool_))
        elif isinstance(v, int | np.integer):
            fields.append((name, np.int64))
        else:
            fields.append((name, np.float64))
    return np.dtype(fields)


def _fill(row, values: tuple) -> None:
    for name, v in zip(values._fields, values, strict=True):
        if isinstance(v, tuple) and hasattr(v, "_fields"):
            _fill(row[name], v)
        else:
            row[name] = v


K_NEXT, STATUS, EVENTS, ZONEQ, BADUAV, REACHED, SETTLED, INIT = range(8)
N_IST = 8
PROGRESS, NEED_TERRAIN, DONE, BAD = 0, 1, 2, 3
# The kernels called from other kernels: no cache of their own (the cached ``steps`` holds their
# code, ``kernel.SOURCES_DIGEST``), and no Python wrapper, whose build is about 2 s of a cold
# compile, except under the tests, which call them from Python to hold each to the same source
# interpreted (tests/conftest.py sets UAVFORM_KERNEL_WRAPPERS=1).
INNER = {
    "cache": False,
    "error_model": "numpy",
    "no_cfunc_wrapper": True,
    "no_cpython_wrapper": os.environ.get("UAVFORM_KERNEL_WRAPPERS") != "1",
}
