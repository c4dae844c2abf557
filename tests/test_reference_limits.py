"""The plan's limits judged on the curve the flight follows (``scoring.reference``): the cubic
Hermite of the saved p and v, never the saved a; and how far the saved arrays are from one curve.

Closed forms: a plan integrated with a constant acceleration per step is its own curve (the
curve's acceleration is that step's, everywhere; consistency 0); a vertical kink the saved a
hides is seen and flagged. The numbers on the small mission's plan against a recomputation
written out here in numpy (the cubic's coefficients, not ``contract.hermite``).
"""

from __future__ import annotations

import dataclasses
import tracemalloc

import numpy as np
import pytest

from contract.hermite import hermite_many
from contract.scenario import UAV, Scenario, Target
from contract.world import WorldBox
from flight.reference import SimplePlan
from harness import pipeline
from scoring import reference
from scoring.reference import plan_consistency, reference_kinematics

DT = 0.01  # s, [flight] control_dt's default


def bare(names=("a",)) -> Scenario:
    return Scenario(
        name="t",
        world=WorldBox(x=(0.0, 1e5), y=(0.0, 1e5), z=(-1e4, 1e4)),
        uav=tuple(UAV(name=n, start=(10.0 * i, 0.0, 0.0)) for i, n in enumerate(names)),
        target=Target(position=(500.0, 500.0, 20.0)),
    )


def integrated(t: np.ndarray, steps: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, ...]:
    """p, v (U, N, 3) of a constant acceleration steps[:, k] (U, N - 1, 3) on each interval."""
    h = np.diff(t)[None, :, None]
    dv = steps * h
    v = np.concatenate([v0[:, None], v0[:, None] + np.cumsum(dv, axis=1)], axis=1)
    dp = v[:, :-1] * h + 0.5 * steps * h * h
    p = np.concatenate([np.zeros_like(v0)[:, None], np.cumsum(dp, axis=1)], axis=1)
    return p, v


def test_a_constant_acceleration_plan_is_its_own_curve():
    rng = np.random.default_rng(4)
    t = np.cumsum(np.r_[0.0, rng.uniform(0.05, 0.2, 80)])  # uneven steps
    steps = rng.uniform(-3.0, 3.0, (2, 80, 3))
    p, v = integrated(t, steps, rng.uniform(-2.0, 2.0, (2, 3)))
    inside = t[:-1] + rng.uniform(0.0, 1.0, 80) * np.diff(t)
    out = np.zeros((3, 80, 2, 3))
    hermite_many(t, p, v, inside, out)
    s = inside - t[:-1]
    np.testing.assert_allclose(out[2], steps.transpose(1, 0, 2), atol=1e-9)
    np.testing.assert_allclose(out[1], (v[:, :-1] + steps * s[None, :, None]).transpose(1, 0, 2),
                               atol=1e-11)  # fmt: skip
    at_start = np.concatenate([steps, steps[:, -1:]], axis=1)  # a_k: the step from knot k on
    at_end = np.concatenate([steps[:, :1], steps], axis=1)  # a_k: the value as knot k is reached
    scenario = bare(("a", "b"))
    for a in (at_start, at_end):
        c = plan_consistency(scenario, SimplePlan(t, ("a", "b"), p, v, a))
        assert c.velocity < 1e-12 and c.acceleration < 1e-9 and c.consistent
    k = reference_kinematics(scenario, SimplePlan(t, ("a", "b"), p, v, at_start))
    # the curve's acceleration takes the steps' values only; |v_xy| is convex on a line: knots
    assert k.a_horizontal_max == pytest.approx(np.hypot(*steps[..., :2].T).max(), rel=1e-9)
    assert k.a_vertical_max == pytest.approx(np.abs(steps[..., 2]).max(), rel=1e-9)
    assert k.v_horizontal_max == pytest.approx(np.hypot(*v[..., :2].T).max(), rel=1e-12)


