"""The flight: every UAV of a plan flown in MuJoCo by the cascaded PD of ``flight.control``.

``fly(scenario, plan)`` builds the scene (``mjcf.scene``), starts each UAV at its plan's first
position at rest, and steps the physics at ``physics_dt`` with the controller every
``control_dt`` (all UAVs in one numpy call) and a log sample every ``log_dt``.

Loop, per control tick: ``mj_step1`` (kinematics and contacts of the current state, so the
controller reads fresh poses), crash checks, the controller writes ``MjData.ctrl``,
``mj_step2`` and ``mj_step(nstep - 1)`` finish the control period. The reference (cubic
Hermite of the plan, ``flight.reference``) and its feed-forward are computed for a chunk of
ticks at once, outside the per-tick path.

Yaw reference: ``[flight] yaw = "zero"`` (default) holds psi_r = 0, the case Eq. 31 is printed
for; ``"velocity"`` heads along the horizontal reference velocity (held below 0.5 m/s).

Crashes, per UAV, never hidden: terrain contact (any contact: UAVs collide with nothing
else), flip (tilt over 90 deg), non-finite state or control ("nan"), or leaving the world box
grown by ``BOX_MARGIN``. From its crash on a UAV is frozen (its collisions off, its rotors
stopped, its pose held at rest; the others fly on); ``crash_time``/``crash_reason`` record it
and its logged samples after the crash repeat the frozen pose. Contacts are checked every
control tick; flip, non-finite state and the box at every log sample.

Disturbances (``scenario.disturbances``, all zero by default, when the code paths below are
skipped entirely, so a zero disturbance is bit-identical to none): wind (``flight.wind``) as
``xfrc_applied`` = K w, mass/inertia/thrust errors scale the true model (the controller keeps
the nominal values), sensor noise on the position, velocity and attitude the controller reads
(stream "noise"), start jitter (stream "jitter").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path

import mujoco
import numpy as np

from contract.atomic import save_npz
from contract.errors import ScenarioError
from mjcf.quadrotor import airframe
from mjcf.scene import build_model, uav_index

from .control import FastCascade, make_law
from .reference import check_plan, heading, hermite
from .wind import gust_start, gust_step

__all__ = ["BOX_MARGIN", "Flight", "fly"]

BOX_MARGIN = 200.0  # m, a UAV this far outside the world box has crashed ("left the box")
_CHUNK = 1000  # control ticks whose reference is computed at once
_MAX_PROGRESS = 200  # progress calls at most


@dataclass(frozen=True, eq=False)
class Flight:
    """The logged flight, every log_dt, UAV axis first (SPEC.md ``flight.npz``)."""

    t: np.ndarray  # (M,) s
    names: tuple[str, ...]  # (U,)
    p: np.ndarray  # (U, M, 3) m, MuJoCo body position, world ENU
    v: np.ndarray  # (U, M, 3) m/s, body linear velocity, world ENU
    rpy: np.ndarray  # (U, M, 3) rad, roll pitch yaw (ZYX) of the body
    rotor_speed: np.ndarray  # (U, M, 4) rad/s (NaN if the model gives no thrust coefficient)
    ref_p: np.ndarray  # (U, M, 3) m, the reference fed to the controller at that step
    ref_v: np.ndarray  # (U, M, 3) m/s
    crash_time: np.ndarray  # (U,) s, NaN if no crash
    crash_reason: tuple[str, ...]  # (U,) "" if none, else "terrain contact", "flip", ...

    def save(self, path: str | Path) -> None:
        """Write ``flight.npz`` (atomically) with exactly the fields' names as keys."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self)}
        arrays["names"] = np.array(self.names, dtype=str)
        arrays["crash_reason"] = np.array(self.crash_reason, dtype=str)
        save_npz(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> Flight:
        with np.load(path, allow_pickle=False) as z:
            data = {f.name: z[f.name] for f in fields(cls)}
        data["names"] = tuple(str(n) for n in data["names"])
        data["crash_reason"] = tuple(str(r) for r in data["crash_reason"])
        return cls(**data)

    def tracking_error(self) -> np.ndarray:
        """(U, M) m, |p - ref_p|."""
        return np.linalg.norm(self.p - self.ref_p, axis=-1)


def _ratio(big: float, small: float, key: str, what: str) -> int:
    n = round(big / small)
    if n < 1 or abs(n * small - big) > 1e-9 * max(big, 1.0):
        raise ScenarioError(f"must be a whole multiple of {what} ({big:g} / {small:g})", key=key)
    return n


def fly(scenario, plan, *, progress: Callable[[float], None] | None = None) -> Flight:
    """Fly ``plan`` (any object with t (N,), names (U,), p, v, a (U, N, 3)) in MuJoCo.

    progress: called with the fraction done, at most a few hundred times.
    Raises ValueError for a malformed plan or one whose names differ from the scenario's,
    ScenarioError for a refused quadrotor model or inconsistent rates.
    """
    return _fly(scenario, plan, progress=progress, disturbed=None)


def _disturbed(dist) -> bool:
    """Whether any disturbance is non-zero (gust_length is a scale, not a disturbance)."""
    return any(
        np.any(np.asarray(getattr(dist, f.name)) != 0)
        for f in fields(dist)
        if f.name != "gust_length"
    )


class _Uavs:
    """Numpy views of MjData reaching all UAVs at once (MjData's buffers never move)."""

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData, idx) -> None:
        u = len(idx.body)
        q0, v0, b0, a0 = (
            int(x) for x in (idx.qpos[0], idx.dof[0], idx.body[0], idx.actuator[0, 0])
        )
        self.n = u
        self.qpos = d.qpos[q0 : q0 + 7 * u].reshape(u, 7)
        self.qvel = d.qvel[v0 : v0 + 6 * u].reshape(u, 6)
        self.pos, self.vel = self.qpos[:, :3], self.qvel[:, :3]
        self.xmat = d.xmat[b0 : b0 + u]
        self.cos_tilt = self.xmat[:, 8]
        self.ctrl_flat = d.ctrl[a0 : a0 + 4 * u]
        self.ctrl = self.ctrl_flat.reshape(u, 4)
        self.xfrc = d.xfrc_applied[b0 : b0 + u]


