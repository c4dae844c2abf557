"""The flight's tick loop compiled (numba): a chunk of control ticks and their physics steps in
one call (``run``), for ``flight.compiled``.

Per tick, as ``flight.loop``'s numpy reference does it: the crashed UAVs held at their pose at
rest (``CrashMonitor.freeze``), the contacts of the last physics step looked at (``mjData.ncon``:
any contact returns to Python, which runs ``CrashMonitor.contacts``), the control tick
(``flight.tick_kernel._body``; at a log sample the truth logged and the state checked), then
``n_sub`` calls of MuJoCo's own ``mj_step(const mjModel*, mjData*)`` (the C function of the
``libmujoco`` the bindings loaded, called through its address: ``mujoco.mj_step(m, d, nstep)``
calls the same function ``nstep`` times). Python is entered once per chunk, and at the rare
events that need it (a contact, a non-finite control, a sample whose state is not all well).

MuJoCo's warnings are the C library's own in both paths (printed, counted in ``d.warning``).
A MuJoCo *error* (``mju_error``: e.g. the arena's stack overflowing) inside ``run`` is not
turned into ``mujoco.FatalError`` as the bindings do: MuJoCo's default handler prints
"ERROR: ..." and ends the process with status 1. The scene's models are sized so that it
does not happen; the numpy reference (``compiled=False``) raises it as an exception.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import math
import os

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from .mj_inputs import MAXVAL
from .tick_kernel import (
    _CHI,
    _CLO,
    _CRASHED,
    _DT,
    _FF,
    _FFA,
    _GRAV,
    _KD,
    _KP,
    _LREF,
    _REFP,
    _T0,
    _TBIAS,
    _TPC,
    _body,
    _clip,
)

__all__ = [
    "A_WIDTH",
    "CONTACT",
    "DONE",
    "END",
    "NONFINITE",
    "mj_step_address",
    "ncon_offset",
    "run",
]

# run's a (int64): the loop's integers.
_KN, _K0, _NTICKS, _NLOG, _NSUB, _STEP, _M, _D, _NCON, _SUB = range(10)
A_WIDTH = 10
# run's events (the low 3 bits of its result; the tick's index j above them): 1, 2, 3 are
# _body's bits (a rotor ctrl not finite, the sample's state not all well); NONFINITE: before
# physics step a[_SUB] of tick j, some input of the step is not finite (flight.mj_inputs).
END, CONTACT, DONE, NONFINITE = 0, 4, 5, 6


@intrinsic
def _int32_at(typingctx, address):
    """The int32 stored at an integer address (``mjData.ncon``)."""
    sig = types.int32(types.int64)

    def codegen(context, builder, signature, args):
        ptr = builder.inttoptr(args[0], ir.IntType(32).as_pointer())
        return builder.load(ptr)

    return sig, codegen


@intrinsic
def _mj_step(typingctx, fn, m, d):
    """Call the C function ``void fn(const mjModel* m, mjData* d)`` at address ``fn``."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        void_p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [void_p, void_p])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], void_p), builder.inttoptr(args[2], void_p)])
        return context.get_dummy_value()

    return sig, codegen


@functools.cache
def _libmujoco() -> ctypes.CDLL:
    """The libmujoco the bindings loaded (beside ``mujoco/__init__.py``; opening a loaded
    library again returns it, with its global state: handlers, callbacks)."""
    import mujoco

    paths = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.*")))
    if not paths:
        raise RuntimeError("flight.compiled: no libmujoco beside the mujoco package")
    return ctypes.CDLL(paths[0])


def mj_step_address() -> int:
    """The address of libmujoco's ``mj_step``."""
    return ctypes.cast(_libmujoco().mj_step, ctypes.c_void_p).value


