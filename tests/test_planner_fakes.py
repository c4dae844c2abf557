"""A stand-in for ``terrain.world`` while it is being written (no tests in this module).

``install()`` registers a ``terrain.world`` module with ``build_world`` only when the real one
cannot be imported, so ``load_scenario`` and ``scenario.world_model`` work for the planner's
tests. The terrain's nearest point is approximated to first order (the tangent plane under
the point); the zones use the exact ``terrain.zones`` geometry.
"""

from __future__ import annotations

import sys
import types
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Nearest:
    point: np.ndarray  # (K, P, 3)
    distance: np.ndarray  # (K, P)
    normal: np.ndarray  # (K, P, 3)


class FakeWorld:
    def __init__(self, box, spec, zones, rng, heights=None):
        from terrain.heightfield import surface_from_spec
        from terrain.zones import zone_geometry

        self.box = box
        self.clearance = spec.clearance
        self.surface = surface_from_spec(box, spec, rng, heights=heights)
        self.zones = tuple(
            zone_geometry(z, float(self.surface.height(np.array(z.center)))) for z in zones
        )

    def surface_height(self, xy):
        return self.surface.height(xy)

    def height_above_surface(self, points):
        points = np.asarray(points, float)
        return points[..., 2] - self.surface.height(points[..., :2])

    def zone_signed_distance(self, points):
        points = np.asarray(points, float)
        if not self.zones:
            return np.zeros((0, *points.shape[:-1]))
        return np.stack([z.signed_distance(points) for z in self.zones])

    def nearest(self, points):
        points = np.asarray(points, float)
        n = self.surface.normal(points[:, :2])
        dz = self.height_above_surface(points)
        dist = dz * n[:, 2]
        pt = points - dist[:, None] * n
        pts, ds, ns = [pt], [dist], [n]
        for z in self.zones:
            p, d, nn = z.nearest(points)
            pts.append(p)
            ds.append(d)
            ns.append(nn)
        return Nearest(np.stack(pts), np.stack(ds), np.stack(ns))


def _build_world(box, spec, zones, rng, *, heights=None):
    return FakeWorld(box, spec, zones, rng, heights)


def install() -> bool:
    """Register the stand-in if ``terrain.world`` is missing. True if it was installed."""
    try:
        import terrain.world
    except ImportError:
        mod = types.ModuleType("terrain.world")
        mod.build_world = _build_world
        mod.World = FakeWorld
        sys.modules["terrain.world"] = mod
        import terrain

        terrain.world = mod
        return True
    return False
