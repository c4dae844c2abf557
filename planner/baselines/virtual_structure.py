"""The virtual-structure formation baseline (Lewis and Tan 1997; for UAVs Beard, Lawton and
Hadaegh 2001): the formation flown as one rigid body.

The structure's origin is the leader; it follows the global path of
``planner.baselines.global_path`` (OMPL's RRT*, its corners rounded), timed so that every slot of
the rigid structure keeps ``[limits]`` (``planner.baselines.vs_timing``). Each wingman's reference
is its slot of the structure, p_i(t) = p_L(t) + R(t) S_i, S_i the contract's slot
(``contract.slots.slot_offsets``) and R the slot frame the scorer judges in (x along the leader's
velocity with its yaw and inclination, y left horizontal; below 1 m/s the last direction): the
formation is rigid by construction, not by feedback.

The UAVs start at their own starts, not on their slots: first a join phase, in which the
structure holds at the leader's start, heading along its path's first direction, while each
wingman flies a rest-to-rest curve to its slot within the limits (straight where that is clear of
the terrain and the zones, else its own RRT* path). That first direction is the one from the
start to the target wherever the path can begin along it (``global_path.aligned_start``): the
scorer's frame points that way until the leader first moves, so the hold is judged in the frame
the structure holds in; where the path must set off more than 30 degrees from it, the slots of
the hold lie metres from the scorer's and the wingmen count as formed once the leader moves. The joins are scheduled one wingman at a
time, the longest first, each delayed by whole steps until it keeps ``[limits] separation`` (plus
a margin) from the leader and from the wingmen already scheduled (prioritised planning with
delays, Erdmann and Lozano-Perez 1987); then the structure moves.

Where a slot leaves the world box (a target in a corner of the box, a start on its edge), the
wingman is held inside by a smooth clamp (``clamp_into_box``): it leaves its slot only within
half the clamp's band of the wall and only as far as the band's eighth, the scorer excuses the
steps where its slot is outside the box, and the timing slows the slot while it crosses the band
so that the clamp's curvature stays within the limits.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np

from contract.hermite import intervals
from contract.slots import slot_offsets
from planner.api import Plan, PlanningError, formed_times
from planner.plugins import make_plan

from .global_path import global_path, path_clear, round_corners, structure_path
from .vs_timing import (
    Timed,
    TimingParams,
    first_heading,
    frame_directions,
    frame_rotations,
    rigid_slots,
    time_curve,
    time_structure,
)


@dataclass(frozen=True)
class StructureParams:
    """The join phase and the ends of the plan."""

    separation_margin: float = 0.25  # -, share of [limits] separation the join adds to it
    delay_step: float = 1.0  # s, a wingman's join is delayed by multiples of this
    delay_max: float = 600.0  # s, and by at most this
    settle: float = 2.0  # s, the structure holds once the last wingman is on its slot
    end_hold: float = 5.0  # s, the plan holds at the target at its end


def plan(scenario, world) -> Plan:
    """The virtual structure's plan of the scenario (module doc). Raises ``PlanningError``."""
    params = StructureParams()
    offsets = slot_offsets(scenario.formation, len(scenario.uav) - 1)
    path = structure_path(scenario, world, seed=scenario.seed)
    timed = time_structure(scenario, path.curve)
    heading = first_heading(timed)
    band = TimingParams().band
    lo, hi = np.asarray(scenario.world.lo, float), np.asarray(scenario.world.hi, float)
    hold = rigid_slots(timed.p[:1], frame_rotations(heading[None]), offsets)[:, 0]
    hold = clamp_into_box(hold, lo, hi, band)
    joins, delays = schedule(scenario, world, timed.p[0], hold, params)
    dt = scenario.planner.dt
    ends = [d + len(j) - 1 for d, j in zip(delays, joins, strict=True)]
    n_join = max(ends, default=0) + math.ceil(params.settle / dt)
    n_end = math.ceil(params.end_hold / dt)
    lead = np.concatenate(
        [np.repeat(timed.p[:1], n_join, 0), timed.p, np.repeat(timed.p[-1:], n_end, 0)]
    )
    t = np.arange(len(lead)) * dt
    v_lead = np.gradient(lead, t, axis=0)
    slots = rigid_slots(lead, frame_rotations(frame_directions(v_lead, heading)), offsets)
    slots = clamp_into_box(slots, lo, hi, band)
    wing = slots.copy()
    for w, (d, j) in enumerate(zip(delays, joins, strict=True)):
        wing[w, :n_join] = _delayed(j, d, n_join)
    p = np.concatenate([lead[None], wing])
    target = np.concatenate(
        [np.repeat(np.asarray(scenario.target.position, float)[None, None], len(t), 1), slots]
    )
    target[1:, :n_join] = hold[:, None]
    return _finish(scenario, make_plan(scenario, t, p, target=target), path, timed, n_join)


