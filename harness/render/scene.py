"""The offscreen scene renderer: a ``mujoco.Renderer`` over the run's scene with every UAV placed
from a flight, render-only markers, trails, planned paths and virtual targets.

``MUJOCO_GL`` is set by the package (``harness.render``) before this module imports mujoco.
If mujoco was imported earlier with ``MUJOCO_GL`` unset (it then picks GLFW, which needs a
display) and there is no display, ``SceneRenderer`` switches mujoco's offscreen context class to
EGL before making its renderer.

Scale: the scene is kilometres wide and a quadrotor half a metre, so each UAV also gets a
render-only marker (a sphere of ``RenderStyle.marker_px`` pixels, a heading arrow, its name) in
its colour (``harness.figures.uav_color``), and paths are drawn as pixel-wide lines
(``mjGEOM_LINE``: a capsule per segment costs ~0.15 ms on llvmpipe, a line almost nothing).
The near and far planes are set per frame from the camera distance (MuJoCo takes the model's
``vis.map.znear/zfar`` as multiples of ``stat.extent``). Shadows are off by default: on
llvmpipe the shadow pass more than doubles the cost of a frame, and over kilometres its map is
too coarse to show anything. The renderer writes ``model.vis`` (offscreen size, clip planes).
"""

from __future__ import annotations

import math
import os
import platform
from typing import Any

import mujoco  # after the package set MUJOCO_GL
import numpy as np

from ..figures.style import uav_color
from .camera import CameraPose, formation_pose, overview_pose
from .marks import add_drop_lines, add_goal, add_slots, ground_under, new_geom, polyline
from .overlays import blend_labels
from .sky import SkyBands, hidden_bodies
from .style import TERRAIN_FLAT_RGBA, RenderStyle
from .terrain import pixel_size, terrain_box, terrain_fills_view
from .track import Track, simplified
from .uavs import uav_qpos_addresses

__all__ = ["SceneRenderer"]

_SPHERE = mujoco.mjtGeom.mjGEOM_SPHERE
_ARROW = mujoco.mjtGeom.mjGEOM_ARROW
_EYE = np.eye(3).ravel()
_ZERO = np.zeros(3)


