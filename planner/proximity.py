"""The obstacles' gaps and normals at the UAVs, with as few nearest-point queries as possible.

The terrain's nearest-point query (``world.nearest``) is the planner's hot spot. A gap (the
distance to an obstacle, less the clearance for the terrain) is 1-Lipschitz in the position:
after a UAV moved by |dp| since its last query, its gap to every obstacle is at least the
queried gap - |dp|. While that lower bound stays at or above the repulsion's range d_safe, the
obstacle exerts no force, the UAV is outside its influence and its braking envelope is slack,
so nothing of the step depends on the exact value: the UAV is not queried again. A step queries
(once, all of them at once) only the UAVs whose bound fell below d_safe. Far from every
obstacle (the simple scenario) that is almost never; near the terrain it is every step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Nearby(NamedTuple):
    """The obstacles at the UAVs for one step (K = 1 + Z obstacles, terrain first)."""

    gaps: np.ndarray  # (K, U) m, to each obstacle (the terrain's less the clearance)
    normals: np.ndarray  # (K, U, 3) outward unit normals at the nearest points
    fresh: np.ndarray  # (U,) bool, queried now (else each gap is a lower bound >= reach)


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
        self.at = np.zeros((n_uav, 3))  # m, where each UAV was last queried
        self.queries = 0  # number of world.nearest calls
        self.points = 0  # number of points queried in all

    def update(self, p: np.ndarray) -> Nearby:
        """Gaps (K, U) m and normals (K, U, 3) at positions p (U, 3), and which UAVs were
        queried now (U,) bool. For the others the gap returned is its lower bound (>= reach)."""
        moved = np.sqrt(np.sum((p - self.at) ** 2, axis=1))
        gaps = self.gap - moved
        due = np.any(gaps < self.reach, axis=0)
        if due.any():
            idx = np.flatnonzero(due)
            near = self.world.nearest(p[idx])
            fresh = np.array(near.distance, dtype=float)
            fresh[0] -= self.clearance
            self.gap[:, idx] = fresh
            self.normal[:, idx] = near.normal
            self.at[idx] = p[idx]
            gaps[:, idx] = fresh
            self.queries += 1
            self.points += idx.size
        return Nearby(gaps, self.normal, due)
