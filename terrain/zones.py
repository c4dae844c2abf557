"""Geometry of the no-fly zones: exact nearest boundary points and signed distances.

A radar zone is a ``Dome`` (the upper half of a ball, closed by the flat disc at its base); a
weather zone is a ``Cylinder`` (vertical, with flat caps). Both are convex solids, so every
query has one closed form per region of space. Frame: world ENU, metres.

Each ``nearest(points)`` takes points (..., 3) and returns ``(point, distance, normal)``:
the nearest point of the boundary (..., 3), the signed distance to it (...,), negative inside,
and the unit gradient of the signed distance (..., 3), which points out of the solid. Where
the nearest boundary point is not unique (a point on the axis, at the centre, or equidistant
from two faces inside), a fixed choice is made, stated in each class; never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .spec import Zone

__all__ = ["Cylinder", "Dome", "zone_geometry"]

# Horizontal direction used where the horizontal offset from the axis is zero.
_EAST = np.array([1.0, 0.0])


def _points(points: ArrayLike) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (..., 3), got {p.shape}")
    return p


def _radial(wx: np.ndarray, wy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Horizontal distance from the axis and the unit horizontal direction away from it
    (east where the distance is zero)."""
    rho = np.hypot(wx, wy)
    safe = np.where(rho > 0.0, rho, 1.0)
    ex = np.where(rho > 0.0, wx / safe, _EAST[0])
    ey = np.where(rho > 0.0, wy / safe, _EAST[1])
    return rho, ex, ey


@dataclass(frozen=True)
class Dome:
    """Upper half ball: ``|p - center| <= radius`` and ``z >= center z``.

    Its boundary is the hemisphere plus the base disc. Fixed choices: at the exact centre, and
    inside where the disc and the hemisphere are equally near, the disc (normal straight down).
    """

    center: tuple[float, float, float]  # m, centre of the base disc (x, y, terrain height there)
    radius: float  # m

    def nearest(self, points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest boundary point (..., 3), signed distance (...,) m, outward normal (..., 3)."""
        q = _points(points)
        c = np.asarray(self.center, dtype=float)
        r = float(self.radius)
        w = q - c
        h = w[..., 2]
        rho, ex, ey = _radial(w[..., 0], w[..., 1])
        dist = np.sqrt(rho * rho + h * h)
        # Unit direction from the centre (up where the query is the centre itself).
        safe = np.where(dist > 0.0, dist, 1.0)
        sx = np.where(dist > 0.0, w[..., 0] / safe, 0.0)
        sy = np.where(dist > 0.0, w[..., 1] / safe, 0.0)
        sz = np.where(dist > 0.0, h / safe, 1.0)
        up = h >= 0.0
        # Above the base plane: the sphere (outside) or the nearer of sphere and disc (inside).
        on_disc = up & (dist <= r) & (h <= r - dist)
        on_sphere = up & ~on_disc
        # Below the base plane: the disc straight above, or the rim.
        under_disc = ~up & (rho <= r)
        to_rim = ~up & (rho > r)

        px = np.select([on_sphere, to_rim], [c[0] + r * sx, c[0] + r * ex], q[..., 0])
        py = np.select([on_sphere, to_rim], [c[1] + r * sy, c[1] + r * ey], q[..., 1])
        pz = np.select([on_sphere], [c[2] + r * sz], c[2] + np.zeros_like(h))
        point = np.stack([px, py, pz], axis=-1)

        rim_d = np.hypot(rho - r, h)
        distance = np.select([on_disc, on_sphere, under_disc], [-h, dist - r, -h], rim_d)
        rim_safe = np.where(rim_d > 0.0, rim_d, 1.0)
        nx = np.select([on_disc | under_disc, on_sphere], [0.0, sx], (rho - r) * ex / rim_safe)
        ny = np.select([on_disc | under_disc, on_sphere], [0.0, sy], (rho - r) * ey / rim_safe)
        nz = np.select([on_disc | under_disc, on_sphere], [-1.0, sz], h / rim_safe)
        return point, distance, np.stack([nx, ny, nz], axis=-1)

    def signed_distance(self, points: ArrayLike) -> np.ndarray:
        """(..., 3) -> (...,) m, negative inside."""
        return self.nearest(points)[1]


@dataclass(frozen=True)
class Cylinder:
    """Vertical solid cylinder: horizontal distance to the axis <= radius, z in [z0, z1].

    Fixed choices where faces tie inside: the side wall before the caps, the top cap before the
    bottom one; on the axis the side wall's point lies east of it.
    """

    center: tuple[float, float]  # m, (x, y) of the axis
    radius: float  # m
    z: tuple[float, float]  # m, bottom and top

    def nearest(self, points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest boundary point (..., 3), signed distance (...,) m, outward normal (..., 3)."""
        q = _points(points)
        r = float(self.radius)
        z0, z1 = float(self.z[0]), float(self.z[1])
        wx, wy, qz = q[..., 0] - self.center[0], q[..., 1] - self.center[1], q[..., 2]
        rho, ex, ey = _radial(wx, wy)
        dr = rho - r  # > 0 outside the side wall
        top = qz - z1 >= z0 - qz  # the top cap is the nearer (or equally near) cap
        cap_z = np.where(top, z1, z0)
        dz = np.where(top, qz - z1, z0 - qz)  # > 0 beyond the nearer cap
        cap_n = np.where(top, 1.0, -1.0)

        inside = (dr <= 0.0) & (dz <= 0.0)
        side = np.where(inside, dr >= dz, (dr > 0.0) & (dz <= 0.0))
        cap = np.where(inside, dr < dz, (dr <= 0.0) & (dz > 0.0))
        # Otherwise (dr > 0 and dz > 0): the rim circle of the nearer cap.

        wall_x, wall_y = self.center[0] + r * ex, self.center[1] + r * ey
        px = np.where(cap, q[..., 0], wall_x)
        py = np.where(cap, q[..., 1], wall_y)
        pz = np.where(side, qz, cap_z)
        point = np.stack([px, py, pz], axis=-1)

        rim_d = np.hypot(dr, dz)
        distance = np.select([side, cap], [dr, dz], rim_d)
        rim_safe = np.where(rim_d > 0.0, rim_d, 1.0)
        nx = np.select([side, cap], [ex, 0.0], dr * ex / rim_safe)
        ny = np.select([side, cap], [ey, 0.0], dr * ey / rim_safe)
        nz = np.select([side, cap], [0.0, cap_n], dz * cap_n / rim_safe)
        return point, distance, np.stack([nx, ny, nz], axis=-1)

    def signed_distance(self, points: ArrayLike) -> np.ndarray:
        """(..., 3) -> (...,) m, negative inside."""
        return self.nearest(points)[1]


def zone_geometry(zone: Zone, base_height: float) -> Dome | Cylinder:
    """The solid of a scenario zone; ``base_height`` (m) is the terrain height at its centre
    (read by radar domes only)."""
    if zone.kind == "radar":
        return Dome(
            (float(zone.center[0]), float(zone.center[1]), float(base_height)), float(zone.radius)
        )
    if zone.kind == "weather":
        if zone.z is None:
            raise ValueError("a weather zone needs z = (bottom, top)")
        return Cylinder(
            (float(zone.center[0]), float(zone.center[1])),
            float(zone.radius),
            (float(zone.z[0]), float(zone.z[1])),
        )
    raise ValueError(f"unknown zone kind {zone.kind!r} (allowed: radar, weather)")
