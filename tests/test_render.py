"""harness.render: the drones are where the flight says, the cameras look at them, the terrain
shows. Rendering tests (marked ``render``) need EGL: MUJOCO_GL=egl, Mesa's llvmpipe is enough."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest
from test_render_synthetic import (
    make_checked_setup,
    make_flight,
    make_model,
    make_plan,
    make_setup,
)

from harness.figures import uav_color
from harness.render import (
    CameraPose,
    SceneRenderer,
    blend,
    camera_track,
    legend_overlay,
    quat_from_rpy,
    render_views,
    steady_time,
    text_overlay,
    uav_qpos_addresses,
)

W, H = 320, 240


@pytest.fixture(scope="module")
def run():
    setup = make_setup()
    plan = make_plan(setup.scenario)
    return setup, plan, make_flight(plan)


@pytest.fixture(scope="module")
def renderer(run):
    setup = run[0]
    with SceneRenderer(setup, make_model(setup, sep="_"), width=W, height=H) as r:
        yield r


def _background(img: np.ndarray) -> np.ndarray:
    return img.max(axis=2) < 15  # the test scene has no skybox: black


def test_quaternion_is_zyx_euler():
    rng = np.random.default_rng(0)
    rpy = rng.uniform(-1.5, 1.5, (20, 3))
    q = quat_from_rpy(rpy)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=1e-12)
    for (r, p, y), qi in zip(rpy, q, strict=True):
        rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
        ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
        rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, qi)
        np.testing.assert_allclose(mat.reshape(3, 3), rz @ ry @ rx, atol=1e-12)


@pytest.mark.parametrize("sep", ["_", "/"])
def test_free_joints_found_by_name_prefix(run, sep):
    setup = run[0]
    scenario = setup.scenario
    model = make_model(setup, sep=sep)
    adr = uav_qpos_addresses(model, scenario.names)
    np.testing.assert_array_equal(adr, 7 * np.arange(5))
    # names matched, not order: reversed names give reversed addresses
    np.testing.assert_array_equal(
        uav_qpos_addresses(model, scenario.names[::-1]), 7 * np.arange(5)[::-1]
    )
    with pytest.raises(ValueError, match="one free joint per UAV"):
        uav_qpos_addresses(model, ("lead", "ghost"))


def test_a_name_that_prefixes_another_does_not_take_its_body():
    spec = mujoco.MjSpec()
    for name in ("lead_2", "lead", "w1", "w10"):  # bodies lead_2_base, lead_base, ...
        b = spec.worldbody.add_body(name=f"{name}_base")
        b.add_freejoint()
        b.add_geom(size=[0.1, 0, 0])
    model = spec.compile()
    np.testing.assert_array_equal(
        uav_qpos_addresses(model, ("lead", "lead_2", "w10", "w1")), [7, 0, 21, 14]
    )


def test_blend_is_alpha_compositing_clipped_to_the_image():
    img = np.full((10, 20, 3), 100, np.uint8)
    ov = np.zeros((4, 6, 4), np.uint8)
    ov[..., :3] = 200
    ov[:2, :, 3] = 255  # opaque top half, transparent bottom half
    blend(img, ov, -1, 3)  # 1 px from the right edge
    assert (img[3:5, 13:19] == 200).all() and (img[5:7, 13:19] == 100).all()
    assert (img[:, :13] == 100).all() and (img[:, 19:] == 100).all()
    blend(img, ov, 18, 8)  # half outside: clipped, no error
    assert (img[8:10, 18:20] == 200).all()


def test_overlays_hold_text():
    clock = text_overlay("t = 12.3 s", 20)
    assert clock.shape[2] == 4 and clock.shape[0] >= 20 and (clock[..., :3] == 255).any()
    legend = legend_overlay(["lead", "wingman1"], 16)
    assert legend.shape[0] > 2 * 16  # two lines
    assert (
        np.abs(legend[..., :3].astype(int) - [31, 119, 180]).sum(-1) < 3
    ).any()  # the lead's swatch


def test_camera_track_keeps_everyone_in_view_and_above_ground(run):
    setup, _plan, flight = run
    times = np.linspace(0.0, 300.0, 121)
    poses = camera_track(flight, times, setup, smooth_s=5.0)
    az = np.array([p.azimuth for p in poses])
    assert np.abs(np.diff(az)).max() < 10.0  # smooth: no swings between frames
    surf = setup.world.surface
    for t, pose in zip(times, poses, strict=True):
        cam = pose.position
        k = np.searchsorted(flight.t, t)
        spread = np.linalg.norm(flight.p[:, k] - np.asarray(pose.lookat), axis=1).max()
        assert pose.distance > spread  # the camera is outside the group, looking at it
        ix, iy = np.abs(surf.x - cam[0]).argmin(), np.abs(surf.y - cam[1]).argmin()
        assert cam[2] > surf.z[iy, ix]


def test_camera_track_lets_a_crashed_uav_go(run):
    setup, _, flight = run
    p = flight.p.copy()
    down = flight.t > 100.0
    p[4, down] = p[4, np.argmax(down)] * [1, 1, 0]  # wingman4 lies where it fell ...
    p[3, down] = np.nan  # ... and wingman3's log stops (NaN)
    crashed = SimpleNamespace(
        **{**vars(flight), "p": p, "crash_time": np.array([np.nan] * 3 + [100.0] * 2)}
    )
    times = np.linspace(0.0, 300.0, 61)
    poses = camera_track(crashed, times, setup, smooth_s=5.0)
    assert all(np.all(np.isfinite(pose.lookat)) and np.isfinite(pose.distance) for pose in poses)
    late = times > 150.0
    stuck = np.linalg.norm(p[4, -1] - np.array([pose.lookat for pose in poses])[late], axis=1)
    assert np.all(np.array([pose.distance for pose in poses])[late] < stuck)  # not zoomed out to it


def test_steady_time_is_inside_the_formed_stretch(run):
    _, plan, _ = run
    t = steady_time(plan)  # the synthetic errors fall below 10 m at 20 ln(300 / 8.5) = 71 s
    assert t == pytest.approx((20.0 * np.log(300.0 / 8.5) + 300.0) / 2, abs=2.0)
    assert plan.formed_time[1:].max() < t


@pytest.mark.render
def test_overview_shows_the_terrain_below_an_empty_sky(renderer, run):
    _setup, plan, flight = run
    img = renderer.frame(
        flight, 150.0, camera="overview", planned=plan.p, flown=False, labels=False
    )
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    assert img.std() > 20
    ground = ~_background(img)
    assert ground[: H // 8].mean() < 0.02  # top rows: sky
    assert ground[H // 2 :].mean() > 0.3  # the terrain fills the lower part ...
    rows = np.nonzero(ground)[0]
    assert rows.mean() > 0.5 * H  # ... and sits in the lower half
    green = (img[..., 1] > img[..., 0] + 10) & (img[..., 1] > img[..., 2] + 10)
    assert green[H // 2 :].mean() > 0.2  # the heightfield's own colour, not only lines


@pytest.mark.render
@pytest.mark.parametrize("camera", ["follow", "overview"])
def test_each_drone_marker_is_at_its_projected_pixel(renderer, run, camera):
    setup, plan, flight = run
    img = renderer.frame(flight, 200.0, camera=camera, planned=plan.p, labels=False)
    p = renderer.track(flight).state(200.0)[0]
    px = renderer.project(p)
    assert np.all(np.isfinite(px)) and np.all((px >= 0) & (px < [W, H]))
    for i in range(len(p)):
        c, r = np.round(px[i]).astype(int)
        win = img[max(r - 2, 0) : r + 3, max(c - 2, 0) : c + 3].reshape(-1, 3).astype(float)
        dist = np.linalg.norm(win - 255 * np.array(uav_color(i)), axis=1)
        assert dist.min() < 60, f"{setup.names[i]}: no pixel of its colour at {c, r}"
    # the check discriminates: far from every marker, no pixel has the leader's colour
    far = img[H - 12 :, :12].reshape(-1, 3).astype(float)
    assert np.linalg.norm(far - 255 * np.array(uav_color(0)), axis=1).min() > 60


def _uav_bodies(model, qpos_adr):
    free = {int(model.jnt_qposadr[j]): int(model.jnt_bodyid[j]) for j in range(model.njnt)}
    return [free[int(a)] for a in qpos_adr]


@pytest.mark.render
def test_each_uav_body_is_placed_from_the_flight(renderer, run):
    setup, _, flight = run
    renderer.frame(flight, 123, camera="follow")  # an int: sample 123
    bodies = _uav_bodies(renderer.model, uav_qpos_addresses(renderer.model, setup.names))
    np.testing.assert_allclose(renderer.data.xpos[bodies], flight.p[:, 123], atol=1e-9)
    quat = np.array(renderer.data.xquat[bodies])
    np.testing.assert_allclose(
        np.abs((quat * quat_from_rpy(flight.rpy[:, 123])).sum(1)), 1.0, atol=1e-9
    )


@pytest.mark.render
def test_the_real_scene_places_every_uav():
    pytest.importorskip("terrain.world")  # the scenario loader needs the terrain package
    from harness.setup import load_setup

    setup = load_setup(Path(__file__).parents[1] / "scenarios" / "complex.toml")
    scenario = setup.scenario
    starts = np.array([u.start for u in scenario.uav]) + [0.0, 0.0, 50.0]
    with SceneRenderer(setup, width=W, height=H) as r:  # mjcf.scene.build_model
        img = r.frame(starts, 0, camera="overview")
        bodies = _uav_bodies(r.model, uav_qpos_addresses(r.model, scenario.names))
        np.testing.assert_allclose(r.data.xpos[bodies], starts, atol=1e-9)
        assert img.std() > 10


@pytest.mark.render
def test_a_camera_pointed_away_sees_no_drone(renderer, run):
    _setup, _, flight = run
    p = renderer.track(flight).state(200.0)[0]
    ahead = p.mean(0) + [2000.0, 0.0, 0.0]
    away = CameraPose(tuple(ahead), 1000.0, 0.0, 0.0)  # 1 km east of the group, looking east
    assert np.all(p[:, 0] < away.position[0])
    img = renderer.frame(flight, 200.0, camera=away, flown=False, labels=False)
    dist = np.linalg.norm(img.reshape(-1, 3) - 255 * np.array(uav_color(1)), axis=1)
    assert dist.min() > 60


@pytest.mark.render
def test_positions_array_as_source(renderer, run):
    setup = run[0]
    img = renderer.frame(np.array([u.start for u in setup.scenario.uav]), 0, camera="follow")
    assert img.shape == (H, W, 3) and img.std() > 10


@pytest.mark.render
def test_render_views_writes_both_pngs(run, tmp_path):
    import imageio.v3 as iio

    _, plan, flight = run
    setup = make_checked_setup()  # a real scenario: the views' steady time judges the formation
    paths = render_views(setup, plan, flight, tmp_path, model=make_model(setup), width=W, height=H)
    assert [p.name for p in paths] == ["overview.png", "formation_close.png"]
    for p in paths:
        img = iio.imread(p)
        assert img.shape == (H, W, 3) and img.std() > 20
    assert sorted(f.name for f in tmp_path.iterdir()) == ["formation_close.png", "overview.png"]


@pytest.mark.render
def test_renders_when_mujoco_was_imported_before_without_mujoco_gl(tmp_path):
    """`uavform run` imports mujoco for the flight before the renderer: GLFW, no display."""
    code = (
        f"import mujoco, sys; sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from test_render_synthetic import make_setup, make_model\n"
        "from harness.render import SceneRenderer\n"
        "sc = make_setup()\n"
        "with SceneRenderer(sc, make_model(sc), width=64, height=48) as r:\n"
        "    img = r.frame([u.start for u in sc.scenario.uav], 0, camera='overview')\n"
        "assert img.std() > 5, img.std()\n"
    )
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")
    }
    proc = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
