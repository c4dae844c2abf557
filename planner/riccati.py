"""The additional control force: the optimal-control solution of Chen et al. 2014, Sec. 4 (Eqs. 9-26).

The model (Eq. 1 with the potential force written as q = G p, Eq. 11, relative to the target):

    X(k+1) = Phi X(k) + Gamma u(k),   X = [e; w] = [p - T; v - T']
    Phi    = [[I + dt^2/2 G,  (dt - dt^2/2 kz) I], [dt G,  (1 - dt kz) I]]
    Gamma  = [[dt^2/2 I], [dt I]]

and the cost of Eq. 3, J = sum alpha |p(k+1) - p(k)|^2 + beta |u(k)|^2, written as the quadratic
form of Eqs. 12-21: p(k+1) - p(k) = C X + D u with C = [dt^2/2 G, (dt - dt^2/2 kz) I] and
D = dt^2/2 I, so Q = C'C, S = C'D, R = D'D (Q1 = 0, S1 = 0, R1 = I), Q2 = 2 alpha Q,
S2 = 2 alpha S, R2 = 2 alpha R + 2 beta I and J = 1/2 sum [X; u]' [[Q2, S2], [S2', R2]] [X; u].

Choices the paper leaves open, made here:

- **G(k) frozen and linearised** (Eqs. 10-11). The attraction is the only part of q that is a
  function of p - T; inside d_att it is exactly G = -2 k_att I. Outside d_att (conic force) the
  Riccati model keeps the same G and is fed the *saturated* error e d_att/|e|: then q = G e_sat
  holds exactly, the model is one constant matrix, and the closed loop approaches from afar at
  the constant speed of ``approach_speed``. The repulsion is not a function of p - T and is left
  out of G: it acts on the model as an unmodelled disturbance, which the feedback then rejects.
- **Terminal condition** p(n) = T (the paper's boundary condition), v(n) free. The paper writes
  it hard (P^-1(n) = 0 in its Eq. 25); we impose it as a terminal weight P(n) = w_T [[I, 0],
  [0, 0]] with w_T = ``TERMINAL_WEIGHT`` alpha, which is hard to float precision (the gain moves
  by < 1e-9 relative for a 10x larger weight, see the tests).
- **Horizon**: receding, n = horizon / dt steps, the same every step: each step applies the first
  gain of an n-step problem whose target is the current (moving) target, so one gain serves all
  steps and all UAVs. That gain is written as in Eq. 25, with P^-1(1): P(1) is invertible for
  n >= 2 (only P(n), the terminal weight, is singular: v(n) is free), and it equals the
  recursion's own K(0) to float rounding (a relative 4e-16 for the defaults, see the tests).
  The horizon must be finite: without the terminal condition the cost asks only for a short
  path, and the infinite-horizon answer (``scipy.linalg.solve_discrete_are``, to which the
  recursion converges) merely softens the APF spring; it is the terminal condition over a
  finite horizon that makes the optimal force bring the UAV to its target within about
  ``horizon`` seconds along a straight relative path.
- **Moving targets** (the wingmen's T*_i, the leader's reference on its guide path): X is taken
  relative to the target's own motion, so the same Riccati solution applies; the target's
  acceleration and the drag at its velocity are added as a feed-forward
  (``planner.kernel._forces``).

The clipping of Eq. 24 acts on the substituted control u' of Eq. 22, which is then mapped back:
u = u' - R2^-1 S2' X.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from contract.planning import PlannerParams

TERMINAL_WEIGHT = 1.0e8  # w_T / alpha: the terminal condition p(n) = T, hard to float precision


@dataclass(frozen=True)
class LQ:
    """A discrete linear-quadratic problem, cross term included (Eq. 18).

    Shapes: phi (nx, nx), gamma (nx, nu), q (nx, nx), s (nx, nu), r (nu, nu); the stage cost
    is 1/2 [x; u]' [[q, s], [s', r]] [x; u].
    """

    phi: np.ndarray
    gamma: np.ndarray
    q: np.ndarray
    s: np.ndarray
    r: np.ndarray


@dataclass(frozen=True)
class Gains:
    """The receding-horizon feedback of one axis: u' = clip(-k_sub x), u = u' - l x.

    x = [e, w] (m, m/s): error to the target and relative velocity along one world axis.
    """

    k_sub: np.ndarray  # (2,) [1/s^2, 1/s], gain of the substituted control u' (Eq. 25)
    l: np.ndarray  # (2,) [1/s^2, 1/s], R2^-1 S2' of Eq. 22
    k: np.ndarray  # (2,) [1/s^2, 1/s], u = -k x when no clipping (k = k_sub + l)
    g: float  # 1/s^2, the frozen attraction G = g I
    approach: float  # m/s, steady approach speed from beyond d_att (see approach_speed)

    def record(self) -> GainRecord:
        """The gains as the compiled planner reads them."""
        (ks_e, ks_w), (l_e, l_w) = (float(x) for x in self.k_sub), (float(x) for x in self.l)
        return GainRecord(float(self.g), ks_e, ks_w, l_e, l_w)


class GainRecord(NamedTuple):
    """``Gains`` for numba: G, k_sub (e, w) and l (e, w) of one axis."""

    g: float
    ks_e: float
    ks_w: float
    l_e: float
    l_w: float


def paper_lq(dt: float, kz: float, g: float, alpha: float, beta: float, dim: int = 1) -> LQ:
    """The model and cost of Eqs. 1, 10-21 for the frozen G = g I, in ``dim`` axes.

    dim = 3 gives the paper's 6-state form (X = [p; v]); dim = 1 one axis (the problem is
    isotropic, so the 3-axis gain is the 1-axis gain on each axis).
    """
    eye = np.eye(dim)
    h = dt * dt / 2.0
    phi = np.block(
        [[(1.0 + h * g) * eye, (dt - h * kz) * eye], [dt * g * eye, (1.0 - dt * kz) * eye]]
    )
    gamma = np.vstack([h * eye, dt * eye])
    c = np.hstack([h * g * eye, (dt - h * kz) * eye])  # p(k+1) - p(k) = C X + D u
    d = h * eye
    q2 = 2.0 * alpha * c.T @ c  # Eqs. 12, 14, 19 (Q1 = 0)
    s2 = 2.0 * alpha * c.T @ d  # Eqs. 13, 15, 20 (S1 = 0)
    r2 = 2.0 * alpha * d.T @ d + 2.0 * beta * eye  # Eqs. 14, 16, 21 (R1 = I)
    return LQ(phi=phi, gamma=gamma, q=q2, s=s2, r=r2)


def remove_cross_term(lq: LQ) -> tuple[LQ, np.ndarray]:
    """Eq. 22: u' = u + R^-1 S' X removes the cross term. Returns (problem in u', L = R^-1 S')."""
    l_map = np.linalg.solve(lq.r, lq.s.T)
    phi = lq.phi - lq.gamma @ l_map
    q = lq.q - lq.s @ l_map
    q = 0.5 * (q + q.T)
    return LQ(phi=phi, gamma=lq.gamma, q=q, s=np.zeros_like(lq.s), r=lq.r), l_map


def riccati_step(lq: LQ, p_next: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One step of Eq. 26 (no cross term): (P(k), K(k)) from P(k+1); u'(k) = -K(k) X(k)."""
    phi, gam = lq.phi, lq.gamma
    pg = p_next @ gam
    k = np.linalg.solve(lq.r + gam.T @ pg, pg.T @ phi)
    p = phi.T @ p_next @ phi + lq.q - phi.T @ pg @ k
    return 0.5 * (p + p.T), k