def kinked() -> SimplePlan:
    """5 m/s along x; 16 m/s^2 up for one 0.1 s step, 16 down the next; the saved a clipped
    to 10 m/s^2 (p and v are one consistent curve, a is not)."""
    t = 0.1 * np.arange(101)
    steps = np.zeros((1, 100, 3))
    steps[0, 50, 2], steps[0, 51, 2] = 16.0, -16.0
    p, v = integrated(t, steps, np.array([[5.0, 0.0, 0.0]]))
    a = np.clip(np.concatenate([steps, steps[:, -1:]], axis=1), -10.0, 10.0)
    return SimplePlan(t, ("a",), p, v, a)


def test_a_vertical_kink_the_saved_a_hides_is_seen_and_flagged():
    plan = kinked()
    assert np.abs(plan.a[..., 2]).max() == 10.0  # the saved arrays' own limit passes
    k = reference_kinematics(bare(), plan)
    assert k.a_vertical_max == pytest.approx(16.0, rel=1e-9)
    assert k.v_horizontal_max == pytest.approx(5.0, rel=1e-12)
    assert k.v_vertical_max == pytest.approx(1.6, rel=1e-9)
    c = plan_consistency(bare(), plan)
    assert c.velocity < 1e-12
    assert c.acceleration == pytest.approx(6.0, rel=1e-9)  # 16 against the clipped 10
    assert not c.consistent
    assert c.to_json()["plan_consistency_error"]["consistent"] is False


def test_an_acceleration_largest_just_before_a_knot_is_counted():
    """z = j s^3 / 6 over the first 0.1 s (a: 0 to 12 m/s^2), then a constant speed: the peak
    is the left-hand limit at knot 1, which no control tick samples (the tick at 0.1 s is on
    the next interval, whose acceleration is 0; the tick before it sees 10.8)."""
    t = np.array([0.0, 0.1, 0.2])
    p = np.zeros((1, 3, 3))
    v = np.zeros((1, 3, 3))
    p[0, :, 2] = [0.0, 120.0 * 0.1**3 / 6.0, 120.0 * 0.1**3 / 6.0 + 0.6 * 0.1]
    v[0, 1:, 2] = 0.6
    k = reference_kinematics(bare(), SimplePlan(t, ("a",), p, v, np.zeros_like(p)))
    assert k.a_vertical_max == pytest.approx(12.0, rel=1e-9)
    assert k.a_horizontal_max == 0.0 and k.v_vertical_max == pytest.approx(0.6, rel=1e-12)


@pytest.fixture(scope="module")
def small(setup_of):
    setup = setup_of("small")
    return setup.scenario, pipeline.plan(setup)


def test_a_plans_limits_do_not_read_its_saved_a(small):
    scenario, plan = small
    scaled = dataclasses.replace(plan, a=0.1 * np.asarray(plan.a))
    assert reference_kinematics(scenario, scaled) == reference_kinematics(scenario, plan)
    assert plan_consistency(scenario, plan).consistent
    c = plan_consistency(scenario, scaled)
    assert not c.consistent and c.acceleration > 2.0  # 0.9 of the plan's 2.6 m/s^2 peak


