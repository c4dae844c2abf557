"""Crash detection, per UAV, never hidden, and the freeze of a crashed UAV.

Crashes: terrain contact (any contact: UAVs collide with nothing else), flip (tilt over 90 deg),
non-finite state, control or any other input of a physics step ("nan", ``flight.mj_inputs``:
looked at before every step), or leaving the world box grown by ``BOX_MARGIN``. From its
crash on a UAV is frozen (its collisions off, its rotors stopped, its pose held at rest; the
others fly on). Contacts are checked every control tick; flip, non-finite state and the box at
every log sample.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .state_views import StateViews

__all__ = ["BOX_MARGIN", "CrashMonitor"]

BOX_MARGIN = 200.0  # m, a UAV this far outside the world box has crashed ("left the box")


class CrashMonitor:
    """Per-UAV crash bookkeeping and the freeze of a crashed UAV."""

    def __init__(self, m: mujoco.MjModel, uavs: StateViews, idx, world) -> None:
        u = uavs.n
        self.m, self.uavs, self.idx = m, uavs, idx
        self.crashed = np.zeros(u, bool)
        self.any = False
        self.time = np.full(u, np.nan)
        self.reason = [""] * u
        self.hold = np.zeros((u, 7))
        self.last_good = uavs.qpos.copy()  # the last finite pose, from the log samples
        self.lo = np.array(world.lo) - BOX_MARGIN
        self.hi = np.array(world.hi) + BOX_MARGIN
        self._qpos_flat = uavs.qpos.reshape(-1)
        self._ones = np.ones(7 * u)
        self._tmp = np.zeros((u, 3))

    def crash(self, i: int, why: str, t: float) -> None:
        if self.crashed[i]:
            return
        q = self.uavs.qpos[i]
        self.crashed[i], self.any = True, True
        self.time[i], self.reason[i] = t, why
        self.hold[i] = q if np.all(np.isfinite(q)) else self.last_good[i]
        self.m.geom_contype[self.idx.geoms[i]] = 0
        self.m.geom_conaffinity[self.idx.geoms[i]] = 0

    def freeze(self) -> None:
        """Hold every crashed UAV at its pose, at rest, rotors off, before a tick."""
        c = self.crashed
        self.uavs.qpos[c] = self.hold[c]
        self.uavs.qvel[c] = 0.0

    def contacts(self, d: mujoco.MjData, t: float) -> None:
        """Any contact is a terrain contact (UAVs collide with the terrain only)."""
        owner = self.idx.geom_owner
        for c in range(d.ncon):
            for g in (d.contact.geom1[c], d.contact.geom2[c]):
                if owner[g] >= 0:
                    self.crash(int(owner[g]), "terrain contact", t)

    def check_state(self, t: float) -> None:
        """Flip, non-finite state, out of the box (at log samples). A few fused numpy calls
        decide that all is well; only then is each UAV looked at."""
        q, flat, tmp = self.uavs.qpos, self._qpos_flat, self._tmp
        fine = math.isfinite(flat.dot(self._ones)) and self.uavs.cos_tilt.min() >= 0.0
        if fine:
            np.subtract(self.uavs.pos, self.lo, tmp)
            fine = tmp.min() >= 0.0
            np.subtract(self.hi, self.uavs.pos, tmp)
            fine = fine and tmp.min() >= 0.0
        if fine:
            np.copyto(self.last_good, q)
            return
        bad = ~np.all(np.isfinite(q), axis=1)
        flip = self.uavs.cos_tilt < 0.0
        out = np.any((q[:, :3] < self.lo) | (q[:, :3] > self.hi), axis=1)
        for i in np.flatnonzero((bad | flip | out) & ~self.crashed):
            self.crash(int(i), "nan" if bad[i] else ("flip" if flip[i] else "left the box"), t)
        ok = ~bad & ~self.crashed
        self.last_good[ok] = q[ok]

    def nonfinite_ctrl(self, t: float) -> None:
        for i in np.flatnonzero(~np.all(np.isfinite(self.uavs.ctrl), axis=1)):
            self.crash(int(i), "nan", t)

    def nonfinite_inputs(self, inputs, t: float) -> None:
        """Before a physics step: every UAV owning a non-finite MjData input (``inputs``, a
        ``flight.mj_inputs.MjInputs``) crashes ("nan") and is frozen at its last good pose, its
        rotors' states, controls and applied forces zeroed, so that MuJoCo steps only finite
        numbers."""
        bad, _ = inputs.offenders()
        for i in bad:
            self.crash(int(i), "nan", t)
            inputs.zero(int(i))
        self.freeze()
