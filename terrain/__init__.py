"""terrain: the surface under the planning box and the no-fly zones, as pure numerics.

``build_world`` turns a scenario's ``[world]``, ``[terrain]`` and ``[[zones]]`` into a ``World``:
the bilinear ``Heightfield`` and the zones' solids, with vectorised height, clearance,
signed-distance and nearest-point queries (``World.nearest`` -> ``Nearest``).
``build_scenario_world(scenario)`` builds a scenario's world (afresh at each call: the caller
keeps it and hands it on, e.g. to ``planner.api.plan(scenario, world)``). ``hfield_arrays``,
``to_trimesh`` and ``export_mesh`` export it. numpy, scipy and trimesh only; never MuJoCo.

The names are imported lazily, so that ``import contract.world`` (the scenario loader's) stays
cheap: trimesh alone takes about half a second to import.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "build_scenario_world": "terrain.scenario_world",
    "build_world": "terrain.world",
    "World": "terrain.world",
    "Nearest": "terrain.world",
    "Heightfield": "terrain.heightfield",
    "Dome": "terrain.zones",
    "Cylinder": "terrain.zones",
    "HFieldArrays": "terrain.export",
    "hfield_arrays": "terrain.export",
    "to_trimesh": "terrain.export",
    "export_mesh": "terrain.export",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'terrain' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
