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

from .guide_grid import (
    NoPathError,
    constraint_gap,
    grid_path,
    segments_clear,
    zone_gap,
)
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
# widest_passage: the bisection's steps (a 160 m margin to 2.5 m)
WIDEST_STEPS = 6
# widest_passage: a wider margin is taken only while its grid path is at most this much longer
# than the first one found (a wider margin round another way, a ridge's farther saddle, is a
# detour, not the middle of the same passage)
WIDEST_DETOUR = 1.05
# widest_passage: the share of the zone gaps at a segment's ends that the shortened path keeps
# (a line of sight that would pull a path centred in a gate toward one of its sides is not taken)
WIDEST_SHARE = 0.75
ARC_TRIES = 8  # a corner's arc radius is halved at most this often to fit (300 m -> 2.3 m)
STRAIGHT = 1e-3  # rad: a corner turning less is left as it is (an arc would be too flat)
MARGIN_FLOOR = 1.0  # m: the grid margin, halved while no path exists, drops to 0 below this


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


def string_pull(world, clearance, poly: np.ndarray, margin, step: float, centre=None) -> np.ndarray:
    """Greedy line-of-sight shortening of a polyline (M, 3).

    From each kept vertex, jump to the farthest later vertex whose straight segment keeps a gap
    of at least min(margin, the gaps at both ends) (sampled every ``step`` m, exact geometry).
    With ``centre`` (m, ``widest_passage``) the segment also keeps a zone gap of WIDEST_SHARE
    x min(centre, the zone gaps at both ends): the shortening does not pull a path centred in a
    gate back to one of its sides.
    """
    zones = zone_gap(world, poly)
    gaps = np.minimum(constraint_gap(world, poly, clearance, zones), margin)
    zg = None if centre is None else WIDEST_SHARE * np.minimum(zones, centre)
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
    v_v m/s the cap also slows the reference in turns (``turn_cap``). widest (the
    ``widest_passage`` remedy): the grid path's cost weighted by the zones' nearness
    (``guide_grid.grid_path``'s ``centre``), and where the margin must shrink, the widest one
    whose path is at most WIDEST_DETOUR longer (``_widest``) instead of the first halving that
    has one, the shortening keeping WIDEST_SHARE of the zone gaps: the path then runs through
    the middle of a narrow gate instead of along one of its sides.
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
    if widest and m < margin:  # the widest_passage remedy
        poly, m = _widest(path, poly, m, margin)
    check = CHECK_SHARE * m
    step = CHECK_STEP_SHARE * min(h_xy, h_z)
    pulled = string_pull(world, clearance, poly, check, step, centre)
    dense = round_corners(world, clearance, pulled, radius, check)
    if reach > 0.0:
        dense = smooth_path(dense)
    return _with_speed_cap(dense, cruise_h, cruise_v, accel, reach, v_h, v_v)


def _widest(path, poly: np.ndarray, m: float, margin: float) -> tuple[np.ndarray, float]:
    """The widest margin in [m, min(2 m, margin)] whose grid path ``path(margin)`` has one at
    most WIDEST_DETOUR longer than ``poly`` (found at m), bisected: (that path, its margin)."""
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
    return poly, lo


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
