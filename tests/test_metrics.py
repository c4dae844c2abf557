"""Scoring against synthetic runs whose errors are known in closed form."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from contract.scenario import parse_scenario
from harness.pytest_helpers import assert_bounds, assert_metric
from scoring import (
    compute_metrics,
    intervals,
    leader_lateral_deviation,
    separations,
    tracking_errors,
)
from terrain.world import build_world

SCEN = {
    "name": "m",
    "world": {"x": [0.0, 1000.0], "y": [-500.0, 500.0], "z": [0.0, 500.0]},
    "zones": [{"kind": "weather", "center": [500.0, 300.0], "radius": 50.0, "z": [0.0, 500.0]}],
    "uav": [
        {"name": "lead", "start": [0.0, 0.0, 200.0]},
        {"name": "w1", "start": [0.0, 50.0, 200.0]},
    ],
    "target": {"position": [1000.0, 0.0, 200.0]},
    "formation": {"shape": "custom", "slots": [[0.0, 50.0, 0.0]]},
    "bounds": {"tracking_error_max": 0.5, "formation_error_max": 1.0},
}


def synthetic(n: int = 101, track_err: float = 0.3, form_err: float = 0.4, excursion=0.0):
    """Two UAVs flying east at 10 m/s, the wingman 50 m to the north of the leader, on its slot
    but ``form_err`` m high, and ``excursion`` m further north over 40-49 s."""
    t = np.linspace(0.0, 100.0, n)
    lead = np.stack([10.0 * t, 0 * t, 200.0 + 0 * t], -1)
    wing_target = lead + [0.0, 50.0, 0.0]
    wing = wing_target + [0.0, 0.0, form_err]
    p = np.stack([lead, wing])
    v = np.zeros_like(p)
    v[..., 0] = 10.0
    influence = np.zeros((2, n), bool)
    influence[1, 40:50] = True  # what the planner says about itself: never read by the scores
    p[1, 40:50, 1] += excursion
    plan = SimpleNamespace(
        t=t,
        names=("lead", "w1"),
        p=p,
        v=v,
        a=np.zeros_like(p),
        target=np.stack([np.broadcast_to([1000.0, 0.0, 200.0], lead.shape), wing_target]),
        influence=influence,
        formed_time=np.array([0.0, 10.0]),
        reached=True,
    )
    ref = p.copy()
    flown = ref.copy()
    flown[..., 2] += track_err * np.sin(np.linspace(0, np.pi, n))  # peaks mid-flight
    flight = SimpleNamespace(
        t=t,
        names=plan.names,
        p=flown,
        v=v,
        rpy=np.zeros_like(p),
        rotor_speed=np.zeros((2, n, 4)),
        ref_p=ref,
        ref_v=v,
        crash_time=np.array([np.nan, np.nan]),
        crash_reason=("", ""),
    )
    return plan, flight


@pytest.fixture(scope="module")
def scenario():
    return parse_scenario(SCEN, base_dir=".", source="<memory>", default_name="m")


def score(scenario, plan, flight):
    """The scores on the scenario's world, built here (the scorer is handed it)."""
    world = build_world(scenario.world, scenario.terrain, scenario.zones, scenario.rng("terrain"))
    return compute_metrics(scenario, world, plan, flight)


def test_known_errors_are_measured(scenario):
    plan, flight = synthetic(track_err=0.3, form_err=0.4)
    m = score(scenario, plan, flight)
    assert m.tracking.tracking_error_max == pytest.approx(0.3, rel=1e-9)
    # rms of 0.3 sin(s) over the wingman and the leader, both the same: 0.3 / sqrt(2) for a
    # uniform sampling of [0, pi] (trapezoid-free mean, so compare with the sampled mean).
    s = 0.3 * np.sin(np.linspace(0, np.pi, 101))
    assert m.tracking.tracking_error_rms == pytest.approx(np.sqrt(np.mean(s**2)), rel=1e-12)
    # Formed at 0 s (0.4 m < 1 m), scored from the end of the 10 s hold, nothing excused.
    assert m.planned.formation_error_max == pytest.approx(0.4, rel=1e-9)
    assert m.uav("w1").planned.formation_time == 0.0
    assert m.uav("w1").planned.formation_excused == {
        r: () for r in ("terrain", "zone", "uav", "box")
    }
    # The planner's influence flag does not excuse an excursion: the 30 m one is scored.
    m30 = score(scenario, *synthetic(excursion=30.0))
    assert m30.planned.formation_error_max == pytest.approx(np.hypot(30.0, 0.4), rel=1e-9)
    assert m.flown_safety.min_separation == pytest.approx(50.0, abs=1.0)
    assert m.flown_safety.min_clearance == pytest.approx(200.0, abs=1e-6)
    assert m.flown_safety.zone_penetration_max == 0.0
    assert m.uav("lead").planned_path_length == pytest.approx(1000.0, rel=1e-9)
    # The flown path has the tracking bump: 2 * 0.3 m up and down again, at most.
    assert 1000.0 < m.path_length["lead"] < 1000.0 + 0.6
    assert m.mission_time == 100.0
    assert m.leader_arrival_error == pytest.approx(0.0, abs=1e-9)
    assert m.leader_lateral_deviation_max == pytest.approx(0.0, abs=1e-9)
    assert_bounds(m)


