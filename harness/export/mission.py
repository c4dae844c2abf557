"""A plan as a waypoint mission: the fewest-ish waypoints within a tolerance, timed to stay in step.

``waypoints(t, p, tolerance)``: where the UAV stands (stays within tolerance / 2 of a point for
at least ``STAND_MIN`` s) becomes one waypoint with a hold time (the first such hold is the
start delay: the plan's wingmen may wait while the leader sets off); each stretch in between is
decimated by Ramer-Douglas-Peucker at tolerance / 2. So every plan sample lies within
``tolerance`` of the mission's polyline (the test checks it), though RDP does not promise the
fewest waypoints. Each leg is flown at its own speed, the leg's length over the plan's time for
it, so each UAV reaches each waypoint at the plan's time: the missions stay in step when they
are started together, every UAV holding at its first waypoint (its start point; take off to it
first).

``make_mission(...)`` turns the waypoints into a flyable list of MAVLink mission items (MAV_CMD
and frame numbers of the MAVLink common set):

- NAV_TAKEOFF (22) first, straight up from home to the first waypoint's altitude (param1 =
  0 minimum pitch, param4 = None yaw unchanged, latitude and longitude of the start);
- NAV_WAYPOINT (16, param1 = hold s) per waypoint, each after a DO_CHANGE_SPEED (178, param1 =
  1 ground speed, param2 = m/s, param3 = -1 throttle unchanged) for the leg into it;
- last, with ``end`` "land", NAV_LAND (21) below the plan's end (param1 = 0 no abort
  altitude, param2 = 0 no precision landing, param4 = None, altitude: the ground there), or,
  with "rtl", NAV_RETURN_TO_LAUNCH (20, no parameters, MAV_FRAME_MISSION): back to home.

The take-off is not in the plan: the missions keep the plan's times from the first waypoint on,
so start them together once every UAV hovers there (its first hold is the plan's start delay).
Altitudes, ``altitude``:

- "amsl": MAV_FRAME_GLOBAL (0), the height in the origin's vertical datum (z + origin.alt);
  the default when the datum is known (``[world] origin`` datum, or the raster's);
- "relative": MAV_FRAME_GLOBAL_RELATIVE_ALT (3), above the home position: the ground under the
  UAV's start (its height in the datum written as the home altitude); the default otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "ALTITUDE_FRAMES",
    "ENDS",
    "Mission",
    "MissionOptions",
    "Waypoint",
    "fence_polygon",
    "make_mission",
    "rdp",
    "waypoints",
]

STAND_MIN = 5.0  # s: standing still at least this long becomes a hold (shorter: a slow leg)
CMD_WAYPOINT, CMD_CHANGE_SPEED = 16, 178  # MAV_CMD_NAV_WAYPOINT, MAV_CMD_DO_CHANGE_SPEED
CMD_RTL, CMD_LAND, CMD_TAKEOFF = 20, 21, 22  # MAV_CMD_NAV_RETURN_TO_LAUNCH, _LAND, _TAKEOFF
ENDS = {"land": CMD_LAND, "rtl": CMD_RTL}
CMD_FENCE_VERTEX = 5001  # MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
FRAME_GLOBAL, FRAME_MISSION, FRAME_RELATIVE = 0, 2, 3  # MAV_FRAME_*
ALTITUDE_FRAMES = {"amsl": FRAME_GLOBAL, "relative": FRAME_RELATIVE}


@dataclass(frozen=True)
class MissionOptions:
    """How a plan becomes a mission."""

    tolerance: float = 1.0  # m, every plan sample within this of the waypoints' polyline
    altitude: str = "auto"  # "amsl", "relative" or "auto" (amsl when the datum is known)
    end: str = "land"  # "land" (below the last waypoint) or "rtl" (return to launch)


@dataclass(frozen=True)
class Waypoint:
    p: np.ndarray  # (3,) m, ENU
    t: float  # s, plan time of arrival
    hold: float  # s, wait here before the next leg
    speed: float  # m/s, ground speed of the leg into this waypoint (0 for the first)


@dataclass(frozen=True)
class Mission:
    """One UAV's mission on the map."""

    name: str
    waypoints: tuple[Waypoint, ...]
    items: tuple[tuple[int, int, tuple[float | None, ...]], ...]  # (command, frame, 7 params)
    home: tuple[float, float, float]  # lat deg, lon deg, height m in the datum
    altitude: str  # "amsl" or "relative"


