"""harness.render.terrain and the path simplification: the renders' terrain and lines are
coarser than the data only by what a pixel of the nearest view covers.

Known answers: on z = k x^2 a chord over s nodes of spacing h misses the curve by at most
k h^2 floor(s/2) ceil(s/2) at a node (k (s h / 2)^2 at the middle node of an even s); a plane
is decimated exactly; a pixel of a 45 deg, 540 px view at 1,000 m is 2000 tan(22.5 deg) / 540 m.
"""

from __future__ import annotations

import itertools
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest

from harness.render.terrain import decimated, height_error, pixel_size, render_model
from harness.render.track import Track, simplified
from terrain.heightfield import Heightfield, grid_height

H = 25.0  # m, grid spacing of the synthetic surfaces


def parabola(k: float = 1e-3, n: int = 61) -> Heightfield:
    x = np.arange(n) * H
    y = np.arange(n) * H
    return Heightfield(x, y, np.tile(k * (x - x.mean()) ** 2, (n, 1)))


def test_a_pixel_is_the_pinhole_footprint():
    assert pixel_size(1000.0, 45.0, 540) == pytest.approx(
        2000.0 * math.tan(math.radians(22.5)) / 540
    )
    assert pixel_size(2000.0, 45.0, 540) == pytest.approx(2 * pixel_size(1000.0, 45.0, 540))


def test_the_coarsest_stride_within_the_bound_is_chosen_on_a_parabola():
    k = 1e-3
    surface = parabola(k)
    # chord errors at the nodes: s = 2, 3, 4, 5 -> 1, 2, 4, 6 (k h^2); a bound of 5 stops at 4
    dec = decimated(surface, 5 * k * H**2)
    assert dec.stride == 4
    assert dec.error == pytest.approx(4 * k * H**2, rel=1e-9)
    assert dec.surface.z.shape == (16, 16)
    assert dec.surface.x[-1] == surface.x[-1] and dec.surface.y[0] == surface.y[0]
    # kept nodes keep their heights exactly
    np.testing.assert_array_equal(dec.surface.z, surface.z[::4, ::4])


def test_a_zero_bound_keeps_the_full_grid_and_a_plane_is_decimated_to_the_coarsest():
    surface = parabola()
    assert decimated(surface, 0.0).stride == 1
    x = np.arange(61) * H
    plane = Heightfield(x, x, 0.3 * x[None, :] - 0.2 * x[:, None] + 5.0)
    dec = decimated(plane, 1e-9)
    assert dec.stride == 32 and dec.error < 1e-9  # 60 / 32 is not whole: resampled evenly


def test_the_complex_terrain_stays_within_its_pixel_bound(setup_of):
    setup = setup_of("complex")
    full = setup.world.surface
    distance, height, px = 795.0, 540, 4.0  # the complex video's nearest camera distance
    model, dec = render_model(setup, distance=distance, height=height, terrain_px=px)
    bound = px * pixel_size(distance, 45.0, height)
    assert dec.bound == pytest.approx(bound) and dec.stride >= 2
    # the heights MuJoCo holds, read back from the compiled model, against the full grid
    hf = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, "terrain")
    nrow, ncol = int(model.hfield_nrow[hf]), int(model.hfield_ncol[hf])
    adr = int(model.hfield_adr[hf])
    geom = int(np.flatnonzero(model.geom_dataid == hf)[0])
    zmj = model.geom_pos[geom, 2] + model.hfield_size[hf, 2] * model.hfield_data[
        adr : adr + nrow * ncol
    ].reshape(nrow, ncol)
    xs = np.linspace(full.x[0], full.x[-1], ncol)
    ys = np.linspace(full.y[0], full.y[-1], nrow)
    drawn = Heightfield(xs, ys, zmj)
    gx, gy = np.meshgrid(full.x, full.y)
    err = np.max(np.abs(grid_height(drawn, gx, gy) - full.z))
    assert err <= bound + 1e-3 * (full.z.max() - full.z.min())  # float32 storage
    assert err == pytest.approx(dec.error, abs=2e-3 * (full.z.max() - full.z.min()))
    assert height_error(full, dec.surface) == pytest.approx(dec.error)


