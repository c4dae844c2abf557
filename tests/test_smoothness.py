"""Smoothness and rotor energy (``scoring.smoothness``) against closed forms: the jerk of a known
cubic, the second difference of a logged constant-jerk velocity, a hovering rotor's energy
4 d w^3 T with w = sqrt(m g / (4 b)); one real hover whose logged torque coefficient is the
OS4's; the numbers of a short real flight against a recomputation written out in numpy.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from flat_ground import fly, remember

from contract.flight import FlightParams
from contract.scenario import UAV, Scenario, Target
from contract.world import WorldBox
from flight.record import Flight
from flight.reference import SimplePlan
from harness import pipeline
from mjcf.flat import flat_surface, flat_world
from scoring.smoothness import (
    BAD_SHAPE,
    NO_COEFFICIENT,
    NO_THRUST_COEFFICIENT,
    SPEED_NOT_FINITE,
    smoothness,
)

B, D, M, G = 3.13e-5, 7.5e-7, 0.65, 9.81  # mjcf/assets/os4.xml: b, d (N s^2, N m s^2), m, g


def logged(t, v, *, speed=None, coefficient=None, crash=None) -> Flight:
    """A synthetic Flight of U UAVs: v (U, M, 3), rotor speed (U, M, 4)."""
    u = v.shape[0]
    zeros = np.zeros_like(v)
    return Flight(
        t=t, names=tuple(f"u{i}" for i in range(u)), p=zeros, v=v, rpy=zeros,
        rotor_speed=np.zeros((u, t.size, 4)) if speed is None else speed, ref_p=zeros,
        ref_v=zeros, crash_time=np.full(u, np.nan) if crash is None else np.asarray(crash),
        crash_reason=("",) * u, rotor_torque_coefficient=coefficient,
    )  # fmt: skip


def cubic_plan() -> tuple[SimplePlan, float, float, float]:
    """p = c1 t + c3 t^3 up to t = 4 s, then P + V s + d2 s^2 + d3 s^3 (s = t - 4, C1 at the
    join), sampled at uneven knots, 4 s one of them: the curve is the two cubics exactly.
    Returns the plan, the sizes of their jerks and the acceleration's jump at the join."""
    c1, c3 = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.1, -0.2])
    d2, d3 = np.array([0.4, 0.0, 1.0]), np.array([-0.05, 0.2, 0.1])
    t = np.array([0.0, 0.7, 1.5, 2.2, 3.1, 4.0, 4.4, 5.3, 6.5, 7.0])[:, None]
    big, s = np.minimum(t, 4.0), np.clip(t - 4.0, 0.0, None)
    p = c1 * big + c3 * big**3 + (c1 + 48.0 * c3) * s + d2 * s**2 + d3 * s**3
    v = c1 + 3.0 * c3 * big**2 + 2.0 * d2 * s + 3.0 * d3 * s**2
    plan = SimplePlan(t[:, 0], ("a",), p[None], v[None], np.zeros((1, t.size, 3)))
    jump = np.linalg.norm(2.0 * d2 - 24.0 * c3)
    return plan, np.linalg.norm(6.0 * c3), np.linalg.norm(6.0 * d3), jump


def plan_of(u: int) -> SimplePlan:
    """The cubic plan for each of u UAVs, named as ``logged`` names them."""
    plan = cubic_plan()[0]
    names = tuple(f"u{i}" for i in range(u))
    return SimplePlan(plan.t, names, *(np.repeat(x, u, axis=0) for x in (plan.p, plan.v, plan.a)))


LOG = SimpleNamespace(flight=SimpleNamespace(log_dt=0.1))  # what smoothness reads of a scenario


def cubic_velocity(t: np.ndarray) -> np.ndarray:
    """(K, 3) the closed-form velocity of ``cubic_plan``'s two cubics at times t."""
    c1, c3 = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.1, -0.2])
    d2, d3 = np.array([0.4, 0.0, 1.0]), np.array([-0.05, 0.2, 0.1])
    big, s = np.minimum(t, 4.0)[:, None], np.clip(t - 4.0, 0.0, None)[:, None]
    return c1 + 3.0 * c3 * big**2 + 2.0 * d2 * s + 3.0 * d3 * s**2


