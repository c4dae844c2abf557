"""Rasters in: GeoTIFFs in a UTM CRS and in EPSG:4326 land on the same ENU surface as the .npy
they were made from; a feature at a known latitude and longitude lands at its ENU position;
nodata holes are filled or refused as documented; the frame conversions are exact inverses.

The rasters are written by the tests from an analytic surface given as a function of the
geodesic (pyproj.Geod, Karney's algorithm) from the origin, independent of terrain.geo: the
azimuthal equidistant frame must put a point at distance d and azimuth az at
(d sin az, d cos az).
"""

from __future__ import annotations

import numpy as np
import pytest

rasterio = pytest.importorskip("rasterio")
pyproj = pytest.importorskip("pyproj")

from contract.errors import ScenarioError  # noqa: E402
from contract.scenario import parse_scenario  # noqa: E402
from contract.world import GeoOrigin  # noqa: E402
from terrain.geo import to_enu, to_geodetic  # noqa: E402
from terrain.raster import fill_nodata  # noqa: E402
from terrain.scenario_world import build_scenario_world, geo_origin  # noqa: E402

ORIGIN = GeoOrigin(lat=36.6, lon=-84.2, alt=0.0)
GEOD = pyproj.Geod(ellps="WGS84")
HILL = (2000.0, 1500.0, 600.0, 350.0)  # m: centre x, y, height, sigma, in the ENU frame
BASE = 300.0  # m


def enu_of(lon, lat):
    """ENU x, y (m) about ORIGIN by the geodesic: d sin az, d cos az."""
    lon, lat = np.broadcast_arrays(np.asarray(lon, float), np.asarray(lat, float))
    az, _, d = GEOD.inv(np.full(lon.shape, ORIGIN.lon), np.full(lon.shape, ORIGIN.lat), lon, lat)
    az = np.radians(az)
    return d * np.sin(az), d * np.cos(az)


def surface(x, y):
    cx, cy, h, s = HILL
    return BASE + h * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * s * s))


def write_tif(path, z, transform, crs, nodata=None, dtype="float32"):
    profile = dict(driver="GTiff", width=z.shape[1], height=z.shape[0], count=1, dtype=dtype)
    profile.update(transform=transform, nodata=nodata)
    if crs is not None:
        profile["crs"] = crs
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(z.astype(dtype), 1)
    return path


def tif_4326(path, step=0.0001, nodata=None, hole=None):
    """The surface on a lon/lat grid covering the box with a margin; pixel centres sampled."""
    from rasterio.transform import from_origin

    west, north = ORIGIN.lon - 0.01, ORIGIN.lat + 0.04
    cols, rows = int(0.07 / step), int(0.06 / step)
    lon = west + (np.arange(cols) + 0.5) * step
    lat = north - (np.arange(rows) + 0.5) * step
    x, y = enu_of(*np.meshgrid(lon, lat))
    z = surface(x, y)
    if hole is not None:
        z[hole] = nodata
    return write_tif(path, z, from_origin(west, north, step, step), "EPSG:4326", nodata)


def tif_utm(path, step=10.0):
    from rasterio.transform import from_origin

    utm = "EPSG:32616"  # UTM zone 16N: 90 W to 84 W
    fwd = pyproj.Transformer.from_crs("EPSG:4326", utm, always_xy=True)
    inv = pyproj.Transformer.from_crs(utm, "EPSG:4326", always_xy=True)
    e0, n0 = fwd.transform(ORIGIN.lon, ORIGIN.lat)
    west, north = e0 - 500.0, n0 + 4000.0
    cols, rows = int(5500 / step), int(5000 / step)
    e = west + (np.arange(cols) + 0.5) * step
    n = north - (np.arange(rows) + 0.5) * step
    lon, lat = inv.transform(*np.meshgrid(e, n))
    z = surface(*enu_of(lon, lat))
    return write_tif(path, z, from_origin(west, north, step, step), utm)


def scenario(path, origin=ORIGIN, resolution=25.0, **terrain):
    world = {"x": [0.0, 4000.0], "y": [0.0, 3000.0], "z": [0.0, 1500.0]}
    if origin is not None:
        world["origin"] = {"lat": origin.lat, "lon": origin.lon, "alt": origin.alt}
    data = {
        "world": world,
        "terrain": {"kind": "file", "path": str(path), "resolution": resolution, **terrain},
        "uav": [{"name": "lead", "start": [100.0, 100.0, 1000.0]}],
        "target": {"position": [3000.0, 2000.0, 1000.0]},
    }
    return parse_scenario(data, base_dir=str(path.parent))


