"""The paper's simple scenario flown end to end: five UAVs, 1000 s, default controller."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from flight import loop

ROOT = Path(__file__).resolve().parents[1]


def _bench():
    spec = importlib.util.spec_from_file_location(
        "bench_flight", ROOT / "scripts" / "bench_flight.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_five_uavs_follow_a_synthetic_simple_plan_within_half_a_metre():
    bench = _bench()
    scenario = bench.simple_scenario()
    plan = bench.synthetic_plan(scenario)  # 1000 s, 7.2 m/s horizontal at most, from rest
    assert plan.t[-1] == 1000.0
    flight = loop.fly(scenario, plan, world=bench.simple_world(scenario))
    assert flight.crash_reason == ("",) * 5
    err = flight.tracking_error()
    assert err.max() < 0.5, err.max(axis=1)
    assert np.linalg.norm(flight.p[:, -1] - plan.p[:, -1], axis=1).max() < 0.05


@pytest.mark.slow
def test_five_uavs_follow_the_planners_simple_plan_within_half_a_metre():
    pytest.importorskip("terrain.world")
    api = pytest.importorskip("planner.api")
    bench = _bench()
    scenario = bench.simple_scenario()
    world = bench.simple_world(scenario)
    plan = api.plan(scenario, world)
    flight = loop.fly(scenario, plan, world=world)
    assert flight.crash_reason == ("",) * len(scenario.uav)
    assert flight.tracking_error().max() < 0.5


def test_the_seam_keeps_no_flights_model_or_data():
    """The compiled kernel calls MuJoCo by address: the seam registers a flight's MjModel and
    MjData for the interpreted ``mj_step`` alone, and weakly, so that nothing outlives the
    flight (it once kept every flight's, about 6 MB each, for the process's life)."""
    import gc
    import weakref

    import mujoco

    from flight import seam

    xml = "<mujoco><worldbody><body><freejoint/><geom size='1'/></body></worldbody></mujoco>"
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    seam.register(m, d)
    assert len(seam._MODELS) == (1 if seam.INTERPRETED else 0)
    refs = weakref.ref(m), weakref.ref(d)
    del m, d
    gc.collect()
    assert [r() for r in refs] == [None, None]
