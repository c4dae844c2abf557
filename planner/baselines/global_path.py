"""The virtual structure's global path: OMPL's RRT* (Karaman and Frazzoli 2011) from the leader's
start to the mission target, its corners rounded, and the structure origin's timed reference.

``global_path`` plans the polyline: RRT* in a ``RealVectorStateSpace(3)`` bounded by the world
box, a state valid where it lies at least ``[terrain] clearance + inflate`` above the surface and
at least ``inflate`` outside every zone (``free_gap``), path length the objective, then OMPL's
path simplification. Segments are checked by a vectorised motion validator that samples them
every ``CHECK_STEP`` m and asks each sample to clear the inflated obstacles by the most the gap
can fall between two samples (the gap's Lipschitz constant times half the step), so a segment it
accepts is clear everywhere; the final path is checked again, densely and independently of OMPL
(``path_clear``). RRT* runs a fixed count of iterations (never wall time) from
``ompl.util.RNG.setSeed``: the same seed gives the same path.

``reference`` gives the timed trajectory of the structure's origin (the leader) along that path,
inflated by the formation's cross radius so that the whole structure clears the obstacles
(halved while no path exists, down to 0): corners rounded by ``round_corners``, then timed by
``planner.baselines.vs_timing`` so that every slot of the rigid structure keeps ``[limits]``.
It is also the virtual leader of the ``consensus_cbf`` baseline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from contract.slots import cross_radius, slot_offsets
from planner.api import PlanningError
from planner.guide import string_pull
from planner.guide_grid import constraint_gap

CHECK_STEP = 2.0  # m, spacing of the motion validator's samples along a segment
DENSE_STEP = 0.25  # m, spacing of the final, independent check of the path
ROUND_TRIES = 12  # a corner's blend is halved at most this often to stay clear (1/4096)
HALVINGS = 4  # the inflation is halved this often (then 0) while no path exists
ALIGN_MAX = 30.0  # deg, a first segment turning less from the start-target line is aligned


@dataclass(frozen=True)
class PathParams:
    """RRT*'s settings (Karaman and Frazzoli 2011; OMPL's ``RRTstar``)."""

    iterations: int = 3000  # -, RRT* iterations (the termination condition counts them)
    range_share: float = 0.1  # -, RRT*'s largest step as a share of the box's diagonal
    goal_bias: float = 0.05  # -, the share of samples drawn at the target (OMPL's default)
    rewire_factor: float = 1.1  # -, RRT*'s rewiring radius factor (OMPL's default)
    # m, the corners' rounding may cut this share of the inflation (at least ROUND_FLOOR) into
    # the polyline's clearance: RRT* plans with inflate + that allowance, the rounded curve is
    # checked at inflate
    round_share: float = 0.25
    round_floor: float = 2.0  # m


@dataclass(frozen=True)
class GlobalPath:
    """The leader's path as planned and as flown."""

    waypoints: np.ndarray  # (K, 3) m, RRT*'s simplified polyline
    curve: np.ndarray  # (M, 3) m, the rounded path sampled about every DENSE_STEP m
    inflate: float  # m, the inflation it clears (the cross radius, or less where none fits)
    full_inflate: float  # m, the cross radius asked for


def free_gap(world, points: np.ndarray, inflate: float) -> np.ndarray:
    """(P,) m: how far points (P, 3) clear the inflated obstacles; negative inside. The least
    of the height above terrain + clearance and the zones' signed distances, minus inflate."""
    pts = np.asarray(points, float).reshape(-1, 3)
    return constraint_gap(world, pts, world.clearance) - inflate


def gap_lipschitz(world) -> float:
    """-, a bound of the gap's slope: the zones' distances have slope 1, the height above the
    bilinear surface sqrt(1 + |grad h|^2), |grad h| at most the grid's steepest cell edges."""
    surf = world.surface
    z = np.asarray(surf.z, float)
    dx, dy = surf.spacing
    sx = np.abs(np.diff(z, axis=1)).max(initial=0.0) / dx
    sy = np.abs(np.diff(z, axis=0)).max(initial=0.0) / dy
    return float(math.sqrt(1.0 + sx * sx + sy * sy))