def test_enu_and_geodetic_are_inverses_and_match_the_geodesic():
    lat = ORIGIN.lat + np.array([0.0, 0.01, -0.02, 0.03])
    lon = ORIGIN.lon + np.array([0.0, 0.02, 0.01, -0.03])
    h = np.array([0.0, 100.0, 250.0, 1000.0])
    origin = GeoOrigin(lat=ORIGIN.lat, lon=ORIGIN.lon, alt=120.0)
    p = to_enu(origin, lat, lon, h)
    x, y = enu_of(lon, lat)
    # aeqd on the ellipsoid is the geodesic's distance and azimuth: mm over kilometres
    assert np.allclose(p[:, 0], x, atol=1e-3) and np.allclose(p[:, 1], y, atol=1e-3)
    assert np.allclose(p[:, 2], h - 120.0)
    back = to_geodetic(origin, p)
    assert np.allclose(back[:, 0], lat, atol=1e-11) and np.allclose(back[:, 1], lon, atol=1e-11)
    assert np.allclose(back[:, 2], h)


def test_utm_and_geographic_geotiffs_give_the_npy_surface(tmp_path):
    # The .npy: the same analytic surface on a 10 m grid spanning the box.
    gx, gy = np.linspace(0, 4000, 401), np.linspace(0, 3000, 301)
    np.save(tmp_path / "dem.npy", surface(*np.meshgrid(gx, gy)))
    ref = build_scenario_world(scenario(tmp_path / "dem.npy", origin=None)).surface
    exact = surface(*np.meshgrid(ref.x, ref.y))
    # Bilinear resampling error in 2-D: (hx^2 |f_xx| + hy^2 |f_yy|) / 8, |f''| <= 600 / 350^2:
    # 0.122 m with 10 m cells.
    bound = (10.0**2 + 10.0**2) / 8 * 600 / 350**2
    assert np.max(np.abs(ref.z - exact)) < bound
    for tif in (tif_utm(tmp_path / "utm.tif"), tif_4326(tmp_path / "geo.tif")):
        got = build_scenario_world(scenario(tif)).surface
        assert got.z.shape == ref.z.shape
        np.testing.assert_allclose(got.x, ref.x)
        # Both rasters sample the surface at 10 m or 0.0001 deg (8.9 x 11.1 m cells): the same
        # bound, 0.124 m for the latter; float32 storage adds 3e-5 m.
        cell = (8.9**2 + 11.1**2) / 8 * 600 / 350**2 + 1e-4
        assert np.max(np.abs(got.z - exact)) < cell, tif.name
        assert np.max(np.abs(got.z - ref.z)) < cell + bound, tif.name


def test_the_highest_cell_lands_at_its_enu_position(tmp_path):
    from rasterio.transform import from_origin

    step = 0.0002
    west, north = ORIGIN.lon - 0.01, ORIGIN.lat + 0.04
    z = np.full((300, 350), 200.0)
    r, c = 130, 140  # the feature: one cell 500 m above the rest
    z[r, c] = 700.0
    lon, lat = west + (c + 0.5) * step, north - (r + 0.5) * step
    tif = write_tif(tmp_path / "spike.tif", z, from_origin(west, north, step, step), "EPSG:4326")
    s = scenario(tif, resolution=4.0)
    world = build_scenario_world(s)
    j, i = np.unravel_index(np.argmax(world.surface.z), world.surface.z.shape)
    x, y = enu_of(lon, lat)
    # The highest node is the node nearest the cell centre: within half a 4 m grid step.
    assert abs(world.surface.x[i] - x) <= 2.0 and abs(world.surface.y[j] - y) <= 2.0
    # Sampled at the cell centre itself the surface is the cell's value.
    assert world.surface_height(np.array([x, y])) > 600.0


def test_default_origin_is_the_windows_south_west_corner(tmp_path):
    tif = tif_4326(tmp_path / "geo.tif", step=0.001)
    s = scenario(tif, origin=None, window=[2, 5, 40, 30])
    o = geo_origin(s)
    # window rows 5..34 from the north edge ORIGIN.lat + 0.04; cols 2.. from ORIGIN.lon - 0.01
    assert o.lat == pytest.approx(ORIGIN.lat + 0.04 - 35 * 0.001, abs=1e-12)
    assert o.lon == pytest.approx(ORIGIN.lon - 0.01 + 2 * 0.001, abs=1e-12)
    assert o.alt == 0.0 and o.datum is None


