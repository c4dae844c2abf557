"""harness.render.sky: the flat sky shows the colour asked for whatever the lights, and a built
scene's frame with it looks like the skybox's; UAV bodies below a pixel are hidden."""

from __future__ import annotations

import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest

from harness.render.sky import EMISSION, SkyBands, hidden_bodies, sky_colour

W, H, BANDS = 160, 120, 6
LIT = """<mujoco><visual><headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35"/></visual>
<worldbody><light directional="true" dir="0.27 0.36 -0.89" diffuse="0.6 0.6 0.6"
ambient="0.1 0.1 0.1"/><geom type="sphere" size="0.01" rgba="1 1 1 0"/></worldbody></mujoco>"""


def _band_pixels(model, elevation: float, azimuth: float):
    """The sky's pixel at the middle row of each band, and the colour each should have
    (from the camera's frustum, computed here)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = mujoco.MjvCamera()
    cam.type, cam.distance = mujoco.mjtCamera.mjCAMERA_FREE, 10.0
    cam.elevation, cam.azimuth = elevation, azimuth
    with mujoco.Renderer(model, H, W) as r:
        r.update_scene(data, cam)
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = False
        assert SkyBands(BANDS).add(r.scene, W / H) == BANDS
        c = r.scene.camera[0]
        img = r.render()
    fwd, up = np.asarray(c.forward, float), np.asarray(c.up, float)
    rows, want = [], []
    for k in range(BANDS):
        f = (k + 0.5) / BANDS  # of the frame's height, from the bottom
        y = c.frustum_bottom + f * (c.frustum_top - c.frustum_bottom)
        ray = fwd * c.frustum_near + y * up
        rows.append(img[round((1.0 - f) * H - 0.5), W // 2].astype(float))
        want.append(255.0 * sky_colour(np.array([ray[2] / np.linalg.norm(ray)]))[0])
    return np.array(rows), np.array(want)


@pytest.mark.render
@pytest.mark.parametrize(
    "elevation, azimuth", [(0.0, 0.0), (-40.0, 70.0), (35.0, 200.0), (-85.0, 300.0)]
)
def test_each_band_shows_the_sky_colour_of_its_elevation(elevation, azimuth):
    got, want = _band_pixels(mujoco.MjModel.from_xml_string(LIT), elevation, azimuth)
    np.testing.assert_allclose(got, want, atol=2.5)


@pytest.mark.render
def test_the_lights_change_the_sky_by_about_one_percent():
    model = mujoco.MjModel.from_xml_string(LIT)
    lit, _ = _band_pixels(model, -20.0, 45.0)
    model.light_active[:] = 0
    model.vis.headlight.active = 0
    dark, want = _band_pixels(model, -20.0, 45.0)
    assert np.abs(lit - dark).max() <= 255.0 * 2.0 / EMISSION + 1.0
    np.testing.assert_allclose(dark, want, atol=2.5)


def _two_uavs():
    return mujoco.MjModel.from_xml_string("""<mujoco><worldbody>
    <body name="small_base" pos="0 0 1"><freejoint/><geom type="box" size=".15 .15 .03"/>
      <body pos=".1 0 0"><geom type="sphere" size=".05"/></body></body>
    <body name="big_base" pos="0 5 1"><freejoint/><geom type="box" size="20 20 1"/></body>
    </worldbody></mujoco>""")


def test_only_the_bodies_below_a_pixel_are_hidden():
    model = _two_uavs()
    adr = [int(model.jnt_qposadr[j]) for j in range(model.njnt)]
    small = [g for g in range(model.ngeom) if model.body_rootid[model.geom_bodyid[g]] == 1]
    assert sorted(hidden_bodies(model, adr, pixel=1.0)) == sorted(small)
    assert hidden_bodies(model, adr, pixel=0.1) == []  # 0.5 m across: 5 pixels of 0.1 m
    assert sorted(hidden_bodies(model, adr, pixel=100.0)) == list(range(model.ngeom))


@pytest.mark.render
def test_a_built_scene_looks_as_with_the_skybox(setup_of):
    pytest.importorskip("terrain.world")
    from harness.render import SceneRenderer
    from harness.render.camera import CameraPose
    from harness.render.terrain import render_model

    setup = setup_of("small")
    starts = np.array([u.start for u in setup.scenario.uav]) + [0.0, 0.0, 50.0]
    look = CameraPose(lookat=starts[0], distance=600.0, azimuth=45.0, elevation=-12.0)
    frames = []
    for built in (True, False):
        model = None if built else render_model(setup, distance=600.0, height=H, terrain_px=4.0)[0]
        with SceneRenderer(setup, model, width=W, height=H, terrain_distance=600.0) as r:
            frames.append(r.frame(starts, 0, camera=look).astype(float))
            assert (r._sky is not None) == built
    diff = np.abs(frames[0] - frames[1]).max(axis=2)
    sky = frames[1].mean(axis=2) > 200  # the pale sky of this low, level view
    assert sky.mean() > 0.2, "the view must show sky for this test to mean anything"
    assert diff.max() <= 12.0 and diff.mean() <= 2.0, (diff.max(), diff.mean())
    assert math.isfinite(diff.mean())


@pytest.mark.render
def test_the_videos_flat_terrain_keeps_the_textured_terrains_tone(setup_of):
    pytest.importorskip("terrain.world")
    from harness.render import RenderStyle, SceneRenderer
    from harness.render.camera import CameraPose
    from harness.render.style import VIDEO_STYLE

    setup = setup_of("small")
    starts = np.array([u.start for u in setup.scenario.uav])
    look = CameraPose(lookat=starts[0], distance=600.0, azimuth=45.0, elevation=-60.0)
    means = []
    for style in (RenderStyle(), VIDEO_STYLE):
        with SceneRenderer(setup, width=W, height=H, style=style, terrain_distance=600.0) as r:
            hf = r.model.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD
            assert (r.model.geom_matid[hf] == -1).all() != style.terrain_texture
            img = r.frame(starts, 0, camera=look, labels=False).astype(float)
            means.append(img[H // 2 :, :].reshape(-1, 3).mean(axis=0))  # the ground below
    np.testing.assert_allclose(means[1], means[0], rtol=0.12)
