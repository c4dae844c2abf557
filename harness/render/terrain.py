"""The renderer's own terrain: the scenario's heightfield decimated to what a frame can show.

The flight's model keeps the full grid (contacts need it); the renders get a coarser copy of
the same surface on fewer nodes. llvmpipe's cost of a frame grows with the terrain's triangles
(two a cell: 80,000 for the complex scenario's 181 x 221 grid at 25 m), while a pixel of the
video covers metres: the follow camera looks from about 1 km, where one 960 x 540 pixel spans
``pixel_size(1000, 45, 540)`` = 1.5 m, and the overview from 9 km (15 m a pixel).

``decimated(surface, max_error)`` keeps every s-th node (s as large as the error allows, the
last row and column always kept so the extent is the same) and returns the surface with the
largest height difference to the full one at the full grid's nodes, bilinear in both (MuJoCo
draws each cell as two triangles: the bilinear patch is the smooth reference of both).
``max_error`` comes from a pixel: ``pixel_size`` at the nearest look-at distance the renderer
will be used at, times ``RenderStyle.terrain_px``. Heights are exact at the kept nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from terrain.heightfield import Heightfield, grid_height

__all__ = [
    "Decimation",
    "decimated",
    "height_error",
    "pixel_size",
    "render_model",
    "scene_fovy",
    "terrain_box",
    "terrain_fills_view",
]

MAX_STRIDE = 32  # nodes: the coarsest grid tried keeps every 32nd node (800 m at 25 m)


def scene_fovy() -> float:
    """deg: the free camera's vertical field of view in a scene of ``mjcf.scene.build_spec``
    (which keeps MuJoCo's default), known before the scene is built."""
    return float(mujoco.MjSpec().visual.global_.fovy)


def pixel_size(distance: float, fovy: float, height: int) -> float:
    """m: the height of one pixel at ``distance`` (m) for a vertical field of view ``fovy``
    (deg) over ``height`` pixels (a pinhole camera, on its optical axis)."""
    return 2.0 * distance * math.tan(math.radians(fovy) / 2.0) / height


@dataclass(frozen=True)
class Decimation:
    """A coarser copy of a surface and how far it is from the full one."""

    surface: Heightfield  # the decimated grid, same extent
    stride: int  # every stride-th node kept (1: the full grid)
    error: float  # m, max |z_decimated - z_full| at the full grid's nodes
    bound: float  # m, the error it was allowed


def _coarse(surface: Any, stride: int) -> Heightfield:
    x, y, z = (np.asarray(a, float) for a in (surface.x, surface.y, surface.z))
    cols = np.unique(np.r_[np.arange(0, x.size, stride), x.size - 1])
    rows = np.unique(np.r_[np.arange(0, y.size, stride), y.size - 1])
    if stride > 1 and ((x.size - 1) % stride or (y.size - 1) % stride):
        # the last step would be shorter: spread the kept count evenly and sample bilinearly
        cols = np.linspace(x[0], x[-1], math.ceil((x.size - 1) / stride) + 1)
        rows = np.linspace(y[0], y[-1], math.ceil((y.size - 1) / stride) + 1)
        gx, gy = np.meshgrid(cols, rows)
        return Heightfield(cols, rows, grid_height(surface, gx, gy))
    return Heightfield(x[cols], y[rows], z[np.ix_(rows, cols)])


def height_error(full: Any, coarse: Heightfield) -> float:
    """m: max |coarse - full| at the full grid's nodes (coarse bilinear there)."""
    gx, gy = np.meshgrid(np.asarray(full.x, float), np.asarray(full.y, float))
    return float(np.max(np.abs(grid_height(coarse, gx, gy) - np.asarray(full.z, float))))


def decimated(surface: Any, max_error: float) -> Decimation:
    """The coarsest every-s-th-node copy of ``surface`` within ``max_error`` m of it (s from 1
    up, stopping at the first s over the bound, at most ``MAX_STRIDE``)."""
    best = Decimation(Heightfield(surface.x, surface.y, surface.z), 1, 0.0, float(max_error))
    for stride in range(2, MAX_STRIDE + 1):
        if min(np.size(surface.x), np.size(surface.y)) <= stride:
            break
        coarse = _coarse(surface, stride)
        err = height_error(surface, coarse)
        if not err <= max_error:
            break
        best = Decimation(coarse, stride, err, float(max_error))
    return best


def render_model(
    setup: Any, *, distance: float, height: int, terrain_px: float
) -> tuple[mujoco.MjModel, Decimation | None]:
    """The scene of ``setup`` (``contract.setup.Setup``; ``mjcf.scene.build_spec``) with its heightfield replaced by
    ``decimated(surface, terrain_px * pixel_size(distance, fovy, height))``: drawn within
    ``terrain_px`` pixels of the full terrain for a camera ``distance`` m away or farther. The
    heights are written after compiling in the full heightfield's frame (geom position, z
    range), as ``mjcf.scene.finish_model`` does. Returns the model and the decimation (None:
    the scene has no terrain)."""
    from mjcf.scene import build_spec
    from terrain.export import hfield_arrays

    spec = build_spec(setup.scenario, setup.world)
    surface = setup.world.surface
    hfields = [h for h in spec.hfields if h.name == "terrain"]
    if surface is None or not hfields:
        return spec.compile(), None
    bound = terrain_px * pixel_size(distance, float(spec.visual.global_.fovy), height)
    dec = decimated(surface, bound)
    full = hfield_arrays(surface)
    data = ((np.asarray(dec.surface.z) - full.pos[2]) / full.size[2]).astype(np.float32).ravel()
    h = hfields[0]
    h.nrow, h.ncol, h.userdata = dec.surface.y.size, dec.surface.x.size, list(data)
    model = spec.compile()
    hf = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, "terrain")
    adr = model.hfield_adr[hf]
    model.hfield_data[adr : adr + data.size] = data
    return model, dec


