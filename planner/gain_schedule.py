"""The paper's additional control force as printed: G(k) of Eq. 11 recomputed every step.

As printed (docs/method.md): the whole potential force q (attraction and repulsion) is
written as a state-dependent linear map of the error e = p - T, per axis,

    q_j(k) = G_j(k) e_j(k),   G_j(k) = q_j(k) / e_j(k)                         (Eqs. 10-11)

(where e_j is 0 or so small that the quotient is singular, the map's limit, the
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
(the structure-preserving doubling algorithm). The hard terminal condition is the
limit P -> inf: f_m(inf) = H_m + A_m' G_m^-1 A_m. So n - 1 steps cost about 2 log2(n)
compositions of 2 x 2 matrices a UAV and axis. The compiled planner evaluates it
(``planner.kernel_paper``: ``first_gain``, ``scheduled_force``); ``paper_lq_gain`` here is the
plain recursion of ``planner.riccati`` the tests compare it with.

What the horizon sets (tests/test_gain_schedule.py, docs/method.md): doubling the default 800 s
moves the velocity gain K_w by less than 0.2 % for every G from the strongest attraction to
beyond the repulsion's peak, but wherever the field is weak (|G| up to 1e-4 1/s^2: the conic
attraction far from T, free flight) the position gain K_e is the hard terminal condition's
pull, about 0.44 s^-1 / horizon: doubling the horizon halves it (a change of 41-154 %). Within
the quadratic attraction and the repulsion (G beyond 8e-3 1/s^2, or the attraction's -4e-3)
K_e does not change. The infinite-horizon limit (Eq. 3 weighs only the path's steps and the
control) mostly damps the motion: the paper's method then flies on its potential field.
"""

from __future__ import annotations

import numpy as np

from .riccati import paper_lq, remove_cross_term


def paper_lq_gain(g: float, n: int, dt: float, kz: float, alpha: float, beta: float):
    """The same first gain by the plain recursion of ``planner.riccati`` (Eq. 26 step by step),
    for one g: the reference the tests compare ``kernel_paper.first_gain`` with. Returns K(0)
    (2,) of u = -K X (u' and Eq. 22 combined, no clipping)."""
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
