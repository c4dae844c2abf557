"""The formation geometry (Chen et al. 2014, Sec. 3, Eqs. 5-8): the slots (planner.formation) and
the slot frame of the compiled planner (planner.kernel_frame), against closed forms and its
source run interpreted."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contract.planning import FormationSpec
from planner import formation, kernel_frame
from tests.interpreted import interpreted


def test_herringbone_slots_alternate_arms_at_the_spacing():
    s = formation.slots(FormationSpec(spacing=200.0, angle_deg=120.0), 4)
    # wingman 1 right-front, 2 left-front, 3 right-rear, 4 left-rear (y is left)
    assert s[0, 1] < 0 < s[1, 1] and s[2, 1] < 0 < s[3, 1]
    assert np.all(s[:, 0] < 0)  # all behind the leader
    assert np.allclose(np.linalg.norm(s, axis=1), [200, 200, 400, 400])
    assert np.linalg.norm(s[2] - s[0]) == pytest.approx(200.0)  # neighbours on an arm
    half = np.degrees(np.arctan2(np.abs(s[:, 1]), -s[:, 0]))
    assert np.allclose(half, 60.0)  # the arms are the apex angle apart
    assert np.allclose(s[:, 2], 0.0)


def test_custom_slots_are_used_verbatim():
    spec = FormationSpec(shape="custom", slots=((-10.0, 5.0, 1.0), (-20.0, -5.0, 0.0)))
    assert np.array_equal(formation.slots(spec, 2), np.array(spec.slots))
    with pytest.raises(ValueError, match="needs 3 slots"):
        formation.slots(spec, 3)


def rotation(psi: float, theta: float) -> np.ndarray:
    rot = np.zeros((3, 3))
    kernel_frame.rotation(psi, theta, rot)
    return rot


@settings(max_examples=30, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-1.2, 1.2))
def test_rotation_is_the_velocity_frame(psi, theta):
    r = rotation(psi, theta)
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    v = np.array(
        [math.cos(theta) * math.cos(psi), math.cos(theta) * math.sin(psi), math.sin(theta)]
    )
    assert np.allclose(r[:, 0], v)  # x along the velocity
    assert r[2, 1] == pytest.approx(0.0, abs=1e-12)  # y horizontal: no roll
    assert r[2, 2] >= 0.0  # z up


@settings(max_examples=30, deadline=None)
@given(
    st.floats(-math.pi, math.pi),
    st.floats(-0.5, 0.5),
    st.lists(st.floats(-1000, 1000), min_size=3, max_size=3),
)
def test_virtual_targets_are_rigid_in_the_leader_frame(psi, theta, lead):
    s = formation.slots(FormationSpec(), 4)
    p = np.array(lead)
    t = np.zeros_like(s)
    kernel_frame.virtual_targets(p, s, rotation(psi, theta), t)
    # Eq. 8 read back: expressed in the leader's velocity frame they are the slots
    body = (t - p) @ rotation(psi, theta)
    assert np.allclose(body, s, atol=1e-9)
    d_body = np.linalg.norm(s[:, None] - s[None], axis=-1)
    d_world = np.linalg.norm(t[:, None] - t[None], axis=-1)
    assert np.allclose(d_world, d_body, atol=1e-9)


def test_rotation_and_targets_compiled_are_interpreted():
    s = formation.slots(FormationSpec(), 4)
    p, rot, t = np.array([10.0, -20.0, 300.0]), rotation(0.7, 0.2), np.zeros_like(s)
    kernel_frame.virtual_targets(p, s, rot, t)
    _, (*_, rot_i) = interpreted("planner.kernel_frame", "rotation", 0.7, 0.2, np.zeros((3, 3)))
    _, (*_, t_i) = interpreted(
        "planner.kernel_frame", "virtual_targets", p, s, rot, np.zeros_like(s)
    )
    assert np.array_equal(rot_i, rot) and np.array_equal(t_i, t)


def _limits(rate_max, accel_max, tau, theta_max=0.4, speed_min=1.0):
    return formation.FrameLimits(rate_max, accel_max, tau, theta_max, speed_min).record()


def _toward(frame, psi, theta, lim, dt, n):
    """n steps of the frame (4,) toward the fixed direction (psi, theta) (follow_leader with
    a velocity along it and above speed_min); the rates of each step."""
    d = np.array([math.cos(theta) * math.cos(psi), math.cos(theta) * math.sin(psi),
                  math.sin(theta)]) * 10.0  # fmt: skip
    rates, tmp = [], np.zeros(4)
    for _ in range(n):
        kernel_frame.follow_leader(frame, *d, np.zeros(3), dt, lim, tmp)
        rates.append(frame[2:].copy())
    return np.array(rates)


def test_frame_is_defined_at_rest_and_holds_its_heading():
    tangent = np.array([0.6, 0.8, 0.0])
    lim = _limits(0.01, 1e-3, 20.0)
    frame, tmp = np.zeros(4), np.zeros(4)
    # at rest the frame turns toward the tangent (v + max(0, v0 - |v|) t)
    for _ in range(10000):
        kernel_frame.follow_leader(frame, 0.0, 0.0, 0.0, tangent, 0.1, lim, tmp)
    assert tmp[0] == pytest.approx(math.atan2(0.8, 0.6)) and tmp[1] == pytest.approx(0.0)
    assert frame[0] == pytest.approx(math.atan2(0.8, 0.6)) and frame[2] == pytest.approx(0.0)
    # a fast leader uses its own velocity
    kernel_frame.follow_leader(frame, 0.0, -5.0, 0.0, tangent, 0.1, lim, tmp)
    assert tmp[0] == pytest.approx(-math.pi / 2)
    # along_velocity: Eqs. 5-8, holding below speed_min
    f = np.zeros(4)
    kernel_frame.along_velocity(f, 0.0, 3.0, 3.0, 1.0)
    assert f[0] == pytest.approx(math.pi / 2) and f[1] == pytest.approx(math.pi / 4)
    kernel_frame.along_velocity(f, 0.5, 0.0, 0.0, 1.0)
    assert f[0] == pytest.approx(math.pi / 2)


def test_frame_turns_with_bounded_rate_and_angular_acceleration():
    lim = _limits(0.01, 2e-4, 20.0)
    frame = np.zeros(4)
    rates = _toward(frame, 2.0, 0.2, lim, 0.1, 4000)
    assert np.abs(rates).max() <= 0.01 + 1e-12
    assert np.abs(np.diff(rates, axis=0)).max() <= 2e-4 * 0.1 + 1e-12
    assert frame[0] == pytest.approx(2.0, abs=1e-3) and frame[1] == pytest.approx(0.2, abs=1e-3)
    # the wrap-around takes the short way
    g = np.array([3.1, 0.0, 0.0, 0.0])
    _toward(g, -3.1, 0.0, lim, 0.1, 2000)
    assert abs((g[0] + 3.1 + math.pi) % (2 * math.pi) - math.pi) < 1e-3
    _, after = interpreted("tests.test_formation", "_toward", np.zeros(4), 2.0, 0.2, lim, 0.1, 50)
    one = np.zeros(4)
    _toward(one, 2.0, 0.2, lim, 0.1, 50)
    assert np.array_equal(after[0], one)


def test_frame_limits_of_the_default_formation():
    from contract.planning import Limits, PlannerParams

    s = formation.slots(FormationSpec(), 4)  # the outermost slots 400 m from the leader
    lim, prm = Limits(), PlannerParams()
    f = formation.FrameLimits.of(s, lim, prm)
    # half the margin between the cruise speed (half the limits) and the limits, at 400 m
    assert f.rate_max == pytest.approx(0.5 * 0.5 * 5.0 / 400.0)
    assert f.theta_max == pytest.approx(math.atan(5.0 / 10.0))
    assert f.accel_max == prm.frame_accel and f.speed_min == prm.frame_speed_min
    assert f.tau == prm.frame_tau == 20.0
    # a small formation's rate is capped (frame_rate_cap), not set by its slots' speed
    tiny = formation.FrameLimits.of(s / 100.0, lim, prm)
    assert tiny.rate_max == prm.frame_rate_cap == 0.2 < 1.25 / 4.0


def test_follow_leader_turns_the_frame_toward_the_leader_velocity():
    lim = _limits(0.01, 2e-4, 20.0, theta_max=0.3)
    f, tmp = np.zeros(4), np.zeros(4)
    north, east = np.array([0.0, 8.0, 8.0]), np.array([1.0, 0.0, 0.0])
    kernel_frame.follow_leader(f, *north, east, 0.1, lim, tmp)
    # one step toward the velocity's direction, its inclination clipped to theta_max
    assert tmp[0] == pytest.approx(math.pi / 2) and tmp[1] == pytest.approx(0.3)
    assert f[2] == pytest.approx(2e-4 * 0.1) and f[3] == pytest.approx(2e-4 * 0.1)
    for _ in range(6000):
        kernel_frame.follow_leader(f, *north, east, 0.1, lim, tmp)
    assert f[0] == pytest.approx(math.pi / 2, abs=1e-3) and f[1] == pytest.approx(0.3)
    # at rest the frame turns to the guide path's tangent instead
    for _ in range(6000):
        kernel_frame.follow_leader(f, 0.0, 0.0, 0.0, east, 0.1, lim, tmp)
    assert f[0] == pytest.approx(0.0, abs=1e-3) and f[1] == pytest.approx(0.0, abs=1e-3)
