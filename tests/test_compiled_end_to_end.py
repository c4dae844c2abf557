"""The compiled paths against their references on the complex mission, end to end: the numba
planner loop (``planner.core.COMPILED``) and the numba flight loop (``flight.loop.COMPILED``)
give the same plan, the same flight and every harness metric the same as the numpy references
(the aim: "the same scenario gives the same metrics with the compiled paths")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).parents[1]


def _numbers(tree, prefix=""):
    """Every number in a nested metrics dict, by its path."""
    out = {}
    if isinstance(tree, dict):
        for k, v in tree.items():
            out.update(_numbers(v, f"{prefix}/{k}"))
    elif isinstance(tree, list | tuple):
        for i, v in enumerate(tree):
            out.update(_numbers(v, f"{prefix}[{i}]"))
    elif isinstance(tree, bool | str) or tree is None:
        out[prefix] = tree
    elif isinstance(tree, int | float | np.floating | np.integer):
        out[prefix] = float(tree)
    return out


@pytest.mark.slow
def test_complex_compiled_against_the_references(monkeypatch):
    from flight import loop
    from flight.loop import fly
    from harness.inputs import load_scenario
    from harness.metrics import compute_metrics
    from planner import core
    from planner.api import plan

    scenario = load_scenario(ROOT / "scenarios" / "complex.toml")
    runs = {}
    for compiled in (True, False):
        monkeypatch.setattr(core, "COMPILED", compiled)
        monkeypatch.setattr(loop, "COMPILED", compiled)
        p = plan(scenario)
        f = fly(scenario, p)
        runs[compiled] = (p, f, compute_metrics(scenario, p, f))
    (p1, f1, m1), (p0, f0, m0) = runs[True], runs[False]
    for name in ("p", "v", "a"):
        np.testing.assert_allclose(getattr(p1, name), getattr(p0, name), rtol=0, atol=1e-6)
    for name in ("p", "v", "rpy"):
        np.testing.assert_allclose(getattr(f1, name), getattr(f0, name), rtol=0, atol=1e-6)
    a, b = _numbers(m1), _numbers(m0)
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], float) and isinstance(b[key], float):
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-6, nan_ok=True), key
        else:
            assert a[key] == b[key], key
