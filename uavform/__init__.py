"""uavform: multi-UAV formation path planning (Chen et al. 2014) evaluated in MuJoCo.

The public Python API (docs/python.md). Imports are lazy so that ``import uavform`` (and the scenario
loader, ``load_scenario``) never pulls in MuJoCo: only ``load_setup`` (the airframe's check),
``build_model``, ``fly`` and ``run`` do.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "load_scenario": "harness.setup",
    "load_setup": "harness.setup",
    "Setup": "contract.setup",
    "Scenario": "contract.scenario",
    "ScenarioError": "contract.errors",
    "plan": "harness.api",
    "Plan": "planner.api",
    "build_model": "harness.api",
    "fly": "harness.api",
    "Flight": "flight.record",
    "run": "harness.run",
    "RunResult": "harness.run",
    "run_suite": "harness.suite",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'uavform' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
