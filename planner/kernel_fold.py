"""The wingmen's targets with ``[planner] fold_arms`` (Remark 1), compiled (``planner.kernel``).

An arm of the V that would cut into a weather cylinder folds back toward the leader's wake
(``fold_arms``: the angle each arm wants; ``follow_fold``: a second-order follower toward it),
then the folded targets are pushed out of the domes, above the terrain and into the box
(``place_targets``). ``planner.targets`` explains the choices; the arms are a
``planner.steering.ArmRecord``, the fold state ``fold`` (2, A): each arm's half-angle from the
backward axis (rad) and its rate (rad/s).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernel_geometry import MOVED_TOL, SOFT_WIDTH, push_out_of_domes, soft_floor, surface_height
from .kernel_layout import INNER

# The fold search is a numerical method, not a tuning: it tests FOLD_STEPS + 1 candidate angles
# from the farthest fold to the arm's own (5 deg apart for the default herringbone's 90 deg
# range) and interpolates the clearance between them, so the answer moves continuously however
# coarse the candidates; each candidate arm is sampled at FOLD_SAMPLES points (17 m apart on a
# 400 m arm), well under the 100 m of the default target margin, so a sampled arm cannot pass a
# cylinder unseen.
FOLD_STEPS = 18  # candidate fold angles between the arm's own and the farthest fold
FOLD_SAMPLES = 24  # samples along each candidate arm
# An arm starts at the leader, so near a cylinder it can never keep more than the leader's own
# gap: it is clear at LEADER_GAP_SHARE of that gap when this is less than the margin (below 1,
# so that the arm's points next to the leader, whose gaps are about the leader's, stay clear).
LEADER_GAP_SHARE = 0.9


@njit(**INNER)
def cylinder_distance(zone, x, y, z):
    """The signed distance (m, negative inside) of (x, y, z) to a cylinder row of ``zones``."""
    mid, half = 0.5 * (zone[3] + zone[5]), 0.5 * (zone[5] - zone[3])
    wx, wy, t = x - zone[1], y - zone[2], z - mid
    dr = math.sqrt(wx * wx + wy * wy) - zone[4]
    dz = abs(t) - half
    if dr <= 0.0 and dz <= 0.0:
        return max(dr, dz)
    return math.sqrt(max(dr, 0.0) ** 2 + max(dz, 0.0) ** 2)


@njit(**INNER)
def _nearest_cylinder(zones, x, y, z):
    """The least signed distance of (x, y, z) to the cylinders (inf without any)."""
    out = np.inf
    for c in range(zones.shape[0]):
        if zones[c, 0] != 0.0:
            out = min(out, cylinder_distance(zones[c], x, y, z))
    return out


@njit(**INNER)
def _may_cross(zones, p0, ex, ey, ez, margin):
    """Whether the segment p0 -> (ex, ey, ez) may pass within margin of a cylinder (its
    horizontal projection within radius + margin of the axis, its heights overlapping)."""
    dx, dy = ex - p0[0], ey - p0[1]
    for c in range(zones.shape[0]):
        if zones[c, 0] == 0.0:
            continue
        cx, cy = zones[c, 1] - p0[0], zones[c, 2] - p0[1]
        f = min(max((cx * dx + cy * dy) / max(dx * dx + dy * dy, 1e-12), 0.0), 1.0)
        hx, hy = cx - f * dx, cy - f * dy
        horiz = math.sqrt(hx * hx + hy * hy) < zones[c, 4] + margin
        vert = max(p0[2], ez) > zones[c, 3] - margin and min(p0[2], ez) < zones[c, 5] + margin
        if horiz and vert:
            return True
    return False


@njit(**INNER)
def _interp(x, xp, fp):
    """``np.interp(x, xp, fp)`` for x within [xp[0], xp[-1]]."""
    n = xp.shape[0]
    j = 0
    while j + 1 < n and xp[j + 1] <= x:
        j += 1
    if j >= n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    res = slope * (x - xp[j]) + fp[j]
    if math.isnan(res):
        res = slope * (x - xp[j + 1]) + fp[j + 1]
        if math.isnan(res) and fp[j] == fp[j + 1]:
            res = fp[j]
    return res


@njit(**INNER)
def _zero_crossing(a0, m0, a1, m1):
    """The angle between a0 and a1 where the margin, linear between m0 and m1, is 0."""
    if m0 == m1:
        return a0 if m0 >= 0.0 else a1
    w = min(max(m0 / (m0 - m1), 0.0), 1.0)
    return a0 + w * (a1 - a0)


@njit(**INNER)
def fold_one_arm(cand, margin, now):
    """The fold of one arm: candidates ascending (J+1,), their clearance margin (>= 0 clear).
    A clear arm opens up to the top of its clear interval; a blocked one folds to the nearest
    clear angle below, or above if there is none below; it never jumps a blocked interval."""
    n = cand.shape[0]
    now = min(max(now, cand[0]), cand[n - 1])
    m_now = _interp(now, cand, margin)
    j = 0
    while j < n and cand[j] <= now:
        j += 1
    j = min(max(j, 1), n - 1)
    if m_now >= 0.0:
        for k in range(j, n):
            if margin[k] < 0.0:
                lo_a, lo_m = (cand[k - 1], margin[k - 1]) if k - 1 >= j else (now, m_now)
                return _zero_crossing(lo_a, lo_m, cand[k], margin[k])
        return cand[n - 1]
    for k in range(j - 1, -1, -1):
        if margin[k] >= 0.0:
            hi_a, hi_m = (cand[k + 1], margin[k + 1]) if k + 1 < j else (now, m_now)
            return _zero_crossing(cand[k], margin[k], hi_a, hi_m)
    for k in range(j, n):
        if margin[k] >= 0.0:
            lo_a, lo_m = (cand[k - 1], margin[k - 1]) if k - 1 >= j else (now, m_now)
            return _zero_crossing(lo_a, lo_m, cand[k], margin[k])
    return cand[0]


@njit(**INNER)
def fold_arms(arms, zones, p0, rot, margin, current, want, cand, gap):
    """want (A,) rad: the half-angle each arm should fold to, from its current (A,) one: clear
    when it keeps ``margin`` (or LEADER_GAP_SHARE of the leader's own gap, if smaller) from
    every cylinder, the arm being the segment from the leader p0 (3,) to its outermost slot
    rotated by rot (3, 3). Scratch: cand, gap (FOLD_STEPS + 1,)."""
    n_arm = arms.own.shape[0]
    same = True
    crosses = False
    for a in range(n_arm):
        same = same and current[a] == arms.own[a]
        s = arms.slot[arms.outer[a]]
        e0 = p0[0] + (s[0] * rot[0, 0] + s[1] * rot[0, 1] + s[2] * rot[0, 2])
        e1 = p0[1] + (s[0] * rot[1, 0] + s[1] * rot[1, 1] + s[2] * rot[1, 2])
        e2 = p0[2] + (s[0] * rot[2, 0] + s[1] * rot[2, 1] + s[2] * rot[2, 2])
        crosses = crosses or _may_cross(zones, p0, e0, e1, e2, margin)
    lead_gap = _nearest_cylinder(zones, p0[0], p0[1], p0[2])
    if (same and not crosses) or lead_gap == np.inf:
        for a in range(n_arm):
            want[a] = arms.own[a]
        return
    thr = min(margin, LEADER_GAP_SHARE * lead_gap)
    for a in range(n_arm):
        s = arms.slot[arms.outer[a]]
        low = min(arms.fold_min, arms.own[a])
        r, side = math.hypot(s[0], s[1]), -1.0 if s[1] < 0.0 else 1.0
        for i in range(FOLD_STEPS + 1):
            frac = 1.0 if i == FOLD_STEPS else i * (1.0 / FOLD_STEPS)
            cand[i] = low + frac * (arms.own[a] - low)
            ax, ay, az = -r * math.cos(cand[i]), side * r * math.sin(cand[i]), s[2]
            best = np.inf
            for m in range(1, FOLD_SAMPLES + 1):
                f = 1.0 if m == FOLD_SAMPLES else m * (1.0 / FOLD_SAMPLES)
                qx = p0[0] + f * (ax * rot[0, 0] + ay * rot[0, 1] + az * rot[0, 2])
                qy = p0[1] + f * (ax * rot[1, 0] + ay * rot[1, 1] + az * rot[1, 2])
                qz = p0[2] + f * (ax * rot[2, 0] + ay * rot[2, 1] + az * rot[2, 2])
                best = min(best, _nearest_cylinder(zones, qx, qy, qz))
            gap[i] = best - thr
        want[a] = fold_one_arm(cand, gap, current[a])


@njit(**INNER)
def follow_fold(fold, want, arms, dt):
    """One step of the critically damped follower (bandwidth omega) of the fold (2, A) toward
    want (A,); each arm's tip moves with at most tip_speed and tip_accel. Once the arms want
    their own angles and have settled within 1e-6 rad (and rad/s) of them, they are set there."""
    n_arm = want.shape[0]
    settled = True
    for a in range(n_arm):
        length, omega = arms.length[a], arms.omega
        acc = omega**2 * (want[a] - fold[0, a]) - 2.0 * omega * fold[1, a]
        acc = min(max(acc, -arms.tip_accel / length), arms.tip_accel / length)
        rate = min(max(fold[1, a] + dt * acc, -arms.tip_speed / length), arms.tip_speed / length)
        fold[0, a], fold[1, a] = fold[0, a] + dt * rate, rate
        settled = (settled and want[a] == arms.own[a] and abs(fold[0, a] - arms.own[a]) < 1e-6
                   and abs(rate) < 1e-6)  # fmt: skip
    if settled:
        for a in range(n_arm):
            fold[0, a], fold[1, a] = arms.own[a], 0.0


@njit(**INNER)
def place_targets(prm, arms, zones, surf, p0, rot, fold, raw, pts, out, moved):
    """The targets (W, 3) into out of the folded slots (fold (2, A)) at the leader p0: pushed
    out of the domes, above terrain + clearance + target_margin, into the box less its margin
    (soft_floor, so the target and its velocity stay continuous); moved (W,) 0/1 where a
    target differs from T*_i (raw) by more than MOVED_TOL."""
    n_w = raw.shape[0]
    same = True
    for a in range(arms.own.shape[0]):
        same = same and fold[0, a] == arms.own[a]
    for w in range(n_w):
        s = arms.slot[w]
        sx, sy, sz = s[0], s[1], s[2]
        if not same:
            phi = fold[0, arms.arm_of[w]]
            r, side = math.hypot(sx, sy), -1.0 if sy < 0.0 else 1.0
            sx, sy = -r * math.cos(phi), side * r * math.sin(phi)
        for j in range(3):
            pts[w, j] = p0[j] + (sx * rot[j, 0] + sy * rot[j, 1] + sz * rot[j, 2])
    margin = prm.target_margin
    push_out_of_domes(pts, out, zones, margin)
    low = False
    for w in range(n_w):
        moved[w] = surface_height(surf, out[w, 0], out[w, 1]) + prm.hard.clearance + margin
        low = low or out[w, 2] - moved[w] < SOFT_WIDTH
    if low:
        for w in range(n_w):
            out[w, 2] = moved[w] + soft_floor(out[w, 2] - moved[w], 0.0, SOFT_WIDTH)
    box = False
    for w in range(n_w):
        for j in range(3):
            box = box or out[w, j] - prm.space_lo[j] < SOFT_WIDTH
            box = box or prm.space_hi[j] - out[w, j] < SOFT_WIDTH
    for w in range(n_w):
        d2 = 0.0
        for j in range(3):
            if box:
                x = soft_floor(out[w, j], prm.space_lo[j], SOFT_WIDTH)
                out[w, j] = -soft_floor(-x, -prm.space_hi[j], SOFT_WIDTH)
            d2 += (out[w, j] - raw[w, j]) ** 2
        moved[w] = 1.0 if math.sqrt(d2) > MOVED_TOL else 0.0