def test_simplified_paths_stay_within_the_tolerance():
    t = np.linspace(0.0, 2 * np.pi, 2001)
    p = np.stack([500 * np.cos(t), 300 * np.sin(t), 20 * t], -1)
    p[700] = np.nan
    for tol in (0.5, 2.0):
        kept = simplified(p, tol)
        assert kept[0] == 0 and kept[-1] == len(p) - 1 and 700 not in kept
        assert len(kept) < 200
        q = p[kept]
        worst = 0.0
        for a, b in itertools.pairwise(kept):
            seg = p[b] - p[a]
            rel = p[a : b + 1] - p[a]
            rel = rel[np.all(np.isfinite(rel), axis=1)]
            s = np.clip(rel @ seg / (seg @ seg), 0, 1)
            worst = max(worst, float(np.linalg.norm(rel - s[:, None] * seg, axis=1).max()))
        assert worst <= tol and np.all(np.isfinite(q))
    # the trail up to a sample is the kept points up to it
    track = Track({"t": t, "p": p[None]}, 120)
    kept = simplified(p, 2.0)
    np.testing.assert_array_equal(track.trail(0, 1500, 2.0), p[kept[kept <= 1500]])
    np.testing.assert_array_equal(track.trail(0, 1500, None), p[: 1501 : track.stride])


@pytest.mark.render
def test_a_frame_over_the_decimated_terrain_looks_like_the_full_one(setup_of):
    from harness.render import SceneRenderer
    from mjcf.scene import build_model

    setup = setup_of("complex")
    angle = np.linspace(0.0, 2 * np.pi, 5, endpoint=False)  # a ring of 262 m: seen from 795 m
    p = np.stack([2600 + 262 * np.cos(angle), 5000 + 262 * np.sin(angle), 1000 + 0 * angle], -1)
    w, h = 480, 270
    images = []
    for model, distance in ((build_model(setup.scenario, setup.world), None), (None, 795.0)):
        with SceneRenderer(setup, model, width=w, height=h, terrain_distance=distance) as r:
            images.append(r.frame(p, 0, camera="follow", labels=False).astype(int))
            if distance is not None:
                assert r.decimation is not None and r.decimation.stride >= 2
    diff = np.abs(images[0] - images[1]).max(axis=2)
    assert diff.mean() < 1.5  # levels of 255 (0.54 measured): the shading moves a little
    assert np.mean(diff > 40) < 2e-3  # (2e-4 measured)


@pytest.mark.render
def test_the_sky_is_left_out_only_where_the_terrain_hides_it(monkeypatch, setup_of):
    import harness.render.scene as scene_module
    from harness.render import SceneRenderer

    setup = setup_of("complex")
    angle = np.linspace(0.0, 2 * np.pi, 5, endpoint=False)
    # a tight formation mid-terrain: the follow camera is 100 m away, its frame spans 0.5 km
    p = np.stack([3600 + 20 * np.cos(angle), 4500 + 20 * np.sin(angle), 900 + 0 * angle], -1)
    seen = []
    real = scene_module.terrain_fills_view

    def spy(*args):
        seen.append(real(*args))
        return seen[-1]

    monkeypatch.setattr(scene_module, "terrain_fills_view", spy)
    with SceneRenderer(setup, width=320, height=180, terrain_distance=795.0) as r:
        follow = r.frame(p, 0, camera="follow", labels=False).copy()
        assert seen == [True]
        overview = r.frame(p, 0, camera="overview", labels=False).copy()
        assert seen == [True, False]  # the overview looks over the terrain's far edge
        monkeypatch.setattr(scene_module, "terrain_fills_view", lambda *a: False)
        with_sky = r.frame(p, 0, camera="follow", labels=False)
        np.testing.assert_array_equal(follow, with_sky)  # not one pixel of sky was hidden
        assert r.frame(p, 0, camera="overview", labels=False).tolist() == overview.tolist()