def rdp(p: np.ndarray, tol: float) -> np.ndarray:
    """Indices kept by Ramer-Douglas-Peucker: every point of p (N, 3) within tol of the
    polyline through the kept ones (first and last always kept)."""
    keep = np.zeros(len(p), bool)
    keep[[0, -1]] = True
    stack = [(0, len(p) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        seg = p[j] - p[i]
        q = p[i + 1 : j] - p[i]
        length2 = float(seg @ seg)
        s = np.clip(q @ seg / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(q))
        d = np.linalg.norm(q - s[:, None] * seg, axis=-1)
        k = int(np.argmax(d))
        if d[k] > tol:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return np.flatnonzero(keep)


def _stands(t: np.ndarray, p: np.ndarray, radius: float) -> list[tuple[int, int]]:
    """(first, last) index of each stretch within ``radius`` of its first point for at least
    STAND_MIN s."""
    out, k, n = [], 0, len(t)
    while k < n - 1:
        d = np.linalg.norm(p[k:] - p[k], axis=-1)
        away = np.flatnonzero(d > radius)
        end = k + (int(away[0]) - 1 if away.size else n - 1 - k)
        if t[end] - t[k] >= STAND_MIN:
            out.append((k, end))
            k = end + 1
        else:
            k += 1
    return out


def waypoints(t: np.ndarray, p: np.ndarray, tolerance: float) -> list[Waypoint]:
    """The waypoints of one UAV's path: t (N,) s, p (N, 3) m (see the module docstring)."""
    half = tolerance / 2.0
    stands = _stands(t, p, half)
    marks: list[tuple[int, float]] = []  # (index, hold)
    k, n = 0, len(t)
    for first, last in stands:
        if first > k:
            marks += [(int(i), 0.0) for i in k + rdp(p[k : first + 1], half)[1:-1]]
        marks.append((first, float(t[last] - t[first])))
        k = last
    if k < n - 1:
        marks += [(int(i), 0.0) for i in k + rdp(p[k:], half)[1:-1]]
        marks.append((n - 1, 0.0))
    if marks[0][0] != 0:
        marks.insert(0, (0, 0.0))
    out: list[Waypoint] = []
    for j, (i, hold) in enumerate(marks):
        if j == 0:
            speed = 0.0
        else:
            prev = out[-1]
            span = float(t[i]) - (prev.t + prev.hold)
            speed = float(np.linalg.norm(p[i] - prev.p)) / span if span > 0 else 0.0
        out.append(Waypoint(p=np.array(p[i], float), t=float(t[i]), hold=hold, speed=speed))
    return out


def fence_polygon(box, origin) -> list[tuple[float, float]]:
    """(lat, lon) deg of the box's four corners, counter-clockwise from the south-west."""
    from terrain.geo import to_geodetic

    x0, x1 = box.x
    y0, y1 = box.y
    corners = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
    geo = to_geodetic(origin, corners)
    return [(float(a), float(b)) for a, b, _ in geo]


def make_mission(name, t, p, origin, ground, options: MissionOptions) -> Mission:
    """The mission of one UAV: t (N,), p (N, 3) ENU; ``ground`` (2,) m, the surface z under its
    start and under its end (home's height is ground[0] + origin.alt)."""
    from terrain.geo import to_geodetic

    altitude = options.altitude
    if altitude == "auto":
        altitude = "amsl" if origin.datum else "relative"
    frame = ALTITUDE_FRAMES[altitude]
    wps = waypoints(np.asarray(t, float), np.asarray(p, float), options.tolerance)
    last = np.asarray(p, float)[-1]  # the plan's end: the last waypoint, within tolerance / 2
    ends = np.array([[wps[0].p[0], wps[0].p[1], ground[0]], [last[0], last[1], ground[1]]])
    geo = to_geodetic(origin, np.array([w.p for w in wps]))
    home_geo, land_geo = to_geodetic(origin, ends)
    home = (float(home_geo[0]), float(home_geo[1]), float(home_geo[2]))

    def alt(h) -> float:
        return float(h) if altitude == "amsl" else float(h) - home[2]

    lat0, lon0, h0 = (float(v) for v in geo[0])
    items: list[tuple[int, int, tuple[float | None, ...]]] = [
        (CMD_TAKEOFF, frame, (0.0, 0.0, 0.0, None, lat0, lon0, alt(h0)))
    ]
    for j, (w, (lat, lon, h)) in enumerate(zip(wps, geo, strict=True)):
        if j > 0:
            items.append((CMD_CHANGE_SPEED, FRAME_MISSION, (1.0, w.speed, -1.0, 0.0, 0, 0, 0)))
        items.append(
            (CMD_WAYPOINT, frame, (w.hold, 0.0, 0.0, None, float(lat), float(lon), alt(h)))
        )
    if options.end == "rtl":
        items.append((CMD_RTL, FRAME_MISSION, (0.0, 0.0, 0.0, 0.0, 0, 0, 0)))
    else:
        lat, lon, h = (float(v) for v in land_geo)
        items.append((CMD_LAND, frame, (0.0, 0.0, 0.0, None, lat, lon, alt(h))))
    return Mission(
        name=name, waypoints=tuple(wps), items=tuple(items), home=home, altitude=altitude
    )
