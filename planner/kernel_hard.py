"""The hard constraints of the compiled planner step (``planner.kernel``), scalar, for numba:
``constrain`` (the speed governor, the jerk bound, the clearance's and the box's braking
bounds on the next velocity, the limits of Sec. 2.2.2) and ``integrate`` (Eq. 1 and the
last-resort projection of a position out of the terrain, a zone or the box)."""

from __future__ import annotations

import math

from numba import njit

from . import kmath
from .kernel_geometry import surface_height, zone_nearest
from .kernel_layout import INNER

SAFETY_BAND = 10.0  # m: positions whose predicted gap exceeds floor + this are not re-queried


@njit(**INNER)
def _clip_acc(a, u, a_h, a_v, a_down):
    """Row u of a within the horizontal (a_h) and vertical (a_v up, a_down down) acceleration
    limits, in place (the horizontal part scaled, the vertical one clipped)."""
    h = math.sqrt(a[u, 0] * a[u, 0] + a[u, 1] * a[u, 1])
    s = min(1.0, a_h * (1.0 - 1e-12) / max(h, 1e-12))
    a[u, 0] *= s
    a[u, 1] *= s
    a[u, 2] = min(max(a[u, 2], -a_down), a_v)


@njit(**INNER)
def constrain(prm, p, v, a, gaps, normal, an, vn):
    """5. The governor, the jerk bound and the hard constraints on the command an (U, 3), in
    place; vn (U, 3) scratch."""
    n_u, n_k = p.shape[0], gaps.shape[0]
    dt = prm.dt
    tau, vh_max, vv_max = prm.speed_tau, prm.v_h, prm.v_v
    if prm.gov:
        for u in range(n_u):
            sh = math.sqrt(v[u, 0] * v[u, 0] + v[u, 1] * v[u, 1])
            if sh > 1e-9:
                ux, uy = v[u, 0] / max(sh, 1e-9), v[u, 1] / max(sh, 1e-9)
                along = an[u, 0] * ux + an[u, 1] * uy
                excess = max(along - max((vh_max - sh) / tau, 0.0), 0.0)
                an[u, 0] -= excess * ux
                an[u, 1] -= excess * uy
            an[u, 2] = min(max(an[u, 2], (-vv_max - v[u, 2]) / tau), (vv_max - v[u, 2]) / tau)
    if prm.jerk:
        jd = prm.jerk_max * dt
        for u in range(n_u):
            for j in range(3):
                an[u, j] = a[u, j] + min(max(an[u, j] - a[u, j], -jd), jd)
    brake = 0.5 * min(prm.a_h, prm.a_v, prm.a_down)
    v_top = math.hypot(vh_max, vv_max)
    slack = v_top * v_top / (2.0 * brake) + 2.0 * v_top * dt
    box = False
    for u in range(n_u):
        _clip_acc(an, u, prm.a_h, prm.a_v, prm.a_down)
        for j in range(3):
            vn[u, j] = v[u, j] + dt * an[u, j]
            box = box or p[u, j] - prm.hard.lo[j] < slack or prm.hard.hi[j] - p[u, j] < slack
    for kk in range(n_k):
        for u in range(n_u):
            if gaps[kk, u] - prm.hard.floor < slack:
                allowed = kmath.sqrt(2.0 * brake * max(gaps[kk, u] - prm.hard.floor, 0.0))
                dot = vn[u, 0] * normal[kk, u, 0] + vn[u, 1] * normal[kk, u, 1]
                short = -allowed - (dot + vn[u, 2] * normal[kk, u, 2])
                if short > 0.0:
                    for j in range(3):
                        vn[u, j] = vn[u, j] + short * normal[kk, u, j]
    for u in range(n_u):
        if box:
            for j in range(3):
                up = kmath.sqrt(2.0 * brake * max(prm.hard.hi[j] - p[u, j], 0.0))
                down = kmath.sqrt(2.0 * brake * max(p[u, j] - prm.hard.lo[j], 0.0))
                vn[u, j] = min(max(vn[u, j], -down), up)
        h = math.sqrt(vn[u, 0] * vn[u, 0] + vn[u, 1] * vn[u, 1])
        s = min(1.0, vh_max * (1.0 - 1e-12) / max(h, 1e-12))
        s = min(s, vv_max * (1.0 - 1e-12) / max(abs(vn[u, 2]), 1e-12))
        for j in range(3):
            an[u, j] = (vn[u, j] * s - v[u, j]) / dt
        _clip_acc(an, u, prm.a_h, prm.a_v, prm.a_down)


@njit(**INNER)
def integrate(prm, p, v, an, gaps, fresh, normal, zones, surf, pn, vn, pred, zq, tmp):
    """7. Eq. 1 and the last resort (a position under the clearance floor, in a zone or out of
    the box projected back, its inward velocity removed);
    returns the number of projections."""
    n_u, n_k = p.shape[0], gaps.shape[0]
    dt = prm.dt
    events = 0
    for u in range(n_u):
        for j in range(3):
            pn[u, j] = p[u, j] + dt * v[u, j] + 0.5 * dt * dt * an[u, j]
            vn[u, j] = v[u, j] + dt * an[u, j]
        sx, sy, sz = pn[u, 0] - p[u, 0], pn[u, 1] - p[u, 1], pn[u, 2] - p[u, 2]
        for kk in range(n_k):
            if fresh[kk, u]:
                dn = normal[kk, u, 0] * sx + normal[kk, u, 1] * sy + normal[kk, u, 2] * sz
                pred[kk, u] = gaps[kk, u] + dn
            else:
                pred[kk, u] = gaps[kk, u] - math.sqrt(sx * sx + sy * sy + sz * sz)
        fl = prm.hard.floor
        if pred[0, u] < fl + SAFETY_BAND:
            hs = surface_height(surf, pn[u, 0], pn[u, 1])
            above = pn[u, 2] - hs - prm.hard.clearance
            if above < fl:
                events += 1
                pn[u, 2] += fl - above
                vn[u, 2] = max(vn[u, 2], 0.0)
        near_z = False
        for kk in range(1, n_k):
            near_z = near_z or pred[kk, u] < fl + SAFETY_BAND
        if near_z:
            for kk in range(1, n_k):
                zq[kk, 6] = zone_nearest(zones[kk - 1], pn[u, 0], pn[u, 1], pn[u, 2], tmp)
                for j in range(6):
                    zq[kk, j] = tmp[j]
            for kk in range(1, n_k):
                if zq[kk, 6] < fl:
                    events += 1
                    inward = min(vn[u, 0] * zq[kk, 0] + vn[u, 1] * zq[kk, 1]
                                 + vn[u, 2] * zq[kk, 2], 0.0)  # fmt: skip
                    for j in range(3):
                        pn[u, j] = zq[kk, 3 + j] + fl * zq[kk, j]
                        vn[u, j] -= inward * zq[kk, j]
        out = False
        for j in range(3):
            if pn[u, j] < prm.hard.lo[j] or pn[u, j] > prm.hard.hi[j]:
                out = True
                pn[u, j] = min(max(pn[u, j], prm.hard.lo[j]), prm.hard.hi[j])
                vn[u, j] = 0.0
        if out:
            events += 1
    return events
