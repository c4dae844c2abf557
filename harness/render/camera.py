"""Camera poses: a free camera's pose, the overview of the world, a view that holds the whole
formation, and the smoothed follow-camera track of the video (kept above the terrain)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from terrain.heightfield import grid_height

from ..figures.series import field_of
from ..figures.surface import surface_of
from .ground import grounded
from .style import RenderStyle
from .track import Track

__all__ = ["CameraPose", "camera_track", "formation_pose", "overview_pose"]


@dataclass(frozen=True)
class CameraPose:
    """A free camera: it looks at ``lookat`` from ``distance`` along azimuth / elevation."""

    lookat: tuple[float, float, float]  # m, world ENU
    distance: float  # m
    azimuth: float  # deg, direction of view in the x-y plane, from +x toward +y
    elevation: float  # deg, negative looks down

    @property
    def position(self) -> np.ndarray:
        """(3,) m, where the camera is."""
        az, el = math.radians(self.azimuth), math.radians(self.elevation)
        forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        return np.asarray(self.lookat, float) - self.distance * forward


def _view_fit(radius: float, fovy: float, aspect: float, margin: float) -> float:
    half = math.radians(fovy) / 2
    half = min(half, math.atan(math.tan(half) * aspect))
    return margin * radius / math.sin(half)


def overview_pose(setup: Any, *, fovy: float = 45.0, aspect: float = 16 / 9) -> CameraPose:
    """The whole world box of the setup (``contract.setup.Setup``), seen from behind the
    starts toward the target, 40 deg down."""
    scenario = setup.scenario
    w = scenario.world
    lo, hi = np.array(w.lo, float), np.array(w.hi, float)
    surface = surface_of(setup)
    ground = float(np.mean(surface.z)) if surface is not None else lo[2]
    top = float(np.max(surface.z)) if surface is not None else lo[2]
    centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (ground + top) / 2])
    radius = 0.5 * math.hypot(hi[0] - lo[0], hi[1] - lo[1])
    starts = np.array([u.start for u in scenario.uav], float)
    heading = np.asarray(scenario.target.position, float)[:2] - starts[:, :2].mean(axis=0)
    azimuth = math.degrees(math.atan2(heading[1], heading[0])) if np.any(heading) else 45.0
    return CameraPose(tuple(centre), _view_fit(radius, fovy, aspect, 0.95), azimuth, -40.0)


def formation_pose(
    p: np.ndarray,
    heading: float,
    *,
    fovy: float = 45.0,
    aspect: float = 16 / 9,
    min_distance: float = 80.0,
    elevation: float = -50.0,
    side: float = 20.0,
    centre: np.ndarray | None = None,
) -> CameraPose:
    """A view of all UAVs at positions p (U, 3), from behind their heading (deg) and one side,
    at the centre of their bounding box (or at ``centre``), far enough to hold them all."""
    p = np.asarray(p, float)
    p = p[np.all(np.isfinite(p), axis=1)]
    if not len(p):
        raise ValueError("formation_pose needs at least one finite position")
    centre = 0.5 * (p.min(0) + p.max(0)) if centre is None else np.asarray(centre, float)
    radius = float(np.linalg.norm(p - centre, axis=1).max()) + 15.0
    d = max(min_distance, _view_fit(radius, fovy, aspect, 1.1))
    return CameraPose(tuple(centre), d, heading + side, elevation)


def camera_track(
    source: Any,
    times: np.ndarray,
    setup: Any,
    *,
    smooth_s: float = 10.0,
    fovy: float = 45.0,
    aspect: float = 16 / 9,
    style: RenderStyle | None = None,
) -> list[CameraPose]:
    """Follow-camera poses at ``times`` (s), smoothed with a Gaussian of ``smooth_s`` s.

    Every UAV not yet crashed is kept in view, and the ground fills most of each raw pose's
    frame (``harness.render.ground.grounded``: near the world's edge the look-at point moves
    inside and the camera pitches down or turns inward). The look-at point and the azimuth (unwrapped)
    are smoothed; the distance is the one that fits the group around the smoothed look-at
    point, widened ahead of need (a running max over +-2 sigma) before smoothing and never
    below need after it. The elevation is then raised where the camera would be under the
    terrain plus ``style.terrain_clearance``.
    """
    style = style or RenderStyle()
    tr = Track(source, 2)
    fallback = np.asarray(setup.scenario.target.position, float)[:2]
    crash = field_of(source, "crash_time")
    crash = np.inf if crash is None else np.nan_to_num(np.asarray(crash, float), nan=np.inf)
    groups, raw = [], []
    lo, hi = np.asarray(setup.scenario.world.lo, float), np.asarray(setup.scenario.world.hi, float)
    surface = surface_of(setup)
    for t in times:
        p = tr.state(float(t))[0]
        keep = (crash > t) & np.all(np.isfinite(p), axis=1)  # a crashed UAV is drawn, not followed
        groups.append(p[keep] if np.any(keep) else (groups[-1] if groups else np.zeros((1, 3))))
        pose = formation_pose(groups[-1], tr.heading(float(t), fallback), fovy=fovy, aspect=aspect)
        ground = lo[2] if surface is None else float(grid_height(surface, *pose.lookat[:2]))
        raw.append(grounded(pose, fovy, aspect, lo, hi, ground))  # harness.render.ground
    look = np.array([r.lookat for r in raw])
    az = np.unwrap(np.radians([r.azimuth for r in raw]))
    el = np.array([r.elevation for r in raw])
    sigma = smooth_s / max(float(np.median(np.diff(times))), 1e-9) if len(times) > 1 else 0.0
    if sigma > 0:
        look, az = _smooth(look, sigma), _smooth(az, sigma)
    need = np.array(
        [
            formation_pose(g, 0.0, fovy=fovy, aspect=aspect, centre=c).distance
            for g, c in zip(groups, look, strict=True)
        ]
    )
    d = np.exp(_smooth_above(np.log(need), sigma))
    if surface is not None:
        back = (d * np.cos(np.radians(el)))[:, None] * np.stack([np.cos(az), np.sin(az)], -1)
        cam_xy = look[:, :2] - back
        rise = (
            grid_height(surface, cam_xy[:, 0], cam_xy[:, 1]) + style.terrain_clearance - look[:, 2]
        )
        depression = np.maximum(-el, np.degrees(np.arcsin(np.clip(rise / d, -1.0, 0.97))))
        el = -_smooth_above(depression, sigma)
    return [
        CameraPose(tuple(look[i]), float(d[i]), float(np.degrees(az[i])), float(el[i]))
        for i in range(len(times))
    ]


def _smooth_above(x: np.ndarray, sigma: float) -> np.ndarray:
    """A smooth curve never below ``x`` (N,): a running max over +-2 sigma, smoothed, then
    the max with x (which only shows where x rises faster than the smoothing)."""
    from scipy.ndimage import maximum_filter1d

    if sigma <= 0 or len(x) < 2:
        return x
    return np.maximum(
        _smooth(maximum_filter1d(x, 2 * math.ceil(2 * sigma) + 1, mode="nearest"), sigma), x
    )


def _smooth(a: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 that keeps straight lines straight up to the ends (pads
    by point reflection about the end values, where "nearest" would bend a steady motion)."""
    from scipy.ndimage import gaussian_filter1d

    n = min(len(a) - 1, math.ceil(4 * sigma))
    padded = np.concatenate([2 * a[:1] - a[n:0:-1], a, 2 * a[-1:] - a[-2 : -n - 2 : -1]])
    return gaussian_filter1d(padded, sigma, axis=0, mode="nearest")[n : n + len(a)]
