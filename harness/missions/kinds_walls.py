"""The kinds with walls and tight places: ``gates``, ``corners``, ``ceiling``, ``near_target``.

A wall is a chain of weather cylinders of one radius, ``PITCH`` radii apart (neighbours
overlap by 0.6 radius: their union covers the segment between their centres), standing across
the box's along-axis, from below its bottom to above its top. Along-axis and across-axis: the
box's x and y (or y and x, drawn), the start near one end of the along-axis, the target near
the other. Lengths in metres.
"""

from __future__ import annotations

import math

import numpy as np

from .draw import CLEARANCE, Draft, Redraw, assemble, band_of, q, route
from .formation import extent_of
from .kinds_open import SEPARATION, herringbone, skeleton

__all__ = ["BUILDERS"]

PITCH = 1.4  # radii between neighbouring cylinders of a wall
WALL_Z_OVER = 10.0  # m, the cylinders reach this far below the box's bottom and above its top


def _xy(axis: int, a: float, u: float) -> list[float]:
    """The point at ``a`` along and ``u`` across (axis 0: along x)."""
    return [q(a), q(u)] if axis == 0 else [q(u), q(a)]


def chain(u_from: float, u_to: float, radius: float) -> list[float]:
    """Across-positions of a chain's centres from ``u_from`` towards ``u_to`` (either way),
    PITCH radii apart, until one lies beyond ``u_to``."""
    step = math.copysign(PITCH * radius, u_to - u_from)
    out, u = [], u_from
    while (u - u_to) * step <= 0.0:
        out.append(u)
        u += step
    return [*out, u]


def _cylinders(axis, a, us, radius, z) -> list[dict]:
    return [
        {"kind": "weather", "center": _xy(axis, a, u), "radius": radius,
         "z": [q(z[0] - WALL_Z_OVER), q(z[1] + WALL_Z_OVER)]}
        for u in us
    ]  # fmt: skip


def _layout(rng, extent, walls: int, radius: float, across_min: float, clear: float = 0.0):
    """(along length, across length, wall positions along, start along, target along): the
    walls evenly from the start's end to the target's, each side of a wall at least ``clear``
    (and the formation's reach + the separation) free, plus the repulsion band (the scorer's
    obstacle exclusion radius at the default separation): room for the formation to fly most
    of the way unexcused (``[bounds] formation_excused_share``)."""
    inset = extent.reach + SEPARATION + 1.0
    free = max(clear, extent.reach + SEPARATION) + band_of(SEPARATION)
    room = free + radius + 30.0  # an end to a wall's centre line
    between = 2.0 * (free + radius) + SEPARATION + rng.uniform(20.0, 300.0)
    along = 2.0 * (inset + room) + (walls - 1) * between + rng.uniform(0.0, 300.0)
    across = max(across_min, 600.0) + rng.uniform(0.0, 400.0)
    a0, a1 = inset, along - inset
    if rng.uniform() < 0.5:
        a0, a1 = a1, a0
    first, last = a0 + math.copysign(room, a1 - a0), a1 - math.copysign(room, a1 - a0)
    span = np.linspace(0.0, 1.0, walls) if walls > 1 else np.array([0.5])
    return q(along, 10.0), q(across, 10.0), [first + f * (last - first) for f in span], a0, a1


def _frame(rng, extent, headroom=(20.0, 80.0)):
    top = CLEARANCE + max(band_of(SEPARATION), extent.cross_radius + SEPARATION)
    return [0.0, q(top + rng.uniform(*headroom) + 2.0)]


def build_gates(rng, name: str, seed: int) -> Draft:
    """1-2 walls across the route, each sealed but for one gate whose gap is a drawn 1.3-3 x
    the formation's width, at a drawn place across the box."""
    w = int(rng.integers(2, 4))
    formation = herringbone(rng, w, spacing=(45.0, 80.0))
    extent = extent_of(formation, w)
    walls, radius = int(rng.integers(1, 3)), q(rng.uniform(50.0, 90.0))
    ratios = [rng.uniform(1.305, 2.995) for _ in range(walls)]
    gaps = [q(r * extent.width) for r in ratios]
    axis = int(rng.integers(0, 2))
    clear = 0.5 * max(gaps) + SEPARATION  # room for kind_checks' control disc (0.9 x the gap)
    along, across, at, a0, a1 = _layout(
        rng, extent, walls, radius, max(gaps) + 4 * extent.reach, clear
    )
    z = _frame(rng, extent)
    zones, tags = [], []
    for a, gap in zip(at, gaps, strict=True):
        edge = extent.cross_radius + gap / 2.0 + 10.0
        u = rng.uniform(edge, across - edge)
        down = chain(u - gap / 2.0 - radius, 0.0, radius)[::-1]
        up = chain(u + gap / 2.0 + radius, across, radius)
        tags.append({"zones": list(range(len(zones), len(zones) + len(down) + len(up))),
                     "gate": len(down) - 1})  # fmt: skip
        zones += _cylinders(axis, a, down + up, radius, z)
    box = ([0.0, along], [0.0, across]) if axis == 0 else ([0.0, across], [0.0, along])
    s = skeleton(name, seed, *box, z, {"kind": "flat", "clearance": CLEARANCE}, formation,
                 zones=zones)  # fmt: skip
    ends = _ends(rng, axis, a0, a1, across, extent)
    s = assemble(rng, s, w, _heading(ends), ends=ends)
    for t, gap in zip(tags, gaps, strict=True):
        t["gap"], t["ratio"] = gap, round(gap / extent.width, 4)
    return Draft(s, {"wingmen": w, "walls": tags, "cylinder_radius": radius,
                     "width": round(extent.width, 3)})  # fmt: skip


