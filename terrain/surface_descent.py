"""The descent and the polish of ``terrain.nearest``: the local search on the bilinear surface.

``descend``: damped Newton steps on f(x, y) = |q - (x, y, h(x, y))|^2 with the patch's exact
height and slope and a smoothed curvature, with backtracking (stage 2 of ``terrain.nearest``).
``polish``: the exact minimum over the 2 x 2 cells around a grid node (stage 3). Both work on
``SurfaceGrid``, flat copies of a ``Heightfield``'s arrays, on whole chunks of points at once.
The constants are the search's: how many steps, when a descent has settled, which rival
basins are polished too. Frame: world ENU, metres.
"""

from __future__ import annotations

import numpy as np

from .heightfield import Heightfield

__all__ = ["PolishBlock", "SurfaceGrid", "blend", "descend", "pick_best", "polish", "smoothed_step"]

DESCENT_STEPS = 6  # most Newton iterations per seed at query time (each stops once converged)
TABLE_STEPS = 10  # the same when the table is built
POLISH_STEPS = 3  # Newton iterations inside each cell of the polish block
SETTLED = 0.4  # cells: a descent stops once its step is shorter (the polish ends it exactly)
RIVALS = (5.0, 0.01)  # m and fraction: also polish another basin this close to the best
FRACTIONS = (1.0, 0.4, 0.1)  # backtracking: fractions of the Newton step tried in turn
POLISH_ROUNDS = 3  # polish again, up to this many times, where the minimum moved away


class SurfaceGrid:
    """Flat copies of the surface's arrays, laid out for fast gathers."""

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


def blend(keep: np.ndarray, new: np.ndarray, m: np.ndarray, nm: np.ndarray) -> np.ndarray:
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


def smoothed_step(grid: SurfaceGrid, qx, qy, qz, x, y):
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


def descend(grid: SurfaceGrid, qx, qy, qz, x, y, steps: int, *, polished: bool = True):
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
    settled = (SETTLED * min(grid.dx, grid.dy)) ** 2 if polished else 1e-6
    for _ in range(steps):
        ax, ay, az, xa, ya, fa = (np.take(v, idx) for v in (qx, qy, qz, x, y, f))
        sx, sy, _ = smoothed_step(grid, ax, ay, az, xa, ya)
        go = np.arange(idx.size)  # rows of this iteration still looking for a step
        moved = np.zeros(idx.size, dtype=bool)
        small = moved
        for t in FRACTIONS:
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


def pick_best(f: np.ndarray, *coords: np.ndarray) -> tuple[np.ndarray, ...]:
    """The minimum over axis 0 of f (K, N) and the coords (K, N) each at it (the first
    minimum): f (N,), coords (N,)."""
    n = f.shape[1]
    flat = np.argmin(f, axis=0) * n + np.arange(n)
    return tuple(np.take(v, flat) for v in (f, *coords))


class PolishBlock:
    """The 12 edges and 4 cells of a 2 x 2 block of cells, as offsets from its first node."""

    def __init__(self, grid: SurfaceGrid):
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


def polish(grid: SurfaceGrid, block: PolishBlock, qx, qy, qz, x, y, h, f):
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
    for _ in range(POLISH_STEPS):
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
    bf, px, py, pz = pick_best(
        np.concatenate([f[None], iff, ef]),
        np.concatenate([x[None], ix, ex]),
        np.concatenate([y[None], iy, ey]),
        np.concatenate([h[None], iz, ez]),
    )
    return px, py, pz, bf
