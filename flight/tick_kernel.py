"""The control tick of ``flight.compiled``'s numba loop (``flight.loop_kernel``): one control
tick for all UAVs (``_body``), and its layout (the columns of its inputs, state and parameters).

``_body`` is ``flight.fast_cascade.FastCascade.tick`` with the realistic plant's
``Estimator.measure``, ``Disturber.wind``, ``RotorDrag.apply`` and ``apply_force`` around it,
scalar per UAV, in the numpy path's order of operations (``flight.compiled`` has the rest).
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["INPUT_WIDTH", "LOG_WIDTH", "NPARAM"]

# Per-tick inputs, (K, U, INPUT_WIDTH) per chunk: columns (the feed-forward [fy, fx, fz, 0],
# the reference position, the yaw reference's spin and rate).
_FF, _REFP, _SPIN, _RATE = 0, 4, 7, 9
INPUT_WIDTH = 10
# State (U, 7): the position-error integral, the gusts, crashed (1.0) or not.
_INT, _GUST, _CRASHED = 0, 3, 6
# Parameters (flat): flags and constants.
(_NOISY, _LAG, _LEAD, _TRACK, _PAPER, _INTEG, _DT, _WINDY, _DRAG, _INV_G, _COS_MIN, _RATE_GAIN,
 _TILT, _YAW_MAX) = range(14)  # fmt: skip
_KP, _KV, _KI, _IMAX, _MIXX, _MIXW, _BIAS, _SIGMA = 14, 17, 20, 23, 26, 42, 54, 58
_STEADY, _KWIND, _GSIGMA, _GLEN, _VMIN, _RDRAG, _COM = 62, 65, 68, 69, 70, 71, 74
_LO, _HI = 77, 80  # the crash box (CrashMonitor.lo, hi)
# The loop's (flight.loop_kernel): the flight's start time, the tick statistics' rotor limits,
# thrust per ctrl and bias (TickStats), the feed-forward's kd, a_r added (default mode), g.
_T0, _CLO, _CHI, _TPC, _TBIAS, _KD, _FFA, _GRAV = 83, 84, 88, 92, 96, 97, 100, 101
NPARAM = 102
# A log sample per UAV: p, v, rpy, actuator force (4), then ref_p, ref_v, ref_a, max |a_r|.
_LREF = 13
LOG_WIDTH = 23


@njit(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _clip(x, lo, hi):
    """np.minimum(np.maximum(x, lo), hi), NaN kept."""
    if x < lo:
        x = lo
    if x > hi:
        x = hi
    return x


@njit(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _body(
    qpos, qvel, ctrl, frc, inp, sbuf, st, ring, prm, lg, force, last_good, noise, gusts, j, k, s
):
    """One control tick for all UAVs (module doc). qpos (U, 7), qvel (U, 6), ctrl (U, 4),
    frc (U, 6) (qfrc_applied of the free joints): views of MjData; inp (K, U, 10) the chunk's
    inputs (ff, ref_p, spin, yaw rate), row j this tick's; noise (K, U, 12) and gusts (K, U, 3)
    the chunk's standard normal draws (sensing, gusts); sbuf (K, U, 5) the
    tick statistics (ctrl, R22); st (U, 7) state; ring (L, U, 6) the true position and velocity
    of the last L ticks; prm the constants; lg (M, U, 13) the log
    samples' true [p, v, rpy] and the actuator force (U, 4) of the last physics step, row s
    written when s >= 0 (a log sample), where the state is checked too (CrashMonitor's test:
    all finite, upright, in the box; then last_good (U, 7) = qpos); k the tick's index in the
    flight (for the ring). Returns bit 1 when some rotor ctrl is not finite, bit 2 when the
    sample's state is not all well (the caller then runs CrashMonitor.check_state), else 0."""
    u = qpos.shape[0]
    bad = 0
    noisy, track, paper = prm[_NOISY] > 0, prm[_TRACK] > 0, prm[_PAPER] > 0
    integ, windy, dragged = prm[_INTEG] > 0, prm[_WINDY] > 0, prm[_DRAG] > 0
    size = ring.shape[0]
    lag = size - 1
    now, old = k % size, (k - lag) % size
    if old < 0:
        old += size
    dt = prm[_DT]
    tilt, yaw_max, inv_g, cos_min = prm[_TILT], prm[_YAW_MAX], prm[_INV_G], prm[_COS_MIN]
    if s >= 0:  # the crash checks of a sample
        bad = _check(qpos, prm, last_good)
    for i in range(u):
        # The rotation matrix of the normalised quaternion (mju_quat2Mat), row-major r0 ... r8.
        qw, qx, qy, qz = qpos[i, 3], qpos[i, 4], qpos[i, 5], qpos[i, 6]
        norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw / norm, qx / norm, qy / norm, qz / norm
        ww, wx, wy, wz = qw * qw, qw * qx, qw * qy, qw * qz
        xx, xy, xz, yy, yz, zz = qx * qx, qx * qy, qx * qz, qy * qy, qy * qz, qz * qz
        r0, r1, r2 = ww + xx - yy - zz, 2 * (xy - wz), 2 * (xz + wy)
        r3, r4, r5 = 2 * (xy + wz), ww - xx + yy - zz, 2 * (yz - wx)
        r6, r7, r8 = 2 * (xz - wy), 2 * (yz + wx), ww - xx - yy + zz
        # Measured attitude: roll, -pitch, yaw (FastCascade.measure).
        m0 = math.atan2(r7, r8)
        m1 = math.asin(r6) if -1.0 <= r6 <= 1.0 else math.nan
        yaw = math.atan2(r3, r0)
        if s >= 0:  # a log sample: the truth
            for c in range(3):
                lg[s, i, c] = qpos[i, c]
                lg[s, i, 3 + c] = qvel[i, c]
            lg[s, i, 6], lg[s, i, 7], lg[s, i, 8] = m0, -m1, yaw
            for c in range(4):
                lg[s, i, 9 + c] = force[i, c]
        p0, p1, p2 = qpos[i, 0], qpos[i, 1], qpos[i, 2]
        v0, v1, v2 = qvel[i, 0], qvel[i, 1], qvel[i, 2]
        w0, w1, w2 = qvel[i, 3], qvel[i, 4], qvel[i, 5]  # body rates
        cos_tilt = r8
        if noisy:  # Estimator.measure: delayed truth plus noise, the IMU current
            p0, p1, p2, v0, v1, v2, w0, w1, w2, m0, m1, yaw = _sense(
                qpos, qvel, ring, noise, prm, i, j, now, old, w0, w1, w2, m0, m1, yaw
            )
            cos_tilt = math.cos(m0) * math.cos(m1)
        # Outer loop (FastCascade.tick): force = [fy, fx, fz] = ff - kp p - kv v (+ ki int).
        fy = (p1 * -prm[_KP + 1] + inp[j, i, _FF]) + v1 * -prm[_KV + 1]
        fx = (p0 * -prm[_KP] + inp[j, i, _FF + 1]) + v0 * -prm[_KV]
        fz = (p2 * -prm[_KP + 2] + inp[j, i, _FF + 2]) + v2 * -prm[_KV + 2]
        if integ:
            for c in range(3):
                pc = p0 if c == 0 else (p1 if c == 1 else p2)
                e = (inp[j, i, _REFP + c] - pc) * dt
                lim = prm[_IMAX + c]
                st[i, _INT + c] = _clip(st[i, _INT + c] + e, -lim, lim)
            fy += st[i, _INT + 1] * prm[_KI + 1]
            fx += st[i, _INT] * prm[_KI]
            fz += st[i, _INT + 2] * prm[_KI + 2]
        arg = yaw + math.pi
        rc, rs = math.cos(arg), math.sin(arg)
        mfyb = fy * rc - fx * rs
        mfxb = fy * rs + fx * rc
        x2 = yaw
        if track:
            sr, si = inp[j, i, _SPIN], inp[j, i, _SPIN + 1]
            x2 = math.atan2(sr * rs + si * rc, sr * rc - si * rs)
        if paper:
            x0 = math.asin(_clip(mfyb * inv_g, -tilt, tilt))
            x1 = math.asin(_clip(mfxb * inv_g, -tilt, tilt))
        else:
            x0 = _clip(math.atan2(mfyb, math.hypot(mfxb, fz)), -tilt, tilt)
            x1 = _clip(math.atan2(mfxb, fz), -tilt, tilt)
        x2 = _clip(x2, -yaw_max, yaw_max)
        x0 -= m0
        x1 -= m1
        if track:
            x2 -= prm[_RATE_GAIN] * inp[j, i, _RATE]
        ct = cos_tilt if not cos_tilt < cos_min else cos_min
        x3 = fz / ct
        # The attitude PD, Eq. 32 and the mixer: ctrl = x @ mix_x + omega @ mix_w + bias.
        crashed = st[i, _CRASHED] > 0
        for c in range(4):
            o = x0 * prm[_MIXX + c] + x1 * prm[_MIXX + 4 + c]
            o = (o + x2 * prm[_MIXX + 8 + c]) + x3 * prm[_MIXX + 12 + c]
            om = w0 * prm[_MIXW + c] + w1 * prm[_MIXW + 4 + c]
            om = om + w2 * prm[_MIXW + 8 + c]
            o = (o + om) + prm[_BIAS + c]
            if not math.isfinite(o):
                bad |= 1
            if crashed:
                o = 0.0
            ctrl[i, c] = o
            sbuf[j, i, c] = o
        sbuf[j, i, 4] = r8
        if windy or dragged:  # wind (Disturber.wind), rotor drag (RotorDrag.apply), torque
            _forces(qvel, frc, st, prm, gusts, i, j, r0, r1, r2, r3, r4, r5, r6, r7, r8, crashed)
    return bad


