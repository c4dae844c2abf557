"""The formation geometry (planner.formation, Chen et al. 2014, Sec. 3, Eqs. 5-8)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contract.planning import FormationSpec
from planner import formation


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


@settings(max_examples=30, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-1.2, 1.2))
def test_rotation_is_the_velocity_frame(psi, theta):
    r = formation.rotation(psi, theta)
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
    t = formation.virtual_targets(p, formation.FrameState(psi, theta), s)
    # Eq. 8 read back: expressed in the leader's velocity frame they are the slots
    body = (t - p) @ formation.rotation(psi, theta)
    assert np.allclose(body, s, atol=1e-9)
    d_body = np.linalg.norm(s[:, None] - s[None], axis=-1)
    d_world = np.linalg.norm(t[:, None] - t[None], axis=-1)
    assert np.allclose(d_world, d_body, atol=1e-9)


def test_frame_is_defined_at_rest_and_holds_its_heading():
    tangent = np.array([0.6, 0.8, 0.0])
    d = formation.frame_direction(np.zeros(3), tangent, 1.0)
    psi, theta = formation.angles_of(d, 0.4)
    assert psi == pytest.approx(math.atan2(0.8, 0.6)) and theta == pytest.approx(0.0)
    # a slowly moving leader blends its velocity with the tangent; a fast one uses its velocity
    fast = formation.frame_direction(np.array([0.0, -5.0, 0.0]), tangent, 1.0)
    assert formation.angles_of(fast, 0.4)[0] == pytest.approx(-math.pi / 2)
    f = formation.FrameState(psi, theta)
    for _ in range(1000):
        f = f.follow(psi, theta, dt=0.1, rate_max=0.01, accel_max=1e-3, tau=20.0)
    assert f.psi == pytest.approx(psi) and f.psi_rate == pytest.approx(0.0)


def test_frame_turns_with_bounded_rate_and_angular_acceleration():
    f = formation.FrameState(0.0, 0.0)
    rates = []
    for _ in range(4000):
        f = f.follow(2.0, 0.2, dt=0.1, rate_max=0.01, accel_max=2e-4, tau=20.0)
        rates.append((f.psi_rate, f.theta_rate))
    rates = np.array(rates)
    assert np.abs(rates).max() <= 0.01 + 1e-12
    assert np.abs(np.diff(rates, axis=0)).max() <= 2e-4 * 0.1 + 1e-12
    assert f.psi == pytest.approx(2.0, abs=1e-3) and f.theta == pytest.approx(0.2, abs=1e-3)
    # the wrap-around takes the short way
    g = formation.FrameState(3.1, 0.0)
    for _ in range(2000):
        g = g.follow(-3.1, 0.0, dt=0.1, rate_max=0.01, accel_max=2e-4, tau=20.0)
    assert abs((g.psi + 3.1 + math.pi) % (2 * math.pi) - math.pi) < 1e-3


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
    limits = formation.FrameLimits(
        rate_max=0.01, accel_max=2e-4, tau=20.0, theta_max=0.3, speed_min=1.0
    )
    f = formation.FrameState(0.0, 0.0)
    north, east = np.array([0.0, 8.0, 8.0]), np.array([1.0, 0.0, 0.0])
    one = formation.follow_leader(f, north, east, limits, 0.1)
    # one step of FrameState.follow toward the velocity's direction, inclination clipped
    assert one == f.follow(math.pi / 2, 0.3, dt=0.1, rate_max=0.01, accel_max=2e-4, tau=20.0)
    for _ in range(6000):
        f = formation.follow_leader(f, north, east, limits, 0.1)
    assert f.psi == pytest.approx(math.pi / 2, abs=1e-3) and f.theta == pytest.approx(0.3)
    # at rest the frame turns to the guide path's tangent instead
    for _ in range(6000):
        f = formation.follow_leader(f, np.zeros(3), east, limits, 0.1)
    assert f.psi == pytest.approx(0.0, abs=1e-3) and f.theta == pytest.approx(0.0, abs=1e-3)
