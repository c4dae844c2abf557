"""The paper's additional force as printed, compiled (``planner.kernel``): G(k) of Eq. 11
recomputed every step and the first gain of its hard-terminal receding horizon, per UAV and
axis, 2 x 2 matrices as 4-tuples (m00, m01, m10, m11). ``planner.gain_schedule`` derives it
(the doubling of the Riccati map) and keeps the plain recursion the tests compare it with.
"""

from __future__ import annotations

import math

from numba import njit

from . import kmath
from .kernel_layout import INNER

# m: below this |e_j| the quotient q_j / e_j is taken as singular and the Jacobian used instead
# (a quotient of a force of order 1 m/s^2 over 1e-6 m would be a stiffness of 1e6 1/s^2)
SINGULAR_ERROR = 1e-6


@njit(**INNER)
def _mul(a, b):
    return (
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    )


@njit(**INNER)
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3])


@njit(**INNER)
def _t(a):
    return (a[0], a[2], a[1], a[3])


@njit(**INNER)
def _inv(m):
    det = m[0] * m[3] - m[1] * m[2]
    return (m[3] / det, -m[1] / det, -m[2] / det, m[0] / det)


@njit(**INNER)
def _compose(a1, g1, h1, a2, g2, h2):
    """The triple of f_early o f_late (early = (a1, g1, h1))."""
    w = _inv(_add((1.0, 0.0, 0.0, 1.0), _mul(g1, h2)))
    a2w = _mul(a2, w)
    return (
        _mul(a2w, a1),
        _add(g2, _mul(_mul(a2w, g1), _t(a2))),
        _add(h1, _mul(_mul(_mul(_t(a1), h2), w), a1)),
    )


@njit(**INNER)
def first_gain(g, n, dt, kz, alpha, beta):
    """K(0) of the n-step problem (n >= 3) with P(n)^-1 = 0 for the stiffness g 1/s^2:
    (k_e, k_w, l_e, l_w), u' = -k X (Eq. 25, before Eq. 24's clip) and u = u' - l X (Eq. 22),
    X = [e, w]. The n - 1 steps of Eq. 26 compose by doubling (``planner.gain_schedule``)."""
    h = dt * dt / 2.0
    phi = (1.0 + h * g, dt - h * kz, dt * g, 1.0 - dt * kz)
    b0, b1 = h, dt
    c0, c1 = h * g, dt - h * kz
    q2 = (
        2.0 * alpha * c0 * c0,
        2.0 * alpha * c0 * c1,
        2.0 * alpha * c1 * c0,
        2.0 * alpha * c1 * c1,
    )
    s0, s1 = 2.0 * alpha * h * c0, 2.0 * alpha * h * c1
    r = 2.0 * alpha * h * h + 2.0 * beta
    l0, l1 = s0 / r, s1 / r
    a = (phi[0] - b0 * l0, phi[1] - b0 * l1, phi[2] - b1 * l0, phi[3] - b1 * l1)
    q = (q2[0] - s0 * l0, q2[1] - s0 * l1, q2[2] - s1 * l0, q2[3] - s1 * l1)
    q = (0.5 * (q[0] + q[0]), 0.5 * (q[1] + q[2]), 0.5 * (q[2] + q[1]), 0.5 * (q[3] + q[3]))
    sa, sg, sh = a, (b0 * b0 / r, b0 * b1 / r, b1 * b0 / r, b1 * b1 / r), q
    ta, tg, th = a, sg, q
    have, m = False, n - 1
    while m:
        if m & 1:
            if have:
                ta, tg, th = _compose(sa, sg, sh, ta, tg, th)
            else:
                ta, tg, th, have = sa, sg, sh, True
        m >>= 1
        if m:
            sa, sg, sh = _compose(sa, sg, sh, sa, sg, sh)
    p = _add(th, _mul(_mul(_t(ta), _inv(tg)), ta))
    p = (0.5 * (p[0] + p[0]), 0.5 * (p[1] + p[2]), 0.5 * (p[2] + p[1]), 0.5 * (p[3] + p[3]))
    pb0, pb1 = p[0] * b0 + p[1] * b1, p[2] * b0 + p[3] * b1
    den = r + (pb0 * b0 + pb1 * b1)
    return (pb0 * a[0] + pb1 * a[2]) / den, (pb0 * a[1] + pb1 * a[3]) / den, l0, l1