def _ends(rng, axis, a0, a1, across, extent, u0=None, u1=None):
    inset = extent.reach + SEPARATION + 1.0
    u0 = rng.uniform(inset, across - inset) if u0 is None else u0
    u1 = rng.uniform(inset, across - inset) if u1 is None else u1
    return np.array(_xy(axis, a0, u0)), np.array(_xy(axis, a1, u1))


def _heading(ends) -> float:
    d = ends[1] - ends[0]
    return math.atan2(d[1], d[0])


def build_corners(rng, name: str, seed: int) -> Draft:
    """1-3 walls across the route, each open at one end only (alternating sides) by a drawn
    1.8-3 x the formation's width: the route zig-zags through the openings."""
    w = int(rng.integers(2, 4))
    formation = herringbone(rng, w, spacing=(45.0, 80.0))
    extent = extent_of(formation, w)
    walls, radius = int(rng.integers(1, 4)), q(rng.uniform(40.0, 80.0))
    openings = [q(rng.uniform(1.8, 3.0) * extent.width) for _ in range(walls)]
    axis = int(rng.integers(0, 2))
    along, across, at, a0, a1 = _layout(
        rng, extent, walls, radius, 2 * max(openings) + 4 * extent.reach
    )
    z = _frame(rng, extent)
    zones, tags, side = [], [], int(rng.integers(0, 2))
    for k, (a, o) in enumerate(zip(at, openings, strict=True)):
        open_high = (side + k) % 2 == 1  # the opening at the across-axis' high end
        if open_high:
            us = chain(across - o - radius, 0.0, radius)
        else:
            us = chain(o + radius, across, radius)
        tags.append({"zones": list(range(len(zones), len(zones) + len(us))), "opening": o,
                     "open_end": "high" if open_high else "low"})  # fmt: skip
        zones += _cylinders(axis, a, us, radius, z)
    box = ([0.0, along], [0.0, across]) if axis == 0 else ([0.0, across], [0.0, along])
    s = skeleton(name, seed, *box, z, {"kind": "flat", "clearance": CLEARANCE}, formation,
                 zones=zones)  # fmt: skip
    inset = extent.reach + SEPARATION + 1.0
    closed = [inset if t["open_end"] == "high" else across - inset for t in (tags[0], tags[-1])]
    ends = _ends(rng, axis, a0, a1, across, extent, *closed)
    s = assemble(rng, s, w, _heading(ends), ends=ends)
    return Draft(s, {"wingmen": w, "walls": tags, "cylinder_radius": radius,
                     "width": round(extent.width, 3)})  # fmt: skip


def build_ceiling(rng, name: str, seed: int) -> Draft:
    """A ridge of 3 or more Gaussian peaks across the route, the box's top a drawn
    clearance + 1.2-2 x the formation's cross radius above its highest point: the formation
    threads the layer between the terrain and the top (or goes round the ridge's end)."""
    w = int(rng.integers(2, 4))
    formation = herringbone(rng, w, spacing=(45.0, 80.0))
    extent = extent_of(formation, w)
    x = [0.0, q(rng.uniform(1000.0, 1800.0), 10.0)]
    y = [0.0, q(x[1] * rng.uniform(0.6, 1.0), 10.0)]
    heading = rng.uniform(0.0, 2.0 * math.pi)
    mid = np.array([x[1], y[1]]) / 2.0
    across = np.array([-math.sin(heading), math.cos(heading)])
    sigma = rng.uniform(80.0, 160.0)
    spacing = sigma * rng.uniform(1.2, 1.8)
    n = math.ceil(math.hypot(x[1], y[1]) / spacing) + 1
    high = rng.uniform(100.0, 250.0)
    peaks = [
        {"x": q(p[0]), "y": q(p[1]), "height": q(high * rng.uniform(0.7, 1.0)), "sigma": q(sigma)}
        for p in (mid + (k - (n - 1) / 2.0) * spacing * across for k in range(n))
    ]
    top_gap = q(CLEARANCE + extent.cross_radius * rng.uniform(1.2, 2.0) + 3.0)
    terrain = {"kind": "peaks", "resolution": 20.0, "clearance": CLEARANCE, "peaks": peaks}
    s = skeleton(name, seed, x, y, [0.0, 1.0], terrain, formation)
    s = assemble(rng, s, w, heading, top=lambda world: float(world.surface.z.max()) + top_gap,
                 fraction=(0.85, 1.0))  # fmt: skip
    return Draft(s, {"wingmen": w, "peaks": n, "top_gap": top_gap,
                     "heading_deg": q(math.degrees(heading))})  # fmt: skip


