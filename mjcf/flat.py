"""A flat ground for scenes that need no terrain model: the PD demo, physics tests.

``flat_world(scenario)`` is a plain flat world (``FlatWorld``: ``.surface.x, .y, .z`` like
``terrain.world.World``) to pass to ``mjcf.scene.build_model`` and ``flight.loop.fly``, which
then run without ``terrain.world``.
Zones are not modelled (they are only drawn by the scene).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FlatSurface", "FlatWorld", "flat_surface", "flat_world"]


@dataclass(frozen=True, eq=False)
class FlatSurface:
    """Heights on a grid, rows along y (the layout of ``terrain``'s surface)."""

    x: np.ndarray  # (nx,) m, east
    y: np.ndarray  # (ny,) m, north
    z: np.ndarray  # (ny, nx) m, up


@dataclass(frozen=True, eq=False)
class FlatWorld:
    surface: FlatSurface


def flat_surface(box, resolution: float, height: float = 0.0) -> FlatSurface:
    """The world box's ground at ``height`` m, sampled every ``resolution`` m (at least 2 x 2)."""
    nx = max(2, round((box.x[1] - box.x[0]) / resolution) + 1)
    ny = max(2, round((box.y[1] - box.y[0]) / resolution) + 1)
    x = np.linspace(box.x[0], box.x[1], nx)
    y = np.linspace(box.y[0], box.y[1], ny)
    return FlatSurface(x=x, y=y, z=np.full((ny, nx), float(height)))


def flat_world(scenario, surface: FlatSurface | None = None) -> FlatWorld:
    """The world of ``surface`` (default: the scenario's box flat at terrain.base)."""
    if surface is None:
        surface = flat_surface(scenario.world, scenario.terrain.resolution, scenario.terrain.base)
    return FlatWorld(surface=surface)
