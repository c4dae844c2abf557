"""The flight: every UAV of a plan flown in MuJoCo by the cascaded PD of ``flight.control``.

``fly(scenario, plan, world=world)`` builds the scene over ``world``'s surface (``mjcf.scene``),
starts each UAV at its plan's first position at rest, and steps the physics at ``physics_dt`` with the controller every
``control_dt`` (all UAVs in one call) and a log sample every ``log_dt``.

Loop, per control tick, in compiled code (``flight.loop_kernel.run``, numba; Python entered
once per chunk of ticks and at crash events, ``flight.compiled``): the reference (the cubic
Hermite of the plan, ``contract.hermite``) and its feed-forward, the controller reading
qpos and qvel (the rotation matrices from the free joints' quaternions: MjData.xmat is one
physics step old), ``MjData.ctrl`` and ``qfrc_applied`` (wind and rotor drag) written, then
``n_sub`` physics steps, each after the check of its inputs (``flight.mj_inputs``). Contacts
(``d.ncon``, of the last physics step) are looked at every tick, everything else at the log
samples. The same source interpreted (``NUMBA_DISABLE_JIT=1``) is its reference.

Yaw reference: ``[flight] yaw = "zero"`` (default) holds psi_r = 0, the case Eq. 31 is printed
for; ``"velocity"`` heads along the horizontal reference velocity (held below 0.5 m/s).

Crashes (``flight.crashes``), per UAV, never hidden: ``crash_time``/``crash_reason`` record
them and a crashed UAV's logged samples after the crash repeat its frozen pose.
Disturbances (``flight.disturbances``) run only when one is non-zero. The realistic plant
(``[flight] plant``, ``flight.plant``): the rotor lag is MuJoCo's actuator dynamics (the scene's),
the controller reads the sensed state (``flight.plant``) instead of MjData, and the rotor drag
adds to the applied force each tick. Per tick the rotor ctrl and R22 feed ``flight.tick_stats`` (the
flyability accumulators); logged rotor speeds come from the actuator forces MuJoCo applied.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from contract.errors import ScenarioError
from mjcf.options import prepare_for_flight
from mjcf.quadrotor import airframe
from mjcf.scene import build_model, uav_index
from mjcf.timestep import with_physics_dt

from .control import make_law
from .controllers import compensates_lag, provenance
from .crashes import CrashMonitor
from .design import attitude_lag
from .disturbances import Disturber, is_disturbed, perturb_model
from .mj_inputs import MjInputs
from .plant import Estimator, Plant, sensing_of
from .record import Flight
from .reference import check_plan, heading, hermite
from .state_views import StateViews, com_offset
from .tick_stats import TickStats

__all__ = ["Flight", "fly", "prepare", "torque_coefficient", "whole_multiple"]

_CHUNK = 1000  # control ticks per compiled call (at least)
_MAX_PROGRESS = 200  # progress calls at most


def whole_multiple(big: float, small: float, key: str, what: str) -> int:
    n = round(big / small)
    if n < 1 or abs(n * small - big) > 1e-9 * max(big, 1.0):
        raise ScenarioError(f"must be a whole multiple of {what} ({big:g} / {small:g})", key=key)
    return n


@dataclass(frozen=True)
class _Counts:
    """The flight's rates and counts."""

    n_sub: int  # physics steps per control tick
    n_log: int  # control ticks per log sample
    n_samples: int
    n_ticks: int  # the last sample's tick
    chunk: int  # ticks per compiled call

    @classmethod
    def of(cls, fp, t_plan: np.ndarray) -> _Counts:
        n_sub = whole_multiple(fp.control_dt, fp.physics_dt, "[flight] control_dt", "physics_dt")
        n_log = whole_multiple(fp.log_dt, fp.control_dt, "[flight] log_dt", "control_dt")
        n_samples = math.floor((t_plan[-1] - t_plan[0]) / fp.log_dt + 1e-9) + 1
        n_ticks = (n_samples - 1) * n_log
        chunk = max(_CHUNK, -(-(n_ticks + 1) // _MAX_PROGRESS))
        return cls(n_sub, n_log, n_samples, n_ticks, chunk)


def fly(
    scenario,
    plan,
    *,
    world,
    progress: Callable[[float], None] | None = None,
    disturbed: bool | None = None,
    timings: dict | None = None,
    controller=None,
    start_yaw=None,
    model=None,
) -> Flight:
    """Fly ``plan`` (any object with t (N,), names (U,), p, v, a (U, N, 3)) in MuJoCo.

    world: the ``terrain.world.World`` (or anything with its ``.surface``) the scene is built
    over (``mjcf.scene.build_model``).
    progress: called with the fraction done, at most a few hundred times.
    disturbed: None decides from ``scenario.disturbances`` whether the disturbance code paths
    run; True forces them (a test shows that zero disturbances through them are bit-identical).
    controller: the ``flight.controllers.ControllerSpec`` of ``[flight] controller`` when the
    caller resolved it already (``Setup.controller``); None resolves it here.
    start_yaw: (U,) rad, each UAV's heading at the start (about world z; None: 0), e.g. the
    pre-flight check's yaw step (``flight.preflight``).
    model: the compiled scene of this scenario over this world (``mjcf.scene.build_model``),
    built once by a caller that flies it many times (a suite's runs of one mission); it is
    copied, never changed; None builds it here.
    timings: a dict to receive wall seconds: "setup" (the scene built, the objects made),
    "loop" (the flight proper, from the first tick to the last sample), and "loop_cpu" (its
    process CPU seconds).
    Raises ValueError for a malformed plan or one whose names differ from the scenario's,
    ScenarioError for a refused quadrotor model or inconsistent rates.
    """
    wall0 = time.perf_counter()
    comp, frame, names, counts = prepare(
        scenario,
        plan,
        world=world,
        disturbed=disturbed,
        controller=controller,
        start_yaw=start_yaw,
        model=model,
    )
    wall1, cpu1 = time.perf_counter(), time.process_time()
    _fly_chunks(comp, plan, counts, scenario.flight.yaw == "velocity", progress)
    if timings is not None:
        timings["setup"], timings["loop"] = wall1 - wall0, time.perf_counter() - wall1
        timings["loop_cpu"] = time.process_time() - cpu1
    return _flight(comp, frame, names, counts, scenario.flight.log_dt)


def prepare(scenario, plan, *, world, disturbed: bool | None = None, chunk: int | None = None,
            controller=None, start_yaw=None, model=None):  # fmt: skip
    """``fly``'s steps before its first tick: the plan checked, the physics step resolved
    (``mjcf.timestep``: a scenario built without the loader), the scene built and started, the
    flight's objects and its compiled loop made. Returns (the ``CompiledTick``, the airframe,
    the names, the counts); chunk: ticks per compiled call instead of fly's; controller,
    start_yaw and model: as ``fly``'s."""
    scenario = with_physics_dt(scenario)
    names = _names(scenario, plan)
    dist = scenario.disturbances
    disturbed = is_disturbed(dist) if disturbed is None else disturbed
    counts = _Counts.of(scenario.flight, np.asarray(plan.t, float))
    if chunk is not None:
        counts = dataclasses.replace(counts, chunk=int(chunk))
    frame = airframe(scenario.flight.quadrotor, resolve=scenario.resolve)
    m, d, idx, uavs = _scene(scenario, world, frame, names, disturbed, model)
    _start(scenario, plan, m, d, uavs, disturbed, start_yaw)
    comp = _loop(scenario, plan, frame, m, d, idx, uavs, counts, disturbed, controller)
    return comp, frame, names, counts


def _names(scenario, plan) -> tuple[str, ...]:
    check_plan(plan)
    names = tuple(str(n) for n in plan.names)
    if names != scenario.names:
        raise ValueError(f"plan.names {names} differ from the scenario's UAVs {scenario.names}")
    return names


def _scene(scenario, world, frame, names, disturbed, model=None):
    """The flight's model (``mjcf.prepare_for_flight``, the true plant's errors applied) and
    data at the hover keyframe, the UAVs' index and views; ``model``: the compiled scene to
    copy (None: built here)."""
    m = build_model(scenario, world, frame=frame) if model is None else copy.copy(model)
    idx = uav_index(m, names, frame)
    if not idx.contiguous:
        raise ValueError("the scene's UAVs are not laid out one after another")
    prepare_for_flight(m, idx, frame)
    if disturbed:
        perturb_model(m, idx, scenario.disturbances)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "hover"))
    return m, d, idx, StateViews.of(d, idx)


