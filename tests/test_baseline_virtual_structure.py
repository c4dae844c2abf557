"""The virtual-structure baseline (planner.baselines.virtual_structure, global_path, vs_timing):
the formation rigid in the scorer's own frame, every UAV within the limits, RRT*'s path clear of
the inflated obstacles and near the known shortest one, deterministic per seed, the joins apart.

Small in-memory missions: a flat 1 km box, three or four UAVs in a 50 m herringbone (cross
radius 43.3 m with two wingmen), with or without one weather cylinder that spans the box's height."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from contract.slots import FRAME_SPEED
from harness.setup import scenario_from_dict
from planner import plugins
from planner.api import PlanningError
from planner.baselines import global_path as gp
from planner.baselines import vs_timing
from planner.baselines.virtual_structure import clamp_into_box, plan
from scoring import rigid
from scoring.metrics import separations
from scoring.reference import reference_kinematics
from terrain.scenario_world import build_scenario_world

LEAD = [100.0, 0.0, 150.0]
TARGET = [900.0, 0.0, 150.0]
CYLINDER = {"kind": "weather", "center": [500.0, 0.0], "radius": 250.0, "z": [-10.0, 310.0]}
# Each wingman near its slot (-25, -+43.3, 0) m behind the leader, which flies east.
NEAR_SLOTS = [[75.0, -45.0, 150.0], [75.0, 45.0, 150.0]]


def mission(starts=NEAR_SLOTS, zones=(), lead=LEAD, x=(0.0, 1000.0), seed=3):
    uav = [{"name": "lead", "start": list(lead)}]
    uav += [{"name": f"w{i + 1}", "start": list(s)} for i, s in enumerate(starts)]
    return scenario_from_dict(
        {
            "name": "vs",
            "seed": seed,
            "world": {"x": list(x), "y": [-400.0, 400.0], "z": [0.0, 300.0]},
            "terrain": {"kind": "flat", "clearance": 30.0},
            "zones": list(zones),
            "formation": {"shape": "herringbone", "spacing": 50.0, "angle_deg": 120.0},
            "uav": uav,
            "target": {"position": TARGET},
        }
    )


@pytest.fixture(scope="module")
def around():
    """The mission round the cylinder, its world and its plan."""
    s = mission(zones=[CYLINDER])
    w = build_scenario_world(s)
    return s, w, plan(s, w)


def scorer_slots(s, w, p):
    """(W, N, 3) the scorer's rigid slots of plan p (scoring.rigid)."""
    start, target = s.uav[0].start, s.target.position
    rot = rigid.frame_rotations(rigid.frame_directions(rigid.leader_velocity(p), start, target))
    return rigid.rigid_slots(p.p[0], rot, rigid.offsets_of(s))


def moving_from(p) -> int:
    """The first sample at which the planned leader moves at the scorer's frame speed."""
    speed = np.linalg.norm(rigid.leader_velocity(p), axis=1)
    return int(np.argmax(speed >= FRAME_SPEED))


def assert_within_limits(s, p):
    """Every UAV's finite-difference speeds and accelerations, and the scorer's own on the
    flight's curve, within [limits]."""
    lim, tol = s.limits, 1e-6
    v = np.diff(p.p, axis=1) / p.dt
    a = np.diff(v, axis=1) / p.dt
    for x, h, z in ((v, lim.v_horizontal, lim.v_vertical), (a, lim.a_horizontal, lim.a_vertical)):
        assert np.hypot(x[..., 0], x[..., 1]).max() <= h * (1 + tol)
        assert np.abs(x[..., 2]).max() <= z * (1 + tol)
    k = reference_kinematics(s, p)
    assert k.v_horizontal_max <= lim.v_horizontal and k.v_vertical_max <= lim.v_vertical
    assert k.a_horizontal_max <= lim.a_horizontal and k.a_vertical_max <= lim.a_vertical


def test_the_formation_is_rigid_in_the_scorer_frame_once_the_structure_moves(around):
    s, w, p = around
    k0 = moving_from(p)
    dist = np.linalg.norm(p.p[1:] - scorer_slots(s, w, p), axis=-1)
    assert dist[:, k0:].max() <= 1e-6
    # the structure really turned round the cylinder (not a straight, trivially rigid flight)
    heading = np.degrees(np.arctan2(p.v[0, k0:, 1], p.v[0, k0:, 0]))
    assert np.ptp(heading) > 60.0
    # and on the outside of the turns a slot moved faster than the leader
    speeds = np.linalg.norm(np.diff(p.p[:, k0:], axis=1), axis=-1) / p.dt
    moving = speeds[0] > 2.0
    assert (speeds[1:, moving] / speeds[0, moving]).max() > 1.05
    assert_within_limits(s, p)