def riccati_recursion(lq: LQ, p_terminal: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 26 backwards from P(n) = p_terminal for an ``lq`` without cross term.

    Returns P (n + 1, nx, nx) with P[k] = P(k), and K (n, nu, nx), u'(k) = -K[k] X(k).
    """
    if n < 1:
        raise ValueError(f"n must be at least 1 (got {n})")
    nx, nu = lq.gamma.shape
    ps = np.empty((n + 1, nx, nx))
    ks = np.empty((n, nu, nx))
    ps[n] = p_terminal
    for k in range(n - 1, -1, -1):
        ps[k], ks[k] = riccati_step(lq, ps[k + 1])
    return ps, ks


def gain_eq25(lq: LQ, p_next: np.ndarray) -> np.ndarray:
    """The gain written as in Eq. 25: R^-1 Gamma' (P^-1(k+1) + Gamma R^-1 Gamma')^-1 Phi.

    Equal to ``riccati_step``'s K by the matrix inversion lemma (for an invertible P(k+1)).
    """
    gam = lq.gamma
    r_inv = np.linalg.inv(lq.r)
    inner = np.linalg.inv(p_next) + gam @ r_inv @ gam.T
    return r_inv @ gam.T @ np.linalg.solve(inner, lq.phi)


def terminal_weight(alpha: float, dim: int = 1) -> np.ndarray:
    """P(n) for p(n) = T hard and v(n) free: w_T [[I, 0], [0, 0]] (2 dim, 2 dim)."""
    p = np.zeros((2 * dim, 2 * dim))
    p[:dim, :dim] = TERMINAL_WEIGHT * alpha * np.eye(dim)
    return p


def approach_speed(k: np.ndarray, g: float, kz: float, d_att: float) -> float:
    """m/s, the steady speed toward a target farther than d_att under u = -k x.

    The LQR sees the saturated error e_sat = d_att (Eq. 11 frozen), so at a steady approach
    the relative acceleration g e_sat - kz w - k_e e_sat - k_w w vanishes:
    w = (g - k_e) d_att / (kz + k_w), pointing at the target.
    """
    return float((k[0] - g) * d_att / (kz + k[1]))


def receding_gains(params: PlannerParams) -> Gains:
    """The per-axis gain applied every step: the first gain of the n-step problem (n =
    horizon / dt) with the terminal condition p(n) = T (``terminal_weight``), G frozen at the
    quadratic attraction (Eq. 11).
    """
    g = -2.0 * params.k_att
    sub, l_map = remove_cross_term(paper_lq(params.dt, params.kz, g, params.alpha, params.beta))
    n = max(1, round(params.horizon / params.dt))
    ps, ks = riccati_recursion(sub, terminal_weight(params.alpha), n)
    # Eq. 25 needs P(1) invertible: true for n >= 2; for n = 1, P(1) = P(n) is singular
    k_sub = gain_eq25(sub, ps[1])[0] if n > 1 else ks[0, 0]
    l_row = l_map[0]
    k = k_sub + l_row
    return Gains(
        k_sub=k_sub, l=l_row, k=k, g=g, approach=approach_speed(k, g, params.kz, params.d_att)
    )