def test_the_reference_jerk_of_a_known_cubic():
    plan, j1, j2, jump = cubic_plan()
    plan = dataclasses.replace(plan, names=("u0",))
    flight = logged(0.1 * np.arange(5), np.zeros((1, 5, 3)))
    overall, (one,) = smoothness(LOG, plan, flight)
    times = np.linspace(0.0, 7.0, 71)  # the log times of the plan's span
    jerk = np.linalg.norm(np.diff(cubic_velocity(times), 2, axis=0) / 0.01, axis=-1)
    assert one.reference_jerk_rms == pytest.approx(np.sqrt(np.mean(jerk**2)), rel=1e-9)
    assert one.reference_jerk_peak == pytest.approx(jerk.max(), rel=1e-9)
    inside = np.r_[jerk[:38], jerk[41:]]  # stencils wholly in one cubic: its constant jerk
    assert np.allclose(np.sort(np.unique(inside.round(9))), sorted({round(j1, 9), round(j2, 9)}))
    assert one.reference_acceleration_jump_max == pytest.approx(jump, rel=1e-9)
    two = dataclasses.replace(plan, names=("u0", "u1"), p=np.concatenate([plan.p, 0 * plan.p]),
                              v=np.concatenate([plan.v, 0 * plan.v]))  # fmt: skip
    overall, _ = smoothness(LOG, two, logged(flight.t, np.zeros((2, 5, 3))))
    assert overall.reference_jerk_rms == pytest.approx(one.reference_jerk_rms / np.sqrt(2.0))
    assert overall.reference_jerk_peak == pytest.approx(one.reference_jerk_peak)
    p = plan.p.copy()
    p[0, 3, 1] = np.nan
    broken = smoothness(LOG, dataclasses.replace(plan, p=p), flight)[1][0]
    assert np.isnan(broken.reference_jerk_rms) and broken.to_json()["reference_jerk_peak"] is None


def test_the_flown_jerk_of_a_constant_jerk_velocity_up_to_the_crash():
    t = 0.1 * np.arange(101)
    jerk = np.array([0.5, -1.2, 2.0])
    v = np.array([1.0, 0.0, -1.0]) + np.outer(t, [0.3, 0.2, 0.0]) + 0.5 * np.outer(t**2, jerk)
    v = np.stack([v, v])
    v[1, 60:] = 0.0  # frozen after its crash at 5.95 s: not counted
    flight = logged(t, v, crash=[np.nan, 5.95])
    overall, per = smoothness(LOG, plan_of(2), flight)
    for one in (overall, *per):
        assert one.flown_jerk_rms == pytest.approx(np.linalg.norm(jerk), rel=1e-8)
        assert one.flown_jerk_peak == pytest.approx(np.linalg.norm(jerk), rel=1e-8)
    short = logged(t[:2], v[:1, :2])
    assert smoothness(LOG, plan_of(1), short)[1][0].flown_jerk_rms is None


def hover_speed() -> float:
    return float(np.sqrt(M * G / (4.0 * B)))


def test_a_hovering_rotors_energy_and_the_reasons_it_is_missing():
    t = 0.1 * np.arange(201)  # 20 s
    speed = np.full((2, t.size, 4), hover_speed())
    coefficient = np.full((2, 4), D)
    flight = logged(t, np.zeros((2, t.size, 3)), speed=speed, coefficient=coefficient,
                    crash=[np.nan, 10.0])  # fmt: skip
    overall, per = smoothness(LOG, plan_of(2), flight)
    hover = 4.0 * D * hover_speed() ** 3  # W, about 34.5
    assert per[0].rotor_energy == pytest.approx(hover * 20.0, rel=1e-12)
    assert per[1].rotor_energy == pytest.approx(hover * 10.0, rel=1e-12)
    assert overall.rotor_energy == pytest.approx(hover * 30.0, rel=1e-12)
    old = dataclasses.replace(flight, rotor_torque_coefficient=None)
    assert smoothness(LOG, plan_of(2), old)[1][0].rotor_energy_reason == NO_COEFFICIENT
    one_row = dataclasses.replace(flight, rotor_torque_coefficient=np.full((1, 4), D))
    assert smoothness(LOG, plan_of(2), one_row)[1][1].rotor_energy_reason == BAD_SHAPE
    nan_d = dataclasses.replace(flight, rotor_torque_coefficient=np.full((2, 4), np.nan))
    overall, per = smoothness(LOG, plan_of(2), nan_d)
    assert per[0].rotor_energy is None and per[0].rotor_energy_reason == NO_THRUST_COEFFICIENT
    assert overall.rotor_energy is None and NO_THRUST_COEFFICIENT in overall.rotor_energy_reason
    speed[1, 50, 2] = np.nan
    overall, per = smoothness(LOG, plan_of(2), dataclasses.replace(flight, rotor_speed=speed))
    assert per[0].rotor_energy is not None and per[1].rotor_energy_reason == SPEED_NOT_FINITE
    assert overall.rotor_energy_reason == f"UAV 'u1': {SPEED_NOT_FINITE}"
    assert overall.to_json()["rotor_energy"] is None
    assert set(overall.to_json()) == {f.name for f in dataclasses.fields(overall)}


