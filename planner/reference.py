"""An estimate of the shortest collision-free path, the yardstick of the leader's path length.

The same constraints as the planner's (terrain + clearance, zones, the box), with no margin:
Dijkstra on a 26-connected 3-D grid of the box (``planner.guide.grid_path`` at margin 0),
line-of-sight string pulling with exact geometry, then an elastic-band shortening in which each
interior vertex moves toward the midpoint of its neighbours as far as the segments stay clear
(bisection), until the length stops improving. The result is a collision-free path, so its
length is an upper bound of the true shortest length (to within the grid's choice of
homotopy); the straight segment start-target is a lower bound. Both are reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .guide import densify, grid_path, segments_clear, string_pull

SAMPLE_STEP = 5.0  # m, spacing of the clearance checks along a segment


@dataclass(frozen=True)
class Reference:
    """The shortest-path estimate between two points."""

    points: np.ndarray  # (M, 3) m, the collision-free polyline
    length: float  # m, its length (an upper bound of the shortest)
    straight: float  # m, |target - start| (a lower bound)


def shortest_path(
    world,
    box,
    clearance: float,
    start,
    target,
    *,
    h_xy: float = 25.0,
    h_z: float = 12.5,
    sweeps: int = 200,
) -> Reference:
    """The shortest-path estimate from ``start`` to ``target`` (3,) m over ``world``."""
    start, target = np.asarray(start, float), np.asarray(target, float)
    poly = grid_path(world, box, clearance, start, target, h_xy=h_xy, h_z=h_z, margin=0.0)
    poly = string_pull(world, clearance, poly, 0.0, SAMPLE_STEP)
    poly = densify(poly, 4.0 * h_xy)  # vertices for the band to move
    best = _polyline_length(poly)
    for _ in range(sweeps):
        poly = _band_sweep(world, clearance, poly)
        length = _polyline_length(poly)
        if best - length < 1e-4 * best:
            best = min(best, length)
            break
        best = length
    return Reference(
        points=poly, length=_polyline_length(poly), straight=float(np.linalg.norm(target - start))
    )


def _polyline_length(poly: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(poly, axis=0), axis=1).sum())


def _band_sweep(world, clearance: float, poly: np.ndarray) -> np.ndarray:
    """One Gauss-Seidel sweep: each interior vertex toward its neighbours' midpoint, the
    longest clear move of 1, 1/2, 1/4, ... of the way."""
    poly = poly.copy()
    for i in range(1, len(poly) - 1):
        a, c = poly[i - 1], poly[i + 1]
        goal = 0.5 * (a + c)
        step = goal - poly[i]
        for f in (1.0, 0.5, 0.25, 0.125):
            cand = poly[i] + f * step
            ends = np.vstack([cand, c])
            ok_a = segments_clear(world, clearance, a, cand[None], np.array([-1e-6]), SAMPLE_STEP)
            ok_c = segments_clear(world, clearance, cand, ends[1:], np.array([-1e-6]), SAMPLE_STEP)
            if ok_a[0] and ok_c[0]:
                poly[i] = cand
                break
    return poly
