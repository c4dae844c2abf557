"""The global guide path: our remedy for the APF's dead zone (local minima).

**Remedy, in short (quoted in docs/method.md).** The leader is not attracted straight to the mission
target T. It is attracted to a reference point that moves along a *guide path*, computed once
before the flight: Dijkstra's shortest path on a 3-D grid of the box whose free cells keep the
terrain clearance and the zones at a margin, then shortened by line-of-sight string pulling
(exact geometry) and rounded with circular arcs. The potential fields and the optimal control
force still do all the local flying (the leader, and the wingmen around it), but no concave
obstacle can hold the leader in a local minimum: the attraction always points to a nearby point
of a collision-free path that reaches T. Why this remedy rather than a tangential or escape
force: those are heuristics that only postpone the trap (they can circle inside a U-shaped
obstacle) and make the path longer, whereas a global path removes the local minima by
construction, and because it is a near-shortest path the leader's path stays close to the
shortest collision-free one (the paper's dead-zone claim, Sec. 7.2, measured here).

Frame: world ENU, metres. Pure numpy/scipy; the world is a ``terrain.world.World``.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from .path_shape import SAMPLE, smooth_path, turn_cap

# Numerical choices of the path's construction (the tunings are [planner] grid_xy, grid_z,
# guide_margin and guide_radius):
# SAMPLE (planner.path_shape), 2 m: spacing of the resampled path: a 2 m chord of a 300 m arc
# (the default guide_radius) lies 1.7 mm off it (s^2 / 8 r), and the reference interpolates
# between the samples by a cubic spline, so its speed cap is resolved finely.
# The shortened path's segments and arcs keep CHECK_SHARE of the grid's margin: the grid path
# keeps the margin only at its cell centres, and a line of sight between them may cut into
# that band, here by at most a quarter of it.
CHECK_SHARE = 0.75
# Those segments are checked (exact geometry) at points CHECK_STEP_SHARE of the smaller grid
# cell apart: finer than the grid the path came from, at a cost linear in its length.
CHECK_STEP_SHARE = 0.5
# widest_passage: the bisection's steps (a 160 m margin to 2.5 m), and the share of the zone
# gaps at a segment's ends that the shortened path keeps (a line of sight that would pull a
# path centred in a gate toward one of its sides is not taken)
WIDEST_STEPS = 6
# widest_passage: a wider margin is taken only while its grid path is at most this much longer
# than the first one found (a wider margin round another way, a ridge's farther saddle, is a
# detour, not the middle of the same passage)
WIDEST_DETOUR = 1.05
# widest_passage: the weight of the zones' proximity in the grid path's cost (1: an edge at a
# zone's surface costs twice its length)
CENTRE_WEIGHT = 1.0
WIDEST_SHARE = 0.75
ARC_TRIES = 8  # a corner's arc radius is halved at most this often to fit (300 m -> 2.3 m)
STRAIGHT = 1e-3  # rad: a corner turning less is left as it is (an arc would be too flat)
MARGIN_FLOOR = 1.0  # m: the grid margin, halved while no path exists, drops to 0 below this
# The free cells nearest to the start (target) tried as its entry into the grid: the block of
# 26 neighbours and a few more, enough to find one in line of sight; the segment to it is
# checked every ENTRY_STEP m.
ENTRY_CANDIDATES = 32
ENTRY_STEP = 5.0
# The entry cell lies within this many cell diagonals of its point, or the margin is too wide
ENTRY_REACH = 3.0


class NoPathError(RuntimeError):
    """No collision-free path from start to target on the grid."""


def constraint_gap(world, points: np.ndarray, clearance: float) -> np.ndarray:
    """(P,) m, the least gap of points (P, 3) to the obstacles: each zone's signed distance and
    the height above terrain + clearance. Negative where a constraint is violated."""
    gap = world.height_above_surface(points) - clearance
    zd = np.asarray(world.zone_signed_distance(points))
    if zd.size:
        gap = np.minimum(gap, zd.min(axis=0))
    return gap


def zone_gap(world, points: np.ndarray) -> np.ndarray:
    """(P,) m, the least signed distance of points (P, 3) to the zones (inf: none)."""
    zd = np.asarray(world.zone_signed_distance(points))
    return zd.min(axis=0) if zd.size else np.full(len(points), np.inf)


class GuideRecord(NamedTuple):
    """A ``GuidePath`` for numba: breakpoints s (M,), the cubic spline's coefficients
    (4, M-1, 3), speed caps (M,), sample tangents (M, 3) and points (M, 3), and whether the
    spline exists (else the polyline). ``GuideRecord.none()``: no guide path."""

    s: np.ndarray
    coef: np.ndarray
    cap: np.ndarray
    tangent: np.ndarray
    points: np.ndarray
    spline: bool

    @classmethod
    def none(cls) -> GuideRecord:
        z = np.zeros
        return cls(z(2), z((4, 1, 3)), z(2), z((2, 3)), z((2, 3)), False)


@dataclass(frozen=True)
class GuidePath:
    """A polyline from start to target sampled every ``SAMPLE`` m, with its speed cap.

    points (M, 3) m, s (M,) m arc length, tangent (M, 3) unit, cap (M,) m/s: the most the
    reference may move at along the path (cruise limits, and braking to rest at the end).
    """

    points: np.ndarray
    s: np.ndarray
    tangent: np.ndarray
    cap: np.ndarray

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @functools.cached_property
    def _spline(self):
        """The C2 cubic spline of the samples over arc length (None where it cannot be made:
        fewer than 3 samples, or repeated ones)."""
        if len(self.s) < 3 or np.any(np.diff(self.s) <= 0.0):
            return None
        from scipy.interpolate import CubicSpline

        return CubicSpline(self.s, self.points, axis=0)

    def record(self) -> GuideRecord:
        """The path as the compiled planner reads it (``kernel_geometry.guide_at``)."""
        spline = self._spline
        coef = np.zeros((4, len(self.s) - 1, 3)) if spline is None else spline.c
        arrays = (self.s, coef, self.cap, self.tangent, self.points)
        records = (np.ascontiguousarray(x, dtype=float) for x in arrays)
        return GuideRecord(*records, spline is not None)


def grid_path(
    world, box, clearance, start, target, *, h_xy, h_z, margin, centre=None
) -> np.ndarray:
    """Dijkstra on the 26-connected grid of cells whose gap is at least ``margin``. With
    ``centre`` (m, the
    ``widest_passage`` remedy) an edge costs its length times 1 + CENTRE_WEIGHT x the mean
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