class _Crashes:
    """Per-UAV crash bookkeeping and the freeze of a crashed UAV."""

    def __init__(self, m: mujoco.MjModel, uavs: _Uavs, idx, world) -> None:
        u = uavs.n
        self.m, self.uavs, self.idx = m, uavs, idx
        self.crashed = np.zeros(u, bool)
        self.any = False
        self.time = np.full(u, np.nan)
        self.reason = [""] * u
        self.hold = np.zeros((u, 7))
        self.last_good = uavs.qpos.copy()  # the last finite pose, from the log samples
        self.lo = np.array(world.lo) - BOX_MARGIN
        self.hi = np.array(world.hi) + BOX_MARGIN
        self._qpos_flat = uavs.qpos.reshape(-1)
        self._ones = np.ones(7 * u)
        self._tmp = np.zeros((u, 3))

    def crash(self, i: int, why: str, t: float) -> None:
        if self.crashed[i]:
            return
        q = self.uavs.qpos[i]
        self.crashed[i], self.any = True, True
        self.time[i], self.reason[i] = t, why
        self.hold[i] = q if np.all(np.isfinite(q)) else self.last_good[i]
        self.m.geom_contype[self.idx.geoms[i]] = 0
        self.m.geom_conaffinity[self.idx.geoms[i]] = 0

    def freeze(self) -> None:
        """Hold every crashed UAV at its pose, at rest, rotors off, before a tick."""
        c = self.crashed
        self.uavs.qpos[c] = self.hold[c]
        self.uavs.qvel[c] = 0.0

    def contacts(self, d: mujoco.MjData, t: float) -> None:
        """Any contact is a terrain contact (UAVs collide with the terrain only)."""
        owner = self.idx.geom_owner
        for c in range(d.ncon):
            for g in (d.contact.geom1[c], d.contact.geom2[c]):
                if owner[g] >= 0:
                    self.crash(int(owner[g]), "terrain contact", t)

    def check_state(self, t: float) -> None:
        """Flip, non-finite state, out of the box (at log samples). A few fused numpy calls
        decide that all is well; only then is each UAV looked at."""
        q, flat, tmp = self.uavs.qpos, self._qpos_flat, self._tmp
        fine = math.isfinite(flat.dot(self._ones)) and self.uavs.cos_tilt.min() >= 0.0
        if fine:
            np.subtract(self.uavs.pos, self.lo, tmp)
            fine = tmp.min() >= 0.0
            np.subtract(self.hi, self.uavs.pos, tmp)
            fine = fine and tmp.min() >= 0.0
        if fine:
            np.copyto(self.last_good, q)
            return
        bad = ~np.all(np.isfinite(q), axis=1)
        flip = self.uavs.cos_tilt < 0.0
        out = np.any((q[:, :3] < self.lo) | (q[:, :3] > self.hi), axis=1)
        for i in np.flatnonzero((bad | flip | out) & ~self.crashed):
            self.crash(int(i), "nan" if bad[i] else ("flip" if flip[i] else "left the box"), t)
        ok = ~bad & ~self.crashed
        self.last_good[ok] = q[ok]

    def nonfinite_ctrl(self, t: float) -> None:
        for i in np.flatnonzero(~np.all(np.isfinite(self.uavs.ctrl), axis=1)):
            self.crash(int(i), "nan", t)


