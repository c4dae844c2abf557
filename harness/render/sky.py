"""A sky that llvmpipe can afford, and the UAV bodies a frame cannot show.

MuJoCo's skybox (a cube map) is the most expensive layer of a llvmpipe frame: alone over a whole
960 x 540 frame it cost 12-15 ms of CPU, against about 2 ms for one flat layer of the same pixels
(measured on the 2-core machine; ``scripts/bench_render.py`` prints the frame's cost with this
sky and with the skybox side by side). ``SkyBands`` draws the sky as ``BANDS`` flat boxes just
inside the far plane, each a horizontal strip of the frame facing the camera, coloured by the
elevation of the strip's centre ray as the skybox's gradient colours it (``GRADIENT``, between
``mjcf.scene.SKY_HORIZON`` and ``SKY_ZENITH``). Their colour comes from emission (``EMISSION``
times rgba, rgba = colour / (EMISSION + 1)), so the scene's lights move it by about 1 %:
``tests/test_render_sky.py`` holds each band within 2.5 levels of 255 of its colour from four
view directions, lights on or off, and a built scene's frame within 12 levels (2 on average)
of the same frame over the skybox.

``hidden_bodies``: a quadrotor is half a metre across; at the nearest camera distance of the video
it covers less than a pixel, while its ~40 geoms (spheres, capsules and cylinders of hundreds of
triangles each) cost llvmpipe about 3 ms of vertex work a frame. The renders draw each UAV as its
marker (``RenderStyle.marker_px``, several pixels); the bodies smaller than ``min_px`` pixels at
that distance are hidden (geom alpha 0: ``mjv_updateScene`` skips them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from mjcf.scene import SKY_HORIZON, SKY_ZENITH, in_subtree

__all__ = ["BANDS", "EMISSION", "SkyBands", "hidden_bodies", "sky_colour"]

BANDS = 24  # horizontal strips of the frame; 24 steps of at most 3 levels of 255 each
EMISSION = 100.0  # the bands' emission: the lights add about 1/EMISSION of their colour
# MuJoCo's gradient skybox (builtin="gradient", its cube map's faces), read off renders of it:
# (sin(elevation), the fraction of the way from SKY_HORIZON to SKY_ZENITH) along rays from
# straight down to straight up; about (1 + sin) / 2, a little steeper near the horizon
GRADIENT = np.array([
    (-1.0, 0.0), (-0.994, 0.022), (-0.92, 0.081), (-0.833, 0.130), (-0.709, 0.189),
    (-0.557, 0.257), (-0.396, 0.326), (-0.244, 0.395), (-0.112, 0.453), (0.0, 0.502),
    (0.109, 0.551), (0.241, 0.610), (0.392, 0.679), (0.553, 0.748), (0.705, 0.816),
    (0.831, 0.875), (0.918, 0.924), (0.970, 0.963), (0.994, 0.983), (1.0, 1.0),
])  # fmt: skip
_BOX = mujoco.mjtGeom.mjGEOM_BOX
_FAR = 0.995  # of the far plane: behind everything the frame draws


def sky_colour(elevation_sin: np.ndarray) -> np.ndarray:
    """(K, 3) the sky's colour along rays of sin(elevation) ``elevation_sin`` (K,): the skybox
    gradient's colour there (``GRADIENT``), from the pale end straight down to the blue end
    straight up."""
    s = np.clip(np.asarray(elevation_sin, float), -1.0, 1.0)
    mix = np.interp(s, GRADIENT[:, 0], GRADIENT[:, 1])[:, None]
    return np.asarray(SKY_HORIZON) + mix * (np.asarray(SKY_ZENITH) - np.asarray(SKY_HORIZON))


class SkyBands:
    """Adds the sky's bands to a scene after ``mjv_updateScene`` (``add(scene, aspect)``)."""

    def __init__(self, bands: int = BANDS):
        if bands < 1:
            raise ValueError(f"bands must be at least 1, got {bands}")
        self.bands = bands
        edges = np.linspace(0.0, 1.0, bands + 1)
        self._lo, self._hi = edges[:-1], edges[1:]  # of the frame's height, bottom to top

    def add(self, scene: mujoco.MjvScene, aspect: float) -> int:
        """Append the bands to ``scene`` (its camera 0 already set); return how many fitted."""
        cam = scene.camera[0]
        pos, fwd, up = (np.asarray(a, float) for a in (cam.pos, cam.forward, cam.up))
        right = np.cross(fwd, up)
        near, far = float(cam.frustum_near), float(cam.frustum_far)
        dist = _FAR * far
        bottom, top = float(cam.frustum_bottom), float(cam.frustum_top)
        half_w = 0.5 * (top - bottom) * aspect
        x0, x1 = cam.frustum_center - half_w, cam.frustum_center + half_w
        scale = dist / near  # the near plane's window, at dist
        pad = 0.02 * (top - bottom) * scale  # covers the edges' rounding
        y = (bottom + np.concatenate([self._lo, [1.0]]) * (top - bottom)) * scale
        mid = 0.5 * (y[:-1] + y[1:])
        rays = fwd[None] * dist + mid[:, None] * up[None] + 0.5 * (x0 + x1) * scale * right[None]
        sin_el = rays[:, 2] / np.linalg.norm(rays, axis=1)
        colour = sky_colour(sin_el) / (EMISSION + 1.0)
        mat = np.column_stack([right, up, -fwd]).ravel()
        half = np.array([0.5 * (x1 - x0) * scale + pad, 0.0, 1e-3 * dist])
        centre_x = 0.5 * (x0 + x1) * scale
        added = 0
        for k in range(self.bands):
            if scene.ngeom >= scene.maxgeom:
                break
            half[1] = 0.5 * (y[k + 1] - y[k]) + (pad if k in (0, self.bands - 1) else 0.0)
            shift = pad / 2 if k == self.bands - 1 else (-pad / 2 if k == 0 else 0.0)
            centre = pos + dist * fwd + (mid[k] + shift) * up + centre_x * right
            g = scene.geoms[scene.ngeom]
            rgba = np.array([*colour[k], 1.0], np.float32)
            mujoco.mjv_initGeom(g, _BOX, half, centre, mat, rgba)
            g.emission, g.specular, g.shininess, g.reflectance = EMISSION, 0.0, 0.0, 0.0
            scene.ngeom += 1
            added += 1
        return added


