"""The scorer's own distance to go: the length of the shortest way to the target around the
obstacles, from the scenario's box, terrain and zones alone (no planner's path is read).

Progress toward the target (``scoring.stall``) is measured on it rather than on the straight
distance: a leader that flies away from the target to go round a wall of zones is making
progress, and one that circles in a trap is not.

The way is found on a grid of the box, CELLS cells along its longer horizontal side and
Z_CELLS up (at least one cell a side): a node is free when it lies at least the clearance
above the terrain's surface and outside every zone (the hard constraints: the scorer judges
progress, not margins), the zones kept ``width`` from (the formation's cross radius, where a
way that wide exists: the way the formation can fly in formation between zones, which a planner
may take even where the leader alone could go a shorter way; the terrain, under a formation
that spreads across rather than up, only the clearance).
Dijkstra on the 26-connected free nodes, from the free nodes that see the target (their
straight segment to it free, sampled a cell apart) or lie within NEAR cell diagonals of it, each
at its straight distance from it, gives the field D; a point's distance to go is the least of
D(c) + |p - c| over the free corners c of its cell (its straight distance where every corner
sees the target, or within NEAR cell diagonals of it), or its straight distance to the target where it has none (inside an
obstacle, or where the grid is too coarse for a passage).
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

__all__ = ["distance_to_go"]

CELLS = 48  # along the box's longer horizontal side: a 2 km box in 42 m cells
Z_CELLS = 12  # up the box
SEE_CHUNK = 2000  # nodes per batch of the line-of-sight test (memory: 2000 x 100 samples)
NEAR = 2.0  # cell diagonals about the target within which the way is taken as straight
# The 13 offsets of a 26-connected grid, each once (the other 13 are their negatives).
_OFFSETS = [o for o in itertools.product((-1, 0, 1), repeat=3) if o > (0, 0, 0)]


def _axes(box) -> list[np.ndarray]:
    lo = np.array([box.x[0], box.y[0], box.z[0]], float)
    hi = np.array([box.x[1], box.y[1], box.z[1]], float)
    span = hi - lo
    h_xy = max(float(max(span[0], span[1])) / CELLS, 1e-9)
    counts = [max(int(np.ceil(span[0] / h_xy)), 1), max(int(np.ceil(span[1] / h_xy)), 1), Z_CELLS]
    return [np.linspace(lo[i], hi[i], counts[i] + 1) for i in range(3)]


def _near(axes) -> float:
    """m, NEAR diagonals of a cell: the radius about the target taken as straight."""
    return NEAR * float(np.linalg.norm([a[1] - a[0] if len(a) > 1 else 0.0 for a in axes]))


def _free(world, pts: np.ndarray, clearance: float, width: float) -> np.ndarray:
    free = np.asarray(world.height_above_surface(pts), float) >= clearance
    zd = np.asarray(world.zone_signed_distance(pts), float)
    if zd.size:
        free &= zd.min(axis=0) >= width
    return free


def _field(world, box, target: np.ndarray, clearance: float, width: float):
    axes = _axes(box)
    shape = tuple(len(a) for a in axes)
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    free = _free(world, pts, clearance, width).reshape(shape)
    idx = np.arange(pts.shape[0]).reshape(shape)
    steps = [a[1] - a[0] if len(a) > 1 else 0.0 for a in axes]
    rows, cols, weights = [], [], []
    for off in _OFFSETS:
        a = tuple(slice(max(o, 0), n + min(o, 0)) for o, n in zip(off, shape, strict=True))
        b = tuple(slice(max(-o, 0), n + min(-o, 0)) for o, n in zip(off, shape, strict=True))
        ok = free[a] & free[b]
        rows.append(idx[a][ok])
        cols.append(idx[b][ok])
        length = float(np.linalg.norm(np.multiply(off, steps)))
        weights.append(np.full(int(ok.sum()), length))
    # the source: the free nodes that see the target, or lie within NEAR cell diagonals of it,
    # each at its straight distance (the grid does not resolve the last cells' obstacles)
    n = pts.shape[0]
    close = np.linalg.norm(pts - target, axis=1) <= _near(axes)
    seen = _sees(
        world, pts, free.reshape(-1), target, clearance, width, min(s for s in steps if s > 0)
    )
    near = np.flatnonzero(free.reshape(-1) & (close | seen))
    rows.append(np.full(len(near), n))
    cols.append(near)
    weights.append(np.maximum(np.linalg.norm(pts[near] - target, axis=1), 1e-9))
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(n + 1, n + 1),
    ).tocsr()
    dist = dijkstra(graph, directed=False, indices=n)[:n]
    dist[~free.reshape(-1)] = np.inf
    return axes, pts, dist, seen


def _sees(world, pts, free, target, clearance, width, step) -> np.ndarray:
    """(P,) bool: the free nodes whose straight segment to the target stays free, sampled
    every ``step`` m (the smaller cell side)."""
    out = np.zeros(len(pts), bool)
    cand = np.flatnonzero(free)
    for chunk in np.array_split(cand, max(1, len(cand) // SEE_CHUNK)):
        if not chunk.size:
            continue
        a = pts[chunk]
        k = max(int(np.ceil(np.linalg.norm(a - target, axis=1).max() / step)), 1)
        f = np.linspace(0.0, 1.0, k + 1)[1:-1]  # the inner samples
        if not f.size:
            out[chunk] = True
            continue
        q = a[:, None, :] + f[None, :, None] * (target - a)[:, None, :]
        ok = _free(world, q.reshape(-1, 3), clearance, width).reshape(len(chunk), f.size)
        out[chunk] = ok.all(axis=1)
    return out


def _corners(axes, points: np.ndarray) -> np.ndarray:
    """(P, 8) flat indices of the grid nodes at the corners of each point's cell."""
    shape = [len(a) for a in axes]
    lower = []
    for i, a in enumerate(axes):
        k = np.searchsorted(a, points[:, i], side="right") - 1
        lower.append(np.clip(k, 0, max(shape[i] - 2, 0)))
    out = []
    for dx, dy, dz in itertools.product((0, 1), repeat=3):
        ix = np.minimum(lower[0] + dx, shape[0] - 1)
        iy = np.minimum(lower[1] + dy, shape[1] - 1)
        iz = np.minimum(lower[2] + dz, shape[2] - 1)
        out.append((ix * shape[1] + iy) * shape[2] + iz)
    return np.stack(out, axis=1)