class _Disturber:
    """Sensor noise and wind for one flight (only built when a disturbance is non-zero)."""

    def __init__(self, scenario, uavs: _Uavs, frame, dt: float) -> None:
        dist, u = scenario.disturbances, uavs.n
        self.uavs, self.dist, self.dt = uavs, dist, dt
        self.noise = dist.noise_position > 0 or dist.noise_velocity > 0 or dist.noise_attitude > 0
        self.noise_rng = scenario.rng("noise")
        self.qpos = uavs.qpos.copy()  # what the controller reads: measured states
        self.qvel = uavs.qvel.copy()
        self.cos_tilt = np.ones(u)
        self.wind_rng = scenario.rng("wind")
        self.steady = np.asarray(dist.wind, float)
        self.drag = np.asarray(frame.drag, float)
        self.gust = gust_start(self.wind_rng, u, dist.gust_sigma)
        self.air = np.zeros((u, 3))

    def measure(self, fast) -> None:
        """Noisy copies of position and velocity, noisy attitude in ``fast``."""
        dist, uavs, u = self.dist, self.uavs, self.uavs.n
        n = self.noise_rng.standard_normal((3, u, 3))
        np.copyto(self.qpos, uavs.qpos)
        np.copyto(self.qvel, uavs.qvel)
        self.qpos[:, :3] += dist.noise_position * n[0]
        self.qvel[:, :3] += dist.noise_velocity * n[1]
        fast.meas += dist.noise_attitude * n[2, :, :2].T
        fast.yaw += dist.noise_attitude * n[2, :, 2]
        np.multiply(np.cos(fast.meas[0]), np.cos(fast.meas[1]), out=self.cos_tilt)

    def wind(self, crashed: np.ndarray) -> None:
        """Advance the gusts at each UAV's airspeed; apply K w as xfrc_applied."""
        dist = self.dist
        np.subtract(self.uavs.vel, self.steady, out=self.air)
        self.air -= self.gust
        gust_step(
            self.gust,
            self.wind_rng.standard_normal(self.gust.shape),
            np.linalg.norm(self.air, axis=1),
            dt=self.dt,
            sigma=dist.gust_sigma,
            length=dist.gust_length,
        )
        self.uavs.xfrc[:, :3] = self.drag * (self.steady + self.gust)
        self.uavs.xfrc[crashed, :3] = 0.0


def _perturb_model(m: mujoco.MjModel, idx, dist) -> None:
    """The true plant: scale mass, inertia and rotor gear (the controller keeps nominal ones)."""
    m.body_mass[idx.body] *= 1.0 + dist.mass_error
    m.body_inertia[idx.body] *= 1.0 + dist.inertia_error
    m.actuator_gear[idx.actuator.ravel()] *= 1.0 + dist.thrust_error
    d = mujoco.MjData(m)
    mujoco.mj_setConst(m, d)  # derived constants (subtree masses, ...) of the new masses


