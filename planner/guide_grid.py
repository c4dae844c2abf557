"""The guide path's grid search (``planner.guide``): Dijkstra on a 3-D grid of the box whose free
cells keep the terrain clearance and the zones at a margin, the ends joined to the free cells
in reach, and the exact line-of-sight test of a segment. Pure numpy/scipy."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

# widest_passage: the weight of the zones' proximity in the grid path's cost (1: an edge at a
# zone's surface costs twice its length)
CENTRE_WEIGHT = 1.0
# The free cells nearest to the start (target) tried as its entry into the grid: the block of
# 26 neighbours and a few more, enough to find one in line of sight; the segment to it is
# checked every ENTRY_STEP m.
ENTRY_CANDIDATES = 32
ENTRY_STEP = 5.0
# The entry cell lies within this many cell diagonals of its point, or the margin is too wide
ENTRY_REACH = 3.0


class NoPathError(RuntimeError):
    """No collision-free path from start to target on the grid."""


def zone_gap(world, points: np.ndarray) -> np.ndarray:
    """(P,) m, the least signed distance of points (P, 3) to the zones (inf: none)."""
    zd = np.asarray(world.zone_signed_distance(points))
    return zd.min(axis=0) if zd.size else np.full(len(points), np.inf)


def constraint_gap(world, points: np.ndarray, clearance: float, zones=None) -> np.ndarray:
    """(P,) m, the least gap of points (P, 3) to the obstacles: each zone's signed distance and
    the height above terrain + clearance. Negative where a constraint is violated. zones: their
    ``zone_gap`` at the points, where the caller has it already."""
    zones = zone_gap(world, points) if zones is None else zones
    return np.minimum(world.height_above_surface(points) - clearance, zones)


def grid_path(
    world, box, clearance, start, target, *, h_xy, h_z, margin, centre=None
) -> np.ndarray:
    """Dijkstra on the 26-connected grid of cells whose gap is at least ``margin``. With
    ``centre`` (m, the ``widest_passage`` remedy) an edge costs its length times 1 + CENTRE_WEIGHT x the mean
    over its two cells of max(0, 1 - zone gap / centre): the path keeps to the middle of a gate
    between zones narrower than 2 x ``centre``.

    Returns the polyline (M, 3): start, the cell centres, target. Raises NoPathError.
    """
    lo, hi = np.array(box.lo, float), np.array(box.hi, float)
    axes = [_cell_centres(lo[i], hi[i], h) for i, h in enumerate((h_xy, h_xy, h_z))]
    shape = tuple(len(a) for a in axes)
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    free = constraint_gap(world, pts, clearance) >= margin
    idx = np.full(pts.shape[0], -1, dtype=np.int64)
    idx[free] = np.arange(int(free.sum()))
    idx = idx.reshape(shape)
    fpts = pts[free]
    if fpts.shape[0] == 0:
        raise NoPathError(f"no free cell at a margin of {margin:g} m")
    rows, cols, weights = [], [], []
    for off in _HALF_OFFSETS:
        a = idx[_shifted_slices(off, shape, +1)]
        b = idx[_shifted_slices(off, shape, -1)]
        ok = (a >= 0) & (b >= 0)
        rows.append(a[ok])
        cols.append(b[ok])
        weights.append(np.full(int(ok.sum()), float(np.linalg.norm(off * [h_xy, h_xy, h_z]))))
    rows, cols, weights = [np.concatenate(rows)], [np.concatenate(cols)], np.concatenate(weights)
    if centre is not None:
        pen = np.clip(1.0 - zone_gap(world, fpts) / centre, 0.0, 1.0)
        weights = weights * (1.0 + CENTRE_WEIGHT * 0.5 * (pen[rows[0]] + pen[cols[0]]))
    n = fpts.shape[0]
    reach = ENTRY_REACH * float(np.linalg.norm([h_xy, h_xy, h_z]))
    for node, end in ((n, start), (n + 1, target)):  # the ends, joined to their entry cells
        cells, length = _entry_cells(world, clearance, fpts, np.asarray(end, float), reach)
        rows.append(np.full(len(cells), node))
        cols.append(cells)
        weights = np.concatenate([weights, length])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((weights, (rows, cols)), shape=(n + 2, n + 2)).tocsr()
    dist, pred = dijkstra(graph, directed=False, indices=n, return_predecessors=True)
    if not np.isfinite(dist[n + 1]):
        raise NoPathError(f"target unreachable at a margin of {margin:g} m")
    chain = [int(pred[n + 1])]
    while chain[-1] != n:
        chain.append(int(pred[chain[-1]]))
    chain = chain[-2::-1]  # the cells, from the start's entry to the target's
    return np.vstack([start, fpts[chain], target])


def _cell_centres(lo: float, hi: float, h: float) -> np.ndarray:
    n = max(int(np.floor((hi - lo) / h)), 1)
    return lo + (np.arange(n) + 0.5) * (hi - lo) / n


_HALF_OFFSETS = [  # 13 of the 26 neighbour offsets: one of each +-pair (the graph is undirected)
    np.array(off)
    for off in (tuple(v - 1 for v in o) for o in np.ndindex(3, 3, 3))
    if off > (0, 0, 0)
]


def _shifted_slices(off, shape, sign):
    out = []
    for o, n in zip(off, shape, strict=True):
        if o == 0:
            out.append(slice(0, n))
        elif (o > 0) == (sign > 0):
            out.append(slice(0, n - abs(o)))
        else:
            out.append(slice(abs(o), n))
    return tuple(out)


def _entry_cells(world, clearance, fpts: np.ndarray, p: np.ndarray, reach: float):
    """The free cells p joins the grid at, and their distances: those of the ENTRY_CANDIDATES
    nearest within ``reach`` whose segment to p is clear (the nearest if none is). Dijkstra
    then enters and leaves the grid where the whole way is shortest, not at the nearest cell (a
    nearest cell beyond the target made the path overshoot it and hook back). NoPathError if
    the nearest is farther than ``reach``: a free cell across the box is no entry (its segment
    may graze every obstacle between)."""
    d = np.linalg.norm(fpts - p, axis=1)
    order = np.argsort(d)[:ENTRY_CANDIDATES]
    if d[order[0]] > reach:
        raise NoPathError(f"no free cell within {reach:g} m of {np.round(p, 1).tolist()}")
    order = order[d[order] <= reach]
    ok = segments_clear(world, clearance, p, fpts[order], np.full(len(order), -1e-6), ENTRY_STEP)
    cells = order[ok] if ok.any() else order[:1]
    return cells, np.maximum(d[cells], 1e-9)


def segments_clear(world, clearance, a, bs, thresholds, step, zone_thresholds=None) -> np.ndarray:
    """(J,) bool: each segment a -> bs[j] keeps the gap >= thresholds[j] at all its samples
    (and the zone gap >= zone_thresholds[j], if given)."""
    lengths = np.linalg.norm(bs - a, axis=1)
    counts = np.maximum(2, np.ceil(lengths / step).astype(int) + 1)
    seg = np.repeat(np.arange(len(bs)), counts)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    f = (np.arange(counts.sum()) - np.repeat(start, counts)) / np.repeat(counts - 1, counts)
    pts = a + f[:, None] * (bs[seg] - a)
    zones = zone_gap(world, pts)
    bad = constraint_gap(world, pts, clearance, zones) < thresholds[seg]
    if zone_thresholds is not None:
        bad = bad | (zones < zone_thresholds[seg])
    return ~np.bincount(seg, weights=bad, minlength=len(bs)).astype(bool)
