"""The compiled flight loop (``flight.loop_kernel``, through ``flight.seam``) steps MuJoCo through libmujoco's C
``mj_step`` by address: the same physics as the bindings' ``mujoco.mj_step``, bit for bit,
with the same warnings counted; ``mjData.ncon`` read where ``ncon_offset`` says; and no
Python callback in play (``fly`` refuses the compiled path while one is set)."""

from __future__ import annotations

import ctypes

import mujoco
import numpy as np
import pytest

pytest.importorskip("numba")

from numba import njit

from flight.seam import mj_step as _mj_step
from flight.seam import mj_step_address, ncon_offset

# Free bodies on a plane (contacts come and go), a hinge with a motor and a filtered actuator
# (act), so that a step exercises collision, constraints and actuator dynamics.
XML = """
<mujoco><option timestep="0.002"/><worldbody><geom type="plane" size="5 5 .1"/>
  <body pos="0 0 0.3"><freejoint/><geom type="box" size=".1 .08 .05"/></body>
  <body pos="0.5 0 0.6" euler="20 10 0"><freejoint/><geom type="capsule" size=".05 .2"/></body>
  <body pos="-1 0 1"><joint name="h" type="hinge" axis="0 1 0"/><geom type="sphere" size=".1"/>
  </body></worldbody>
  <actuator><motor joint="h"/><general joint="h" dyntype="filter" dynprm="0.05"/></actuator>
</mujoco>"""


@njit
def steps(fn, m, d, n):
    for _ in range(n):
        _mj_step(fn, m, d)


def test_mj_step_by_address_is_the_bindings_mj_step():
    m = mujoco.MjModel.from_xml_string(XML)
    a, b = mujoco.MjData(m), mujoco.MjData(m)
    for d in (a, b):
        d.ctrl[:] = [0.3, -0.5]
    seen = set()
    for _ in range(50):  # 500 steps, contacts made and broken
        mujoco.mj_step(m, a, 10)
        steps(mj_step_address(), m._address, b._address, 10)
        for name in ("qpos", "qvel", "act", "qacc", "qfrc_constraint", "actuator_force"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert a.ncon == b.ncon and a.time == b.time
        seen.add(a.ncon)
    assert len(seen) > 1  # the contacts changed along the way


def test_the_same_warnings_are_counted():
    m = mujoco.MjModel.from_xml_string(XML)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET  # as fly() does
    a, b = mujoco.MjData(m), mujoco.MjData(m)
    for d in (a, b):
        # a huge but finite velocity (above mjMAXVAL): mjWARN_BADQVEL, with nothing non-finite
        # handed to MuJoCo (some releases end the process on a NaN qvel with contacts)
        d.qvel[0] = 1e11
    config = mujoco.MjLogConfig.get()
    to_file, config.logto_file = config.logto_file, False  # no MUJOCO_LOG.TXT here
    config.set()
    try:
        mujoco.mj_step(m, a, 3)
        steps(mj_step_address(), m._address, b._address, 3)
    finally:
        config.logto_file = to_file
        config.set()
    bad = int(mujoco.mjtWarning.mjWARN_BADQVEL)
    assert a.warning.number[bad] > 0
    np.testing.assert_array_equal(a.warning.number, b.warning.number)
    np.testing.assert_array_equal(a.qpos, b.qpos)
    assert b.qvel[0] > 1e10  # nothing was reset


def test_ncon_is_read_where_ncon_offset_says():
    m = mujoco.MjModel.from_xml_string(XML)
    d = mujoco.MjData(m)
    off = ncon_offset()
    counts = []
    for _ in range(300):
        mujoco.mj_step(m, d)
        assert ctypes.c_int32.from_address(d._address + off).value == d.ncon
        counts.append(d.ncon)
    assert max(counts) >= 2 and min(counts) == 0


def test_the_compiled_flight_refuses_a_python_callback():
    from flight.compiled import _no_callbacks

    _no_callbacks()  # none set: fine
    mujoco.set_mjcb_control(lambda m, d: None)  # no MuJoCo call while it is set
    try:
        with pytest.raises(RuntimeError, match="mjcb_control is set"):
            _no_callbacks()  # CompiledTick's first check
    finally:
        mujoco.set_mjcb_control(None)
    assert mujoco.get_mjcb_control() is None