def test_failed_bound_is_reported(scenario):
    plan, flight = synthetic(track_err=0.8)
    m = score(scenario, plan, flight)
    failed = [r.name for r in m.failed]
    assert failed == ["tracking_error_max"]
    with pytest.raises(AssertionError, match=r"tracking_error_max = 0\.(8|79)\d* \(limit 0\.5\)"):
        assert_bounds(m)
    assert_bounds(m, only=("formation_error_max",))
    with pytest.raises(AssertionError, match="not below"):
        assert_metric(m, "tracking_error_max", below=0.5)
    assert assert_metric(m, "tracking_error_max", below=1.0, uav="w1") == pytest.approx(0.8)


def test_zone_penetration_and_crash(scenario):
    plan, flight = synthetic()
    flight.p[1, 50] = [500.0, 300.0, 200.0]  # the weather cell's axis: 50 m inside its wall
    flight.crash_time = np.array([np.nan, 60.0])
    flight.crash_reason = ("", "terrain contact")
    m = score(scenario, plan, flight)
    assert m.flown_safety.zone_penetration_max == pytest.approx(50.0, abs=1e-6)
    assert m.crashes == 1
    assert m.uav("w1").crash_time == 60.0
    assert not m.bound("crashes").passed
    # After a crash the tracking error counts the logged wreck; flyability stops at the crash.
    flight.p[1, flight.t > 60.0] = [600.0, 50.0, 0.0]  # the wreck, on the ground
    err = tracking_errors(flight)
    after = flight.t > 60.0
    np.testing.assert_allclose(
        err[1, after], np.linalg.norm(flight.ref_p[1, after] - [600.0, 50.0, 0.0], axis=-1)
    )
    flying = tracking_errors(flight, up_to_crash=True)
    assert np.isnan(flying[1, after]).all() and not np.isnan(flying[0]).any()
    m = score(scenario, plan, flight)
    assert m.tracking.tracking_error_max == pytest.approx(float(err[1, after].max()))
    row = m.bound("flown_formation_error_max")
    assert not row.passed and "w1 crashed at 60 s (terrain contact)" in row.why


def test_intervals():
    assert intervals(np.array([0, 1, 1, 0, 1], bool), np.arange(5.0)) == [[1.0, 2.0], [4.0, 4.0]]
    assert intervals(np.zeros(3, bool), np.arange(3.0)) == []


def test_separation_counts_only_after_first_apart():
    t = np.linspace(0, 1, 11)
    a = np.zeros((11, 3))
    b = np.stack([30 * t, 0 * t, 0 * t], -1)  # coincident at t = 0, then apart
    b[-1, 0] = 25.0  # comes back to 25 m
    sep = separations(np.stack([a, b]), radius=20.0)
    # First at >= 20 m: 21 m at t = 0.7; the least from then on is that 21 m (the return: 25 m).
    assert sep[0, 1] == pytest.approx(21.0)
    never = separations(np.stack([a, a]), radius=20.0)
    assert np.isinf(never[0, 1])


def test_lateral_deviation_closed_form():
    p = np.zeros((1, 3, 3))
    p[0, 1] = [50.0, 3.0, 0.0]
    p[0, 2] = [100.0, 0.0, 0.0]
    assert leader_lateral_deviation(SimpleNamespace(p=p), [100.0, 0.0, 0.0]) == pytest.approx(3.0)
