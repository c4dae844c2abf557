"""The flight's control loop compiled (numba): a chunk of control ticks and their physics in one
call, for all UAVs.

``CompiledTick`` flies in compiled calls (``flight.loop_kernel.run``, ``@njit(cache=True)``) what
the numpy path (``flight.loop``'s reference: ``hermite``, ``FastCascade``, ``Estimator``,
``Disturber``, ``RotorDrag``, ``TickStats``, ``CrashMonitor.freeze``, ``mujoco.mj_step``) does
in about 40 numpy calls a tick: the reference (the plan's cubic Hermite) and its feed-forward,
the rotation matrices of the free joints' quaternions, the measured attitude, the realistic
plant's sensing (latency ring buffer, white noise, the position prediction), the controller
(Eqs. 29-32) and the mixer, the crashed UAVs held and their rotors off, the tick statistics,
the gusts and the rotor drag, the log samples, then ``n_sub`` calls of MuJoCo's C ``mj_step``.
It writes ``MjData.ctrl`` and ``MjData.qfrc_applied`` (``state_views.apply_force``) in place
through the numpy views of ``flight.state_views``. Python is entered once per chunk of ticks
(the sensing and gust noise drawn, the yaw reference when ``[flight] yaw = "velocity"``) and at
the rare events ``CrashMonitor`` handles: a contact, a sample whose state is not all well, a
non-finite control.

It is the same arithmetic in the same order, scalar per UAV (the numpy path's BLAS products and
SIMD transcendental functions round differently, by an ulp or so); a test holds both to the same
flight to 1e-9. Random draws: the numpy path draws each tick's (U, 12) sensing noise and (U, 3)
gust noise from the scenario's streams "noise" and "wind"; this path draws a chunk of ticks of
them at once from the same Generators ((K, U, 12), (K, U, 3): numpy fills them in order, so the
draws are the same numbers) and passes them in.

The constants of the numpy objects are read once (``CompiledTick.__init__``); their state
(position-error integral, gusts, latency buffer, tick statistics) is copied at the start and
lives here after. The kernel is cached on disk (``cache=True``, numba's ``__pycache__`` beside
it, else numba's user cache): a cold process compiles it once (about 2.7 s on the 2-core
machine, ``flight.bench.jit_cost``), later ones load it (about 0.25 s).
"""

from __future__ import annotations

import numpy as np

from .loop_kernel import (
    _D,
    _K0,
    _KN,
    _M,
    _NCON,
    _NLOG,
    _NSUB,
    _NTICKS,
    _STEP,
    _SUB,
    A_WIDTH,
    CONTACT,
    DONE,
    END,
    NONFINITE,
    mj_step_address,
    ncon_offset,
    run,
)
from .tick_kernel import (
    _BIAS,
    _CHI,
    _CLO,
    _COM,
    _COS_MIN,
    _CRASHED,
    _DRAG,
    _DT,
    _FFA,
    _GLEN,
    _GRAV,
    _GSIGMA,
    _GUST,
    _HI,
    _IMAX,
    _INT,
    _INTEG,
    _INV_G,
    _KD,
    _KI,
    _KP,
    _KV,
    _KWIND,
    _LAG,
    _LEAD,
    _LO,
    _MIXW,
    _MIXX,
    _NOISY,
    _PAPER,
    _RATE,
    _RATE_GAIN,
    _RDRAG,
    _SIGMA,
    _SPIN,
    _STEADY,
    _T0,
    _TBIAS,
    _TILT,
    _TPC,
    _TRACK,
    _VMIN,
    _WINDY,
    _YAW_MAX,
    INPUT_WIDTH,
    LOG_WIDTH,
    NPARAM,
)
from .wind import MIN_AIRSPEED

__all__ = ["CompiledTick", "warm"]


def _checked(arrays, shapes) -> tuple:
    """``run``'s arrays, each checked against its shape (one compiled signature: C-contiguous
    float64)."""
    for x, shape in zip(arrays, shapes, strict=True):
        if x.dtype != np.float64 or not x.flags.c_contiguous or x.shape != shape:
            raise ValueError(f"flight.compiled: need a C-contiguous float64 {shape}, got {x.shape}")
    return tuple(arrays)


def _shapes(u: int, kk: int, ll: int, mm: int, nn: int) -> list[tuple]:
    return [(u, 7), (u, 6), (u, 4), (u, 6), (kk, u, INPUT_WIDTH), (kk, u, 5), (u, 7),
            (ll, u, 6), (NPARAM,), (mm, u, LOG_WIDTH), (u, 4), (u, 7), (kk, u, 12), (kk, u, 3),
            (u, 7), (nn,), (u, nn, 3), (u, nn, 3), (u, 3)]  # fmt: skip


