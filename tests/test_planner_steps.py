"""The named steps of the planner's loop (planner.steering, planner.dynamics, planner.core),
each called on its own against a hand computation, and the [planner] tuning fields.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from contract.planning import Limits, PlannerParams
from harness.inputs import scenario_from_dict
from terrain.scenario_world import world_of


def _far_from_every_obstacle(n: int):
    """The ``Nearby`` of n UAVs whose gaps are all lower bounds far beyond d_safe."""
    from planner.proximity import Nearby

    return Nearby(np.full((1, n), 1e4), np.zeros((1, n, 3)), np.zeros(n, bool))


def test_reference_motion_differentiates_a_parabola():
    from planner.steering import ReferenceHistory, reference_motion

    dt, acc = 0.1, np.array([[0.2, -0.1, 0.05]])
    r0, v0 = np.array([[10.0, 20.0, 30.0]]), np.array([[1.0, 2.0, -0.5]])
    tau = PlannerParams().ff_tau
    first = reference_motion(ReferenceHistory.at_rest(1), r0, dt, tau)
    # the first reference counts as having been there at rest
    assert np.array_equal(first.velocity, np.zeros((1, 3)))
    assert np.array_equal(first.acceleration, np.zeros((1, 3)))
    # step 1: the second difference sees a jump from rest, (r1 - r0) / dt^2, low-passed once
    r1 = r0 + v0 * dt + 0.5 * acc * dt * dt
    blend = dt / (tau + dt)
    m = reference_motion(first.history, r1, dt, tau)
    acc1 = blend * (r1 - r0) / dt**2
    assert np.allclose(m.acceleration, acc1, rtol=1e-12)
    assert np.allclose(m.velocity, (r1 - r0) / dt + 0.5 * dt * acc1, rtol=1e-12)
    assert m.history.last is r1 and m.history.before is r0
    for k in range(2, 200):
        t = k * dt
        m = reference_motion(m.history, r0 + v0 * t + 0.5 * acc * t * t, dt, tau)
    # after 20 s (66 time constants) the filter has forgotten the jump: exact derivatives
    assert np.allclose(m.acceleration, acc, rtol=1e-9, atol=1e-12)
    assert np.allclose(m.velocity, v0 + acc * t, rtol=1e-9)


def test_potential_force_far_from_everything_is_the_attraction():
    from planner.dynamics import potential_force

    prm, lim = PlannerParams(), Limits()
    p = np.array([[0.0, 0.0, 100.0], [-500.0, 0.0, 100.0]])
    ref = p + np.array([[10.0, 0.0, 0.0], [0.0, -50.0, 3.0]])
    e_sat = p - ref  # within d_att: not saturated
    q, nearest = potential_force(p, ref, e_sat, _far_from_every_obstacle(2), -0.004, prm, lim)
    assert np.array_equal(q, -0.004 * e_sat)  # 2 k_att (r - p), nothing else
    assert np.allclose(nearest, 500.0)
    # two UAVs a little beyond the separation: the wingman is pushed away from the leader
    # with the exponential field of the gap d (Sec. 3.3), the leader is not
    p = np.array([[0.0, 0.0, 100.0], [-30.0, 0.0, 100.0]])
    q, _ = potential_force(p, p, np.zeros_like(p), _far_from_every_obstacle(2), -0.004, prm, lim)
    d = 30.0 - lim.separation
    mag = 2.0 * prm.k_rep_uav * prm.l_rep_uav * max(d, 1 / math.sqrt(2 * prm.l_rep_uav))
    mag *= math.exp(-prm.l_rep_uav * max(d, 1 / math.sqrt(2 * prm.l_rep_uav)) ** 2)
    assert np.allclose(q, [[0.0, 0.0, 0.0], [-mag, 0.0, 0.0]])


def test_constrained_acceleration_bounds_the_jerk_and_governs_the_speed():
    from planner.dynamics import HardBounds, constrained_acceleration

    prm, lim = PlannerParams(), Limits()
    hard = HardBounds(None, 30.0, 20.0, np.full(3, -1e5), np.full(3, 1e5))
    p, v = np.zeros((1, 3)), np.zeros((1, 3))
    near = _far_from_every_obstacle(len(p))
    q, u = np.array([[5.0, 0.0, -3.0]]), np.zeros((1, 3))
    a = constrained_acceleration(q, u, p, v, np.zeros((1, 3)), near, prm, lim, hard)
    step = prm.jerk_max * prm.dt  # from rest: each axis moves by at most jerk_max dt
    assert np.allclose(a, [[step, 0.0, -step]], rtol=1e-12)
    # the drag is part of the command: a = q + u - kz v
    v = np.array([[2.0, 0.0, 0.0]])
    a_prev = np.array([[0.1, 0.0, 0.0]])
    a = constrained_acceleration(np.zeros((1, 3)), u, p, v, a_prev, near, prm, lim, hard)
    assert a[0, 0] == pytest.approx(-prm.kz * 2.0, rel=1e-12)
    # near the horizontal speed limit the speed may rise by at most (limit - speed) / tau
    v = np.array([[lim.v_horizontal - 0.01, 0.0, 0.0]])
    a = constrained_acceleration(
        np.array([[0.2 + prm.kz * v[0, 0], 0.0, 0.0]]),
        u,
        p,
        v,
        np.array([[0.2, 0.0, 0.0]]),
        near,
        prm,
        lim,
        hard,
    )
    assert a[0, 0] == pytest.approx(0.01 / prm.speed_tau, rel=1e-9)


def test_integrate_is_eq1_in_free_space_and_keeps_the_box():
    from planner.dynamics import HardBounds, integrate

    dt = 0.1
    hard = HardBounds(None, 30.0, 20.0, np.zeros(3), np.full(3, 1000.0))
    p = np.array([[500.0, 500.0, 500.0], [999.95, 500.0, 500.0]])
    v = np.array([[1.0, -2.0, 0.5], [1.0, 0.0, 0.0]])
    a = np.array([[0.3, 0.0, -1.0], [0.0, 0.0, 0.0]])
    p1, v1, events = integrate(p, v, a, _far_from_every_obstacle(len(p)), dt, hard)
    assert np.array_equal(p1[0], p[0] + dt * v[0] + 0.5 * dt * dt * a[0])
    assert np.array_equal(v1[0], v[0] + dt * a[0])
    # the second left the box: projected back onto it, its outward velocity removed
    assert events == 1 and p1[1, 0] == 1000.0 and v1[1, 0] == 0.0


def test_leader_reference_cruises_waits_and_stops_at_the_end():
    from planner.guide import GuidePath
    from planner.steering import LeaderReference, advance_leader_reference, ramp_down

    assert [ramp_down(x, 10.0) for x in (0.0, 5.0, 7.5, 10.0, 20.0)] == [1.0, 1.0, 0.5, 0.0, 0.0]
    prm = PlannerParams()
    s = np.array([0.0, 50.0, 99.0, 100.0])  # a cap of 2 m/s braking to 0 over the last metre
    guide = GuidePath(
        np.stack([s, 0 * s, 0 * s], axis=1),
        s,
        np.tile([1.0, 0.0, 0.0], (4, 1)),
        np.array([2.0, 2.0, 2.0, 0.0]),
    )
    lead = LeaderReference.start(guide)
    assert lead.s == 0.0 and lead.speed == 0.0 and np.array_equal(lead.tangent, [1, 0, 0])
    lead = advance_leader_reference(lead, guide, prm.dt, 0.0, 0.0, prm)
    assert lead.s == 0.0 and lead.speed == pytest.approx(prm.ref_accel * prm.dt)
    for _ in range(300):  # 30 s: up to the cap of 2 m/s at 0.1 m/s^2 (20 s)
        lead = advance_leader_reference(lead, guide, prm.dt, 0.0, 0.0, prm)
    assert lead.speed == pytest.approx(2.0)
    held = advance_leader_reference(lead, guide, prm.dt, prm.wait_lag, 0.0, prm)
    assert held.speed == pytest.approx(2.0 - prm.ref_accel * prm.dt)  # a wingman lags: slow
    held = advance_leader_reference(lead, guide, prm.dt, 0.0, prm.leash, prm)
    assert held.speed == pytest.approx(2.0 - prm.ref_accel * prm.dt)  # the leader lags: slow
    for _ in range(2000):
        lead = advance_leader_reference(lead, guide, prm.dt, 0.0, 0.0, prm)
    assert 100.0 - 1e-9 <= lead.s <= 100.0 and lead.speed == 0.0 and lead.at_end(guide)
    assert np.allclose(lead.point, [100.0, 0.0, 0.0], atol=1e-9)


def test_wingmen_lag_is_along_the_frame_forward_axis():
    from planner.formation import FrameState
    from planner.steering import wingmen_lag

    frame = FrameState(math.pi / 2, 0.3)  # flying north (and climbing: not counted)
    p = np.zeros((3, 3))
    ref = np.array([[0.0, 0.0, 0.0], [5.0, 30.0, 9.0], [0.0, -10.0, 0.0]])
    assert wingmen_lag(ref, p, frame, np.array([False, False])) == pytest.approx(30.0)
    assert wingmen_lag(ref, p, frame, np.array([True, False])) == 0.0  # moved: 0; other ahead
    assert wingmen_lag(ref[:1], p[:1], frame, np.zeros(0, bool)) == 0.0


def test_the_stop_test_needs_the_path_end_the_target_and_rest():
    from planner.core import leader_arrived, mission_complete
    from planner.guide import GuidePath
    from planner.steering import LeaderReference

    s = np.array([0.0, 10.0])
    guide = GuidePath(np.stack([s, 0 * s, 0 * s], 1), s, np.tile([1.0, 0, 0], (2, 1)), 0 * s)
    end = LeaderReference(10.0, 0.0, np.array([10.0, 0, 0]), np.array([1.0, 0, 0]))
    before = LeaderReference(9.0, 0.1, np.array([9.0, 0, 0]), np.array([1.0, 0, 0]))
    target = np.array([10.0, 0.0, 0.0])
    assert leader_arrived(np.array([10.5, 0.0, 0.5]), target, 1.0)
    assert not leader_arrived(np.array([11.0, 0.5, 0.0]), target, 1.0)
    rest, moving = np.zeros((2, 3)), np.array([[0.0, 0.0, 0.0], [0.0, 0.06, 0.0]])
    assert mission_complete(end, guide, True, rest, 0.05)
    assert not mission_complete(before, guide, True, rest, 0.05)
    assert not mission_complete(end, guide, False, rest, 0.05)
    assert not mission_complete(end, guide, True, moving, 0.05)


def test_the_tuning_fields_come_from_the_planner_table():
    from contract.errors import ScenarioError
    from planner.core import Mission

    base = {
        "name": "tuned",
        "world": {"x": [0.0, 1500.0], "y": [0.0, 1000.0], "z": [0.0, 500.0]},
        "uav": [
            {"name": "lead", "start": [100.0, 500.0, 200.0]},
            {"name": "w1", "start": [50.0, 400.0, 200.0]},
        ],
        "target": {"position": [1400.0, 500.0, 250.0]},
        "formation": {"spacing": 50.0},
    }
    tuned = {
        "speed_tau": 2.0,
        "ff_tau": 0.0,
        "fold_omega": 0.25,
        "fold_speed": 3.0,
        "fold_accel": 0.4,
        "fold_min_deg": 10.0,
        "frame_rate_cap": 0.1,
        "frame_tau": 5.0,
        "guide_radius": 100.0,
    }
    s = scenario_from_dict({**base, "planner": tuned})
    assert all(getattr(s.planner, k) == v for k, v in tuned.items())
    m = Mission.of(s, world_of(s))
    assert (m.arms.omega, m.arms.tip_speed, m.arms.tip_accel) == (0.25, 3.0, 0.4)
    assert m.arms.fold_min == pytest.approx(math.radians(10.0))
    assert m.frame.tau == 5.0 and m.frame.rate_max <= 0.1
    defaults = PlannerParams()
    assert (defaults.speed_tau, defaults.ff_tau, defaults.guide_radius) == (1.0, 0.3, 300.0)
    for key, bad in (("speed_tau", 0.0), ("ff_tau", -0.1), ("fold_min_deg", -91.0)):
        with pytest.raises(ScenarioError, match=rf"\[planner\] {key}"):
            scenario_from_dict({**base, "planner": {key: bad}})