def _start(scenario, plan, m, d, uavs, disturbed, start_yaw=None) -> None:
    """Each UAV at its plan's first position (jittered: stream "jitter"), at rest, level,
    headed start_yaw (U,) rad (None: 0)."""
    dist = scenario.disturbances
    start = np.asarray(plan.p, float)[:, 0].copy()
    if disturbed and dist.start_jitter > 0:
        start += dist.start_jitter * scenario.rng("jitter").standard_normal((uavs.n, 3))
    uavs.pos[:] = start
    if start_yaw is not None:  # a rotation about world z: q = (cos y/2, 0, 0, sin y/2)
        half = 0.5 * np.broadcast_to(np.asarray(start_yaw, float), (uavs.n,))
        uavs.qpos[:, 3:7] = 0.0
        uavs.qpos[:, 3], uavs.qpos[:, 6] = np.cos(half), np.sin(half)
    uavs.qvel[:] = 0.0
    mujoco.mj_forward(m, d)


def _loop(scenario, plan, frame, m, d, idx, uavs, counts, disturbed, controller):
    """The flight's objects (crash book, disturbances, plant, law, statistics) and the
    compiled loop over them."""
    from .compiled import CompiledTick, Loop  # numba: imported only when flown

    fp, dist, u = scenario.flight, scenario.disturbances, uavs.n
    dt_ctrl = counts.n_sub * m.opt.timestep
    rotor_drag = frame.rotor_drag if fp.plant == "realistic" else None
    law, python, spec = _control(scenario, frame, rotor_drag, controller)
    crashes = CrashMonitor(m, uavs, idx, scenario.world)
    inputs = MjInputs(m, d, idx)
    extra = Disturber(scenario, u, frame) if disturbed else None
    predict = law.mode != "paper"  # the paper mode reads the delayed position as it is
    plant = Plant(
        sensing_of(scenario), dt_ctrl, predict, frame.mass, rotor_drag, com_offset(m, idx)
    )
    est = Estimator(plant.lag, uavs, scenario.rng("noise")) if plant.sensing.active else None
    scale = 1.0 + dist.thrust_error if disturbed else 1.0
    true_mass = frame.mass * (1.0 + dist.mass_error) if disturbed else frame.mass
    stats = TickStats(frame, u, thrust_scale=scale, weight=true_mass * frame.gravity)
    a0 = int(idx.actuator[0, 0])
    force = d.actuator_force[a0 : a0 + 4 * u].reshape(u, 4)  # gain act + bias, force-limited
    t_plan = np.asarray(plan.t, float)
    loop = Loop(float(t_plan[0]), counts.n_ticks, counts.n_log, counts.n_sub)
    lag, rotor = rotor_lag(m, d, idx, counts.n_sub)
    inverted = compensates_lag(spec)
    record = law.record(
        dt=dt_ctrl, track_yaw=fp.yaw == "velocity", external=python is not None,
        lag=lag if inverted else None, preview=attitude_lag(law.gains) if inverted else 0.0,
        body_drag=inverted and plant.rotor_drag is not None,
    )  # fmt: skip
    comp = CompiledTick(
        record, plant, est, extra, uavs, stats, crashes, inputs, force, m, d,
        (t_plan, plan.p, plan.v), loop, chunk=counts.chunk, n_samples=counts.n_samples,
        python=python, rotor=rotor,
    )  # fmt: skip
    comp.provenance = provenance(spec)
    return comp


