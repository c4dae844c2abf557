"""Missions out: ``uavform export`` round trips.

CSV: the plan written and read back (``fly --plan OUT/plan``) is the plan to the bit. QGC
``.plan``: read through its documented JSON schema, every waypoint back in ENU within 0.01 m of
the plan sample it came from, every plan sample within the tolerance of the waypoints' polyline,
the legs' speeds and holds reproduce the plan's arrival times, the geofence is the box. WPL: read
by pymavlink's mission reader (an independent parser), the same items as the ``.plan``. Both
flyable: a TAKEOFF (MAV_CMD 22) to the first waypoint first, LAND (21) below the plan's end or
RTL (20) last.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from io_runs import small_run

from contract.world import GeoOrigin
from harness.cli import main
from harness.plan_files import load_plan
from harness.run_folder import RunFolder
from terrain.geo import to_enu

ORIGIN = GeoOrigin(lat=47.3977419, lon=8.545594, alt=488.0)
ORIGIN_ARG = f"{ORIGIN.lat},{ORIGIN.lon},{ORIGIN.alt}"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return RunFolder(small_run(tmp_path_factory)).read(metrics=False)


def export(run, tmp_path, fmt, *extra):
    out = tmp_path / fmt
    code = main(["--quiet", "export", str(run.folder), "--format", fmt, "--out", str(out), *extra])
    assert code == 0
    return out


def test_csv_round_trip_is_the_plan_to_the_bit(run, tmp_path):
    out = export(run, tmp_path, "csv")
    back = load_plan(out / "plan", run.scenario)
    for key in ("t", "p", "v", "a"):
        assert np.array_equal(getattr(back, key), getattr(run.plan, key)), key
    header = (out / "flight" / "lead.csv").read_text().splitlines()[0]
    assert header == "t,x,y,z,vx,vy,vz,ax,ay,az,yaw"
    flown = np.loadtxt(out / "flight" / "wingman1.csv", delimiter=",", skiprows=1)
    assert np.array_equal(flown[:, 1:4], run.flight.p[1])
    assert np.array_equal(flown[:, 10], run.flight.rpy[1, :, 2])


def waypoints_of(items, home_alt, relative):
    """(K, 3) lat, lon, alt of the NAV_WAYPOINT items (alt in the datum), holds, speeds."""
    pts, holds, speeds, speed = [], [], [], 0.0
    for command, frame, params in items:
        if command == 178:  # DO_CHANGE_SPEED: ground speed of the next leg
            speed = params[1]
        elif command == 16:
            assert frame == (3 if relative else 0)
            alt = params[6] + (home_alt if relative else 0.0)
            pts.append((params[4], params[5], alt))
            holds.append(params[0])
            speeds.append(speed)
    return np.array(pts), np.array(holds), np.array(speeds)


def check_mission(run, i, geo, holds, speeds, tolerance, match=1e-6):
    """match: m, how close a waypoint read back is to its plan sample: the numbers' precision
    (17 digits in JSON: ~1e-9 m; WPL's 1e-10 deg and 1e-6 m: ~1e-5 m), well inside 0.01 m."""
    plan = run.plan
    p = to_enu(ORIGIN, geo[:, 0], geo[:, 1], geo[:, 2])
    d = np.linalg.norm(plan.p[i][None] - p[:, None], axis=-1)  # (K, N)
    assert np.max(d.min(axis=1)) < 0.01  # every waypoint back on a plan sample, to 0.01 m
    k, last = [], 0
    for row in d:  # the first sample, in order, within ``match`` of each waypoint
        hits = np.flatnonzero(row[last:] < match)
        assert hits.size, f"a waypoint {row.min():.4f} m from every later plan sample"
        last += int(hits[0])
        k.append(last)
    k = np.array(k)
    assert k[0] == 0 and np.all(np.diff(k) > 0)
    # every plan sample within the tolerance of the polyline
    a, b = p[:-1], p[1:]
    q = plan.p[i][:, None]
    seg = b - a
    s = np.clip(np.sum((q - a) * seg, -1) / np.maximum(np.sum(seg * seg, -1), 1e-12), 0, 1)
    gap = np.linalg.norm(q - (a + s[..., None] * seg), axis=-1).min(axis=1)
    assert gap.max() <= tolerance + 1e-9
    # in step: flying each leg at its speed after each hold arrives at the plan's times
    legs = np.linalg.norm(np.diff(p, axis=0), axis=-1)
    spent = np.divide(legs, speeds[1:], out=np.zeros_like(legs), where=speeds[1:] > 0)
    arrival = np.concatenate([[0.0], np.cumsum(holds[:-1] + spent)])
    assert np.allclose(arrival, plan.t[k], atol=1e-6)
    # the last waypoint holds to the plan's end
    assert arrival[-1] + holds[-1] == pytest.approx(plan.t[-1])


def test_qgc_plan_round_trip(run, tmp_path):
    out = export(run, tmp_path, "qgc", "--origin", ORIGIN_ARG, "--tolerance", "1.0")
    for i, name in enumerate(run.scenario.names):
        doc = json.loads((out / f"{name}.plan").read_text())
        assert doc["fileType"] == "Plan" and doc["version"] == 1
        mission = doc["mission"]
        assert mission["version"] == 2 and mission["vehicleType"] == 2
        items = [(it["command"], it["frame"], it["params"]) for it in mission["items"]]
        assert all(it["type"] == "SimpleItem" for it in mission["items"])
        home = mission["plannedHomePosition"]
        # the datum of --origin is unknown: altitudes relative to home, home's height written
        assert doc["uavform"]["altitude"] == "relative"
        geo, holds, speeds = waypoints_of(items, home[2], relative=True)
        check_mission(run, i, geo, holds, speeds, 1.0)
        # home: the ground under the start
        h = to_enu(ORIGIN, home[0], home[1], home[2])
        start = run.plan.p[i, 0]
        assert np.allclose(h[:2], start[:2], atol=0.01)
        assert h[2] == pytest.approx(float(run.setup.world.surface_height(start[:2])))
        fence = doc["geoFence"]["polygons"][0]
        assert fence["inclusion"] is True
        corners = to_enu(ORIGIN, *np.array(fence["polygon"]).T)
        w = run.scenario.world
        want = [[w.x[0], w.y[0]], [w.x[1], w.y[0]], [w.x[1], w.y[1]], [w.x[0], w.y[1]]]
        assert np.allclose(corners[:, :2], want, atol=0.01)


def test_wpl_round_trip_through_pymavlink(run, tmp_path):
    mavwp = pytest.importorskip("pymavlink.mavwp", reason="pymavlink: the test extra")
    qgc = export(run, tmp_path, "qgc", "--origin", ORIGIN_ARG, "--altitude", "amsl")
    out = export(run, tmp_path, "wpl", "--origin", ORIGIN_ARG, "--altitude", "amsl")
    for i, name in enumerate(run.scenario.names):
        loader = mavwp.MAVWPLoader()
        n = loader.load(str(out / f"{name}.waypoints"))
        items = [loader.wp(j) for j in range(n)]
        home, rest = items[0], items[1:]
        assert home.command == 16 and home.current == 1
        doc = json.loads((qgc / f"{name}.plan").read_text())
        want = [(it["command"], it["frame"], it["params"]) for it in doc["mission"]["items"]]
        assert [(w.command, w.frame) for w in rest] == [(c, f) for c, f, _ in want]
        got = [
            (w.command, w.frame, [w.param1, w.param2, w.param3, w.param4, w.x, w.y, w.z])
            for w in rest
        ]
        geo, holds, speeds = waypoints_of(got, 0.0, relative=False)
        check_mission(run, i, geo, holds, speeds, 1.0, match=1e-4)
        ref, _, _ = waypoints_of(want, 0.0, relative=False)
        enu = to_enu(ORIGIN, geo[:, 0], geo[:, 1], geo[:, 2])
        assert np.allclose(enu, to_enu(ORIGIN, ref[:, 0], ref[:, 1], ref[:, 2]), atol=0.01)
        # amsl: the heights in the datum, z + origin.alt
        assert geo[0, 2] == pytest.approx(run.plan.p[i, 0, 2] + ORIGIN.alt, abs=0.01)
    fence = mavwp.MAVWPLoader()
    assert fence.load(str(out / "fence.waypoints")) == 4
    assert {fence.wp(j).command for j in range(4)} == {5001}


@pytest.mark.parametrize("end", ["land", "rtl"])
def test_missions_take_off_first_and_land_last(run, tmp_path, end):
    mavwp = pytest.importorskip("pymavlink.mavwp", reason="pymavlink: the test extra")
    args = ("--origin", ORIGIN_ARG, "--altitude", "amsl", "--end", end)
    qgc, wpl = export(run, tmp_path, "qgc", *args), export(run, tmp_path, "wpl", *args)
    last = {"land": 21, "rtl": 20}[end]
    for i, name in enumerate(run.scenario.names):
        items = json.loads((qgc / f"{name}.plan").read_text())["mission"]["items"]
        commands = [it["command"] for it in items]
        assert commands[0] == 22 and commands[-1] == last
        assert 22 not in commands[1:] and {20, 21}.isdisjoint(commands[:-1])
        takeoff, first = items[0]["params"], items[1]["params"]
        assert items[1]["command"] == 16
        assert takeoff[4:] == first[4:]  # straight up to the first waypoint, at its altitude
        start = to_enu(ORIGIN, takeoff[4], takeoff[5], takeoff[6])
        assert np.allclose(start, run.plan.p[i, 0], atol=0.01)
        loader = mavwp.MAVWPLoader()
        n = loader.load(str(wpl / f"{name}.waypoints"))
        got = [loader.wp(j).command for j in range(n)]
        assert got == [16, *commands]  # row 0: home
        end_item = loader.wp(n - 1)
        if end == "rtl":
            assert end_item.frame == 2
            continue
        assert end_item.frame == 0  # amsl, as the waypoints
        down = to_enu(ORIGIN, end_item.x, end_item.y, end_item.z)
        goal = run.plan.p[i, -1]
        assert np.allclose(down[:2], goal[:2], atol=0.01)
        assert down[2] == pytest.approx(float(run.setup.world.surface_height(goal[:2])), abs=0.01)


def test_export_refuses_to_overwrite(run, tmp_path, capsys):
    export(run, tmp_path, "csv")
    code = main(["export", str(run.folder), "--format", "csv", "--out", str(tmp_path / "csv")])
    assert code == 2
    assert capsys.readouterr().err.strip() == (
        f"uavform: error: {tmp_path / 'csv'}: already holds plan/lead.csv; refusing to "
        "overwrite it (choose another --out)"
    )