def string_pull(world, clearance, poly: np.ndarray, margin, step: float, centre=None) -> np.ndarray:
    """Greedy line-of-sight shortening of a polyline (M, 3).

    From each kept vertex, jump to the farthest later vertex whose straight segment keeps a gap
    of at least min(margin, the gaps at both ends) (sampled every ``step`` m, exact geometry);
    With ``centre`` (m, ``widest_passage``) the
    segment also keeps a zone gap of WIDEST_SHARE x min(centre, the zone gaps at both ends):
    the shortening does not pull a path centred in a gate back to one of its sides.
    """
    gaps = np.minimum(constraint_gap(world, poly, clearance), margin)
    zg = None if centre is None else WIDEST_SHARE * np.minimum(zone_gap(world, poly), centre)
    keep = [0]
    i, m = 0, len(poly)
    while i < m - 1:
        cand = np.arange(m - 1, i, -1)
        ok = segments_clear(
            world, clearance, poly[i], poly[cand], np.minimum(gaps[i], gaps[cand]) - 1e-6, step,
            zone_thresholds=None if zg is None else np.minimum(zg[i], zg[cand]) - 1e-6,
        )  # fmt: skip
        j = int(cand[np.argmax(ok)]) if ok.any() else i + 1
        keep.append(j)
        i = j
    return poly[keep]


def round_corners(world, clearance, poly: np.ndarray, radius: float, margin: float) -> np.ndarray:
    """Replace each interior corner of ``poly`` (M, 3) by a circular arc (sampled every
    ``SAMPLE`` m) of the largest radius <= ``radius`` that fits the neighbouring segments and
    keeps a gap of min(margin, the corner's own gap). Returns the dense polyline (K, 3)."""
    if len(poly) < 3:
        return densify(poly, SAMPLE)
    gaps = np.minimum(constraint_gap(world, poly, clearance), margin)
    out = [poly[:1]]
    for k in range(1, len(poly) - 1):
        a, b, c = poly[k - 1], poly[k], poly[k + 1]
        u, w = b - a, c - b
        lu, lw = np.linalg.norm(u), np.linalg.norm(w)
        u, w = u / lu, w / lw
        phi = float(np.arccos(np.clip(u @ w, -1.0, 1.0)))
        arc = None
        if phi > STRAIGHT:
            r = radius
            for _ in range(ARC_TRIES):
                t = r * np.tan(phi / 2.0)
                t = min(t, 0.5 * lu, 0.5 * lw)
                r_fit = t / np.tan(phi / 2.0)
                cand = _corner_arc(b, u, w, r_fit, phi)
                if constraint_gap(world, cand, clearance).min() >= gaps[k] - 1e-6:
                    arc = cand
                    break
                r *= 0.5
        out.append(densify(np.vstack([out[-1][-1:], arc[0] if arc is not None else b]), SAMPLE)[1:])
        out.append(arc if arc is not None else b[None])
    out.append(densify(np.vstack([out[-1][-1:], poly[-1]]), SAMPLE)[1:])
    dense = np.vstack(out)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(dense, axis=0), axis=1) > 1e-9])
    return dense[keep]