def _finish(scenario, plan_: Plan, path, timed: Timed, n_join: int) -> Plan:
    """The plan with its saved a the flight's curve's own (the Hermite's acceleration at the
    start of each step, at the end of the last), its formed times and provenance."""
    b = scenario.bounds
    formed = formed_times(plan_.t, plan_.p, plan_.target, b.formed_within, b.formed_hold)
    ends = np.zeros((3, plan_.p.shape[0], len(plan_.t) - 1, 3))
    intervals(plan_.t, np.ascontiguousarray(plan_.p), np.ascontiguousarray(plan_.v), ends)
    a = np.concatenate([ends[0], ends[1][:, -1:]], axis=1)
    provenance = {
        "planner": "virtual_structure",
        "inflate": path.inflate,
        "cross_radius": path.full_inflate,
        "inflation_reduced": bool(path.inflate < path.full_inflate),
        "join_time": float(plan_.t[n_join]),
        "path_length": float(timed.s[-1]),
    }
    return dataclasses.replace(plan_, a=a, formed_time=formed, provenance=provenance)


def clamp_into_box(q: np.ndarray, lo: np.ndarray, hi: np.ndarray, band: float) -> np.ndarray:
    """Points q (..., 3) held inside the box [lo, hi] by a smooth clamp on each axis: the
    identity up to half the band inside a wall, then a curve whose slope falls from 1 to 0 as a
    smoothstep over the band, so that it meets the wall with slope and curvature 0 (C2: a slot
    crossing the band at speed c asks at most 1.5 c^2 / band of acceleration,
    ``vs_timing.band_speed``); a point moves by at most 3 band / 32 before it is outside."""
    q = np.array(q, float)
    for j in range(3):
        x = _soft_upper(q[..., j], float(hi[j]), band)
        q[..., j] = -_soft_upper(-x, -float(lo[j]), band)
    return q


def _soft_upper(x: np.ndarray, wall: float, band: float) -> np.ndarray:
    tau = np.clip((x - (wall - 0.5 * band)) / band, 0.0, 1.0)
    return np.where(tau >= 1.0, wall, x - band * (tau**3 - 0.5 * tau**4))


def _timed_join(scenario, world, i: int, poly: np.ndarray) -> np.ndarray | None:
    """(n, 3) m: wingman i flown rest-to-rest along the polyline (its corners rounded) at the
    plan's dt within its limits; None where the polyline is not clear of the obstacles."""
    if len(poly) == 2 and float(np.linalg.norm(poly[1] - poly[0])) < 1e-9:
        return poly[:1].copy()
    if not path_clear(world, poly, 0.0).all():
        return None
    curve = round_corners(world, poly, 0.0)
    return time_curve(curve, np.zeros((0, 3)), scenario.limits, scenario.planner.dt).p


