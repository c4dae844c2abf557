"""A plan's curve: the cubic Hermite of its saved p and v, the one copy of its arithmetic.

The contract between the planner, the flight and the scores: on each interval [t_k, t_k+1] of
the plan's knots the curve is the cubic that passes through p_k and p_k+1 with the velocities
v_k and v_k+1 (the saved ``a`` is not part of it). Its velocity is the cubic's derivative, its
acceleration the second (linear in time on an interval, so it may jump at a knot) and its jerk
the third (constant on an interval: (12 (p_k - p_k+1) + 6 h (v_k + v_k+1)) / h^3).

The flight's loop calls ``knot``, ``basis`` and ``point`` per tick
(``flight.loop_kernel.reference``); ``hermite_many`` serves ``flight.reference.hermite`` and
``scoring.reference``; ``intervals`` gives each interval's one-sided accelerations at both ends
and its jerk (``scoring.reference``, ``scoring.smoothness``). Compiled with numba; with
``NUMBA_DISABLE_JIT=1`` the same source runs interpreted.
"""

from __future__ import annotations

from numba import njit

__all__ = ["basis", "hermite_many", "intervals", "jerk_weights", "knot", "point"]

_OPTS = dict(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)


@njit(**_OPTS)
def _clip(x, lo, hi):
    """np.minimum(np.maximum(x, lo), hi), NaN kept (contract imports no stage's helpers)."""
    if x < lo:
        x = lo
    if x > hi:
        x = hi
    return x


@njit(**_OPTS)
def knot(tp, t):
    """(i0, h, x, outside, end) of time t on the knots tp (N,): the knot at or before t
    (clipped to 0 ... N - 2), the interval's length, the position in it (0 ... 1), whether t
    is outside the plan's span and the end point then held."""
    nn = tp.shape[0]
    lo, hi = 0, nn  # bisect right: the first knot after t
    while lo < hi:
        mid = (lo + hi) // 2
        if t < tp[mid]:
            hi = mid
        else:
            lo = mid + 1
    i0 = lo - 1 if lo < nn else nn - 2
    i0 = 0 if i0 < 0 else i0
    h = tp[i0 + 1] - tp[i0]
    x = _clip((t - tp[i0]) / h, 0.0, 1.0)
    outside = t < tp[0] or t > tp[nn - 1]
    end = 0 if t < tp[0] else nn - 1
    return i0, h, x, outside, end


@njit(**_OPTS)
def basis(x, h):
    """The 12 weights of p_i, h v_i, p_i+1, h v_i+1 in the position, velocity and
    acceleration at x of an interval of length h."""
    x2, x3 = x * x, x * x * x
    b0, b1, b2, b3 = 2 * x3 - 3 * x2 + 1, x3 - 2 * x2 + x, -2 * x3 + 3 * x2, x3 - x2
    d0, d1 = (6 * x2 - 6 * x) / h, (3 * x2 - 4 * x + 1) / h
    d2, d3 = (-6 * x2 + 6 * x) / h, (3 * x2 - 2 * x) / h
    hh = h * h
    e0, e1, e2, e3 = (12 * x - 6) / hh, (6 * x - 4) / hh, (-12 * x + 6) / hh, (6 * x - 2) / hh
    return b0, b1, b2, b3, d0, d1, d2, d3, e0, e1, e2, e3


@njit(**_OPTS)
def jerk_weights(h):
    """The 4 weights of p_i, h v_i, p_i+1, h v_i+1 in the jerk of an interval of length h
    (the derivative of ``basis``'s acceleration weights, the same at every x)."""
    hhh = h * h * h
    return 12.0 / hhh, 6.0 / hhh, -12.0 / hhh, 6.0 / hhh


@njit(**_OPTS)
def point(pp, vp, i, c, i0, h, outside, end, w):
    """(p, v, a) along axis c of UAV i: the plan's p, v (U, N, 3) at the knot of ``knot``
    with the weights w of ``basis``; outside the plan's span its end point at rest."""
    if outside:
        return pp[i, end, c], 0.0, 0.0
    p0, p1 = pp[i, i0, c], pp[i, i0 + 1, c]
    v0, v1 = vp[i, i0, c] * h, vp[i, i0 + 1, c] * h
    rp = w[0] * p0 + w[1] * v0 + w[2] * p1 + w[3] * v1
    rv = w[4] * p0 + w[5] * v0 + w[6] * p1 + w[7] * v1
    ra = w[8] * p0 + w[9] * v0 + w[10] * p1 + w[11] * v1
    return rp, rv, ra


# numba keys a cached kernel on its own file: the kernels here compile in no other file, so the
# digest of their other SOURCES is that of nothing (tests/test_layout_kernels.py checks it)
SOURCES = ()
SOURCES_DIGEST = "e3b0c44298fc1c14"


@njit(cache=True, error_model="numpy", nogil=True)
def hermite_many(tp, pp, vp, times, out):
    """out (3, K, U, 3): the position, velocity and acceleration of the plan's Hermite at each
    of the times (K,)."""
    for k in range(times.shape[0]):
        i0, h, x, outside, end = knot(tp, times[k])
        w = basis(x, h)
        for i in range(pp.shape[0]):
            for c in range(3):
                rp, rv, ra = point(pp, vp, i, c, i0, h, outside, end, w)
                out[0, k, i, c], out[1, k, i, c], out[2, k, i, c] = rp, rv, ra


@njit(cache=True, error_model="numpy", nogil=True)
def intervals(tp, pp, vp, out):
    """out (3, U, N - 1, 3): on each interval k of the knots tp (N,), the Hermite's
    acceleration at its start (x = 0: the right-hand limit at knot k), at its end (x = 1: the
    left-hand limit at knot k + 1) and its jerk (constant on the interval)."""
    for k in range(tp.shape[0] - 1):
        h = tp[k + 1] - tp[k]
        w0, w1, wj = basis(0.0, h), basis(1.0, h), jerk_weights(h)
        for i in range(pp.shape[0]):
            for c in range(3):
                out[0, i, k, c] = point(pp, vp, i, c, k, h, False, 0, w0)[2]
                out[1, i, k, c] = point(pp, vp, i, c, k, h, False, 0, w1)[2]
                p0, p1 = pp[i, k, c], pp[i, k + 1, c]
                v0, v1 = vp[i, k, c] * h, vp[i, k + 1, c] * h
                out[2, i, k, c] = wj[0] * p0 + wj[1] * v0 + wj[2] * p1 + wj[3] * v1
