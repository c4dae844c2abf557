"""The scenario's terrain surface as the path figures and the follow camera read it."""

from __future__ import annotations

from typing import Any

import numpy as np

from terrain.scenario_world import world_of

from .series import field_of

__all__ = ["surface_height", "surface_of"]


def surface_of(scenario: Any):
    """The terrain surface grid of the scenario's world (``.x .y .z``), or None."""
    world = None if scenario is None else world_of(scenario)
    return None if world is None else field_of(world, "surface")


def surface_height(surface: Any, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear height (m) of a surface grid (``.x (nx,) .y (ny,) .z (ny, nx)``) at x, y,
    clamped to the grid outside it."""
    from scipy.interpolate import RegularGridInterpolator

    interp = RegularGridInterpolator(
        (np.asarray(surface.y, float), np.asarray(surface.x, float)),
        np.asarray(surface.z, float),
    )
    x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
    gx, gy = np.asarray(surface.x, float), np.asarray(surface.y, float)
    pts = np.stack([np.clip(y.ravel(), gy[0], gy[-1]), np.clip(x.ravel(), gx[0], gx[-1])], -1)
    return interp(pts).reshape(x.shape)  # outside the grid: the nearest edge (as terrain/)