def test_the_plan_keeps_clear_of_the_obstacles_and_reaches_the_target(around):
    s, w, p = around
    q = p.p.reshape(-1, 3)
    assert w.height_above_surface(q).min() >= s.terrain.clearance - 1e-9
    assert w.zone_signed_distance(q).min() >= 0.0
    assert p.reached and np.linalg.norm(p.p[0, -1] - TARGET) < 1e-6
    plugins.check_plan(p, s, "virtual_structure")


def test_the_rounded_path_clears_the_inflated_cylinder_checked_densely():
    s = mission(zones=[CYLINDER])
    w = build_scenario_world(s)
    path = gp.structure_path(s, w)
    assert path.inflate == pytest.approx(50.0 * math.sin(math.radians(60.0)))
    for poly in (path.waypoints, path.curve):
        seg = np.diff(poly, axis=0)
        f = np.linspace(0.0, 1.0, 101)[:, None, None]
        pts = (poly[:-1][None] + f * seg[None]).reshape(-1, 3)
        # independently of the planner's checker: the cylinder's own axis distance
        radial = np.hypot(pts[:, 0] - 500.0, pts[:, 1])
        assert radial.min() >= 250.0 + path.inflate - 1e-6
        assert (pts[:, 2] - 0.0).min() >= 30.0 + path.inflate - 1e-6


def test_a_path_that_sets_off_aslant_holds_and_leaves_in_the_scorer_frame():
    """A small cylinder just off the line: RRT*'s first segment turns a few degrees from the
    start-target direction the scorer's frame holds before the leader moves; the path is begun
    along that direction, so the structure is rigid in the scorer's frame from the hold on."""
    s = mission(zones=[{"kind": "weather", "center": [500.0, 60.0], "radius": 60.0,
                        "z": [-10.0, 310.0]}])  # fmt: skip
    w = build_scenario_world(s)
    p = plan(s, w)
    k = round(p.provenance["join_time"] / p.dt)
    dist = np.linalg.norm(p.p[1:] - scorer_slots(s, w, p), axis=-1)
    assert dist[:, k:].max() <= 1e-6
    k0 = moving_from(p)
    heading = np.degrees(np.arctan2(p.v[0, k0:, 1], p.v[0, k0:, 0]))
    assert np.abs(heading).max() > 3.0  # it did turn off the line


def shortest_round_cylinder(inflate: float) -> float:
    """m, from LEAD to TARGET (400 m either side of its axis) round the cylinder of radius
    250 + inflate: two tangents and the arc between them."""
    r, d = 250.0 + inflate, 400.0
    return 2.0 * math.sqrt(d * d - r * r) + r * (math.pi - 2.0 * math.acos(r / d))


def test_rrt_star_is_no_longer_with_more_iterations_and_near_the_shortest_path():
    s = mission(zones=[CYLINDER])
    w = build_scenario_world(s)
    raw = [gp.path_length(gp.global_path(s, w, inflate=0.0, seed=5, iterations=n, simplify=False))
           for n in (300, 600, 1200, 2400)]  # fmt: skip
    assert np.all(np.diff(raw) <= 1e-9)  # a seed's run is a prefix of the longer one's
    assert raw[-1] < raw[0]  # it did improve
    best = shortest_round_cylinder(0.0)
    length = gp.path_length(gp.global_path(s, w, inflate=0.0, seed=5))
    assert best - 1e-6 <= length <= 1.03 * best
    assert length > 1.15 * 800.0  # the straight line (800 m) is blocked: a real detour


def test_the_same_seed_gives_the_same_plan_and_another_seed_another_path(around):
    s, w, p = around
    again = plan(s, w)
    for key in ("t", "p", "v", "a", "target"):
        assert np.array_equal(getattr(p, key), getattr(again, key))
    paths = [gp.global_path(s, w, inflate=0.0, seed=k, iterations=400) for k in (1, 2, 3)]
    assert not all(np.array_equal(paths[0], q) for q in paths[1:])


def test_a_walled_off_target_raises_a_one_line_planning_error():
    wall = [{"kind": "weather", "center": [500.0, y], "radius": 100.0, "z": [-10.0, 310.0]}
            for y in (-400.0, -240.0, -80.0, 80.0, 240.0, 400.0)]  # fmt: skip
    s = mission(zones=wall)
    w = build_scenario_world(s)
    with pytest.raises(PlanningError) as err:
        plan(s, w)
    text = str(err.value)
    assert "\n" not in text and "no collision-free path" in text and "lead" in text


def test_it_loads_through_the_entry_point_and_its_plan_is_checked():
    found = plugins.load_planner("virtual_structure")
    assert found.target == "planner.baselines.virtual_structure:plan"
    s = mission()
    w = build_scenario_world(s)
    p = plugins.plan_with(found, s, w)  # runs check_plan
    assert p.provenance["planner"] == "virtual_structure" and p.reached
    assert_within_limits(s, p)


