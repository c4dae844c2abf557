"""``uavform export RUN --format csv|qgc|wpl|rerun|mcap [--out DIR]``: a finished run out."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from .cli_guard import positive_float
from .export.mission import ENDS
from .export.run_export import FORMATS

EXAMPLE = """examples:
  uavform export runs/small --format csv             # runs/small/export/plan/*.csv, flight/*.csv
  uavform export runs/jacksboro --format qgc --out missions
  uavform export runs/small --format wpl --origin 47.3977,8.5456,488 --end rtl
  uavform export runs/small --format rerun           # runs/small/export/run.rrd: rerun FILE
  uavform export runs/small --format mcap            # runs/small/export/run.mcap: Foxglove

csv: t,x,y,z,vx,vy,vz,ax,ay,az,yaw in ENU metres (plan/ is a plan `uavform fly --plan` reads).
qgc, wpl: a take-off, waypoints within --tolerance of the plan, a speed change per leg, a start
hold, a landing (or --end rtl), on WGS84 through the scenario's [world] origin (or a raster
terrain's south-west corner). rerun, mcap: the scene, paths, poses, rigid slots and errors over
time; they need the export extra (pip install 'uavform[export]')."""

TOLERANCE_MAX = 1.0e7  # m: a local frame reaches at most this far (contract.ranges.MAX_LENGTH)
# m: the origin's altitude, from the deepest ocean floor to the edge of space (100 km)
ALT_LOW, ALT_HIGH = -11000.0, 100000.0


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "export",
        help="the plan and the flight as per-UAV CSV, QGroundControl .plan or MAVLink WPL files, "
        "a Rerun recording or an MCAP log",
        description="Export a finished run's plan (and flight, for csv) for other tools.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("dir", type=Path, metavar="RUN", help="a finished run folder")
    p.add_argument("--format", required=True, choices=FORMATS)
    p.add_argument("--out", type=Path, help="output folder (default: RUN/export)")
    p.add_argument(
        "--origin",
        metavar="LAT,LON[,ALT]",
        help="WGS84 degrees (and m) of the ENU origin, for a scenario that has none",
    )
    p.add_argument(
        "--tolerance",
        type=positive_float(TOLERANCE_MAX, " m"),
        default=1.0,
        help="m, waypoints within this of the plan",
    )
    p.add_argument(
        "--altitude",
        choices=("auto", "amsl", "relative"),
        default="auto",
        help="amsl: heights in the DEM's datum; relative: above home (the ground under the "
        "start); auto: amsl when the datum is known",
    )
    p.add_argument(
        "--end",
        choices=tuple(ENDS),
        default="land",
        help="qgc, wpl: the mission's last item: land below the plan's end, or return to launch",
    )
    return p


def parse_origin(text: str):
    from contract.errors import ScenarioError
    from contract.world import GeoOrigin

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    ok = len(values) in (2, 3) and -90 <= values[0] <= 90 and -180 <= values[1] <= 180
    if not ok:
        raise ScenarioError(
            f"expected LAT,LON[,ALT] in degrees (and m), got {text!r}", key="--origin"
        )
    if len(values) == 3 and not (math.isfinite(values[2]) and ALT_LOW <= values[2] <= ALT_HIGH):
        raise ScenarioError(
            f"the altitude must be finite and from {ALT_LOW:g} to {ALT_HIGH:g} m, got {text!r}",
            key="--origin",
        )
    return GeoOrigin(lat=values[0], lon=values[1], alt=values[2] if len(values) == 3 else 0.0)


def run(args, bars) -> int:
    from .export import MissionOptions, export_run

    origin = parse_origin(args.origin) if args.origin else None
    options = MissionOptions(tolerance=args.tolerance, altitude=args.altitude, end=args.end)
    paths = export_run(args.dir, args.format, args.out, origin=origin, options=options)
    bars.close()
    folder = paths[0].parent if args.format != "csv" else paths[0].parent.parent
    if len(paths) == 1:
        print(f"wrote {paths[0]}")
        return 0
    print(f"wrote {len(paths)} {args.format} files in {folder}")
    return 0
