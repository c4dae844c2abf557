"""Views of MjData that reach every UAV's state and controls at once (UAV axis first)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["StateViews"]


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
    xmat: np.ndarray  # (U, 9) body rotation matrices, row-major
    cos_tilt: np.ndarray  # (U,) R22 = cos(roll) cos(pitch)
    ctrl_flat: np.ndarray  # (4 U,) the rotor ctrl of all UAVs
    ctrl: np.ndarray  # (U, 4)
    xfrc: np.ndarray  # (U, 6) applied force and torque on each body (wind)

    @classmethod
    def of(cls, d: mujoco.MjData, idx) -> StateViews:
        """The views into ``d`` of the UAVs of ``idx`` (an ``mjcf.scene.UavIndex``, contiguous)."""
        u = len(idx.body)
        q0, v0, b0, a0 = (
            int(x) for x in (idx.qpos[0], idx.dof[0], idx.body[0], idx.actuator[0, 0])
        )
        qpos = d.qpos[q0 : q0 + 7 * u].reshape(u, 7)
        qvel = d.qvel[v0 : v0 + 6 * u].reshape(u, 6)
        xmat = d.xmat[b0 : b0 + u]
        ctrl_flat = d.ctrl[a0 : a0 + 4 * u]
        return cls(
            n=u,
            qpos=qpos,
            qvel=qvel,
            pos=qpos[:, :3],
            vel=qvel[:, :3],
            xmat=xmat,
            cos_tilt=xmat[:, 8],
            ctrl_flat=ctrl_flat,
            ctrl=ctrl_flat.reshape(u, 4),
            xfrc=d.xfrc_applied[b0 : b0 + u],
        )
