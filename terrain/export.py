"""Export of the world: the arrays of a MuJoCo height field, and a triangle mesh (.glb, .stl).

MuJoCo's height field: world height = geom z + size[2] * data, data in
[0, 1], row 0 at the lowest y, columns along x; heights given through the spec are renormalised
by the compiler with their own min and max, so the data here span [0, 1] exactly and the
renormalisation changes nothing. No MuJoCo import here: ``mjcf/`` builds the model.
Frame: world ENU, metres.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from .heightfield import Heightfield
from .world import World
from .zones import Cylinder, Dome

__all__ = ["FLAT_RANGE", "HFieldArrays", "export_mesh", "hfield_arrays", "to_trimesh"]

FLAT_RANGE = 1e-3  # m, z range given to a flat surface (MuJoCo needs size[2] > 0); data all 0
_COLORS = {  # RGBA 0-255 per face
    "terrain": (120, 140, 90, 255),
    Dome: (230, 40, 25, 110),
    Cylinder: (65, 100, 255, 110),
}
_SEGMENTS = 48  # around a zone's axis
_RINGS = 12  # from a dome's rim to its top


@dataclass(frozen=True, eq=False)
class HFieldArrays:
    """A MuJoCo height field and its geom's position for one ``Heightfield``.

    World height of node (row r, column c) = pos[2] + size[2] * data[r * ncol + c], exactly
    the surface's z[r, c] up to float32 rounding of data. Unpacks as
    ``nrow, ncol, size, pos, data = hfield_arrays(surface)``.
    """

    nrow: int  # number of rows, along y (row 0 at the lowest y)
    ncol: int  # number of columns, along x
    size: np.ndarray  # (4,) m: half x extent, half y extent, z range, base depth below pos[2]
    pos: np.ndarray  # (3,) m: geom position, (centre x, centre y, lowest height)
    data: np.ndarray  # (nrow * ncol,) float32 in [0, 1], min exactly 0, max exactly 1 (or all 0)

    def __iter__(self) -> Iterator:
        return iter((self.nrow, self.ncol, self.size, self.pos, self.data))


def hfield_arrays(surface: Heightfield, *, base_depth: float = 10.0) -> HFieldArrays:
    """The height field of ``surface``; ``base_depth`` (m, > 0) is the solid box under it.

    A flat surface gets z range ``FLAT_RANGE`` (MuJoCo requires a positive range) and data 0.
    """
    if not base_depth > 0.0:
        raise ValueError(f"base_depth must be > 0, got {base_depth}")
    x, y, z = surface.x, surface.y, surface.z
    lo, hi = float(z.min()), float(z.max())
    span = hi - lo
    if span > 0.0:
        data = ((z - lo) / span).astype(np.float32)  # max: span / span == 1 exactly
    else:
        span = FLAT_RANGE
        data = np.zeros(z.shape, dtype=np.float32)
    size = np.array([(x[-1] - x[0]) / 2, (y[-1] - y[0]) / 2, span, float(base_depth)])
    pos = np.array([(x[0] + x[-1]) / 2, (y[0] + y[-1]) / 2, lo])
    return HFieldArrays(nrow=y.size, ncol=x.size, size=size, pos=pos, data=data.ravel())


def _surface_mesh(surface: Heightfield) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (ny * nx, 3) at the grid nodes, faces (2 (ny-1) (nx-1), 3): two triangles per
    cell, counter-clockwise seen from above (normals up)."""
    gx, gy = np.meshgrid(surface.x, surface.y)
    vertices = np.stack([gx.ravel(), gy.ravel(), surface.z.ravel()], axis=-1)
    ny, nx = surface.shape
    v00 = (np.arange(ny - 1)[:, None] * nx + np.arange(nx - 1)).ravel()
    v10, v01, v11 = v00 + 1, v00 + nx, v00 + nx + 1
    faces = np.concatenate([np.stack([v00, v10, v11], -1), np.stack([v00, v11, v01], -1)])
    return vertices, faces


def _fan(center: int, ring: np.ndarray, up: bool) -> np.ndarray:
    """Triangles from a centre vertex to a closed ring, normals up (else down)."""
    nxt = np.roll(ring, -1)
    c = np.full_like(ring, center)
    return np.stack([c, ring, nxt] if up else [c, nxt, ring], axis=-1)


