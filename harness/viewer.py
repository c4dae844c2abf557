"""A finished run replayed in MuJoCo's interactive viewer (``mujoco.viewer.launch_passive``).

The run's scene (``mjcf.scene.build_model``) with every UAV placed from ``flight.npz`` at the
replay's clock; drawn into the viewer's user scene each frame: each UAV's planned path (faint),
its flown trail so far, a marker sphere (a quadrotor is sub-pixel from a kilometre away) and,
for a wingman, its virtual target T*_i of the plan at that time (a translucent sphere). A text
overlay shows the clock, the speed and the camera.

Keys (GLFW codes; the viewer's own shortcuts keep working): space play / pause; up / down
replay speed x2 / /2; right / left 10 s forward / back (of mission time); page up / page down
follow the next / previous UAV with a tracking camera, then the free camera again.

``replay(...)`` needs a display: a desktop, or Xvfb (CI: ``Xvfb :99 &``, ``DISPLAY=:99``,
``MUJOCO_GL=glfw``). ``frames`` stops after that many frames (the headless test);
``screenshot`` then saves what the viewer's camera sees, rendered offscreen by a
``mujoco.Renderer`` with the same geoms (the viewer's own framebuffer is not exposed).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ReplayClock", "replay"]

KEY_SPACE, KEY_RIGHT, KEY_LEFT, KEY_DOWN, KEY_UP, KEY_PAGE_UP, KEY_PAGE_DOWN = (
    32,
    262,
    263,
    264,
    265,
    266,
    267,
)
JUMP = 10.0  # s of mission time per right / left key
TRAIL_POINTS = 300  # at most this many points per drawn path (each a line geom per frame)


@dataclass
class ReplayClock:
    """The replay's state, changed by the keys (from the viewer's thread) and the loop."""

    t: float  # s, mission time shown
    t_end: float  # s
    speed: float = 10.0  # mission seconds per wall second
    paused: bool = False
    follow: int = -1  # the UAV followed by the camera, -1: the free camera
    n_uav: int = 1
    changed: bool = field(default=True)  # the camera must be set again

    def key(self, code: int) -> None:
        if code == KEY_SPACE:
            self.paused = not self.paused
        elif code == KEY_UP:
            self.speed = min(self.speed * 2.0, 1000.0)
        elif code == KEY_DOWN:
            self.speed = max(self.speed / 2.0, 0.125)
        elif code in (KEY_RIGHT, KEY_LEFT):
            step = JUMP if code == KEY_RIGHT else -JUMP
            self.t = float(np.clip(self.t + step, 0.0, self.t_end))
        elif code in (KEY_PAGE_UP, KEY_PAGE_DOWN):
            step = 1 if code == KEY_PAGE_UP else -1
            self.follow = (self.follow + 1 + step) % (self.n_uav + 1) - 1
            self.changed = True

    def advance(self, wall_dt: float) -> None:
        if not self.paused:
            self.t = min(self.t + self.speed * wall_dt, self.t_end)


def replay(
    run,
    *,
    at: float = 0.0,
    speed: float = 10.0,
    fps: float = 60.0,
    frames: int | None = None,
    screenshot: str | Path | None = None,
    size: tuple[int, int] = (1280, 720),
) -> int:
    """Replay ``run`` (``harness.run_folder.RunFiles``) until the window closes or ``frames``
    frames were shown; returns the number of frames shown. ``screenshot``: a PNG path."""
    import mujoco
    import mujoco.viewer

    from harness.render.marks import formation_marks
    from harness.render.track import Track, targets_at
    from harness.render.uavs import uav_qpos_addresses
    from mjcf.scene import build_model

    scenario, plan, flight = run.scenario, run.plan, run.flight
    model = build_model(scenario, run.setup.world)
    data = mujoco.MjData(model)
    qadr = uav_qpos_addresses(model, scenario.names)
    bodies = [int(model.jnt_bodyid[j]) for j in _free_joints(model, qadr)]
    track = Track(flight, TRAIL_POINTS)
    t0, t1 = float(track.t[0]), float(track.t[-1])
    clock = ReplayClock(t=float(np.clip(at, t0, t1)), t_end=t1, speed=speed)
    clock.n_uav = len(scenario.names)
    drawing = _Drawing(run.setup, plan, track, formation_marks(run.setup, plan, flight))
    _extend_view(model, scenario)
    shown = 0
    p = track.state(clock.t)[0]
    with mujoco.viewer.launch_passive(
        model, data, key_callback=clock.key, show_left_ui=False, show_right_ui=False
    ) as viewer:
        last = time.perf_counter()
        while viewer.is_running() and (frames is None or shown < frames):
            now = time.perf_counter()
            clock.advance(now - last)
            last = now
            with viewer.lock():
                p, quat, _, _ = track.state(clock.t)
                _place(model, data, qadr, p, quat)
                if clock.changed:
                    _set_camera(viewer.cam, clock.follow, bodies, scenario, mujoco)
                    clock.changed = False
                drawing.draw(viewer.user_scn, clock.t, p, targets_at(plan, clock.t), viewer.cam)
            viewer.set_texts(_texts(clock, scenario, mujoco))  # takes the lock itself
            viewer.sync()
            shown += 1
            time.sleep(max(0.0, 1.0 / fps - (time.perf_counter() - now)))
        camera = _copy_camera(viewer.cam, mujoco)
    _join_viewer_thread()
    if screenshot is not None:
        _screenshot(model, data, camera, drawing, clock, plan, p, screenshot, size)
    return shown


def _copy_camera(cam, mujoco):
    out = mujoco.MjvCamera()
    out.type, out.trackbodyid, out.fixedcamid = cam.type, cam.trackbodyid, cam.fixedcamid
    out.lookat[:] = cam.lookat
    out.distance, out.azimuth, out.elevation = cam.distance, cam.azimuth, cam.elevation
    return out


def _join_viewer_thread(timeout: float = 10.0) -> None:
    """Wait for the viewer's window thread to end after ``close``: a daemon thread still inside
    GLFW when the interpreter exits hangs or crashes it."""
    import threading

    for thread in threading.enumerate():
        if thread is not threading.current_thread() and "_launch_internal" in thread.name:
            thread.join(timeout)


def _free_joints(model, qadr) -> list[int]:
    return [int(np.flatnonzero(model.jnt_qposadr == a)[0]) for a in qadr]


def _extend_view(model, scenario) -> None:
    """Clip planes for a kilometre-wide scene (MuJoCo scales znear/zfar with the extent)."""
    w = scenario.world
    extent = float(model.stat.extent) or 1.0
    model.vis.map.znear = 0.5 / extent
    model.vis.map.zfar = 4.0 * math.dist(w.lo, w.hi) / extent


def _place(model, data, qadr, p, quat) -> None:
    import mujoco

    for i, adr in enumerate(qadr):
        if np.all(np.isfinite(p[i])):
            data.qpos[adr : adr + 3] = p[i]
            data.qpos[adr + 3 : adr + 7] = quat[i]
    mujoco.mj_kinematics(model, data)


def _set_camera(cam, follow: int, bodies, scenario, mujoco) -> None:
    w = scenario.world
    if follow < 0:
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = [(w.x[0] + w.x[1]) / 2, (w.y[0] + w.y[1]) / 2, w.z[0]]
        cam.distance = 1.2 * max(w.x[1] - w.x[0], w.y[1] - w.y[0])
        cam.azimuth, cam.elevation = 90.0, -45.0  # looking north: east to the right
    else:
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = bodies[follow]
        spacing = float(getattr(scenario.formation, "spacing", 100.0))
        cam.distance = max(60.0, 4.0 * spacing)
        cam.elevation = -25.0


def _texts(clock: ReplayClock, scenario, mujoco):
    who = "free camera" if clock.follow < 0 else f"following {scenario.names[clock.follow]}"
    state = "paused" if clock.paused else f"x{clock.speed:g}"
    keys = "space pause, up/down speed, left/right 10 s, page up/down follow"
    return (
        None,
        mujoco.mjtGridPos.mjGRID_TOPLEFT,
        f"t = {clock.t:7.1f} s / {clock.t_end:.1f} s  {state}",
        f"{who}    {keys}",
    )


class _Drawing:
    """Paths, trails, markers and targets added to a scene (a viewer's user_scn, a Renderer's)."""

    def __init__(self, setup: Any, plan: Any, track: Any, marks: Any = None):
        from harness.figures.style import uav_color

        scenario = setup.scenario
        self.setup, self.marks, self.track = setup, marks, track
        n = len(scenario.names)
        self.colors = [np.array([*uav_color(i), 1.0], np.float32) for i in range(n)]
        p = np.asarray(plan.p, float)
        stride = max(1, math.ceil(p.shape[1] / TRAIL_POINTS))
        self.planned = [np.concatenate([a[::stride], a[-1:]]) for a in p]
        self._static: dict[int, int] = {}  # id(scene) -> geoms of the planned paths in it

    def draw(self, scene, t: float, p: np.ndarray, targets, cam, *, append: bool = False) -> None:
        """Draw into ``scene``: a user scene keeps the planned paths drawn on the first call and
        redraws the rest; ``append`` draws everything after the scene's own geoms."""
        import mujoco

        if append:
            self._planned_lines(scene)
        elif self._static.get(id(scene)) is None:
            scene.ngeom = 0
            self._planned_lines(scene)
            self._static[id(scene)] = scene.ngeom
        else:
            scene.ngeom = self._static[id(scene)]
        size = max(1.0, 0.006 * float(cam.distance))  # m, a marker of about constant pixels
        eye = np.eye(3).ravel()
        tr = self.track
        k = tr.index(t)[0]
        for i, rgba in enumerate(self.colors):
            flown = np.concatenate([tr.p[i, : k + 1 : tr.stride], p[i][None]])
            self._line(scene, flown, rgba, 3.0)
            if np.all(np.isfinite(p[i])) and (g := _new(scene)) is not None:
                mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, [size] * 3, p[i], eye, rgba)
                g.label = str(self.setup.scenario.names[i])  # the viewer draws it beside
            if i > 0 and targets is not None and np.all(np.isfinite(targets[i])):
                if (g := _new(scene)) is not None:
                    ghost = rgba.copy()
                    ghost[3] = 0.4
                    r = 0.6 * size
                    mujoco.mjv_initGeom(
                        g, mujoco.mjtGeom.mjGEOM_SPHERE, [r] * 3, targets[i], eye, ghost
                    )

        self._marks(scene, t, p, cam)

    def _marks(self, scene, t: float, p: np.ndarray, cam) -> None:
        """The video's marks (``harness.render.marks``): drop lines, shadows, slots, target."""
        from harness.render.camera import CameraPose
        from harness.render.marks import add_drop_lines, add_goal, add_slots, ground_under

        pose = CameraPose(tuple(cam.lookat), float(cam.distance), cam.azimuth, cam.elevation)
        eye, pix = pose.position, 2.0 * math.tan(math.radians(45.0) / 2) / 720  # rad a pixel
        ground = ground_under(self.setup, p)
        add_drop_lines(scene, p, ground, self.colors, eye, pix, width=1.5, shadow_px=5.0)
        if self.marks is not None:
            add_slots(scene, self.marks.at(t)[0], self.colors, eye, pix, radius_px=6.0)
        goal = np.asarray(self.setup.scenario.target.position, float)
        add_goal(
            scene, goal, float(ground_under(self.setup, goal[None])[0]), eye, pix, radius_px=9.0
        )

    def _planned_lines(self, scene) -> None:
        for i, rgba in enumerate(self.colors):
            faint = rgba.copy()
            faint[3] = 0.35
            self._line(scene, self.planned[i], faint, 1.5)

    @staticmethod
    def _line(scene, pts: np.ndarray, rgba, width: float) -> None:
        import mujoco

        pts = pts[np.all(np.isfinite(pts), axis=1)]
        zero, eye = np.zeros(3), np.eye(3).ravel()
        for a, b in itertools.pairwise(pts):
            if (g := _new(scene)) is None:
                return
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, zero, zero, eye, rgba)
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width, a, b)


def _new(scene):
    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    return g


def _screenshot(model, data, cam, drawing, clock, plan, p, path, size) -> None:
    """The viewer camera's view, rendered offscreen with the same drawing, as a PNG."""
    import imageio.v3 as iio
    import mujoco

    from contract.atomic import atomic_path
    from harness.render.track import targets_at

    width, height = size
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    with mujoco.Renderer(model, height, width, max_geom=20000) as renderer:
        renderer.update_scene(data, camera=cam)
        drawing.draw(renderer.scene, clock.t, p, targets_at(plan, clock.t), cam, append=True)
        image = renderer.render()
    from harness.render.overlays import blend, legend_overlay, text_overlay
    from harness.render.video import ERRORS_HEADER, error_texts

    names = list(drawing.setup.scenario.names)
    errors = None if drawing.marks is None else drawing.marks.at(clock.t)[1]
    blend(image, text_overlay(f"t = {clock.t:7.1f} s", max(10, height // 32)), 10, 10)
    blend(
        image,
        legend_overlay(
            names, max(10, height // 45), error_texts(errors, len(names)), ERRORS_HEADER
        ),
        -10,
        10,
    )
    with atomic_path(Path(path)) as tmp:
        iio.imwrite(tmp, image, extension=".png")
