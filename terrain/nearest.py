"""Nearest point of the bilinear terrain surface to 3-D points, vectorised.

The problem: minimise f(x, y) = |q - (x, y, h(x, y))|^2 over the grid, h bilinear per cell
(so the surface is smooth inside a cell and has kinks along the grid lines). Three stages:

1. Seeds. A 3-D table over the grid (built once per surface) stores the nearest surface point
   of each of its nodes. A query takes the 8 nodes of its table voxel and its own vertical
   projection, and moves each of these 9 seeds by one Newton step towards its nearest point.
   On smooth ground they all land together; a seed within 1.5 cells of a better one is
   dropped, and every other one is descended: near a ridge of the distance function
   (equidistant from two hills) the seeds of each basin are.
2. Descent (``terrain.surface_descent``). Damped Newton steps on f with the patch's exact height and slope and a smoothed
   curvature (the grid's central second differences, since the bilinear patches carry almost
   all of the terrain's curvature in their kinks), with backtracking; each iterate is a point
   of the surface and f only decreases. It stops within 0.4 cells of its goal: the rest is
   the polish's.
3. Polish (``terrain.surface_descent``). For the best descent result, and any other basin's within 5 m + 1 % of it (a
   descent can stall above its basin's minimum at a kink), the exact minimum over the 2 x 2
   cells around the grid node nearest to it: the 12 cell edges are straight 3-D segments
   (closed-form projection) and the 4 cell interiors get a few Newton steps with their exact
   Hessian; repeated where the minimum moved away. The best of them is the answer: a point
   of the surface, so its distance is never below the true one.

The table's nodes are solved by a brute force over all grid nodes, computed separably (a
min-plus pass along x, then along y, per table level), then by the same descent and polish.
Queries run in chunks of 8192 points, which keeps the (9, chunk) temporaries in cache.

Measured (scripts/bench_terrain.py): the distance equals a 2.5M-sample brute force's to under
a centimetre, and a transliteration into scalar Python to 1e-12 m. Performance notes (numpy 2,
one core): elementwise arithmetic costs 0.3-0.7 ns per element, a gather ~1.3 ns, boolean
indexing 3-5 ns, and ``np.where`` with irregular masks, ``np.select``, ``hypot`` and many
small calls cost more still, so the candidates of a point lie along axis 0, are picked by one
``argmin`` and flat ``take``, and are selected elsewhere by exact 0/1 blending
(``a * (1 - m) + b * m``, all values finite). Frame: world ENU, metres.
"""

from __future__ import annotations

import numpy as np

from .heightfield import Heightfield
from .surface_descent import (
    DESCENT_STEPS,
    POLISH_ROUNDS,
    RIVALS,
    TABLE_STEPS,
    PolishBlock,
    SurfaceGrid,
    blend,
    descend,
    pick_best,
    polish,
    smoothed_step,
)

__all__ = ["TerrainSearch"]

_CHUNK = 8192  # points per chunk: (9, chunk) float64 temporaries stay in cache
# m: the largest coordinate or height the table takes: the squares of its distances (up to
# about (2 x 1e100)^2) stay far inside float64's 1.8e308
EXTENT_MAX = 1e100


def _check_extent(lo: np.ndarray, hi: np.ndarray, step: float) -> None:
    """A table that can be built: its corners finite and small enough for squared distances
    (``EXTENT_MAX``), its step positive; else ``ValueError`` (never numpy's overflow
    warnings half way through the build)."""
    corners = np.concatenate([lo, hi])
    if not (np.all(np.abs(corners) < EXTENT_MAX) and np.isfinite(step) and step > 0.0):
        raise ValueError(
            f"the surface cannot be searched: its table spans {lo.tolist()} to {hi.tolist()} m "
            f"with a step of {step:g} m; coordinates and heights must be finite and under "
            f"{EXTENT_MAX:g} m in size"
        )