def hidden_bodies(
    model: mujoco.MjModel, qpos_adr: Sequence[int], pixel: float, min_px: float = 1.0
) -> list[int]:
    """The geoms of the UAVs (the subtrees of the free joints at ``qpos_adr``) whose whole body
    is smaller than ``min_px`` pixels of ``pixel`` m: hidden, their markers drawn instead."""
    out: list[int] = []
    joints = {int(model.jnt_qposadr[j]): j for j in range(model.njnt)}
    for adr in qpos_adr:
        root = int(model.jnt_bodyid[joints[int(adr)]])
        geoms = np.flatnonzero(in_subtree(model, root)[model.geom_bodyid]).tolist()
        if not geoms:
            continue
        reach = max(_reach(model, g, root) for g in geoms)  # m, from the body's origin
        if 2.0 * reach < min_px * pixel:
            out.extend(geoms)
    return out


def _reach(model: mujoco.MjModel, geom: int, root: int) -> float:
    """m: an upper bound of the distance from ``root``'s origin to the geom's farthest point (the
    body chain's offsets summed, plus the geom's offset and bounding radius)."""
    total = float(np.linalg.norm(model.geom_pos[geom])) + float(model.geom_rbound[geom])
    body = int(model.geom_bodyid[geom])
    while body != root and body > 0:
        total += float(np.linalg.norm(model.body_pos[body]))
        body = int(model.body_parentid[body])
    return total if math.isfinite(total) else math.inf
