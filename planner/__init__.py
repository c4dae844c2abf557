"""The paper's planner (Chen et al. 2014, Secs. 2-4): NumPy/SciPy and numba, never MuJoCo.

``plan(scenario, world) -> Plan`` (``planner.api``); ``planner.core.run`` builds the mission's
records and runs the compiled time loop (``planner.compiled`` driving the numba kernels of
``planner.kernel``: the one copy of each per-step equation, whose reference is the same source
run with numba's JIT disabled). Its parameters are the scenario's ``[formation]``, ``[limits]``
and ``[planner]`` tables (``contract.planning``).
Imports are lazy so that importing one module (a test of ``planner.riccati``) does not pull in
SciPy's graph routines of ``planner.guide``.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["Plan", "PlanningError", "plan"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        return getattr(importlib.import_module("planner.api"), name)
    raise AttributeError(f"module 'planner' has no attribute {name!r}")