@njit(**INNER)
def repulsion_slope(gap, k, l, d_safe, cap):
    """d|F|/d(gap) (1/s^2) of ``kernel._magnitude`` at one gap (0 where it is flat)."""
    a = 1.0 / kmath.sqrt(2.0 * l)
    inside = gap < d_safe and (gap > a if cap else True)
    if not inside:
        return 0.0
    d = min(abs(gap), max(d_safe, a))
    sign = 1.0 if gap > 0.0 else (-1.0 if gap < 0.0 else 0.0)
    return sign * 2.0 * k * l * (1.0 - 2.0 * l * d * d) * kmath.exp(-l * d * d)


@njit(**INNER)
def jacobian(prm, u, j, p, e, gaps, normal, fresh):
    """dq_j/dp_j (1/s^2) of the potential force at UAV u: the attraction's exactly (quadratic
    within d_att, conic beyond); each repulsion's as that of a plane at its nearest point
    (|F|'(d) n_j^2), the other UAVs' likewise along the line to each (on the wingmen)."""
    r = math.sqrt(e[u, 0] * e[u, 0] + e[u, 1] * e[u, 1] + e[u, 2] * e[u, 2])
    c = 2.0 * prm.k_att
    if r > prm.d_att:
        rr = max(r, 1e-12)
        out = -c * prm.d_att * (1.0 / rr - e[u, j] * e[u, j] / rr**3)
    else:
        out = -c
    acc = 0.0
    for kk in range(gaps.shape[0]):
        s = repulsion_slope(gaps[kk, u], prm.k_rep, prm.l_rep, prm.d_safe, prm.cap)
        acc += (s if fresh[kk, u] else 0.0) * normal[kk, u, j] ** 2
    out = out + acc
    if p.shape[0] > 1:
        acc = 0.0
        for o in range(p.shape[0]):
            if o == u or u == 0:
                continue
            dx, dy, dz = p[u, 0] - p[o, 0], p[u, 1] - p[o, 1], p[u, 2] - p[o, 2]
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            s = repulsion_slope(dist - prm.separation, prm.k_rep_uav, prm.l_rep_uav,
                                prm.d_safe_uav, prm.cap)  # fmt: skip
            acc += s * ((p[u, j] - p[o, j]) / max(dist, 1e-9)) ** 2
        out = out + acc
    return out


@njit(**INNER)
def scheduled_force(prm, q, e, w, p, gaps, normal, fresh, u_out):
    """u (U, 3) m/s^2 into u_out: G(k) = q / e per axis (Eq. 11; the Jacobian where
    |e_j| < SINGULAR_ERROR), the first gain of its paper_steps horizon on X = [e, w]:
    u' = clip(-K X, +-u_max) (Eqs. 24-25), u = u' - L X (Eq. 22)."""
    for u in range(q.shape[0]):
        for j in range(3):
            if abs(e[u, j]) < SINGULAR_ERROR:
                g = jacobian(prm, u, j, p, e, gaps, normal, fresh)
            else:
                g = q[u, j] / e[u, j]
            k_e, k_w, l_e, l_w = first_gain(g, prm.paper_steps, prm.dt, prm.kz, prm.alpha,
                                            prm.beta)  # fmt: skip
            us = min(max(-(k_e * e[u, j] + k_w * w[u, j]), -prm.u_max), prm.u_max)
            u_out[u, j] = us - (l_e * e[u, j] + l_w * w[u, j])
