"""The checks of each kind, on the loaded scenario and the tag's drawn parameters.

What a kind promises is recomputed from the scenario's own keys wherever it can be (a gate's
gap from its zones, the ceiling's distance from the built terrain, the target's gap from the
world); the tag only says which zones form a wall and what distance the kind stated.

Walls (``gates``, ``corners``): a chain of weather cylinders, listed by their zone indices.
A ``gates`` wall is sealed but for its gate: its cylinders stand in order along the wall's
direction w (their centres' projections on w strictly increasing), each overlaps the next
(the union of two discs covers the segment between their centres when they overlap) except the
gate's pair, the chain's ends lie beyond the box's extent along w, every cylinder spans the
box's heights, and the leader's start and the target lie on opposite sides of the chain. A
path from one to the other inside the box then crosses the chain, and only on the gate's
segment between the pair's centres, where the two distances to the pair's surfaces add up to
the gap: a tube of radius above gap / 2 cannot pass. ``wallK_only_way`` confirms it with the
corridor search in the horizontal plane past that wall alone: a disc 1.1 x its gap across
finds no way, one 0.9 x finds one (so the gate, not the box, is what stops the wider one).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from contract.world import WorldBox

from .corridor import Corridor, corridor, least_gap_along
from .formation import SHAPES, Extent

__all__ = ["KIND_CHECKS", "Check", "Context", "chain_side", "check", "gate_gap"]

GATE_RATIO = (1.3, 3.0)  # the gap over the formation's width
ONLY_WAY_FACTOR = 1.1  # the width of the disc that must find no way: this x the wall's gap
CONTROL_FACTOR = 0.9  # ... and of the one that must find a way (the gate, not the box, decides)
NO_FLOOR = 1e9  # m, a clearance below every terrain: the zones alone bound the plane's search
NEAR_SHARE = 1.25  # near_target: the target's gap at most this x the repulsion band
NEAR_LOW = 0.5  # near_target: and at least this x it (inside it: goal_aware reaches it)
CLIMB_MIN = 100.0  # m, climb: the least height between the leader's start and the target
SCALE_BOX = (300.0, 30000.0)  # m, the box's longer side
SCALE_SEPARATION = (5.0, 150.0)  # m
SCALE_SPEED = (3.0, 25.0)  # m/s, [limits] v_horizontal
SCALE_TIME_MAX = 1200.0  # s, the corridor at the cruise speed (half the limit): the flight's bound
CROWD_UAVS = (3, 12)
WIND_SPEED = (1.0, 8.0)  # m/s
TOLERANCE = 0.2  # m: the numbers are written to 0.1 m


@dataclass(frozen=True)
class Context:
    """What the checks read: the loaded scenario and world, the formation's extents, the
    repulsion band, the corridor's box and what the corridor search found, the tag's params."""

    scenario: Any  # contract.scenario.Scenario
    world: Any  # terrain.world.World
    extent: Extent
    band: float  # m, [planner] d_safe scaled
    box: WorldBox  # the corridor's box
    corridor: Corridor
    params: dict


@dataclass(frozen=True)
class Check:
    """One feasibility check."""

    name: str
    ok: bool
    value: float | int | str  # what was measured (m, unless the requirement says otherwise)
    requirement: str  # what it had to be


def check(name: str, ok: bool, value, requirement: str) -> Check:
    if isinstance(value, np.floating | np.integer):
        value = value.item()
    return Check(name, bool(ok), value, requirement)


def _zone_xy(ctx: Context, i: int) -> tuple[np.ndarray, float]:
    z = ctx.scenario.zones[i]
    return np.asarray(z.center, float), float(z.radius)


def gate_gap(ctx: Context, pair) -> float:
    """m, the gap between the surfaces of two cylinders (their zone indices)."""
    (a, ra), (b, rb) = _zone_xy(ctx, pair[0]), _zone_xy(ctx, pair[1])
    return float(np.linalg.norm(b - a) - ra - rb)


def chain_side(centres: np.ndarray, p) -> float:
    """The side of ``p`` (2,) m of the polyline through ``centres`` (C, 2): the sign of the
    cross product with the segment whose span along the chain's direction holds p."""
    w = centres[-1] - centres[0]
    w = w / np.linalg.norm(w)
    t = centres @ w
    k = int(np.clip(np.searchsorted(t, float(np.asarray(p) @ w)) - 1, 0, len(t) - 2))
    d, e = centres[k + 1] - centres[k], np.asarray(p, float) - centres[k]
    return float(np.sign(d[0] * e[1] - d[1] * e[0]))


