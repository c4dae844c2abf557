"""Crash detection, per UAV, never hidden, and the freeze of a crashed UAV.

Crashes: terrain contact (any contact: UAVs collide with nothing else), flip (tilt over 90 deg),
non-finite state, control or any other input of a physics step ("nan", ``flight.mj_inputs``:
looked at before every step), or leaving the world box grown by ``BOX_MARGIN``. From its
crash on a UAV is frozen (its collisions off, its rotors stopped, its pose held at rest; the
others fly on). Contacts are checked every control tick; flip, non-finite state and the box at
every log sample. The tests and the freeze are the kernels' (``flight.tick_kernel.check``,
``flight.loop_kernel.freeze``); ``CrashMonitor`` keeps the book: who crashed, when and why,
and the pose each is held at.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from .state_views import StateViews

__all__ = ["BOX_MARGIN", "BoxRecord", "CrashMonitor"]

BOX_MARGIN = 200.0  # m, a UAV this far outside the world box has crashed ("left the box")
_REASONS = {1: "nan", 2: "flip", 3: "left the box"}  # flight.tick_kernel.check's verdicts


class BoxRecord(NamedTuple):
    """The box a UAV must stay in (``CrashMonitor.record``)."""

    lo: np.ndarray  # (3,) m
    hi: np.ndarray  # (3,) m


class CrashMonitor:
    """Per-UAV crash bookkeeping: ``crashed``, ``time``, ``reason``, the pose each crashed UAV
    is held at (``hold``) and the last finite pose of the log samples (``last_good``)."""

    def __init__(self, m: mujoco.MjModel, uavs: StateViews, idx, world) -> None:
        u = uavs.n
        self.m, self.uavs, self.idx = m, uavs, idx
        self.crashed = np.zeros(u, bool)
        self.time = np.full(u, np.nan)
        self.reason = [""] * u
        self.hold = np.zeros((u, 7))
        self.last_good = uavs.qpos.copy()  # the last finite pose, from the log samples
        self.verdict = np.zeros(u, np.int64)  # the kernel's verdicts at a sample
        self.lo = np.array(world.lo, float) - BOX_MARGIN
        self.hi = np.array(world.hi, float) + BOX_MARGIN

    def record(self) -> BoxRecord:
        return BoxRecord(lo=self.lo, hi=self.hi)

    def crash(self, i: int, why: str, t: float) -> None:
        if self.crashed[i]:
            return
        q = self.uavs.qpos[i]
        self.crashed[i] = True
        self.time[i], self.reason[i] = t, why
        self.hold[i] = q if np.all(np.isfinite(q)) else self.last_good[i]
        self.m.geom_contype[self.idx.geoms[i]] = 0
        self.m.geom_conaffinity[self.idx.geoms[i]] = 0

    def contacts(self, d: mujoco.MjData, t: float) -> None:
        """Any contact is a terrain contact (UAVs collide with the terrain only)."""
        owner = self.idx.geom_owner
        for c in range(d.ncon):
            for g in (d.contact.geom1[c], d.contact.geom2[c]):
                if owner[g] >= 0:
                    self.crash(int(owner[g]), "terrain contact", t)

    def judge(self, t: float) -> None:
        """A sample whose state was not all well: each UAV crashes for its verdict (nan, flip,
        left the box); the last good pose kept for the finite ones flying on."""
        for i in np.flatnonzero(self.verdict):
            self.crash(int(i), _REASONS[int(self.verdict[i])], t)
        ok = (self.verdict != 1) & ~self.crashed
        self.last_good[ok] = self.uavs.qpos[ok]

    def nonfinite_ctrl(self, t: float) -> None:
        for i in np.flatnonzero(~np.all(np.isfinite(self.uavs.ctrl), axis=1)):
            self.crash(int(i), "nan", t)

    def nonfinite_inputs(self, inputs, t: float) -> None:
        """Before a physics step: every UAV owning a non-finite MjData input (``inputs``, a
        ``flight.mj_inputs.MjInputs``) crashes ("nan"), its rotors' states, controls and
        applied forces zeroed (the kernel then holds it at its last good pose), so that MuJoCo
        steps only finite numbers."""
        bad, _ = inputs.offenders()
        for i in bad:
            self.crash(int(i), "nan", t)
            inputs.zero(int(i))