def test_a_real_hover_logs_the_os4_torque_coefficient_and_its_energy(tmp_path):
    s = Scenario(
        name="t", world=WorldBox(x=(0.0, 100.0), y=(0.0, 100.0), z=(-5.0, 60.0)),
        uav=(UAV(name="u0", start=(20.0, 20.0, 10.0)),), target=Target(position=(50.0, 50.0, 20.0)),
        flight=FlightParams(plant="ideal"),
    )  # fmt: skip
    remember(s, flat_world(s, flat_surface(s.world, 10.0)))
    t = np.arange(0.0, 5.0 + 1e-9, 0.1)
    p = np.repeat(s.starts[:, None, :], t.size, axis=1)
    plan = SimplePlan(t, s.names, p, np.zeros_like(p), np.zeros_like(p))
    flight = fly(s, plan)
    np.testing.assert_allclose(flight.rotor_torque_coefficient, np.full((1, 4), D), rtol=1e-6)
    overall = smoothness(s, plan, flight)[0]
    assert overall.rotor_energy == pytest.approx(4.0 * D * hover_speed() ** 3 * 5.0, rel=1e-6)
    assert overall.reference_jerk_peak == 0.0 and overall.flown_jerk_peak < 1e-6
    flight.save(tmp_path / "f.npz")
    again = Flight.load(tmp_path / "f.npz")
    np.testing.assert_array_equal(again.rotor_torque_coefficient, flight.rotor_torque_coefficient)


@pytest.fixture(scope="module")
def short_flight(setup_of):
    """The small mission's first 30 s, planned and flown."""
    setup = setup_of("small")
    plan = pipeline.plan(setup)
    n = 301
    short = SimplePlan(plan.t[:n], plan.names, plan.p[:, :n], plan.v[:, :n], plan.a[:, :n])
    return setup.scenario, short, pipeline.fly(setup, short)


def test_the_numbers_agree_with_a_recomputation_written_out(short_flight):
    scenario, plan, flight = short_flight
    rng = np.random.default_rng(1)  # 1 cm of noise: the planner's own jerk is 0 (roundoff)
    noisy = dataclasses.replace(plan, p=plan.p + rng.normal(0.0, 0.01, plan.p.shape))
    overall, per = smoothness(scenario, noisy, flight)
    h = np.diff(plan.t)[None, :, None]
    p, v = noisy.p, noisy.v
    dp, v0, v1 = p[:, 1:] - p[:, :-1], v[:, :-1], v[:, 1:]
    c2, c3 = (3.0 * dp / h - 2.0 * v0 - v1) / h, (-2.0 * dp / h + v0 + v1) / h**2
    jump = np.linalg.norm(2 * c2[:, 1:] - (2 * c2 + 6 * c3 * h)[:, :-1], axis=-1)
    # the curve's velocity at the log times: v0 + 2 c2 s + 3 c3 s^2 on the interval holding t
    log_t = plan.t[0] + scenario.flight.log_dt * np.arange(301)
    k = np.clip(np.searchsorted(plan.t, log_t, side="right") - 1, 0, plan.t.size - 2)
    s_ = (log_t - plan.t[k])[None, :, None]
    curve_v = v0[:, k] + 2 * c2[:, k] * s_ + 3 * c3[:, k] * s_**2
    jerk = np.linalg.norm(np.diff(curve_v, 2, axis=1) / scenario.flight.log_dt**2, axis=-1)
    dt = flight.t[1] - flight.t[0]
    flown = np.linalg.norm(np.diff(flight.v, 2, axis=1) / dt**2, axis=-1)  # (U, M - 2)
    power = np.einsum("umr,ur->um", flight.rotor_speed**3, flight.rotor_torque_coefficient)
    energy = np.trapezoid(power, flight.t, axis=1)
    assert np.all(np.isnan(flight.crash_time))
    want = [
        (np.sqrt(np.mean(jerk**2, axis=1)), jump.max(axis=1), jerk.max(axis=1), energy),
        (np.sqrt(np.mean(jerk**2)), jump.max(), jerk.max(), energy.sum()),
    ]
    got = [
        np.array([[o.reference_jerk_rms, o.reference_acceleration_jump_max,
                   o.reference_jerk_peak, o.rotor_energy] for o in per]).T,
        np.array([overall.reference_jerk_rms, overall.reference_acceleration_jump_max,
                  overall.reference_jerk_peak, overall.rotor_energy]),
    ]  # fmt: skip
    np.testing.assert_allclose(got[0], np.array(want[0]), rtol=1e-6)
    np.testing.assert_allclose(got[1], np.array(want[1]), rtol=1e-6)
    for i, one in enumerate(per):
        assert one.flown_jerk_rms == pytest.approx(np.sqrt(np.mean(flown[i] ** 2)), rel=1e-6)
        assert one.flown_jerk_peak == pytest.approx(flown[i].max(), rel=1e-6)
    assert overall.flown_jerk_rms == pytest.approx(np.sqrt(np.mean(flown**2)), rel=1e-6)
    assert overall.flown_jerk_peak == pytest.approx(flown.max(), rel=1e-6)
    assert overall.flown_jerk_rms > 0.1 and energy.min() > 500.0  # not a trivial flight
    assert jerk.max() > 1.0  # nor a trivial curve