@functools.cache
def ncon_offset() -> int:
    """The byte offset of ``ncon`` in ``mjData``: the first field after ``timer[mjNTIMER]``
    (mjdata.h), checked against ``MjData.ncon`` on a probe whose contacts come and go."""
    import mujoco

    probe = mujoco.MjModel.from_xml_string(_PROBE)
    d = mujoco.MjData(probe)
    n_timer = int(mujoco.mjtTimer.mjNTIMER)
    stride = d.timer.duration.strides[0]
    off = d.timer.duration.ctypes.data + n_timer * stride - d._address
    seen = set()
    for _ in range(400):
        mujoco.mj_step(probe, d)
        if ctypes.c_int32.from_address(d._address + off).value != d.ncon:
            raise RuntimeError("flight.compiled: mjData.ncon is not where mjdata.h puts it")
        seen.add(d.ncon)
    if len(seen) < 3:
        raise RuntimeError(f"flight.compiled: the ncon probe saw only {sorted(seen)} contacts")
    return off


# Two spheres falling on a plane, one after the other: 0, 1, then 2 contacts.
_PROBE = """<mujoco><worldbody><geom type="plane" size="5 5 .1"/>
<body pos="0 0 0.2"><freejoint/><geom type="sphere" size=".1"/></body>
<body pos="1 0 0.6"><freejoint/><geom type="sphere" size=".1"/></body></worldbody></mujoco>"""