def path_clear(world, path: np.ndarray, inflate: float, step: float = DENSE_STEP) -> np.ndarray:
    """(K - 1,) bool: each segment of the polyline (K, 3) keeps gap >= 0 at samples ``step``
    m apart (both ends included)."""
    path = np.asarray(path, float)
    seg = np.diff(path, axis=0)
    n = np.maximum(1, np.ceil(np.linalg.norm(seg, axis=1) / step).astype(int))
    idx = np.repeat(np.arange(len(seg)), n + 1)
    f = np.concatenate([np.linspace(0.0, 1.0, k + 1) for k in n])
    pts = path[idx] + f[:, None] * seg[idx]
    bad = free_gap(world, pts, inflate) < -1e-9
    return ~np.bincount(idx, weights=bad, minlength=len(seg)).astype(bool)


def _ompl():
    try:
        import ompl.base as ob
        import ompl.geometric as og
        import ompl.util as ou
    except ImportError as err:  # pragma: no cover - the wheels are Linux-only
        raise PlanningError(f"virtual_structure needs OMPL (pip install ompl): {err}") from None
    return ob, og, ou


def _validator_class(ob):
    class SegmentValidator(ob.MotionValidator):
        """A segment is valid where its samples CHECK_STEP m apart clear by slack."""

        def __init__(self, si, world, inflate: float, slack: float):
            super().__init__(si)
            self.world, self.inflate, self.slack = world, inflate, slack

        def checkMotion(self, s1, s2) -> bool:  # OMPL's name
            a = np.array([s1[0], s1[1], s1[2]])
            b = np.array([s2[0], s2[1], s2[2]])
            n = max(1, math.ceil(float(np.linalg.norm(b - a)) / CHECK_STEP))
            pts = a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)
            return bool(free_gap(self.world, pts, self.inflate).min() >= self.slack)

    return SegmentValidator


def _rrt_star(scenario, world, inflate: float, seed: int, params: PathParams, ends):
    """RRT*'s raw and simplified polylines ((K, 3), (J, 3)) between the ends (start, goal),
    or None where it found none."""
    ob, og, ou = _ompl()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)  # OMPL refuses 0
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    lo, hi = scenario.world.lo, scenario.world.hi
    for i in range(3):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    slack = 0.5 * CHECK_STEP * gap_lipschitz(world)

    def valid(state) -> bool:
        p = np.array([state[0], state[1], state[2]])
        return bool(free_gap(world, p, inflate)[0] >= 0.0)

    si.setStateValidityChecker(valid)
    si.setMotionValidator(_validator_class(ob)(si, world, inflate, slack))
    si.setup()
    ss = og.SimpleSetup(si)
    start, goal = space.allocState(), space.allocState()
    for i in range(3):
        start[i], goal[i] = float(ends[0][i]), float(ends[1][i])
    ss.setStartAndGoalStates(start, goal)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = og.RRTstar(si)
    planner.setRange(params.range_share * float(np.linalg.norm(np.subtract(hi, lo))))
    planner.setGoalBias(params.goal_bias)
    planner.setRewireFactor(params.rewire_factor)
    ss.setPlanner(planner)
    count = [0]

    def done() -> bool:
        count[0] += 1
        return count[0] > params.iterations

    ss.solve(ob.PlannerTerminationCondition(done))
    if not ss.haveExactSolutionPath():
        return None
    raw = _states(ss.getSolutionPath())
    ss.simplifySolution()  # simplifyMax: a fixed count of shortcuts, no time limit
    return raw, _states(ss.getSolutionPath())


def _states(path) -> np.ndarray:
    return np.array([[s[0], s[1], s[2]] for s in path.getStates()], float)


