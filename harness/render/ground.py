"""The follow camera's ground: how much of a frame the terrain fills, and the pose that keeps
it filling most of the frame to the end of the mission.

Near the world's edge (the target of the paper's complex scenario sits 50 m inside it) or over
a ridge, the video's camera behind the formation, 50 deg down, saw mostly sky past the edge of
the terrain. ``ground_share`` is the share of a frame's rays (a ``RAYS`` grid) that meet the
ground: the horizontal plane at the terrain's height under the look-at point, inside the world
box. ``grounded`` keeps a pose whose share is at least ``MIN_GROUND``; else it moves the
look-at point inside the box (by ``EDGE_MARGIN`` of the view's half-width) and tries steeper
elevations, then azimuths turned toward the box's centre, in that order of preference, and
takes the first that reaches the share (the best one if none does).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

__all__ = ["EDGE_MARGIN", "MIN_GROUND", "ground_share", "grounded"]

MIN_GROUND = 0.7  # share of the frame the ground should fill
EDGE_MARGIN = 1.0  # of the view's half-width at the look-at point: its distance from the edge
RAYS = (16, 9)  # columns, rows of rays sampled (the share to 1/144)
ELEVATIONS = (0.0, -10.0, -20.0, -30.0, -39.0)  # deg added to the pose's elevation, in order
TURNS = (0.0, 45.0, -45.0, 90.0, -90.0, 180.0)  # deg added to its azimuth, in order


def _rays(pose: Any, fovy: float, aspect: float) -> np.ndarray:
    az, el = math.radians(pose.azimuth), math.radians(pose.elevation)
    fwd = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    right = np.array([math.sin(az), -math.cos(az), 0.0])
    up = np.cross(right, fwd)
    th = math.tan(math.radians(fovy) / 2)
    u = np.linspace(-1, 1, RAYS[1])[:, None, None] * th * up
    x = np.linspace(-1, 1, RAYS[0])[None, :, None] * th * aspect * right
    return (fwd + u + x).reshape(-1, 3)


def ground_share(pose: Any, fovy: float, aspect: float, lo, hi, z_ground: float) -> float:
    """The share of the frame's rays that meet the plane z = ``z_ground`` inside the box's
    x-y extent (lo, hi: (>= 2,) m) in front of the camera."""
    cam = pose.position
    d = _rays(pose, fovy, aspect)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (z_ground - cam[2]) / d[:, 2]
    hit = cam[None, :2] + np.where(s > 0, s, np.nan)[:, None] * d[:, :2]
    inside = (hit >= np.asarray(lo[:2])) & (hit <= np.asarray(hi[:2]))
    return float(np.mean(np.all(inside, axis=1)))


def grounded(pose: Any, fovy: float, aspect: float, lo, hi, z_ground: float) -> Any:
    """``pose`` (a ``camera.CameraPose``), or the nearest one to it (module doc) whose ground
    share is ``MIN_GROUND``."""
    if ground_share(pose, fovy, aspect, lo, hi, z_ground) >= MIN_GROUND:
        return pose
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    look = np.asarray(pose.lookat, float).copy()
    half = pose.distance * math.tan(math.radians(fovy) / 2) * aspect * EDGE_MARGIN
    margin = np.minimum(half, 0.5 * (hi[:2] - lo[:2]))
    look[:2] = np.clip(look[:2], lo[:2] + margin, hi[:2] - margin)
    inward = np.degrees(np.arctan2(*((0.5 * (lo[:2] + hi[:2]) - look[:2])[::-1])))
    # turn the way toward the box's centre first
    sign = 1.0 if ((inward - pose.azimuth + 180.0) % 360.0 - 180.0) >= 0 else -1.0
    best, best_share = pose, -1.0
    for turn in TURNS:
        for de in ELEVATIONS:
            el = max(pose.elevation + de, -89.0)
            cand = dataclasses.replace(
                pose, lookat=tuple(look), azimuth=pose.azimuth + sign * turn, elevation=el
            )
            share = ground_share(cand, fovy, aspect, lo, hi, z_ground)
            if share >= MIN_GROUND:
                return cand
            if share > best_share:
                best, best_share = cand, share
    return best