NEAR = ("radar", "weather", "terrain")
NEAR_LOW = 0.55  # bands: the nearest the target lies to its obstacle (kind_checks allows 0.5)
NEAR_TOP = 1.2  # bands: the farthest the target lies from its obstacle (kind_checks allows 1.25)
SPACING_MIN = 45.0  # m, over the scorer's UAV exclusion radius (twice the separation)


def build_near_target(rng, name: str, seed: int) -> Draft:
    """The target at a drawn 0.5-1.2 x the repulsion band from a radar dome, a weather
    cylinder or a hill's surface (inside the band the ``goal_aware`` remedy reaches it; at its
    edge the formation about the target reaches into it), and at least the formation's cross
    radius + the separation from it; the formation small enough for that."""
    w = int(rng.integers(2, 4))
    band = band_of(SEPARATION)
    angle = rng.uniform(90.0, 120.0)
    # the target's gap is at most NEAR_TOP bands and at least the cross radius + separation
    most = (NEAR_TOP * band - SEPARATION - 2.0) / (
        math.ceil(w / 2) * math.sin(math.radians(angle / 2))
    )
    if most < SPACING_MIN:
        raise Redraw(f"{w} wingmen do not fit the band of {band:g} m")
    spacing = q(rng.uniform(SPACING_MIN, min(70.0, most)))
    formation = {"shape": "herringbone", "spacing": spacing, "angle_deg": q(angle)}
    extent = extent_of(formation, w)
    lowest = max(NEAR_LOW, (extent.cross_radius + SEPARATION + 1.0) / band)
    obstacle, f = NEAR[int(rng.integers(0, 3))], rng.uniform(lowest, NEAR_TOP)
    x = [0.0, q(rng.uniform(900.0, 1600.0), 10.0)]
    y = [0.0, q(x[1] * rng.uniform(0.6, 1.0), 10.0)]
    heading = rng.uniform(0.0, 2.0 * math.pi)
    lift = f + rng.uniform(0.1, 1.0)  # the target's height over the ground, in bands
    z = [0.0, q(CLEARANCE + band * lift + rng.uniform(20.0, 80.0) + 2.0)]
    s = skeleton(name, seed, x, y, z, {"kind": "flat", "clearance": CLEARANCE}, formation)
    inset = extent.reach + SEPARATION + 1.0
    a, b = route(rng, (0.0, 0.0), (x[1], y[1]), inset, heading)
    bearing = heading + math.radians(rng.uniform(-120.0, 120.0))
    toward = np.array([math.cos(bearing), math.sin(bearing)])
    goal_z = CLEARANCE + band * lift
    params = {"wingmen": w, "obstacle": obstacle, "band_share": round(f, 4)}
    if obstacle == "terrain":
        goal_z = _hill(rng, s, b, toward, band * f)
    else:
        s["zones"] = [_near_zone(rng, obstacle, b, goal_z, toward, band * f, z)]
    s = assemble(rng, s, w, heading, ends=(a, b), goal_z=q(goal_z))
    return Draft(s, params)


def _near_zone(rng, kind: str, goal, goal_z: float, toward, gap: float, z) -> dict:
    if kind == "weather":
        radius = q(rng.uniform(60.0, 150.0))
        c = goal + (radius + gap) * toward
        return {"kind": "weather", "center": [q(c[0]), q(c[1])], "radius": radius,
                "z": [q(z[0] - WALL_Z_OVER), q(z[1] + WALL_Z_OVER)]}  # fmt: skip
    radius = q(rng.uniform(150.0, 260.0))
    reach = (radius + gap) ** 2 - goal_z**2  # the dome's centre on the flat ground at 0 m
    if reach <= 0.0:
        raise Redraw(
            f"a dome of {radius:g} m cannot be {gap:.0f} m from a target at {goal_z:.0f} m"
        )
    c = goal + math.sqrt(reach) * toward
    return {"kind": "radar", "center": [q(c[0]), q(c[1])], "radius": radius}


def _hill(rng, s: dict, goal, toward, gap: float) -> float:
    """A peak beside the target; the target's height: its surface + clearance + ``gap``."""
    sigma, height = rng.uniform(100.0, 200.0), rng.uniform(100.0, 250.0)
    c = goal + sigma * rng.uniform(0.0, 1.0) * toward
    peak = {"x": q(c[0]), "y": q(c[1]), "height": q(height), "sigma": q(sigma)}
    s["terrain"] = {"kind": "peaks", "resolution": 20.0, "clearance": CLEARANCE, "peaks": [peak]}
    r2 = (goal[0] - peak["x"]) ** 2 + (goal[1] - peak["y"]) ** 2
    surface = peak["height"] * math.exp(-r2 / (2.0 * peak["sigma"] ** 2))
    s["world"]["z"][1] = q(s["world"]["z"][1] + surface)
    return surface + CLEARANCE + gap


BUILDERS = {
    "gates": build_gates,
    "corners": build_corners,
    "ceiling": build_ceiling,
    "near_target": build_near_target,
}
