"""The world a scenario flies over, built from its keys.

``build_scenario_world(scenario)`` builds a fresh ``terrain.world.World`` of a
``contract.scenario.Scenario`` at each call (seeded by the scenario's own ``seed``, the DEM
read for kind = "file"); the caller keeps it and hands it to whatever needs it (the planner
takes it explicitly: ``planner.api.plan(scenario, world)``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from contract.errors import ScenarioError

from .raster import is_raster, raster_heights, raster_origin
from .relief import check_relief
from .world import World, build_world

__all__ = ["build_scenario_world", "geo_origin", "load_dem"]


def build_scenario_world(scenario: Any) -> World:
    """The scenario's ``World``, built afresh (no cache: the caller keeps it)."""
    heights = load_dem(scenario) if scenario.terrain.kind == "file" else None
    return build_world(
        scenario.world, scenario.terrain, scenario.zones, scenario.rng("terrain"), heights=heights
    )


def geo_origin(scenario: Any):
    """The ``contract.world.GeoOrigin`` of the scenario's ENU frame: ``[world] origin`` when
    given (its datum, when it names none, the raster's), else for a raster terrain the
    south-west corner of its window (``terrain.raster``), else None (not geo-referenced)."""
    t = scenario.terrain
    raster = t.kind == "file" and t.path and is_raster(t.path)
    origin = scenario.world.origin
    if origin is None:
        return raster_origin(scenario.resolve(t.path), t.window) if raster else None
    if origin.datum is None and raster:  # the raster's own datum, when it names one
        datum = raster_origin(scenario.resolve(t.path), t.window).datum
        return dataclasses.replace(origin, datum=datum)
    return origin


def load_dem(scenario: Any) -> np.ndarray:
    """The DEM of kind = "file", checked. A ``.npy``: a 2-D array of at least 2 x 2 heights
    spanning the box, each finite and within the Earth's relief (``terrain.relief``). Any other file: a raster (``terrain.raster``), read in the frame
    of ``geo_origin(scenario)`` and sampled on the scenario's grid."""
    path = scenario.resolve(scenario.terrain.path or "")
    key = "[terrain] path"
    if is_raster(path):
        origin = geo_origin(scenario)
        return raster_heights(path, scenario.world, scenario.terrain, origin)
    if scenario.terrain.window is not None:
        raise ScenarioError(
            "window is only read for a raster, not a .npy array", key="[terrain] window"
        )
    try:
        heights = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise ScenarioError(f"no such file {str(path)!r}", key=key) from None
    except (OSError, ValueError) as err:
        raise ScenarioError(f"{str(path)!r} is not a .npy array ({err})", key=key) from None
    if not isinstance(heights, np.ndarray) or heights.ndim != 2 or min(heights.shape) < 2:
        raise ScenarioError(
            f"{str(path)!r} must hold a 2-D array of at least 2 x 2 heights", key=key
        )
    if not np.issubdtype(heights.dtype, np.number) or np.iscomplexobj(heights):
        raise ScenarioError(f"{str(path)!r} must hold real numbers", key=key)
    return check_relief(heights, repr(str(path)), key)