def join_candidates(scenario, world, i: int, goal: np.ndarray, statics, required: float):
    """Wingman i's joins from its start to ``goal``, to be tried in turn: the straight one (its
    own RRT* path where that is blocked), then, for each UAV holding still (``statics``, (S, 3))
    that the straight line passes within ``required``, a dog-leg round it through a point twice
    ``required`` from it, away from the line's closest point, above, below or to either side."""
    start = np.asarray(scenario.starts[i], float)
    straight = _timed_join(scenario, world, i, np.stack([start, goal]))
    if straight is None:
        way = global_path(scenario, world, inflate=0.0, seed=scenario.seed + i, ends=(start, goal),
                          name=scenario.names[i])  # fmt: skip
        straight = _timed_join(scenario, world, i, way)
    yield straight
    lo, hi = np.asarray(scenario.world.lo, float), np.asarray(scenario.world.hi, float)
    line = goal - start
    for c in np.asarray(statics, float).reshape(-1, 3):
        f = float(np.clip((c - start) @ line / max(float(line @ line), 1e-12), 0.0, 1.0))
        closest = start + f * line
        if float(np.linalg.norm(closest - c)) >= required:
            continue
        for n in _directions(closest - c, line):
            via = np.clip(c + 2.0 * required * n, lo, hi)
            join = _timed_join(scenario, world, i, np.stack([start, via, goal]))
            if join is not None:
                yield join


def _directions(away: np.ndarray, line: np.ndarray) -> list[np.ndarray]:
    """Unit directions to try a detour in: away from the line's closest point, up, down, and
    the two horizontal normals of the line."""
    side = np.cross(line, [0.0, 0.0, 1.0])
    out = [away, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0]), side, -side]
    return [d / np.linalg.norm(d) for d in out if np.linalg.norm(d) > 1e-9]


def _delayed(join: np.ndarray, delay: int, n: int) -> np.ndarray:
    """(n, 3): the join started ``delay`` samples late, parked at its end after it."""
    out = np.repeat(join[-1:], n, 0)
    out[: min(n, delay)] = join[0]
    body = join[: max(0, n - delay)]
    out[delay : delay + len(body)] = body
    return out


def pair_ok(d: np.ndarray, separation: float, required: float) -> bool:
    """A pair's distances over time d (N,) keep the separation the way the scorer counts it
    (from the first sample they are ``separation`` apart, never closer), and ``required`` from
    the first sample they are that far apart."""
    for r in (separation, required):
        apart = np.flatnonzero(d >= r)
        if apart.size and float(d[apart[0] :].min()) < r:
            return False
    return True


def schedule(scenario, world, lead: np.ndarray, hold: np.ndarray, params: StructureParams):
    """Each wingman's join ((n, 3) positions) and start delay (samples): the longest straight
    join first, each taking the first of its ``join_candidates`` and the least multiple of
    ``delay_step`` that keep the separation from the leader (holding at ``lead``) and from the
    wingmen scheduled before it. Raises ``PlanningError`` where none does."""
    dt = scenario.planner.dt
    sep = scenario.limits.separation
    required = sep * (1.0 + params.separation_margin)
    statics = np.vstack([lead[None], hold])
    options = [join_candidates(scenario, world, w + 1, g, np.delete(statics, w + 1, 0), required)
               for w, g in enumerate(hold)]  # fmt: skip
    first = [next(o) for o in options]
    most = math.ceil(params.delay_max / dt)
    n = max((len(j) for j in first), default=1) * 3 + most + 1
    placed = [np.repeat(np.asarray(lead, float)[None], n, 0)]
    joins, delays = list(first), [0] * len(first)
    for w in sorted(range(len(first)), key=lambda k: -len(first[k])):
        for join in itertools.chain([first[w]], options[w]):
            d = _first_delay(join, placed, n, most, max(1, round(params.delay_step / dt)), sep,
                             required)  # fmt: skip
            if d is not None:
                joins[w], delays[w] = join, d
                placed.append(_delayed(join, d, n))
                break
        else:
            raise PlanningError(
                f"{scenario.names[w + 1]}: no join to its slot within {params.delay_max:g} s keeps "
                f"{required:g} m from the others"
            )
    return joins, delays


def _first_delay(join, placed, n, most, step, sep, required) -> int | None:
    for d in range(0, most + 1, step):
        mine = _delayed(join, d, n)
        if all(pair_ok(np.linalg.norm(mine - o, axis=1), sep, required) for o in placed):
            return d
    return None
