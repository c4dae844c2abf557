"""The consensus_cbf baseline (planner.baselines.consensus_cbf, planner.baselines.cbf) against
the properties of its papers: Wang, Ames and Egerstedt 2017's swaps stay apart only with the
filter, the consensus of Ren and Beard 2008 forms the contract's slots in the time its gains
predict, the barriers' derivatives are their own, the program is the projection it should be."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from contract.scenario import parse_scenario
from contract.slots import slot_offsets
from planner import plugins
from planner.baselines import cbf
from planner.baselines import consensus_cbf as cc
from scoring.rigid import frame_directions as scorer_directions
from scoring.rigid import frame_rotations as scorer_rotations
from terrain.scenario_world import build_scenario_world

Z = 100.0  # m, the flight level of the flat-ground cases


def scenario(starts, target, *, slots=None, zones=(), terrain=None, **tables):
    """A scenario in memory: flat ground at 0 (clearance 10 m) unless ``terrain`` is given."""
    n_w = len(starts) - 1
    formation = {"shape": "custom", "slots": slots or [[0.0, 200.0 * (i + 1), 0.0]
                                                        for i in range(n_w)]}  # fmt: skip
    data = {
        "name": "cbf",
        "world": {"x": [-600.0, 600.0], "y": [-600.0, 600.0], "z": [0.0, 400.0]},
        "terrain": terrain or {"kind": "flat", "clearance": 10.0},
        "zones": list(zones),
        "formation": formation if n_w else {},
        "uav": [{"name": f"u{i}", "start": [float(x) for x in p]} for i, p in enumerate(starts)],
        "target": {"position": [float(x) for x in target]},
        **tables,
    }
    return parse_scenario(data, base_dir=".", source="<memory>")


def min_jerk(a, b, duration: float, dt: float, n: int | None = None):
    """p, v, a (N, 3) of the rest-to-rest minimum-jerk line from a to b over ``duration`` s."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = dt * np.arange(n if n is not None else round(duration / dt) + 1)
    x = np.clip(t / duration, 0.0, 1.0)[:, None]
    s, ds = 10 * x**3 - 15 * x**4 + 6 * x**5, (30 * x**2 - 60 * x**3 + 30 * x**4) / duration
    dds = (60 * x - 180 * x**2 + 120 * x**3) / duration**2
    return t, a + s * (b - a), ds * (b - a), dds * (b - a)


def own_lines(sc, goals, duration: float, *, filtered: bool = True):
    """Each UAV pinned alone (M = I) to its own minimum-jerk line to its goal: the nominal sends
    it straight there, as in Wang et al.'s swaps; the run of the filter (or not) on it."""
    s = cc.Setup.of(sc, cc.ConsensusParams(filtered=filtered))
    s = dataclasses.replace(s, m=np.eye(len(goals)))
    lines = [min_jerk(a, b, duration, s.dt)[1:] for a, b in zip(sc.starts, goals, strict=True)]
    xi, xi_v, xi_a = (np.stack([line[k] for line in lines]) for k in range(3))
    n = xi.shape[1]
    motion = cc.Motion(xi, xi_v, xi_a, np.broadcast_to(np.eye(3), (n, 3, 3)), xi[0])
    return s, cc.simulate(sc, build_scenario_world(sc), s, motion, feedback=False)


def dense(run, dt: float, sub: int = 10) -> np.ndarray:
    """(U, K sub, 3): the exact piecewise-quadratic positions between the samples."""
    tau = dt * np.arange(sub) / sub
    p, v, a = (x[:, :-1, None] for x in (run.p, run.v, run.a))
    t = tau[None, None, :, None]
    return (p + v * t + 0.5 * a * t * t).reshape(len(run.p), -1, 3)


def least_gap(p: np.ndarray) -> float:
    d = np.linalg.norm(p[:, None] - p[None], axis=-1)
    return float(d[~np.eye(len(p), dtype=bool)].min())


SQUARE = [(-100.0, -100.0, Z), (100.0, -100.0, Z), (100.0, 100.0, Z), (-100.0, 100.0, Z)]
SWAPS = {
    2: ([(-100.0, 0.0, Z), (100.0, 0.0, Z)], [(100.0, 0.0, Z), (-100.0, 0.0, Z)]),
    4: (SQUARE, [SQUARE[2], SQUARE[3], SQUARE[0], SQUARE[1]]),  # the diagonals, through the centre
}