def oracle(scenario, plan) -> dict[str, float]:
    """The five numbers written out: the cubic p0 + v0 s + c2 s^2 + c3 s^3 of each interval."""
    t, p, v, a = plan.t, np.asarray(plan.p), np.asarray(plan.v), np.asarray(plan.a)
    h = np.diff(t)[None, :, None]
    dp, v0, v1 = p[:, 1:] - p[:, :-1], v[:, :-1], v[:, 1:]
    c2 = (3.0 * dp / h - 2.0 * v0 - v1) / h
    c3 = (-2.0 * dp / h + v0 + v1) / h**2
    dt = scenario.flight.control_dt
    grid = t[0] + dt * np.arange(int((t[-1] - t[0]) / dt + 1e-9) + 1)
    grid = np.append(grid, t[-1])
    k = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, t.size - 2)
    s = (grid - t[k])[None, :, None]
    speed = np.concatenate([v0[:, k] + 2 * c2[:, k] * s + 3 * c3[:, k] * s**2, v], axis=1)
    start, end = 2 * c2, 2 * c2 + 6 * c3 * h  # the acceleration at both ends of each interval
    accel = np.concatenate([start, end], axis=1)
    after = np.concatenate([start, end[:, -1:]], axis=1)  # at each knot, from the right
    before = np.concatenate([start[:, :1], end], axis=1)  # ... from the left
    off = np.minimum(np.linalg.norm(a - before, axis=-1), np.linalg.norm(a - after, axis=-1))
    return {
        "v_horizontal_max": np.linalg.norm(speed[..., :2], axis=-1).max(),
        "v_vertical_max": np.abs(speed[..., 2]).max(),
        "a_horizontal_max": np.linalg.norm(accel[..., :2], axis=-1).max(),
        "a_vertical_max": np.abs(accel[..., 2]).max(),
        "velocity": np.linalg.norm(dp / h - 0.5 * (v0 + v1), axis=-1).max(),
        "acceleration": off.max(),
    }


def test_the_numbers_agree_with_a_recomputation_written_out(small):
    scenario, plan = small
    rng = np.random.default_rng(1)
    noisy = dataclasses.replace(  # a plan with visible inconsistency: 1 cm of noise on p
        plan, p=np.asarray(plan.p) + rng.normal(0.0, 0.01, np.shape(plan.p)),
        a=0.1 * np.asarray(plan.a),
    )  # fmt: skip
    for case in (plan, noisy):
        want = oracle(scenario, case)
        got = {**vars(reference_kinematics(scenario, case))}
        c = plan_consistency(scenario, case)
        got.update(velocity=c.velocity, acceleration=c.acceleration)
        for key, value in want.items():
            floor = 1e-6 * (c.velocity_tolerance if key == "velocity" else 1.0)
            assert got[key] == pytest.approx(value, rel=1e-6, abs=floor), key
    assert oracle(scenario, noisy)["velocity"] > 0.1  # the noisy case is not roundoff


def test_the_samples_are_taken_a_chunk_at_a_time(monkeypatch):
    """A 4000 s mission of 7 UAVs at the control rate (400 001 ticks, 200 MB as one array)
    scored within tens of MB; any chunk size gives the same numbers."""
    names = tuple(f"u{i}" for i in range(7))
    t = 0.1 * np.arange(40001)
    rng = np.random.default_rng(2)
    steps = rng.uniform(-1.0, 1.0, (7, 40000, 3))
    p, v = integrated(t, steps, np.zeros((7, 3)))
    plan = SimplePlan(t, names, p, v, np.zeros_like(p))
    tracemalloc.start()
    try:
        whole = reference_kinematics(bare(names), plan)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 80e6, peak
    assert whole.a_horizontal_max == pytest.approx(np.hypot(*steps[..., :2].T).max(), rel=1e-9)
    short = dataclasses.replace(plan, t=t[:301], p=p[:, :301], v=v[:, :301], a=p[:, :301])
    one = reference_kinematics(bare(names), short)
    monkeypatch.setattr(reference, "CHUNK_VALUES", 9 * 7 * 13)  # 13 ticks a chunk
    assert reference_kinematics(bare(names), short) == one


def test_non_finite_values_give_nan_never_an_error():
    plan = kinked()
    for bad in (np.nan, np.inf):
        p = plan.p.copy()
        p[0, 40, 2] = bad
        broken = dataclasses.replace(plan, p=p)
        k = reference_kinematics(bare(), broken)
        assert np.isnan(k.a_vertical_max)
        c = plan_consistency(bare(), broken)
        assert not c.consistent
        assert c.to_json()["plan_consistency_error"]["velocity"] is None
    t = plan.t.copy()
    t[-1] = np.nan
    assert np.isnan(reference_kinematics(bare(), dataclasses.replace(plan, t=t)).v_vertical_max)