@njit(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _reference(tp, pp, vp, prm, inp, lg, j, k, s, n_log):
    """The tick's reference (``flight.reference.hermite`` at t0 + k dt), its feed-forward
    (``FastCascade.prepare``'s ff) and reference position into inp[j]; at a log sample (s >= 0)
    ref_p, ref_v, ref_a into lg[s]; |a_r| folded into the peak of sample ceil(k / n_log)."""
    u, nn, mm = pp.shape[0], tp.shape[0], lg.shape[0]
    t = prm[_T0] + prm[_DT] * k
    lo, hi = 0, nn  # bisect right: the first knot after t
    while lo < hi:
        mid = (lo + hi) // 2
        if t < tp[mid]:
            hi = mid
        else:
            lo = mid + 1
    i0 = lo - 1 if lo < nn else nn - 2  # the knot at or before t, clipped to 0 ... nn - 2
    i0 = 0 if i0 < 0 else i0
    h = tp[i0 + 1] - tp[i0]
    x = _clip((t - tp[i0]) / h, 0.0, 1.0)
    outside = t < tp[0] or t > tp[nn - 1]
    end = 0 if t < tp[0] else nn - 1
    x2, x3 = x * x, x * x * x
    b0, b1, b2, b3 = 2 * x3 - 3 * x2 + 1, x3 - 2 * x2 + x, -2 * x3 + 3 * x2, x3 - x2
    d0, d1 = (6 * x2 - 6 * x) / h, (3 * x2 - 4 * x + 1) / h
    d2, d3 = (-6 * x2 + 6 * x) / h, (3 * x2 - 2 * x) / h
    hh = h * h
    e0, e1, e2, e3 = (12 * x - 6) / hh, (6 * x - 4) / hh, (-12 * x + 6) / hh, (6 * x - 2) / hh
    ip = (k + n_log - 1) // n_log  # the sample whose peak this tick counts in
    for i in range(u):
        a2 = 0.0
        for c in range(3):
            p0, p1 = pp[i, i0, c], pp[i, i0 + 1, c]
            v0, v1 = vp[i, i0, c] * h, vp[i, i0 + 1, c] * h
            rp = b0 * p0 + b1 * v0 + b2 * p1 + b3 * v1
            rv = d0 * p0 + d1 * v0 + d2 * p1 + d3 * v1
            ra = e0 * p0 + e1 * v0 + e2 * p1 + e3 * v1
            if outside:  # hold the end point at rest
                rp, rv, ra = pp[i, end, c], 0.0, 0.0
            f = prm[_KP + c] * rp + prm[_KD + c] * rv
            if prm[_FFA] > 0:
                f += ra
            if c == 2:
                f += prm[_GRAV]
            inp[j, i, _FF + (1 - c if c < 2 else 2)] = f  # [fy, fx, fz, 0]
            inp[j, i, _REFP + c] = rp
            if s >= 0:
                lg[s, i, _LREF + c] = rp
                lg[s, i, _LREF + 3 + c] = rv
                lg[s, i, _LREF + 6 + c] = ra
            a2 += ra * ra
        inp[j, i, _FF + 3] = 0.0
        if ip < mm:
            peak = math.sqrt(a2)
            if not peak <= lg[ip, i, _LREF + 9]:
                lg[ip, i, _LREF + 9] = peak


@njit(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
def _finite(arrays):
    """Whether every entry of the 1-D arrays is finite and below MAXVAL in magnitude
    (``flight.mj_inputs.MjInputs.finite``)."""
    for x in arrays:
        for i in range(x.shape[0]):
            if not abs(x[i]) < MAXVAL:
                return False
    return True


@njit(cache=True, error_model="numpy", nogil=True)
def run(
    qpos, qvel, ctrl, frc, inp, sbuf, st, ring, prm, lg, force, last_good, noise, gusts, hold,
    tp, pp, vp, acc, mj_in, a, j, phase,
):  # fmt: skip
    """Fly ticks j, j + 1, ... of the chunk (tick k0 + j of the flight) until an event.

    ``_body``'s arrays, then hold (U, 7) (``CrashMonitor.hold``), the plan's t (N,), p and v
    (U, N, 3), acc (U, 3) (the tick statistics: clipped ticks, min R22, the chunk's largest
    commanded thrust), mj_in (the flat MjData arrays a physics step reads,
    ``flight.mj_inputs.MjInputs.arrays``); a (int64): [kn (ticks in this chunk), k0, n_ticks,
    n_log, n_sub, mj_step's address, the mjModel's and the mjData's, ncon's offset in the
    mjData, the physics step of a NONFINITE event]. phase: where tick j starts: 0 (the
    reference, the freeze, the contacts), 1 (the tick), 2 (its statistics and the physics
    steps), 3 + s (its physics steps from step s on). Returns 8 j + the event: END (j = kn),
    CONTACT (at phase 0 of j), 1-3 (``_body``'s bits, after the tick of j), DONE (tick j is
    the flight's last, n_ticks: its sample logged, no physics after it), NONFINITE (before
    physics step a[_SUB] of tick j, an input is not finite: MuJoCo is never handed one).
    """
    u = qpos.shape[0]
    kn, k0, n_ticks, n_log, n_sub = a[_KN], a[_K0], a[_NTICKS], a[_NLOG], a[_NSUB]
    step, m, d, ncon = a[_STEP], a[_M], a[_D], a[_D] + a[_NCON]
    while j < kn:
        k = k0 + j
        s = -1 if k % n_log else k // n_log
        if phase == 0:
            _reference(tp, pp, vp, prm, inp, lg, j, k, s, n_log)
            for i in range(u):  # CrashMonitor.freeze
                if st[i, _CRASHED] > 0:
                    for c in range(7):
                        qpos[i, c] = hold[i, c]
                    for c in range(6):
                        qvel[i, c] = 0.0
            if _int32_at(ncon) != 0:  # of the last physics step
                return 8 * j + CONTACT
        if phase <= 1:
            bad = _body(
                qpos, qvel, ctrl, frc, inp, sbuf, st, ring, prm, lg, force, last_good, noise,
                gusts, j, k, s,
            )  # fmt: skip
            if bad:
                return 8 * j + bad
        if k == n_ticks:
            return 8 * j + DONE
        for i in range(u if phase <= 2 else 0):  # TickStats.add: clipped, min R22, top thrust
            clipped = False
            command = 0.0
            for c in range(4):
                x = sbuf[j, i, c]
                if x < prm[_CLO + c] or x > prm[_CHI + c]:
                    clipped = True
                command += x * prm[_TPC + c]
            command += prm[_TBIAS]
            if clipped:
                acc[i, 0] += 1.0
            r22, low, top = sbuf[j, i, 4], acc[i, 1], acc[i, 2]  # NaN-propagating, as numpy's
            acc[i, 1] = math.nan if r22 != r22 or low != low else (r22 if r22 < low else low)
            acc[i, 2] = (
                math.nan
                if command != command or top != top
                else (command if command > top else top)
            )
        for sub in range(phase - 3 if phase > 3 else 0, n_sub):
            if not _finite(mj_in):
                a[_SUB] = sub
                return 8 * j + NONFINITE
            _mj_step(step, m, d)
        j += 1
        phase = 0
    return 8 * j + END
