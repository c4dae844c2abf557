"""The scorer's own formation judgement (scoring.rigid via scoring.compute_metrics), on synthetic runs
whose answers are known: whatever the planner's `target`, `influence` or `formed_time` say."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from contract.scenario import parse_scenario
from scoring import compute_metrics as score
from scoring.rigid import frame_directions, frame_rotations, shape_errors
from terrain.world import build_world


def compute_metrics(sc, plan, flight) -> dict:
    """metrics.json of the run, scored on the scenario's world (built here)."""
    world = build_world(sc.world, sc.terrain, sc.zones, sc.rng("terrain"))
    return score(sc, world, plan, flight).to_json()


def scenario_from_dict(data):
    return parse_scenario(data, base_dir=".", source="<memory>")


SLOT = [0.0, 60.0, 0.0]  # the wingman 60 m to the leader's left (north, flying east)


def scenario(zones=(), **bounds):
    return scenario_from_dict(
        {
            "name": "rigid",
            "world": {"x": [-100.0, 3100.0], "y": [-1000.0, 1000.0], "z": [0.0, 1000.0]},
            "zones": list(zones),
            "formation": {"shape": "custom", "slots": [SLOT]},
            "uav": [
                {"name": "lead", "start": [0.0, 0.0, 500.0]},
                {"name": "w1", "start": [0.0, 60.0, 500.0]},
            ],
            "target": {"position": [3000.0, 0.0, 500.0]},
            "bounds": {"formation_error_max": 2.0, **bounds},
        }
    )


def run(offset=None, n=301, target=None):
    """The leader flies east at 10 m/s for 300 s; the wingman on its slot plus ``offset(t)``."""
    t = np.linspace(0.0, 300.0, n)
    lead = np.stack([10.0 * t, 0 * t, 500.0 + 0 * t], -1)
    wing = lead + SLOT
    if offset is not None:
        wing = wing + offset(t)
    p = np.stack([lead, wing])
    v = np.gradient(p, t, axis=1)
    v[0] = [10.0, 0.0, 0.0]
    plan = SimpleNamespace(
        t=t,
        names=("lead", "w1"),
        p=p,
        v=v,
        a=np.zeros_like(p),
        target=p.copy() if target is None else target(p),  # what the planner says it aimed at
        influence=np.ones((2, n), bool),  # the planner excuses everything: ignored
        formed_time=np.array([0.0, 0.0]),  # the planner says formed at once: ignored
        reached=False,  # ignored: the arrival is judged from the positions
    )
    flight = SimpleNamespace(
        t=t,
        names=plan.names,
        p=p.copy(),
        v=v.copy(),
        ref_p=p.copy(),
        crash_time=np.array([np.nan, np.nan]),
        crash_reason=("", ""),
    )
    return plan, flight


def behind(d, after=100.0):
    return lambda t: np.where((t >= after)[:, None], [-d, 0.0, 0.0], 0.0)


def row(m, name):
    return next(r for r in m["bounds"] if r["name"] == name)


def test_falling_30_m_behind_scores_30_m_whatever_the_plan_target_says():
    plan, flight = run(behind(30.0))  # plan.target == the wingman: "steering error" 0
    m = compute_metrics(scenario(), plan, flight)
    assert m["formation_error_max"] == pytest.approx(30.0, abs=1e-9)
    assert m["flown_formation_error_max"] == pytest.approx(30.0, abs=1e-9)
    assert m["per_uav"]["w1"]["formation_time"] == 0.0
    assert m["formation_excused_share"] == 0.0
    assert not row(m, "formation_error_max")["pass"]
    # A plan's own `v` cannot turn the frame: the leader's velocity comes from its positions.
    plan.v[0] = [0.0, 10.0, 0.0]  # claims the leader flies north
    assert compute_metrics(scenario(), plan, flight)["formation_error_max"] == pytest.approx(30.0)


def test_a_slot_drifting_100_m_away_scores_100_m():
    # After forming, the wingman lags ever more; the planner's target follows the wingman.
    plan, flight = run(lambda t: np.where((t >= 50)[:, None], [-1.0, 0, 0] * (t - 50)[:, None], 0))
    m = compute_metrics(scenario(), plan, flight)
    assert m["formation_error_max"] == pytest.approx(250.0, abs=1e-9)  # 300 s - 50 s at 1 m/s
    plan, flight = run(lambda t: np.where((t >= 50)[:, None], [-100.0, 0, 0], 0))
    assert compute_metrics(scenario(), plan, flight)["formation_error_max"] == pytest.approx(100.0)


def test_a_wingman_that_never_forms_fails_with_that_reason():
    plan, flight = run(lambda t: np.broadcast_to([0.0, 0.0, 5.0], (len(t), 3)))
    m = compute_metrics(scenario(), plan, flight)
    assert m["per_uav"]["w1"]["formation_time"] is None
    assert m["never_formed"] == ["w1"] and m["formation_error_max"] is None
    r = row(m, "formation_error_max")
    assert not r["pass"] and "w1 never formed" in r["why"]
    assert not row(m, "formation_time")["pass"]


