"""Controllers and mixer as pure functions: closed forms, the fast path against the plain one."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flight.cascade import cascade, euler_from_xmat
from flight.control import Gains, make_law
from flight.fast_cascade import FastCascade
from flight.mixer import allocate, mix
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


def fast_ctrl(law, qpos, qvel, rpy, ref_p, ref_v, ref_a, yaw_ref=None, *, clamp=True):
    out = np.zeros((len(qpos), 4))
    fast = FastCascade(
        law,
        qpos=qpos,
        qvel=qvel,
        xmat=xmat_of(rpy),
        out=out,
        yaw_ref=yaw_ref is not None,
        clamp=clamp,
    )
    ff, spin = fast.prepare(
        ref_p[None], ref_v[None], ref_a[None], None if yaw_ref is None else yaw_ref[None]
    )
    fast.measure()
    np.testing.assert_allclose(fast.rpy(), rpy, atol=1e-12)
    return fast(ff[0], spin[0]).copy()


def test_mixer_round_trips():
    for name in BUILTINS:
        f = airframe(name)
        hover = f.mass * f.gravity
        wrench = np.column_stack(
            [
                RNG.uniform(0.5, 1.5, 50) * hover,
                RNG.uniform(-0.1, 0.1, (50, 2)),
                RNG.uniform(-0.01, 0.01, 50),
            ]
        )
        ctrl = mix(wrench, f.inverse, f.ctrl_range[:, 0], f.ctrl_range[:, 1])
        inside = np.all((ctrl > f.ctrl_range[:, 0]) & (ctrl < f.ctrl_range[:, 1]), axis=1)
        assert inside.mean() > 0.9
        np.testing.assert_allclose(allocate(ctrl[inside], f.allocation), wrench[inside], atol=1e-12)
        np.testing.assert_allclose(f.allocation @ f.inverse, np.eye(4), atol=1e-12)


def test_mixer_saturates_at_the_rotor_limits_and_keeps_nan():
    f = airframe("os4")
    ctrl = mix(
        np.array([[100.0, 0, 0, 0], [-5.0, 0, 0, 0], [np.nan, 0, 0, 0]]),
        f.inverse,
        f.ctrl_range[:, 0],
        f.ctrl_range[:, 1],
    )
    np.testing.assert_array_equal(ctrl[0], f.ctrl_range[:, 1])
    np.testing.assert_array_equal(ctrl[1], 0.0)
    assert np.all(np.isnan(ctrl[2]))  # the loop must see a NaN, not a clipped number


@pytest.mark.parametrize("mode", ["default", "paper"])
@pytest.mark.parametrize("track_yaw", [False, True])
def test_fast_path_equals_the_plain_one(mode, track_yaw):
    law = make_law(airframe("os4"), mode=mode)
    for _ in range(20):
        qpos, qvel, rpy = state(5)
        ref_p = qpos[:, :3] + RNG.normal(0, 0.5, (5, 3))
        ref_v = qvel[:, :3] + RNG.normal(0, 0.5, (5, 3))
        ref_a = RNG.normal(0, 2, (5, 3))
        yaw_ref = RNG.uniform(-math.pi, math.pi, 5) if track_yaw else None
        fast = fast_ctrl(law, qpos, qvel, rpy, ref_p, ref_v, ref_a, yaw_ref)
        plain = cascade(
            law,
            ref_p,
            ref_v,
            ref_a,
            qpos[:, :3],
            qvel[:, :3],
            rpy,
            qvel[:, 3:],
            yaw_ref=0.0 if yaw_ref is None else yaw_ref,
        )
        # Same equations, other operation order: round-off of products of ~1e4 (kp * p).
        np.testing.assert_allclose(fast, plain, rtol=0, atol=1e-9)


def test_unclamped_fast_path_leaves_the_limits_to_mujoco():
    law = make_law(airframe("os4"))
    qpos, qvel, rpy = state(5, tilt=0.0)
    far = qpos[:, :3] + [0.0, 0.0, 50.0]  # 50 m below the reference: full thrust wanted
    zero = np.zeros((5, 3))
    clamped = fast_ctrl(law, qpos, qvel, rpy, far, zero, zero)
    free = fast_ctrl(law, qpos, qvel, rpy, far, zero, zero, clamp=False)
    assert free.max() > law.ctrl_hi.max()
    np.testing.assert_allclose(np.clip(free, law.ctrl_lo, law.ctrl_hi), clamped, atol=1e-12)


@pytest.mark.parametrize("mode", ["default", "paper"])
def test_on_the_reference_at_rest_it_commands_hover(mode):
    f = airframe("os4")
    law = make_law(f, mode=mode)
    qpos, qvel = np.zeros((3, 7)), np.zeros((3, 6))
    qpos[:, :3] = [[0, 0, 5], [100, -40, 300], [4000, 6000, 900]]
    zero = np.zeros((3, 3))
    ctrl = fast_ctrl(law, qpos, qvel, np.zeros((3, 3)), qpos[:, :3].copy(), zero, zero)
    np.testing.assert_allclose(ctrl, np.tile(f.hover_ctrl, (3, 1)), atol=1e-9)


def test_tilt_is_limited_in_default_mode_not_in_paper_mode():
    f = airframe("os4")
    for mode, expect in (("default", Gains().tilt_max), ("paper", math.pi / 2)):
        law = make_law(f, mode=mode)
        force = np.array([[1e3, 0.0, G], [0.0, -1e3, G]])  # far too much horizontal demand
        from flight.cascade import tilt_reference

        att = tilt_reference(law, force, np.zeros(2))
        assert att[0, 1] == pytest.approx(expect) and att[1, 0] == pytest.approx(expect)


def test_the_controller_is_yaw_aware():
    """Turning the whole situation about z (state, reference, yaw reference) turns nothing in
    the body frame: the rotor commands are the same."""
    law = make_law(airframe("os4"))
    qpos, qvel, rpy = state(4, tilt=0.2)
    ref_p, ref_v = qpos[:, :3] + RNG.normal(0, 0.3, (4, 3)), RNG.normal(0, 1, (4, 3))
    ref_a, yaw_ref = RNG.normal(0, 1, (4, 3)), RNG.uniform(-1, 1, 4)
    base = fast_ctrl(law, qpos, qvel, rpy, ref_p, ref_v, ref_a, yaw_ref)
    alpha = 1.1
    rz = Rotation.from_euler("z", alpha)
    q2, v2 = qpos.copy(), qvel.copy()
    q2[:, :3], v2[:, :3] = rz.apply(qpos[:, :3]), rz.apply(qvel[:, :3])  # body rates unchanged
    r2 = rpy.copy()
    r2[:, 2] = (rpy[:, 2] + alpha + math.pi) % (2 * math.pi) - math.pi
    turned = fast_ctrl(
        law, q2, v2, r2, rz.apply(ref_p), rz.apply(ref_v), rz.apply(ref_a), yaw_ref + alpha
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


def test_euler_from_xmat_matches_scipy():
    rpy = np.column_stack([RNG.uniform(-1.2, 1.2, (50, 2)), RNG.uniform(-3, 3, 50)])
    np.testing.assert_allclose(euler_from_xmat(xmat_of(rpy)), rpy, atol=1e-12)


def test_fast_path_checks_its_arrays():
    law = make_law(airframe("os4"))
    with pytest.raises(ValueError, match="C-contiguous"):
        FastCascade(
            law,
            qpos=np.zeros((2, 7)),
            qvel=np.zeros((2, 6)),
            xmat=np.zeros((2, 9)),
            out=np.zeros((4, 2)).T,
        )
    with pytest.raises(ValueError, match=r"\(U, 7\)"):
        FastCascade(
            law,
            qpos=np.zeros((2, 3)),
            qvel=np.zeros((2, 6)),
            xmat=np.zeros((2, 9)),
            out=np.zeros((2, 4)),
        )
