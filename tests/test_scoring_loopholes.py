"""The scores have no loopholes: a crash fails the flown formation (its wreck is never excused),
one bad wingman is not hidden in a pooled p95, the excused share is of the scored time, a stall
is said, and a wingman that never formed says how close it came. Synthetic runs whose answers
are known in closed form, and the small mission's real flight with a wingman brought down."""

from __future__ import annotations

import dataclasses
import time
from types import SimpleNamespace

import numpy as np
import pytest

from contract.scenario import parse_scenario
from harness import pipeline
from scoring import compute_metrics
from scoring.rigid import judge_flight
from scoring.stall import find_stall
from terrain.world import build_world

SLOTS = [[0.0, 100.0, 0.0], [0.0, -100.0, 0.0], [-100.0, 200.0, 0.0]]  # left, right, far left
CRASH = 200.0  # s, when the small mission's wingman2 is brought down


def scenario(wingmen=1, zones=(), **bounds):
    """East-bound at 500 m over flat ground, the target at 3000 m; ``wingmen`` of SLOTS."""
    uav = [{"name": "lead", "start": [0.0, 0.0, 500.0]}]
    uav += [{"name": f"w{i + 1}", "start": [0.0, 0.0, 500.0]} for i in range(wingmen)]
    return parse_scenario({
        "name": "loopholes",
        "world": {"x": [-300.0, 3300.0], "y": [-1000.0, 1000.0], "z": [0.0, 1000.0]},
        "zones": list(zones),
        "formation": {"shape": "custom", "slots": SLOTS[:wingmen]},
        "uav": uav,
        "target": {"position": [3000.0, 0.0, 500.0]},
        "bounds": {"formation_error_max": 50.0, **bounds},
    }, base_dir=".", source="<memory>")  # fmt: skip


def run(lead_x, offsets=(), dt=1.0, t_end=300.0):
    """(plan, flight): the leader at x = lead_x(t) (east, 500 m up), wingman i on its slot plus
    offsets[i](t) (N, 3); the flight flies the plan exactly."""
    t = np.arange(0.0, t_end + dt / 2, dt)
    lead = np.stack([lead_x(t), 0 * t, 500.0 + 0 * t], -1)
    p = [lead] + [lead + SLOTS[i] + off(t) for i, off in enumerate(offsets)]
    p = np.stack(p)
    names = ("lead",) + tuple(f"w{i + 1}" for i in range(len(offsets)))
    plan = SimpleNamespace(t=t, names=names, p=p, v=np.gradient(p, t, axis=1),
                           a=np.zeros_like(p))  # fmt: skip
    flight = SimpleNamespace(t=t, names=names, p=p.copy(), v=plan.v.copy(), ref_p=p.copy(),
                             crash_time=np.full(len(names), np.nan),
                             crash_reason=("",) * len(names))  # fmt: skip
    return plan, flight


def score(sc, plan, flight):
    return compute_metrics(sc, build_world(sc.world, sc.terrain, sc.zones, sc.rng("t")), plan,
                           flight)  # fmt: skip


def cruise(t):
    return 10.0 * t


def on_slot(t):
    return np.zeros((len(t), 3))


# -- a crash fails the formation ----------------------------------------------------------------


@pytest.fixture(scope="module")
def small_crashed():
    """The small mission planned and flown, then its wingman2 brought down at CRASH: from then
    on its logged samples are its wreck, on the ground below where it was."""
    setup = pipeline.prepare("scenarios/small.toml")
    plan = pipeline.plan(setup)
    flight = pipeline.fly(setup, plan)
    m = int(np.searchsorted(flight.t, CRASH))
    p = flight.p.copy()
    wreck = p[2, m] - [0.0, 0.0, float(setup.world.height_above_surface(p[2, m][None])[0])]
    p[2, m:] = wreck
    crashed = dataclasses.replace(flight, p=p, crash_time=np.array([np.nan, np.nan, flight.t[m]]),
                                  crash_reason=("", "", "terrain contact"))  # fmt: skip
    return setup, plan, crashed, wreck