def rotor_lag(m, d, idx, n_sub: int) -> tuple[np.ndarray, np.ndarray]:
    """(4,) each rotor's filter decay over a control period of n_sub physics steps (MuJoCo's
    actuator dynamics: "filterexact" exp(-n h / tau), "filter" (1 - h / tau)^n, none 0), and
    (U, 4) the filters' state in MjData (the start's: the hover thrust; 0 without a filter)."""
    h, acts = m.opt.timestep, idx.actuator
    lag = np.zeros(4)
    for c, a in enumerate(acts[0]):
        tau, kind = float(m.actuator_dynprm[a, 0]), int(m.actuator_dyntype[a])
        if kind == int(mujoco.mjtDyn.mjDYN_FILTEREXACT):
            lag[c] = math.exp(-n_sub * h / tau)
        elif kind == int(mujoco.mjtDyn.mjDYN_FILTER):
            lag[c] = (1.0 - h / tau) ** n_sub
    adr = m.actuator_actadr[acts]
    rotor = np.where(adr >= 0, d.act[np.maximum(adr, 0)], 0.0) if m.na else np.zeros(acts.shape)
    return lag, np.ascontiguousarray(rotor, float)


def _control(scenario, frame, rotor_drag, spec=None):
    """The flight's control law (``ControlLaw``: its gains designed for the airframe and the
    plant, ``flight.design``; the rotor drag (3,) 1/s or None compensated in world axes by the
    default law where it does not invert the lag, else in body axes by the tick, ``body_drag``),
    for a controller written in Python its
    ``flight.external.PythonControl`` (else None), and the ``ControllerSpec`` of
    ``[flight] controller`` (``flight.controllers``; spec: resolved already, else here)."""
    from .controllers import context_for, load_controller

    fp = scenario.flight
    if spec is None:
        spec = load_controller(fp.controller, resolve=scenario.resolve)
    context = context_for(scenario, frame, spec)
    instance = spec.cls(context) if spec.cls is not None else None
    gains = instance.gains() if instance is not None and spec.compiled else context.gains
    known = np.zeros(3)
    if rotor_drag is not None and not compensates_lag(spec):
        known = frame.mass * np.asarray(rotor_drag, float)
    law = make_law(frame, mode=spec.law or "default", integral=fp.integral, gains=gains,
                   extra_drag=known)  # fmt: skip
    if spec.compiled:
        return law, None, spec
    from .external import PythonControl

    instance.reset()
    return law, PythonControl(instance, frame, context.n_uavs, spec.name), spec


