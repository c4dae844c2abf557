"""What the flight sets on its compiled scene before flying it (``prepare_for_flight``)."""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["prepare_for_flight"]


def prepare_for_flight(m: mujoco.MjModel, idx, frame) -> None:
    """In place, for the flight: MuJoCo's auto-reset off (a NaN must show, not reset all),
    ctrl clamping on, and every UAV's rotors (``idx``, an ``mjcf.scene.UavIndex``) limited to
    the airframe's ctrl range (``Airframe.ctrl_range``): MuJoCo clamps the rotor ctrl."""
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL)
    acts = idx.actuator.ravel()
    m.actuator_ctrllimited[acts] = 1
    m.actuator_ctrlrange[acts] = np.tile(frame.ctrl_range, (len(idx.body), 1))
