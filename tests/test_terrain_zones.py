"""terrain.zones: radar domes and weather cylinders against hand-computed distances, a dense
sampling of their boundaries, and finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from terrain import Cylinder, Dome

DOME = Dome(center=(0.0, 0.0, 10.0), radius=5.0)
CYL = Cylinder(center=(0.0, 0.0), radius=5.0, z=(0.0, 20.0))

# (query, signed distance, nearest point, normal), worked by hand.
DOME_CASES = [
    ((0, 0, 20), 5.0, (0, 0, 15), (0, 0, 1)),  # on the axis, above
    ((3, 4, 22), 8.0, (15 / 13, 20 / 13, 10 + 60 / 13), (3 / 13, 4 / 13, 12 / 13)),  # |w| = 13
    ((8, 0, 10), 3.0, (5, 0, 10), (1, 0, 0)),  # beside, at the base plane: the sphere
    ((0, 0, 14), -1.0, (0, 0, 15), (0, 0, 1)),  # inside, the cap nearer than the disc
    ((1, 0, 10.5), -0.5, (1, 0, 10), (0, 0, -1)),  # inside, the disc nearer
    ((0, 0, 10), 0.0, (0, 0, 10), (0, 0, -1)),  # exactly the centre: the disc, normal down
    ((2, 0, 7), 3.0, (2, 0, 10), (0, 0, -1)),  # under the disc
    ((0, 0, 4), 6.0, (0, 0, 10), (0, 0, -1)),  # under, on the axis
    ((8, 0, 6), 5.0, (5, 0, 10), (0.6, 0, -0.8)),  # under and beyond: the rim
    ((0, -3, 14), 0.0, (0, -3, 14), (0, -0.6, 0.8)),  # on the hemisphere
]
CYL_CASES = [
    ((4, 0, 10), -1.0, (5, 0, 10), (1, 0, 0)),  # inside, near the wall
    ((0, 0, 19), -1.0, (0, 0, 20), (0, 0, 1)),  # inside, near the top
    ((1, 1, 0.5), -0.5, (1, 1, 0), (0, 0, -1)),  # inside, near the bottom
    ((0, 0, 10), -5.0, (5, 0, 10), (1, 0, 0)),  # on the axis, the wall nearest: east of it
    ((8, 0, 10), 3.0, (5, 0, 10), (1, 0, 0)),  # beside
    ((0, 8, 24), 5.0, (0, 5, 20), (0, 0.6, 0.8)),  # above the rim
    ((1, 2, 23), 3.0, (1, 2, 20), (0, 0, 1)),  # above the top
    ((0, 0, 30), 10.0, (0, 0, 20), (0, 0, 1)),  # above, on the axis
    ((0, 3, -2), 2.0, (0, 3, 0), (0, 0, -1)),  # below the bottom
    ((-8, 0, -4), 5.0, (-5, 0, 0), (-0.6, 0, -0.8)),  # below and beyond: the bottom rim
]


@pytest.mark.parametrize(
    ("solid", "cases"), [(DOME, DOME_CASES), (CYL, CYL_CASES)], ids=["dome", "cylinder"]
)
def test_hand_computed_cases(solid, cases):
    q = np.array([c[0] for c in cases], dtype=float)
    point, dist, normal = solid.nearest(q)
    np.testing.assert_allclose(dist, [c[1] for c in cases], atol=1e-12)
    np.testing.assert_allclose(point, [c[2] for c in cases], atol=1e-12)
    np.testing.assert_allclose(normal, [c[3] for c in cases], atol=1e-12)
    np.testing.assert_allclose(solid.signed_distance(q), dist)


def dome_boundary(d: Dome, n: int) -> np.ndarray:
    """(m, 3) samples of the hemisphere and the base disc, about R pi / n apart."""
    cx, cy, cz = d.center
    th, ph = np.meshgrid(np.linspace(0, np.pi / 2, n), np.linspace(0, 2 * np.pi, 4 * n))
    cap = np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), np.sin(th)], -1).reshape(
        -1, 3
    )
    g = np.linspace(-1, 1, 2 * n)
    gx, gy = np.meshgrid(g, g)
    disc = np.stack([gx, gy, np.zeros_like(gx)], -1).reshape(-1, 3)
    disc = disc[np.hypot(disc[:, 0], disc[:, 1]) <= 1]
    return np.array([cx, cy, cz]) + d.radius * np.concatenate([cap, disc])


def cylinder_boundary(c: Cylinder, n: int) -> np.ndarray:
    (cx, cy), r, (z0, z1) = c.center, c.radius, c.z
    ph, zz = np.meshgrid(np.linspace(0, 2 * np.pi, 4 * n), np.linspace(z0, z1, n))
    wall = np.stack([cx + r * np.cos(ph), cy + r * np.sin(ph), zz], -1).reshape(-1, 3)
    g = np.linspace(-r, r, 2 * n)
    gx, gy = np.meshgrid(g, g)
    keep = np.hypot(gx, gy) <= r
    caps = [np.stack([cx + gx[keep], cy + gy[keep], np.full(keep.sum(), z)], -1) for z in (z0, z1)]
    return np.concatenate([wall, *caps])


def inside(solid, q: np.ndarray) -> np.ndarray:
    if isinstance(solid, Dome):
        return (np.linalg.norm(q - solid.center, axis=1) < solid.radius) & (
            q[:, 2] > solid.center[2]
        )
    rho = np.hypot(q[:, 0] - solid.center[0], q[:, 1] - solid.center[1])
    return (rho < solid.radius) & (q[:, 2] > solid.z[0]) & (q[:, 2] < solid.z[1])


@pytest.mark.parametrize(
    ("solid", "boundary"),
    [
        (Dome((100.0, -50.0, 30.0), 400.0), dome_boundary),
        (Cylinder((100.0, -50.0), 300.0, (-20.0, 700.0)), cylinder_boundary),
    ],
    ids=["dome", "cylinder"],
)
def test_against_a_dense_boundary_sampling(solid, boundary):
    """Random points in and around the solid: the signed distance's magnitude equals the
    distance to the nearest of ~100k boundary samples within the sampling's spacing (here
    < 8 m, 2 % of the size), its sign says inside, and the point lies on the boundary."""
    rng = np.random.default_rng(0)
    q = np.array([100.0, -50.0, 200.0]) + rng.uniform(-900.0, 900.0, (2000, 3))
    samples = boundary(solid, 160)
    point, dist, normal = solid.nearest(q)
    brute, _ = cKDTree(samples).query(q)
    assert np.all(np.abs(np.abs(dist) - brute) < 8.0)
    assert np.all(np.abs(dist) <= brute + 1e-9)  # exact: never farther than a sample
    np.testing.assert_array_equal(dist < 0, inside(solid, q))
    np.testing.assert_allclose(np.linalg.norm(q - point, axis=1), np.abs(dist), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(solid.nearest(point)[1], 0.0, atol=1e-9)  # on the boundary


@pytest.mark.parametrize(
    "solid",
    [Dome((100.0, -50.0, 30.0), 400.0), Cylinder((100.0, -50.0), 300.0, (-20.0, 700.0))],
    ids=["dome", "cylinder"],
)
def test_normal_is_the_gradient_of_the_signed_distance(solid):
    """Central differences (h = 1 mm) of the closed form, at random points away from the
    solid's inner medial surface and edges, where the distance is not differentiable."""
    rng = np.random.default_rng(1)
    q = np.array([100.0, -50.0, 200.0]) + rng.uniform(-900.0, 900.0, (500, 3))
    h = 1e-3
    normal = solid.nearest(q)[2]
    fd = np.stack(
        [
            (solid.signed_distance(q + h * e) - solid.signed_distance(q - h * e)) / (2 * h)
            for e in np.eye(3)
        ],
        -1,
    )
    smooth = np.linalg.norm(fd, axis=1) > 1 - 1e-6  # a kink inside [q - h, q + h] shortens it
    assert smooth.mean() > 0.95
    np.testing.assert_allclose(fd[smooth], normal[smooth], atol=1e-6)