def warm(u: int = 1) -> None:
    """Compile the loop kernel, or load it from numba's cache, on throw-away arrays of the
    flight's types, flying no tick (``CompiledTick`` calls it, so that the JIT cost falls
    outside the flight's loop)."""
    shapes = _shapes(u, 1, 1, 1, 2)
    arrays = _checked([np.zeros(shape) for shape in shapes], shapes)
    mj_in = tuple(np.zeros(n) for n in (7, 6, 0, 4, 6, 6))  # MjInputs.arrays' types
    run(*arrays, mj_in, np.zeros(A_WIDTH, np.int64), 0, 0)  # kn = 0: returns at once


_CALLBACKS = ("control", "passive", "act_bias", "act_dyn", "act_gain", "contactfilter",
              "sensor", "time")  # fmt: skip


def _no_callbacks() -> None:
    """The compiled loop calls MuJoCo's C mj_step: no Python callback may be set."""
    import mujoco

    for name in _CALLBACKS:
        if getattr(mujoco, f"get_mjcb_{name}")() is not None:
            raise RuntimeError(
                f"flight.compiled: mujoco.mjcb_{name} is set; fly(..., compiled=False) flies "
                "with MuJoCo callbacks"
            )


class CompiledTick:
    """The compiled loop over the numpy path's objects (their constants and initial state).

    fast: ``FastCascade``; est: ``Estimator`` or None; extra: ``Disturber`` or None; drag:
    ``RotorDrag`` or None; uavs: ``StateViews`` (MjData's views); stats: ``TickStats``;
    crashes: ``CrashMonitor`` (its box, ``last_good`` and ``hold``); inputs:
    ``flight.mj_inputs.MjInputs`` (checked before each physics step); force: (U, 4) the rotors'
    ``MjData.actuator_force``; m, d: the flight's MjModel and MjData. Per chunk ``load(...)``
    with the chunk's references and the streams' draws, then ``fly(k0, kn, t0, dt)`` flies its
    ticks and their physics steps (``flight.loop_kernel.run``); at each log sample the truth
    goes to ``log[s]`` ((M, U, 13): p, v, rpy, actuator force).
    """

    def __init__(
        self,
        fast,
        est,
        extra,
        drag,
        uavs,
        stats,
        crashes,
        inputs,
        force,
        m,
        d,
        plan: tuple,
        *,
        chunk: int,
        n_samples: int,
        n_ticks: int,
        n_log: int,
        n_sub: int,
        com=(0, 0, 0),
    ) -> None:
        law, u = fast.law, uavs.n
        _no_callbacks()
        warm()
        prm = np.zeros(NPARAM)
        prm[_NOISY] = est is not None
        prm[_LAG] = est.lag if est is not None else 0
        prm[_LEAD] = est._lead if est is not None else 0.0
        prm[_TRACK], prm[_PAPER] = fast._track_yaw, fast._paper
        prm[_INTEG], prm[_DT] = fast.integral is not None, fast.dt
        prm[_WINDY], prm[_DRAG] = extra is not None, drag is not None
        prm[_INV_G], prm[_COS_MIN] = 1.0 / law.gravity, law.cos_min
        prm[_RATE_GAIN] = fast._yaw_rate_gain
        prm[_TILT], prm[_YAW_MAX] = fast._hi3[0, 0], fast._hi3[2, 0]
        prm[_KP : _KP + 3], prm[_KV : _KV + 3] = law.kp, law.kv
        prm[_KI : _KI + 3], prm[_IMAX : _IMAX + 3] = law.ki, law.integral_max
        prm[_MIXX : _MIXX + 16] = fast._mix_x.ravel()
        prm[_MIXW : _MIXW + 12] = fast._mix_w[3:].ravel()
        if fast._bias is not None:
            prm[_BIAS : _BIAS + 4] = fast._bias[0]
        if est is not None:
            prm[_SIGMA : _SIGMA + 4] = est._sigma[0, [0, 3, 6, 9]]
        if extra is not None:
            prm[_STEADY : _STEADY + 3], prm[_KWIND : _KWIND + 3] = extra.steady, extra.drag
            prm[_GSIGMA], prm[_GLEN] = extra.dist.gust_sigma, extra.dist.gust_length
        prm[_VMIN] = MIN_AIRSPEED
        if drag is not None:
            prm[_RDRAG : _RDRAG + 3] = drag._gain.ravel()
        prm[_COM : _COM + 3] = com
        prm[_LO : _LO + 3], prm[_HI : _HI + 3] = crashes.lo, crashes.hi
        t_plan, p_plan, v_plan = (np.ascontiguousarray(x, float) for x in plan)
        prm[_T0], prm[_KD : _KD + 3] = t_plan[0], law.kd
        prm[_FFA], prm[_GRAV] = law.mode == "default", law.gravity  # flight.control.feedforward
        prm[_CLO : _CLO + 4], prm[_CHI : _CHI + 4] = stats._lo, stats._hi
        prm[_TPC : _TPC + 4], prm[_TBIAS] = stats._tpc, stats._bias
        self.acc = np.zeros((u, 3))  # TickStats: clipped ticks, min R22, the chunk's top thrust
        self.acc[:, 1] = stats.min_r22
        self.prm, self.u = prm, u
        self.est, self.extra, self.fast = est, extra, fast
        self.state = np.zeros((u, 7))
        if fast.integral is not None:
            self.state[:, _INT : _INT + 3] = fast.integral
        if extra is not None:
            self.state[:, _GUST : _GUST + 3] = extra.gust
        lag = est.lag if est is not None else 0
        self.ring = np.zeros((lag + 1, u, 6))
        if est is not None:
            self.ring[:, :, :3], self.ring[:, :, 3:] = est._ring_p, est._ring_v
        self.inp = np.zeros((chunk, u, INPUT_WIDTH))
        self.log = np.zeros((n_samples, u, LOG_WIDTH))
        self._arrays = [uavs.qpos, uavs.qvel, uavs.ctrl, uavs.qfrc, self.inp, stats.buf]
        self.noise, self.gusts = np.zeros((chunk, u, 12)), np.zeros((chunk, u, 3))  # N(0, 1)
        self._arrays += [self.state, self.ring, prm, self.log, force, crashes.last_good]
        self._arrays += [self.noise, self.gusts, crashes.hold, t_plan, p_plan, v_plan, self.acc]
        shapes = _shapes(u, chunk, lag + 1, n_samples, t_plan.size)
        self._arrays = _checked(self._arrays, shapes)
        self._a = a = np.zeros(A_WIDTH, np.int64)
        a[_NTICKS], a[_NLOG], a[_NSUB] = n_ticks, n_log, n_sub
        a[_STEP], a[_M], a[_D], a[_NCON] = mj_step_address(), m._address, d._address, ncon_offset()
        self._md = m, d  # alive while the kernel holds their addresses
        self._args = (*self._arrays, inputs.arrays, a)
        self.inputs, self._dt_phys = inputs, m.opt.timestep
        self.uavs, self.stats, self.crashes = uavs, stats, crashes

    def load(self, kn: int, spin=None, yaw_rate=None) -> None:
        """A chunk of kn ticks: draws its noise; with a yaw reference, ``FastCascade.prepare``'s
        spin (kn, U) and the yaw rates (kn, U) (the kernel computes the rest of the
        reference, ``flight.loop_kernel._reference``)."""
        inp = self.inp
        if spin is not None:
            inp[:kn, :, _SPIN] = spin.real
            inp[:kn, :, _SPIN + 1] = spin.imag
        if yaw_rate is not None:
            inp[:kn, :, _RATE] = yaw_rate
        if self.est is not None:
            self.est.rng.standard_normal(out=self.noise[:kn])
        if self.extra is not None:
            self.extra.wind_rng.standard_normal(out=self.gusts[:kn])

    def crashed(self, mask: np.ndarray) -> None:
        self.state[:, _CRASHED] = mask

    def fly(self, k0: int, kn: int, t0: float, dt: float) -> None:
        """Fly the loaded chunk: ticks k0 ... k0 + kn - 1 of the flight (at t0 + k dt) and the
        physics after each (none after the flight's last tick). Python handles the events as
        the numpy path does: a contact (``CrashMonitor.contacts``), a sample whose state is not
        all well (``check_state``), a non-finite control (``nonfinite_ctrl``), then the
        crashed UAVs' rotors and forces off from that tick on."""
        a, args, crashes, uavs, stats = self._a, self._args, self.crashes, self.uavs, self.stats
        a[_K0], a[_KN] = k0, kn
        self.acc[:, 2] = -np.inf
        j, phase = 0, 0
        while True:
            r = run(*args, j, phase)
            j, event = r >> 3, r & 7
            if event == END or event == DONE:
                np.fmax(stats.max_command, self.acc[:, 2], out=stats.max_command)
                stats.clipped_ticks[:] = self.acc[:, 0]
                stats.min_r22[:] = self.acc[:, 1]
                return
            t = t0 + (k0 + j) * dt
            if event == CONTACT:  # of the last physics step
                crashes.contacts(self._md[1], t)
                self.crashed(crashes.crashed)
                phase = 1
                continue
            if event == NONFINITE:  # before physics step sub of tick j
                sub = int(a[_SUB])
                crashes.nonfinite_inputs(self.inputs, t + sub * self._dt_phys)
                self.crashed(crashes.crashed)
                phase = 3 + sub
                continue
            if event & 2:  # the sample's state is not all well
                np.copyto(uavs.cos_tilt, stats.r22[j])
                crashes.check_state(t)
            if event & 1:  # some rotor ctrl is not finite
                crashes.nonfinite_ctrl(t)
            hit = crashes.crashed  # rotors and forces off from this tick on
            uavs.ctrl[hit], stats.ctrl[j][hit], uavs.qfrc[hit] = 0.0, 0.0, 0.0
            self.crashed(hit)
            phase = 2
