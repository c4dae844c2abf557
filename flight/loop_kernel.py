"""The flight's tick loop: a chunk of control ticks and their physics steps in one call
(``run``, compiled with numba and cached; ``flight.compiled`` drives it).

Per tick: the reference and its feed-forward (``reference``), the crashed UAVs held at their
pose at rest (``freeze``), the contacts of the last physics step looked at (``mjData.ncon``:
any contact returns to Python, which runs ``CrashMonitor.contacts``), the control tick
(``flight.tick_kernel.body``; at a log sample the truth logged and the state checked), the
tick statistics (``tally``), then ``n_sub`` physics steps (``flight.seam.mj_step``: MuJoCo's C
``mj_step`` compiled, ``mujoco.mj_step`` interpreted), each after the check that every input
of the step is finite (``finite``). Python is entered once per chunk, and at the rare events
that need it (a contact, a non-finite control or input, a sample whose state is not all well).
"""

from __future__ import annotations

import math

from numba import njit

from contract.hermite import basis, knot, point

from .kmath import sqrt
from .mj_inputs import MAXVAL
from .seam import int32_at, mj_step
from .tick_kernel import EXTERNAL, body

__all__ = ["CONTACT", "DONE", "END", "EXTERNAL", "MAXVAL", "NONFINITE", "finite", "freeze",
           "reference", "run", "tally"]  # fmt: skip

_OPTS = dict(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True, inline="always")
# run's events: 1, 2, 3 are body's bits (a rotor ctrl not finite, the sample's state not all
# well), with EXTERNAL (8) or'ed in for a Python controller's tick; NONFINITE: before a
# physics step of the tick, some input of the step is not finite.
END, CONTACT, DONE, NONFINITE = 0, 4, 5, 6


@njit(**_OPTS)
def reference(plan, law, loop, chunk, log, j, k, s):
    """Tick k's reference (the plan's Hermite at t0 + k dt) and its feed-forward into chunk row
    j: ff = kp p_r + kd v_r (+ a_r in the default and se3 modes, read ``law.preview`` s ahead:
    the attitude loop's lag) + g z, the position part of the command; at a log sample (s >= 0) ref_p, ref_v, ref_a into log row s; |a_r| folded into
    the peak of sample ceil(k / n_log)."""
    t = loop.t0 + law.dt * k
    i0, h, x, outside, end = knot(plan.t, t)
    w = basis(x, h)
    n_log, mm = loop.n_log, log.ref_a_peak.shape[0]
    ip = (k + n_log - 1) // n_log  # the sample whose peak this tick counts in
    ahead = law.preview > 0.0  # the fed-forward acceleration read law.preview s ahead
    j0, h1, x1, out1, end1 = knot(plan.t, t + law.preview)
    w1 = basis(x1, h1)
    for i in range(plan.p.shape[0]):
        a2 = 0.0
        for c in range(3):
            rp, rv, ra = point(plan.p, plan.v, i, c, i0, h, outside, end, w)
            f = law.kp[c] * rp + law.kd[c] * rv
            if law.accel_ff:
                f += point(plan.p, plan.v, i, c, j0, h1, out1, end1, w1)[2] if ahead else ra
            if c == 2:
                f += law.gravity
            chunk.ff[j, i, c], chunk.ref_p[j, i, c] = f, rp
            if law.external:  # a Python controller reads the whole reference
                chunk.ref_va[j, i, c], chunk.ref_va[j, i, 3 + c] = rv, ra
            if s >= 0:
                log.ref_p[s, i, c], log.ref_v[s, i, c], log.ref_a[s, i, c] = rp, rv, ra
            a2 += ra * ra
        if ip < mm:
            peak = sqrt(a2)
            if not peak <= log.ref_a_peak[ip, i]:
                log.ref_a_peak[ip, i] = peak


