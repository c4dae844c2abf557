"""What the flight hands MuJoCo before each physics step, checked finite (``MjInputs``).

MuJoCo is never given a non-finite state or input: before every ``mj_step`` the flight's loop
(``flight.loop_kernel.finite``) checks that
every entry of ``qpos``, ``qvel``, ``act``, ``ctrl``, ``qfrc_applied`` and ``xfrc_applied`` is
finite and below ``MAXVAL`` in magnitude (MuJoCo's own ``mjMAXVAL``, beyond which it calls a
simulation unstable: a position of 1e300 m is no flight either). Where one is not, the UAV
owning it crashes (reason ``"nan"``) and is frozen at its last good pose with its rotors'
states, controls and applied forces zeroed (``CrashMonitor.nonfinite_inputs``) before the step,
and the others fly on. Nothing relies on MuJoCo's auto-reset (``fly`` disables it) or its
warnings for this: some MuJoCo releases end the process on a non-finite state instead of
warning.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjcf.scene import in_subtree

__all__ = ["FIELDS", "MAXVAL", "MjInputs"]

MAXVAL = 1e10  # mjMAXVAL (mujoco/mjmodel.h): larger magnitudes are "huge values" to MuJoCo
FIELDS = ("qpos", "qvel", "act", "ctrl", "qfrc_applied", "xfrc_applied")


class MjInputs:
    """The MjData arrays a physics step reads from the flight (``FIELDS``, flat views) and the
    UAV owning each entry (-1: none of them)."""

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData, idx) -> None:
        body = np.full(m.nbody, -1)
        for i, b in enumerate(idx.body):
            body[in_subtree(m, int(b))] = i
        qpos = np.full(m.nq, -1)
        sizes = {int(mujoco.mjtJoint.mjJNT_FREE): 7, int(mujoco.mjtJoint.mjJNT_BALL): 4}
        for j in range(m.njnt):
            a = int(m.jnt_qposadr[j])
            qpos[a : a + sizes.get(int(m.jnt_type[j]), 1)] = body[m.jnt_bodyid[j]]
        actuator = np.full(m.nu, -1)
        for i, ids in enumerate(idx.actuator):
            actuator[ids] = i
        act = np.full(m.na, -1)
        for a in range(m.nu):
            if m.actuator_actnum[a] > 0:
                lo = int(m.actuator_actadr[a])
                act[lo : lo + int(m.actuator_actnum[a])] = actuator[a]
        dof = body[m.dof_bodyid]
        self.arrays = (d.qpos, d.qvel, d.act, d.ctrl, d.qfrc_applied, d.xfrc_applied.reshape(-1))
        self.owners = (qpos, dof, act, actuator, dof, np.repeat(body, 6))

    def offenders(self) -> tuple[np.ndarray, list[str]]:
        """(U,) UAV indices owning an entry that is not finite or not below MAXVAL, and the
        fields they were found in.
        Raises RuntimeError for a non-finite entry that belongs to no UAV (the flight writes
        none)."""
        bad, where = set(), []
        for name, x, owner in zip(FIELDS, self.arrays, self.owners, strict=True):
            with np.errstate(invalid="ignore"):
                hit = owner[~(np.abs(x) < MAXVAL)]
            if hit.size:
                where.append(name)
                if np.any(hit < 0):
                    raise RuntimeError(f"flight: a non-finite MjData.{name} entry of no UAV")
                bad.update(int(i) for i in hit)
        return np.array(sorted(bad), int), where

    def zero(self, uav: int) -> None:
        """The rotors' states and controls and the applied forces of UAV ``uav`` set to 0."""
        for name, x, owner in zip(FIELDS, self.arrays, self.owners, strict=True):
            if name not in ("qpos", "qvel"):
                x[owner == uav] = 0.0
