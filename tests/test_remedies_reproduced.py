"""Each failure class of the generated missions (docs/missions.md), reproduced with its remedy
of ``[planner.remedies]`` off and gone with it on, on the planned side and scored by the
scorer's own code (``scoring.rigid``): the issue's missions are drawn by ``harness.missions``
from seeds the remedies were not tuned on for the judged run (1000-1016), these from 0-102."""

from __future__ import annotations

import numpy as np
import pytest

from harness import pipeline
from harness.missions import generate
from harness.setup import load_setup, scenario_from_dict
from planner.guide import zone_gap
from scoring.formation import formation_scores, shape_max
from scoring.geodesic import distance_to_go
from scoring.limits import limit_of
from scoring.rigid import judge_plan, offsets_of
from terrain.scenario_world import build_scenario_world

# the remedies this file reproduces (tests/test_planner_methods.py flips the others)
REPRODUCED = ("slot_equilibrium", "widest_passage", "goal_aware")


def _planned(kind: str, seed: int, **remedies):
    m = generate(kind, seed)
    sets = tuple((f"planner.remedies.{k}", v) for k, v in remedies.items())
    with m.folder() as d:
        setup = load_setup(m.scenario, base_dir=str(d), airframe=False, overrides=sets)
        plan = pipeline.plan(setup)
    s = setup.scenario
    j = judge_plan(s, setup.world, plan)
    bound = limit_of(s, "formation_error_max")
    f, _ = formation_scores(
        j, list(plan.names)[1:], bound, shape_max(j, np.asarray(plan.p), offsets_of(s))
    )
    return m, setup, plan, j, f, bound


def test_slot_equilibrium_removes_the_steady_bias():
    # 4 wingmen 64 m apart at 20 m separation: neighbours within separation + d_safe_uav (60 m)
    # of each other pushed the outer wingmen 1.1 m off their slots for the whole mission
    *_, j, f, bound = _planned("open", 100, slot_equilibrium=False)
    assert f.never_formed, "the bias reproduces"
    assert np.nanmin(j.distance[:, -1]) > 0.2 and np.nanmax(j.distance[:, -1]) > 1.0
    *_, j, f, bound = _planned("open", 100)
    assert not f.never_formed and f.formation_error_max <= bound
    assert np.nanmax(j.distance[:, -1]) < 0.05  # at rest at the target: on the slots


@pytest.mark.parametrize("kind, seed", [("heading", 100), ("near_target", 7)])
def test_guide_path_reaches_its_ends_without_hooking_back(kind, seed):
    # the guide path entered the grid at the cell nearest the target, which lay above it
    # (heading 100: a vertical last leg) or beyond it (near_target 7: past the target and back);
    # the frame of Eqs. 5-8, along the leader's velocity, swung as the leader slowed through
    # that last leg, 136 m and 90 m off the wingmen's slots. Dijkstra now joins the ends to
    # every free cell in reach and leaves the grid where the whole way is shortest.
    _, setup, plan, _, f, bound = _planned(kind, seed)
    assert f.formation_error_max <= bound
    s = setup.scenario
    g = np.asarray(plan.guide)
    to_target = np.linalg.norm(g - np.asarray(s.target.position), axis=1)
    assert np.all(np.diff(to_target[to_target < 300.0]) <= 1e-6)  # closing in, never away
    d = np.diff(g[to_target < 300.0], axis=0)
    assert np.abs(d[:, 2]).sum() <= 0.5 * np.linalg.norm(d[:, :2], axis=1).sum()  # no fall


def test_widest_passage_centres_the_gate():
    # a 312 m gate for a 137 m formation: the path kept the halved margin along one side (the
    # leader 68 m from a cylinder); with the remedy 119 m (the middle: 156 m)
    m, setup, plan, *_ = _planned("gates", 102, widest_passage=False)
    gap = m.tag["params"]["walls"][0]["gap"]
    assert zone_gap(setup.world, np.asarray(plan.p)[0]).min() < 0.3 * gap
    m, setup, plan, *_ = _planned("gates", 102)
    assert zone_gap(setup.world, np.asarray(plan.p)[0]).min() > 0.35 * gap


def test_goal_aware_keeps_the_wingman_on_its_slot_through_a_gate():
    # a 1.3 x gate: the outer wingman's target moved out of a cylinder's way and back; the
    # cylinder's repulsion held the wingman 14.6 m off it as its slot left the exclusion
    *_, f, bound = _planned("gates", 2, goal_aware=False)
    assert f.formation_error_max > 3 * bound
    *_, f, bound = _planned("gates", 2)
    assert f.formation_error_max <= bound


def _near_ground(goal_aware: bool):
    """A hop whose target is 40 m above terrain + clearance: inside the 80 m band."""
    return scenario_from_dict(
        {
            "name": "low_target",
            "world": {"x": [0.0, 1500.0], "y": [0.0, 800.0], "z": [0.0, 400.0]},
            "terrain": {"kind": "flat", "clearance": 30.0},
            "uav": [{"name": "lead", "start": [200.0, 400.0, 200.0]}],
            "target": {"position": [1200.0, 400.0, 70.0]},
            "planner": {"t_max": 900.0, "remedies": {"goal_aware": goal_aware}},
        }
    )


def test_goal_aware_reaches_a_target_inside_the_band():
    from contract.errors import ScenarioError

    with pytest.raises(ScenarioError, match="repulsion band"):
        load_setup(_near_ground(False), airframe=False)
    s = _near_ground(True)
    setup = load_setup(s, airframe=False)
    plan = pipeline.plan(setup)
    assert np.linalg.norm(plan.p[0, -1] - np.asarray(s.target.position)) <= s.bounds.arrival_within


def test_geodesic_distance_goes_round_a_wall():
    s = scenario_from_dict(
        {
            "name": "wall",
            "world": {"x": [0.0, 2000.0], "y": [0.0, 2000.0], "z": [0.0, 300.0]},
            "uav": [{"name": "lead", "start": [1000.0, 200.0, 150.0]}],
            "target": {"position": [1000.0, 1800.0, 150.0]},
            # a wall of cylinders across y = 1000 from x = 0 to x = 1500: the way is round x = 1500
            "zones": [
                {"kind": "weather", "center": [x, 1000.0], "radius": 60.0, "z": [-10.0, 400.0]}
                for x in np.arange(0.0, 1501.0, 100.0).tolist()
            ],
        }
    )
    world = build_scenario_world(s)
    p = np.array([[1000.0, 200.0, 150.0], [1000.0, 1700.0, 150.0]])
    d = distance_to_go(world, s.world, s.target.position, p)
    straight = np.linalg.norm(p - np.asarray(s.target.position), axis=1)
    corner = np.array([1560.0, 1000.0, 150.0])  # the wall's open end
    way = np.linalg.norm(p[0] - corner) + np.linalg.norm(corner - s.target.position)
    assert d[0] >= 0.99 * way and d[0] <= 1.1 * way  # round the wall, not through it
    assert straight[1] - 1e-6 <= d[1] <= 1.1 * straight[1]  # in the open: the straight distance