class SceneRenderer:
    """A ``mujoco.Renderer`` over the run's scene, with the UAVs placed from a flight.

    model: None builds the scene: with ``terrain_distance`` (m, the nearest camera distance
    it will be used at) its terrain decimated to ``style.terrain_px`` pixels there
    (``harness.render.terrain.render_model``, the result in ``self.decimation``), else
    ``mjcf.scene.build_model`` of the setup (``contract.setup.Setup``). A given model is drawn as it is. A context manager;
    ``close()`` frees the OpenGL context. One renderer per thread.
    """

    def __init__(
        self,
        setup: Any,
        model: mujoco.MjModel | None = None,
        *,
        width: int = 1280,
        height: int = 720,
        style: RenderStyle | None = None,
        show_terrain: bool = True,
        terrain_distance: float | None = None,
    ):
        if width < 16 or height < 16:
            raise ValueError(f"width and height must be at least 16 px, got {width} x {height}")
        _ensure_gl()
        self.style = style or RenderStyle()
        self.decimation = None
        built = model is None
        if built:
            model = self._build(setup, terrain_distance, height)
        scenario = setup.scenario
        self.setup, self.scenario, self.model = setup, scenario, model
        # m: paths are simplified to line_px pixels of the nearest view (None: even strides)
        self._line_tol = (
            None
            if terrain_distance is None
            else self.style.line_px
            * pixel_size(terrain_distance, float(model.vis.global_.fovy), height)
        )
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        model.vis.quality.offsamples = self.style.samples
        self._renderer = mujoco.Renderer(model, height, width)
        self._data = mujoco.MjData(model)
        self._qadr = uav_qpos_addresses(model, scenario.names)
        self._colors = [
            np.array([*uav_color(i), 1.0], np.float32) for i in range(len(scenario.names))
        ]
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._option = mujoco.MjvOption()
        self._tracks: dict[int, Track] = {}
        self._planned: dict[int, tuple[Any, list[np.ndarray]]] = {}
        self._hidden = self._hide(built, show_terrain, terrain_distance, height)
        # the scene built here gets the cheap sky; a given model is as it is
        self._sky = SkyBands() if built and self.style.sky == "bands" else None
        target = np.asarray(scenario.target.position, float)
        self._fallback_heading = target[:2]
        self.pose: CameraPose | None = None  # the camera of the last frame
        self.label_boxes = np.zeros((0, 4))  # px (column, row, w, h) of the last frame's names

    def _build(self, setup: Any, terrain_distance: float | None, height: int) -> mujoco.MjModel:
        """The scene of the setup; with a nearest distance, its terrain decimated for it."""
        if terrain_distance is not None:
            from .terrain import render_model

            model, self.decimation = render_model(
                setup, distance=terrain_distance, height=height, terrain_px=self.style.terrain_px
            )
            return model
        from mjcf.scene import build_model

        return build_model(setup.scenario, setup.world)

    def _hide(
        self, built: bool, show_terrain: bool, terrain_distance: float | None, height: int
    ) -> list[int]:
        """The geoms not drawn (alpha 0: ``mjv_updateScene`` skips them): the terrain when it is
        not shown; in a scene built here, the flat terrain colour of a style without texture,
        and, for a known nearest distance, the UAV bodies smaller than a pixel there
        (``harness.render.sky``)."""
        model = self.model
        hf = model.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD
        hidden = [] if show_terrain else [int(g) for g in np.flatnonzero(hf)]
        if built and not self.style.terrain_texture:
            model.geom_matid[hf] = -1
            model.geom_rgba[hf] = TERRAIN_FLAT_RGBA
        if built and terrain_distance is not None and self.style.body_min_px > 0:
            pixel = pixel_size(terrain_distance, float(model.vis.global_.fovy), height)
            hidden += hidden_bodies(model, self._qadr, pixel, self.style.body_min_px)
        self._hidden_alpha = model.geom_rgba[hidden, 3].copy()
        model.geom_rgba[hidden, 3] = 0.0
        return hidden

    @property
    def data(self) -> mujoco.MjData:
        """The MjData of the last frame: its UAV bodies where the frame put them."""
        return self._data

    @property
    def width(self) -> int:
        return self._renderer.width

    @property
    def height(self) -> int:
        return self._renderer.height

    def close(self) -> None:
        if self._hidden:
            self.model.geom_rgba[self._hidden, 3] = self._hidden_alpha
            self._hidden = []
        self._renderer.close()

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def track(self, source: Any) -> Track:
        key = id(source)
        if key not in self._tracks or self._tracks[key].source is not source:
            self._tracks[key] = Track(source, self.style.trail_points)
        return self._tracks[key]

    def pose_for(self, camera: str | CameraPose, tr: Track, when: float | int) -> CameraPose:
        """The camera pose of a named view ("overview", "follow") of a track at ``when``."""
        if isinstance(camera, CameraPose):
            return camera
        aspect = self.width / self.height
        fovy = float(self.model.vis.global_.fovy)
        if camera == "overview":
            return overview_pose(self.setup, fovy=fovy, aspect=aspect)
        if camera == "follow":
            return formation_pose(
                tr.state(when)[0],
                tr.heading(when, self._fallback_heading),
                fovy=fovy,
                aspect=aspect,
            )
        raise ValueError(f"camera must be 'overview', 'follow' or a CameraPose, got {camera!r}")

    def frame(
        self,
        flight_or_states: Any,
        index_or_time: float | int,
        *,
        camera: str | CameraPose = "follow",
        planned: np.ndarray | None = None,
        flown: bool = True,
        targets: np.ndarray | None = None,
        slots: np.ndarray | None = None,
        labels: bool | None = None,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """(H, W, 3) uint8: the scene with every UAV at ``index_or_time`` of the source.

        flight_or_states: a flight (``t``, ``p``, ``rpy``, ``v``), a plan (level attitude) or
        an array (U, 3) of positions. index_or_time: an int is a sample index, a float a time
        in s (positions interpolated). planned: (U, N, 3) paths drawn faint (all of them);
        flown: draw each UAV's path so far; targets: (U, 3) points drawn as small translucent
        spheres (the virtual targets T*_i; NaN rows skipped); slots: (W, 3) the wingmen's
        rigid slots (``harness.render.marks``); labels: the UAV names (None: the style's),
        placed apart (their boxes in ``self.label_boxes``). Each UAV's drop line and shadow and
        the mission's target are drawn as the style says (``drop_lines``, ``goal``).
        """
        source = flight_or_states
        if isinstance(source, np.ndarray | list | tuple):
            p = np.asarray(source, float).reshape(-1, 1, 3)
            tr = Track({"t": np.zeros(1), "p": p, "v": np.zeros_like(p)}, 2)
            flown, index_or_time = False, 0
        else:
            tr = self.track(source)
        if tr.p.shape[0] != len(self._qadr):
            raise ValueError(f"the source has {tr.p.shape[0]} UAVs, the scene {len(self._qadr)}")
        p, quat, v, k = tr.state(index_or_time)
        self._place(p, quat)
        pose = self.pose = self.pose_for(camera, tr, index_or_time)
        self._apply_camera(pose)
        self._update_scene()
        pix = 2.0 * math.tan(math.radians(self.model.vis.global_.fovy) / 2) / self.height
        cam = pose.position
        names = self._markers(p, v, cam, pix, self.style.labels if labels is None else labels)
        if targets is not None:
            self._targets(np.asarray(targets, float), cam, pix)
        self._marks(p, slots, cam, pix)
        self._paths(tr, k, p, flown, planned)
        img = self._renderer.render(out=out)
        self.label_boxes = np.zeros((0, 4))
        if names:
            at = self.project(np.array([q for _, q in names]))
            size = max(10, round(self.height / 34))
            self.label_boxes = blend_labels(img, [n for n, _ in names], at, size)
        return img

    def _marks(self, p: np.ndarray, slots, cam: np.ndarray, pix: float) -> None:
        """The drop lines and shadows, the slots and the target (``harness.render.marks``)."""
        s, scene = self.style, self._renderer.scene
        if s.drop_lines:
            add_drop_lines(scene, p, ground_under(self.setup, p), self._colors, cam, pix,
                           width=s.drop_px, shadow_px=s.shadow_px)  # fmt: skip
        if slots is not None:
            add_slots(scene, slots, self._colors, cam, pix, radius_px=s.slot_px)
        if s.goal:
            goal = np.asarray(self.scenario.target.position, float)
            ground = float(ground_under(self.setup, goal[None])[0])
            add_goal(scene, goal, ground, cam, pix, radius_px=s.goal_px)

    def project(self, points: np.ndarray) -> np.ndarray:
        """(K, 2) pixel (column, row) of world points (K, 3) in the last frame; NaN behind."""
        cam = self._renderer.scene.camera[0]
        pos, fwd, up = (np.asarray(a, float) for a in (cam.pos, cam.forward, cam.up))
        right = np.cross(fwd, up)
        rel = np.atleast_2d(np.asarray(points, float)) - pos
        z = rel @ fwd
        xn, yn = (rel @ right) * cam.frustum_near / z, (rel @ up) * cam.frustum_near / z
        half_h = 0.5 * (cam.frustum_top - cam.frustum_bottom)
        ndc_x = (xn - cam.frustum_center) / (half_h * self.width / self.height)
        ndc_y = (yn - 0.5 * (cam.frustum_top + cam.frustum_bottom)) / half_h
        px = np.stack([(ndc_x + 1) / 2 * self.width, (1 - ndc_y) / 2 * self.height], -1)
        px[z <= 0] = np.nan
        return px

    # -- internals -------------------------------------------------------------------------

    def _update_scene(self) -> None:
        """The scene of the placed UAVs and the camera, shadows as styled, and the sky: none
        where the terrain fills the view (the skybox costs a third of a llvmpipe frame even
        when the terrain hides all of it), else the flat bands or MuJoCo's skybox."""
        scene = self._renderer.scene
        self._renderer.update_scene(self._data, self._camera, self._option)
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.style.shadows
        sky = not terrain_fills_view(
            scene.camera[0], self.width / self.height, terrain_box(self.model, self._data)
        )
        scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = sky and self._sky is None
        if sky and self._sky is not None:
            self._sky.add(scene, self.width / self.height)

    def _paths(self, tr: Track, k: int, p: np.ndarray, flown: bool, planned) -> None:
        """Each UAV's flown trail up to sample ``k`` and the planned paths, faint."""
        if flown:
            for i in range(len(p)):
                pts = np.concatenate([tr.trail(i, k, self._line_tol), p[i][None]])
                self._polyline(pts, self._colors[i], self.style.flown_px)
        if planned is not None:
            for i, pts in enumerate(self._decimated(planned)):
                rgba = self._colors[i].copy()
                rgba[3] = self.style.planned_alpha
                self._polyline(pts, rgba, self.style.planned_px)

    def _place(self, p: np.ndarray, quat: np.ndarray) -> None:
        qpos = self._data.qpos
        for i, adr in enumerate(self._qadr):
            if np.all(np.isfinite(p[i])) and np.all(np.isfinite(quat[i])):
                qpos[adr : adr + 3] = p[i]
                qpos[adr + 3 : adr + 7] = quat[i]
        mujoco.mj_kinematics(self.model, self._data)
        mujoco.mj_camlight(self.model, self._data)

    def _apply_camera(self, pose: CameraPose) -> None:
        c = self._camera
        c.lookat[:] = pose.lookat
        c.distance, c.azimuth, c.elevation = pose.distance, pose.azimuth, pose.elevation
        extent = float(self.model.stat.extent) or 1.0
        w = self.scenario.world
        span = math.dist(w.lo, w.hi)
        self.model.vis.map.znear = max(0.05, 0.01 * pose.distance) / extent
        self.model.vis.map.zfar = (pose.distance + 2.0 * span) / extent

    def _new_geom(self):
        return new_geom(self._renderer.scene)

    def _markers(
        self, p: np.ndarray, v: np.ndarray, cam: np.ndarray, pix: float, labels: bool
    ) -> list[tuple[str, np.ndarray]]:
        """Add the markers; return the names to blend after the render, beside which points."""
        names: list[tuple[str, np.ndarray]] = []
        s = self.style
        sc = self._renderer.scene.camera[0]
        offset = np.asarray(sc.up, float) + 0.7 * np.cross(np.asarray(sc.forward, float), sc.up)
        for i, name in enumerate(self.scenario.names):
            if not np.all(np.isfinite(p[i])):
                continue
            scale = pix * max(float(np.linalg.norm(p[i] - cam)), 1.0)
            r = s.marker_px * scale
            if (g := self._new_geom()) is None:
                return names
            mujoco.mjv_initGeom(g, _SPHERE, np.array([r, r, r]), p[i], _EYE, self._colors[i])
            self._flat(g)
            speed = float(np.linalg.norm(v[i]))
            if speed > 0.5 and (g := self._new_geom()) is not None:
                mujoco.mjv_initGeom(g, _ARROW, _ZERO, _ZERO, _EYE, self._colors[i])
                tip = p[i] + v[i] / speed * s.arrow_px * scale
                mujoco.mjv_connector(g, _ARROW, 0.35 * r, p[i], tip)
                self._flat(g)
            if labels:  # beside the marker, not over it; blended after the render (overlays)
                names.append((str(name), p[i] + 1.3 * r * offset))
        return names

    @staticmethod
    def _flat(g) -> None:
        """Lit mostly by emission, no highlight: the marker shows its UAV's colour."""
        g.emission, g.specular, g.shininess = 0.25, 0.0, 0.0

    def _targets(self, targets: np.ndarray, cam: np.ndarray, pix: float) -> None:
        for i, q in enumerate(targets[: len(self._colors)]):
            if i == 0 or not np.all(np.isfinite(q)) or (g := self._new_geom()) is None:
                continue
            r = 0.5 * self.style.marker_px * pix * max(float(np.linalg.norm(q - cam)), 1.0)
            rgba = self._colors[i].copy()
            rgba[3] = 0.45
            mujoco.mjv_initGeom(g, _SPHERE, np.array([r, r, r]), q, _EYE, rgba)

    def _polyline(self, pts: np.ndarray, rgba: np.ndarray, width: float) -> None:
        polyline(self._renderer.scene, pts, rgba, width)

    def _decimated(self, planned: np.ndarray) -> list[np.ndarray]:
        key = id(planned)
        if key not in self._planned or self._planned[key][0] is not planned:
            arr = np.asarray(planned, float)
            if self._line_tol is not None:
                paths = [a[simplified(a, self._line_tol)] for a in arr]
            else:
                stride = max(1, math.ceil(arr.shape[1] / self.style.trail_points))
                paths = [np.concatenate([a[::stride], a[-1:]]) for a in arr]
            self._planned[key] = (planned, paths)
        return self._planned[key][1]


def _ensure_gl() -> None:
    """Use EGL if mujoco picked GLFW (MUJOCO_GL unset at its import) and there is no display."""
    from mujoco.rendering.classic import gl_context

    chosen = getattr(gl_context, "_MUJOCO_GL", "egl")
    headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if (
        platform.system() == "Linux"
        and chosen in ("", "glfw", "enable", "enabled", "on", "true", "1")
        and headless
    ):
        from mujoco.egl import GLContext

        gl_context.GLContext = GLContext
