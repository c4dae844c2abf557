"""The slot frame and the leader's reference of the compiled planner step (``planner.kernel``).

The frame (the virtual velocity rigid body, Eqs. 5-7; ``planner.formation``) is the state
``frame`` = [psi, theta, psi_rate, theta_rate] (rad, rad/s): along the leader's velocity as
Eqs. 5-8 have it (``along_velocity``), or with ``frame_smoothing`` following the leader's
direction of flight with a bounded rate and angular acceleration (``follow_leader``). The
leader's reference on the guide path is ``lead`` = [s, speed, point (3), tangent (3)]
(``advance``, ``planner.steering`` for the rationale).
"""

from __future__ import annotations

import math

from numba import njit

from . import kmath
from .kernel_geometry import guide_at
from .kernel_layout import INNER

# The share of the braking curve the commanded rate follows: the rate reaches the curve only
# in steps of accel_max dt, so a command on the curve itself would brake a step late and
# overshoot; 0.8 leaves a fifth of the rate as headroom (a numerical margin, not a tuning).
BRAKING_SHARE = 0.8


@njit(**INNER)
def wrap_angle(a):
    """a (rad) wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(**INNER)
def rotation(psi, theta, rot):
    """rot (3, 3) = R(psi, theta) of Eqs. 5-7: its columns the slot frame's x, y, z axes in
    world ENU (x along the direction (psi, theta), y horizontal: no roll, z up)."""
    cp, sp = math.cos(psi), math.sin(psi)
    ct, st = math.cos(theta), math.sin(theta)
    rot[0, 0], rot[0, 1], rot[0, 2] = ct * cp, -sp, -st * cp
    rot[1, 0], rot[1, 1], rot[1, 2] = ct * sp, cp, -st * sp
    rot[2, 0], rot[2, 1], rot[2, 2] = st, 0.0, ct


@njit(**INNER)
def virtual_targets(p0, slot, rot, raw):
    """Eq. 8: the virtual targets raw (W, 3) = p0 + slot @ rot.T of the slots (W, 3) about the
    leader p0 (3,) in the frame rot (``rotation``)."""
    for w in range(slot.shape[0]):
        sx, sy, sz = slot[w, 0], slot[w, 1], slot[w, 2]
        for j in range(3):
            raw[w, j] = p0[j] + (sx * rot[j, 0] + sy * rot[j, 1] + sz * rot[j, 2])


@njit(**INNER)
def angles_of(dx, dy, dz, theta_max, frame):
    """frame[0:2] = (psi, theta) rad of the direction (dx, dy, dz), theta within +-theta_max."""
    frame[0] = math.atan2(dy, dx)
    theta = math.atan2(dz, math.hypot(dx, dy))
    frame[1] = max(-theta_max, min(theta_max, theta))


@njit(**INNER)
def along_velocity(frame, vx, vy, vz, speed_min):
    """Eqs. 5-8: the frame along the leader's velocity; below speed_min m/s it holds."""
    sv = math.sqrt(vx * vx + vy * vy + vz * vz)
    if not sv < speed_min:
        angles_of(vx, vy, vz, math.pi / 2.0, frame)


@njit(**INNER)
def _follow_angle(ang, rate, d, dt, lim):
    """One angle's step toward the desired one, d = desired - ang (wrapped): the commanded rate
    is BRAKING_SHARE of the braking curve, within rate_max and |d| / tau."""
    brake = BRAKING_SHARE * kmath.sqrt(2.0 * lim.accel_max * abs(d))
    cmd = math.copysign(min(lim.rate_max, brake, abs(d) / lim.tau), d)
    rate = rate + max(-lim.accel_max * dt, min(lim.accel_max * dt, cmd - rate))
    rate = max(-lim.rate_max, min(lim.rate_max, rate))
    return ang + rate * dt, rate


@njit(**INNER)
def follow_leader(frame, vx, vy, vz, tangent, dt, lim, tmp):
    """``frame_smoothing``: one step toward the direction v + max(0, v0 - |v|) t (t the
    tangent (3,) of the leader's reference), its inclination within +-theta_max, with
    |rate| <= rate_max and |d rate/dt| <= accel_max (lim: ``formation.FrameRecord``)."""
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    blend = max(0.0, lim.speed_min - speed)
    angles_of(vx + blend * tangent[0], vy + blend * tangent[1], vz + blend * tangent[2],
              lim.theta_max, tmp)  # fmt: skip
    psi, psi_rate = _follow_angle(frame[0], frame[2], wrap_angle(tmp[0] - frame[0]), dt, lim)
    theta, theta_rate = _follow_angle(frame[1], frame[3], tmp[1] - frame[1], dt, lim)
    frame[0], frame[1], frame[2], frame[3] = wrap_angle(psi), theta, psi_rate, theta_rate


@njit(**INNER)
def advance(prm, p, e, ref, moved, frame, lead, guide, tmp):
    """The leader's reference one step along the guide path: it moves by speed dt (not past
    the end); its speed then changes by at most ref_accel dt toward the path's cap times the
    ramps of the wingmen's lag (formation_wait, wait_lag) and the leader's own lag (leash),
    never above the cap; at the end of the path it stops."""
    n_w = moved.shape[0]
    dt, length = prm.dt, guide.s[guide.s.shape[0] - 1]
    lag, err = 0.0, 0.0
    if prm.wait:
        fx, fy = math.cos(frame[0]), math.sin(frame[0])
        for w in range(n_w):
            lw = (ref[1 + w, 0] - p[1 + w, 0]) * fx + (ref[1 + w, 1] - p[1 + w, 1]) * fy
            lw = 0.0 if moved[w] != 0.0 else lw + (ref[1 + w, 2] - p[1 + w, 2]) * 0.0
            lag = lw if w == 0 else max(lag, lw)
        err = math.sqrt(e[0, 0] * e[0, 0] + e[0, 1] * e[0, 1] + e[0, 2] * e[0, 2])
    wait = min(1.0, max(0.0, 2.0 - 2.0 * lag / prm.wait_lag))
    leash = min(1.0, max(0.0, 2.0 - 2.0 * err / prm.leash))
    s_next = min(lead[0] + lead[1] * dt, length)
    cap_s = guide_at(guide, s_next, tmp)
    speed, dv = lead[1], prm.ref_accel * dt
    speed = min(cap_s, max(speed - dv, min(speed + dv, cap_s * wait * leash)))
    lead[0], lead[1] = s_next, 0.0 if s_next >= length - 1e-9 else speed
    for j in range(6):
        lead[2 + j] = tmp[j]


@njit(**INNER)
def start(prm, lead, frame, guide, tmp):
    """The state at k = 0: the leader's reference at rest at the guide path's start, the frame
    along its tangent there (without a guide path: from the leader's start to T), its
    inclination within theta_max with frame_smoothing (else +-pi/2)."""
    lead[0], lead[1] = 0.0, 0.0
    t0, t1, t2 = prm.heading[0], prm.heading[1], prm.heading[2]
    if prm.guide:
        guide_at(guide, 0.0, tmp)
        for j in range(6):
            lead[2 + j] = tmp[j]
        t0, t1, t2 = lead[5], lead[6], lead[7]
    theta_max = prm.frame.theta_max if prm.smooth else math.pi / 2.0
    angles_of(t0, t1, t2, theta_max, frame)
    frame[2], frame[3] = 0.0, 0.0
