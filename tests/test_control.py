"""The controllers and the mixer of the flight's kernels (``flight.tick_kernel``): closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_kernel_flight import k_attitude, k_body, k_controller, k_mixer, k_reference, records

from flight.control import Gains, make_law
from flight.mixer import allocate
from flight.plant import Sensing
from mjcf.quadrotor import BUILTINS, airframe

G, M = 9.81, 0.65
RNG = np.random.default_rng(7)


def xmat_of(rpy):
    return Rotation.from_euler("ZYX", np.asarray(rpy)[:, ::-1]).as_matrix().reshape(-1, 9)


def state(u, *, tilt=0.3, rng=RNG):
    qpos, qvel = np.zeros((u, 7)), np.zeros((u, 6))
    qpos[:, :3] = rng.uniform(-50, 50, (u, 3)) + [1000.0, 2000.0, 300.0]
    qvel[:, :3] = rng.normal(0, 2, (u, 3))
    qvel[:, 3:] = rng.normal(0, 0.5, (u, 3))
    rpy = np.column_stack([rng.uniform(-tilt, tilt, (u, 2)), rng.uniform(-math.pi, math.pi, u)])
    return qpos, qvel, rpy


def tick_ctrl(mode, qpos, qvel, rpy, ref_p, ref_v, ref_a, yaw_ref=None, *, integral=False):
    """The kernel's tick (``flight.loop_kernel.reference`` then ``flight.tick_kernel.body``) on
    the ideal plant: rotor ctrl (U, 4) for the state (qpos's quaternion from rpy) and the
    reference at t = 0 of a two-knot plan whose Hermite there is (ref_p, ref_v, ref_a)."""
    from flight.compiled import Loop, PlanKnots

    u = len(qpos)
    mj, law, plant, wind, box, _stats, state_, chunk, log = records(
        u, k=1, mode=mode, integral=integral, track_yaw=yaw_ref is not None, sensing=Sensing()
    )
    mj.qpos[:] = qpos
    mj.qpos[:, 3:] = Rotation.from_euler("ZYX", np.asarray(rpy)[:, ::-1]).as_quat()[:, [3, 0, 1, 2]]
    mj.qvel[:] = qvel
    p1 = ref_p + (ref_a + 6 * ref_v) / 6  # the second derivative at 0 of [0, 1] is ref_a
    plan = PlanKnots(np.array([0.0, 1.0]), np.stack([ref_p, p1], 1), np.stack([ref_v, ref_v], 1))
    if yaw_ref is not None:
        spin = -np.exp(-1j * np.asarray(yaw_ref))
        chunk.spin[0] = np.column_stack([spin.real, spin.imag])
    k_reference(plan, law, Loop(0.0, 10, 1, 1), chunk, log, 0, 0, -1)
    k_body(mj, law, plant, wind, box, state_, chunk, log, 0, 0, -1)
    np.testing.assert_allclose(chunk.ref_p[0], ref_p, atol=1e-12)
    return mj.ctrl.copy()


def test_mixer_round_trips():
    """The mixer's inputs x give the wrench [m x3, I Kp x0, -I Kp x1, -I Kp x2] (the attitude
    PD and Eq. 32 folded): the actuators' forward map of the kernel's ctrl gives it back."""
    for name in BUILTINS:
        f = airframe(name)
        law = make_law(f)
        rec = law.record(dt=0.01, track_yaw=False)
        for _ in range(50):
            x = tuple(RNG.normal(0, 0.1, 3)) + (float(RNG.uniform(0.5, 1.5) * f.gravity),)
            ctrl = np.array(k_mixer(rec, x, (0.0, 0.0, 0.0)))
            wrench = [law.mass * x[3], law.att_kp[0] * x[0], -law.att_kp[1] * x[1],
                      -law.att_kp[2] * x[2]]  # fmt: skip
            np.testing.assert_allclose(allocate(ctrl[None], f.allocation)[0] + law.offset,
                                       wrench, atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(f.allocation @ f.inverse, np.eye(4), atol=1e-12)


def test_the_mixer_keeps_nan():
    rec = make_law(airframe("os4")).record(dt=0.01, track_yaw=False)
    ctrl = k_mixer(rec, (np.nan, 0.0, 0.0, G), (0.0, 0.0, 0.0))
    assert np.all(np.isnan(ctrl))  # the loop must see a NaN, not a clipped number


@pytest.mark.parametrize("mode", ["default", "paper"])
def test_the_kernel_leaves_the_rotor_limits_to_mujoco(mode):
    law = make_law(airframe("os4"), mode=mode)
    qpos, qvel, rpy = state(5, tilt=0.0)
    far = qpos[:, :3] + [0.0, 0.0, 50.0]  # 50 m below the reference: full thrust wanted
    zero = np.zeros((5, 3))
    assert tick_ctrl(mode, qpos, qvel, rpy, far, zero, zero).max() > law.ctrl_hi.max()


@pytest.mark.parametrize("mode", ["default", "paper"])
def test_on_the_reference_at_rest_it_commands_hover(mode):
    f = airframe("os4")
    qpos, qvel = np.zeros((3, 7)), np.zeros((3, 6))
    qpos[:, :3] = [[0, 0, 5], [100, -40, 300], [4000, 6000, 900]]
    zero = np.zeros((3, 3))
    for integral in (False, True):
        ctrl = tick_ctrl(mode, qpos, qvel, np.zeros((3, 3)), qpos[:, :3].copy(), zero, zero,
                         integral=integral)  # fmt: skip
        np.testing.assert_allclose(ctrl, np.tile(f.hover_ctrl, (3, 1)), atol=1e-9)


def test_tilt_is_limited_in_default_mode_not_in_paper_mode():
    f = airframe("os4")
    for mode, expect in (("default", Gains().tilt_max), ("paper", math.pi / 2)):
        rec = make_law(f, mode=mode).record(dt=0.01, track_yaw=False)
        zero, integral = (0.0, 0.0, 0.0), np.zeros((1, 3))
        for ff, axis in (([1e3, 0.0, G], 1), ([0.0, -1e3, G], 0)):  # far too much demand
            x = k_controller(rec, zero, zero, zero, 1.0, np.array(ff), np.zeros(3), np.zeros(2),
                             0.0, integral, 0)  # fmt: skip
            assert abs(x[axis]) == pytest.approx(expect)


def test_the_controller_is_yaw_aware():
    """Turning the whole situation about z (state, reference, yaw reference) turns nothing in
    the body frame: the rotor commands are the same."""
    qpos, qvel, rpy = state(4, tilt=0.2)
    ref_p, ref_v = qpos[:, :3] + RNG.normal(0, 0.3, (4, 3)), RNG.normal(0, 1, (4, 3))
    ref_a, yaw_ref = RNG.normal(0, 1, (4, 3)), RNG.uniform(-1, 1, 4)
    base = tick_ctrl("default", qpos, qvel, rpy, ref_p, ref_v, ref_a, yaw_ref)
    alpha = 1.1
    rz = Rotation.from_euler("z", alpha)
    q2, v2 = qpos.copy(), qvel.copy()
    q2[:, :3], v2[:, :3] = rz.apply(qpos[:, :3]), rz.apply(qvel[:, :3])  # body rates unchanged
    r2 = rpy.copy()
    r2[:, 2] = (rpy[:, 2] + alpha + math.pi) % (2 * math.pi) - math.pi
    turned = tick_ctrl(
        "default", q2, v2, r2, rz.apply(ref_p), rz.apply(ref_v), rz.apply(ref_a), yaw_ref + alpha
    )
    np.testing.assert_allclose(turned, base, atol=1e-9)


def test_gains_place_the_poles_at_the_chosen_bandwidth():
    g = Gains()
    law = make_law(airframe("os4"))
    for kp, kd, w, z in [
        (law.kp[0], law.kd[0], g.position_omega, g.position_zeta),
        (law.kp[2], law.kd[2], g.altitude_omega, g.altitude_zeta),
    ]:
        poles = np.roots([1.0, kd, kp])  # e'' + kd e' + kp e = 0
        assert np.abs(poles) == pytest.approx([w, w])
        assert -poles.real.mean() / w == pytest.approx(z)
    inertia = np.array(airframe("os4").inertia)
    for axis, w in enumerate([g.attitude_omega, g.attitude_omega, g.yaw_omega]):
        poles = np.roots([1.0, law.att_kd[axis] / inertia[axis], law.att_kp[axis] / inertia[axis]])
        assert np.abs(poles) == pytest.approx([w, w])
    # Integral: the PID's characteristic polynomial is (s + w_i)(s^2 + 2 zeta w s + w^2).
    pid = make_law(airframe("os4"), integral=True)
    poles = np.sort_complex(np.roots([1.0, pid.kd[0], pid.kp[0], pid.ki[0]]))
    assert poles[np.argmin(np.abs(poles.imag))].real == pytest.approx(-g.integral_omega)
    paper = make_law(airframe("os4"), mode="paper")
    assert paper.kp[0] == pytest.approx(g.paper_omega**2)
    assert paper.kv[0] == paper.kd[0]  # no drag compensation
    with pytest.raises(ValueError, match="controller mode"):
        make_law(airframe("os4"), mode="fancy")


def test_the_attitude_matches_scipy():
    rpy = np.column_stack([RNG.uniform(-1.2, 1.2, (50, 2)), RNG.uniform(-3, 3, 50)])
    got = np.array([k_attitude(tuple(r)) for r in xmat_of(rpy)]) * [1.0, -1.0, 1.0]
    np.testing.assert_allclose(got, rpy, atol=1e-12)
