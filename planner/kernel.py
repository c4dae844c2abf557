"""The planner's time loop, compiled (numba): many steps in one call (``planner.compiled``).

``steps`` runs the loop (references, proximity, forces, constraints, Eq. 1, the leader's
reference and the slot frame), scalar per UAV and axis, until it must return to Python: a
terrain nearest-point query is due (status NEED_TERRAIN: ``due`` marks the UAVs; Python answers into the cache and calls again, and the
step is redone from its start with those answers fresh), a progress point (PROGRESS), the end
(DONE: settled, or the last step) or a non-finite acceleration (BAD). The zones' queries and
the terrain's height are closed forms (``planner.kernel_geometry``) and stay inside.

Every method and remedy runs here: the paper's gain schedule (``planner.kernel_paper``), the
arm folding of ``fold_arms`` (``planner.kernel_fold``), the slot frame with or without
``frame_smoothing`` (``planner.kernel_frame``). The records and ``ist`` (int64):
``planner.kernel_layout``; ``planner.compiled`` builds them. The reference of every kernel is
its own source run with numba's JIT disabled (the tests).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import kmath
from .kernel_fold import FOLD_STEPS, fold_arms, follow_fold, place_targets
from .kernel_frame import advance, along_velocity, follow_leader, rotation, start, virtual_targets
from .kernel_geometry import band_targets, zone_nearest
from .kernel_hard import constrain, integrate
from .kernel_layout import (
    BAD,
    BADUAV,
    DONE,
    EVENTS,
    INIT,
    INNER,
    K_NEXT,
    NEED_TERRAIN,
    PROGRESS,
    REACHED,
    SETTLED,
    STATUS,
    ZONEQ,
)
from .kernel_paper import scheduled_force

GOLDEN = 2.399963229728653  # rad, the golden angle: a distinct fallback direction per UAV


@njit(**INNER)
def _slot_pairs(prm, slot, out):
    """slot_equilibrium's table, once a call: out (U, U, 2) each pair's designed distance (their
    slots' distance, 0 the leader) and the UAVs' repulsion at it."""
    for u in range(out.shape[0]):
        for o in range(out.shape[1]):
            d2 = 0.0
            for j in range(3):
                a = slot[u - 1, j] if u > 0 else 0.0
                b = slot[o - 1, j] if o > 0 else 0.0
                d2 += (a - b) * (a - b)
            far = math.sqrt(d2)
            out[u, o, 0] = far
            out[u, o, 1] = _magnitude(far - prm.separation, prm.k_rep_uav, prm.l_rep_uav,
                                      prm.d_safe_uav, prm.cap)  # fmt: skip


@njit(**INNER)
def _magnitude(gap, k, l, d_safe, cap):
    """|F| (m/s^2) of the exponential repulsion at one gap (Sec. 3.3): 2 k l d exp(-l d^2),
    0 from d_safe on; with ``cap`` (repulsion_cap) held at its peak below A = 1 / sqrt(2 l)."""
    if not gap < d_safe:
        return 0.0
    if cap:
        a = 1.0 / kmath.sqrt(2.0 * l)
        d = min(max(gap, a), max(d_safe, a))
    else:
        d = min(abs(gap), max(d_safe, 0.0))
    return 2.0 * k * l * d * kmath.exp(-l * d * d)


# numba keys the cache of ``steps`` on this file alone: this digest of the other files its code
# comes from (sha256 of SOURCES, in that order, its first 16 hex digits) changes this file
# whenever they change (tests/test_compiled_planner.py checks it)
SOURCES = (
    "planner/kernel_fold.py",
    "planner/kernel_frame.py",
    "planner/kernel_geometry.py",
    "planner/kernel_hard.py",
    "planner/kernel_layout.py",
    "planner/kernel_paper.py",
    "planner/kmath.py",
    "terrain/heightfield.py",
    "terrain/zones.py",
)
SOURCES_DIGEST = "6e8616225b02a4e5"


@njit(**INNER)
def _copy(src, dst):
    """dst[:, :] = src, element by element (a slice assignment compiles numba's broadcasting
    and its error messages: about 2 s of the cold JIT)."""
    for r in range(src.shape[0]):
        for c in range(src.shape[1]):
            dst[r, c] = src[r, c]


@njit(**INNER)
def _references(prm, p, frame, fold, lead, arms, zones, surf, rot, want, cand, gap, fold_next,
                pts, raw, wt, moved, ref, fold_on=True):  # fmt: skip
    """1. T*_i of Eq. 8 (raw), the wingmen's targets (wt, moved) and all references (ref); with
    fold_arms the fold after this step into fold_next (the state keeps the fold before it: a
    step is redone after a terrain query). Scratch: rot, want, cand, gap, pts."""
    slot = arms.slot
    n_w = slot.shape[0]
    rotation(frame[0], frame[1], rot)
    virtual_targets(p[0], slot, rot, raw)
    folded = False
    if fold_on is not None:  # None: no fold in this mission, its code not compiled (SPECIALISED)
        if prm.fold:
            fold_arms(arms, zones, p[0], rot, prm.target_margin, fold[0], want, cand, gap)
            _copy(fold, fold_next)
            follow_fold(fold_next, want, arms, prm.dt)
            place_targets(prm, arms, zones, surf, p[0], rot, fold_next, raw, pts, wt, moved)
            folded = True
    if folded:
        pass
    elif prm.reloc:
        band_targets(raw, wt, moved, zones, surf, prm.hard.clearance, prm.reloc_band,
                     prm.space_lo, prm.space_hi)  # fmt: skip
    else:
        for w in range(n_w):
            moved[w] = 0.0
            for j in range(3):
                wt[w, j] = raw[w, j]
    for j in range(3):
        ref[0, j] = lead[2 + j] if prm.guide else prm.target[j]
        for w in range(n_w):
            ref[1 + w, j] = wt[w, j]


@njit(**INNER)
def _proximity(prm, p, gap, normal, at, supplied, due, zones, gaps, fresh, tmp):
    """2. The obstacles' gaps (``planner.compiled``'s bounds): the terrain from Python (-1: a query is due, see ``due``), the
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
        elif gaps[0, u] < prm.d_safe:
            due[u] = 1
            need = True
    if need:
        return -1
    for u in range(n_u):
        supplied[u] = 0
    any_zone = False
    for kk in range(1, n_k):
        for u in range(n_u):
            if gaps[kk, u] < prm.d_safe:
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
def _forces(prm, k, any_fresh, p, v, hist, ref, gaps, fresh, normal, e, es, fb, near, vel, acc,
            qa, wa, an, pairs, paper=True):  # fmt: skip
    """3-4. The references' motion, the potential and additional forces, the command an: with
    frozen_gain the frozen Riccati gain, else the paper's G(k) (``kernel_paper``). With
    goal_aware the obstacles' repulsion on a UAV is scaled by min(1, |p - r| / goal_radius)^2
    (Ge and Cui 2000: it vanishes at the UAV's own reference r, a point the planner chose clear
    of the obstacles: the guide point, T, or the wingman's target moved out of them). With
    slot_equilibrium a pair's repulsion is less its value at the pair's designed distance (the
    slots' distance; ``pairs``, ``_slot_pairs``) and 0 beyond it: the slots are the field's
    equilibrium."""
    n_u, n_k = p.shape[0], gaps.shape[0]
    dt = prm.dt
    cap, ff = prm.cap, prm.ff
    blend = dt / (prm.ff_tau + dt)
    for u in range(n_u):
        for j in range(3):
            last = ref[u, j] if k == 0 else hist[0, u, j]
            before = ref[u, j] if k == 0 else hist[1, u, j]
            acc_fd = (ref[u, j] - 2.0 * last + before) / (dt * dt)
            acc[u, j] = hist[2, u, j] + blend * (acc_fd - hist[2, u, j])
            vel[u, j] = (ref[u, j] - last) / dt + 0.5 * dt * acc[u, j]
            hist[1, u, j], hist[0, u, j], hist[2, u, j] = last, ref[u, j], acc[u, j]
    # 4. the potential force and the additional force
    for u in range(n_u):
        r2 = 0.0
        for j in range(3):
            e[u, j] = p[u, j] - ref[u, j]
            r2 += e[u, j] * e[u, j]
        scale = min(1.0, prm.d_att / max(math.sqrt(r2), 1e-9))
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
            fb[u, 0], fb[u, 1], fb[u, 2] = math.cos(u * GOLDEN), math.sin(u * GOLDEN), 0.0  # fmt: skip
    for u in range(n_u):
        rx, ry, rz = 0.0, 0.0, 0.0
        if any_fresh:
            near_goal = 1.0
            if prm.goal:  # goal_aware: the obstacles' repulsion fades within goal_radius of r
                rho = math.sqrt(e[u, 0] * e[u, 0] + e[u, 1] * e[u, 1] + e[u, 2] * e[u, 2])
                near_goal = min(rho / prm.goal_radius, 1.0) ** 2
            for kk in range(n_k):
                mag = near_goal * _magnitude(gaps[kk, u], prm.k_rep, prm.l_rep, prm.d_safe, cap)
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
            mag = _magnitude(
                dist - prm.separation, prm.k_rep_uav, prm.l_rep_uav, prm.d_safe_uav, cap
            )
            if prm.slot_eq:
                mag = max(mag - pairs[u, o, 1], 0.0) if dist < pairs[u, o, 0] else 0.0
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
            qj = rep[j] + fu[j] + prm.gains.g * es[u, j]
            w_ = v[u, j] - vel[u, j] if ff else v[u, j]
            if not prm.frozen:
                qa[u, j], wa[u, j] = qj, w_
                continue
            us = min(max(-(prm.gains.ks_e * es[u, j] + prm.gains.ks_w * w_), -prm.u_max), prm.u_max)
            uu = us - (prm.gains.l_e * es[u, j] + prm.gains.l_w * w_)
            if ff:
                uu = uu + acc[u, j] + prm.kz * vel[u, j]
            an[u, j] = qj + uu - prm.kz * v[u, j]
    if paper is not None:  # None: the frozen gain only, the paper's not compiled (SPECIALISED)
        if not prm.frozen:
            scheduled_force(prm, qa, e, wa, p, gaps, normal, fresh, an)
            for u in range(n_u):
                for j in range(3):
                    an[u, j] = qa[u, j] + an[u, j] - prm.kz * v[u, j]


