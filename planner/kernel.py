"""The numba kernel of ``planner.compiled``: many steps of ``planner.core.run`` in one call.

``steps`` runs the loop of ``planner.core`` (references, proximity, forces, constraints, Eq. 1,
the leader's reference and the slot frame), scalar per UAV and axis, in the numpy path's order
of operations, until it must return to Python: a terrain nearest-point query is due (status
NEED_TERRAIN: ``due`` marks the UAVs; Python answers into the cache and calls again, and the
step is redone from its start with those answers fresh), a progress point (PROGRESS), the end
(DONE: settled, or the last step) or a non-finite acceleration (BAD). The zones' queries and
the terrain's height are closed forms (``planner.kernel_geometry``) and stay inside.

Layout of ``prm`` (float64) and ``ist`` (int64): ``planner.kernel_layout``;
``planner.compiled`` packs them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernel_geometry import advance, band_targets, zone_nearest
from .kernel_hard import constrain, integrate
from .kernel_layout import (
    ARRIVE,
    BAD,
    BADUAV,
    CAP,
    CLEAR,
    DATT,
    DONE,
    DSAFE,
    DSAFEU,
    DT,
    EVENTS,
    EVERY,
    FF,
    FFTAU,
    FSPEED,
    GUIDE,
    INNER,
    K_NEXT,
    KREP,
    KREPU,
    KSE,
    KSW,
    KZ,
    LE,
    LREP,
    LREPU,
    LW,
    NEED_TERRAIN,
    NMAX,
    PROGRESS,
    REACH,
    REACHED,
    RELOC,
    SEP,
    SETTLE,
    SETTLED,
    STATUS,
    TARGET,
    UMAX,
    ZONEQ,
    G,
)  # fmt: skip


@njit(**INNER)
def _magnitude(gap, k, l, d_safe, cap):
    """``fields.repulsion_magnitude`` of one gap."""
    if not gap < d_safe:
        return 0.0
    if cap:
        a = 1.0 / math.sqrt(2.0 * l)
        d = min(max(gap, a), max(d_safe, a))
    else:
        d = min(abs(gap), max(d_safe, 0.0))
    return 2.0 * k * l * d * math.exp(-l * d * d)


# numba keys the cache of ``steps`` on this file alone: this digest of the other kernel files
# (sha256 of kernel_geometry.py, kernel_hard.py and kernel_layout.py, in that order, its first
# 16 hex digits) changes this file whenever they change (tests/test_compiled_planner.py checks it)
SOURCES_DIGEST = "31766c39ff05d2b5"


@njit(**INNER)
def _references(prm, p, frame, lead, slot, zones, coef, grid, raw, wt, moved, ref):
    """1. T*_i of Eq. 8 (raw), the wingmen's targets (wt, moved) and all references (ref)."""
    n_w = slot.shape[0]
    cp, sp = math.cos(frame[0]), math.sin(frame[0])
    ct, st = math.cos(frame[1]), math.sin(frame[1])
    for w in range(n_w):  # p_lead + slot @ R(psi, theta).T (formation.virtual_targets)
        sx, sy, sz = slot[w, 0], slot[w, 1], slot[w, 2]
        raw[w, 0] = p[0, 0] + (sx * (ct * cp) + sy * -sp + sz * (-st * cp))
        raw[w, 1] = p[0, 1] + (sx * (ct * sp) + sy * cp + sz * (-st * sp))
        raw[w, 2] = p[0, 2] + (sx * st + sy * 0.0 + sz * ct)
    if prm[RELOC] != 0.0:
        band_targets(raw, wt, moved, zones, coef, grid, prm[CLEAR], prm[DSAFE], prm)
    else:
        for w in range(n_w):
            moved[w] = 0.0
            for j in range(3):
                wt[w, j] = raw[w, j]
    for j in range(3):
        ref[0, j] = lead[2 + j] if prm[GUIDE] != 0.0 else prm[TARGET + j]
        for w in range(n_w):
            ref[1 + w, j] = wt[w, j]


@njit(**INNER)
def _proximity(prm, p, gap, normal, at, supplied, due, zones, gaps, fresh, tmp):
    """2. planner.proximity: the terrain from Python (-1: a query is due, see ``due``), the
    zones here; returns 1 (a zone was queried) + 2 (some gap is fresh)."""
    n_u, n_k = p.shape[0], gap.shape[0]
    need = False
    for kk in range(n_k):
        for u in range(n_u):
            d2 = 0.0
            for j in range(3):
                d2 += (p[u, j] - at[kk, u, j]) ** 2
            gaps[kk, u] = gap[kk, u] - math.sqrt(d2)
            fresh[kk, u] = False
    for u in range(n_u):
        due[u] = 0
        if supplied[u] != 0:
            fresh[0, u] = True
        elif gaps[0, u] < prm[REACH]:
            due[u] = 1
            need = True
    if need:
        return -1
    for u in range(n_u):
        supplied[u] = 0
    any_zone = False
    for kk in range(1, n_k):
        for u in range(n_u):
            if gaps[kk, u] < prm[REACH]:
                any_zone = True
                d = zone_nearest(zones[kk - 1], p[u, 0], p[u, 1], p[u, 2], tmp)
                gap[kk, u], gaps[kk, u], fresh[kk, u] = d, d, True
                for j in range(3):
                    normal[kk, u, j], at[kk, u, j] = tmp[j], p[u, j]
    any_fresh = False
    for kk in range(n_k):
        for u in range(n_u):
            any_fresh = any_fresh or fresh[kk, u]
    return int(any_zone) + 2 * int(any_fresh)