@njit(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _sense(qpos, qvel, ring, noise, prm, i, j, now, old, w0, w1, w2, m0, m1, yaw):
    """UAV i's sensing (Estimator.measure): the truth into the latency ring (row now), the
    position and velocity of row old plus noise (the position predicted over the latency),
    the rates w and the attitude m0, m1, yaw plus noise."""
    row = noise[j, i]
    for c in range(6):
        ring[now, i, c] = qpos[i, c] if c < 3 else qvel[i, c - 3]
    sp, sv, sa, sw = prm[_SIGMA], prm[_SIGMA + 1], prm[_SIGMA + 2], prm[_SIGMA + 3]
    p0 = ring[old, i, 0] + row[0] * sp
    p1 = ring[old, i, 1] + row[1] * sp
    p2 = ring[old, i, 2] + row[2] * sp
    v0 = ring[old, i, 3] + row[3] * sv
    v1 = ring[old, i, 4] + row[4] * sv
    v2 = ring[old, i, 5] + row[5] * sv
    lead = prm[_LEAD]
    if lead != 0.0:
        p0, p1, p2 = p0 + v0 * lead, p1 + v1 * lead, p2 + v2 * lead
    w0, w1, w2 = w0 + row[9] * sw, w1 + row[10] * sw, w2 + row[11] * sw
    m0 += row[6] * sa
    m1 += row[7] * sa
    yaw += row[8] * sa
    return p0, p1, p2, v0, v1, v2, w0, w1, w2, m0, m1, yaw


@njit(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _check(qpos, prm, last_good):
    """CrashMonitor.check_state's test at a sample: all finite, upright, in the box; then
    last_good = qpos and 0, else 2."""
    fine = True
    for i in range(qpos.shape[0]):
        for c in range(7):
            if not math.isfinite(qpos[i, c]):
                fine = False
        q3, q4, q5, q6 = qpos[i, 3], qpos[i, 4], qpos[i, 5], qpos[i, 6]
        r22 = (q3 * q3 - q4 * q4 - q5 * q5 + q6 * q6) / (q3 * q3 + q4 * q4 + q5 * q5 + q6 * q6)
        if not r22 >= 0.0:
            fine = False
        for c in range(3):
            if not (qpos[i, c] - prm[_LO + c] >= 0.0 and prm[_HI + c] - qpos[i, c] >= 0.0):
                fine = False
    if not fine:
        return 2
    for i in range(qpos.shape[0]):
        for c in range(7):
            last_good[i, c] = qpos[i, c]
    return 0


@njit(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _forces(qvel, frc, st, prm, gusts, i, j, r0, r1, r2, r3, r4, r5, r6, r7, r8, crashed):
    """UAV i's applied force (frc[i]): the wind K w (Disturber.wind, the gusts advanced), the
    rotor drag (RotorDrag.apply) on the air-relative velocity, and the torque of the force at
    the centre of mass (apply_force); r0 ... r8 its rotation matrix, row-major."""
    windy, dragged, dt = prm[_WINDY] > 0, prm[_DRAG] > 0, prm[_DT]
    com = prm[_COM] != 0.0 or prm[_COM + 1] != 0.0 or prm[_COM + 2] != 0.0
    u0, u1, u2 = qvel[i, 0], qvel[i, 1], qvel[i, 2]
    if windy:
        a0 = (u0 - prm[_STEADY]) - st[i, _GUST]
        a1 = (u1 - prm[_STEADY + 1]) - st[i, _GUST + 1]
        a2 = (u2 - prm[_STEADY + 2]) - st[i, _GUST + 2]
        speed = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        speed = prm[_VMIN] if speed < prm[_VMIN] else speed  # np.maximum: NaN kept
        a = math.exp(-speed * (dt / prm[_GLEN]))
        gain = prm[_GSIGMA] * math.sqrt(1.0 - a * a)
        for c in range(3):
            g = st[i, _GUST + c] * a + gain * gusts[j, i, c]
            st[i, _GUST + c] = g
            frc[i, c] = 0.0 if crashed else prm[_KWIND + c] * (prm[_STEADY + c] + g)
        # the air-relative velocity of the drag: the true velocity less the new wind
        u0 = u0 - (prm[_STEADY] + st[i, _GUST])
        u1 = u1 - (prm[_STEADY + 1] + st[i, _GUST + 1])
        u2 = u2 - (prm[_STEADY + 2] + st[i, _GUST + 2])
    if dragged:
        b0 = (r0 * u0 + r3 * u1 + r6 * u2) * prm[_RDRAG]
        b1 = (r1 * u0 + r4 * u1 + r7 * u2) * prm[_RDRAG + 1]
        b2 = (r2 * u0 + r5 * u1 + r8 * u2) * prm[_RDRAG + 2]
        f0 = r0 * b0 + r1 * b1 + r2 * b2
        f1 = r3 * b0 + r4 * b1 + r5 * b2
        f2 = r6 * b0 + r7 * b1 + r8 * b2
        if crashed:
            f0, f1, f2 = 0.0, 0.0, 0.0
        if windy:
            f0, f1, f2 = frc[i, 0] + f0, frc[i, 1] + f1, frc[i, 2] + f2
        frc[i, 0], frc[i, 1], frc[i, 2] = f0, f1, f2
    if com:  # the torque of the force at the centre of mass
        f0, f1, f2 = frc[i, 0], frc[i, 1], frc[i, 2]
        b0 = r0 * f0 + r3 * f1 + r6 * f2
        b1 = r1 * f0 + r4 * f1 + r7 * f2
        b2 = r2 * f0 + r5 * f1 + r8 * f2
        c0, c1, c2 = prm[_COM], prm[_COM + 1], prm[_COM + 2]
        frc[i, 3] = c1 * b2 - c2 * b1
        frc[i, 4] = c2 * b0 - c0 * b2
        frc[i, 5] = c0 * b1 - c1 * b0