def _no_path(name: str, ends, inflate: float, iterations: int) -> PlanningError:
    a, b = (", ".join(f"{x:.1f}" for x in end) for end in ends)
    return PlanningError(
        f"{name}: no collision-free path from ({a}) to ({b}) at inflation {inflate:g} m after "
        f"{iterations} RRT* iterations"
    )


def global_path(
    scenario,
    world,
    *,
    inflate: float,
    seed: int,
    iterations: int = PathParams.iterations,
    simplify: bool = True,
    ends=None,
    name: str | None = None,
) -> np.ndarray:
    """(K, 3) m, RRT*'s waypoints from the leader's start to the target, clear of the obstacles
    inflated by ``inflate`` m (module doc); ``simplify`` False: RRT*'s own path, unsimplified;
    ``ends`` (start, goal) and ``name``: another UAV's way. Raises ``PlanningError`` (one line)
    where no valid path is found."""
    params = PathParams(iterations=int(iterations))
    ends = (scenario.starts[0], scenario.target.position) if ends is None else ends
    ends = tuple(np.asarray(e, float) for e in ends)
    name = scenario.names[0] if name is None else name
    for end in ends:
        if free_gap(world, end, inflate)[0] < 0.0:
            raise _no_path(name, ends, inflate, 0)
    found = _rrt_star(scenario, world, inflate, seed, params, ends)
    if found is None:
        raise _no_path(name, ends, inflate, params.iterations)
    path = found[1] if simplify else found[0]
    if not path_clear(world, path, inflate).all():
        raise PlanningError(
            f"{name}: RRT*'s path cuts an obstacle inflated by {inflate:g} m "
            f"(checked every {DENSE_STEP:g} m)"
        )
    return path


def path_length(path: np.ndarray) -> float:
    """m, the length of a polyline (K, 3)."""
    return float(np.linalg.norm(np.diff(np.asarray(path, float), axis=0), axis=1).sum())


def blend(corner: np.ndarray, u_in: np.ndarray, u_out: np.ndarray, d: float, n: int) -> np.ndarray:
    """(n, 3) samples of the cubic Bezier (corner - d u_in, corner, corner, corner + d u_out):
    tangent to both segments, with zero curvature where it meets them (a G2 corner)."""
    w = np.linspace(0.0, 1.0, n)[:, None]
    b0, b3 = corner - d * u_in, corner + d * u_out
    return (1 - w) ** 3 * b0 + 3 * w * (1 - w) * corner + w**3 * b3


def round_corners(world, path: np.ndarray, inflate: float) -> np.ndarray:
    """The polyline (K, 3) with each interior corner replaced by a ``blend`` reaching half way
    along both of its segments, halved until it keeps gap >= 0 at ``inflate``. Returns the
    curve sampled about every DENSE_STEP m, its ends the path's."""
    path = np.asarray(path, float)
    seg = np.diff(path, axis=0)
    length = np.linalg.norm(seg, axis=1)
    unit = seg / length[:, None]
    pieces, prev = [], path[0]
    for k in range(1, len(path) - 1):
        d = 0.5 * min(length[k - 1], length[k])
        for _ in range(ROUND_TRIES):
            n = max(3, math.ceil(2.0 * d / DENSE_STEP) + 1)
            cand = blend(path[k], unit[k - 1], unit[k], d, n)
            if free_gap(world, cand, inflate).min() >= 0.0:
                break
            d *= 0.5
        else:
            cand = path[k][None]
        pieces += [_line(prev, cand[0]), cand[1:]]
        prev = cand[-1]
    pieces.append(_line(prev, path[-1]))
    curve = np.vstack([path[:1], *pieces])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(curve, axis=0), axis=1) > 1e-9])
    return curve[keep]


