"""The obstacles' gaps and normals at the UAVs, with as few nearest-point queries as possible.

The terrain's nearest-point query (``world.terrain_nearest``) is the planner's hot spot. A gap
(the distance to an obstacle, less the clearance for the terrain) is 1-Lipschitz in the
position: after a UAV moved by |dp| since its last query of an obstacle, its gap to that
obstacle is at least the queried gap - |dp|. While that lower bound stays at or above the
repulsion's range d_safe, the obstacle exerts no force, the UAV is outside its influence and
its braking envelope is slack, so nothing of the step depends on the exact value: the UAV is
not queried again. Each obstacle keeps its own bound, so a step queries the terrain (once, for
all such UAVs at once) only for the UAVs whose terrain bound fell below d_safe, and each zone
(a closed form) only for those near it: a UAV passing a radar dome does not query the terrain.
Far from every obstacle (the simple scenario) that is almost never; near the terrain it is
every step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Nearby(NamedTuple):
    """The obstacles at the UAVs for one step (K = 1 + Z obstacles, terrain first)."""

    gaps: np.ndarray  # (K, U) m, to each obstacle (the terrain's less the clearance)
    normals: np.ndarray  # (K, U, 3) outward unit normals at the nearest points
    fresh: np.ndarray  # (K, U) bool, queried now (else the gap is a lower bound >= reach)


class Proximity:
    """Cached nearest-point answers for U UAVs and K = 1 + Z obstacles (terrain first).

    The one stateful helper of the loop: it owns the cache arrays, nothing else.
    """

    def __init__(self, world, clearance: float, n_uav: int, n_obstacles: int, reach: float):
        self.world = world
        self.clearance = clearance
        self.reach = reach  # m, re-query below this lower bound of the gap (d_safe)
        self.gap = np.full((n_obstacles, n_uav), -np.inf)  # m, at the last query
        self.normal = np.zeros((n_obstacles, n_uav, 3))  # outward unit normals there
        self.at = np.zeros((n_obstacles, n_uav, 3))  # m, where each UAV last queried each
        self.queries = 0  # number of terrain nearest-point queries (world.terrain_nearest)
        self.zone_queries = 0  # number of steps that queried a zone (closed forms)
        self.points = 0  # number of points queried of the terrain in all

    def update(self, p: np.ndarray) -> Nearby:
        """Gaps (K, U) m and normals (K, U, 3) at positions p (U, 3), and which were queried
        now (K, U) bool. Where not queried, the gap returned is its lower bound (>= reach)."""
        moved = np.sqrt(np.sum((p - self.at) ** 2, axis=2))
        gaps = self.gap - moved
        due = gaps < self.reach
        if due[0].any():
            idx = np.flatnonzero(due[0])
            _, distance, normal = self.world.terrain_nearest(p[idx])
            self._store(0, idx, p, gaps, distance - self.clearance, normal)
            self.queries += 1
            self.points += idx.size
        if due[1:].any():
            self.zone_queries += 1
            for z, zone in enumerate(self.world.zones, start=1):
                if due[z].any():
                    idx = np.flatnonzero(due[z])
                    _, distance, normal = zone.nearest(p[idx])
                    self._store(z, idx, p, gaps, distance, normal)
        return Nearby(gaps, self.normal, due)

    def _store(self, k: int, idx: np.ndarray, p, gaps, distance, normal) -> None:
        """Obstacle k's answers (distance (n,) m, normal (n, 3)) for the UAVs idx."""
        self.gap[k, idx] = distance
        self.normal[k, idx] = normal
        self.at[k, idx] = p[idx]
        gaps[k, idx] = distance
