"""The fuzz table grows by the new inputs: hostile rasters (no CRS, all nodata, enormous, not a
raster, a window outside it), malformed CSV plans, ``export`` and ``view`` on broken run
folders. Each case: exit 2 and exactly one line on stderr naming the file, the key and the
problem (no traceback)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from io_runs import SMALL, small_run

from harness.cli import main

rasterio = pytest.importorskip("rasterio")

BOX = """
[world]
x = [0.0, 1000.0]
y = [0.0, 1000.0]
z = [0.0, 800.0]
[[uav]]
name = "lead"
start = [100.0, 100.0, 500.0]
[target]
position = [900.0, 900.0, 500.0]
"""


def scenario_over(tmp_path, tif, extra=""):
    path = tmp_path / "s.toml"
    path.write_text(
        f'{BOX}\n[terrain]\nkind = "file"\npath = "{tif.name}"\nresolution = 50.0\n{extra}'
    )
    return path


def tif(tmp_path, name, z, crs="EPSG:4326", nodata=None, **profile):
    from rasterio.transform import from_origin

    path = tmp_path / name
    opts = dict(driver="GTiff", width=z.shape[1], height=z.shape[0], count=1, dtype="float32")
    opts.update(transform=from_origin(-84.3, 36.7, 0.001, 0.001), nodata=nodata, **profile)
    if crs:
        opts["crs"] = crs
    with rasterio.open(path, "w", **opts) as dst:
        dst.write(z.astype("float32"), 1)
    return path


def fails(capsys, argv) -> str:
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    return err[0]


def test_raster_without_crs(tmp_path, capsys):
    t = tif(tmp_path, "nocrs.tif", np.zeros((40, 40)), crs=None)
    s = scenario_over(tmp_path, t)
    assert fails(capsys, ["plan", str(s)]) == (
        f"uavform: error: {s}: [terrain] path: {str(t)!r} has no coordinate reference system "
        "(CRS): its cells cannot be placed on the Earth; give it one (e.g. gdal_edit.py -a_srs "
        "EPSG:...) or use a .npy"
    )


def test_raster_all_nodata(tmp_path, capsys):
    t = tif(tmp_path, "void.tif", np.full((40, 40), -9999.0), nodata=-9999.0)
    s = scenario_over(tmp_path, t)
    assert fails(capsys, ["plan", str(s)]) == (
        f"uavform: error: {s}: [terrain] path: {str(t)!r}: every cell is nodata"
    )


def test_raster_too_many_nodata(tmp_path, capsys):
    z = np.full((40, 40), 100.0)
    z[:10] = np.nan
    t = tif(tmp_path, "holes.tif", z)
    s = scenario_over(tmp_path, t)
    assert fails(capsys, ["plan", str(s)]) == (
        f"uavform: error: {s}: [terrain] nodata_max: {str(t)!r}: 25 % of the cells are "
        "nodata, more than nodata_max = 0.05 (5 %)"
    )


def test_raster_beyond_the_earths_relief(tmp_path, capsys):
    z = np.full((40, 40), 300.0)
    z[7, 3] = 3e38  # float32's largest is 3.4e38: finite, and no height on the Earth
    t = tif(tmp_path, "spike.tif", z)
    s = scenario_over(tmp_path, t)
    assert fails(capsys, ["plan", str(s), "--out", str(tmp_path / "out")]) == (
        f"uavform: error: {s}: [terrain] path: {str(t)!r} holds a height of 3e+38 m at row 7, "
        "column 3 (1 of 1600 cells): heights must be finite and within the Earth's relief, "
        "-11000 to 9000 m"
    )
    assert not (tmp_path / "out").exists()


def test_enormous_raster_header(tmp_path, capsys):
    from rasterio.transform import from_origin

    t = tmp_path / "huge.tif"
    # 100,000 x 100,000 cells declared, none written: a few MB of tile index on disk
    with rasterio.open(
        t,
        "w",
        driver="GTiff",
        width=100_000,
        height=100_000,
        count=1,
        dtype="uint8",
        crs="EPSG:4326",
        transform=from_origin(-84.3, 36.7, 1e-5, 1e-5),
        tiled=True,
        blockxsize=1024,
        blockysize=1024,
        sparse_ok=True,
        BIGTIFF="YES",
    ):
        pass
    s = scenario_over(tmp_path, t)
    assert fails(capsys, ["plan", str(s)]) == (
        f"uavform: error: {s}: [terrain] path: {str(t)!r}: 100000 x 100000 = 10,000,000,000 "
        "cells to read, more than 50,000,000: pick a part with [terrain] window = [col_off, "
        "row_off, width, height]"
    )


def test_not_a_raster_and_window_outside(tmp_path, capsys):
    bad = tmp_path / "junk.tif"
    bad.write_bytes(b"II*\x00 not really a tiff")
    s = scenario_over(tmp_path, bad)
    assert fails(capsys, ["plan", str(s)]) == (
        f"uavform: error: {s}: [terrain] path: {str(bad)!r} is not a raster rasterio can open "
        "(nor a .npy array)"
    )
    t = tif(tmp_path, "small.tif", np.zeros((40, 40)))
    s = scenario_over(tmp_path, t, "window = [30, 0, 20, 20]")
    assert fails(capsys, ["plan", str(s)]) == (
        f"uavform: error: {s}: [terrain] window: [30, 0, 20, 20] (col_off, row_off, width, "
        f"height) is not a window of at least 2 x 2 pixels inside {str(t)!r} (40 x 40 pixels)"
    )


def test_box_outside_the_raster(tmp_path, capsys):
    t = tif(tmp_path, "tiny.tif", np.zeros((5, 5)))  # 0.005 deg: about 450 x 555 m
    s = scenario_over(tmp_path, t)
    msg = fails(capsys, ["plan", str(s)])
    assert msg.startswith(
        f"uavform: error: {s}: [world] x: the box reaches outside the raster {str(t)!r} "
        "(first at x = "
    )


CSV_CASES = [
    ("", "empty file: expected a header row t, x, y, z, ..."),
    ("uav,t,x,y\n", "missing column 'z' (required: t, x, y, z)"),
    (
        "uav,t,x,y,z,w\n",
        "unknown column 'w' (allowed: t, x, y, z, vx, vy, vz, ax, ay, az, yaw, uav)",
    ),
    ("uav,t,x,y,z,vx\n", "column 'vy' missing: give all of vx, vy, vz or none"),
    ("uav,t,x,y,z\n", "no data rows under the header"),
    (
        "t,x,y,z\n0,200,600,150\n",
        "no 'uav' column: 3 UAVs need a 'uav' column, or a folder with one CSV per UAV",
    ),
    ("uav,t,x,y,z\nlead,0,200,600,abc\n", "line 2, column 'z': not a number ('abc')"),
    ("uav,t,x,y,z\nlead,0,200,600,nan\n", "line 2, column 'z': not finite ('nan')"),
    ("uav,t,x,y,z\nlead,0,200,600\n", "line 2: 4 fields, the header has 5"),
    (
        "uav,t,x,y,z\nlead,0,200,600,150\nlead,1,201,600,150\n",
        "the plan's UAVs ['lead'] are not the scenario's ['lead', 'wingman1', 'wingman2']",
    ),
]


@pytest.mark.parametrize(("text", "problem"), CSV_CASES)
def test_malformed_csv_plans(tmp_path, capsys, text, problem):
    path = tmp_path / "plan.csv"
    path.write_text(text)
    line = fails(capsys, ["fly", str(SMALL), "--plan", str(path), "--out", str(tmp_path / "o")])
    assert line == f"uavform: error: {path}: --plan: {problem}"


def three(rows_of):
    starts = {
        "lead": (200.0, 600.0, 150.0),
        "wingman1": (150.0, 500.0, 150.0),
        "wingman2": (150.0, 700.0, 150.0),
    }
    lines = ["uav,t,x,y,z"]
    for name, (x, y, z) in starts.items():
        lines += [f"{name},{t},{px},{py},{pz}" for t, px, py, pz in rows_of(name, x, y, z)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("rows_of", "problem"),
    [
        (
            lambda n, x, y, z: [(0, x, y, z), (0, x + 1, y, z)],
            "UAV 'lead', line 3: t = 0 s after 0 s: times must increase strictly",
        ),
        (
            lambda n, x, y, z: [(0, x + 5, y, z), (1, x + 6, y, z)],
            "UAV 'lead' starts at (205, 600, 150), 5 m from its [[uav]] start [200.0, 600.0, 150.0]: more than 1 m",
        ),
        (
            lambda n, x, y, z: [(0, x, y, z), (1, x, y, z + 900)],
            "UAV 'lead' at sample 1: (200, 600, 1050) is outside the [world] box",
        ),
        (lambda n, x, y, z: [(0, x, y, z)], "UAV 'lead': 1 row, at least 2 are needed"),
    ],
)
def test_csv_plans_checked_against_the_scenario(tmp_path, capsys, rows_of, problem):
    path = tmp_path / "plan.csv"
    path.write_text(three(rows_of))
    line = fails(capsys, ["fly", str(SMALL), "--plan", str(path), "--out", str(tmp_path / "o")])
    assert line == f"uavform: error: {path}: --plan: {problem}"


def test_folder_plan_missing_a_uav(tmp_path, capsys):
    folder = tmp_path / "plans"
    folder.mkdir()
    (folder / "lead.csv").write_text("t,x,y,z\n0,200,600,150\n1,201,600,150\n")
    line = fails(capsys, ["fly", str(SMALL), "--plan", str(folder), "--out", str(tmp_path / "o")])
    assert line == (
        f"uavform: error: {folder}: --plan: no wingman1.csv: a folder plan needs one CSV per "
        "UAV, named lead.csv, wingman1.csv, wingman2.csv"
    )


@pytest.fixture(scope="module")
def broken(tmp_path_factory):
    """Copies of a finished run, each broken in one way."""
    run = small_run(tmp_path_factory)
    root = tmp_path_factory.mktemp("broken")
    out = {}
    for name in ("no_plan", "no_flight", "bad_flight", "bad_scenario"):
        shutil.copytree(run, root / name, ignore=shutil.ignore_patterns("figures"))
        out[name] = root / name
    (out["no_plan"] / "plan.npz").unlink()
    (out["no_flight"] / "flight.npz").unlink()
    (out["bad_flight"] / "flight.npz").write_bytes(b"PK\x03\x04 truncated")
    (out["bad_scenario"] / "scenario.json").write_text("{not json")
    (root / "a_file").write_text("x")
    out["a_file"] = root / "a_file"
    out["missing"] = root / "missing"
    out["run"] = run
    return out


@pytest.mark.parametrize("command", ["export", "view"])
@pytest.mark.parametrize(
    ("case", "problem"),
    [
        ("missing", "not a run folder (no such folder)"),
        ("a_file", "not a run folder (a file, not a folder)"),
        ("no_plan", "not a finished run (missing plan.npz)"),
        ("no_flight", "not a finished run (missing flight.npz)"),
    ],
)
def test_broken_run_folders(broken, capsys, command, case, problem):
    extra = ["--format", "csv"] if command == "export" else ["--frames", "1"]
    line = fails(capsys, [command, str(broken[case]), *extra])
    assert line == f"uavform: error: {broken[case]}: {problem}"


@pytest.mark.parametrize("command", ["export", "view"])
def test_damaged_run_files(broken, capsys, command, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")  # the folder is checked before the display
    extra = ["--format", "csv"] if command == "export" else ["--frames", "1"]
    line = fails(capsys, [command, str(broken["bad_flight"]), *extra])
    assert line.startswith(
        f"uavform: error: {broken['bad_flight'] / 'flight.npz'}: not a flight.npz ("
    )
    line = fails(capsys, [command, str(broken["bad_scenario"]), *extra])
    assert line.startswith(
        f"uavform: error: {broken['bad_scenario'] / 'scenario.json'}: not valid JSON: "
    )


def test_export_without_an_origin_and_bad_options(broken, capsys, tmp_path):
    run = broken["run"]
    assert fails(capsys, ["export", str(run), "--format", "qgc", "--out", str(tmp_path / "q")]) == (
        f"uavform: error: {run / 'scenario.json'}: [world] origin: the scenario has no place on "
        "the Earth: add [world] origin = {lat, lon, alt} to it, or pass --origin LAT,LON[,ALT]"
    )
    assert fails(capsys, ["export", str(run), "--format", "wpl", "--origin", "91,8"]) == (
        "uavform: error: --origin: expected LAT,LON[,ALT] in degrees (and m), got '91,8'"
    )
    assert fails(
        capsys,
        ["export", str(run), "--format", "csv", "--tolerance", "0", "--out", str(tmp_path / "c")],
    ) == (
        "uavform: error: argument --tolerance: must be above 0 and at most 1e+07 m, got 0 "
        "(see uavform export --help)"
    )
    assert fails(capsys, ["export", str(run), "--format", "wpl", "--origin", "47,8,nan"]) == (
        "uavform: error: --origin: the altitude must be finite and from -11000 to 100000 m, "
        "got '47,8,nan'"
    )
    assert not (tmp_path / "c").exists()


def test_view_bad_options_and_no_display(broken, capsys, monkeypatch):
    run = broken["run"]
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    t_end = float(np.load(run / "flight.npz")["t"][-1])
    assert fails(capsys, ["view", str(run), "--at", "9999"]) == (
        f"uavform: error: --at: 9999 s is outside the flight (0 to {t_end:.1f} s)"
    )
    assert fails(capsys, ["view", str(run), "--screenshot", "shot.jpg"]) == (
        "uavform: error: --screenshot: 'shot.jpg': must be a .png file"
    )
    assert fails(capsys, ["view", str(run)]) == (
        "uavform: error: view: no display: the viewer needs a desktop, or Xvfb (Xvfb :99 & "
        "then DISPLAY=:99 MUJOCO_GL=glfw uavform view ...)"
    )