def test_crossing_joins_and_a_join_through_the_leader_keep_the_separation():
    s = scenario_with_crossings()
    w = build_scenario_world(s)
    p = plan(s, w)
    sep = s.limits.separation
    assert np.min(separations(p.p, sep)) >= sep
    # the straight joins, flown all at once, would not have: the test is not trivial
    k = moving_from(p)
    goals = p.p[1:, k]
    f = np.linspace(0.0, 1.0, 401)[None, :, None]
    straight = s.starts[1:, None] + f * (goals - s.starts[1:])[:, None]
    both = np.concatenate([np.repeat(s.starts[:1, None], 401, 1), straight])
    assert np.min(separations(both, sep)) < sep
    assert_within_limits(s, p)
    assert np.linalg.norm(p.p[1:, k:] - scorer_slots(s, w, p)[:, k:], axis=-1).max() <= 1e-6


def scenario_with_crossings():
    """w1 and w2 start on each other's side; w3 on the far side of the leader from its slot."""
    slot3 = np.array(LEAD) + [-50.0, -50.0 * math.sqrt(3.0), 0.0]
    w3 = 2.0 * np.array(LEAD) - slot3
    return mission(starts=[[60.0, 60.0, 150.0], [60.0, -60.0, 150.0], list(w3)])


def test_reference_is_at_rest_at_both_ends_and_keeps_every_slot_within_the_limits():
    s = mission(zones=[CYLINDER])
    w = build_scenario_world(s)
    t, p, v, a = gp.reference(s, w)
    assert t.shape == (len(p),) and p.shape == v.shape == a.shape == (len(t), 3)
    assert t[0] == 0.0 and np.allclose(np.diff(t), s.planner.dt)
    assert np.allclose(p[0], LEAD) and np.allclose(p[-1], TARGET, atol=1e-6)
    assert np.abs(v[[0, -1]]).max() < 1e-9
    np.testing.assert_allclose(v[1:-1], np.gradient(p, t, axis=0)[1:-1], atol=0.05)
    first = p[np.argmax(np.linalg.norm(p - p[0], axis=1) > 1e-6)]  # its first heading
    d = rigid.frame_directions(np.gradient(p, t, axis=0), p[0], first)
    slots = rigid.rigid_slots(p, rigid.frame_rotations(d), rigid.offsets_of(s))
    q = np.concatenate([p[None], slots])
    qv = np.diff(q, axis=1) / s.planner.dt
    qa = np.diff(qv, axis=1) / s.planner.dt
    lim = s.limits
    assert np.hypot(qv[..., 0], qv[..., 1]).max() <= lim.v_horizontal
    assert np.hypot(qa[..., 0], qa[..., 1]).max() <= lim.a_horizontal
    assert np.abs(qv[..., 2]).max() <= lim.v_vertical


def test_a_start_on_the_box_edge_keeps_every_wingman_inside_and_on_its_slot_elsewhere():
    s = mission(lead=[0.0, 0.0, 150.0], starts=[[0.0, -45.0, 150.0], [0.0, 45.0, 150.0]])
    w = build_scenario_world(s)
    p = plan(s, w)
    plugins.check_plan(p, s, "virtual_structure")  # all inside the box
    slots = scorer_slots(s, w, p)
    k = moving_from(p)
    band = vs_timing.TimingParams().band
    inside = np.all(slots[:, k:] >= np.array(s.world.lo) + 0.5 * band, axis=-1)
    dist = np.linalg.norm(p.p[1:, k:] - slots[:, k:], axis=-1)
    assert dist[inside].max() <= 1e-6
    assert dist[~inside].max() > 1.0  # the slots began outside: the clamp held them in
    within = np.all(slots[:, k:] >= np.array(s.world.lo), axis=-1)
    assert dist[within].max() <= 3.0 * band / 32.0 + 1e-9
    assert_within_limits(s, p)


def test_the_box_clamp_is_smooth_and_monotone():
    x = np.linspace(-5.0, 5.0, 100001)
    q = clamp_into_box(np.stack([x, 0 * x, 0 * x], -1), np.full(3, -1e9), [0.0, 1e9, 1e9], 2.0)
    g = q[:, 0]
    d1 = np.gradient(g, x)
    d2 = np.gradient(d1, x)
    assert g.max() <= 0.0 and np.all(np.diff(g) >= 0.0)
    assert np.abs(d2).max() <= vs_timing.CLAMP_CURVATURE / 2.0 + 1e-3
    assert np.array_equal(g[x <= -1.0], x[x <= -1.0])


@pytest.mark.slow
def test_small_is_flown_through_the_cli_within_every_bound(tmp_path):
    from harness.cli import main

    small = Path(__file__).resolve().parents[1] / "scenarios" / "small.toml"
    code = main(["-q", "run", str(small), "--planner", "virtual_structure",
                 "--no-video", "--out", str(tmp_path / "run")])  # fmt: skip
    assert code == 0