def _sealed(ctx: Context, wall: dict) -> tuple[bool, str]:
    """Whether a gates wall is sealed but for its gate (see the module's text), and why not."""
    s = ctx.scenario
    idx = list(wall["zones"])
    if any(s.zones[i].kind != "weather" for i in idx):
        return False, "a wall's zone is not a weather cylinder"
    centres = np.array([s.zones[i].center for i in idx], float)
    radii = np.array([s.zones[i].radius for i in idx], float)
    w = (centres[-1] - centres[0]) / np.linalg.norm(centres[-1] - centres[0])
    t = centres @ w
    corners = np.array([[x, y] for x in s.world.x for y in s.world.y]) @ w
    links = np.linalg.norm(np.diff(centres, axis=0), axis=1) - radii[:-1] - radii[1:]
    gate = int(wall["gate"])
    tops = all(s.zones[i].z[0] <= s.world.z[0] and s.zones[i].z[1] >= s.world.z[1] for i in idx)
    sides = chain_side(centres, s.uav[0].start[:2]) * chain_side(centres, s.target.position[:2])
    reasons = [
        (bool(np.all(np.diff(t) > 0.0)), "the cylinders are not in order along the wall"),
        (bool(np.all(np.delete(links, gate) < 0.0)), "two neighbours do not overlap"),
        (t[0] < corners.min() and t[-1] > corners.max(), "the wall does not span the box"),
        (tops, "a cylinder does not span the box's heights"),
        (sides < 0.0, "the start and the target are on the same side"),
    ]
    bad = [why for ok, why in reasons if not ok]
    return (not bad), ("; ".join(bad) or "sealed but for the gate")


def _gates(ctx: Context) -> list:
    walls, width = ctx.params.get("walls", []), ctx.extent.width
    out = [check("walls", len(walls) >= 1, len(walls), "at least one wall")]
    for k, wall in enumerate(walls):
        ok, why = _sealed(ctx, wall)
        out.append(check(f"wall{k + 1}_sealed", ok, why, "sealed but for its gate"))
        gate = int(wall["gate"])
        gap = gate_gap(ctx, (wall["zones"][gate], wall["zones"][gate + 1]))
        ratio = gap / width
        out.append(check(f"wall{k + 1}_gap_ratio", GATE_RATIO[0] <= ratio <= GATE_RATIO[1],
                         round(ratio, 4), f"{GATE_RATIO[0]}-{GATE_RATIO[1]} x the width {width:.4g} m"))  # fmt: skip
        out.append(_only_way(ctx, wall["zones"], gap, f"wall{k + 1}_only_way"))
    return out


def _only_way(ctx: Context, zones, gap: float, name: str) -> Check:
    """In the horizontal plane at the box's mid-height (the walls' cylinders span every
    height), over the wall's cylinders alone, a disc of ONLY_WAY_FACTOR x the gap finds no way
    from the start to the target, and one of CONTROL_FACTOR x the gap does."""
    s = ctx.scenario
    solids = tuple(ctx.world.zones[i] for i in zones)
    # the wall alone, the terrain never binding
    wall = dataclasses.replace(ctx.world, zones=solids, clearance=-NO_FLOOR)
    mid = 0.5 * (s.world.z[0] + s.world.z[1])
    plane = WorldBox(x=s.world.x, y=s.world.y, z=(mid - 0.5, mid + 0.5))
    ends = [[*p[:2], mid] for p in (s.uav[0].start, s.target.position)]
    wide = corridor(wall, plane, *ends, ONLY_WAY_FACTOR * gap / 2.0)
    narrow = corridor(wall, plane, *ends, CONTROL_FACTOR * gap / 2.0)
    value = ("a way at " if wide.found else "no way at ") + f"{ONLY_WAY_FACTOR:g} x the gap, "
    value += ("a way at " if narrow.found else "no way at ") + f"{CONTROL_FACTOR:g} x"
    return check(name, not wide.found and narrow.found, value,
                 f"in the plane, past the wall alone, no way for a disc {ONLY_WAY_FACTOR:g} x "
                 f"the gap ({gap:.4g} m) wide, a way for one {CONTROL_FACTOR:g} x")  # fmt: skip


def _corners(ctx: Context) -> list:
    s = ctx.scenario
    straight = np.vstack([s.uav[0].start, s.target.position])
    blocked = least_gap_along(ctx.world, straight)
    c = ctx.corridor
    detour = c.length / float(np.linalg.norm(straight[1] - straight[0])) if c.found else math.nan
    walls = len(ctx.params.get("walls", []))
    return [
        check("walls", walls >= 1, walls, "at least one wall"),
        check("straight_blocked", blocked < 0.0, blocked, "the straight line enters a zone (< 0 m)"),
        check("detour", c.found and detour > 1.0, detour, "the corridor's length / the straight line > 1"),
    ]  # fmt: skip


def _ceiling(ctx: Context) -> list:
    s, stated = ctx.scenario, float(ctx.params.get("top_gap", math.nan))
    gap = float(s.world.z[1] - ctx.world.surface.z.max())
    most = s.terrain.clearance + 2.0 * ctx.extent.cross_radius + 2.5
    return [check("under_top", gap <= stated + TOLERANCE and gap <= most, gap,
                  f"the terrain within the stated {stated:g} m (and {most:.4g} m) of the top")]  # fmt: skip


