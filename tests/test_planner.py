"""The planner end to end on the paper's scenarios (planner.api, Chen et al. 2014, Secs. 2-4, 6-7).

Tolerances are the bounds the planner is held to; the measured values are far inside them.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from harness.setup import load_scenario, scenario_from_dict
from planner import plan
from planner.api import Plan, formed_times
from planner.reference import shortest_path
from terrain.scenario_world import build_scenario_world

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
    return s, plan(s, build_scenario_world(s))


@pytest.fixture(scope="module")
def complex_():
    s = load_scenario(ROOT / "scenarios" / "complex.toml")
    return s, plan(s, build_scenario_world(s))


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
            [
                *("t", "names", "p", "v", "a", "target", "influence", "formed_time", "reached"),
                *("guide", "provenance"),
            ]
        )
    back = Plan.load(path)
    assert back.names == pl.names and back.reached == pl.reached
    assert back.provenance == pl.provenance and back.provenance["planner"] == "uavform"
    # plan.npz: the leader's target row is the mission target T itself.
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
    w = build_scenario_world(s)
    pts = pl.p.reshape(-1, 3)
    assert w.height_above_surface(pts).min() >= s.terrain.clearance
    assert w.zone_signed_distance(pts).min() > 0.0
    lo, hi = np.array(s.world.lo), np.array(s.world.hi)
    assert np.all(pts >= lo) and np.all(pts <= hi)


def test_complex_formation_error_outside_influence(complex_):
    s, pl = complex_
    assert np.all(np.isfinite(pl.formed_time))
    # the paper's claim for the complex scenario (Fig. 18); measured 1.8 m to the planner's
    # targets, which outside d_safe of the obstacles are the rigid slots of Eq. 8
    assert scored_formation_error(pl).max() < 8.0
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
        build_scenario_world(s),
        s.world,
        s.terrain.clearance,
        s.starts[0],
        s.target.position,
        h_xy=h_xy,
        h_z=h_z,
    )
    pts = ref.points
    assert (
        build_scenario_world(s).zone_signed_distance(pts).min() >= -1e-6
    )  # the reference is clear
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
            # once formed (a wingman closing in on its slot at full speed overshoots it once)
            keep = np.flatnonzero((np.abs(x) > 0.05) & (pl.t >= pl.formed_time[i]))
            flips = keep[np.flatnonzero(np.diff(np.sign(x[keep])) != 0)]
            assert len(flips) < 0.001 * len(pl.t)
            assert len(flips) < 2 or np.diff(pl.t[flips]).min() >= 2.0


def test_never_reaching_the_target_is_a_plan_that_says_so():
    # not an error: the harness flies and scores it, and its leader_reached bound fails
    from planner.api import unreached_message

    s = load_scenario(ROOT / "scenarios" / "simple.toml")
    s = s.replace(planner=type(s.planner)(**{**s.planner.__dict__, "t_max": 50.0}))
    pl = plan(s, build_scenario_world(s))
    assert not pl.reached and pl.t[-1] == pytest.approx(50.0)
    assert re.match(r"lead at t = 50\.0 s, .*did not reach the target", unreached_message(pl, s))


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
    plan(s, build_scenario_world(s), progress=seen.append)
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