def _fly_chunks(comp, plan, counts, velocity_yaw: bool, progress) -> None:
    """Every tick, a chunk of them a call; the yaw reference per chunk when it follows the
    velocity (``flight.reference.heading``)."""
    n = counts.n_ticks + 1
    yaw_last = np.zeros(comp.uavs.n)
    for k0 in range(0, n, counts.chunk):
        kn = min(counts.chunk, n - k0)
        spin = yaw_rate = yaw_ref = None
        if velocity_yaw:
            times = comp.loop.t0 + comp.dt * np.arange(k0, k0 + kn)
            _, ref_v, ref_a = hermite(plan.t, plan.p, plan.v, times)
            yaw_ref, yaw_rate = heading(ref_v, ref_a, last=yaw_last)
            yaw_last = yaw_ref[-1].copy()
            spin = -np.exp(-1j * yaw_ref)  # times exp(i (yaw + pi)): exp(i (yaw - yaw_r))
            spin = np.stack([spin.real, spin.imag], axis=-1)
        comp.load(kn, spin, yaw_rate, yaw_ref)
        comp.fly(k0, kn)
        if progress is not None:
            progress(min(1.0, (k0 + kn) / n))


def _flight(comp, frame, names, counts, log_dt: float) -> Flight:
    """The ``Flight`` of the kernel's log and the loop's accumulators."""
    log, stats, crashes = comp.log, comp.stats, comp.crashes

    def per_uav(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(a.transpose(1, 0, 2))

    t0, dt = comp.loop.t0, comp.dt
    return Flight(
        t=t0 + log_dt * np.arange(counts.n_samples),
        names=names,
        p=per_uav(log.p),
        v=per_uav(log.v),
        rpy=per_uav(log.rpy),
        rotor_speed=per_uav(frame.speed_of_thrust(log.force * frame.thrust_per_force)),
        ref_p=per_uav(log.ref_p),
        ref_v=per_uav(log.ref_v),
        crash_time=crashes.time,
        crash_reason=tuple(crashes.reason),
        ref_a=per_uav(log.ref_a),
        ref_a_peak=np.ascontiguousarray(log.ref_a_peak.T),
        control_ticks=_ticks_flown(crashes.time, t0, dt, counts.n_ticks),
        clipped_ticks=stats.clipped_ticks,
        tilt_max=stats.tilt_max,
        thrust_margin_min=stats.thrust_margin_min,
        rotor_torque_coefficient=np.tile(torque_coefficient(frame), (len(names), 1)),
        controller=comp.provenance,
    )


def torque_coefficient(frame) -> np.ndarray:
    """(4,) N m s^2, each rotor's drag torque per squared speed d = b |tau_z per ctrl| /
    (thrust per ctrl): the rotor's yaw torque d w^2 and thrust b w^2 share one ctrl (NaN where
    the model gives no thrust coefficient b)."""
    per_ctrl = np.abs(np.asarray(frame.allocation, float)[3])
    return frame.thrust_coefficient * per_ctrl / np.asarray(frame.thrust_per_ctrl, float)


def _ticks_flown(crash_time: np.ndarray, t0: float, dt: float, n_ticks: int) -> np.ndarray:
    """(U,) control ticks each UAV flew (up to its crash)."""
    flown = np.full(len(crash_time), n_ticks, np.int64)
    hit = np.isfinite(crash_time)
    flown[hit] = np.minimum(n_ticks, np.floor((crash_time[hit] - t0) / dt + 1e-9).astype(int) + 1)
    return flown