def _near_target(ctx: Context) -> list:
    from planner.guide import constraint_gap

    gap = float(constraint_gap(ctx.world, np.array([ctx.scenario.target.position]),
                               ctx.world.clearance)[0])  # fmt: skip
    top = NEAR_SHARE * ctx.band + TOLERANCE
    low = NEAR_LOW * ctx.band - TOLERANCE
    return [check("near", low <= gap <= top, gap,
                  f"the target's gap within {low:.4g}-{top:.4g} m (about the band's edge)")]  # fmt: skip


def _climb(ctx: Context) -> list:
    s = ctx.scenario
    dz = float(s.target.position[2] - s.uav[0].start[2])
    up = ctx.params.get("direction") == "up"
    ok = abs(dz) >= CLIMB_MIN and (dz > 0) == up
    return [check("climb", ok, dz, f"|dz| >= {CLIMB_MIN:g} m, {'up' if up else 'down'}")]


def _scale(ctx: Context) -> list:
    s, c = ctx.scenario, ctx.corridor
    side = max(s.world.x[1] - s.world.x[0], s.world.y[1] - s.world.y[0])
    speed, sep = s.limits.v_horizontal, s.limits.separation
    time = c.length / (s.planner.cruise_fraction * speed) if c.found else math.inf
    return [
        check("box", SCALE_BOX[0] <= side <= SCALE_BOX[1], side, f"{SCALE_BOX} m"),
        check("separation", SCALE_SEPARATION[0] <= sep <= SCALE_SEPARATION[1], sep, f"{SCALE_SEPARATION} m"),
        check("speed", SCALE_SPEED[0] <= speed <= SCALE_SPEED[1], speed, f"{SCALE_SPEED} m/s"),
        check("cruise_time", time <= SCALE_TIME_MAX, time, f"<= {SCALE_TIME_MAX:g} s at the cruise speed"),
    ]  # fmt: skip


def _crowd(ctx: Context) -> list:
    n, shape = len(ctx.scenario.uav), ctx.params.get("shape")
    return [
        check("uavs", CROWD_UAVS[0] <= n <= CROWD_UAVS[1], n, f"{CROWD_UAVS[0]}-{CROWD_UAVS[1]} UAVs"),
        check("shape", shape in SHAPES, str(shape), " | ".join(SHAPES)),
    ]  # fmt: skip


def _heading(ctx: Context) -> list:
    """The formation's starting heading (the rotation that best maps the slots onto the
    wingmen's starts) against the route's and the tag's turn."""
    s = ctx.scenario
    rel = s.starts[1:, :2] - s.starts[0, :2]
    slots = ctx.extent.slots[:, :2]
    face = math.atan2(float(np.sum(slots[:, 0] * rel[:, 1] - slots[:, 1] * rel[:, 0])),
                      float(np.sum(slots[:, 0] * rel[:, 0] + slots[:, 1] * rel[:, 1])))  # fmt: skip
    d = np.subtract(s.target.position[:2], s.uav[0].start[:2])
    turn = math.degrees(face - math.atan2(d[1], d[0]))
    turn = (turn + 180.0) % 360.0 - 180.0
    stated = float(ctx.params.get("turn_deg", math.nan))
    off = abs((turn - stated + 180.0) % 360.0 - 180.0)
    return [check("turn", off <= 5.0, round(turn, 2), f"the stated {stated:g} deg within 5 deg")]


def _wind(ctx: Context) -> list:
    d = ctx.scenario.disturbances
    speed = math.hypot(*d.wind[:2])
    lo, hi = WIND_SPEED
    return [check("wind", lo - 0.01 <= speed <= hi + 0.01 and d.gust_sigma <= 1.5, speed,
                  f"{lo:g}-{hi:g} m/s, gusts <= 1.5 m/s rms")]  # fmt: skip


def _terrain(kind: str):
    def checks(ctx: Context) -> list:
        t = ctx.scenario.terrain
        ok = t.kind == kind and (kind != "flat" or not ctx.scenario.zones)
        if kind == "file":
            ok = ok and t.path is not None and "/" not in t.path and ".." not in t.path
        return [check("terrain", ok, t.kind, f'[terrain] kind = "{kind}"' + (" beside the file" if kind == "file" else ""))]  # fmt: skip

    return checks


KIND_CHECKS = {
    "open": _terrain("flat"),
    "peaks": _terrain("peaks"),
    "dem": _terrain("file"),
    "gates": _gates,
    "ceiling": _ceiling,
    "climb": _climb,
    "corners": _corners,
    "scale": _scale,
    "crowd": _crowd,
    "heading": _heading,
    "near_target": _near_target,
    "wind": _wind,
}
