"""Offscreen MuJoCo renders of a run: the still views and the video, through EGL.

EGL: ``MUJOCO_GL`` must name the OpenGL platform before ``import mujoco``; this package sets
``MUJOCO_GL=egl`` (unless the environment already says otherwise) before any of its modules
imports it, which works with a GPU's EGL and with Mesa's llvmpipe on a CPU.

The modules, each importing only those above it: ``style`` (``RenderStyle``), ``track`` (a
flight's positions over time, paths simplified to a tolerance), ``ground`` (the share of a
frame that shows ground, and a pose pitched until it is enough), ``camera`` (camera poses, the
video's follow-camera track), ``marks`` (the scorer's rigid slots, the target, drop lines and
shadows for altitude, each wingman's distance to its slot), ``overlays`` (clock, legend and
names placed without overlap, burned into the images),
``terrain`` (the renders' own model, its heightfield decimated to what the nearest view's
pixel covers), ``sky`` (the flat sky, the sub-pixel bodies), ``scene`` (``SceneRenderer``),
``encoder`` (H.264 through ffmpeg, optionally fed from its own thread), ``views``
(``render_views``: overview.png, formation_close.png), ``segments`` (the video's frames over
worker processes), ``video`` (``render_video``: flight.mp4) and ``worker`` (a worker process's
entry point).

Speed (``scripts/bench_render.py``): on llvmpipe a frame's cost grows with the terrain's
triangles, its texture, the skybox and the number of geoms, so the video and the views draw a
terrain decimated to ``RenderStyle.terrain_px`` pixels and paths simplified to
``RenderStyle.line_px`` pixels of their nearest camera distance, a flat sky of bands
(``sky``) where the terrain does not fill the view, no UAV body smaller than a pixel, the names
as blended sprites (``overlays``); the video also draws the terrain in one flat colour
(``style.VIDEO_STYLE``) and splits its frames over one worker process a core (``segments``,
``worker``), each encoding its block with libx264's cheapest preset.
"""

from __future__ import annotations

import logging
import os

os.environ.setdefault("MUJOCO_GL", "egl")
# PyOpenGL (under mujoco.egl) logs "No OpenGL_accelerate module loaded" at INFO on import: noise
logging.getLogger("OpenGL.acceleratesupport").setLevel(logging.WARNING)

from .camera import CameraPose, camera_track, formation_pose, overview_pose  # noqa: E402
from .overlays import blend, legend_overlay, text_overlay  # noqa: E402
from .scene import SceneRenderer  # noqa: E402  (imports mujoco)
from .style import RenderStyle  # noqa: E402
from .track import quat_from_rpy  # noqa: E402
from .uavs import uav_qpos_addresses  # noqa: E402
from .video import DEFAULT_FPS, DEFAULT_HEIGHT, DEFAULT_WIDTH, render_video  # noqa: E402
from .views import render_views, steady_time  # noqa: E402

__all__ = [
    "DEFAULT_FPS",
    "DEFAULT_HEIGHT",
    "DEFAULT_WIDTH",
    "CameraPose",
    "RenderStyle",
    "SceneRenderer",
    "blend",
    "camera_track",
    "formation_pose",
    "legend_overlay",
    "overview_pose",
    "quat_from_rpy",
    "render_video",
    "render_views",
    "steady_time",
    "text_overlay",
    "uav_qpos_addresses",
]
