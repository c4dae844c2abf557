"""The planner end to end on the paper's scenarios (planner.api, PAPER.md sections 1, 2, 4).

Tolerances are the issue's "done when" bounds; the measured values are far inside them.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from contract.planning import Limits, PlannerParams
from harness.inputs import load_scenario, scenario_from_dict
from planner import PlanningError, plan
from planner.api import Plan, formed_times
from planner.reference import shortest_path
from terrain.scenario_world import world_of

ROOT = Path(__file__).resolve().parents[1]
LIMIT_SLACK = 1e-9  # relative: the limits are enforced exactly, up to float rounding


def separations_after_apart(p: np.ndarray, radius: float) -> float:
    """The least pair distance, each pair counted from when it first was ``radius`` apart."""
    best = math.inf
    for i in range(p.shape[0]):
        for j in range(i + 1, p.shape[0]):
            d = np.linalg.norm(p[i] - p[j], axis=-1)
            apart = np.flatnonzero(d >= radius)
            if apart.size:
                best = min(best, float(d[apart[0] :].min()))
    return best


def scored_formation_error(pl: Plan) -> np.ndarray:
    """(U,) m: max |p_i - T*_i| once formed and outside the influence (leader: 0)."""
    err = np.linalg.norm(pl.p - pl.target, axis=-1)
    out = np.zeros(len(pl.names))
    for i in range(1, len(pl.names)):
        m = (pl.t >= pl.formed_time[i]) & ~pl.influence[i]
        out[i] = err[i][m].max() if m.any() else 0.0
    return out


def assert_within_limits(pl: Plan, lim) -> None:
    vh = np.linalg.norm(pl.v[..., :2], axis=-1).max()
    vv = np.abs(pl.v[..., 2]).max()
    ah = np.linalg.norm(pl.a[..., :2], axis=-1).max()
    av = np.abs(pl.a[..., 2]).max()
    assert vh <= lim.v_horizontal * (1 + LIMIT_SLACK)
    assert vv <= lim.v_vertical * (1 + LIMIT_SLACK)
    assert ah <= lim.a_horizontal * (1 + LIMIT_SLACK)
    assert av <= lim.a_vertical * (1 + LIMIT_SLACK)


@pytest.fixture(scope="module")
def simple():
    s = load_scenario(ROOT / "scenarios" / "simple.toml")
    return s, plan(s)


@pytest.fixture(scope="module")
def complex_():
    s = load_scenario(ROOT / "scenarios" / "complex.toml")
    return s, plan(s)


def test_simple_leader_flies_the_straight_segment(simple):
    s, pl = simple
    a, b = pl.p[0, 0], np.array(s.target.position)
    f = np.clip((pl.p[0] - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    lateral = np.linalg.norm(pl.p[0] - (a + f[:, None] * (b - a)), axis=1)
    assert lateral.max() < 1.0
    assert pl.reached and np.linalg.norm(pl.p[0, -1] - b) < s.planner.arrive_tol


def test_simple_formation_forms_and_holds(simple):
    s, pl = simple
    assert np.all(np.isfinite(pl.formed_time)) and np.all(pl.formed_time <= 400.0)
    assert scored_formation_error(pl).max() < 0.5
    # the wingmen end in their slots around the target, at rest
    assert np.all(np.linalg.norm(pl.p[1:, -1] - pl.target[1:, -1], axis=-1) < 0.5)
    assert np.all(np.linalg.norm(pl.v[:, -1], axis=-1) < s.planner.settle_speed)


def test_simple_separation_and_limits(simple):
    s, pl = simple
    assert separations_after_apart(pl.p, s.limits.separation) >= s.limits.separation
    assert_within_limits(pl, s.limits)


def test_simple_plan_is_uniform_and_consistent_with_eq1(simple):
    s, pl = simple
    dt = s.planner.dt
    assert np.allclose(np.diff(pl.t), dt)
    assert pl.p.shape == pl.v.shape == pl.a.shape == pl.target.shape == (5, len(pl.t), 3)
    assert np.allclose(pl.p[:, 1:], pl.p[:, :-1] + dt * pl.v[:, :-1] + 0.5 * dt**2 * pl.a[:, :-1])
    assert np.allclose(pl.v[:, 1:], pl.v[:, :-1] + dt * pl.a[:, :-1])


def test_coincident_starts_give_no_nan_and_separate(simple):
    s, pl = simple
    assert np.array_equal(s.starts[0], s.starts[3])  # Table 1: lead and wingman 3 coincide
    for arr in (pl.p, pl.v, pl.a, pl.target):
        assert np.all(np.isfinite(arr))
    d = np.linalg.norm(pl.p[0] - pl.p[3], axis=-1)
    assert d[0] == 0.0 and d.max() > 100.0
    apart = np.flatnonzero(d >= s.limits.separation)[0]
    assert pl.t[apart] < 30.0 and d[apart:].min() >= s.limits.separation


def test_frame_is_defined_with_the_leader_at_rest(simple):
    s, pl = simple
    # at t = 0 the leader is at rest: the frame points along the route (here straight at T)
    assert np.allclose(pl.v[0, 0], 0.0)
    heading = np.array(s.target.position) - pl.p[0, 0]
    heading[2] = 0.0
    heading /= np.linalg.norm(heading)
    right_front = pl.p[0, 0] + 200.0 * (
        -0.5 * heading + math.sqrt(3) / 2 * np.array([heading[1], -heading[0], 0.0])
    )
    # (the frame is inclined with the route's climb, which moves the slot 0.3 m horizontally)
    assert np.linalg.norm(pl.target[1, 0, :2] - right_front[:2]) < 1.0
    # at the end the leader is at rest again and the slots hold the last heading
    last = pl.target[1:, -1] - pl.p[0, -1]
    before = pl.target[1:, -200] - pl.p[0, -200]
    assert np.allclose(last, before, atol=0.5)


def test_plan_round_trips_through_npz(simple, tmp_path):
    _, pl = simple
    path = tmp_path / "plan.npz"
    pl.save(path)
    with np.load(path) as data:
        assert sorted(data.files) == sorted(
            ["t", "names", "p", "v", "a", "target", "influence", "formed_time", "reached", "guide"]
        )
    back = Plan.load(path)
    assert back.names == pl.names and back.reached == pl.reached
    # SPEC.md: the leader's target row is the mission target T itself.
    assert np.all(back.target[0] == np.asarray(simple[0].target.position))
    assert np.allclose(back.guide[-1], simple[0].target.position, atol=1e-6)
    for key in ("t", "p", "v", "a", "target", "influence", "formed_time", "guide"):
        assert np.array_equal(getattr(back, key), getattr(pl, key), equal_nan=True)


def test_complex_leader_reaches_the_target(complex_):
    s, pl = complex_
    assert pl.reached
    assert np.linalg.norm(pl.p[0, -1] - np.array(s.target.position)) < s.planner.arrive_tol


def test_complex_no_uav_in_a_zone_or_under_the_clearance(complex_):
    s, pl = complex_
    w = world_of(s)
    pts = pl.p.reshape(-1, 3)
    assert w.height_above_surface(pts).min() >= s.terrain.clearance
    assert w.zone_signed_distance(pts).min() > 0.0
    lo, hi = np.array(s.world.lo), np.array(s.world.hi)
    assert np.all(pts >= lo) and np.all(pts <= hi)


def test_complex_formation_error_outside_influence(complex_):
    s, pl = complex_
    assert np.all(np.isfinite(pl.formed_time))
    assert scored_formation_error(pl).max() < 2.0
    assert separations_after_apart(pl.p, s.limits.separation) >= s.limits.separation
    assert_within_limits(pl, s.limits)


def test_complex_path_length_within_125_percent_of_the_shortest(complex_):
    s, pl = complex_
    length = np.linalg.norm(np.diff(pl.p[0], axis=0), axis=1).sum()
    # the straight segment is a lower bound of the shortest collision-free path
    assert length <= 1.25 * np.linalg.norm(np.array(s.target.position) - s.starts[0])


@pytest.mark.parametrize(
    "h_xy, h_z", [(50.0, 25.0), pytest.param(25.0, 12.5, marks=pytest.mark.slow)]
)
def test_complex_path_length_against_the_shortest_path_estimate(complex_, h_xy, h_z):
    s, pl = complex_
    length = np.linalg.norm(np.diff(pl.p[0], axis=0), axis=1).sum()
    ref = shortest_path(
        world_of(s),
        s.world,
        s.terrain.clearance,
        s.starts[0],
        s.target.position,
        h_xy=h_xy,
        h_z=h_z,
    )
    pts = ref.points
    assert world_of(s).zone_signed_distance(pts).min() >= -1e-6  # the reference is clear
    assert ref.straight <= ref.length <= length <= 1.25 * ref.length


def test_complex_flies_smoothly_near_obstacles(complex_):
    s, pl = complex_
    dt = s.planner.dt
    jerk = np.linalg.norm(np.diff(pl.a, axis=1), axis=-1) / dt  # (U, N-1) m/s^3
    late = pl.t[1:] > 5.0  # the first seconds hold the coincident start's push apart
    assert jerk[:, late].max() < 10.0
    # no chattering: an acceleration component (beyond 0.05 m/s^2) changes sign rarely, and
    # never twice within 2 s (chattering would flip it every step or two)
    for i in range(pl.a.shape[0]):
        for ax in range(3):
            x = pl.a[i, :, ax]
            keep = np.flatnonzero(np.abs(x) > 0.05)
            flips = keep[np.flatnonzero(np.diff(np.sign(x[keep])) != 0)]
            assert len(flips) < 0.001 * len(pl.t)
            assert len(flips) < 2 or np.diff(pl.t[flips]).min() >= 2.0


def test_never_reaching_the_target_is_a_planning_error():
    s = load_scenario(ROOT / "scenarios" / "simple.toml")
    s = s.replace(planner=type(s.planner)(**{**s.planner.__dict__, "t_max": 50.0}))
    with pytest.raises(PlanningError, match=r"lead at t = 5\d\.\d s, .*did not reach the target"):
        plan(s)


def test_progress_is_reported_monotonically():
    s = scenario_from_dict(
        {
            "name": "tiny",
            "world": {"x": [0.0, 1500.0], "y": [0.0, 1000.0], "z": [0.0, 500.0]},
            "uav": [
                {"name": "lead", "start": [100.0, 500.0, 200.0]},
                {"name": "w1", "start": [50.0, 400.0, 200.0]},
            ],
            "target": {"position": [1400.0, 500.0, 250.0]},
            "formation": {"spacing": 50.0},
            "planner": {"dt": 0.2},
        }
    )
    seen = []
    plan(s, progress=seen.append)
    assert 1 < len(seen) <= 300
    assert seen[-1] == 1.0 and np.all(np.diff(seen) >= 0.0)


def test_formed_time_needs_the_hold():
    t = np.arange(0.0, 100.0, 1.0)
    p = np.zeros((2, 100, 3))
    target = np.zeros_like(p)
    target[1, :, 0] = np.where((t < 20) | ((t >= 30) & (t < 35)), 5.0, 0.0)
    ft = formed_times(t, p, target, tol=0.5, hold=12.0)  # [20, 30) is too short a stay
    assert ft[0] == 0.0 and ft[1] == 35.0
    target[1, :, 0] = 5.0
    assert np.isnan(formed_times(t, p, target, tol=0.5, hold=12.0)[1])


# The named steps of the loop (planner.steering, planner.dynamics, planner.core), each against
# a hand computation.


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
