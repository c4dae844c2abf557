"""The world a scenario flies over: built once from its keys, cached on the scenario.

``world_of(scenario)`` builds the ``terrain.world.World`` of a ``contract.scenario.Scenario``
(seeded by the scenario's own ``seed``, the DEM read for kind = "file") the first time it is
asked for, and keeps it on the scenario instance, so every stage that asks gets the same one.
``with_world(scenario, world)`` is a copy that flies over a world already built: a campaign run
keeps its base scenario's seeded terrain while its own seed (and so its disturbances) differ.

The cache lives in the instance's ``__dict__`` under ``WORLD_SLOT`` (the frozen dataclass only
forbids setting fields); it is derived data, not a field: ``dataclasses.replace`` drops it, so a
copy with another seed or terrain builds its own.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from contract.errors import ScenarioError

from .world import World, build_world

__all__ = ["WORLD_SLOT", "load_dem", "with_world", "world_of"]

WORLD_SLOT = "world_model"


def world_of(scenario: Any) -> World:
    """The scenario's ``World``, built on the first call and cached on ``scenario``."""
    cache = vars(scenario)
    world = cache.get(WORLD_SLOT)
    if world is None:
        heights = load_dem(scenario) if scenario.terrain.kind == "file" else None
        world = build_world(
            scenario.world,
            scenario.terrain,
            scenario.zones,
            scenario.rng("terrain"),
            heights=heights,
        )
        cache[WORLD_SLOT] = world
    return world


def with_world(scenario: Any, world: Any) -> Any:
    """A copy of ``scenario`` that flies over ``world`` instead of building its own."""
    out = dataclasses.replace(scenario)
    vars(out)[WORLD_SLOT] = world
    return out


def load_dem(scenario: Any) -> np.ndarray:
    """The DEM of kind = "file", checked: a finite 2-D array of at least 2 x 2 heights."""
    path = scenario.resolve(scenario.terrain.path or "")
    key = "[terrain] path"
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
    if not np.issubdtype(heights.dtype, np.number) or not np.all(np.isfinite(heights)):
        raise ScenarioError(f"{str(path)!r} must hold finite numbers", key=key)
    return heights.astype(float)