def _line(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    n = max(1, math.ceil(float(np.linalg.norm(b - a)) / DENSE_STEP))
    return a + np.linspace(0.0, 1.0, n + 1)[1:, None] * (b - a)


def structure_path(scenario, world, *, seed: int | None = None) -> GlobalPath:
    """The leader's path for the rigid structure: RRT* at the cross radius (plus the rounding
    allowance, then without it), halved HALVINGS times and then 0 while none exists, its
    corners rounded and the curve checked clear at the inflation it was planned for. Where the
    full inflation fails, the bare problem (no inflation) is tried first: no path there, none
    anywhere (``PlanningError`` at once)."""
    seed = scenario.seed if seed is None else seed
    params = PathParams()
    full = cross_radius(slot_offsets(scenario.formation, len(scenario.uav) - 1))
    found = _inflated(scenario, world, full, seed, params)
    if found is not None or full == 0.0:
        return _or_raise(scenario, found, full)
    bare = _inflated(scenario, world, 0.0, seed, params)
    if bare is None:
        return _or_raise(scenario, None, full)
    for k in range(1, HALVINGS + 1):
        found = _inflated(scenario, world, full * 0.5**k, seed, params)
        if found is not None:
            return GlobalPath(found[0], found[1], full * 0.5**k, full)
    return GlobalPath(bare[0], bare[1], 0.0, full)


def _or_raise(scenario, found, full: float) -> GlobalPath:
    if found is None:
        ends = (scenario.starts[0], scenario.target.position)
        raise _no_path(scenario.names[0], ends, 0.0, PathParams().iterations)
    return GlobalPath(found[0], found[1], full, full)


def _inflated(scenario, world, inflate: float, seed: int, params: PathParams):
    """(waypoints, rounded curve) clear at ``inflate``, or None: RRT* at inflate plus the
    rounding allowance, then at inflate itself."""
    allowance = max(params.round_floor, params.round_share * inflate)
    for extra in (allowance, 0.0):
        try:
            path = global_path(scenario, world, inflate=inflate + extra, seed=seed)
        except PlanningError:
            continue
        for way in (_pulled(world, path, inflate + 0.5 * extra), path):
            way = aligned_start(world, way, inflate + 0.5 * extra)
            curve = round_corners(world, way, inflate)
            if path_clear(world, curve, inflate).all():
                return way, curve
    return None


def aligned_start(world, path: np.ndarray, margin: float) -> np.ndarray:
    """The path begun along the straight direction from its start to its goal, where its first
    segment turns less than ALIGN_MAX from it: a vertex half way along the first segment's
    length in that direction, kept where the new segments clear ``margin``. The scorer's frame
    points that way until the leader first moves (``scoring.rigid``), so the structure holds,
    sets off and turns in the very frame it is judged in."""
    path = np.asarray(path, float)
    if len(path) < 3:
        return path
    u = (path[-1] - path[0]) / np.linalg.norm(path[-1] - path[0])
    seg = path[1] - path[0]
    length = float(np.linalg.norm(seg))
    turn = math.degrees(math.acos(float(np.clip(seg @ u / length, -1.0, 1.0))))
    if not 0.0 < turn < ALIGN_MAX:
        return path
    cand = np.vstack([path[:1], path[0] + 0.5 * length * u, path[1:]])
    return cand if path_clear(world, cand[:3], margin, CHECK_STEP).all() else path


def _pulled(world, path: np.ndarray, margin: float) -> np.ndarray:
    """The path with the vertices it can do without at ``margin`` (line-of-sight string
    pulling, ``planner.guide.string_pull``): OMPL's shortcuts keep the full inflation plus the
    allowance, so an arc round a slope is left as a run of short segments whose blends would be
    tight; half the allowance is spent here, half left to the rounding."""
    return string_pull(world, world.clearance, path, margin, CHECK_STEP)


def reference(scenario, world, *, seed: int | None = None):
    """The structure origin's (the leader's) timed trajectory along ``structure_path``: t (N,)
    s uniform at ``[planner] dt`` from 0, p, v, a (N, 3) m, m/s, m/s^2, at rest at both ends,
    every slot of the rigid structure within ``[limits]`` (``vs_timing``)."""
    from .vs_timing import time_structure

    timed = time_structure(scenario, structure_path(scenario, world, seed=seed).curve)
    return timed.t, timed.p, timed.v, timed.a