@pytest.mark.parametrize("n_uav", sorted(SWAPS))
def test_swap_stays_apart_only_with_the_filter_and_everyone_arrives(n_uav):
    starts, goals = SWAPS[n_uav]
    sc = scenario(starts, goals[0])
    sep, dt = sc.limits.separation, sc.planner.dt
    s, bare = own_lines(sc, goals, 40.0, filtered=False)
    assert least_gap(dense(bare, dt)) < 0.01 * sep  # the nominal alone: they collide
    s, run = own_lines(sc, goals, 40.0)
    gap = least_gap(dense(run, dt))
    assert gap >= sep * (1 - 1e-6)
    slip = sc.limits.a_horizontal * dt**2
    assert gap >= s.d_pair - 2 * slip  # the filter's own distance, to its sampled-data slip
    assert run.fallbacks == 0
    arrive = np.linalg.norm(run.p[:, -1] - np.array(goals), axis=-1)
    assert np.all(arrive < 1.0), arrive
    assert run.p.shape[1] * dt < 120.0  # no deadlock: everyone through within three minutes
    lim = sc.limits  # the limits hold (the polytopes lie inside them)
    assert np.linalg.norm(run.v[..., :2], axis=-1).max() <= lim.v_horizontal * (1 + 1e-6)
    assert np.linalg.norm(run.a[..., :2], axis=-1).max() <= lim.a_horizontal * (1 + 1e-6)
    assert np.abs(run.v[..., 2]).max() <= lim.v_vertical * (1 + 1e-6)


def settle_time(poles: tuple[float, float]) -> float:
    """s, when the error of a mode with (real, negative) poles, released from rest, falls to 1 %."""
    s1, s2 = poles
    if math.isclose(s1, s2):
        f = lambda t: (1 - s1 * t) * math.exp(s1 * t) - 0.01  # noqa: E731
    else:
        f = lambda t: (s2 * math.exp(s1 * t) - s1 * math.exp(s2 * t)) / (s2 - s1) - 0.01  # noqa: E731
    return brentq(f, 1e-6, 1e4)


def predicted_settle(params: cc.ConsensusParams, n_uav: int) -> float:
    """s, the slowest mode's 1 % time for e'' = -M (k_p e + k_v e'), M's eigenvalues 1 and 2."""
    k_p, k_v = params.omega**2, 2 * params.omega
    times = []
    assert np.allclose(sorted(np.linalg.eigvals(cc.consensus_matrix(n_uav)).real),
                       [1.0] * 2 + [2.0] * (n_uav - 2))  # fmt: skip
    for lam in (1.0, 2.0):
        disc = (k_v * lam) ** 2 - 4 * k_p * lam
        assert disc >= -1e-12  # critically damped or overdamped
        root = math.sqrt(max(disc, 0.0))
        times.append(settle_time(((-k_v * lam - root) / 2, (-k_v * lam + root) / 2)))
    return max(times)


def test_consensus_forms_the_contracts_slots_from_scattered_starts_in_the_predicted_time():
    params = cc.ConsensusParams()
    lead, target = np.array([0.0, 0.0, 150.0]), (400.0, 400.0, 150.0)  # the frame at 45 deg
    spec = {"shape": "herringbone", "spacing": 150.0, "angle_deg": 100.0}
    sc0 = scenario([lead] * 4, target, formation=spec)
    rot = cc.frame_rotations(np.array([[1.0, 1.0, 0.0]]) / math.sqrt(2))[0]
    slots = lead + slot_offsets(sc0.formation, 3) @ rot.T
    scatter = np.array([[18.0, -10.0, 5.0], [-15.0, -12.0, -8.0], [10.0, 15.0, 12.0]])  # m
    t_pred = predicted_settle(params, 4)
    planner = {"t_max": math.ceil(1.5 * t_pred)}
    sc = scenario([lead, *(slots + scatter)], target, formation=spec, planner=planner)
    world = build_scenario_world(sc)
    t, p, v, a = min_jerk(lead, lead, 1.0, sc.planner.dt, n=10)  # the virtual leader hovers
    plan = cc.plan_on(sc, world, cc.Reference(t, p, v, a), params)
    err = np.linalg.norm(plan.p[1:] - plan.p[0][None] - (slots - lead)[:, None], axis=-1)
    size = np.linalg.norm(err, axis=0)  # the team's formation error, all wingmen
    e0 = plan.p[:, 0] - np.vstack([lead, slots])  # the initial errors, the leader's 0
    s = cc.Setup.of(sc, params)
    lag = np.max(np.abs(s.k_p * (s.m @ e0))) / sc.planner.jerk_max  # s, the jerk bound's ramp
    k = round((t_pred + lag) / sc.planner.dt)
    assert size[k] <= 0.01 * size[0], (size[k] / size[0], t_pred, lag)
    assert size[round(0.6 * t_pred / sc.planner.dt)] > 0.01 * size[0]  # nor faster than that
    np.testing.assert_allclose(plan.target[1:, -1], slots, atol=0.01 * size[0])
    assert not plan.influence.any()  # far apart: the filter left the consensus alone