def _argmin_plus(f: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """argmin over k of f[r, k] + d2[m, k]: f (R, K), d2 (M, K) -> (R, M) int, the min-plus
    product's arguments, in row chunks of about 2M elements (memory)."""
    out = np.empty((f.shape[0], d2.shape[0]), dtype=np.intp)
    rows = max(1, 2_000_000 // d2.size)
    for s in range(0, f.shape[0], rows):
        out[s : s + rows] = np.argmin(f[s : s + rows, None, :] + d2[None], axis=2)
    return out


class TerrainSearch:
    """Nearest points of a ``Heightfield``'s bilinear surface (see the module docstring).

    Build once per surface, then query with ``nearest``. ``step`` (m) is the seed table's
    spacing (default: 4 grid cells, coarser if the table would pass ~100k nodes); ``reach`` (m)
    how far above the highest node the table extends (queries beyond it still work, seeded
    from the table's top layer).
    """

    def __init__(self, surface: Heightfield, *, step: float | None = None, reach: float = 1000.0):
        self.grid = grid = SurfaceGrid(surface)
        span = (grid.x1 - grid.x0, grid.y1 - grid.y0)
        zmin, zmax = float(surface.z.min()), float(surface.z.max())
        if step is None:
            volume = span[0] * span[1] * (zmax - zmin + reach + 1.0)
            step = max(4.0 * max(grid.dx, grid.dy), (volume / 1e5) ** (1.0 / 3.0))
        self.step = float(step)
        lo = np.array([grid.x0, grid.y0, zmin - self.step])
        hi = np.array([grid.x1, grid.y1, zmax + reach])
        _check_extent(lo, hi, self.step)
        n = np.maximum(np.ceil((hi - lo) / self.step - 1e-9).astype(int) + 1, 2)
        self.lo, self.n = lo, n
        self.d = (hi - lo) / (n - 1)  # (3,) m, table spacing along x, y, z
        self._corners = np.array(
            [(k * n[1] + j) * n[0] + i for k in (0, 1) for j in (0, 1) for i in (0, 1)]
        )[:, None]  # (8, 1) flat offsets of a voxel's corners
        self._earlier = np.tri(9, k=-1, dtype=bool).T[:, :, None]  # [k, j]: j < k
        self._block = PolishBlock(grid)
        # (nz * ny * nx,) m each: the nearest surface point of every node, x and y.
        self.px, self.py = self._build()

    def nearest(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q: (N, 3) m. Returns the nearest surface point (N, 3) and the signed distance to it
        (N,) m: negative where q is below the surface (at its xy clamped to the grid, as
        ``Heightfield.height``). Works in chunks that keep the temporaries in cache."""
        q = np.asarray(q, dtype=float)
        if len(q) <= _CHUNK:
            return self._nearest_chunk(q)
        parts = [self._nearest_chunk(q[s : s + _CHUNK]) for s in range(0, len(q), _CHUNK)]
        return np.concatenate([p for p, _ in parts]), np.concatenate([d for _, d in parts])

    def _nearest_chunk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        qx, qy, qz = (np.ascontiguousarray(q[:, k]) for k in range(3))
        xs, ys, fs, below = self._seeds(q, qx, qy, qz)
        keep = np.flatnonzero(~self._same_basin(xs, ys, fs).ravel())
        n = len(qx)
        owner = keep % n
        q_keep = [np.take(v, owner) for v in (qx, qy, qz)]
        x, y, h, f = descend(
            self.grid, *q_keep, np.take(xs, keep), np.take(ys, keep), DESCENT_STEPS
        )
        # Polish the best candidate of each point, and every other one within a margin of it
        # that lies in another basin (over a cell away): a descent can stall above its basin's
        # minimum at a kink, so the ranking is only final after the polish.
        grid = self.grid
        sf, sx_, sy_ = np.full(9 * n, 1e300), np.zeros(9 * n), np.zeros(9 * n)  # finite sentinel
        sf[keep], sx_[keep], sy_[keep] = f, x, y
        flat = np.argmin(sf.reshape(9, n), axis=0) * n + np.arange(n)  # each point's best
        bf, bx, by = (np.take(v, flat) for v in (sf, sx_, sy_))
        bo = [np.take(v, owner) for v in (bf, bx, by)]
        rival = (np.sqrt(f) <= np.sqrt(bo[0]) * (1.0 + RIVALS[1]) + RIVALS[0]) & (
            (x - bo[1]) ** 2 + (y - bo[2]) ** 2 > max(grid.dx, grid.dy) ** 2
        )
        sel = np.flatnonzero(rival | (keep == np.take(flat, owner)))
        x, y, h, f = self._polish(*(np.take(v, sel) for v in (*q_keep, x, y, h, f)))
        at = keep[sel]  # flat (seed, point) positions of the polished candidates
        out = [np.full(9 * n, 1e300), np.zeros(9 * n), np.zeros(9 * n), np.zeros(9 * n)]
        for full, part in zip(out, (f, x, y, h), strict=True):
            full[at] = part
        f, x, y, h = pick_best(*(v.reshape(9, n) for v in out))
        d = np.sqrt(f)
        return np.stack([x, y, h], axis=-1), d - 2.0 * d * below

    def _seeds(self, q, qx, qy, qz):
        """The 9 seeds (9, N): the table voxel's 8 corners' nearest points and the vertical
        projection, each moved by one Newton step where that lowers f. Returns x, y, f and
        whether q is below the surface (N,) bool."""
        grid = self.grid
        n = len(qx)
        t = (q - self.lo) * (1.0 / self.d)
        np.clip(t, 0.0, self.n - 1.0, out=t)
        base = np.minimum(t.astype(np.intp), self.n - 2)
        flat = (base[:, 2] * self.n[1] + base[:, 1]) * self.n[0] + base[:, 0]
        corner = flat + self._corners  # (8, N)
        x0, y0 = np.empty((9, n)), np.empty((9, n))
        np.take(self.px, corner, out=x0[:8])
        np.take(self.py, corner, out=y0[:8])
        x0[8], y0[8] = grid.clamp(qx, qy)
        sx, sy, h0 = smoothed_step(grid, qx, qy, qz, x0, y0)
        f0 = (x0 - qx) ** 2 + (y0 - qy) ** 2 + (h0 - qz) ** 2
        x1, y1 = grid.clamp(x0 + sx, y0 + sy)
        h1 = grid.height(x1, y1)
        f1 = (x1 - qx) ** 2 + (y1 - qy) ** 2 + (h1 - qz) ** 2
        m = (f1 < f0).astype(float)
        nm = 1.0 - m
        below = qz < h0[8]  # the vertical seed's height is the surface's below q
        return blend(x0, x1, m, nm), blend(y0, y1, m, nm), blend(f0, f1, m, nm), below

    def _same_basin(self, xs, ys, fs) -> np.ndarray:
        """(9, N) bool: the seed lies within 1.5 cells of a better one (the first of equals
        is kept)."""
        near = 2.25 * max(self.grid.dx, self.grid.dy) ** 2
        close = (xs[:, None] - xs[None]) ** 2 + (ys[:, None] - ys[None]) ** 2 < near  # (9, 9, N)
        better = (fs[None] < fs[:, None]) | ((fs[None] == fs[:, None]) & self._earlier)
        return np.any(close & better, axis=1)

    def _polish(self, qx, qy, qz, x, y, h, f):
        """Polish; again, around the new point, where the minimum moved more than half a cell.
        All (M,); returns x, y, z, f (M,) of the nearest points found."""
        grid = self.grid
        px, py, pz, pf = polish(grid, self._block, qx, qy, qz, x, y, h, f)
        moved = np.flatnonzero((np.abs(px - x) > 0.5 * grid.dx) | (np.abs(py - y) > 0.5 * grid.dy))
        for _ in range(POLISH_ROUNDS - 1):
            if moved.size == 0:
                break
            sub = [np.take(v, moved) for v in (qx, qy, qz, px, py, pz, pf)]
            rx, ry, rz, rf = polish(grid, self._block, *sub)
            px[moved], py[moved], pz[moved], pf[moved] = rx, ry, rz, rf
            again = (np.abs(rx - sub[3]) > 0.5 * grid.dx) | (np.abs(ry - sub[4]) > 0.5 * grid.dy)
            moved = moved[again]
        return px, py, pz, pf

    def _build(self) -> tuple[np.ndarray, np.ndarray]:
        """Nearest surface point (x, y) of every table node: the nearest grid node by brute
        force over all nodes (separable: a min-plus pass along x, then along y, per table
        level), then descended and polished."""
        s = self.grid.surface
        tx, ty, tz = (self.lo[k] + self.d[k] * np.arange(self.n[k]) for k in range(3))
        ddx = (s.x[None, :] - tx[:, None]) ** 2  # (mx, nx)
        ddy = (s.y[None, :] - ty[:, None]) ** 2  # (my, ny)
        rows = np.arange(s.y.size)[:, None]
        cols = np.arange(tx.size)[None, :]
        ix = np.empty((tz.size, ty.size, tx.size), dtype=np.intp)
        jy = np.empty_like(ix)
        for level, z in enumerate(tz):
            fz = (s.z - z) ** 2  # (ny, nx)
            ax = _argmin_plus(fz, ddx)  # (ny, mx): best column of each row for each table x
            gx = fz[rows, ax] + ddx[cols, ax]  # (ny, mx)
            ay = _argmin_plus(np.ascontiguousarray(gx.T), ddy)  # (mx, my): best row
            jy[level] = ay.T
            ix[level] = ax[ay.T, cols]
        gz, gy, gx = np.meshgrid(tz, ty, tx, indexing="ij")
        qx, qy, qz = gx.ravel(), gy.ravel(), gz.ravel()
        x, y, h, f = descend(self.grid, qx, qy, qz, s.x[ix.ravel()], s.y[jy.ravel()], TABLE_STEPS)
        px, py, _, _ = self._polish(qx, qy, qz, x, y, h, f)
        return px, py