def build_guide(
    world,
    box,
    clearance,
    start,
    target,
    *,
    h_xy,
    h_z,
    margin,
    radius,
    cruise_h,
    cruise_v,
    accel,
    reach=0.0,
    v_h=None,
    v_v=None,
    widest=False,
) -> GuidePath:
    """The guide path from start to target with its speed cap (see the module docstring).

    h_xy, h_z m: the grid's cells; margin m: the grid path's gap to the obstacles, halved
    until a path exists (narrow passages), down to 0; radius m: the largest radius of the
    arcs that round the corners. cruise_h, cruise_v m/s: the reference's horizontal and
    vertical cruise limits; accel m/s^2: its acceleration, used to brake to rest at the target.
    reach m: the formation's largest slot distance from the leader; with the speed limits v_h,
    v_v m/s the cap also slows the reference in turns (``turn_cap``). widest: where the margin must shrink, the largest margin that still has a path (bisected,
    the ``widest_passage`` remedy), the path's shortening keeping WIDEST_SHARE of it, instead
    of the first halving that has one, kept to CHECK_SHARE: the path then runs through the
    middle of a narrow gate instead of along one of its sides.
    """
    start, target = np.asarray(start, float), np.asarray(target, float)

    centre = margin if widest else None

    def path(m):
        return grid_path(
            world, box, clearance, start, target, h_xy=h_xy, h_z=h_z, margin=m, centre=centre,
        )  # fmt: skip

    m = margin
    while True:
        try:
            poly = path(m)
            break
        except NoPathError:
            if m <= 0.0:
                raise
            m = 0.0 if m < MARGIN_FLOOR else m / 2.0
    if widest and m < margin:  # the widest_passage remedy: bisect between m and 2 m
        lo, hi = m, min(2.0 * m, margin) if m > 0.0 else MARGIN_FLOOR
        longest = WIDEST_DETOUR * _length(poly)
        for _ in range(WIDEST_STEPS):
            mid = 0.5 * (lo + hi)
            try:
                wider = path(mid)
            except NoPathError:
                hi = mid
                continue
            if _length(wider) > longest:  # wider, but round another way: not taken
                hi = mid
            else:
                poly, lo = wider, mid
        m = lo
    check = CHECK_SHARE * m
    step = CHECK_STEP_SHARE * min(h_xy, h_z)
    pulled = string_pull(world, clearance, poly, check, step, centre)
    dense = round_corners(world, clearance, pulled, radius, check)
    if reach > 0.0:
        dense = smooth_path(dense)
    return _with_speed_cap(dense, cruise_h, cruise_v, accel, reach, v_h, v_v)


def _length(poly: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(poly, axis=0), axis=1).sum())


def _with_speed_cap(
    dense: np.ndarray,
    cruise_h: float,
    cruise_v: float,
    accel: float,
    reach: float = 0.0,
    v_h: float | None = None,
    v_v: float | None = None,
) -> GuidePath:
    seg = np.diff(dense, axis=0)
    length = np.linalg.norm(seg, axis=1)
    s = np.concatenate([[0.0], np.cumsum(length)])
    if s[-1] <= 0.0:
        tangent = np.tile([1.0, 0.0, 0.0], (len(dense), 1))
        return GuidePath(dense, s, tangent, np.zeros(len(dense)))
    tan = seg / np.maximum(length, 1e-12)[:, None]
    tangent = np.vstack([tan, tan[-1:]])
    th = np.linalg.norm(tangent[:, :2], axis=1)
    tv = np.abs(tangent[:, 2])
    cap = np.minimum(cruise_h / np.maximum(th, 1e-9), cruise_v / np.maximum(tv, 1e-9))
    if reach > 0.0 and v_h is not None and v_v is not None:
        cap = np.minimum(cap, turn_cap(tangent, s, reach, v_h, v_v))
    cap = np.minimum(cap, np.sqrt(2.0 * accel * (s[-1] - s)))
    for i in range(len(cap) - 2, -1, -1):  # brake early enough for every later cap
        cap[i] = min(cap[i], np.sqrt(cap[i + 1] ** 2 + 2.0 * accel * (s[i + 1] - s[i])))
    return GuidePath(dense, s, tangent, cap)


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
    gap = constraint_gap(world, pts, clearance)
    bad = gap < thresholds[seg]
    if zone_thresholds is not None:
        bad = bad | (zone_gap(world, pts) < zone_thresholds[seg])
    return ~np.bincount(seg, weights=bad, minlength=len(bs)).astype(bool)


def _corner_arc(b, u, w, r, phi) -> np.ndarray:
    """Samples of the arc of radius r tangent to the lines into and out of corner b."""
    t = r * np.tan(phi / 2.0)
    p0, p1 = b - t * u, b + t * w
    inward = w - u
    inward /= np.linalg.norm(inward)
    centre = b + inward * r / np.cos(phi / 2.0)
    n = max(2, int(np.ceil(r * phi / SAMPLE)) + 1)
    x0, x1 = p0 - centre, p1 - centre
    ang = np.linspace(0.0, 1.0, n)[:, None] * phi
    # slerp between the two radius vectors (same length r, angle phi apart)
    return centre + (np.sin(phi - ang) * x0 + np.sin(ang) * x1) / np.sin(phi)


def densify(poly: np.ndarray, spacing: float) -> np.ndarray:
    """The polyline (M, 3) with each segment split evenly into pieces at most ``spacing`` m."""
    out = [poly[:1]]
    for a, b in itertools.pairwise(poly):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        out.append(a + np.linspace(0.0, 1.0, n + 1)[1:, None] * (b - a))
    return np.vstack(out)