def _band(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Quads (as triangle pairs) between two closed rings, normals outward."""
    lo_n, up_n = np.roll(lower, -1), np.roll(upper, -1)
    return np.concatenate([np.stack([lower, lo_n, up_n], -1), np.stack([lower, up_n, upper], -1)])


def _dome_mesh(dome: Dome) -> tuple[np.ndarray, np.ndarray]:
    """The hemisphere and its base disc, closed, outward normals."""
    cx, cy, cz = dome.center
    r = dome.radius
    phi = np.linspace(0.0, 2 * np.pi, _SEGMENTS, endpoint=False)
    elev = np.linspace(0.0, np.pi / 2, _RINGS + 1)[:-1]  # rim ... below the top
    rings = [
        np.stack(
            [
                cx + r * np.cos(e) * np.cos(phi),
                cy + r * np.cos(e) * np.sin(phi),
                np.full_like(phi, cz + r * np.sin(e)),
            ],
            -1,
        )
        for e in elev
    ]
    vertices = np.concatenate([*rings, [[cx, cy, cz + r], [cx, cy, cz]]])
    top, bottom = len(vertices) - 2, len(vertices) - 1
    idx = [np.arange(k * _SEGMENTS, (k + 1) * _SEGMENTS) for k in range(len(rings))]
    faces = [_band(idx[k], idx[k + 1]) for k in range(len(idx) - 1)]
    faces += [_fan(top, idx[-1], up=True), _fan(bottom, idx[0], up=False)]
    return vertices, np.concatenate(faces)


def _cylinder_mesh(cyl: Cylinder) -> tuple[np.ndarray, np.ndarray]:
    """The side wall and both caps, closed, outward normals."""
    (cx, cy), r, (z0, z1) = cyl.center, cyl.radius, cyl.z
    phi = np.linspace(0.0, 2 * np.pi, _SEGMENTS, endpoint=False)
    ring = np.stack([cx + r * np.cos(phi), cy + r * np.sin(phi)], -1)
    vertices = np.concatenate(
        [
            np.c_[ring, np.full(_SEGMENTS, z0)],
            np.c_[ring, np.full(_SEGMENTS, z1)],
            [[cx, cy, z0], [cx, cy, z1]],
        ]
    )
    lower, upper = np.arange(_SEGMENTS), np.arange(_SEGMENTS, 2 * _SEGMENTS)
    faces = np.concatenate(
        [
            _band(lower, upper),
            _fan(2 * _SEGMENTS, lower, up=False),
            _fan(2 * _SEGMENTS + 1, upper, up=True),
        ]
    )
    return vertices, faces


def to_trimesh(world: World, *, zones: bool = True) -> trimesh.Trimesh:
    """The terrain surface as a triangle mesh (two triangles per grid cell, through the grid
    nodes), plus, with ``zones``, each zone as a closed mesh; one face colour per part."""
    parts = [(*_surface_mesh(world.surface), _COLORS["terrain"])]
    if zones:
        for zone in world.zones:
            mesh = _dome_mesh(zone) if isinstance(zone, Dome) else _cylinder_mesh(zone)
            parts.append((*mesh, _COLORS[type(zone)]))
    vertices, faces, colors, offset = [], [], [], 0
    for v, f, c in parts:
        vertices.append(v)
        faces.append(f + offset)
        colors.append(np.tile(np.array(c, dtype=np.uint8), (len(f), 1)))
        offset += len(v)
    return trimesh.Trimesh(
        vertices=np.concatenate(vertices),
        faces=np.concatenate(faces),
        face_colors=np.concatenate(colors),
        process=False,
    )


_FORMATS = {".glb": "glb", ".stl": "stl"}


def export_mesh(world: World, path: str | Path) -> None:
    """Write ``to_trimesh(world)`` to ``path``: binary glTF (.glb) or binary STL (.stl), by
    suffix. The file appears under its name only once complete."""
    path = Path(path)
    kind = _FORMATS.get(path.suffix.lower())
    if kind is None:
        raise ValueError(f"unsupported mesh suffix {path.suffix!r} (allowed: .glb, .stl)")
    blob = to_trimesh(world).export(file_type=kind)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(blob)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