def test_a_crashed_wingman_fails_its_flown_formation_and_is_never_excused_after(small_crashed):
    setup, plan, flight, wreck = small_crashed
    s = compute_metrics(setup.scenario, setup.world, plan, flight)
    row = s.bound("flown_formation_error_max")
    assert not row.passed and "wingman2 crashed at 200 s (terrain contact)" in row.why
    assert s.bound("formation_error_max").passed  # the plan is not the flight
    # The wreck lies within the 80 m terrain exclusion; not one sample after the crash is
    # excused, and its distance to the slot counts: at least |wreck - leader| - |slot offset|.
    j = judge_flight(setup.scenario, setup.world, plan, flight)
    after = flight.t >= CRASH
    assert not j.any_excused[1, after].any() and j.broken[1, after].all()
    assert not j.broken[0].any() and not j.broken[1, ~after].any()
    spans = s.uav("wingman2").flown.formation_excused
    assert all(b < CRASH for reason in spans for _, b in spans[reason])
    spacing = float(np.linalg.norm(j.slots[1, -1] - flight.p[0, -1]))  # |R S_2|, 60 m
    floor = float(np.linalg.norm(wreck - flight.p[0, -1])) - spacing
    assert s.uav("wingman2").flown.formation_error_max >= floor > 100.0
    assert s.flown.formation_error_max_wingman == "wingman2"
    assert s.flown.formation_error_max == s.uav("wingman2").flown.formation_error_max
    # The tracking error counts the wreck against its reference.
    assert s.tracking.tracking_error_max >= float(np.linalg.norm(wreck - flight.ref_p[2, -1]))
    assert s.flyability.tracking_error_p95 < 1.0  # flyability: up to the crash


def test_a_crashed_leader_takes_every_slot_with_its_wreck():
    sc = scenario(wingmen=2)
    plan, flight = run(cruise, (on_slot, on_slot))
    down = flight.t >= 150.0
    flight.p[0, down] = [1500.0, 0.0, 0.0]  # the leader's wreck on the ground at 150 s
    flight.crash_time = np.array([150.0, np.nan, np.nan])
    flight.crash_reason = ("flip", "", "")
    s = score(sc, plan, flight)
    # The wingmen fly on along their slots of the plan; their slots follow the wreck (the
    # frame is the planned leader's: east), so the error is |planned leader - wreck|.
    want = float(np.linalg.norm(plan.p[0, -1] - [1500.0, 0.0, 0.0]))
    for name in ("w1", "w2"):
        flown = s.uav(name).flown
        assert flown.formation_error_max == pytest.approx(want, rel=1e-12)
        assert all(b < 150.0 for spans in flown.formation_excused.values() for _, b in spans)
    row = s.bound("flown_formation_error_max")
    assert not row.passed and "lead crashed at 150 s (flip)" in row.why


# -- one bad wingman is not pooled away -------------------------------------------------------


def test_the_p95_is_the_worst_wingmans_own_and_the_pooled_one_is_smaller():
    """w1 0.1 m, w2 0.2 m, w3 0.3 m off their slots (above), w3 20 m behind for 30 s: of w3's
    291 scored samples 30 (10 %) are at 20 m, so its own p95 is 20 m; pooled (873 samples,
    3.4 % at 20 m) the p95 is 0.3 m."""
    sc = scenario(wingmen=3, formation_error_p95=1.0, flown_formation_error_p95=1.0)

    def up(h, lag=False):
        def off(t):
            out = np.zeros((len(t), 3))
            out[:, 2] = h
            if lag:
                out[(t >= 200.0) & (t < 230.0), 0] = -20.0
            return out

        return off

    s = score(sc, *run(cruise, (up(0.1), up(0.2), up(0.3, lag=True))))
    for side in (s.planned, s.flown):
        assert side.formation_error_p95 == pytest.approx(np.hypot(20.0, 0.3), rel=1e-12)
        assert side.formation_error_p95_wingman == "w3"
        assert side.formation_error_p95_pooled == pytest.approx(0.3, rel=1e-12)
        own = np.r_[np.full(261, 0.3), np.full(30, np.hypot(20.0, 0.3))]
        assert side.formation_error_rms == pytest.approx(np.sqrt(np.mean(own**2)), rel=1e-12)
        assert side.formation_error_rms_wingman == "w3"
        pooled = np.r_[np.full(291, 0.1), np.full(291, 0.2), own]
        assert side.formation_error_rms_pooled == pytest.approx(np.sqrt(np.mean(pooled**2)))
    assert s.uav("w1").planned.formation_error_p95 == pytest.approx(0.1)
    assert not s.bound("formation_error_p95").passed  # 20 m against 1 m: the pooled 0.3 passed
    assert not s.bound("flown_formation_error_p95").passed


# -- a stall is said --------------------------------------------------------------------------


