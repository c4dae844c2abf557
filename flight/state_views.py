"""Views of MjData that reach every UAV's state and controls at once (UAV axis first), and the
centre of mass of the airframe from its free joint (``com_offset``)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["StateViews", "com_offset"]


@dataclass(frozen=True, eq=False)
class StateViews:
    """Numpy views of MjData reaching all UAVs at once (MjData's buffers never move).

    Made once per flight by ``of``; writing through a view writes MjData.
    """

    n: int  # U, the number of UAVs
    qpos: np.ndarray  # (U, 7) free-joint [x y z qw qx qy qz]
    qvel: np.ndarray  # (U, 6) [v world, omega body]
    pos: np.ndarray  # (U, 3) m, qpos[:, :3]
    vel: np.ndarray  # (U, 3) m/s, qvel[:, :3]
    ctrl_flat: np.ndarray  # (4 U,) the rotor ctrl of all UAVs
    ctrl: np.ndarray  # (U, 4)
    xfrc: np.ndarray  # (U, 6) xfrc_applied of each body (world force and torque; unused)
    qfrc: np.ndarray  # (U, 6) qfrc_applied of the free joints: world force, body-frame torque

    @classmethod
    def of(cls, d: mujoco.MjData, idx) -> StateViews:
        """The views into ``d`` of the UAVs of ``idx`` (an ``mjcf.scene.UavIndex``, contiguous)."""
        u = len(idx.body)
        q0, v0, b0, a0 = (
            int(x) for x in (idx.qpos[0], idx.dof[0], idx.body[0], idx.actuator[0, 0])
        )
        qpos = d.qpos[q0 : q0 + 7 * u].reshape(u, 7)
        qvel = d.qvel[v0 : v0 + 6 * u].reshape(u, 6)
        ctrl_flat = d.ctrl[a0 : a0 + 4 * u]
        return cls(
            n=u,
            qpos=qpos,
            qvel=qvel,
            pos=qpos[:, :3],
            vel=qvel[:, :3],
            ctrl_flat=ctrl_flat,
            ctrl=ctrl_flat.reshape(u, 4),
            xfrc=d.xfrc_applied[b0 : b0 + u],
            qfrc=d.qfrc_applied[v0 : v0 + 6 * u].reshape(u, 6),
        )


def com_offset(m: mujoco.MjModel, idx) -> np.ndarray:
    """(3,) m, the centre of mass from the free joint's anchor in the body frame, of the first
    UAV (all fly the same airframe); zero for the built-in quadrotors."""
    b = int(idx.body[0])
    return np.asarray(m.body_ipos[b] - m.jnt_pos[m.body_jntadr[b]], float).copy()
