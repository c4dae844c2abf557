"""The paper's additional control force as printed: G(k) of Eq. 11 recomputed every step.

As printed (docs/method.md): the whole potential force q (attraction and repulsion) is
written as a state-dependent linear map of the error e = p - T, per axis,

    q_j(k) = G_j(k) e_j(k),   G_j(k) = q_j(k) / e_j(k)                         (Eqs. 10-11)

(``state_map``; where e_j is 0 or so small that the quotient is singular, the map's limit, the
Jacobian dq_j/dp_j, is used instead). Each axis of each UAV is then a two-state system
X = [e_j; v_j] (Eq. 1 with the drag, Phi(k) and Gamma of Eq. 11, ``planner.riccati.paper_lq``)
with the cost of Eq. 3 (Eqs. 12-21), the cross term removed by Eq. 22. The Riccati recursion of
Eq. 26 runs over a receding horizon of n = paper_horizon / dt steps with the hard terminal
condition P(n)^-1 = 0 (X(n) = 0: the UAV at T, and at rest), G(k) frozen over that horizon,
and its first gain K(0) is applied: u' = clip(-K(0) X, +-u_max) (Eqs. 24-25), u = u' - L X
(Eq. 22).

The recursion is evaluated exactly, not step by step: with G = Gamma R^-1 Gamma', Eq. 26 reads
P(k) = Q + Phi' P(k+1) (I + G P(k+1))^-1 Phi, and m of its steps from a terminal P are the map
f_m(P) = H_m + A_m' P (I + G_m P)^-1 A_m, whose triples (A_m, G_m, H_m) compose in closed form
(``_compose``, the structure-preserving doubling algorithm). The hard terminal condition is the
limit P -> inf: f_m(inf) = H_m + A_m' G_m^-1 A_m. So n - 1 steps cost about 2 log2(n)
compositions of 2 x 2 matrices, for all UAVs and axes at once; the tests compare it with the
plain recursion of ``planner.riccati``.

The horizon is long enough that its first gain no longer changes: doubling the default 800 s
moves K(0) by less than 0.2 % of its norm for every G from the strongest attraction to beyond
the repulsion's peak, G = 0 included (tests/test_gain_schedule.py). Its limit is the
infinite-horizon gain, which (Eq. 3 weighs only the path's steps and the control) mostly damps
the motion: the paper's method then flies on its potential field.
"""

from __future__ import annotations

import numpy as np

from .riccati import paper_lq, remove_cross_term

# m: below this |e_j| the quotient q_j / e_j is taken as singular and the Jacobian used instead
# (a quotient of a force of order 1 m/s^2 over 1e-6 m would be a stiffness of 1e6 1/s^2)
SINGULAR_ERROR = 1e-6


