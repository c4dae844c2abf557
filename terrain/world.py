"""The world of a scenario: the terrain surface and the no-fly zones, with vectorised queries.

Obstacles are indexed 0 = the terrain (the solid below the bilinear surface), then the zones
in scenario order. Every query takes arrays of points, any leading shape, last axis (x, y, z)
or (x, y). Frame: world ENU, metres.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from contract.world import TerrainSpec, WorldBox, Zone

from .heightfield import Heightfield, surface_from_spec
from .nearest import TerrainSearch
from .zones import Cylinder, Dome, zone_geometry

__all__ = ["Nearest", "World", "build_world"]

_ON_SURFACE = 1e-9  # m: closer than this, the terrain normal is the surface's own normal


def _points(points: ArrayLike, width: int = 3) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.shape[-1:] != (width,):
        raise ValueError(f"points must have shape (..., {width}), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points must be finite (got NaN or inf)")
    return p


@dataclass(frozen=True)
class Nearest:
    """Nearest boundary points of K obstacles (0 = the terrain, then the zones) to P points."""

    point: np.ndarray  # (K, P, 3) m, nearest point of each obstacle's boundary
    distance: np.ndarray  # (K, P) m, signed: negative inside the obstacle (terrain: below it)
    normal: np.ndarray  # (K, P, 3) unit, grad of the signed distance: out of the obstacle


@dataclass(frozen=True)
class World:
    """The terrain surface and the zones' solids of one scenario.

    The terrain's nearest-point search (``terrain.nearest.TerrainSearch``) is built on the first
    ``nearest`` / ``terrain_nearest`` call (a fraction of a second) and kept.
    """

    box: WorldBox
    clearance: float  # m, the lowest allowed height above the surface
    surface: Heightfield  # the grid: x (nx,), y (ny,), z (ny, nx) m, what terrain.npz saves
    zones: tuple[Dome | Cylinder, ...]  # the zones' solids, in scenario order

    @property
    def n_obstacles(self) -> int:
        """K = 1 + the number of zones."""
        return 1 + len(self.zones)

    @functools.cached_property
    def _search(self) -> TerrainSearch:
        return TerrainSearch(self.surface)

    def surface_height(self, xy: ArrayLike) -> np.ndarray:
        """(..., 2) m -> (...,) m, bilinear interpolation of the grid (clamped to it)."""
        return self.surface.height(_points(xy, 2))

    def height_above_surface(self, points: ArrayLike) -> np.ndarray:
        """(..., 3) m -> (...,) m, z minus the surface height below the point."""
        p = _points(points)
        return p[..., 2] - self.surface.height(p[..., :2])

    def zone_signed_distance(self, points: ArrayLike) -> np.ndarray:
        """(..., 3) m -> (Z, ...) m, Euclidean distance to each zone's boundary, negative
        inside."""
        p = _points(points)
        if not self.zones:
            return np.zeros((0, *p.shape[:-1]))
        return np.stack([z.signed_distance(p) for z in self.zones])

    def terrain_nearest(self, points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The terrain alone. (..., 3) m -> nearest point of the bilinear surface (..., 3) m,
        signed distance (...,) m (negative below the surface), outward unit normal (..., 3).

        The normal is (q - point) / distance, the gradient of the signed distance; on the
        surface itself, the surface's upward normal.
        """
        p = _points(points)
        q = p.reshape(-1, 3)
        point, sd = self._search.nearest(q)  # signed: negative below the surface
        safe = np.abs(sd) > _ON_SURFACE
        normal = (q - point) / np.where(safe, sd, 1.0)[:, None]
        if not safe.all():
            normal[~safe] = self.surface.normal(point[~safe, :2])
        shape = p.shape[:-1]
        return point.reshape(p.shape), sd.reshape(shape), normal.reshape(p.shape)

    def nearest(self, points: ArrayLike) -> Nearest:
        """(P, 3) m (or any (..., 3)) -> the nearest boundary point of every obstacle, K = 1 + Z
        (0 = the terrain, then the zones), see ``Nearest``."""
        p = _points(points)
        results = [self.terrain_nearest(p), *(zone.nearest(p) for zone in self.zones)]
        point, distance, normal = (np.stack(parts) for parts in zip(*results, strict=True))
        return Nearest(point=point, distance=distance, normal=normal)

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
    """The surface of ``spec`` over ``box`` and the zones' solids.

    The grid: x = linspace(box.x[0], box.x[1], nx), nx = ceil(span / resolution) + 1, the same
    for y. kind "flat": z = spec.base. kind "peaks": spec.base plus the Gaussian bumps of
    ``spec.peaks``, or, when that is None, ``spec.count`` bumps drawn from ``rng``.
    kind "file": ``heights`` (the loaded 2-D array, rows along y, spanning the box), resampled
    bilinearly. A radar dome's base is the surface height at its centre.
    """
    surface = surface_from_spec(box, spec, rng, heights=heights)
    solids = tuple(
        zone_geometry(z, float(surface.height(np.asarray(z.center, dtype=float)))) for z in zones
    )
    return World(box=box, clearance=float(spec.clearance), surface=surface, zones=solids)
