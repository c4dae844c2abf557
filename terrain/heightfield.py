"""The terrain surface: heights on a regular grid, bilinear between the nodes.

``Heightfield`` is the grid (exactly what ``terrain.npz`` saves) and its bilinear evaluation.
The generators below build the grid from a ``TerrainSpec``: flat, a sum of Gaussian peaks
(listed or drawn from a generator), or a DEM array resampled bilinearly. Frame: world ENU,
metres. Pure numpy.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from contract.world import Peak, TerrainSpec, WorldBox

__all__ = [
    "Heightfield",
    "draw_peaks",
    "grid_axes",
    "peak_heights",
    "resample_heights",
    "surface_from_spec",
]


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)  # a private copy: the caller's array may change later
    a.setflags(write=False)
    return a


def _evenly_spaced(a: np.ndarray, name: str) -> float:
    if a.ndim != 1 or a.size < 2:
        raise ValueError(
            f"{name} must be a 1-D array of at least 2 coordinates, got shape {a.shape}"
        )
    step = (a[-1] - a[0]) / (a.size - 1)
    if not np.all(np.isfinite(a)) or step <= 0.0:
        raise ValueError(f"{name} must be finite and increasing")
    if np.max(np.abs(np.diff(a) - step)) > 1e-9 * max(1.0, abs(step), abs(a[0]), abs(a[-1])):
        raise ValueError(f"{name} must be evenly spaced")
    return float(step)


class SurfaceRecord(NamedTuple):
    """A ``Heightfield`` for numba: its flat bilinear coefficients (a, b, c, e) (4, cells) and
    its grid (the first and last x and y, the spacing, the number of columns and rows)."""

    coef: np.ndarray
    x0: float
    x1: float
    y0: float
    y1: float
    dx: float
    dy: float
    nx: int
    ny: int


@dataclass(frozen=True, eq=False)
class Heightfield:
    """Surface heights on a regular grid; between nodes the surface is bilinear in each cell.

    Node ``(j, i)`` is the surface point ``(x[i], y[j], z[j, i])``: rows run along y (row 0 is
    the lowest y), columns along x. Queries outside the grid use the nearest edge value
    (clamped coordinates). The arrays are read-only copies.
    """

    x: np.ndarray  # (nx,) m, east coordinate of each column, evenly spaced, increasing
    y: np.ndarray  # (ny,) m, north coordinate of each row, evenly spaced, increasing
    z: np.ndarray  # (ny, nx) m, height of each node

    def __post_init__(self) -> None:
        x, y, z = _readonly(self.x), _readonly(self.y), _readonly(self.z)
        _evenly_spaced(x, "x")
        _evenly_spaced(y, "y")
        if z.shape != (y.size, x.size):
            raise ValueError(f"z must have shape (ny, nx) = ({y.size}, {x.size}), got {z.shape}")
        if not np.all(np.isfinite(z)):
            raise ValueError("z must be finite")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "z", z)

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx), the shape of ``z``."""
        return self.z.shape

    @functools.cached_property
    def spacing(self) -> tuple[float, float]:
        """(dx, dy) m, the distance between neighbouring columns and rows."""
        return (
            (self.x[-1] - self.x[0]) / (self.x.size - 1),
            (self.y[-1] - self.y[0]) / (self.y.size - 1),
        )

    @functools.cached_property
    def coefficients(self) -> np.ndarray:
        """(ny-1, nx-1, 4) the bilinear patch of each cell, h = a + b u + c v + e u v.

        (u, v) in [0, 1]^2 are the cell-local coordinates along x and y; the last axis holds
        (a, b, c, e) in metres. Cell (j, i) spans x[i]..x[i+1], y[j]..y[j+1].
        """
        z = self.z
        z00, z10, z01, z11 = z[:-1, :-1], z[:-1, 1:], z[1:, :-1], z[1:, 1:]
        out = np.stack([z00, z10 - z00, z01 - z00, z11 - z10 - z01 + z00], axis=-1)
        out.setflags(write=False)
        return out

    @functools.cached_property
    def _flat(self) -> tuple[np.ndarray, ...]:
        """(a, b, c, e) of ``coefficients``, each flattened to ((ny-1) * (nx-1),) for np.take."""
        return tuple(np.ascontiguousarray(self.coefficients[..., k]).ravel() for k in range(4))

    def record(self) -> SurfaceRecord:
        """The surface as the compiled planner reads it (``planner.kernel_geometry``)."""
        dx, dy = self.spacing
        coef = np.ascontiguousarray(np.stack(self._flat))
        x, y = self.x, self.y
        return SurfaceRecord(
            coef, *(float(c) for c in (x[0], x[-1], y[0], y[-1], dx, dy)), x.size, y.size
        )

    def locate(self, x: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, ...]:
        """The cell of each point and its local coordinates.

        x, y: (...,) m, clamped to the grid. Returns ``(i, j, u, v)``: column and row of the
        cell, (...,) int, and the local coordinates in [0, 1], (...,) float.
        """
        dx, dy = self.spacing
        x0, y0 = self.x[0], self.y[0]
        tx = (np.minimum(np.maximum(x, x0), self.x[-1]) - x0) * (1.0 / dx)
        ty = (np.minimum(np.maximum(y, y0), self.y[-1]) - y0) * (1.0 / dy)
        i = np.minimum(tx.astype(np.intp), self.x.size - 2)
        j = np.minimum(ty.astype(np.intp), self.y.size - 2)
        return i, j, tx - i, ty - j

    def _patch(self, xy: ArrayLike) -> tuple[np.ndarray, ...]:
        xy = np.asarray(xy, dtype=float)
        if xy.shape[-1:] != (2,):
            raise ValueError(f"xy must have shape (..., 2), got {xy.shape}")
        i, j, u, v = self.locate(xy[..., 0], xy[..., 1])
        k = j * (self.x.size - 1) + i
        return (*(np.take(c, k) for c in self._flat), u, v)

    def height(self, xy: ArrayLike) -> np.ndarray:
        """Bilinear surface height. xy: (..., 2) m. Returns (...,) m."""
        a, b, c, e, u, v = self._patch(xy)
        return a + b * u + (c + e * u) * v

    def gradient(self, xy: ArrayLike) -> np.ndarray:
        """(dh/dx, dh/dy) of the cell's bilinear patch. xy: (..., 2) m. Returns (..., 2).

        On a cell boundary (where the surface has a kink) it is that of the cell above/right.
        """
        _, b, c, e, u, v = self._patch(xy)
        dx, dy = self.spacing
        return np.stack([(b + e * v) / dx, (c + e * u) / dy], axis=-1)

    def normal(self, xy: ArrayLike) -> np.ndarray:
        """Unit upward surface normal. xy: (..., 2) m. Returns (..., 3)."""
        g = self.gradient(xy)
        n = np.concatenate([-g, np.ones_like(g[..., :1])], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


def grid_height(surface: Any, x: ArrayLike, y: ArrayLike) -> np.ndarray:
    """Bilinear height (m) of any surface grid at x, y (broadcast), clamped to the grid outside it.

    surface: a ``Heightfield``, or anything with ``.x (nx,) .y (ny,) .z (ny, nx)`` on an even
    grid (``mjcf.flat.FlatSurface``, a run's ``terrain.npz``), interpolated as a ``Heightfield``.
    """
    if not isinstance(surface, Heightfield):
        surface = Heightfield(surface.x, surface.y, surface.z)
    x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
    return surface.height(np.stack([x, y], axis=-1))


def grid_axes(box: WorldBox, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """The grid over the box: x (nx,), y (ny,) m, n = ceil(span / resolution) + 1 nodes.

    The spacing is at most ``resolution`` (a span that is a whole number of resolutions, to
    1e-9 relative, is not given an extra node for a rounding error).
    """
    if not resolution > 0.0:
        raise ValueError(f"resolution must be > 0, got {resolution}")
    axes = []
    for lo, hi in (box.x, box.y):
        n = math.ceil((hi - lo) / resolution - 1e-9) + 1
        axes.append(np.linspace(lo, hi, max(n, 2)))
    return axes[0], axes[1]


def peak_heights(
    x: np.ndarray, y: np.ndarray, peaks: tuple[Peak, ...], base: float = 0.0
) -> np.ndarray:
    """z = base + sum of Gaussian bumps on the grid. x (nx,), y (ny,) m. Returns (ny, nx) m."""
    if not peaks:
        return np.full((y.size, x.size), float(base))
    p = np.array([(k.x, k.y, k.height, k.sigma) for k in peaks], dtype=float)
    # Each bump is separable: exp(-(dx^2 + dy^2) / 2s^2) = exp(-dx^2 / 2s^2) exp(-dy^2 / 2s^2).
    inv = 1.0 / (2.0 * p[:, 3:4] ** 2)
    gx = np.exp(-((x[None, :] - p[:, 0:1]) ** 2) * inv)  # (n, nx)
    gy = np.exp(-((y[None, :] - p[:, 1:2]) ** 2) * inv)  # (n, ny)
    return base + np.einsum("k,ky,kx->yx", p[:, 2], gy, gx)


def draw_peaks(box: WorldBox, spec: TerrainSpec, rng: np.random.Generator) -> tuple[Peak, ...]:
    """``spec.count`` bumps drawn from ``rng``: centres uniform in the box, height uniform in
    ``spec.height``, sigma uniform in ``spec.sigma``. Draw order: all x, all y, all heights,
    all sigmas (so a given seed always gives the same bumps)."""
    n = spec.count
    cx = rng.uniform(box.x[0], box.x[1], n)
    cy = rng.uniform(box.y[0], box.y[1], n)
    h = rng.uniform(spec.height[0], spec.height[1], n)
    s = rng.uniform(spec.sigma[0], spec.sigma[1], n)
    return tuple(
        Peak(float(a), float(b), float(c), float(d))
        for a, b, c, d in zip(cx, cy, h, s, strict=True)
    )


def resample_heights(heights: ArrayLike, box: WorldBox, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A DEM spanning the box, resampled bilinearly onto the grid x (nx,), y (ny,).

    heights: (rows, cols) m, rows along y (row 0 at box.y[0], the last at box.y[1]), columns
    along x, evenly spaced. Returns (ny, nx) m.
    """
    heights = np.asarray(heights, dtype=float)
    if heights.ndim != 2 or min(heights.shape) < 2:
        raise ValueError(
            f"heights must be a 2-D array of at least 2 x 2, got shape {heights.shape}"
        )
    src = Heightfield(
        np.linspace(box.x[0], box.x[1], heights.shape[1]),
        np.linspace(box.y[0], box.y[1], heights.shape[0]),
        heights,
    )
    gx, gy = np.meshgrid(x, y)
    return src.height(np.stack([gx, gy], axis=-1))


def surface_from_spec(
    box: WorldBox,
    spec: TerrainSpec,
    rng: np.random.Generator,
    *,
    heights: ArrayLike | None = None,
) -> Heightfield:
    """The grid of ``spec`` over ``box`` (see ``terrain.world.build_world``)."""
    if spec.kind == "file":
        if heights is None:
            raise ValueError('terrain kind "file" needs the loaded heights array (heights=...)')
    elif heights is not None:
        raise ValueError(f'heights= is only read with terrain kind "file" (kind is {spec.kind!r})')
    x, y = grid_axes(box, spec.resolution)
    if spec.kind == "flat":
        z = np.full((y.size, x.size), float(spec.base))
    elif spec.kind == "peaks":
        peaks = spec.peaks if spec.peaks is not None else draw_peaks(box, spec, rng)
        z = peak_heights(x, y, peaks, spec.base)
    elif spec.kind == "file":
        z = resample_heights(heights, box, x, y)
    else:
        raise ValueError(f"unknown terrain kind {spec.kind!r} (allowed: flat, peaks, file)")
    return Heightfield(x, y, z)