def state_map(q: np.ndarray, e: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
    """G (...) 1/s^2 per axis: q / e (Eq. 11), or ``jacobian`` dq/dp where |e| < SINGULAR_ERROR.

    q, e, jacobian: arrays of one shape (the force m/s^2, the error p - T m, the diagonal of
    the force's Jacobian 1/s^2). Then q = G e holds exactly wherever |e| >= SINGULAR_ERROR.
    """
    small = np.abs(e) < SINGULAR_ERROR
    return np.where(small, jacobian, q / np.where(small, 1.0, e))


def scalar_problem(g: np.ndarray, dt: float, kz: float, alpha: float, beta: float):
    """The per-axis problem of Eqs. 1, 10-22 for stiffnesses g (M,) 1/s^2, vectorised.

    Returns (A, B, Q, R, L): the substituted dynamics A (M, 2, 2) and input B (2,), its stage
    weights Q (M, 2, 2) and R (scalar), and the map L (M, 2) of Eq. 22 (u = u' - L X).
    The entries are those of ``planner.riccati.paper_lq`` and ``remove_cross_term``.
    """
    g = np.asarray(g, float)
    h = dt * dt / 2.0
    m = g.shape[0]
    phi = np.empty((m, 2, 2))
    phi[:, 0, 0], phi[:, 0, 1] = 1.0 + h * g, dt - h * kz
    phi[:, 1, 0], phi[:, 1, 1] = dt * g, 1.0 - dt * kz
    b = np.array([h, dt])
    c = np.stack([h * g, np.full(m, dt - h * kz)], axis=-1)  # p(k+1) - p(k) = C X + D u
    q2 = 2.0 * alpha * c[:, :, None] * c[:, None, :]
    s2 = 2.0 * alpha * h * c  # (M, 2)
    r2 = 2.0 * alpha * h * h + 2.0 * beta
    l_map = s2 / r2
    a = phi - b[None, :, None] * l_map[:, None, :]
    q = q2 - s2[:, :, None] * l_map[:, None, :]
    return a, b, 0.5 * (q + np.swapaxes(q, 1, 2)), r2, l_map


def _inv2(m: np.ndarray) -> np.ndarray:
    """Inverses of 2 x 2 matrices (M, 2, 2), in closed form."""
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    out = np.empty_like(m)
    out[:, 0, 0], out[:, 1, 1] = m[:, 1, 1], m[:, 0, 0]
    out[:, 0, 1], out[:, 1, 0] = -m[:, 0, 1], -m[:, 1, 0]
    return out / det[:, None, None]


def _compose(early, late):
    """The triple of f_early o f_late (the earlier segment applied to the later's result)."""
    a1, g1, h1 = early
    a2, g2, h2 = late
    eye = np.eye(2)
    w = _inv2(eye + g1 @ h2)  # (I + G1 H2)^-1
    t = np.swapaxes
    return (
        a2 @ w @ a1,
        g2 + a2 @ w @ g1 @ t(a2, 1, 2),
        h1 + t(a1, 1, 2) @ h2 @ w @ a1,
    )


def hard_terminal_cost(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: float, m: int):
    """P (M, 2, 2): the cost-to-go m >= 2 steps before the end, with P^-1 = 0 at the end.

    a (M, 2, 2), b (2,), q (M, 2, 2), r: the problem without cross term (``scalar_problem``).
    """
    if m < 2:
        raise ValueError(f"a hard terminal condition needs at least 2 steps (got {m})")
    step = (a, np.broadcast_to(np.outer(b, b) / r, a.shape).copy(), q)
    total = None
    while m:
        if m & 1:
            total = step if total is None else _compose(step, total)
        m >>= 1
        if m:
            step = _compose(step, step)
    a_m, g_m, h_m = total
    p = h_m + np.swapaxes(a_m, 1, 2) @ _inv2(g_m) @ a_m
    return 0.5 * (p + np.swapaxes(p, 1, 2))


def first_gain(g: np.ndarray, n: int, dt: float, kz: float, alpha: float, beta: float):
    """K(0) of the n-step problem with P(n)^-1 = 0, for stiffnesses g (M,) 1/s^2.

    Returns (k_sub (M, 2), l_map (M, 2)): u' = -k_sub X (Eq. 25, before the clipping of
    Eq. 24) and u = u' - l_map X (Eq. 22), X = [e, v] per axis. n >= 3.
    """
    a, b, q, r, l_map = scalar_problem(g, dt, kz, alpha, beta)
    p1 = hard_terminal_cost(a, b, q, r, n - 1)  # P(1)
    pb = p1 @ b  # (M, 2)
    k_sub = np.einsum("mi,mij->mj", pb, a) / (r + pb @ b)[:, None]
    return k_sub, l_map


def paper_lq_gain(g: float, n: int, dt: float, kz: float, alpha: float, beta: float):
    """The same first gain by the plain recursion of ``planner.riccati`` (Eq. 26 step by step),
    for one g: the reference the tests compare ``first_gain`` with. Returns K(0) (2,) of
    u = -K X (u' and Eq. 22 combined, no clipping)."""
    from .riccati import riccati_step

    sub, l_map = remove_cross_term(paper_lq(dt, kz, g, alpha, beta))
    phi, gam = sub.phi, sub.gamma
    # The last two controls are forced by X(n) = 0: [Phi Gamma, Gamma] [u(n-2); u(n-1)] =
    # -Phi^2 X(n-2); the cost of those two steps is P(n-2).
    forced = -np.linalg.solve(np.hstack([phi @ gam, gam]), phi @ phi)
    u0, u1 = forced[0:1], forced[1:2]
    x1 = phi + gam @ u0
    p = sub.q + u0.T @ sub.r @ u0 + x1.T @ sub.q @ x1 + u1.T @ sub.r @ u1
    p = 0.5 * (p + p.T)
    for _ in range(n - 3):
        p, _k = riccati_step(sub, p)
    _p, k = riccati_step(sub, p)
    return k[0] + l_map[0]