@njit(**_OPTS)
def freeze(mj, state):
    """Every crashed UAV held at its pose (state.hold), at rest."""
    for i in range(mj.qpos.shape[0]):
        if state.crashed[i] > 0:
            for c in range(7):
                mj.qpos[i, c] = state.hold[i, c]
            for c in range(6):
                mj.qvel[i, c] = 0.0


@njit(**_OPTS)
def tally(stats, state, chunk, j):
    """Tick j's statistics (``flight.tick_stats``): a tick with some rotor ctrl outside its
    limits counted, the least R22 and the chunk's largest commanded thrust kept (NaN kept, as
    numpy's minimum and maximum)."""
    for i in range(chunk.r22.shape[1]):
        clipped = False
        command = 0.0
        for c in range(4):
            x = chunk.ctrl[j, i, c]
            if x < stats.lo[c] or x > stats.hi[c]:
                clipped = True
            command += x * stats.thrust_per_ctrl[c]
        command += stats.thrust_bias
        if clipped:
            state.clipped[i] += 1.0
        r22, low, top = chunk.r22[j, i], state.min_r22[i], state.top[i]
        state.min_r22[i] = math.nan if r22 != r22 or low != low else (r22 if r22 < low else low)
        top = math.nan if command != command or top != top else (command if command > top else top)
        state.top[i] = top


@njit(**_OPTS)
def finite(arrays):
    """Whether every entry of the 1-D arrays is finite and below MAXVAL in magnitude."""
    for x in arrays:
        for i in range(x.shape[0]):
            if not abs(x[i]) < MAXVAL:
                return False
    return True


# numba keys the cache of ``run`` on this file alone, and the kernels of these files are inlined
# into it: this digest of them (sha256 of SOURCES, in that order, its first 16 hex digits) changes
# this file whenever they change (``scripts/kernel_digest.sh`` writes it; a test checks it)
SOURCES = (
    "contract/hermite.py",
    "flight/kmath.py",
    "flight/mj_inputs.py",
    "flight/seam.py",
    "flight/se3_kernel.py",
    "flight/tick_kernel.py",
)
SOURCES_DIGEST = "342fc7b7fafa63e8"


@njit(cache=True, error_model="numpy", nogil=True)
def run(mj, law, plant, wind, box, stats, loop, plan, state, chunk, log, k0, kn, j, phase):
    """Fly ticks j, j + 1, ... of the chunk (tick k0 + j of the flight) until an event.

    The records (``flight.compiled``): mj the MjData views and addresses, law, plant, wind,
    box, stats the constants, loop the flight's counts, plan its knots, state, chunk and log
    the arrays it updates. phase: where tick j starts: 0 (the reference, the freeze, the
    contacts), 1 (the tick), 2 (its statistics and the physics steps), 3 + s (the crashed
    UAVs held again, its physics steps from step s on). Returns (j, event, s): END (j = kn),
    CONTACT (at phase 0 of j), 1-3 (``body``'s bits, after the tick of j), DONE (tick j is the
    flight's last: its sample logged, no physics after it), NONFINITE (before physics step s
    of tick j an input is not finite: MuJoCo is never handed one).
    """
    n_log, n_sub = loop.n_log, loop.n_sub
    while j < kn:
        k = k0 + j
        s = -1 if k % n_log else k // n_log
        if phase == 0:
            reference(plan, law, loop, chunk, log, j, k, s)
            freeze(mj, state)
            if int32_at(mj.ncon) != 0:  # of the last physics step
                return j, CONTACT, 0
        if phase <= 1:
            bad = body(mj, law, plant, wind, box, state, chunk, log, j, k, s)
            if bad:
                return j, bad, 0
        if k == loop.n_ticks:
            return j, DONE, 0
        if phase <= 2:
            tally(stats, state, chunk, j)
        if phase >= 3:
            freeze(mj, state)
        for sub in range(phase - 3 if phase > 3 else 0, n_sub):
            if not finite(mj.inputs):
                return j, NONFINITE, sub
            mj_step(mj.step, mj.model, mj.data)
        j += 1
        phase = 0
    return j, END, 0