def test_a_slot_in_a_weather_cell_is_excused_and_one_300_m_away_is_not():
    cell = {"kind": "weather", "center": [1500.0, 60.0], "radius": 30.0, "z": [0.0, 1000.0]}
    far = {
        "kind": "weather",
        "center": [2500.0, 60.0 + 300.0 + 30.0],
        "radius": 30.0,
        "z": [0.0, 1000.0],
    }  # its wall 300 m north of the slot's path

    def pushed(t):
        x = 10.0 * t
        out = np.zeros((len(t), 3))
        out[np.abs(x - 1500.0) < 110.0, 1] = 70.0  # pushed out of the cell: excused
        out[np.abs(x - 2500.0) < 50.0, 1] = 5.0  # a 5 m error beside the far cell: scored
        return out

    plan, flight = run(pushed)
    m = compute_metrics(scenario(zones=[cell, far]), plan, flight)
    ex = m["per_uav"]["w1"]["formation_excused"]
    assert [reason for reason, spans in ex.items() if spans] == ["zone"]
    ((a, b),) = ex["zone"]
    # slot within 80 m of the wall (x within 110 m of the axis) or the wingman within 80 m of it
    assert a == pytest.approx(140.0) and b == pytest.approx(160.0)
    assert m["formation_error_max"] == pytest.approx(5.0, abs=1e-9)
    # of its scored time: formed at 0 s, scored from the end of the 10 s hold (samples 10-300)
    assert m["formation_excused_share"] == pytest.approx(21 / 291)
    assert m["per_uav"]["w1"]["formation_excused_share"] == pytest.approx(21 / 291)


def test_formed_within_changes_the_formation_time_not_the_excursion():
    def approach(t):  # 20 m off, closing at 0.5 m/s until 40 s, then 30 m behind from 200 s
        out = np.zeros((len(t), 3))
        out[:, 1] = np.clip(20.0 - 0.5 * t, 0.0, None)
        out[t >= 200.0, 0] = -30.0
        return out

    plan, flight = run(approach)
    tight = compute_metrics(scenario(formed_within=1.0), plan, flight)
    loose = compute_metrics(scenario(formed_within=5.0), plan, flight)
    assert tight["formation_time"] == pytest.approx(38.0)
    assert loose["formation_time"] == pytest.approx(30.0)
    assert tight["formation_error_max"] == loose["formation_error_max"] == pytest.approx(30.0)
    longer = compute_metrics(scenario(formed_hold=30.0), plan, flight)
    assert longer["formation_time"] == pytest.approx(38.0)  # same start, longer hold
    assert longer["formation_error_max"] == pytest.approx(30.0)


def test_arrival_is_judged_from_the_positions():
    plan, flight = run()
    m = compute_metrics(scenario(), plan, flight)
    assert m["planned_arrival_error"] == pytest.approx(0.0, abs=1e-9)
    assert m["leader_reached"] and not m["planner_says_reached"]
    assert row(m, "planned_arrival_error")["pass"]


def test_flown_zone_and_clearance_are_bounded():
    plan, flight = run()
    cell = {"kind": "weather", "center": [1500.0, -300.0], "radius": 50.0, "z": [0.0, 1000.0]}
    flight.p[0, 150] = [1500.0, -300.0, 500.0]  # the flown leader dips to the cell's axis
    flight.p[1, 200, 2] = 10.0  # and the wingman below the 30 m clearance floor
    m = compute_metrics(scenario(zones=[cell]), plan, flight)
    assert m["flown_zone_penetration_max"] == pytest.approx(50.0)
    assert m["planned_zone_penetration_max"] == 0.0
    assert m["flown_min_clearance"] == pytest.approx(10.0)
    assert not row(m, "flown_zone_penetration_max")["pass"]
    assert not row(m, "flown_min_clearance")["pass"] and row(m, "planned_min_clearance")["pass"]


def test_frame_follows_the_velocity_holds_below_1_m_s_and_starts_toward_the_target():
    v = np.array([[0.0, 0, 0], [0.5, 0, 0], [0, 3.0, 0], [0, 0.2, 0], [3.0, 0, 4.0]])
    d = frame_directions(v, start=[0.0, 0.0, 0.0], target=[-1.0, 0.0, 0.0])
    np.testing.assert_allclose(d, [[-1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, 1, 0], [0.6, 0, 0.8]])
    r = frame_rotations(d)
    np.testing.assert_allclose(r[:, :, 0], d, atol=1e-12)  # x along the velocity
    np.testing.assert_allclose(r[:, 2, 1], 0.0, atol=1e-12)  # no roll: y stays horizontal
    np.testing.assert_allclose(
        np.einsum("nji,njk->nik", r, r), np.broadcast_to(np.eye(3), r.shape), atol=1e-12
    )
    assert r[4, 2, 0] == pytest.approx(0.8) and r[4, 2, 2] == pytest.approx(0.6)  # 53.1 deg up


def test_shape_error_is_zero_for_a_rotated_translated_copy_and_measures_a_distortion():
    slots = np.array([[-100.0, -173.2, 0.0], [-100.0, 173.2, 0.0], [-200.0, -346.4, 10.0]])
    design = np.vstack([np.zeros(3), slots])
    a = math.radians(37.0)
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    b = math.radians(-20.0)
    rx = np.array([[1, 0, 0], [0, math.cos(b), -math.sin(b)], [0, math.sin(b), math.cos(b)]])
    copy = design @ (rz @ rx).T + [1234.0, -567.0, 890.0]
    p = np.stack([copy, copy + [5.0, 0, 0]], axis=1)  # (U, 2, 3): a copy, then a shifted copy
    np.testing.assert_allclose(shape_errors(p, slots), 0.0, atol=1e-9)
    bent = copy.copy()
    bent[3] += [0.0, 0.0, 20.0]  # one UAV 20 m off: RMS after the best fit is below 20/sqrt(4)
    err = shape_errors(bent[:, None], slots)[0]
    assert 0.0 < err <= 20.0 / math.sqrt(len(design)) + 1e-9
    mirrored = design * [1.0, -1.0, 1.0]  # a reflection is not a rotation: it is an error
    assert shape_errors(mirrored[:, None], slots)[0] > 1.0
