"""The world of a scenario: the terrain surface and the no-fly zones, with vectorised queries.

Obstacles are indexed 0 = the terrain (the solid below the bilinear surface), then the zones
in scenario order. Frame: world ENU, metres.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .heightfield import Heightfield, surface_from_spec
from .nearest import TerrainSearch
from .spec import TerrainSpec, WorldBox, Zone
from .zones import Cylinder, Dome, zone_geometry

__all__ = ["Nearest", "World", "build_world"]


@dataclass(frozen=True)
class Nearest:
    """Nearest boundary points of K obstacles to P query points."""

    point: np.ndarray  # (K, P, 3) m, nearest point of each obstacle's boundary
    distance: np.ndarray  # (K, P) m, signed: negative inside the obstacle (terrain: below it)
    normal: np.ndarray  # (K, P, 3) unit, out of the obstacle at the query point


@dataclass(frozen=True)
class World:
    """The terrain surface and the zones' solids of one scenario."""

    box: WorldBox
    clearance: float  # m, the lowest allowed height above the surface
    surface: Heightfield
    zones: tuple[Dome | Cylinder, ...]

    @property
    def n_obstacles(self) -> int:
        return 1 + len(self.zones)

    @functools.cached_property
    def _search(self) -> TerrainSearch:
        return TerrainSearch(self.surface)

    def surface_height(self, xy: ArrayLike) -> np.ndarray:
        """(..., 2) m -> (...,) m, bilinear interpolation of the grid (clamped to it)."""
        return self.surface.height(xy)

    def height_above_surface(self, points: ArrayLike) -> np.ndarray:
        """(..., 3) m -> (...,) m, z minus the surface height below the point."""
        p = np.asarray(points, dtype=float)
        return p[..., 2] - self.surface.height(p[..., :2])

    def zone_signed_distance(self, points: ArrayLike) -> np.ndarray:
        """(..., 3) m -> (Z, ...) m, distance to each zone's boundary, negative inside."""
        p = np.asarray(points, dtype=float)
        if not self.zones:
            return np.zeros((0, *p.shape[:-1]))
        return np.stack([z.signed_distance(p) for z in self.zones])

    def terrain_nearest(self, points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, 3) -> nearest surface point (P, 3), signed distance (P,), outward normal (P, 3)."""
        q = np.asarray(points, dtype=float).reshape(-1, 3)
        point, dist = self._search.nearest(q)
        below = self.height_above_surface(q) < 0.0
        sign = np.where(below, -1.0, 1.0)
        diff = (q - point) * sign[:, None]
        norm = np.linalg.norm(diff, axis=-1)
        # On the surface itself the direction is the surface normal (never NaN).
        up = self.surface.normal(q[:, :2])
        safe = norm > 1e-9
        normal = np.where(safe[:, None], diff / np.where(safe, norm, 1.0)[:, None], up)
        return point, sign * dist, normal

    def nearest(self, points: ArrayLike) -> Nearest:
        """(P, 3) m -> the nearest point of every obstacle (K = 1 + Z), see ``Nearest``."""
        q = np.asarray(points, dtype=float).reshape(-1, 3)
        tp, td, tn = self.terrain_nearest(q)
        pts, dists, normals = [tp], [td], [tn]
        for zone in self.zones:
            zp, zd, zn = zone.nearest(q)
            pts.append(zp)
            dists.append(zd)
            normals.append(zn)
        return Nearest(point=np.stack(pts), distance=np.stack(dists), normal=np.stack(normals))

    def save_npz_arrays(self) -> dict[str, np.ndarray]:
        """What ``terrain.npz`` holds: x (nx,), y (ny,), z (ny, nx), metres."""
        return {"x": self.surface.x, "y": self.surface.y, "z": self.surface.z}


def build_world(
    box: WorldBox,
    spec: TerrainSpec,
    zones: tuple[Zone, ...],
    rng: np.random.Generator,
    *,
    heights: np.ndarray | None = None,
) -> World:
    """The surface of ``spec`` over ``box`` (seeded by ``rng``) and the zones' solids.

    heights: for ``spec.kind == "file"``, the loaded 2-D array (rows along y) spanning the box.
    A radar dome's base is the surface height at its centre.
    """
    surface = surface_from_spec(box, spec, rng, heights=heights)
    solids = tuple(
        zone_geometry(z, float(surface.height(np.asarray(z.center, dtype=float)))) for z in zones
    )
    return World(box=box, clearance=float(spec.clearance), surface=surface, zones=solids)
