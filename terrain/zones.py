"""Geometry of the no-fly zones: exact nearest boundary points and signed distances.

A radar zone is a ``Dome`` (the upper half of a ball, closed by the flat disc at its base); a
weather zone is a ``Cylinder`` (vertical, with flat caps). Both are convex solids, so every
query has one closed form per region of space. Frame: world ENU, metres.

Each ``nearest(points)`` takes points (..., 3) and returns ``(point, distance, normal)``:
the nearest point of the boundary (..., 3), the signed distance to it (...,), negative inside,
and the unit gradient of the signed distance (..., 3), which points out of the solid. Where
the nearest boundary point is not unique (a point on the axis, at the centre, or equidistant
from two faces inside), a fixed choice is made, stated in each class; never NaN.
``signed_distance(points)`` is the distance alone, the same arithmetic without the point and
the normal (cheaper, for many points). ``Dome.radial`` is the distance to the dome's whole
sphere and the radial direction, continuous everywhere (to push points out of a dome).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from contract.world import Zone

__all__ = ["Cylinder", "Dome", "zone_geometry"]

ON_BOUNDARY = 1e-9  # relative to the radius: closer than this, the normal is the face's own


def _points(points: ArrayLike) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (..., 3), got {p.shape}")
    return p


def _normal(q, point, distance, scale, face) -> np.ndarray:
    """(q - point) / distance: the gradient of the signed distance on either side of the
    boundary. Where |distance| < ON_BOUNDARY * scale, ``face()`` gives (..., 3) instead."""
    tiny = np.abs(distance) < ON_BOUNDARY * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        normal = (q - point) / distance[..., None]
    if np.any(tiny):
        normal = np.where(tiny[..., None], face(), normal)
    return normal


@dataclass(frozen=True)
class Dome:
    """Upper half ball: ``|p - center| <= radius`` and ``z >= center z``.

    Its boundary is the hemisphere plus the base disc. Fixed choices: at the exact centre, and
    inside where the disc and the hemisphere are equally near, the disc (normal straight down).
    """

    center: tuple[float, float, float]  # m, centre of the base disc (x, y, terrain height there)
    radius: float  # m

    def _regions(self, q: np.ndarray):
        """The offsets from the centre (wx, wy, h), the distances to the axis (rho) and to the
        centre (dist), and where the hemisphere (sphere) or the rim circle (rim) is nearest."""
        cx, cy, cz = self.center
        r = float(self.radius)
        wx, wy, h = q[..., 0] - cx, q[..., 1] - cy, q[..., 2] - cz
        rho2 = wx * wx + wy * wy
        rho, dist = np.sqrt(rho2), np.sqrt(rho2 + h * h)
        up = h >= 0.0
        on_disc = up & (h <= r - dist)  # inside, the disc the nearer face (or the centre)
        sphere = up & ~on_disc  # above the base plane, outside or nearer the hemisphere
        rim = ~up & (rho > r)  # below the base plane and beyond it: the rim circle
        # Otherwise (below, within the radius): the disc straight above.
        return wx, wy, h, rho, dist, sphere, rim

    def nearest(self, points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest boundary point (..., 3), signed distance (...,) m, outward normal (..., 3)."""
        q = _points(points)
        cx, cy, cz = self.center
        r = float(self.radius)
        wx, wy, h, rho, dist, sphere, rim = self._regions(q)
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.where(sphere, r / dist, np.where(rim, r / rho, 1.0))  # horizontal scale
        point = np.stack([cx + k * wx, cy + k * wy, cz + np.where(sphere, k * h, 0.0)], axis=-1)
        distance = _dome_distance(r, h, rho, dist, sphere, rim)

        def face() -> np.ndarray:  # on the boundary: the hemisphere's radial or the disc's down
            with np.errstate(divide="ignore", invalid="ignore"):
                radial = np.stack([wx, wy, h], axis=-1) / dist[..., None]
            return np.where(sphere[..., None], radial, np.array([0.0, 0.0, -1.0]))

        return point, distance, _normal(q, point, distance, r, face)

    def signed_distance(self, points: ArrayLike) -> np.ndarray:
        """(..., 3) -> (...,) m, negative inside: ``nearest``'s distance alone."""
        _, _, h, rho, dist, sphere, rim = self._regions(_points(points))
        return _dome_distance(float(self.radius), h, rho, dist, sphere, rim)

    def radial(self, points: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The signed distance to the dome's whole sphere, |p - centre| - radius (...,) m, and
        the unit direction from the centre (..., 3) (straight up at the centre itself).

        Above the base plane, where the hemisphere is the nearer face, they are the dome's
        signed distance and outward normal; unlike those they are continuous everywhere, so a
        point pushed along them leaves the dome smoothly (below its base too).
        """
        q = _points(points)
        r = float(self.radius)
        wx, wy, h, _, dist, _, _ = self._regions(q)
        offset = np.stack([wx, wy, h], axis=-1)
        away = dist > ON_BOUNDARY * r
        up = np.array([0.0, 0.0, 1.0])
        unit = np.where(away[..., None], offset / np.where(away, dist, 1.0)[..., None], up)
        return dist - r, unit


def _dome_distance(r, h, rho, dist, sphere, rim) -> np.ndarray:
    """The dome's signed distance from its regions (``Dome._regions``): to the hemisphere, to
    the rim circle, or (elsewhere) to the disc, -h."""
    return np.where(sphere, dist - r, np.where(rim, np.sqrt((rho - r) ** 2 + h * h), -h))


@dataclass(frozen=True)
class Cylinder:
    """Vertical solid cylinder: horizontal distance to the axis <= radius, z in [z0, z1].

    Fixed choices where faces tie inside: the side wall before the caps, the top cap before the
    bottom one; on the axis the side wall's point lies east of it.
    """

    center: tuple[float, float]  # m, (x, y) of the axis
    radius: float  # m
    z: tuple[float, float]  # m, bottom and top

    def _gaps(self, q: np.ndarray):
        """The offsets from the axis (wx, wy) and from the mid-height (t), the distance to the
        axis (rho), the gaps beyond the side wall (dr) and beyond the nearer cap (dz)."""
        cx, cy = self.center
        r = float(self.radius)
        mid, half = 0.5 * (self.z[0] + self.z[1]), 0.5 * (self.z[1] - self.z[0])
        wx, wy, t = q[..., 0] - cx, q[..., 1] - cy, q[..., 2] - mid
        rho = np.sqrt(wx * wx + wy * wy)
        dr = rho - r  # > 0 outside the side wall
        dz = np.abs(t) - half  # > 0 beyond the nearer cap (the top one when equally near)
        return wx, wy, t, rho, dr, dz

    def nearest(self, points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest boundary point (..., 3), signed distance (...,) m, outward normal (..., 3)."""
        q = _points(points)
        cx, cy = self.center
        r = float(self.radius)
        mid, half = 0.5 * (self.z[0] + self.z[1]), 0.5 * (self.z[1] - self.z[0])
        wx, wy, t, rho, dr, dz = self._gaps(q)
        inside = (dr <= 0.0) & (dz <= 0.0)
        side = np.where(inside, dr >= dz, dz <= 0.0)  # outside: dr > 0 then
        cap = np.where(inside, dr < dz, dr <= 0.0)  # outside: dz > 0 then
        # Otherwise (outside, dr > 0 and dz > 0): the rim circle of the nearer cap.
        with np.errstate(divide="ignore", invalid="ignore"):  # rho = 0: replaced just below
            k = np.where(cap, 1.0, r / rho)  # horizontal scale
            px, py = cx + k * wx, cy + k * wy
        axis = ~cap & (rho == 0.0)  # on the axis, inside, the wall nearest: the point east
        if np.any(axis):
            px, py = np.where(axis, cx + r, px), np.where(axis, cy, py)
        pz = np.where(side, q[..., 2], mid + np.copysign(half, t))
        point = np.stack([px, py, pz], axis=-1)
        distance = _solid_distance(dr, dz)

        def face() -> np.ndarray:  # on the boundary: the wall's radial or the cap's up/down
            with np.errstate(divide="ignore", invalid="ignore"):
                ex, ey = np.where(rho > 0, wx / rho, 1.0), np.where(rho > 0, wy / rho, 0.0)
            wall = np.stack([ex, ey, np.zeros_like(ex)], axis=-1)
            up = np.stack([np.zeros_like(t), np.zeros_like(t), np.copysign(1.0, t)], axis=-1)
            return np.where(side[..., None], wall, up)

        return point, distance, _normal(q, point, distance, r, face)

    def signed_distance(self, points: ArrayLike) -> np.ndarray:
        """(..., 3) -> (...,) m, negative inside: ``nearest``'s distance alone."""
        _, _, _, _, dr, dz = self._gaps(_points(points))
        return _solid_distance(dr, dz)


def _solid_distance(dr: np.ndarray, dz: np.ndarray) -> np.ndarray:
    """The cylinder's signed distance from its gaps beyond the wall (dr) and the cap (dz)."""
    inside = (dr <= 0.0) & (dz <= 0.0)
    return np.where(
        inside, np.maximum(dr, dz), np.sqrt(np.maximum(dr, 0.0) ** 2 + np.maximum(dz, 0.0) ** 2)
    )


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


def solid_table(solids) -> np.ndarray:
    """(Z, 6) the solids (``Dome``, ``Cylinder``, in scenario order) as the compiled planner
    reads them: a row [0, cx, cy, cz, radius, 0] per dome, [1, cx, cy, z0, radius, z1] per
    cylinder (``planner.kernel_geometry``)."""
    rows = []
    for z in solids:
        if isinstance(z, Dome):
            rows.append([0.0, *z.center, z.radius, 0.0])
        else:
            rows.append([1.0, *z.center, z.z[0], z.radius, z.z[1]])
    return np.array(rows, float).reshape(-1, 6)
