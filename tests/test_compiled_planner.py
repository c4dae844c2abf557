"""The compiled planner loop against its own source run interpreted (numba's JIT disabled).

The kernel (``planner.kernel``) is the one copy of the per-step equations; its reference is the
same source run as plain Python (``tests/interpreted.py``). A short mission of every method and
remedy (the paper's gain schedule, frame_smoothing, fold_arms) is planned both ways and held
to 1e-9 (m, m/s, m/s^2), its discrete outcomes exactly.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from harness.setup import load_scenario
from planner import core
from planner.mission import Mission
from terrain.scenario_world import build_scenario_world
from tests.interpreted import interpreted

ROOT = Path(__file__).resolve().parents[1]
TOL = 1e-9
ARRAYS = ("p", "v", "a", "target", "raw_target")


def _short(name: str, t_max: float, **changes):
    s = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    rem = dataclasses.replace(s.planner.remedies, **changes.pop("remedies", {}))
    return s.replace(planner=dataclasses.replace(s.planner, t_max=t_max, remedies=rem, **changes))


def _assert_same_trace(ref, fast, tol=TOL):
    assert len(fast.t) == len(ref.t)
    for key in ARRAYS:
        diff = np.max(np.abs(getattr(fast, key) - getattr(ref, key)))
        assert diff <= tol, (key, diff)
    assert np.array_equal(fast.influence, ref.influence)
    assert (fast.reached, fast.settled) == (ref.reached, ref.settled)
    assert (fast.queries, fast.zone_queries) == (ref.queries, ref.zone_queries)
    assert fast.hard_events == ref.hard_events


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"method": "paper"},
        {"fold_arms": True, "remedies": {"frame_smoothing": True}},
    ],
    ids=["uavform", "paper", "fold_and_smoothing"],
)
def test_a_short_mission_compiled_is_the_interpreted_one(changes):
    scenario = _short("small", 15.0, **changes)
    world = build_scenario_world(scenario)
    mission = Mission.of(scenario, world)
    from planner import compiled

    fast = compiled.run(world, mission, scenario.starts)
    ref, _ = interpreted("planner.compiled", "run", world, mission, scenario.starts)
    _assert_same_trace(ref, fast)


def test_first_gain_compiled_is_interpreted_and_the_plain_recursion():
    from numba import njit

    from planner.gain_schedule import paper_lq_gain
    from planner.kernel_paper import first_gain

    rng = np.random.default_rng(0)
    gs = np.concatenate([[0.0, -4e-3], rng.uniform(-0.05, 0.02, 6)])
    call = njit(lambda g: first_gain(g, 40, 0.1, 0.05, 1.0, 0.05))
    for g in gs:
        fast = np.array(call(g))
        slow, _ = interpreted("planner.kernel_paper", "first_gain", float(g), 40, 0.1, 0.05, 1.0,
                              0.05)  # fmt: skip
        assert np.allclose(fast, slow, rtol=1e-12, atol=1e-15)
        k = paper_lq_gain(float(g), 40, 0.1, 0.05, 1.0, 0.05)
        assert np.allclose(fast[:2] + fast[2:], k, rtol=1e-6, atol=1e-9)


def test_band_targets_compiled_is_interpreted_on_random_slots():
    from numba import njit

    from planner import kernel_geometry as kg

    scenario = load_scenario(ROOT / "scenarios" / "complex.toml")
    world = build_scenario_world(scenario)
    from terrain.zones import solid_table

    zones, surf = solid_table(world.zones), world.surface.record()
    lo, hi = np.array(scenario.world.lo, float) + 5.0, np.array(scenario.world.hi, float) - 5.0
    rng = np.random.default_rng(1)
    raw = rng.uniform(lo, hi, (40, 3))
    raw[:, 2] = rng.uniform(lo[2], lo[2] + 300.0, 40)

    @njit
    def call(raw, out, moved):
        kg.band_targets(raw, out, moved, zones, surf, 10.0, 60.0, lo, hi)

    out, moved = np.zeros_like(raw), np.zeros(len(raw))
    call(raw, out, moved)
    _, after = interpreted("planner.kernel_geometry", "band_targets", raw, np.zeros_like(raw),
                           np.zeros(len(raw)), zones, surf, 10.0, 60.0, lo, hi)  # fmt: skip
    assert np.array_equal(out, after[1]) and np.array_equal(moved, after[2])
    assert moved.any()


def test_compiled_progress_reports_rising_fractions():
    scenario = load_scenario(ROOT / "scenarios" / "small.toml")
    calls = []
    core.run(scenario, build_scenario_world(scenario), progress=calls.append)
    assert len(calls) > 10 and calls[-1] == 1.0
    assert all(0.0 <= c <= 1.0 for c in calls)