def _fly(scenario, plan, *, progress=None, disturbed: bool | None = None) -> Flight:
    """``fly``; disturbed=True forces the disturbance code paths (tests: zero is bit-identical)."""
    check_plan(plan)
    names = tuple(str(n) for n in plan.names)
    if names != scenario.names:
        raise ValueError(f"plan.names {names} differ from the scenario's UAVs {scenario.names}")
    fp, dist = scenario.flight, scenario.disturbances
    disturbed = _disturbed(dist) if disturbed is None else disturbed
    n_sub = _ratio(fp.control_dt, fp.physics_dt, "[flight] control_dt", "physics_dt")
    n_log = _ratio(fp.log_dt, fp.control_dt, "[flight] log_dt", "control_dt")
    frame = airframe(fp.quadrotor, resolve=scenario.resolve)
    law = make_law(frame, mode=fp.controller, integral=fp.integral)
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
        _perturb_model(m, idx, dist)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "hover"))
    uavs = _Uavs(m, d, idx)
    u = uavs.n

    t_plan = np.asarray(plan.t, float)
    p_plan, v_plan = np.asarray(plan.p, float), np.asarray(plan.v, float)
    start = p_plan[:, 0].copy()
    if disturbed and dist.start_jitter > 0:
        start += dist.start_jitter * scenario.rng("jitter").standard_normal((u, 3))
    uavs.pos[:] = start
    uavs.qvel[:] = 0.0
    mujoco.mj_forward(m, d)

    dt_ctrl = n_sub * m.opt.timestep
    n_samples = math.floor((t_plan[-1] - t_plan[0]) / fp.log_dt + 1e-9) + 1
    n_ticks = (n_samples - 1) * n_log  # the last sample is taken at tick n_ticks
    t0 = float(t_plan[0])
    log = {k: np.zeros((n_samples, u, 3)) for k in ("p", "v", "rpy", "ref_p", "ref_v")}
    log_ctrl = np.zeros((n_samples, u, 4))

    crashes = _Crashes(m, uavs, idx, scenario.world)
    extra = _Disturber(scenario, uavs, frame, dt_ctrl) if disturbed else None
    noisy = extra is not None and extra.noise
    fast = FastCascade(
        law,
        qpos=extra.qpos if noisy else uavs.qpos,
        qvel=extra.qvel if noisy else uavs.qvel,
        xmat=uavs.xmat,
        out=uavs.ctrl,
        cos_tilt=extra.cos_tilt if noisy else None,
        dt=dt_ctrl,
        yaw_ref=fp.yaw == "velocity",
        clamp=False,  # MuJoCo clamps ctrl to ctrlrange (every rotor actuator is ctrllimited)
    )
    velocity_yaw = fp.yaw == "velocity"
    yaw_last = np.zeros(u)

    step1, step2, step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step
    measure, tick = fast.measure, fast._tick
    isfinite, ctrl_sum, ones = math.isfinite, uavs.ctrl_flat.dot, np.ones(4 * u)
    rest = n_sub - 1
    chunk = max(_CHUNK, -(-(n_ticks + 1) // _MAX_PROGRESS))
    j_log = 0
    for k0 in range(0, n_ticks + 1, chunk):
        kn = min(chunk, n_ticks + 1 - k0)
        times = t0 + dt_ctrl * np.arange(k0, k0 + kn)
        ref_p, ref_v, ref_a = hermite(t_plan, p_plan, v_plan, times)
        yaw_ref = yaw_rate = None
        if velocity_yaw:
            yaw_ref, yaw_rate = heading(ref_v, ref_a, last=yaw_last)
            yaw_last = yaw_ref[-1].copy()
        ff, spin = fast.prepare(ref_p, ref_v, ref_a, yaw_ref)
        # Per-tick views made in one go (indexing an array each tick costs more).
        ffs, spins, refs = list(ff), list(spin), list(ref_p)
        rates = [None] * kn if yaw_rate is None else list(yaw_rate)
        for j in range(kn):
            if crashes.any:
                crashes.freeze()
            step1(m, d)
            if d.ncon:
                crashes.contacts(d, t0 + (k0 + j) * dt_ctrl)
            measure()
            if (k0 + j) % n_log == 0:
                crashes.check_state(t0 + (k0 + j) * dt_ctrl)
                log["p"][j_log] = uavs.pos
                log["v"][j_log] = uavs.vel
                fast.rpy(out=log["rpy"][j_log])
                log["ref_p"][j_log] = ref_p[j]
                log["ref_v"][j_log] = ref_v[j]
                np.clip(uavs.ctrl, frame.ctrl_range[:, 0], frame.ctrl_range[:, 1], log_ctrl[j_log])
                j_log += 1
                if k0 + j == n_ticks:
                    break
            if noisy:
                extra.measure(fast)
            tick(ffs[j], spins[j], refs[j], rates[j])
            if not isfinite(ctrl_sum(ones)):
                crashes.nonfinite_ctrl(t0 + (k0 + j) * dt_ctrl)
            if crashes.any:
                uavs.ctrl[crashes.crashed] = 0.0
            if extra is not None:
                extra.wind(crashes.crashed)
            step2(m, d)
            if rest:
                step(m, d, rest)
        if progress is not None:
            progress(min(1.0, (k0 + kn) / (n_ticks + 1)))

    def per_uav(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(a.transpose(1, 0, 2))

    return Flight(
        t=t0 + fp.log_dt * np.arange(n_samples),
        names=names,
        p=per_uav(log["p"]),
        v=per_uav(log["v"]),
        rpy=per_uav(log["rpy"]),
        rotor_speed=per_uav(frame.rotor_speed(log_ctrl)),
        ref_p=per_uav(log["ref_p"]),
        ref_v=per_uav(log["ref_v"]),
        crash_time=crashes.time,
        crash_reason=tuple(crashes.reason),
    )
