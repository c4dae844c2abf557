"""The built-in quadrotors against physics in closed form (MuJoCo's Euler integrator).

Tolerances: MuJoCo integrates with semi-implicit Euler (velocity first, then position; joint
damping implicit), so a trajectory differs from the continuous closed form by O(dt): the
discrete recurrence is checked to round-off, the continuous form to the O(dt) bound.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mjcf.quadrotor import BUILTINS, airframe, load_spec
from mjcf.scene import finish_model

G, M, K = 9.81, 0.65, 0.05
DT = 0.002


def model(name="os4", *, drag=True):
    m = load_spec(name).compile()
    finish_model(m)  # the scene's post-compile step: rotational damping off
    if not drag:
        m.dof_damping[:] = 0.0
    return m


@pytest.mark.parametrize("name", BUILTINS)
def test_hover_keyframe_holds_position(name):
    m = model(name)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    start = d.qpos[:3].copy()
    drift = 0.0
    for _ in range(round(10.0 / DT)):
        mujoco.mj_step(m, d)
        drift = max(drift, float(np.linalg.norm(d.qpos[:3] - start)))
    assert drift < 0.01  # the required 1 cm; in fact thrust = m g exactly and drift ~ 1e-12 m
    assert drift < 1e-9


@pytest.mark.parametrize("name", BUILTINS)
def test_hover_thrust_is_weight(name):
    m = model(name)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    assert d.actuator_force.sum() == pytest.approx(M * G, rel=1e-3)  # 0.1 %
    assert d.actuator_force.sum() == pytest.approx(M * G, rel=1e-12)
    # and Eq. 28's b w^2 with the hover rotor speed sqrt(m g / 4 b) = 225.7 rad/s
    w = airframe(name).rotor_speed(d.ctrl)
    np.testing.assert_allclose(w, math.sqrt(M * G / 4 / 3.13e-5), rtol=1e-12)


def fall(m, seconds):
    d = mujoco.MjData(m)
    d.qpos[:3] = [0.0, 0.0, 1000.0]
    n = round(seconds / DT)
    z, vz = np.empty(n + 1), np.empty(n + 1)
    z[0], vz[0] = d.qpos[2], 0.0
    for i in range(n):
        mujoco.mj_step(m, d)  # ctrl = 0: rotors off
        z[i + 1], vz[i + 1] = d.qpos[2], d.qvel[2]
    return np.arange(n + 1) * DT, z, vz


def test_free_fall_without_drag_is_g():
    t, z, vz = fall(model(drag=False), 2.0)
    n = np.arange(len(t))
    # Semi-implicit Euler: v_n = -g n dt, z_n = z0 - g dt^2 n (n + 1) / 2, to round-off.
    np.testing.assert_allclose(vz, -G * n * DT, atol=1e-9)
    np.testing.assert_allclose(z, 1000.0 - G * DT**2 * n * (n + 1) / 2, atol=1e-9)
    # The continuous z0 - g t^2 / 2, within the scheme's O(dt) error g t dt / 2.
    assert np.all(np.abs(z - (1000.0 - G * t**2 / 2)) <= G * t * DT / 2 + 1e-9)


def test_free_fall_with_drag_matches_closed_form():
    t, z, vz = fall(model(), 20.0)
    tau, v_inf = M / K, M * G / K
    v_exact = -v_inf * (1 - np.exp(-t / tau))
    z_exact = 1000.0 - v_inf * (t - tau * (1 - np.exp(-t / tau)))
    # Implicit damping: v_{n+1} = (v_n - g dt) / (1 + K dt / m), exactly.
    r = 1.0 / (1.0 + K * DT / M)
    n = np.arange(len(t))
    np.testing.assert_allclose(vz, -v_inf * (1 - r**n), atol=1e-9)
    # The continuous closed form within O(dt): |dv| <= g dt, |dz| <= g t dt.
    assert np.max(np.abs(vz - v_exact)) < G * DT
    assert np.all(np.abs(z - z_exact) <= G * t * DT + 1e-9)


def test_terminal_speed_is_mg_over_k():
    m = model()
    d = mujoco.MjData(m)
    tau = M / K
    for _ in range(round(20 * tau / DT)):  # 20 time constants: e^-20 of the start is left
        mujoco.mj_step(m, d)
    assert d.qvel[2] == pytest.approx(-M * G / K, rel=1e-6)
    assert np.linalg.norm(d.qvel[3:]) == 0.0  # no torque, no spin


@pytest.mark.parametrize("name", BUILTINS)
def test_allocation_matches_mujoco_forces(name):
    """Each rotor's unit ctrl, applied in MuJoCo, gives the allocation's column as the body's
    force and torque (from qfrc_actuator of the free joint at an identity pose)."""
    m = model(name)
    f = airframe(name)
    d = mujoco.MjData(m)
    d.qpos[3:7] = [1, 0, 0, 0]
    for a in range(4):
        d.ctrl[:] = 0.0
        d.ctrl[a] = 1.0
        mujoco.mj_forward(m, d)
        wrench = d.qfrc_actuator[:6]  # world force (identity pose: = body), body torque
        np.testing.assert_allclose(wrench[[2, 3, 4, 5]], f.allocation[:, a], atol=1e-12)
        np.testing.assert_allclose(wrench[:2], 0.0, atol=1e-12)


def test_no_rotational_drag():
    m = model()
    d = mujoco.MjData(m)
    d.qvel[5] = 3.0  # spin about the principal z axis: torque-free, no damping -> constant
    for _ in range(1000):
        mujoco.mj_step(m, d)
    assert d.qvel[5] == pytest.approx(3.0, rel=1e-12)
