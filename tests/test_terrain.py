"""terrain: the bilinear surface, its generation, and the nearest-point search of the World.

Checked against closed forms (planes), a brute force over a dense sampling of the bilinear
surface, and finite differences of the signed distance.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from contract.world import Peak, TerrainSpec, WorldBox, Zone
from terrain import Heightfield, World, build_world
from terrain.heightfield import grid_axes

BOX = WorldBox(x=(1000.0, 3000.0), y=(-500.0, 1500.0), z=(-50.0, 2000.0))
PEAKS = TerrainSpec(
    kind="peaks", resolution=25.0, count=8, height=(200.0, 900.0), sigma=(150.0, 400.0)
)


def make_world(spec: TerrainSpec, seed: int = 0, *, heights=None, zones=(), box=BOX) -> World:
    return build_world(box, spec, zones, np.random.default_rng(seed), heights=heights)


@pytest.fixture(scope="module")
def peaks_world() -> World:
    return make_world(PEAKS, seed=3)


def points_above(world: World, n: int, lo: float, hi: float, seed: int = 1) -> np.ndarray:
    """(n, 3) random points in the box's xy, lo..hi m above the surface."""
    rng = np.random.default_rng(seed)
    b = world.box
    xy = np.stack([rng.uniform(*b.x, n), rng.uniform(*b.y, n)], axis=-1)
    return np.concatenate(
        [xy, (world.surface_height(xy) + rng.uniform(lo, hi, n))[:, None]], axis=-1
    )


# -- the surface ---------------------------------------------------------------------------------


def test_bilinear_height_at_nodes_and_mid_cell():
    hf = Heightfield(
        np.array([0.0, 10.0, 20.0]),
        np.array([0.0, 5.0]),
        np.array([[0.0, 1.0, 3.0], [2.0, 4.0, 9.0]]),
    )
    gx, gy = np.meshgrid(hf.x, hf.y)
    np.testing.assert_allclose(hf.height(np.stack([gx, gy], -1)), hf.z, rtol=0, atol=1e-12)
    # Cell (0, 0) at u = 0.5, v = 0.5: the mean of its corners; at u = 0.25, v = 0.5 by hand:
    # (1 - u)(1 - v) 0 + u (1 - v) 1 + (1 - u) v 2 + u v 4 = 0.125 + 0.75 + 0.5 = 1.375.
    assert hf.height([5.0, 2.5]) == pytest.approx((0 + 1 + 2 + 4) / 4, abs=1e-12)
    assert hf.height([2.5, 2.5]) == pytest.approx(1.375, abs=1e-12)
    # Second cell, u = 0.5, v = 0.2: (1 - v)(1 + 3)/2 + v (4 + 9)/2 = 1.6 + 1.3.
    assert hf.height([15.0, 1.0]) == pytest.approx(2.9, abs=1e-12)
    # Outside the grid: the clamped coordinate.
    assert hf.height([-7.0, 9.0]) == pytest.approx(2.0, abs=1e-12)
    np.testing.assert_allclose(
        hf.gradient([2.5, 2.5]), [(1.0 + 0.5 * 1.0) / 10, (2.0 + 0.25 * 1.0) / 5]
    )