def distance_to_go(
    world, box, target, points, clearance: float = 0.0, width: float = 0.0
) -> np.ndarray:
    """(P,) m, the length of the shortest way from each of points (P, 3) to ``target`` (3,)
    around the terrain (``clearance`` above it) and the zones of ``world`` inside ``box`` (the
    scenario's ``world`` box; the module's text), keeping ``width`` m from the zones (a
    formation's cross radius: the way it can fly in formation) where such a way joins the first
    point to the target, else with no width."""
    target = np.asarray(target, float)
    points = np.asarray(points, float).reshape(-1, 3)
    axes, nodes, dist, seen = _field(world, box, target, clearance, width)
    corners = _corners(axes, points)
    if width > 0.0 and not np.isfinite(dist[corners[0]]).any():
        return distance_to_go(world, box, target, points, clearance)
    via = dist[corners] + np.linalg.norm(nodes[corners] - points[:, None, :], axis=2)
    best = via.min(axis=1)
    straight = np.linalg.norm(points - target, axis=1)
    # the way is straight within NEAR cell diagonals of the target, and where every corner of
    # the point's cell sees the target, as the source's edges take it
    open_ = (straight <= _near(axes)) | seen[corners].all(axis=1)
    best = np.where(open_, np.minimum(best, straight), best)
    return np.where(np.isfinite(best), best, straight)
