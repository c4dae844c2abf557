"""The scenario's terrain surface as the path figures and the follow camera read it."""

from __future__ import annotations

from typing import Any

from terrain.scenario_world import world_of

from .series import field_of

__all__ = ["surface_of"]


def surface_of(scenario: Any):
    """The terrain surface grid of the scenario's world (``.x .y .z``), or None."""
    world = None if scenario is None else world_of(scenario)
    return None if world is None else field_of(world, "surface")