@njit(**INNER)
def _forces(prm, k, any_fresh, p, v, a, hist, ref, gaps, normal, e, es, fb, near, vel, acc, an):
    """3-4. The references' motion, the potential and additional forces, the command an."""
    n_u, n_k = p.shape[0], gaps.shape[0]
    dt = prm[DT]
    cap, ff = prm[CAP] != 0.0, prm[FF] != 0.0
    blend = dt / (prm[FFTAU] + dt)
    for u in range(n_u):
        for j in range(3):
            last = ref[u, j] if k == 0 else hist[0, u, j]
            before = ref[u, j] if k == 0 else hist[1, u, j]
            acc_fd = (ref[u, j] - 2.0 * last + before) / (dt * dt)
            acc[u, j] = hist[2, u, j] + blend * (acc_fd - hist[2, u, j])
            vel[u, j] = (ref[u, j] - last) / dt + 0.5 * dt * acc[u, j]
            hist[1, u, j], hist[0, u, j], hist[2, u, j] = last, ref[u, j], acc[u, j]
    # 4. the potential force (dynamics.potential_force) and the additional force
    for u in range(n_u):
        r2 = 0.0
        for j in range(3):
            e[u, j] = p[u, j] - ref[u, j]
            r2 += e[u, j] * e[u, j]
        scale = min(1.0, prm[DATT] / max(math.sqrt(r2), 1e-9))
        n2 = 0.0
        for j in range(3):
            es[u, j] = e[u, j] * scale
            fb[u, j] = ref[u, j] - p[u, j]
            n2 += fb[u, j] * fb[u, j]
        nrm = math.sqrt(n2)
        if nrm > 1e-9:
            for j in range(3):
                fb[u, j] = fb[u, j] / max(nrm, 1e-9)
        else:
            fb[u, 0], fb[u, 1], fb[u, 2] = math.cos(u * 2.399963229728653), math.sin(
                u * 2.399963229728653), 0.0  # fmt: skip
    for u in range(n_u):
        rx, ry, rz = 0.0, 0.0, 0.0
        if any_fresh:
            for kk in range(n_k):
                mag = _magnitude(gaps[kk, u], prm[KREP], prm[LREP], prm[DSAFE], cap)
                rx += mag * normal[kk, u, 0]
                ry += mag * normal[kk, u, 1]
                rz += mag * normal[kk, u, 2]
        fx, fy, fz = 0.0, 0.0, 0.0
        nearest = np.inf
        for o in range(n_u):
            if o == u:
                continue
            dx, dy, dz = p[u, 0] - p[o, 0], p[u, 1] - p[o, 1], p[u, 2] - p[o, 2]
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            nearest = min(nearest, dist)
            if u == 0:
                continue  # the leader ignores the wingmen
            mag = _magnitude(dist - prm[SEP], prm[KREPU], prm[LREPU], prm[DSAFEU], cap)
            if dist < 1e-6:  # coincident: along the fallback, the other one the other way
                sign = 1.0 if (u > o or o == 0) else -1.0
                ux, uy, uz = sign * fb[u, 0], sign * fb[u, 1], sign * fb[u, 2]
            else:
                ux, uy, uz = dx / dist, dy / dist, dz / dist
            fx += mag * ux
            fy += mag * uy
            fz += mag * uz
        rep, fu = (rx, ry, rz), (fx, fy, fz)
        near[u] = nearest
        for j in range(3):
            qj = rep[j] + fu[j] + prm[G] * es[u, j]
            w_ = v[u, j] - vel[u, j] if ff else v[u, j]
            us = min(max(-(prm[KSE] * es[u, j] + prm[KSW] * w_), -prm[UMAX]), prm[UMAX])
            uu = us - (prm[LE] * es[u, j] + prm[LW] * w_)
            if ff:
                uu = uu + acc[u, j] + prm[KZ] * vel[u, j]
            an[u, j] = qj + uu - prm[KZ] * v[u, j]