def terrain_box(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray | None:
    """(x0, x1, y0, y1, z0) m: the footprint and lowest height of the model's one heightfield
    (placed, unrotated, drawn), or None (none, several, rotated or hidden)."""
    hf = np.flatnonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD)
    if len(hf) != 1 or model.geom_rgba[hf[0], 3] == 0.0:
        return None
    g = int(hf[0])
    if not np.allclose(data.geom_xmat[g], np.eye(3).ravel()):
        return None
    sx, sy = model.hfield_size[model.geom_dataid[g], :2]
    x, y, z = data.geom_xpos[g]
    return np.array([x - sx, x + sx, y - sy, y + sy, z])


def terrain_fills_view(camera: Any, aspect: float, box: np.ndarray | None) -> bool:
    """Whether every ray of the frame hits the terrain, so that the sky cannot show.

    camera: the scene's ``mjvGLCamera`` after ``mjv_updateScene`` (pos, forward, up, frustum).
    The rays of the frame's four corners all point down and meet the plane of the terrain's
    lowest height inside its footprint ``box``: the rays of the frame then meet that plane in
    the convex quadrilateral they span, inside the footprint, so each one reaches the surface
    (at or above that plane) before, and nothing behind the terrain is seen.
    """
    if box is None:
        return False
    pos, fwd, up = (np.asarray(a, float) for a in (camera.pos, camera.forward, camera.up))
    right = np.cross(fwd, up)
    half_h = 0.5 * (camera.frustum_top - camera.frustum_bottom)
    xs = camera.frustum_center + np.array([-1.0, 1.0]) * half_h * aspect
    ys = np.array([camera.frustum_bottom, camera.frustum_top])
    rays = np.array([camera.frustum_near * fwd + x * right + y * up for x in xs for y in ys], float)
    if not np.all(rays[:, 2] < 0.0) or pos[2] <= box[4]:
        return False
    hit = pos[:2] + rays[:, :2] * ((box[4] - pos[2]) / rays[:, 2])[:, None]
    return bool(
        np.all((hit[:, 0] >= box[0]) & (hit[:, 0] <= box[1]))
        and np.all((hit[:, 1] >= box[2]) & (hit[:, 1] <= box[3]))
    )
