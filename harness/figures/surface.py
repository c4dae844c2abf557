"""The terrain surface of a run's world as the path figures and the follow camera read it."""

from __future__ import annotations

from typing import Any

from .series import field_of

__all__ = ["surface_of"]


def surface_of(setup: Any):
    """The terrain surface grid (``.x .y .z``) of the setup's world (``contract.setup.Setup``:
    the scenario with its ``terrain.world.World``), or None without one."""
    return field_of(field_of(setup, "world"), "surface")