def test_heightfield_validates_its_grid():
    with pytest.raises(ValueError, match="shape"):
        Heightfield(np.arange(3.0), np.arange(2.0), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="evenly spaced"):
        Heightfield(np.array([0.0, 1.0, 3.0]), np.arange(2.0), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        Heightfield(np.arange(2.0), np.arange(2.0), np.array([[0.0, np.nan], [0.0, 0.0]]))


def test_grid_spacing_at_most_the_resolution():
    x, y = grid_axes(BOX, 25.0)
    assert (x.size, y.size) == (81, 81)  # 2000 / 25 + 1
    x, y = grid_axes(WorldBox((0.0, 100.0), (0.0, 90.0), (0.0, 1.0)), 30.0)
    assert (x.size, y.size) == (5, 4)  # ceil(100 / 30) + 1, ceil(90 / 30) + 1: no rounding node
    assert np.diff(x).max() <= 30.0 and x[0] == 0.0 and x[-1] == 100.0


def test_explicit_peaks_are_the_sum_of_gaussians():
    spec = TerrainSpec(
        kind="peaks",
        base=-10.0,
        peaks=(Peak(1500.0, 0.0, 800.0, 300.0), Peak(2600.0, 900.0, -50.0, 200.0)),
    )
    s = make_world(spec).surface
    gx, gy = np.meshgrid(s.x, s.y)
    want = -10.0 + sum(
        p.height * np.exp(-((gx - p.x) ** 2 + (gy - p.y) ** 2) / (2 * p.sigma**2))
        for p in spec.peaks
    )
    np.testing.assert_allclose(s.z, want, rtol=0, atol=1e-9)


def test_seeded_peaks_depend_on_the_seed_only():
    a, b, c = make_world(PEAKS, seed=5), make_world(PEAKS, seed=5), make_world(PEAKS, seed=6)
    np.testing.assert_array_equal(a.surface.z, b.surface.z)
    assert np.abs(a.surface.z - c.surface.z).max() > 50.0
    # Heights stay within what 8 bumps of 200-900 m can make.
    assert 0.0 <= a.surface.z.min() and a.surface.z.max() <= 8 * 900.0


def test_flat_and_file_kinds():
    flat = make_world(TerrainSpec(kind="flat", base=12.5))
    assert np.all(flat.surface.z == 12.5)
    # A plane given on a coarse 5 x 7 DEM is reproduced exactly by bilinear resampling.
    dem = 100.0 + 0.3 * np.linspace(*BOX.x, 7)[None, :] - 0.2 * np.linspace(*BOX.y, 5)[:, None]
    w = make_world(TerrainSpec(kind="file", path="dem.npy"), heights=dem)
    gx, gy = np.meshgrid(w.surface.x, w.surface.y)
    np.testing.assert_allclose(w.surface.z, 100.0 + 0.3 * gx - 0.2 * gy, atol=1e-9)
    with pytest.raises(ValueError, match="heights"):
        make_world(TerrainSpec(kind="file", path="dem.npy"))
    with pytest.raises(ValueError, match="heights"):
        make_world(TerrainSpec(kind="flat"), heights=dem)


def test_world_queries_and_shapes(peaks_world):
    zones = (
        Zone("radar", (2000.0, 500.0), 300.0),
        Zone("weather", (1500.0, 1000.0), 200.0, (0.0, 900.0)),
    )
    w = make_world(PEAKS, seed=3, zones=zones)
    dome = w.zones[0]
    assert dome.center[2] == pytest.approx(float(w.surface_height([2000.0, 500.0])))
    q = points_above(w, 12, 10.0, 500.0).reshape(3, 4, 3)
    near = w.nearest(q)
    assert near.point.shape == (3, 3, 4, 3) and near.distance.shape == (3, 3, 4)
    np.testing.assert_allclose(w.zone_signed_distance(q), near.distance[1:])
    np.testing.assert_allclose(w.height_above_surface(q), q[..., 2] - w.surface_height(q[..., :2]))
    assert make_world(PEAKS).zone_signed_distance(q).shape == (0, 3, 4)
    assert set(w.save_npz_arrays()) == {"x", "y", "z"}
    with pytest.raises(ValueError, match="finite"):
        w.nearest([[1500.0, 0.0, np.nan]])
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        w.nearest([1500.0, 0.0])


# -- nearest point of the terrain ----------------------------------------------------------------


def test_flat_terrain_nearest_is_straight_down():
    w = make_world(TerrainSpec(kind="flat", base=40.0))
    q = np.array(
        [[1500.0, 100.0, 140.0], [2999.0, 1400.0, 41.0], [1200.0, 0.0, 10.0], [2000.0, 500.0, 40.0]]
    )
    point, dist, normal = w.terrain_nearest(q)
    np.testing.assert_allclose(point, np.c_[q[:, :2], np.full(4, 40.0)], atol=1e-9)
    np.testing.assert_allclose(dist, q[:, 2] - 40.0, atol=1e-9)
    np.testing.assert_allclose(normal, np.tile([0.0, 0.0, 1.0], (4, 1)), atol=1e-12)


@pytest.mark.parametrize("slope", [(0.3, -0.2), (1.5, 0.8)])
def test_tilted_plane_nearest_is_the_foot_of_the_perpendicular(slope):
    a, b = slope
    x, y = np.linspace(*BOX.x, 41), np.linspace(*BOX.y, 41)
    dem = 20.0 + a * (x[None, :] - 2000.0) + b * (y[:, None] - 500.0)
    w = make_world(TerrainSpec(kind="file", path="dem.npy"), heights=dem)
    n = np.array([-a, -b, 1.0]) / math.sqrt(1 + a * a + b * b)  # unit upward normal
    rng = np.random.default_rng(2)
    base = np.c_[rng.uniform(1400.0, 2600.0, 200), rng.uniform(100.0, 900.0, 200)]
    feet = np.c_[base, 20.0 + a * (base[:, 0] - 2000.0) + b * (base[:, 1] - 500.0)]
    depth = rng.uniform(-200.0, 400.0, 200)  # signed distance, by construction
    q = feet + depth[:, None] * n
    point, dist, normal = w.terrain_nearest(q)
    np.testing.assert_allclose(dist, depth, atol=1e-6)
    np.testing.assert_allclose(point, feet, atol=1e-5)
    far = np.abs(depth) > 1e-3
    np.testing.assert_allclose(normal[far], np.tile(n, (far.sum(), 1)), atol=1e-8)


def dense_surface_tree(surface: Heightfield, sub: int) -> tuple[cKDTree, float]:
    """A k-d tree over the bilinear surface sampled ``sub`` times per cell along x and y, and a
    bound on how far any surface point is from its nearest sample (m)."""
    xf = np.linspace(surface.x[0], surface.x[-1], (surface.x.size - 1) * sub + 1)
    yf = np.linspace(surface.y[0], surface.y[-1], (surface.y.size - 1) * sub + 1)
    gx, gy = np.meshgrid(xf, yf)
    gz = surface.height(np.stack([gx, gy], -1))
    sx, sy = xf[1] - xf[0], yf[1] - yf[0]
    slope = max(np.abs(np.diff(gz, axis=1)).max() / sx, np.abs(np.diff(gz, axis=0)).max() / sy)
    bound = math.sqrt(sx * sx + sy * sy + (slope * (sx + sy)) ** 2)  # a sub-cell's 3-D diameter
    return cKDTree(np.stack([gx.ravel(), gy.ravel(), gz.ravel()], -1)), bound


SHARP = TerrainSpec(
    kind="peaks", resolution=25.0, count=20, height=(200.0, 900.0), sigma=(60.0, 150.0)
)


@pytest.mark.parametrize(
    ("spec", "seed", "typical"), [(PEAKS, 3, 1e-3), (SHARP, 11, 0.05)], ids=["peaks", "sharp"]
)
def test_peaks_nearest_matches_a_brute_force(spec, seed, typical):
    """Against the nearest of ~410k samples of the surface (sub-cells of 3.1 m), for points 5 m
    to 1 km above it. Our point lies on the surface, so it is never nearer than the truth,
    which is at most the sampling bound nearer than the brute force; the brute force is
    never nearer than the truth, so ours may exceed it by our own error only: the required
    max(0.5 m, 0.1 %). In practice we find the exact minimum: on the default peaks never a
    millimetre above the brute force; "sharp" (bumps of 2.4 to 6 cells' sigma, slopes to 5)
    is harder for the seeds, yet within a few centimetres."""
    w = make_world(spec, seed=seed)
    tree, bound = dense_surface_tree(w.surface, 8)
    q = points_above(w, 3000, 5.0, 1000.0)
    point, dist, _ = w.terrain_nearest(q)
    brute, _ = tree.query(q)
    np.testing.assert_allclose(point[:, 2], w.surface_height(point[:, :2]), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(q - point, axis=1), dist, rtol=1e-12)
    excess = dist - brute
    assert np.all(excess <= np.maximum(0.5, 1e-3 * brute)), excess.max()
    assert np.all(excess >= -bound)
    assert excess.max() < typical


def test_fast_path_equals_the_scalar_loop(peaks_world):
    """``scripts/bench_terrain.py``'s reference: the same algorithm in plain Python floats,
    one point at a time. Vectorisation changes nothing but rounding."""
    path = Path(__file__).resolve().parents[1] / "scripts" / "bench_terrain.py"
    spec = importlib.util.spec_from_file_location("bench_terrain", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    w = peaks_world
    q = np.concatenate(
        [points_above(w, 40, 1.0, 900.0, seed=8), points_above(w, 10, -200.0, -1.0, seed=9)]
    )
    _, dist, _ = w.terrain_nearest(q)
    scalar = bench._Scalar(w._search)
    ref = np.array([scalar.nearest(p)[1] for p in q.tolist()])
    np.testing.assert_allclose(np.abs(dist), ref, rtol=0, atol=1e-9)


def test_below_the_surface_is_negative(peaks_world):
    w = peaks_world
    q = points_above(w, 500, -300.0, -0.5, seed=4)
    point, dist, normal = w.terrain_nearest(q)
    depth = q[:, 2] - w.surface_height(q[:, :2])
    assert np.all(dist < 0) and np.all(dist >= depth - 1e-9)  # no farther than straight up
    np.testing.assert_allclose(np.linalg.norm(q - point, axis=1), -dist, rtol=1e-12)
    assert np.all(normal[:, 2] > 0)  # out of the solid: upwards


def test_terrain_normal_is_the_gradient_of_the_signed_distance(peaks_world):
    """Central differences with h = 1 cm; the distance is exact to ~1e-9 m, so the quotient is
    good to ~1e-6 except where the gradient jumps (a ridge of the distance function), which
    these seeded points avoid."""
    w = peaks_world
    q = points_above(w, 60, 10.0, 600.0, seed=7)
    _, _, normal = w.terrain_nearest(q)
    h = 0.01
    fd = np.empty_like(q)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        fd[:, k] = (w.terrain_nearest(q + e)[1] - w.terrain_nearest(q - e)[1]) / (2 * h)
    np.testing.assert_allclose(fd, normal, atol=1e-4)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-12)


def test_grid_height_of_any_surface_grid_is_the_heightfields_bilinear_height():
    """One bilinear height for the scene's domes, the figures and the camera (terrain's own)."""
    from types import SimpleNamespace

    from terrain.heightfield import grid_height

    rng = np.random.default_rng(5)
    x, y = np.linspace(0.0, 300.0, 7), np.linspace(-100.0, 100.0, 5)
    z = rng.uniform(0.0, 50.0, (5, 7))
    grid = SimpleNamespace(x=x, y=y, z=z)  # e.g. a run's terrain.npz
    qx, qy = rng.uniform(-50.0, 350.0, 40), rng.uniform(-150.0, 150.0, 40)
    got = grid_height(grid, qx, qy)
    # The plain reference: interpolate each row along x, then the column along y (clamped).
    want = [
        np.interp(b, y, [np.interp(a, x, row) for row in z]) for a, b in zip(qx, qy, strict=True)
    ]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    hf = Heightfield(x, y, z)
    np.testing.assert_array_equal(grid_height(hf, qx, qy), hf.height(np.stack([qx, qy], -1)))
    assert grid_height(grid, 150.0, 0.0).shape == ()
