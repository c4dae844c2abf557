"""The paper's state-dependent gain (``planner.kernel_paper``): the potential force against the
field in closed form, its Jacobian against finite differences, the exact doubling of the first
gain against the plain Riccati recursion (``planner.gain_schedule.paper_lq_gain``), and the
horizon's length."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from contract.planning import PlannerParams
from harness.setup import load_scenario
from planner import kernel, kernel_paper
from planner.gain_schedule import paper_lq_gain
from planner.kernel_paper import SINGULAR_ERROR
from terrain.scenario_world import build_scenario_world
from tests.interpreted import interpreted
from tests.kernel_helpers import far_pairs

ROOT = Path(__file__).resolve().parents[1]
PRM = PlannerParams()
# 1/s^2: from the strongest attraction (2 k_att) through 0 (far from the target, the conic
# pull over kilometres) to the repulsion's stiffness at its peak (k_rep l_rep ~ 0.3) and beyond
G_RANGE = np.array([-2 * PRM.k_att, -1e-3, -6.4e-5, 0.0, 1e-4, 8e-3, 0.05, 0.3, 1.0, -3.0])


def first_gain(gs, n, dt, kz, alpha, beta):
    """(k_sub (G, 2), l_map (G, 2)) of the compiled kernel_paper.first_gain for each g."""
    out = np.array([kernel_paper.first_gain(float(g), n, dt, kz, alpha, beta) for g in gs])
    return out[:, :2], out[:, 2:]


@pytest.mark.parametrize("n", [3, 4, 7, 100, 1001])
def test_doubling_equals_the_plain_recursion(n):
    k_sub, l_map = first_gain(G_RANGE, n, PRM.dt, PRM.kz, PRM.alpha, PRM.beta)
    plain = np.array([paper_lq_gain(g, n, PRM.dt, PRM.kz, PRM.alpha, PRM.beta) for g in G_RANGE])
    # float rounding only: the two evaluate the same recursion in different orders
    np.testing.assert_allclose(k_sub + l_map, plain, rtol=1e-11, atol=1e-13)


def test_hard_terminal_condition_brings_the_model_to_rest_at_the_target():
    # Applying the recomputed first gain of the shrinking horizon (n, n-1, ..., 3) and then
    # the two forced steps lands exactly on X = 0: the meaning of P(n)^-1 = 0.
    from planner.riccati import paper_lq

    g, n = -2 * PRM.k_att, 40
    lq = paper_lq(PRM.dt, PRM.kz, g, PRM.alpha, PRM.beta)
    x = np.array([50.0, -2.0])
    for m in range(n, 2, -1):
        x = lq.phi @ x - lq.gamma[:, 0] * (
            paper_lq_gain(g, m, PRM.dt, PRM.kz, PRM.alpha, PRM.beta) @ x
        )
    forced = -np.linalg.solve(np.hstack([lq.phi @ lq.gamma, lq.gamma]), lq.phi @ lq.phi @ x)
    x = lq.phi @ (lq.phi @ x + lq.gamma[:, 0] * forced[0]) + lq.gamma[:, 0] * forced[1]
    assert np.abs(x).max() < 1e-9


def test_the_horizon_sets_the_position_gain_where_the_field_is_weak():
    """K(0) = [K_e, K_w] apart: doubling the 800 s horizon leaves the velocity gain K_w within
    0.2 % for every G, and K_e where the field is strong (the quadratic attraction, the
    repulsion), but where it is weak the terminal condition's pull K_e ~ 0.44 s^-1 / horizon
    halves. (A norm of K(0) is K_w's: it hid this.)"""
    n = round(PRM.paper_horizon / PRM.dt)
    k1 = np.sum(first_gain(G_RANGE, n, PRM.dt, PRM.kz, PRM.alpha, PRM.beta), axis=0)
    k2 = np.sum(first_gain(G_RANGE, 2 * n, PRM.dt, PRM.kz, PRM.alpha, PRM.beta), axis=0)
    w_change = np.abs(k2[:, 1] - k1[:, 1]) / np.abs(k1[:, 1])
    assert w_change.max() < 2e-3, w_change
    e_change = np.abs(k2[:, 0] - k1[:, 0]) / np.abs(k1[:, 0])
    weak = np.abs(G_RANGE) <= 1e-3  # the conic attraction far out and free flight
    strong = ~weak
    assert e_change[strong].max() < 1e-4, e_change  # 0.005 % at the quadratic attraction
    assert e_change[weak & (G_RANGE != -1e-3)].min() > 0.4  # 41-56 %
    assert e_change[G_RANGE == -1e-3][0] > 1.0  # 154 %: K_e changes sign
    # at G = 0, K_e x horizon is one constant: the gain is the horizon's, not the field's
    free = int(np.flatnonzero(G_RANGE == 0.0)[0])
    products = []
    for h in (400.0, 800.0, 1600.0, 3200.0):
        m = round(h / PRM.dt)
        k = np.sum(first_gain(G_RANGE[free : free + 1], m, PRM.dt, PRM.kz, PRM.alpha, PRM.beta), 0)
        products.append(k[0, 0] * h)
    np.testing.assert_allclose(products, 0.441, rtol=0.01)


def _magnitude(gap, k, l, d_safe):
    """|F| of the paper's exponential repulsion at a gap (Sec. 3.3; no cap), 0 beyond d_safe."""
    d = np.minimum(np.abs(gap), d_safe)
    return np.where(gap < d_safe, 2.0 * k * l * d * np.exp(-l * d * d), 0.0)


def _field(world, clearance, rec, p, target):
    """(U, 3) the potential force in closed form: the obstacles' repulsion from the world's
    own nearest points, the other UAVs' (on the wingmen), the saturated attraction."""
    hit = world.nearest(p)
    gaps = np.array(hit.distance, float)
    gaps[0] -= clearance
    rep = np.sum(_magnitude(gaps, rec.k_rep, rec.l_rep, rec.d_safe)[..., None] * hit.normal, 0)
    uav = np.zeros_like(p)
    for u in range(1, len(p)):
        for o in range(len(p)):
            if o != u:
                d = p[u] - p[o]
                dist = np.linalg.norm(d)
                mag = _magnitude(
                    dist - rec.separation, rec.k_rep_uav, rec.l_rep_uav, rec.d_safe_uav
                )
                uav[u] += mag * d / dist
    e = p - target
    r = np.linalg.norm(e, axis=1, keepdims=True)
    att = -2.0 * rec.k_att * e * np.minimum(1.0, rec.d_att / np.maximum(r, 1e-9))
    return rep + uav + att, gaps, hit.normal


@pytest.fixture(scope="module")
def trap():
    from planner.mission import Mission

    s = load_scenario(ROOT / "scenarios" / "trap.toml")
    world = build_scenario_world(s)
    rec = Mission.of(s, world).record(10, 0)
    return s, world, rec._replace(cap=False, frozen=False, ff=False)


def _potential(rec, p, target, gaps, normal):
    n = len(p)
    e, es, fb, vel, acc, qa, wa, an = (np.zeros((n, 3)) for _ in range(8))
    fresh = np.ones(gaps.shape, np.bool_)
    args = (rec, 0, True, p, np.zeros((n, 3)), np.zeros((3, n, 3)), target, gaps, fresh, normal,
            e, es, fb, np.zeros(n), vel, acc, qa, wa, an, far_pairs(n))  # fmt: skip
    kernel._forces(*args)
    return qa, args


def test_the_potential_force_is_the_field_itself(trap):
    s, world, rec = trap
    # the leader in the U, near its bottom wall and the floor band; a wingman 15 m from it
    p = np.array([[1180.0, 980.0, 70.0], [1170.0, 968.0, 75.0], [600.0, 1300.0, 300.0]])
    target = np.array([[2200.0, 1000.0, 300.0], [1130.0, 1030.0, 300.0], [620.0, 1290.0, 280.0]])
    field, gaps, normal = _field(world, s.terrain.clearance, rec, p, target)
    q, args = _potential(rec, p, target, gaps, normal)
    np.testing.assert_allclose(q, field, rtol=1e-12, atol=1e-12)
    rep = field + 2.0 * rec.k_att * (p - target) * np.minimum(
        1.0, rec.d_att / np.linalg.norm(p - target, axis=1, keepdims=True)
    )
    assert np.abs(rep).max() > 0.1  # the repulsions act here
    # the paper's whole step (G = q / e, the first gain, Eqs. 22-25) compiled and interpreted
    _, after = interpreted("planner.kernel", "_forces", *args)
    assert np.array_equal(after[16], q)
    np.testing.assert_allclose(after[18], args[18], rtol=1e-12, atol=1e-15)


def test_the_jacobian_is_the_fields_own(trap):
    s, world, rec = trap
    # flat terrain: the floor's repulsion is that of a plane, so the Jacobian is exact; a
    # wingman 15 m behind adds the other UAVs' repulsion, exact along the line between them
    p = np.array([[400.0, 400.0, 60.0], [385.0, 400.0, 60.0]])
    target = np.array([[400.0, 450.0, 60.0], [330.0, 395.0, 60.0]])  # the leader: e_x = e_z = 0
    e = p - target
    _, gaps, normal = _field(world, s.terrain.clearance, rec, p, target)
    fresh = np.ones(gaps.shape, np.bool_)
    h = 1e-3
    for u, axes in ((0, range(3)), (1, (0,))):
        for j in axes:
            jac = kernel_paper.jacobian(rec, u, j, p, e, gaps, normal, fresh)
            step = np.zeros((len(p), 3))
            step[u, j] = h
            hi = _field(world, s.terrain.clearance, rec, p + step, target)[0]
            lo = _field(world, s.terrain.clearance, rec, p - step, target)[0]
            fd = (hi[u, j] - lo[u, j]) / (2 * h)
            assert jac == pytest.approx(fd, rel=1e-5, abs=1e-8), (u, j)
    assert np.all(np.abs(e[0, [0, 2]]) < SINGULAR_ERROR)  # where G = q / e is singular
    slow, _ = interpreted("planner.kernel_paper", "jacobian", rec, 0, 2, p, e, gaps, normal, fresh)
    assert slow == kernel_paper.jacobian(rec, 0, 2, p, e, gaps, normal, fresh)