def test_vertical_datum_of_a_compound_crs_is_recorded(tmp_path):
    from rasterio.transform import from_origin

    z = np.full((20, 20), 100.0)
    tif = write_tif(
        tmp_path / "egm.tif", z, from_origin(-84.3, 36.7, 0.001, 0.001), "EPSG:4326+5773"
    )
    assert geo_origin(scenario(tif, origin=None)).datum == "EGM96 height"


def test_fill_nodata_takes_the_nearest_valid_cell():
    z = np.arange(25.0).reshape(5, 5)
    valid = np.ones((5, 5), bool)
    valid[2, 2] = valid[0, 0] = False
    filled = fill_nodata(z, valid, 0.1, "x")
    # (0, 0) has two nearest valid cells at distance 1: (0, 1) = 1 or (1, 0) = 5
    assert filled[0, 0] in (1.0, 5.0)
    # (2, 2) has four at distance 1: 7, 11, 13, 17
    assert filled[2, 2] in (7.0, 11.0, 13.0, 17.0)
    assert np.array_equal(filled[valid], z[valid])


def test_raster_with_holes_is_filled_or_refused(tmp_path):
    hole = (slice(300, 306), slice(200, 206))  # 36 cells of 420 x 600
    tif = tif_4326(tmp_path / "holes.tif", nodata=-9999.0, hole=hole)
    got = build_scenario_world(scenario(tif)).surface
    exact = surface(*np.meshgrid(got.x, got.y))
    # Filled from neighbours: no -9999 survives; where the hole lies (on the hill's flank, about
    # 0.7 m of rise per 11 m cell) the nearest-cell fill costs at most a few cells' rise.
    assert got.z.min() > BASE - 1.0
    assert np.max(np.abs(got.z - exact)) < 3.0
    with pytest.raises(ScenarioError) as err:
        build_scenario_world(scenario(tif, nodata_max=0.00005))
    assert str(err.value) == (
        f"[terrain] nodata_max: {str(tif)!r}: 0.00857 % of the cells are nodata, more than "
        "nodata_max = 5e-05 (0.005 %)"
    )


def test_the_shipped_real_terrain_scenario_loads_over_its_dem():
    from pathlib import Path

    from harness.setup import load_scenario

    root = Path(__file__).resolve().parent.parent
    s = load_scenario(root / "scenarios" / "jacksboro.toml")
    o = geo_origin(s)
    # window [180, 260, 60, 60] of a grid from 84.41375 W, 36.73291667 N, 1 / 1200 deg cells
    assert o.lon == pytest.approx(-84.41375 + 180 / 1200, abs=1e-9)
    assert o.lat == pytest.approx(36.73291666666667 - 320 / 1200, abs=1e-9)
    assert o.datum is None
    with rasterio.open(root / "scenarios" / "data" / "jacksboro_fault.tif") as src:
        dem = src.read(1)
    r, c = np.unravel_index(np.argmax(dem), dem.shape)
    lon, lat = -84.41375 + (c + 0.5) / 1200, 36.73291666666667 - (r + 0.5) / 1200
    surface = build_scenario_world(s).surface
    j, i = np.unravel_index(np.argmax(surface.z), surface.z.shape)
    x, y, _ = to_enu(o, lat, lon)
    # the highest node of the 50 m grid lies within a DEM cell (75 x 93 m) of the highest cell
    assert abs(surface.x[i] - x) < 75 and abs(surface.y[j] - y) < 93
    assert surface.z.max() == pytest.approx(dem.max(), abs=5.0)


def test_a_given_origin_takes_the_rasters_datum(tmp_path):
    from rasterio.transform import from_origin

    z = np.full((20, 20), 100.0)
    tif = write_tif(
        tmp_path / "egm.tif", z, from_origin(-84.3, 36.7, 0.001, 0.001), "EPSG:4326+5773"
    )
    o = geo_origin(scenario(tif, origin=GeoOrigin(lat=36.69, lon=-84.29, alt=50.0)))
    assert (o.lat, o.lon, o.alt, o.datum) == (36.69, -84.29, 50.0, "EGM96 height")
