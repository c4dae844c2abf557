"""The Riccati solution of the additional control force (planner.riccati, Chen et al. 2014, Eqs. 9-26)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from contract.planning import PlannerParams
from planner.riccati import (
    LQ,
    TERMINAL_WEIGHT,
    approach_speed,
    gain_eq25,
    paper_lq,
    receding_gains,
    remove_cross_term,
    riccati_recursion,
    riccati_step,
    terminal_weight,
)
from tests.kernel_helpers import far_pairs


def test_recursion_converges_to_dare_for_the_frozen_paper_system():
    # The paper's own problem (Eqs. 10-21) with G frozen at the quadratic attraction, in the
    # 6-state form. The cross term is removed by Eq. 22 before the recursion; scipy's DARE gets
    # the original problem with its cross term s, so both routes must meet.
    lq = paper_lq(dt=0.1, kz=0.02, g=-0.004, alpha=1.0, beta=0.05, dim=3)
    sub, _ = remove_cross_term(lq)
    ps, ks = riccati_recursion(sub, np.zeros((6, 6)), 40000)
    dare = scipy.linalg.solve_discrete_are(lq.phi, lq.gamma, lq.q, lq.r, s=lq.s)
    # relative to the solution's scale; the slow mode (the APF spring) converges geometrically
    assert np.max(np.abs(ps[0] - dare)) < 1e-6 * np.max(np.abs(dare))
    k_dare = np.linalg.solve(
        lq.r + lq.gamma.T @ dare @ lq.gamma, lq.gamma.T @ dare @ lq.phi + lq.s.T
    )
    _, l_map = remove_cross_term(lq)
    assert np.allclose(ks[0] + l_map, k_dare, rtol=1e-6, atol=1e-9)


def test_recursion_converges_to_dare_for_a_generic_system():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(4, 4)) * 0.4
    b = rng.normal(size=(4, 2))
    q = np.eye(4)
    r = np.diag([0.5, 2.0])
    ps, _ = riccati_recursion(LQ(a, b, q, np.zeros((4, 2)), r), np.zeros((4, 4)), 500)
    assert np.allclose(ps[0], scipy.linalg.solve_discrete_are(a, b, q, r), rtol=1e-10)


def test_scalar_integrator_closed_form():
    # x+ = x + u, cost q x^2 + r u^2 (halved on both sides): P = (q + sqrt(q^2 + 4 q r)) / 2,
    # K = P / (r + P).
    q, r = 2.0, 3.0
    ps, ks = riccati_recursion(
        LQ(np.eye(1), np.eye(1), q * np.eye(1), np.zeros((1, 1)), r * np.eye(1)),
        np.zeros((1, 1)),
        200,
    )
    p = (q + np.sqrt(q * q + 4.0 * q * r)) / 2.0
    assert ps[0, 0, 0] == pytest.approx(p, rel=1e-12)
    assert ks[0, 0, 0] == pytest.approx(p / (r + p), rel=1e-12)


def test_double_integrator_against_the_continuous_closed_form():
    # Double integrator, cost integral of q x^2 + r u^2: the continuous Riccati solution is
    # P = [[sqrt(2) q^(3/4) r^(1/4), sqrt(q r)], [sqrt(q r), sqrt(2) q^(1/4) r^(3/4)]],
    # K = [sqrt(q/r), sqrt(2) (q/r)^(1/4)]. The discrete problem with the stage cost times dt
    # tends to it as dt -> 0 (error O(dt): 1e-3 here for dt = 1e-3).
    q, r, dt = 4.0, 0.25, 1e-3
    lq = LQ(
        np.array([[1.0, dt], [0.0, 1.0]]),
        np.array([[dt * dt / 2.0], [dt]]),
        np.diag([q * dt, 0.0]),
        np.zeros((2, 1)),
        np.array([[r * dt]]),
    )
    ps, ks = riccati_recursion(lq, np.zeros((2, 2)), 20000)
    p_c = np.array(
        [
            [np.sqrt(2) * q**0.75 * r**0.25, np.sqrt(q * r)],
            [np.sqrt(q * r), np.sqrt(2) * q**0.25 * r**0.75],
        ]
    )
    k_c = np.array([np.sqrt(q / r), np.sqrt(2) * (q / r) ** 0.25])
    assert np.allclose(ps[0], p_c, rtol=5e-3)
    assert np.allclose(ks[0, 0], k_c, rtol=5e-3)


def test_eq25_is_the_same_gain():
    lq = paper_lq(dt=0.1, kz=0.02, g=-0.004, alpha=1.0, beta=0.05, dim=3)
    sub, _ = remove_cross_term(lq)
    p_next = np.eye(6) * 3.0 + 0.1
    _, k = riccati_step(sub, p_next)
    assert np.allclose(gain_eq25(sub, p_next), k, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    ("dt", "horizon"), [(0.1, 10.0), (0.25, 10.0), (0.05, 2.0), (0.1, 0.2), (0.1, 0.1)]
)
def test_the_planner_gain_is_eq25_from_p1_and_equals_the_recursion(dt, horizon):
    # receding_gains writes the first gain as Eq. 25 with P^-1(1); it is the recursion's K(0)
    prm = PlannerParams(dt=dt, horizon=horizon)
    gains = receding_gains(prm)
    sub, l_map = remove_cross_term(paper_lq(dt, prm.kz, -2.0 * prm.k_att, prm.alpha, prm.beta))
    n = max(1, round(horizon / dt))
    ps, ks = riccati_recursion(sub, terminal_weight(prm.alpha), n)
    assert np.allclose(gains.k_sub, ks[0, 0], rtol=1e-12, atol=0.0)
    assert np.array_equal(gains.l, l_map[0]) and np.array_equal(gains.k, gains.k_sub + gains.l)
    if n > 1:
        assert np.array_equal(gains.k_sub, gain_eq25(sub, ps[1])[0])
        assert np.linalg.cond(ps[1]) < 1e6  # P(1) invertible: Eq. 25 is well defined
    else:  # P(1) = P(n), the terminal weight, is singular: the recursion's form
        assert np.array_equal(gains.k_sub, ks[0, 0])
        assert np.linalg.matrix_rank(ps[1]) == 1


def test_cross_term_substitution_preserves_the_cost():
    # Eq. 22: with u' = u + R^-1 S' X the stage cost and the dynamics are unchanged.
    lq = paper_lq(dt=0.1, kz=0.02, g=-0.004, alpha=1.0, beta=0.05)
    sub, l_map = remove_cross_term(lq)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x, u = rng.normal(size=2), rng.normal(size=1)
        up = u + l_map @ x
        cost = x @ lq.q @ x + 2 * x @ lq.s @ u + u @ lq.r @ u
        assert x @ sub.q @ x + up @ sub.r @ up == pytest.approx(cost, rel=1e-12)
        assert np.allclose(sub.phi @ x + sub.gamma @ up, lq.phi @ x + lq.gamma @ u)


def test_the_paper_cost_is_the_path_and_energy_of_eq3():
    # 1/2 [X; u]' [[Q2, S2], [S2', R2]] [X; u] = alpha |p(k+1) - p(k)|^2 + beta |u|^2.
    dt, kz, g, alpha, beta = 0.1, 0.02, -0.004, 1.3, 0.07
    lq = paper_lq(dt, kz, g, alpha, beta, dim=3)
    rng = np.random.default_rng(1)
    x, u = rng.normal(size=6), rng.normal(size=3)
    a = g * x[:3] + u - kz * x[3:]
    dp = dt * x[3:] + dt * dt / 2 * a
    cost = 0.5 * (x @ lq.q @ x + 2 * x @ lq.s @ u + u @ lq.r @ u)
    assert cost == pytest.approx(alpha * dp @ dp + beta * u @ u, rel=1e-12)
    assert np.allclose(lq.phi @ x + lq.gamma @ u, np.concatenate([x[:3] + dp, x[3:] + dt * a]))


def test_terminal_weight_is_hard():
    base = receding_gains(
        PlannerParams(dt=0.1, kz=0.02, k_att=2e-3, d_att=80.0, alpha=1.0, beta=0.05, horizon=10.0)
    )
    lq = paper_lq(0.1, 0.02, -4e-3, 1.0, 0.05)
    sub, l_map = remove_cross_term(lq)
    p = 10.0 * terminal_weight(1.0)
    for _ in range(100):
        p, k = riccati_step(sub, p)
    assert np.allclose(k[0] + l_map[0], base.k, rtol=1e-6)
    assert TERMINAL_WEIGHT >= 1e6


def test_finite_horizon_plan_reaches_the_target_at_the_horizon():
    # The time-varying optimal plan of the n-step problem (the paper's p(n) = T) ends at T.
    dt, n = 0.1, 100
    lq = paper_lq(dt, 0.02, -0.004, 1.0, 0.05)
    sub, _ = remove_cross_term(lq)
    _, ks = riccati_recursion(sub, terminal_weight(1.0), n)
    x = np.array([50.0, -1.0])
    for k in range(n):
        up = -ks[k] @ x
        x = sub.phi @ x + sub.gamma @ up
    assert abs(x[0]) < 1e-4


def test_receding_gain_regulates_and_approaches_at_the_stated_speed():
    prm = PlannerParams()
    gains = receding_gains(prm)
    # from far away, fed the saturated error, the closed loop approaches at `approach`
    e, w = 2000.0, 0.0
    for _ in range(int(200.0 / prm.dt)):
        es = min(e, prm.d_att)
        u = -(gains.k[0] * es + gains.k[1] * w)
        acc = gains.g * es + u - prm.kz * w
        e, w = e + prm.dt * w + 0.5 * prm.dt**2 * acc, w + prm.dt * acc
    assert -w == pytest.approx(gains.approach, rel=1e-3)
    assert gains.approach == pytest.approx(approach_speed(gains.k, gains.g, prm.kz, prm.d_att))
    # and near the target it converges without overshoot worth mentioning
    e, w, peak = 5.0, 0.0, 0.0
    for _ in range(int(120.0 / prm.dt)):
        acc = gains.g * e - (gains.k[0] * e + gains.k[1] * w) - prm.kz * w
        e, w = e + prm.dt * w + 0.5 * prm.dt**2 * acc, w + prm.dt * acc
        peak = min(peak, e)
    assert abs(e) < 1e-3 and peak > -0.05 * 5.0


def test_additional_force_is_the_clipped_eq25_control_plus_feed_forward():
    # the command of the compiled step (planner.kernel._forces, frozen_gain and feed_forward)
    # with every obstacle and the other UAV far: a = g e_sat + u - kz v
    from pathlib import Path

    from harness.setup import load_scenario
    from planner import kernel
    from planner.mission import Mission
    from terrain.scenario_world import build_scenario_world

    s = load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / "small.toml")
    rec = Mission.of(s, build_scenario_world(s)).record(10, 0)
    rec = rec._replace(frozen=True, ff=True, ff_tau=0.0)  # ff_tau = 0: no low-pass
    gains, dt = rec.gains, rec.dt
    e = np.array([[1.0, 0.0, -2.0], [300.0, 0.0, 0.0]])  # the second one's u' saturates
    w = np.array([[0.5, 0.0, 0.0], [0.0, -1.0, 0.0]])
    v_ref = np.array([[3.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    a_ref = np.array([[0.0, 0.1, 0.0], [0.0, 0.0, 0.0]])
    ref = np.array([[0.0, 0.0, 500.0], [5000.0, 0.0, 500.0]])
    # the references' history, so that their finite-difference motion is (v_ref, a_ref)
    last = ref - dt * v_ref + 0.5 * dt * dt * a_ref
    hist = np.stack([last, 2.0 * last - ref + dt * dt * a_ref, np.zeros_like(ref)])
    p, v = ref + e, w + v_ref
    n = len(p)
    scratch = [np.zeros((n, 3)) for _ in range(8)]
    kernel._forces(rec, 5, False, p, v, hist, ref, np.full((1, n), 1e4),
                   np.zeros((1, n), np.bool_), np.zeros((1, n, 3)), *scratch[:3], np.zeros(n),
                   *scratch[3:], far_pairs(n))  # fmt: skip
    vel, acc, an = scratch[3], scratch[4], scratch[7]
    np.testing.assert_allclose(vel, v_ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(acc, a_ref, rtol=1e-9, atol=1e-9)
    r = np.linalg.norm(e, axis=1, keepdims=True)
    e_sat = e * np.minimum(1.0, rec.d_att / r)
    u = an - gains.g * e_sat + rec.kz * v
    # by hand, per axis: u' = -(k_sub . [e, w]) clipped to +-u_max, u = u' - L . [e, w] + ff
    for i in range(2):
        for ax in range(3):
            x, wx = e_sat[i, ax], v[i, ax] - vel[i, ax]
            sub = min(rec.u_max, max(-rec.u_max, -(gains.ks_e * x + gains.ks_w * wx)))
            want = sub - (gains.l_e * x + gains.l_w * wx) + acc[i, ax] + rec.kz * vel[i, ax]
            assert u[i, ax] == pytest.approx(want, rel=1e-9, abs=1e-12)
    assert -(gains.ks_e * e_sat[1, 0]) < -rec.u_max  # the clipping did act on the far one
    # unclipped, the force is the plain linear feedback u = -k x (k = k_sub + L) + ff
    k_e, k_w = gains.ks_e + gains.l_e, gains.ks_w + gains.l_w
    assert u[0, 0] == pytest.approx(-(k_e * 1.0 + k_w * 0.5) + rec.kz * 3.0, rel=1e-9)
