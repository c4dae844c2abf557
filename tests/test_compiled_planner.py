"""The compiled planner loop (planner.compiled, numba) against its numpy reference (planner.core).

Both paths plan the same mission; the compiled one sums in another order (scalar loops against
numpy's BLAS products and einsums), so the plans agree to rounding, not bit for bit: every
array of the Trace is held to 1e-6 (m, m/s, m/s^2) over whole missions, every discrete outcome
(step count, reached, settled, influence, terrain queries) exactly, and the harness's metrics
of both plans to 1e-6. A configuration the kernel does not cover plans with the numpy loop.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from harness.inputs import load_scenario
from planner import core
from terrain.scenario_world import world_of

ROOT = Path(__file__).resolve().parents[1]
TOL = 1e-6  # m (and m/s, m/s^2): a different order of floating-point sums, nothing else
ARRAYS = ("p", "v", "a", "target", "raw_target")


def _both(scenario):
    world = world_of(scenario)
    return core.run(scenario, world, compiled=False), core.run(scenario, world, compiled=True)


def _assert_same_trace(ref, fast):
    assert len(fast.t) == len(ref.t)
    for key in ARRAYS:
        diff = np.max(np.abs(getattr(fast, key) - getattr(ref, key)))
        assert diff <= TOL, (key, diff)
    assert np.array_equal(fast.influence, ref.influence)
    assert (fast.reached, fast.settled) == (ref.reached, ref.settled)
    assert (fast.queries, fast.zone_queries) == (ref.queries, ref.zone_queries)
    assert fast.hard_events == ref.hard_events


def _flown_exactly(plan):
    """A flight that flies the plan exactly (what the metrics need of a flight)."""
    n_uav = plan.p.shape[0]
    return SimpleNamespace(
        t=plan.t,
        names=plan.names,
        p=plan.p.copy(),
        v=plan.v.copy(),
        ref_p=plan.p.copy(),
        crash_time=np.full(n_uav, np.nan),
        crash_reason=("",) * n_uav,
    )


def _assert_close(a, b, path=""):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for key in a:
            _assert_close(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_close(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert (np.isnan(a) and np.isnan(b)) or abs(a - b) <= TOL, (path, a, b)
    else:
        assert a == b, (path, a, b)


@pytest.mark.parametrize("name", ["small", "simple", "complex"])
def test_compiled_plan_equals_the_numpy_plan(name):
    # complex has both zone kinds, targets moved out of the domes, the cylinder and the box
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    ref, fast = _both(scenario)
    _assert_same_trace(ref, fast)
    assert ref.reached and ref.settled
    if name == "complex":
        assert ref.zone_queries > 0 and ref.raw_target.shape == ref.target.shape
        moved = np.linalg.norm(ref.target - ref.raw_target, axis=-1) > 0.01
        assert moved[1:].any()  # band targets moved: the zones, the box or the terrain acted


def test_compiled_plan_scores_the_same_metrics(monkeypatch):
    from harness.metrics import compute_metrics
    from planner import plan

    scenario = load_scenario(ROOT / "scenarios" / "small.toml")
    plans = []
    for compiled in (False, True):
        monkeypatch.setattr(core, "COMPILED", compiled)
        plans.append(plan(scenario))
    metrics = [compute_metrics(scenario, p, _flown_exactly(p)) for p in plans]
    _assert_close(metrics[0], metrics[1])


@pytest.mark.parametrize(
    "off",
    [
        ("guide_path", "target_relocation"),
        ("feed_forward", "speed_governor", "jerk_bound", "repulsion_cap", "formation_wait"),
    ],
)
def test_compiled_remedy_combinations_equal_the_numpy_plan(off):
    scenario = load_scenario(ROOT / "scenarios" / "small.toml")
    prm = scenario.planner
    remedies = dataclasses.replace(prm.remedies, **{k: False for k in off})
    scenario = scenario.replace(planner=dataclasses.replace(prm, remedies=remedies))
    ref, fast = _both(scenario)
    _assert_same_trace(ref, fast)


def test_uncovered_configurations_plan_with_numpy(monkeypatch):
    from planner import compiled

    def refuse(*args, **kwargs):
        raise AssertionError("the compiled loop ran an uncovered configuration")

    monkeypatch.setattr(compiled, "run", refuse)
    base = load_scenario(ROOT / "scenarios" / "small.toml")
    prm = base.planner
    paper = base.replace(planner=dataclasses.replace(prm, method="paper", t_max=60.0))
    smooth = dataclasses.replace(prm.remedies, frame_smoothing=True)
    for scenario in (
        paper,
        base.replace(planner=dataclasses.replace(prm, remedies=smooth, t_max=60.0)),
        base.replace(planner=dataclasses.replace(prm, fold_arms=True, t_max=60.0)),
    ):
        world = world_of(scenario)
        assert not compiled.supports(core.Mission.of(scenario, world))
        fast, ref = (
            core.run(scenario, world, compiled=True),
            core.run(scenario, world, compiled=False),
        )
        for key in ARRAYS:
            assert np.array_equal(getattr(fast, key), getattr(ref, key)), key


def test_the_kernel_cache_follows_every_kernel_file():
    # numba keys the cache of planner.kernel.steps on kernel.py alone; SOURCES_DIGEST, in it,
    # must change with the other kernel files so that an edit of them recompiles
    import hashlib

    from planner import kernel

    h = hashlib.sha256()
    for name in ("kernel_geometry.py", "kernel_hard.py", "kernel_layout.py"):
        h.update((ROOT / "planner" / name).read_bytes())
    assert kernel.SOURCES_DIGEST == h.hexdigest()[:16], "update planner/kernel.py SOURCES_DIGEST"


def test_compiled_progress_reports_the_same_fractions():
    scenario = load_scenario(ROOT / "scenarios" / "small.toml")
    world = world_of(scenario)
    calls = {False: [], True: []}
    for compiled in calls:
        core.run(scenario, world, compiled=compiled, progress=calls[compiled].append)
    assert len(calls[True]) == len(calls[False]) > 10 and calls[True][-1] == 1.0
    assert np.allclose(calls[True], calls[False], rtol=0.0, atol=1e-9)
