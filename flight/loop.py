"""The flight: every UAV of a plan flown in MuJoCo by the cascaded PD of ``flight.control``
(``flight.fast_cascade`` per tick).

``fly(scenario, plan)`` builds the scene (``mjcf.scene``), starts each UAV at its plan's first
position at rest, and steps the physics at ``physics_dt`` with the controller every
``control_dt`` (all UAVs in one call) and a log sample every ``log_dt``.

Loop, per control tick: the controller reads qpos and qvel (the rotation matrices from the
free joints' quaternions, ``state_views.xmat_of_quat``: MjData.xmat is one physics step old)
and writes ``MjData.ctrl`` (and ``qfrc_applied``: wind and rotor drag,
``state_views.apply_force``), then ``mj_step(m, d, nstep)`` flies the control period. The
default (``compiled=True``, ``COMPILED``) flies a chunk of ticks, their reference and their
physics steps in one compiled call (``flight.compiled``, numba: MuJoCo's C ``mj_step`` called
from compiled code, Python entered once per chunk and at crash events); ``compiled=False``
flies the numpy reference (``FastCascade`` and the plant's numpy objects, the reference (cubic
Hermite of the plan, ``flight.reference``) and its feed-forward computed for a chunk of ticks
at once, one ``mujoco.mj_step`` call a physics step, each after the check of its inputs,
``flight.mj_inputs``), the same flight to rounding (a test holds them
to 1e-9). Contacts (``d.ncon``, of the last physics step) are looked at every tick,
everything else at the log samples.

Yaw reference: ``[flight] yaw = "zero"`` (default) holds psi_r = 0, the case Eq. 31 is printed
for; ``"velocity"`` heads along the horizontal reference velocity (held below 0.5 m/s).

Crashes (``flight.crashes``), per UAV, never hidden: ``crash_time``/``crash_reason`` record
them and a crashed UAV's logged samples after the crash repeat its frozen pose.
Disturbances (``flight.disturbances``) run only when one is non-zero. The realistic plant
(``[flight] plant``, ``flight.plant``): the rotor lag is MuJoCo's actuator dynamics (the scene's),
the controller reads ``Estimator``'s buffers instead of MjData, and ``RotorDrag`` adds to
the applied force each tick. Per tick the rotor ctrl and R22 feed ``flight.tick_stats`` (the
flyability accumulators); logged rotor speeds come from the actuator forces MuJoCo applied.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import mujoco
import numpy as np

from contract.errors import ScenarioError
from mjcf.quadrotor import airframe
from mjcf.scene import build_model, uav_index

from .control import make_law
from .crashes import CrashMonitor
from .disturbances import Disturber, is_disturbed, perturb_model
from .fast_cascade import FastCascade
from .mj_inputs import MjInputs
from .plant import Estimator, RotorDrag, sensing_of
from .record import Flight
from .reference import check_plan, heading, hermite
from .state_views import StateViews, apply_force, com_offset, rpy_of_xmat, xmat_of_quat
from .tick_stats import TickStats

__all__ = ["Flight", "fly", "whole_multiple"]

_CHUNK = 1000  # control ticks whose reference is computed at once
_MAX_PROGRESS = 200  # progress calls at most
COMPILED = True  # fly()'s default tick: flight.compiled (numba); False: the numpy reference


def whole_multiple(big: float, small: float, key: str, what: str) -> int:
    n = round(big / small)
    if n < 1 or abs(n * small - big) > 1e-9 * max(big, 1.0):
        raise ScenarioError(f"must be a whole multiple of {what} ({big:g} / {small:g})", key=key)
    return n


def fly(
    scenario,
    plan,
    *,
    progress: Callable[[float], None] | None = None,
    disturbed: bool | None = None,
    compiled: bool | None = None,
    timings: dict | None = None,
) -> Flight:
    """Fly ``plan`` (any object with t (N,), names (U,), p, v, a (U, N, 3)) in MuJoCo.

    progress: called with the fraction done, at most a few hundred times.
    disturbed: None decides from ``scenario.disturbances`` whether the disturbance code paths
    run; True forces them (a test shows that zero disturbances through them are bit-identical).
    compiled: the control tick compiled (``flight.compiled``) or the numpy reference (False);
    None takes ``COMPILED``.
    timings: a dict to receive wall seconds: "setup" (the scene built, the objects made),
    "loop" (the flight proper, from the first tick to the last sample), and "loop_cpu" (its
    process CPU seconds).
    Raises ValueError for a malformed plan or one whose names differ from the scenario's,
    ScenarioError for a refused quadrotor model or inconsistent rates.
    """
    wall0 = time.perf_counter()
    check_plan(plan)
    names = tuple(str(n) for n in plan.names)
    if names != scenario.names:
        raise ValueError(f"plan.names {names} differ from the scenario's UAVs {scenario.names}")
    fp, dist = scenario.flight, scenario.disturbances
    disturbed = is_disturbed(dist) if disturbed is None else disturbed
    n_sub = whole_multiple(fp.control_dt, fp.physics_dt, "[flight] control_dt", "physics_dt")
    n_log = whole_multiple(fp.log_dt, fp.control_dt, "[flight] log_dt", "control_dt")
    frame = airframe(fp.quadrotor, resolve=scenario.resolve)
    realistic = fp.plant == "realistic"
    rotor_drag = frame.rotor_drag if realistic else None
    known = (0.0, 0.0, 0.0) if rotor_drag is None else frame.mass * np.asarray(rotor_drag)
    law = make_law(frame, mode=fp.controller, integral=fp.integral, extra_drag=known)
    m = build_model(scenario, frame=frame)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET  # a NaN must show, not reset all
    m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL)
    idx = uav_index(m, names, frame)
    if not idx.contiguous:
        raise ValueError("the scene's UAVs are not laid out one after another")
    acts = idx.actuator.ravel()
    m.actuator_ctrllimited[acts] = 1  # the rotor limits (Airframe.ctrl_range) clamp in MuJoCo
    m.actuator_ctrlrange[acts] = np.tile(frame.ctrl_range, (len(names), 1))
    if disturbed:
        perturb_model(m, idx, dist)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "hover"))
    uavs = StateViews.of(d, idx)
    u = uavs.n
    xmat = np.zeros((u, 9))  # of the current quaternions (MjData's is a step old after mj_step)
    uavs = dataclasses.replace(uavs, xmat=xmat, cos_tilt=xmat[:, 8])

    t_plan = np.asarray(plan.t, float)
    p_plan, v_plan = np.asarray(plan.p, float), np.asarray(plan.v, float)
    start = p_plan[:, 0].copy()
    if disturbed and dist.start_jitter > 0:
        start += dist.start_jitter * scenario.rng("jitter").standard_normal((u, 3))
    uavs.pos[:] = start
    uavs.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    xmat_of_quat(uavs.qpos, xmat)
    sensing = sensing_of(scenario)

    dt_phys = m.opt.timestep
    dt_ctrl = n_sub * dt_phys
    n_samples = math.floor((t_plan[-1] - t_plan[0]) / fp.log_dt + 1e-9) + 1
    n_ticks = (n_samples - 1) * n_log  # the last sample is taken at tick n_ticks
    t0 = float(t_plan[0])
    log = {k: np.zeros((n_samples, u, 3)) for k in ("p", "v", "rpy", "ref_p", "ref_v")}
    log_force = np.zeros((n_samples, u, 4))
    ref_a_log = np.zeros((n_samples, u, 3))
    ref_a_peak = np.zeros((n_samples, u))  # max |a_r| over the ticks since the last sample
    a0 = int(idx.actuator[0, 0])
    force = d.actuator_force[a0 : a0 + 4 * u].reshape(u, 4)  # gain act + bias, force-limited

    crashes = CrashMonitor(m, uavs, idx, scenario.world)
    inputs = MjInputs(m, d, idx)
    extra = Disturber(scenario, uavs, frame, dt_ctrl) if disturbed else None
    noisy = sensing.active
    est = None
    if noisy:  # the default controller predicts the position over the latency; paper does not
        predict = fp.controller == "default"
        est = Estimator(sensing, uavs, scenario.rng("noise"), dt_ctrl, predict=predict)
        est.reset()
    drag = RotorDrag(uavs, frame.mass, rotor_drag) if rotor_drag is not None else None
    fast = FastCascade(
        law,
        qpos=est.qpos if noisy else uavs.qpos,
        qvel=est.qvel if noisy else uavs.qvel,
        xmat=uavs.xmat,
        out=uavs.ctrl,
        cos_tilt=est.cos_tilt if noisy else None,
        dt=dt_ctrl,
        yaw_ref=fp.yaw == "velocity",
        clamp=False,  # MuJoCo clamps ctrl to ctrlrange (every rotor actuator is ctrllimited)
    )
    velocity_yaw = fp.yaw == "velocity"
    yaw_last = np.zeros(u)

    step = mujoco.mj_step
    measure, tick = fast.measure, fast.tick
    isfinite, ctrl_sum, ones = math.isfinite, uavs.ctrl_flat.dot, np.ones(4 * u)
    chunk = max(_CHUNK, -(-(n_ticks + 1) // _MAX_PROGRESS))
    scale = 1.0 + dist.thrust_error if disturbed else 1.0
    true_mass = frame.mass * (1.0 + dist.mass_error) if disturbed else frame.mass
    stats = TickStats(frame, u, chunk, thrust_scale=scale, weight=true_mass * frame.gravity)
    ctrl_buf, r22_buf, r22 = stats.ctrl, stats.r22, uavs.cos_tilt
    com, forced = com_offset(m, idx), extra is not None or drag is not None
    comp = None
    if COMPILED if compiled is None else compiled:
        from .compiled import CompiledTick  # numba: imported only when used

        comp = CompiledTick(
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
            (t_plan, p_plan, v_plan),
            chunk=chunk,
            n_samples=n_samples,
            n_ticks=n_ticks,
            n_log=n_log,
            n_sub=n_sub,
            com=com,
        )
    copyto = np.copyto
    j_log = 0
    wall1, cpu1 = time.perf_counter(), time.process_time()
    for k0 in range(0, n_ticks + 1, chunk):
        kn = min(chunk, n_ticks + 1 - k0)
        if comp is not None:  # the chunk's ticks: reference, tick, physics compiled
            spin = yaw_rate = None
            if velocity_yaw:  # the yaw reference (flight.reference.heading) from numpy
                times = t0 + dt_ctrl * np.arange(k0, k0 + kn)
                ref_p, ref_v, ref_a = hermite(t_plan, p_plan, v_plan, times)
                yaw_ref, yaw_rate = heading(ref_v, ref_a, last=yaw_last)
                yaw_last = yaw_ref[-1].copy()
                spin = fast.prepare(ref_p, ref_v, ref_a, yaw_ref)[1]
            comp.load(kn, spin, yaw_rate)
            comp.fly(k0, kn, t0, dt_ctrl)
        else:  # the numpy reference
            times = t0 + dt_ctrl * np.arange(k0, k0 + kn)
            ref_p, ref_v, ref_a = hermite(t_plan, p_plan, v_plan, times)
            yaw_ref = yaw_rate = None
            if velocity_yaw:
                yaw_ref, yaw_rate = heading(ref_v, ref_a, last=yaw_last)
                yaw_last = yaw_ref[-1].copy()
            ff, spin = fast.prepare(ref_p, ref_v, ref_a, yaw_ref)
            acc = np.linalg.norm(ref_a, axis=-1)  # (kn, U)
            ks = np.arange(-(-k0 // n_log) * n_log, k0 + kn, n_log)  # the chunk's sample ticks
            for name, ref in (("ref_p", ref_p), ("ref_v", ref_v)):
                log[name][ks // n_log] = ref[ks - k0]
            ref_a_log[ks // n_log] = ref_a[ks - k0]
            # Per-tick views made in one go (indexing an array each tick costs more).
            ffs, spins, refs = list(ff), list(spin), list(ref_p)
            rates = [None] * kn if yaw_rate is None else list(yaw_rate)
            for j in range(kn):
                k = k0 + j
                if crashes.any:
                    crashes.freeze()
                if d.ncon:  # of the last physics step
                    crashes.contacts(d, t0 + k * dt_ctrl)
                xmat_of_quat(uavs.qpos, xmat)
                if k % n_log == 0:
                    crashes.check_state(t0 + k * dt_ctrl)
                    log["p"][j_log] = uavs.pos
                    log["v"][j_log] = uavs.vel
                    rpy_of_xmat(xmat, log["rpy"][j_log])
                    log_force[j_log] = force  # the last physics step's (gain act + bias)
                    j_log += 1
                    if k == n_ticks:
                        break
                measure()
                if noisy:
                    est.measure(fast)
                tick(ffs[j], spins[j], refs[j], rates[j])
                if not isfinite(ctrl_sum(ones)):
                    crashes.nonfinite_ctrl(t0 + k * dt_ctrl)
                if crashes.any:
                    uavs.ctrl[crashes.crashed] = 0.0
                copyto(ctrl_buf[j], uavs.ctrl)
                copyto(r22_buf[j], r22)
                if extra is not None:
                    extra.wind(crashes.crashed)
                if drag is not None:
                    drag.apply(extra.velocity if extra is not None else None, crashes.crashed)
                if forced:
                    apply_force(uavs.qfrc, xmat, com)
                for sub in range(n_sub):  # MuJoCo steps only finite inputs (flight.mj_inputs)
                    if not inputs.finite():
                        crashes.nonfinite_inputs(inputs, t0 + k * dt_ctrl + sub * dt_phys)
                    step(m, d)
            stats.add(min(kn, n_ticks - k0))  # the last sample's tick is not flown
            _peaks(acc, k0, n_log, ref_a_peak)
        if progress is not None:
            progress(min(1.0, (k0 + kn) / (n_ticks + 1)))

    if comp is not None:  # the kernel's log: p, v, rpy, force, ref_p, ref_v, ref_a, peak
        for c, name in enumerate(("p", "v", "rpy")):
            log[name] = comp.log[:, :, 3 * c : 3 * c + 3]
        log_force = comp.log[:, :, 9:13]
        log["ref_p"], log["ref_v"] = comp.log[:, :, 13:16], comp.log[:, :, 16:19]
        ref_a_log, ref_a_peak = comp.log[:, :, 19:22], comp.log[:, :, 22]
    if timings is not None:
        timings["setup"], timings["loop"] = wall1 - wall0, time.perf_counter() - wall1
        timings["loop_cpu"] = time.process_time() - cpu1

    def per_uav(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(a.transpose(1, 0, 2))

    return Flight(
        t=t0 + fp.log_dt * np.arange(n_samples),
        names=names,
        p=per_uav(log["p"]),
        v=per_uav(log["v"]),
        rpy=per_uav(log["rpy"]),
        rotor_speed=per_uav(frame.speed_of_thrust(log_force * frame.thrust_per_force)),
        ref_p=per_uav(log["ref_p"]),
        ref_v=per_uav(log["ref_v"]),
        crash_time=crashes.time,
        crash_reason=tuple(crashes.reason),
        ref_a=per_uav(ref_a_log),
        ref_a_peak=np.ascontiguousarray(ref_a_peak.T),
        control_ticks=_ticks_flown(crashes.time, t0, dt_ctrl, n_ticks),
        clipped_ticks=stats.clipped_ticks.copy(),
        tilt_max=stats.tilt_max,
        thrust_margin_min=stats.thrust_margin_min,
    )


def _peaks(acc: np.ndarray, k0: int, n_log: int, out: np.ndarray) -> None:
    """Fold a chunk of |a_r| (K, U) at ticks k0, k0 + 1, ... into ``out`` (M, U): sample i holds
    the max over ticks (i - 1) n_log + 1 ... i n_log (sample 0: tick 0)."""
    i = -(-np.arange(k0, k0 + acc.shape[0]) // n_log)  # ceil(k / n_log)
    keep = i < out.shape[0]
    np.maximum.at(out, i[keep], acc[keep])


def _ticks_flown(crash_time: np.ndarray, t0: float, dt: float, n_ticks: int) -> np.ndarray:
    """(U,) control ticks each UAV flew (up to its crash)."""
    flown = np.full(len(crash_time), n_ticks, np.int64)
    hit = np.isfinite(crash_time)
    flown[hit] = np.minimum(n_ticks, np.floor((crash_time[hit] - t0) / dt + 1e-9).astype(int) + 1)
    return flown