def test_degenerate_points_have_valid_normals():
    """On the axis, at the centre, on the rim: a fixed unit direction, never NaN."""
    q = np.array(
        [[0, 0, 10], [0, 0, 15], [5, 0, 10], [0, 0, 0], [0, 0, 20], [5, 0, 20], [0, 0, 1]],
        dtype=float,
    )
    for solid in (DOME, CYL):
        _, d, n = solid.nearest(q)
        assert np.all(np.isfinite(d)) and np.all(np.isfinite(n))
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    assert math.isclose(CYL.signed_distance([0.0, 0.0, 1.0]), -1.0)  # the bottom, not the wall


@pytest.mark.parametrize(
    "solid",
    [DOME, CYL, Dome((100.0, -50.0, 30.0), 400.0), Cylinder((100.0, -50.0), 300.0, (-20.0, 700.0))],
    ids=["dome", "cylinder", "big-dome", "big-cylinder"],
)
def test_signed_distance_alone_is_nearest_distance_exactly(solid):
    """The cheap distance-only query is the same arithmetic as ``nearest``'s distance."""
    rng = np.random.default_rng(2)
    q = np.concatenate(
        [
            np.array([c[0] for c in (DOME_CASES if isinstance(solid, Dome) else CYL_CASES)]),
            np.array(solid.center[:2] + (0.0,))[None] + rng.uniform(-900, 900, (3000, 3)),
        ]
    ).astype(float)
    assert np.array_equal(solid.signed_distance(q), solid.nearest(q)[1])
    grid = q[:600].reshape(20, 30, 3)  # any leading shape
    assert np.array_equal(solid.signed_distance(grid), solid.nearest(grid)[1])


def test_dome_radial_is_the_sphere_distance_and_direction():
    # DOME: centre (0, 0, 10), radius 5; worked by hand
    q = np.array([[3, 4, 22], [8, 0, 6], [0, 0, 10], [0, 0, 4], [1, 0, 10.5]], dtype=float)
    gap, unit = DOME.radial(q)
    np.testing.assert_allclose(gap, [8.0, math.sqrt(80) - 5, -5.0, 1.0, math.sqrt(1.25) - 5])
    np.testing.assert_allclose(
        unit,
        [
            [3 / 13, 4 / 13, 12 / 13],
            [8 / math.sqrt(80), 0, -4 / math.sqrt(80)],
            [0, 0, 1],  # the centre itself: straight up
            [0, 0, -1],  # below the base the direction still points away from the centre
            [1 / math.sqrt(1.25), 0, 0.5 / math.sqrt(1.25)],
        ],
        atol=1e-12,
    )
    # above the base, where the hemisphere is the nearer face: the dome's own distance and normal
    rng = np.random.default_rng(3)
    p = np.array([0.0, 0.0, 10.0]) + rng.uniform([-20, -20, 0], [20, 20, 20], (4000, 3))
    _, dist, normal = DOME.nearest(p)
    gap, unit = DOME.radial(p)
    hemisphere = gap > -(p[:, 2] - 10.0)  # nearer the sphere than the base disc
    np.testing.assert_allclose(gap[hemisphere], dist[hemisphere], atol=1e-12)
    np.testing.assert_allclose(unit[hemisphere], normal[hemisphere], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(unit, axis=1), 1.0, atol=1e-12)