def test_a_plan_that_stops_short_stalls_and_fails():
    sc = scenario()
    s = score(sc, *run(lambda t: np.minimum(10.0 * t, 1000.0), (on_slot,), dt=0.5, t_end=400.0))
    assert s.stalled_at.time == 100.0 and s.stalled_at.duration == 300.0  # to the plan's end
    assert s.stalled_at.position == (1000.0, 0.0, 500.0)
    row = s.bound("stalled")
    assert not row.passed and row.value == 100.0 and row.limit == 60.0 and row.kind == "progress"
    assert "stalls at 100 s at (1000, 0, 500) m for 300 s" in row.why
    # It goes on at 300 s: progress resumes at the first sample 1 m nearer, 300.5 s.
    s = score(sc, *run(lambda t: np.clip(10.0 * t, 0, 1000) + np.clip(10.0 * (t - 300), 0, None),
                       (on_slot,), dt=0.5, t_end=400.0))  # fmt: skip
    assert s.stalled_at.time == 100.0 and s.stalled_at.duration == 200.5
    assert s.to_json()["stalled_at"] == {"time": 100.0, "position": [1000.0, 0.0, 500.0],
                                         "duration": 200.5}  # fmt: skip


def test_a_leader_waiting_for_its_wingman_does_not_stall():
    """The leader hovers 100-300 s while its wingman, 100 m behind its slot, closes in at
    0.5 m/s; then the leader flies on to the target and holds there."""

    def lead(t):
        return np.minimum(np.clip(10.0 * t, 0, 1000) + np.clip(10.0 * (t - 300), 0, None), 3000)

    def closing(t):
        out = np.zeros((len(t), 3))
        out[:, 0] = -np.clip(100.0 - 0.5 * (t - 100.0), 0.0, 100.0)
        return out

    s = score(scenario(), *run(lead, (closing,), t_end=700.0))
    assert s.stalled_at is None and s.bound("stalled").passed
    assert s.uav("w1").planned.formation_time == 298.0  # within 1 m from 298 s
    # The same wait with a wingman that does not close in is a stall from 100 s on.

    def behind(t):
        return np.broadcast_to([-100.0, 0.0, 0.0], (len(t), 3))

    s = score(scenario(), *run(lead, (behind,), t_end=700.0))
    assert s.stalled_at.time == 100.0 and s.stalled_at.duration == pytest.approx(201.0)


def test_a_plan_that_ends_soon_after_stopping_does_not_stall():
    sc = scenario()
    s = score(sc, *run(lambda t: np.minimum(10.0 * t, 2900.0), (on_slot,), t_end=330.0))
    assert s.stalled_at is None and s.bound("stalled").passed  # 40 s still: no full window
    assert not s.bound("planned_arrival_error").passed  # 100 m short: the arrival says so


def test_the_stall_of_a_long_plan_takes_well_under_a_second():
    """4000 s at 0.1 s, a leader and six wingmen: stopped from 1000 s on."""
    t = np.arange(0.0, 4000.0 + 0.05, 0.1)
    lead = np.stack([np.minimum(20.0 * t, 20000.0), 0 * t, 0 * t], -1)
    dist = np.abs(np.sin(t))[None].repeat(6, 0) * 0.1
    start = time.perf_counter()
    st = find_stall(t, lead, [50000.0, 0.0, 0.0], dist, 60.0, 1.0, 1.0)
    took = time.perf_counter() - start
    assert st.time == pytest.approx(1000.0) and st.duration == pytest.approx(3000.0)
    assert took < 0.5, took


# -- "never formed", said ---------------------------------------------------------------------


def test_a_wingman_that_never_formed_says_how_close_it_came():
    """w1 comes within 3.2 m of its slot at 140 s and within 2 m at 250 s, but there beside a
    weather cell, so excused; it never forms (never within 1 m)."""
    cell = {"kind": "weather", "center": [2500.0, 200.0], "radius": 30.0, "z": [0.0, 1000.0]}

    def wide(t):
        out = np.zeros((len(t), 3))
        out[:, 1] = 3.2 + 0.1 * np.abs(t - 140.0)
        out[t == 250.0, 1] = 2.0
        return out

    s = score(scenario(zones=[cell]), *run(cruise, (wide,)))
    w1 = s.uav("w1").planned
    assert w1.formation_time is None and w1.formation_excused_share is None
    assert w1.formation_closest.distance == pytest.approx(3.2) and w1.formation_closest.time == 140
    assert s.to_json()["per_uav"]["w1"]["formation_closest"] == {"distance": pytest.approx(3.2),
                                                                 "time": 140.0}  # fmt: skip
    ((a, b),) = w1.formation_excused["zone"]
    assert 240.0 < a < 250.0 < b < 260.0  # 250 s is excused
    for name in ("formation_error_max", "formation_time", "flown_formation_error_max"):
        assert "w1 never formed (closest 3.2 m at 140 s)" in s.bound(name).why, name
    share = s.bound("formation_excused_share")
    assert s.planned.formation_excused_share is None and not share.passed
    assert share.why == "no scored time: w1 never formed (closest 3.2 m at 140 s)"
