"""The UAVs of a scene found by name: the qpos address of each one's free joint."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

__all__ = ["uav_qpos_addresses"]


def uav_qpos_addresses(model: mujoco.MjModel, names: Sequence[str]) -> np.ndarray:
    """(U,) int: the qpos address of each UAV's free joint, found by body name prefix.

    ``mjcf.scene`` attaches one copy of the quadrotor per UAV with the prefix ``f"{name}_"``
    (body ``lead_base``); ``name/``, ``name-``, ``name.`` and ``uav<i>_`` are accepted too. A
    name that is a prefix of another's (``lead``, ``lead_2``) does not take the other's body.
    If some UAV matches no single free body and the model has exactly U free joints, they are
    taken in model order (the attach order is the scenario's).
    """
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    body = {
        j: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.jnt_bodyid[j]) or ""
        for j in free
    }

    def owns(name: str, i: int, b: str) -> bool:
        return b == name or b.startswith((*(name + s for s in "/_-.:"), f"uav{i}_", f"uav{i}/"))

    out = []
    for i, name in enumerate(names):
        longer = [(k, n) for k, n in enumerate(names) if n != name and n.startswith(name)]
        hits = [
            j
            for j in free
            if owns(name, i, body[j]) and not any(owns(n, k, body[j]) for k, n in longer)
        ]
        if len(hits) != 1:
            break
        out.append(int(model.jnt_qposadr[hits[0]]))
    else:
        return np.asarray(out, int)
    if len(free) == len(names):
        return np.asarray([model.jnt_qposadr[j] for j in free], int)
    raise ValueError(
        f"cannot find one free joint per UAV {tuple(names)} among the free bodies "
        f"{sorted(body.values())}: adapt harness.render.uavs.uav_qpos_addresses to mjcf.scene's names"
    )