def test_the_slot_frame_is_the_scorers():
    d = np.random.default_rng(3).normal(size=(50, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    np.testing.assert_allclose(cc.frame_rotations(d), scorer_rotations(d), atol=1e-12)


def _h_pair(p, v, d_safe, a):
    dp, dv = p[0] - p[1], v[0] - v[1]
    dist = np.linalg.norm(dp)
    return cbf.braking_barrier(dist - d_safe, dp @ dv / dist, 2 * a)[0]


def _flow(p, v, u, eps):
    return p + v * eps + 0.5 * u * eps**2, v + u * eps


def test_braking_barrier_slope_is_its_derivative():
    d, d_dot, a = np.array([0.3, 4.0, 50.0, -2.0]), np.array([-1.0, 0.5, -7.0, 1.0]), 3.0
    eps = 1e-6
    slope = cbf.braking_barrier(d, d_dot, a)[1]
    h_plus, h_minus = (cbf.braking_barrier(d + s * eps, d_dot, a)[0] for s in (1, -1))
    np.testing.assert_allclose(slope, (h_plus - h_minus) / (2 * eps), rtol=1e-6)


def test_pair_rows_are_the_time_derivative_of_the_pair_barrier():
    rng = np.random.default_rng(0)
    a, gamma, d_safe, eps = 2.0, 1e-3, 20.0, 1e-5
    for _ in range(20):
        p = rng.uniform(-40, 40, (2, 3)) + [[0, 0, 0], [60, 0, 0]]
        v, u = rng.normal(0, 3, (2, 3)), rng.normal(0, 2, (2, 3))
        rows = cbf.pair_rows(p, v, d_safe, a, gamma)
        h = _h_pair(p, v, d_safe, a)
        predicted = sum(-rows.c[i, 0] @ u[i] + rows.b[i, 0] for i in range(2)) - gamma * h**3
        h_fd = [_h_pair(*_flow(p, v, u, s * eps), d_safe, a) for s in (1, -1)]
        assert predicted == pytest.approx((h_fd[0] - h_fd[1]) / (2 * eps), rel=1e-5, abs=1e-6)


PEAK = {"kind": "peaks", "resolution": 20.0, "clearance": 20.0,
        "peaks": [{"x": 0.0, "y": 0.0, "height": 150.0, "sigma": 150.0}]}  # fmt: skip
DOME = {"kind": "radar", "center": [-300.0, 300.0], "radius": 120.0}


def _h_terrain(world, p, v, floor, a):
    g = np.r_[-world.surface.gradient(p[:2]), 1.0]
    return cbf.braking_barrier(world.height_above_surface(p) - floor, g @ v, a)[0]


def _h_zone(world, p, v, margin, a):
    _, dist, normal = world.zones[0].nearest(p)
    return cbf.braking_barrier(dist - margin, normal @ v, a)[0]


def test_terrain_and_zone_rows_are_the_derivative_of_their_barriers():
    sc = scenario([(-500.0, -500.0, 200.0)], (500.0, 500.0, 200.0), terrain=PEAK, zones=[DOME])
    world, rng = build_scenario_world(sc), np.random.default_rng(1)
    a, gamma, dt, eps, floor = 3.0, 1e-3, 0.1, 1e-5, 30.0
    for _ in range(20):  # terrain: inside one cell over the step, the curvature term is exact
        p = np.r_[rng.uniform(-200, 200, 2), rng.uniform(200, 260)]
        p[:2] = 20.0 * np.floor(p[:2] / 20.0) + 10.0  # a cell's centre
        v, u = np.r_[rng.normal(0, 4, 2), rng.normal(0, 1)], rng.normal(0, 2, 3)
        rows = cbf.terrain_rows(world, p[None], v[None], floor, dt, a, gamma)
        h = _h_terrain(world, p, v, floor, a)
        predicted = -rows.c[0, 0] @ u + rows.b[0, 0] - gamma * h**3
        fd = [_h_terrain(world, *_flow(p, v, u, s * eps), floor, a) for s in (1, -1)]
        assert predicted == pytest.approx((fd[0] - fd[1]) / (2 * eps), rel=1e-5, abs=1e-6)
    centre = np.array([-300.0, 300.0, world.zones[0].center[2]])
    for _ in range(20):  # zone: exact moving radially; conservative (kappa = 0) otherwise
        out = rng.normal(size=3) * [1, 1, 0] + [0, 0, 1.5]
        out /= np.linalg.norm(out)
        p, u = centre + rng.uniform(130, 250) * out, rng.normal(0, 2, 3)
        for v, exact in ((rng.normal(0, 4) * out, True), (rng.normal(0, 4, 3), False)):
            rows = cbf.zone_rows(world, p[None], v[None], 5.0, a, gamma)
            h = _h_zone(world, p, v, 5.0, a)
            predicted = -rows.c[0, 0] @ u + rows.b[0, 0] - gamma * h**3
            fd = [_h_zone(world, *_flow(p, v, u, s * eps), 5.0, a) for s in (1, -1)]
            actual = (fd[0] - fd[1]) / (2 * eps)
            if exact:
                assert predicted == pytest.approx(actual, rel=1e-5, abs=1e-6)
            else:
                assert actual >= predicted - 1e-6


@pytest.mark.parametrize("obstacle", ["zone", "hill"])
def test_barriers_keep_the_leader_out_of_a_zone_and_above_a_hill(obstacle):
    start, goal = ((-550.0, 300.0, 60.0), (-50.0, 300.0, 60.0)) if obstacle == "zone" else (
        (-500.0, 0.0, 100.0), (500.0, 0.0, 100.0))  # fmt: skip
    sc = scenario([start], goal, terrain=PEAK, zones=[DOME])
    world = build_scenario_world(sc)
    ref = cc.Reference(*min_jerk(start, goal, 120.0, sc.planner.dt))
    s = cc.Setup.of(sc, cc.ConsensusParams())
    assert np.min(world.zone_signed_distance(ref.p)) < 0 or np.min(
        world.height_above_surface(ref.p)) < sc.terrain.clearance  # fmt: skip  # the line hits it
    plan = cc.plan_on(sc, world, ref)
    slip = sc.limits.a_horizontal * sc.planner.dt**2
    p, v = plan.p[0], plan.v[0]
    h_t = [_h_terrain(world, p[k], v[k], s.floor, s.a_brake) for k in range(len(p))]
    h_z = [_h_zone(world, p[k], v[k], s.zone_margin, s.a_brake) for k in range(len(p))]
    assert min(h_t) >= -1e-3 and min(h_z) >= -1e-3, (min(h_t), min(h_z))
    assert np.min(world.height_above_surface(p)) >= s.floor - slip
    assert np.min(world.zone_signed_distance(p)) >= s.zone_margin - slip
    assert plan.provenance["qp_fallbacks"] == 0
    assert plan.influence[0].any()  # the filter did the work


def test_the_program_is_the_projection_onto_its_one_active_half_space():
    qp = cbf.SafetyQP(4, 10.0)
    c = np.array([[1.0, 2.0, -2.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    b = np.array([1.0, 50.0, 50.0, 50.0])  # only the first row can bind
    for u_nom in ([3.0, 1.0, -1.0], [0.5, -2.0, 4.0]):
        u_nom = np.array(u_nom)
        excess = c[0] @ u_nom - b[0]
        expect = u_nom - max(excess, 0.0) / (c[0] @ c[0]) * c[0]
        np.testing.assert_allclose(qp.solve(u_nom, c, b), expect, atol=1e-7)
    c[0] = -c[1]  # u_x <= -1 and u_x >= 1: no solution
    assert qp.solve(np.zeros(3), c, np.array([-1.0, -1.0, 1.0, 1.0])) is None


def _small_case():
    starts = [(-300.0, 0.0, 120.0), (-330.0, -60.0, 120.0), (-340.0, 70.0, 130.0)]
    spec = {"shape": "herringbone", "spacing": 60.0, "angle_deg": 120.0}
    sc = scenario(starts, (300.0, 50.0, 140.0), terrain=PEAK, zones=[DOME], formation=spec)
    ref = cc.Reference(*min_jerk(starts[0], (300.0, 50.0, 140.0), 150.0, sc.planner.dt))
    return sc, build_scenario_world(sc), ref


def test_plans_are_deterministic():
    sc, world, ref = _small_case()
    one, two = (cc.plan_on(sc, world, ref) for _ in range(2))
    for key in ("t", "p", "v", "a", "target", "influence", "formed_time"):
        assert np.array_equal(getattr(one, key), getattr(two, key), equal_nan=True), key
    assert one.reached


def test_loads_through_the_entry_point_and_its_plan_is_accepted():
    found = plugins.load_planner("consensus_cbf")
    assert found.target == "planner.baselines.consensus_cbf:plan" and found.function is cc.plan
    sc, world, _ = _small_case()
    plan = plugins.plan_with(found, sc, world)  # the real global path, RRT* seeded
    plugins.check_plan(plan, sc, "consensus_cbf")
    assert plan.reached and plan.provenance["planner"] == "consensus_cbf"
    again = cc.plan(sc, world)
    assert np.array_equal(plan.p, again.p) and np.array_equal(plan.a, again.a)


def test_the_deadlock_breaker_turns_head_on_pairs_right_and_leaves_a_formation_alone():
    p = np.array([[0.0, 0.0, 100.0], [30.0, 0.0, 100.0], [-20.0, 25.0, 100.0]])
    brake = np.tile([-3.0, 1.0, 0.2], (3, 1))  # the whole formation braking as one
    assert np.abs(cbf.sidestep(p, brake, 20.0, 1.0)).max() < 1e-12
    head_on = np.array([[2.0, 0.0, 0.0], [-2.0, 0.0, 0.0]])  # 0 -> +x at 1, 1 -> -x at 0
    side = cbf.sidestep(p[:2], head_on, 20.0, 1.0)
    assert side[0, 1] < 0 < side[1, 1] and np.allclose(side[:, [0, 2]], 0.0)  # each to its right
    np.testing.assert_allclose(side[0], -side[1])


def test_a_target_on_a_corner_of_the_box_keeps_the_leaders_heading_and_the_slots():
    corner = (600.0, 600.0, 150.0)  # the target on three walls of the box
    start, slot = np.array([100.0, 450.0, 140.0]), [-40.0, -40.0, 0.0]
    sc = scenario([start, start + [-40.0, 20.0, 0.0]], corner, slots=[slot])
    ref = cc.Reference(*min_jerk(start, corner, 100.0, sc.planner.dt))
    s = cc.Setup.of(sc, cc.ConsensusParams())
    lo, hi = s.lo + s.slip, s.hi - s.slip
    pulled = cc.pulled_in(ref, lo, hi)
    assert np.all(pulled.p[-1] <= hi + 1e-12) and np.all(pulled.p[-1] >= lo - 1e-12)
    heading = (np.array(corner) - start) / np.linalg.norm(np.array(corner) - start)
    moving = np.linalg.norm(pulled.v, axis=1) > 1e-6
    np.testing.assert_allclose(np.cross(pulled.v[moving], heading), 0.0, atol=1e-9)
    plan = cc.plan_on(sc, build_scenario_world(sc), ref)
    assert plan.reached and not plan.influence[0, -50:].any()  # no wall brakes the leader
    v_lead = np.gradient(plan.p[0], plan.t, axis=0)
    final = scorer_directions(v_lead, sc.starts[0], sc.target.position)[-1]
    assert np.degrees(np.arccos(min(1.0, final @ heading))) < 0.01
    wing = plan.p[1, -1] - plan.p[0, -1] - scorer_rotations(final[None])[0] @ slot
    assert np.linalg.norm(wing) < 0.1  # the wingman ends on the scorer's slot