@njit(**INNER)
def _record(prm, k, length, p, v, an, ref, raw, moved, gaps, near, lead, rp, rv, ra, rt, rr, ri):
    """6. The record of step k and the checks: -1 - u for a non-finite acceleration of UAV
    u, else 1 (reached) + 2 (settled)."""
    n_u, n_k = p.shape[0], gaps.shape[0]
    for u in range(n_u):
        infl = False
        for kk in range(n_k):
            infl = infl or gaps[kk, u] < prm.d_safe
        if u > 0:
            infl = infl or near[u] - prm.separation < prm.d_safe_uav or moved[u - 1] != 0.0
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
        d2 += (p[0, j] - prm.target[j]) ** 2
    reached = math.sqrt(d2) <= prm.arrive_tol
    settled = reached and (not prm.guide or lead[0] >= length - 1e-9)
    for u in range(n_u):
        sv = math.sqrt(v[u, 0] * v[u, 0] + v[u, 1] * v[u, 1] + v[u, 2] * v[u, 2])
        settled = settled and sv < prm.settle_speed
    return int(reached) + 2 * int(settled)


@njit(cache=True, error_model="numpy")
def steps(prm, ist, p, v, a, frame, lead, fold, hist, gap, normal, at, supplied, due, arms, zones,
          surf, guide, rp, rv, ra, rt, rr, ri, paper=True, fold_on=True, smooth_on=True):  # fmt: skip
    """Run steps from ist[K_NEXT] until a return is needed; see the module's docstring.

    prm: ``kernel_layout.StepParams``; arms, surf, guide: ``steering.ArmRecord``,
    ``terrain.heightfield.SurfaceRecord``, ``guide.GuideRecord``; zones (Z, 6)
    (``terrain.zones.solid_table``). State (updated in place; the first call, ist[INIT] = 0,
    sets frame, lead and fold): p, v, a (U, 3); frame [psi, theta, psi_rate, theta_rate]; lead
    [s, speed, point (3), tangent (3)]; fold (2, A) the arms' half-angles and rates; hist
    (3, U, 3) the last two references and the low-passed acceleration; the proximity cache gap
    (K, U), normal (K, U, 3), at (K, U, 3); supplied (U,) the terrain answers just written by
    Python. Records rp, rv, ra, rt, rr (N, U, 3), ri (N, U).
    """
    n_u, n_w, n_k, n_a = p.shape[0], arms.slot.shape[0], gap.shape[0], fold.shape[1]
    n_max, every = prm.n_max, prm.every
    ref, raw, wt = np.empty((n_u, 3)), np.empty((n_w, 3)), np.empty((n_w, 3))
    moved, vel, acc = np.zeros(n_w), np.empty((n_u, 3)), np.empty((n_u, 3))
    e, es, an = np.empty((n_u, 3)), np.empty((n_u, 3)), np.empty((n_u, 3))
    vn, pn, fb, near = np.empty((n_u, 3)), np.empty((n_u, 3)), np.empty((n_u, 3)), np.empty(n_u)
    gaps, fresh, pred = np.empty((n_k, n_u)), np.zeros((n_k, n_u), np.bool_), np.empty((n_k, n_u))
    tmp, zq, qa, wa = np.empty(6), np.empty((n_k, 7)), np.empty((n_u, 3)), np.empty((n_u, 3))
    rot, pts, want, fold_next = (
        np.empty((3, 3)),
        np.empty((n_w, 3)),
        np.empty(n_a),
        np.empty_like(fold),
    )
    _copy(fold, fold_next)
    cand, cgap = np.empty(FOLD_STEPS + 1), np.empty(FOLD_STEPS + 1)
    pairs = np.empty((n_u, n_u, 2))
    _slot_pairs(prm, arms.slot, pairs)
    length = guide.s[guide.s.shape[0] - 1]
    if ist[INIT] == 0:
        start(prm, lead, frame, guide, tmp)
        for c in range(fold.shape[1]):
            fold[0, c], fold[1, c] = arms.own[c], 0.0
        ist[INIT] = 1
    k = ist[K_NEXT]
    while k < n_max:
        _references(prm, p, frame, fold, lead, arms, zones, surf, rot, want, cand, cgap, fold_next,
                    pts, raw, wt, moved, ref, fold_on)  # fmt: skip
        flags = _proximity(prm, p, gap, normal, at, supplied, due, zones, gaps, fresh, tmp)
        if flags < 0:
            ist[K_NEXT], ist[STATUS] = k, NEED_TERRAIN
            return
        ist[ZONEQ] += flags & 1
        _forces(prm, k, flags >= 2, p, v, hist, ref, gaps, fresh, normal, e, es, fb, near, vel,
                acc, qa, wa, an, pairs, paper)  # fmt: skip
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
        ist[EVENTS] += integrate(prm, p, v, an, gaps, fresh, normal, zones, surf, pn, vn, pred,
                                  zq, tmp)  # fmt: skip
        if prm.guide:
            advance(prm, p, e, ref, moved, frame, lead, guide, tmp)
        for u in range(n_u):
            for j in range(3):
                p[u, j], v[u, j], a[u, j] = pn[u, j], vn[u, j], an[u, j]
        if prm.fold:
            _copy(fold_next, fold)
        smoothed = False
        if smooth_on is not None:  # None: no frame smoothing, its code not compiled (SPECIALISED)
            if prm.smooth and prm.guide:
                follow_leader(frame, v[0, 0], v[0, 1], v[0, 2], lead[5:8], prm.dt, prm.frame, tmp)
                smoothed = True
            elif prm.smooth:
                follow_leader(frame, v[0, 0], v[0, 1], v[0, 2], prm.heading, prm.dt, prm.frame,
                              tmp)  # fmt: skip
                smoothed = True
        if not smoothed:
            along_velocity(frame, v[0, 0], v[0, 1], v[0, 2], prm.frame_speed_min)
        k += 1
        if every > 0 and (k - 1) % every == 0:
            ist[K_NEXT], ist[STATUS] = k, PROGRESS
            return
    ist[K_NEXT], ist[STATUS] = k, DONE
