"""The paper's planner (Chen et al. 2014, Secs. 2-4): NumPy/SciPy, never MuJoCo.

``plan(scenario) -> Plan`` (``planner.api``); ``planner.core.run`` is the loop of named steps
(``steering``, ``dynamics``, ``formation``, ``riccati``, ``constraints``), the reference of its
compiled twin ``planner.compiled`` (numba, imported only when used; ``core.COMPILED``). Its
parameters are the scenario's ``[formation]``, ``[limits]`` and ``[planner]`` tables
(``contract.planning``).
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
