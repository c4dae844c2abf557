"""Nearest point of the bilinear terrain surface to 3-D points, vectorised.

The problem: minimise f(x, y) = |q - (x, y, h(x, y))|^2 over the grid, h bilinear per cell
(so the surface is smooth inside a cell and has kinks along the grid lines). Three stages:

1. Seeds. A 3-D table over the grid (built once per surface) stores the nearest surface point
   of each of its nodes. A query takes the 8 nodes of its table voxel and its own vertical
   projection, and moves each of these 9 seeds by one Newton step towards its nearest point.
   On smooth ground they all land together; a seed within 1.5 cells of a better one is
   dropped, and every other one is descended: near a ridge of the distance function
   (equidistant from two hills) the seeds of each basin are.
2. Descent. Damped Newton steps on f with the patch's exact height and slope and a smoothed
   curvature (the grid's central second differences, since the bilinear patches carry almost
   all of the terrain's curvature in their kinks), with backtracking; each iterate is a point
   of the surface and f only decreases. It stops within 0.4 cells of its goal: the rest is
   the polish's.
3. Polish. For the best descent result, and any other basin's within 5 m + 1 % of it (a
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

__all__ = ["TerrainSearch"]

_CHUNK = 8192  # points per chunk: (9, chunk) float64 temporaries stay in cache
_DESCENT_STEPS = 6  # most Newton iterations per seed at query time (each stops once converged)
_TABLE_STEPS = 10  # the same when the table is built
_POLISH_STEPS = 3  # Newton iterations inside each cell of the polish block
_SETTLED = 0.4  # cells: a descent stops once its step is shorter (the polish ends it exactly)
_RIVALS = (5.0, 0.01)  # m and fraction: also polish another basin this close to the best
_FRACTIONS = (1.0, 0.4, 0.1)  # backtracking: fractions of the Newton step tried in turn
_POLISH_ROUNDS = 3  # polish again, up to this many times, where the minimum moved away


class _Grid:
    """Flat copies of the surface's arrays, laid out for fast gathers (internal)."""

    def __init__(self, surface: Heightfield):
        self.surface = surface
        self.x0, self.x1 = float(surface.x[0]), float(surface.x[-1])
        self.y0, self.y1 = float(surface.y[0]), float(surface.y[-1])
        self.dx, self.dy = (float(s) for s in surface.spacing)
        self.ny, self.nx = surface.shape
        self.z = np.ascontiguousarray(surface.z).ravel()
        coef = surface.coefficients.reshape(-1, 4)
        self.a, self.b, self.c, self.e = (np.ascontiguousarray(coef[:, k]) for k in range(4))
        # Smoothed second derivatives (1/m) per cell: central differences at the nodes, averaged
        # over the cell's corners. They only steer the descent, never give the answer.
        z = surface.z
        zyy, zyx = np.gradient(np.gradient(z, self.dy, axis=0), self.dy, self.dx)
        zxx = np.gradient(np.gradient(z, self.dx, axis=1), self.dx, axis=1)

        def cell_mean(n: np.ndarray) -> np.ndarray:
            return (0.25 * (n[:-1, :-1] + n[:-1, 1:] + n[1:, :-1] + n[1:, 1:])).ravel()

        self.sxx, self.syy, self.sxy = cell_mean(zxx), cell_mean(zyy), cell_mean(zyx)

    def clamp(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.clip(x, self.x0, self.x1), np.clip(y, self.y0, self.y1)

    def cell(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Flat cell index and local (u, v) of points inside the grid."""
        tx = (x - self.x0) * (1.0 / self.dx)
        ty = (y - self.y0) * (1.0 / self.dy)
        i = np.minimum(tx.astype(np.intp), self.nx - 2)
        j = np.minimum(ty.astype(np.intp), self.ny - 2)
        return j * (self.nx - 1) + i, tx - i, ty - j

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        k, u, v = self.cell(x, y)
        return (
            np.take(self.a, k)
            + np.take(self.b, k) * u
            + (np.take(self.c, k) + np.take(self.e, k) * u) * v
        )

    def height_slope(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """h, dh/dx, dh/dy of the patch and the flat cell index."""
        k, u, v = self.cell(x, y)
        b, c, e = np.take(self.b, k), np.take(self.c, k), np.take(self.e, k)
        h = np.take(self.a, k) + b * u + (c + e * u) * v
        return h, (b + e * v) * (1.0 / self.dx), (c + e * u) * (1.0 / self.dy), k


def _blend(keep: np.ndarray, new: np.ndarray, m: np.ndarray, nm: np.ndarray) -> np.ndarray:
    """``new`` where the 0/1 float mask m is 1, else ``keep`` (exact for finite values)."""
    return keep * nm + new * m


def _newton_step(gx, gy, hxx, hyy, hxy, floor):
    """Solve H s = -g for a 2 x 2 symmetric H made positive definite (eigenvalues >= floor)."""
    half_tr = 0.5 * (hxx + hyy)
    det = hxx * hyy - hxy * hxy
    lmin = half_tr - np.sqrt(np.maximum(half_tr * half_tr - det, 0.0))
    shift = np.maximum(floor - lmin, 0.0)
    hxx = hxx + shift
    hyy = hyy + shift
    inv = 1.0 / (hxx * hyy - hxy * hxy)
    return (hxy * gy - hyy * gx) * inv, (hxy * gx - hxx * gy) * inv


def _smoothed_step(grid: _Grid, qx, qy, qz, x, y):
    """One Newton step of f from (x, y): the step (sx, sy) m, capped at 8 cells, and h there."""
    h, hx, hy, k = grid.height_slope(x, y)
    r = h - qz
    sx, sy = _newton_step(
        (x - qx) + r * hx,
        (y - qy) + r * hy,
        1.0 + hx * hx + r * np.take(grid.sxx, k),
        1.0 + hy * hy + r * np.take(grid.syy, k),
        hx * hy + r * np.take(grid.sxy, k),
        0.25,
    )
    limit = 8.0 * max(grid.dx, grid.dy)
    scale = np.minimum(1.0, limit / np.sqrt(sx * sx + sy * sy + 1e-300))
    return sx * scale, sy * scale, h


def descend(grid: _Grid, qx, qy, qz, x, y, steps: int, *, polished: bool = True):
    """Damped Newton descent of f from (x, y). qx, qy, qz, x, y: (M,) m, (x, y) in the grid.

    Each iteration takes the Newton step if it lowers f, else 0.4, then 0.1 of it; a point
    stops once no fraction helps or its step is under 0.4 cells (``polished``: the polish
    that follows is exact over the cells around it), else under 1 mm. Returns x, y, h (M,) m: a point
    of the surface, and f (M,) m^2 there (never above the start's).
    """
    x, y = x.copy(), y.copy()
    h = grid.height(x, y)
    f = (x - qx) ** 2 + (y - qy) ** 2 + (h - qz) ** 2
    idx = np.arange(x.size)
    settled = (_SETTLED * min(grid.dx, grid.dy)) ** 2 if polished else 1e-6
    for _ in range(steps):
        ax, ay, az, xa, ya, fa = (np.take(v, idx) for v in (qx, qy, qz, x, y, f))
        sx, sy, _ = _smoothed_step(grid, ax, ay, az, xa, ya)
        go = np.arange(idx.size)  # rows of this iteration still looking for a step
        moved = np.zeros(idx.size, dtype=bool)
        small = moved
        for t in _FRACTIONS:
            gx, gy = (sx, sy) if t == 1.0 else (np.take(sx, go) * t, np.take(sy, go) * t)
            bx, by = (xa, ya) if t == 1.0 else (np.take(xa, go), np.take(ya, go))
            tx, ty = grid.clamp(bx + gx, by + gy)
            th = grid.height(tx, ty)
            tf = (
                (tx - np.take(ax, go)) ** 2
                + (ty - np.take(ay, go)) ** 2
                + (th - np.take(az, go)) ** 2
            )
            ok = tf < np.take(fa, go)
            dst = np.take(idx, go[ok])
            x[dst], y[dst], h[dst], f[dst] = tx[ok], ty[ok], th[ok], tf[ok]
            moved[go[ok]] = True
            if t == 1.0:
                small = gx * gx + gy * gy < settled  # close enough for the polish
                go = go[~ok & ~small]
            else:
                go = go[~ok]
            if go.size == 0:
                break
        idx = idx[moved & ~small]
        if idx.size == 0:
            break
    return x, y, h, f


def _pick(f: np.ndarray, *coords: np.ndarray) -> tuple[np.ndarray, ...]:
    """The minimum over axis 0 of f (K, N) and the coords (K, N) each at it (the first
    minimum): f (N,), coords (N,)."""
    n = f.shape[1]
    flat = np.argmin(f, axis=0) * n + np.arange(n)
    return tuple(np.take(v, flat) for v in (f, *coords))


class _Block:
    """The 12 edges and 4 cells of a 2 x 2 block of cells, as offsets from its first node."""

    def __init__(self, grid: _Grid):
        bx, by = min(2, grid.nx - 1), min(2, grid.ny - 1)  # block size in cells
        edges = [(r, c, 1, 0) for r in range(by + 1) for c in range(bx)]  # along x
        edges += [(r, c, 0, 1) for c in range(bx + 1) for r in range(by)]  # along y
        e = np.array(edges, dtype=float)
        self.size = (bx, by)
        self.col, self.row = e[:, 1:2], e[:, 0:1]  # (E, 1) start node, in cells
        self.ux, self.uy = e[:, 2:3] * grid.dx, e[:, 3:4] * grid.dy  # (E, 1) m, edge vector
        self.start = (e[:, 0] * grid.nx + e[:, 1]).astype(np.intp)[:, None]
        self.end = self.start + (e[:, 3] * grid.nx + e[:, 2]).astype(np.intp)[:, None]
        self.len2 = self.ux**2 + self.uy**2
        cells = np.array([(r, c) for r in range(by) for c in range(bx)], dtype=float)
        self.cell_row, self.cell_col = cells[:, 0:1], cells[:, 1:2]  # (C, 1) in cells
        self.cells = (cells[:, 0] * (grid.nx - 1) + cells[:, 1]).astype(np.intp)[:, None]


def polish(grid: _Grid, block: _Block, qx, qy, qz, x, y, h, f):
    """Exact minimum of f over the 2 x 2 cells around the grid node nearest to (x, y): the
    12 edges in closed form, the 4 interiors by Newton from (x, y) clamped into each cell.

    All arguments (M,): the query, a surface point and its f (kept if nothing nearer is
    found). Returns x, y, z, f (M,): the nearest point found and f there (m^2).
    """
    dx, dy = grid.dx, grid.dy
    bx, by = block.size
    i0 = np.clip(np.rint((x - grid.x0) * (1.0 / dx)).astype(np.intp) - 1, 0, grid.nx - 1 - bx)
    j0 = np.clip(np.rint((y - grid.y0) * (1.0 / dy)).astype(np.intp) - 1, 0, grid.ny - 1 - by)
    node = j0 * grid.nx + i0
    za = np.take(grid.z, node + block.start)  # (E, M)
    dz = np.take(grid.z, node + block.end) - za
    ax = (grid.x0 + i0 * dx) + block.col * dx
    ay = (grid.y0 + j0 * dy) + block.row * dy
    t = ((qx - ax) * block.ux + (qy - ay) * block.uy + (qz - za) * dz) / (block.len2 + dz * dz)
    np.clip(t, 0.0, 1.0, out=t)
    ex, ey, ez = ax + t * block.ux, ay + t * block.uy, za + t * dz
    ef = (ex - qx) ** 2 + (ey - qy) ** 2 + (ez - qz) ** 2
    # The block's cell interiors: Newton on each exact patch from (x, y) clamped into the cell.
    k = j0 * (grid.nx - 1) + i0 + block.cells  # (C, M)
    a, b, c, e = (np.take(arr, k) for arr in (grid.a, grid.b, grid.c, grid.e))
    ox = (grid.x0 + i0 * dx) + block.cell_col * dx  # (C, M) the cells' lower corners
    oy = (grid.y0 + j0 * dy) + block.cell_row * dy
    rx, ry = qx - ox, qy - oy
    u = np.clip((x - ox) * (1.0 / dx), 0.0, 1.0)
    v = np.clip((y - oy) * (1.0 / dy), 0.0, 1.0)
    for _ in range(_POLISH_STEPS):
        hu, hv = b + e * v, c + e * u
        r = a + b * u + hv * v - qz
        su, sv = _newton_step(
            dx * (u * dx - rx) + r * hu,
            dy * (v * dy - ry) + r * hv,
            dx * dx + hu * hu,
            dy * dy + hv * hv,
            hu * hv + r * e,
            0.25 * min(dx, dy) ** 2,
        )
        u = np.clip(u + su, 0.0, 1.0)
        v = np.clip(v + sv, 0.0, 1.0)
    ix, iy, iz = ox + u * dx, oy + v * dy, a + b * u + (c + e * u) * v
    iff = (ix - qx) ** 2 + (iy - qy) ** 2 + (iz - qz) ** 2
    bf, px, py, pz = _pick(
        np.concatenate([f[None], iff, ef]),
        np.concatenate([x[None], ix, ex]),
        np.concatenate([y[None], iy, ey]),
        np.concatenate([h[None], iz, ez]),
    )
    return px, py, pz, bf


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
        self.grid = grid = _Grid(surface)
        span = (grid.x1 - grid.x0, grid.y1 - grid.y0)
        zmin, zmax = float(surface.z.min()), float(surface.z.max())
        if step is None:
            volume = span[0] * span[1] * (zmax - zmin + reach + 1.0)
            step = max(4.0 * max(grid.dx, grid.dy), (volume / 1e5) ** (1.0 / 3.0))
        self.step = float(step)
        lo = np.array([grid.x0, grid.y0, zmin - self.step])
        hi = np.array([grid.x1, grid.y1, zmax + reach])
        n = np.maximum(np.ceil((hi - lo) / self.step - 1e-9).astype(int) + 1, 2)
        self.lo, self.n = lo, n
        self.d = (hi - lo) / (n - 1)  # (3,) m, table spacing along x, y, z
        self._corners = np.array(
            [(k * n[1] + j) * n[0] + i for k in (0, 1) for j in (0, 1) for i in (0, 1)]
        )[:, None]  # (8, 1) flat offsets of a voxel's corners
        self._earlier = np.tri(9, k=-1, dtype=bool).T[:, :, None]  # [k, j]: j < k
        self._block = _Block(grid)
        # (nz * ny * nx,) m each: the nearest surface point of every node, x and y.
        self.px, self.py = self._build()

    def nearest(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q: (N, 3) m. Returns the nearest surface point (N, 3) and the signed distance to it
        (N,) m: negative where q is below the surface (at its xy clamped to the grid, as
        ``Heightfield.height``). Works in chunks that keep the temporaries in cache."""
        q = np.asarray(q, dtype=float)
        if len(q) <= _CHUNK:
            return self._nearest(q)
        parts = [self._nearest(q[s : s + _CHUNK]) for s in range(0, len(q), _CHUNK)]
        return np.concatenate([p for p, _ in parts]), np.concatenate([d for _, d in parts])

    def _nearest(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        qx, qy, qz = (np.ascontiguousarray(q[:, k]) for k in range(3))
        xs, ys, fs, below = self._seeds(q, qx, qy, qz)
        keep = np.flatnonzero(~self._same_basin(xs, ys, fs).ravel())
        n = len(qx)
        owner = keep % n
        q_keep = [np.take(v, owner) for v in (qx, qy, qz)]
        x, y, h, f = descend(
            self.grid, *q_keep, np.take(xs, keep), np.take(ys, keep), _DESCENT_STEPS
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
        rival = (np.sqrt(f) <= np.sqrt(bo[0]) * (1.0 + _RIVALS[1]) + _RIVALS[0]) & (
            (x - bo[1]) ** 2 + (y - bo[2]) ** 2 > max(grid.dx, grid.dy) ** 2
        )
        sel = np.flatnonzero(rival | (keep == np.take(flat, owner)))
        x, y, h, f = self._polish(*(np.take(v, sel) for v in (*q_keep, x, y, h, f)))
        at = keep[sel]  # flat (seed, point) positions of the polished candidates
        out = [np.full(9 * n, 1e300), np.zeros(9 * n), np.zeros(9 * n), np.zeros(9 * n)]
        for full, part in zip(out, (f, x, y, h), strict=True):
            full[at] = part
        f, x, y, h = _pick(*(v.reshape(9, n) for v in out))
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
        sx, sy, h0 = _smoothed_step(grid, qx, qy, qz, x0, y0)
        f0 = (x0 - qx) ** 2 + (y0 - qy) ** 2 + (h0 - qz) ** 2
        x1, y1 = grid.clamp(x0 + sx, y0 + sy)
        h1 = grid.height(x1, y1)
        f1 = (x1 - qx) ** 2 + (y1 - qy) ** 2 + (h1 - qz) ** 2
        m = (f1 < f0).astype(float)
        nm = 1.0 - m
        below = qz < h0[8]  # the vertical seed's height is the surface's below q
        return _blend(x0, x1, m, nm), _blend(y0, y1, m, nm), _blend(f0, f1, m, nm), below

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
        for _ in range(_POLISH_ROUNDS - 1):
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
        x, y, h, f = descend(self.grid, qx, qy, qz, s.x[ix.ravel()], s.y[jy.ravel()], _TABLE_STEPS)
        px, py, _, _ = self._polish(qx, qy, qz, x, y, h, f)
        return px, py
