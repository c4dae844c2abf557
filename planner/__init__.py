"""The paper's planner (PAPER.md sections 1-2): pure NumPy/SciPy, never MuJoCo.

``plan(scenario) -> Plan`` (``planner.api``). Imports are lazy so that the scenario loader,
which reads ``contract.planning``, does not pull in SciPy's graph routines.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["Plan", "PlanningError", "plan"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        return getattr(importlib.import_module("planner.api"), name)
    raise AttributeError(f"module 'planner' has no attribute {name!r}")
