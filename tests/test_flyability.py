"""scoring.flyability on flights whose answers are known by construction."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from contract.scenario import UAV, Scenario, Target
from contract.scoring import Bounds
from contract.world import TerrainSpec, WorldBox, Zone
from flight.record import Flight
from scoring.flyability import flyability, flyability_bounds, stable_mask, tracking_errors


def scenario(*, zones=(), bounds=None):
    return Scenario(
        name="t",
        world=WorldBox(x=(0.0, 100.0), y=(0.0, 100.0), z=(0.0, 50.0)),
        uav=(UAV(name="a", start=(1.0, 1.0, 10.0)), UAV(name="b", start=(2.0, 1.0, 10.0))),
        target=Target(position=(50.0, 50.0, 20.0)),
        terrain=TerrainSpec(kind="flat"),
        zones=zones,
        bounds=bounds or Bounds(),
    )


def flight(err_a, err_b, peak_a, **extra):
    n = len(err_a)
    t = 0.1 * np.arange(n)
    ref = np.zeros((2, n, 3))
    p = ref.copy()
    p[0, :, 0], p[1, :, 1] = err_a, err_b
    fields = dict(
        ref_a=np.zeros((2, n, 3)),
        ref_a_peak=np.stack([peak_a, np.zeros(n)]),
        control_ticks=np.array([1000, 1000]),
        clipped_ticks=np.array([50, 0]),
        tilt_max=np.array([0.3, 0.5]),
        thrust_margin_min=np.array([1.2, 0.8]),
    )
    fields.update(extra)
    return Flight(
        t=t,
        names=("a", "b"),
        p=p,
        v=np.zeros_like(p),
        rpy=np.zeros_like(p),
        rotor_speed=np.zeros((2, n, 4)),
        ref_p=ref,
        ref_v=np.zeros_like(p),
        crash_time=np.array([np.nan, np.nan]),
        crash_reason=("", ""),
        **fields,
    )


def known():
    t = 0.1 * np.arange(301)  # 30 s
    err = np.full(t.size, 0.2)
    err[t < 10.0 - 1e-9] = 5.0  # the start: never stable
    peak = np.zeros(t.size)
    peak[150] = 3.0  # a manoeuvre in (14.9, 15.0]: 14.9 ... 20.0 excluded
    err[(t > 14.85) & (t < 20.05)] = 3.0
    err[201] = 0.4  # t = 20.1: stable again, the largest stable error
    return flight(err, np.full(t.size, 0.1), peak)


def test_stable_window_excludes_the_start_and_five_seconds_after_a_manoeuvre():
    f = known()
    mask = stable_mask(f)
    t = f.t
    assert not mask[0, t < 10.0 - 1e-9].any() and mask[0, 100]
    assert not mask[0, 149:201].any() and mask[0, 148] and mask[0, 201]
    assert mask[1, 100:].all()  # b's reference never accelerates


def test_metrics_per_uav_and_overall():
    overall, (a, b) = flyability(known())
    assert a.tracking_error_stable_max == pytest.approx(0.4)
    assert b.tracking_error_stable_max == pytest.approx(0.1)
    assert a.rotor_saturation_share == pytest.approx(0.05) and b.rotor_saturation_share == 0
    assert a.tracking_error_p95 == pytest.approx(5.0)  # 100 of 301 samples at 5 m
    assert overall.thrust_margin_min == pytest.approx(0.8)  # the least
    assert overall.tilt_max == pytest.approx(0.5)  # the largest
    assert overall.tracking_error_stable_max == pytest.approx(0.4)


def test_bounds_default_on_obstacles_only_and_given_ones():
    f = known()
    flat = scenario()
    assert flyability_bounds(flat, flyability(f)[0]) == []
    hilly = scenario(zones=(Zone(kind="radar", center=(50.0, 50.0), radius=10.0),))
    rows = flyability_bounds(hilly, flyability(f)[0])
    assert [r.to_json() for r in rows] == [
        {
            "name": "tracking_error_stable_max",
            "value": pytest.approx(0.4),
            "limit": 1.0,
            "pass": True,
            "kind": "default bound",
        }
    ]
    tight = scenario(bounds=Bounds(tracking_error_stable_max=0.3, thrust_margin_min=1.0))
    rows = {r.name: r.to_json() for r in flyability_bounds(tight, flyability(f)[0])}
    assert not rows["tracking_error_stable_max"]["pass"]
    assert not rows["thrust_margin_min"]["pass"] and rows["thrust_margin_min"]["value"] == 0.8


def test_a_file_without_the_accumulators_scores_none():
    f = known()
    before = [x.name for x in dataclasses.fields(Flight)]
    before = before[: before.index("crash_reason") + 1]  # a flight.npz from before the plant
    old = Flight(**{k: getattr(f, k) for k in before})
    overall, _ = flyability(old)
    assert overall.rotor_saturation_share is None
    assert overall.tracking_error_stable_max is None
    assert overall.tracking_error_p95 == pytest.approx(5.0)


def test_flyability_stops_at_a_crash_and_the_tracking_error_does_not():
    """a crashes at 20 s and its wreck sits 50 m from its reference: its p95 and stable max are
    of the flight up to the crash, the tracking error counts the 50 m."""
    f = known()
    p = f.p.copy()
    p[0, f.t > 20.0 + 1e-9] = [50.0, 0.0, 0.0]
    crashed = dataclasses.replace(f, p=p, crash_time=np.array([20.0, np.nan]))
    _, (a, _) = flyability(crashed)
    up_to = tracking_errors(crashed, up_to_crash=True)[0]
    assert np.isnan(up_to[f.t > 20.0 + 1e-9]).all()
    assert a.tracking_error_p95 == pytest.approx(np.percentile(up_to[np.isfinite(up_to)], 95))
    assert a.tracking_error_stable_max == pytest.approx(0.2)  # 0.4 m at 20.1 s: after the crash
    assert tracking_errors(crashed)[0, -1] == pytest.approx(50.0)