@njit(**INNER)
def _record(prm, k, length, p, v, an, ref, raw, moved, gaps, near, lead, rp, rv, ra, rt, rr, ri):
    """6. The record of step k and the checks: -1 - u for a non-finite acceleration of UAV
    u, else 1 (reached) + 2 (settled)."""
    n_u, n_k = p.shape[0], gaps.shape[0]
    for u in range(n_u):
        infl = False
        for kk in range(n_k):
            infl = infl or gaps[kk, u] < prm[DSAFE]
        if u > 0:
            infl = infl or near[u] - prm[SEP] < prm[DSAFEU] or moved[u - 1] != 0.0
        ri[k, u] = infl
        for j in range(3):
            rp[k, u, j], rv[k, u, j], ra[k, u, j] = p[u, j], v[u, j], an[u, j]
            rt[k, u, j] = ref[u, j]
            rr[k, u, j] = ref[0, j] if u == 0 else raw[u - 1, j]
    for u in range(n_u):
        for j in range(3):
            if not math.isfinite(an[u, j]):
                return -1 - u
    d2 = 0.0
    for j in range(3):
        d2 += (p[0, j] - prm[TARGET + j]) ** 2
    reached = math.sqrt(d2) <= prm[ARRIVE]
    settled = reached and (prm[GUIDE] == 0.0 or lead[0] >= length - 1e-9)
    for u in range(n_u):
        sv = math.sqrt(v[u, 0] * v[u, 0] + v[u, 1] * v[u, 1] + v[u, 2] * v[u, 2])
        settled = settled and sv < prm[SETTLE]
    return int(reached) + 2 * int(settled)


@njit(cache=True, error_model="numpy")
def steps(prm, ist, p, v, a, frame, lead, hist, gap, normal, at, supplied, due, slot, zones,
          coef, grid, gs, gc, gcap, gtan, gpts, rp, rv, ra, rt, rr, ri):  # fmt: skip
    """Run steps from ist[K_NEXT] until a return is needed; see the module's docstring.

    State (updated in place): p, v, a (U, 3); frame [psi, theta]; lead [s, speed, point (3),
    tangent (3)]; hist (3, U, 3) the last two references and the low-passed acceleration;
    the proximity cache gap (K, U), normal (K, U, 3), at (K, U, 3); supplied (U,) the
    terrain answers just written by Python. Records rp, rv, ra, rt, rr (N, U, 3), ri (N, U).
    """
    n_u, n_w, n_k = p.shape[0], slot.shape[0], gap.shape[0]
    n_max, every = int(prm[NMAX]), int(prm[EVERY])
    ref, raw, wt = np.empty((n_u, 3)), np.empty((n_w, 3)), np.empty((n_w, 3))
    moved, vel, acc = np.zeros(n_w), np.empty((n_u, 3)), np.empty((n_u, 3))
    e, es, an = np.empty((n_u, 3)), np.empty((n_u, 3)), np.empty((n_u, 3))
    vn, pn, fb, near = np.empty((n_u, 3)), np.empty((n_u, 3)), np.empty((n_u, 3)), np.empty(n_u)
    gaps, fresh, pred = np.empty((n_k, n_u)), np.zeros((n_k, n_u), np.bool_), np.empty((n_k, n_u))
    tmp, zq = np.empty(6), np.empty((n_k, 7))
    length = gs[gs.shape[0] - 1]
    k = ist[K_NEXT]
    while k < n_max:
        _references(prm, p, frame, lead, slot, zones, coef, grid, raw, wt, moved, ref)
        flags = _proximity(prm, p, gap, normal, at, supplied, due, zones, gaps, fresh, tmp)
        if flags < 0:
            ist[K_NEXT], ist[STATUS] = k, NEED_TERRAIN
            return
        ist[ZONEQ] += flags & 1
        _forces(prm, k, flags >= 2, p, v, a, hist, ref, gaps, normal, e, es, fb, near, vel, acc, an)
        constrain(prm, p, v, a, gaps, normal, an, vn)
        got = _record(prm, k, length, p, v, an, ref, raw, moved, gaps, near, lead, rp, rv, ra, rt,
                      rr, ri)  # fmt: skip
        if got < 0:
            ist[K_NEXT], ist[STATUS], ist[BADUAV] = k, BAD, -1 - got
            return
        if got >= 2 or k == n_max - 1:
            ist[K_NEXT], ist[STATUS] = k + 1, DONE
            ist[REACHED], ist[SETTLED] = got & 1, got >> 1
            return
        ist[EVENTS] += integrate(prm, p, v, an, gaps, fresh, normal, zones, coef, grid, pn, vn,
                                  pred, zq, tmp)  # fmt: skip
        if prm[GUIDE] != 0.0:
            advance(prm, p, e, ref, moved, frame, lead, gs, gc, gcap, gtan, gpts, tmp)
        for u in range(n_u):
            for j in range(3):
                p[u, j], v[u, j], a[u, j] = pn[u, j], vn[u, j], an[u, j]
        sv = math.sqrt(v[0, 0] * v[0, 0] + v[0, 1] * v[0, 1] + v[0, 2] * v[0, 2])
        if not sv < prm[FSPEED]:  # formation.along_velocity
            frame[0] = math.atan2(v[0, 1], v[0, 0])
            th = math.atan2(v[0, 2], math.hypot(v[0, 0], v[0, 1]))
            frame[1] = max(-math.pi / 2.0, min(math.pi / 2.0, th))
        k += 1
        if every > 0 and (k - 1) % every == 0:
            ist[K_NEXT], ist[STATUS] = k, PROGRESS
            return
    ist[K_NEXT], ist[STATUS] = k, DONE
