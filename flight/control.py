"""The cascaded controllers of PAPER.md section 3 (Eqs. 29-32), for all UAVs in one call.

Pure functions of stacked state arrays (UAV axis first); nothing here touches MjData. Frames:
world ENU, body FLU, Euler angles roll phi, pitch theta, yaw psi in ZYX order, so that the
body z axis in the world is (c phi s theta c psi + s phi s psi, c phi s theta s psi - s phi c psi,
c phi c theta), as in Eq. 27.

Outer loop, two modes (``FlightParams.controller``):

``"paper"``, the equations as printed, made yaw-aware: the horizontal PD outputs (Eq. 31)
    u = Kp (p_r - p) + Kd (v_r - v) are rotated into the yaw frame of the body,
    theta_r = arcsin(u_xb / g), phi_r = -arcsin(u_yb / g) (the paper's Kpx = Kp / g,
    Kdx = Kd / g), and Eq. 32 uc1 = m (Kp_z e_z + Kd_z e_z' + g) / (cos phi cos theta)
    (its Kpz = m Kp_z). The arcsin argument is clipped only to [-1, 1], where arcsin is
    defined; the tilt is not bounded; no feed-forward, no drag compensation.
``"default"``, what a careful engineer adds: the plan's acceleration as feed-forward (its
    velocity is already in the D term), compensation of the linear drag K v / m, the exact
    inversion of Eq. 27's thrust direction (the wanted specific force f = a_r + PD + K v / m
    + g z: theta_r = arcsin(f_xb / |(f_xb, f_z)|), phi_r = -arcsin(f_yb / |f|), which is Eq. 31
    with the right denominators), arcsin arguments clipped to sin(tilt_max) (a 50 deg tilt
    limit: the scenarios allow 10 m/s^2 of horizontal acceleration, which takes
    atan(10 / 9.81) = 45.5 deg; with 35 deg the planner's 10 m/s^2 starts left a UAV 2.7 m
    behind), Eq. 32's 1 / (cos phi cos theta) bounded at 60 deg, and an optional position
    integral (``FlightParams.integral``) with clamping anti-windup.

Inner loop (both modes): attitude PD on the Euler errors with body rates as the derivative,
tau = I (Kp_att (eta_r - eta) - Kd_att omega) (+ Kd_att psi_r' on yaw), then the Eq. 28 mixer
(``flight.mixer``). The yaw error in the P term is bounded so that yaw asks for at most half
of the rotors' yaw authority at hover (``Gains.yaw_share``): the drag torque is weak (d / b =
0.024 m), and an unbounded yaw demand would clip rotors and steal thrust.

Gains (``Gains``), by pole placement on the double integrators the cascade reduces to: a PD
Kp = w^2, Kd = 2 zeta w places the closed-loop poles at natural frequency w, damping zeta.
Position w = 4 rad/s, zeta = 0.9 (a step in reference velocity of 2 m/s, the PD demo's start,
decays to under 0.05 m within 1 s); attitude w = 20 rad/s, zeta = 0.8, five times faster than
the position loop so the cascade separates, and 0.2 rad per control period at 100 Hz, where the
zero-order hold costs about 6 deg of phase; yaw w = 6 rad/s (the rotors' drag torque gives the
least authority). The paper mode's outer loops run at w = 2 rad/s: at 4 rad/s its unbounded
arcsin meets the PD demo's start (2 m/s of velocity error, Kd dv / g = 1.47 > 1) with a 90 deg
tilt command and the quadrotor flips at 0.3 s; at 2 rad/s it flies the demo (measured).
The integral adds a third real pole at w_i = 1 rad/s:
(s + w_i)(s^2 + 2 zeta w s + w^2) gives Kp = w^2 + 2 zeta w w_i, Kd = 2 zeta w + w_i,
Ki = w^2 w_i.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .mixer import mix

__all__ = [
    "ControlLaw",
    "FastCascade",
    "Gains",
    "cascade",
    "euler_from_xmat",
    "feedforward",
    "make_law",
    "tilt_reference",
]

Mode = Literal["default", "paper"]


@dataclass(frozen=True)
class Gains:
    """Loop bandwidths and damping ratios; the gains follow by pole placement (module doc)."""

    position_omega: float = 4.0  # rad/s, horizontal position loop natural frequency
    position_zeta: float = 0.9  # 1, its damping ratio
    altitude_omega: float = 4.0  # rad/s
    altitude_zeta: float = 0.9  # 1
    attitude_omega: float = 20.0  # rad/s, roll and pitch
    attitude_zeta: float = 0.8  # 1
    yaw_omega: float = 6.0  # rad/s
    yaw_zeta: float = 0.9  # 1
    paper_omega: float = 2.0  # rad/s, position and altitude loops of the "paper" mode
    integral_omega: float = 1.0  # rad/s, the integral's real pole (with integral on)
    integral_limit: float = 3.0  # m/s^2, bound of |Ki * integral| (anti-windup)
    yaw_share: float = 0.5  # 1, share of the rotors' yaw authority at hover the yaw P term may use
    tilt_max: float = math.radians(50.0)  # rad, default mode's tilt limit per axis
    thrust_tilt_max: float = math.radians(60.0)  # rad, bound of the 1/(c phi c theta) term


@dataclass(frozen=True, eq=False)
class ControlLaw:
    """Everything one controller tick needs, precomputed (arrays broadcast over UAVs).

    Accelerations are in m/s^2, forces in N, torques in N m.
    """

    mode: Mode
    mass: float  # kg, nominal
    gravity: float  # m/s^2
    kp: np.ndarray  # (3,) 1/s^2, position P gains (x, y, z), acceleration per metre
    kd: np.ndarray  # (3,) 1/s, position D gains
    ki: np.ndarray  # (3,) 1/s^3, position I gains (zero without integral)
    kv: np.ndarray  # (3,) 1/s, gain on the measured velocity: kd - K/m (default), kd (paper)
    integral_max: np.ndarray  # (3,) m s, clamp of the integral state (Ki * it <= limit)
    att_kp: np.ndarray  # (3,) N m/rad, I * attitude P gain, (roll, pitch, yaw)
    att_kd: np.ndarray  # (3,) N m s/rad, I * attitude D gain
    arg_max: float  # 1, bound of the arcsin arguments (1 in paper mode)
    yaw_err_max: (
        float  # rad, bound of the yaw error in the P term (keeps yaw from saturating rotors)
    )
    cos_min: float  # 1, lower bound of cos phi cos theta in Eq. 32 (paper mode: 1e-3, finite)
    inverse: np.ndarray  # (4, 4) the mixer (inverse allocation)
    ctrl_lo: np.ndarray  # (4,) ctrl limits
    ctrl_hi: np.ndarray  # (4,)
    signs: np.ndarray = field(default_factory=lambda: np.array([-1.0, 1.0]))  # (2,)

    @property
    def integral(self) -> bool:
        return bool(np.any(self.ki))


def make_law(frame, *, mode: Mode = "default", integral: bool = False, gains: Gains = Gains()):
    """The ``ControlLaw`` of a quadrotor (``mjcf.quadrotor.Airframe``, nominal values)."""
    if mode not in ("default", "paper"):
        raise ValueError(f"controller mode must be 'default' or 'paper', not {mode!r}")
    g = gains
    paper = mode == "paper"
    w = np.array([g.position_omega, g.position_omega, g.altitude_omega])
    if paper:
        w = np.full(3, g.paper_omega)
    z = np.array([g.position_zeta, g.position_zeta, g.altitude_zeta])
    kp, kd, ki = w**2, 2 * z * w, np.zeros(3)
    if integral and mode == "default":
        wi = g.integral_omega
        kp, kd, ki = w**2 + 2 * z * w * wi, 2 * z * w + wi, w**2 * wi
    drag = np.array(frame.drag) / frame.mass
    inertia = np.array(frame.inertia)
    wa = np.array([g.attitude_omega, g.attitude_omega, g.yaw_omega])
    za = np.array([g.attitude_zeta, g.attitude_zeta, g.yaw_zeta])
    return ControlLaw(
        mode=mode,
        mass=frame.mass,
        gravity=frame.gravity,
        kp=kp,
        kd=kd,
        ki=ki,
        kv=kd if paper else kd - drag,
        integral_max=np.divide(g.integral_limit, ki, out=np.zeros(3), where=ki > 0),
        yaw_err_max=g.yaw_share * _yaw_authority(frame) / (inertia[2] * wa[2] ** 2),
        att_kp=inertia * wa**2,
        att_kd=inertia * 2 * za * wa,
        arg_max=1.0 if paper else math.sin(g.tilt_max),
        cos_min=1e-3 if paper else math.cos(g.thrust_tilt_max),
        inverse=np.asarray(frame.inverse, float),
        ctrl_lo=np.asarray(frame.ctrl_range, float)[:, 0].copy(),
        ctrl_hi=np.asarray(frame.ctrl_range, float)[:, 1].copy(),
    )


def _yaw_authority(frame) -> float:
    """N m, the largest yaw torque the rotors give at hover thrust with no roll or pitch torque
    (the hover ctrl moved along the pure-yaw direction until a rotor reaches a limit)."""
    c0 = frame.hover_ctrl
    dc = frame.inverse @ np.array([0.0, 0.0, 0.0, 1.0])  # ctrl per N m of yaw torque
    lo, hi = frame.ctrl_range[:, 0], frame.ctrl_range[:, 1]
    with np.errstate(divide="ignore"):
        room = np.where(dc > 0, (hi - c0) / dc, np.where(dc < 0, (lo - c0) / dc, np.inf))
    return float(np.min(room))


def feedforward(law: ControlLaw, ref_p: np.ndarray, ref_v: np.ndarray, ref_a: np.ndarray):
    """(..., 3) m/s^2, the reference part of the outer loop, for any number of ticks at once.

    The position loop's command is ``ff - kp * p - kv * v (+ ki * integral)``, with
    default: ff = a_r + kp p_r + kd v_r + g z (so the command is the specific force, drag
        compensated, since kv = kd - K/m);
    paper:   ff = kp p_r + kd v_r + g z (no acceleration feed-forward, no drag compensation).
    ref_*: (..., 3) m, m/s, m/s^2, world ENU.
    """
    ff = law.kp * ref_p + law.kd * ref_v
    if law.mode == "default":
        ff += ref_a
    ff[..., 2] += law.gravity
    return ff


def euler_from_xmat(xmat: np.ndarray) -> np.ndarray:
    """(U, 3) rad, roll pitch yaw (ZYX) from (U, 9) row-major rotation matrices (body to world).

    roll = atan2(R21, R22), pitch = -asin(R20), yaw = atan2(R10, R00).
    """
    xmat = np.asarray(xmat)
    return np.stack(
        [
            np.arctan2(xmat[:, 7], xmat[:, 8]),
            -np.arcsin(np.clip(xmat[:, 6], -1.0, 1.0)),
            np.arctan2(xmat[:, 3], xmat[:, 0]),
        ],
        axis=1,
    )


def _wrap(angle: np.ndarray) -> np.ndarray:
    """rad, into [-pi, pi)."""
    return np.remainder(angle + math.pi, 2 * math.pi) - math.pi


def tilt_reference(law: ControlLaw, force: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(U, 2) rad, [phi_r, theta_r] of Eq. 31 (yaw-aware) for the outer loop's output.

    force: (U, 3) the outer loop's world-frame command (see ``cascade``); yaw: (U,) rad, the
    measured yaw that defines the frame in which the tilt is taken.
    """
    c, s = np.cos(yaw), np.sin(yaw)
    fxb = c * force[:, 0] + s * force[:, 1]  # along the body's heading
    fyb = c * force[:, 1] - s * force[:, 0]  # to its left
    fz = force[:, 2]
    if law.mode == "paper":  # theta_r = arcsin(u_xb), phi_r = -arcsin(u_yb), u = PD / g
        phi = -np.arcsin(np.clip(fyb / law.gravity, -1.0, 1.0))
        theta = np.arcsin(np.clip(fxb / law.gravity, -1.0, 1.0))
    else:  # exact inversion of Eq. 27's thrust direction, tilt limited
        phi = -np.arcsin(fyb / np.sqrt(fxb**2 + fyb**2 + fz**2))
        theta = np.arctan2(fxb, fz)  # = arcsin(fxb / hypot(fxb, fz)) for fz > 0
        tilt = math.asin(law.arg_max)
        phi, theta = np.clip(phi, -tilt, tilt), np.clip(theta, -tilt, tilt)
    return np.stack([phi, theta], axis=1)


def cascade(
    law: ControlLaw,
    ref_p: np.ndarray,
    ref_v: np.ndarray,
    ref_a: np.ndarray,
    p: np.ndarray,
    v: np.ndarray,
    rpy: np.ndarray,
    omega: np.ndarray,
    *,
    yaw_ref: np.ndarray | float = 0.0,
    yaw_rate_ref: np.ndarray | float = 0.0,
    integral: np.ndarray | None = None,
) -> np.ndarray:
    """One controller tick for all UAVs, written plainly: rotor ctrl (U, 4).

    ref_p, ref_v, ref_a: (U, 3) the reference (m, m/s, m/s^2, world); p, v: (U, 3) the
    measured position and velocity; rpy: (U, 3) rad measured roll, pitch, yaw; omega: (U, 3)
    rad/s body rates; yaw_ref, yaw_rate_ref: (U,) rad, rad/s; integral: (U, 3) m s, the
    position-error integral *after* this tick's update (default mode with integral only).
    ``FastCascade`` computes the same with preallocated buffers; this is the readable one.
    """
    ref_p, ref_v, ref_a = (np.asarray(x, float) for x in (ref_p, ref_v, ref_a))
    p, v, rpy, omega = (np.asarray(x, float) for x in (p, v, rpy, omega))
    force = law.kp * (ref_p - p) + law.kd * (ref_v - v)  # PD, m/s^2
    if law.mode == "default":
        force += ref_a + (law.kd - law.kv) * v  # feed-forward and drag compensation (K v / m)
        if integral is not None and law.integral:
            force += law.ki * integral
    force[:, 2] += law.gravity
    att = tilt_reference(law, force, rpy[:, 2])
    cos_tilt = np.cos(rpy[:, 0]) * np.cos(rpy[:, 1])
    thrust = law.mass * force[:, 2] / np.maximum(cos_tilt, law.cos_min)  # Eq. 32
    yaw_err = np.clip(_wrap(yaw_ref - rpy[:, 2]), -law.yaw_err_max, law.yaw_err_max)
    err = np.column_stack([att - rpy[:, :2], yaw_err])
    torque = law.att_kp * err - law.att_kd * omega
    torque[:, 2] += law.att_kd[2] * np.asarray(yaw_rate_ref, float)
    wrench = np.column_stack([thrust, torque])
    return mix(wrench, law.inverse, law.ctrl_lo, law.ctrl_hi)


class FastCascade:
    """``cascade`` for fixed state arrays, with preallocated buffers: the per-tick fast path.

    About 20 numpy calls a tick, each on a few numbers, so the per-call overhead is the cost:
    nothing is allocated or sliced per tick (every view is bound here), every operand is a
    contiguous array or a 1-D view (a 2-D strided view costs 3 to 4 times more per call), the
    linear maps (position PD, attitude PD and the mixer) are folded into four small matrix
    products, and the yaw rotation and the yaw-error wrap are products of unit complex numbers.

    qpos: (U, 7) [x y z qw qx qy qz] and qvel: (U, 6) [v world, omega body] blocks of the free
    joints (views of MjData, or buffers the caller fills with noisy measurements); xmat: (U, 9)
    body rotation matrices; out: (U, 4) C-contiguous, where the ctrl goes (a view of
    MjData.ctrl); cos_tilt: (U,) buffer to read cos(phi) cos(theta) from instead of R22 (noise);
    dt: s, the control period (for the integral, if the law has one); yaw_ref: False when the
    yaw reference is 0 throughout (two numpy calls fewer: the error is the measured yaw);
    clamp: False to leave the rotor limits to MuJoCo (actuators with ctrllimited clamp ctrl
    to ctrlrange in mj_step; two calls fewer, and ``out`` then holds the unclamped ctrl).

    Per tick: ``measure()`` (attitude into ``meas`` = [phi; -theta] and ``yaw``; read ``rpy()``
    or add noise to them now), then ``__call__(ff, spin)`` with one tick of ``prepare``'s
    output (which may overwrite ``yaw``).

    Layout and signs, folded into the constants: the force is (U, 4) [fy, fx, fz, 0], so that
    times exp(i (yaw + pi)) its complex part fy + i fx becomes -fyb - i fxb; the second half
    works on a (4, U) block x = [phi_r - phi; -(theta_r - theta); yaw - yaw_r; fz / (c phi c
    theta)] whose rows are contiguous, and ctrl = x.T @ mix_x + qvel @ mix_w.
    """

    def __init__(
        self,
        law: ControlLaw,
        *,
        qpos: np.ndarray,
        qvel: np.ndarray,
        xmat: np.ndarray,
        out: np.ndarray,
        cos_tilt: np.ndarray | None = None,
        dt: float = 0.0,
        yaw_ref: bool = True,
        clamp: bool = True,
    ):
        u = out.shape[0]
        if not out.flags.c_contiguous or out.shape != (u, 4):
            raise ValueError(f"out must be a C-contiguous (U, 4) array, got {out.shape}")
        if qpos.shape != (u, 7) or qvel.shape != (u, 6) or xmat.shape != (u, 9):
            raise ValueError(
                f"qpos, qvel, xmat must be (U, 7), (U, 6), (U, 9) with U = {u}, got "
                f"{qpos.shape}, {qvel.shape}, {xmat.shape}"
            )
        self.law, self.n = law, u
        self._qpos, self._qvel, self._out = qpos, qvel, out
        self._track_yaw, self._clamp, self._paper = bool(yaw_ref), bool(clamp), law.mode == "paper"
        self._x = np.zeros((4, u))  # see the class doc
        # Measured attitude: [phi; -theta] (arcsin(R20) = -theta) and yaw, rad. Without a yaw
        # reference the yaw error is the measured yaw itself: measure() writes it into x[2].
        self.meas = np.zeros((2, u))
        self.yaw = np.zeros(u) if self._track_yaw else self._x[2]
        self._r00, self._r10, self._r20 = xmat[:, 0], xmat[:, 3], xmat[:, 6]
        self._r21, self._r22 = xmat[:, 7], xmat[:, 8]
        self._cos_tilt = self._r22 if cos_tilt is None else cos_tilt
        # Outer loop.
        self._force = np.zeros((u, 4))  # [fy, fx, fz, 0]
        self._tmp4 = np.zeros((u, 4))
        self._tmp3 = np.zeros((u, 3))
        self._fh = self._force[:, :2].view(np.complex128)[:, 0]  # fy + i fx
        self._fz = self._force[:, 2]
        self._arg = np.zeros(u, np.complex128)  # i (yaw + pi)
        self._arg_im = self._arg.view(float).reshape(u, 2)[:, 1]
        self._rot = np.zeros(u, np.complex128)  # exp(i (yaw + pi))
        self._fb = np.zeros(u, np.complex128)  # -fyb - i fxb
        fb = self._fb.view(float).reshape(u, 2)
        self._mfyb, self._mfxb = fb[:, 0], fb[:, 1]
        self._hyp = np.zeros(u)
        self._yaw_c = np.zeros(u, np.complex128)  # exp(i (yaw - yaw_r))
        yaw_f = self._yaw_c.view(float).reshape(u, 2)
        self._yaw_re, self._yaw_im = yaw_f[:, 0], yaw_f[:, 1]
        self._tmpu = np.zeros(u)
        # Linear maps. force = ff + qpos @ wq + qvel @ wv.
        self._wq, self._wv = np.zeros((7, 4)), np.zeros((6, 4))
        self._wq[[0, 1, 2], [1, 0, 2]] = -law.kp
        self._wv[[0, 1, 2], [1, 0, 2]] = -law.kv
        # ctrl = x.T @ mix_x + qvel @ mix_w: the attitude PD (I Kp_att e - I Kd_att omega) and
        # Eq. 32's m, through the mixer (rows of inverse.T: uc1, tau_x, tau_y, tau_z).
        mix = np.asarray(law.inverse, float).T
        self._mix_x = np.stack(
            [
                law.att_kp[0] * mix[1],
                -law.att_kp[1] * mix[2],
                -law.att_kp[2] * mix[3],
                law.mass * mix[0],
            ]
        )
        self._mix_w = np.zeros((6, 4))
        self._mix_w[3:] = -law.att_kd[:, None] * mix[1:]
        # Bounds of x[0:3] (the tilt reference, or the arcsin argument, and the yaw error),
        # and the other constants, with the operands' shapes.
        tilt = 1.0 if self._paper else math.asin(law.arg_max)
        self._hi3 = np.array([[tilt], [tilt], [law.yaw_err_max]]) * np.ones((1, u))
        self._lo3 = -self._hi3
        self._lo, self._hi = np.tile(law.ctrl_lo, (u, 1)), np.tile(law.ctrl_hi, (u, 1))
        self._pi = np.full(u, math.pi)
        self._inv_g = np.full(u, 1.0 / law.gravity)
        self._cos_min = np.full(u, law.cos_min)
        self._yaw_rate_gain = law.att_kd[2] / law.att_kp[2]
        # The position-error integral, m s (updated in place each tick of dt s).
        self.integral = np.zeros((u, 3)) if law.integral else None
        self.dt = float(dt)
        self._tick = self._build()

    def prepare(self, ref_p, ref_v, ref_a, yaw_ref=None):
        """Per-tick inputs for (K, U, 3) references: ff (K, U, 4) (``feedforward`` as
        [fy, fx, fz, 0]), spin (K, U) complex, -exp(-i yaw_r) (unused without yaw_ref)."""
        ff3 = feedforward(self.law, ref_p, ref_v, ref_a)
        ff = np.zeros((*ff3.shape[:2], 4))
        ff[..., :3] = ff3[..., [1, 0, 2]]
        if not self._track_yaw:  # spin is not read
            return ff, np.ones(ff.shape[:2], np.complex128)
        yaw = np.zeros(ff.shape[:2]) if yaw_ref is None else np.asarray(yaw_ref, float)
        spin = -np.exp(-1j * yaw)  # times exp(i (yaw + pi)): exp(i (yaw - yaw_r))
        return ff, spin

    def measure(self) -> None:
        """Roll, -pitch (ZYX) into ``meas`` and yaw into ``yaw``, from the rotation matrices."""
        np.arctan2(self._r21, self._r22, out=self.meas[0])
        np.arcsin(self._r20, out=self.meas[1])
        np.arctan2(self._r10, self._r00, out=self.yaw)

    def rpy(self, out: np.ndarray | None = None) -> np.ndarray:
        """(U, 3) rad, the measured roll, pitch, yaw (read between measure() and the tick)."""
        out = np.empty((self.n, 3)) if out is None else out
        out[:, 0] = self.meas[0]
        np.negative(self.meas[1], out=out[:, 1])
        out[:, 2] = self.yaw
        return out

    def __call__(self, ff, spin, ref_p=None, yaw_rate=None):
        """Write the rotor ctrl into ``out`` and return it: ff (U, 4), spin (U,) one tick of
        ``prepare``; ref_p (U, 3) m for the integral (if the law has one); yaw_rate (U,) rad/s
        of the yaw reference (feed-forward) or None."""
        return self._tick(ff, spin, ref_p, yaw_rate)

    def _build(self):
        """The tick as a closure over every buffer and view (locals; positional ``out`` where
        numpy allows it)."""
        dot, add, subtract, multiply = np.dot, np.add, np.subtract, np.multiply
        maximum, minimum, exp, arctan2, hypot, arcsin, divide = (
            np.maximum,
            np.minimum,
            np.exp,
            np.arctan2,
            np.hypot,
            np.arcsin,
            np.divide,
        )
        qpos, qvel, out = self._qpos, self._qvel, self._out
        force, tmp4, tmp3, wq, wv = self._force, self._tmp4, self._tmp3, self._wq, self._wv
        yaw, pi, arg, arg_im, rot = self.yaw, self._pi, self._arg, self._arg_im, self._rot
        fh, fb, mfyb, mfxb, fz, hyp = (
            self._fh,
            self._fb,
            self._mfyb,
            self._mfxb,
            self._fz,
            self._hyp,
        )
        x, meas = self._x, self.meas
        x0, x1, x2, x3, x01, x012, xt = x[0], x[1], x[2], x[3], x[0:2], x[0:3], x.T
        lo3, hi3, inv_g = self._lo3, self._hi3, self._inv_g
        yaw_c, yaw_re, yaw_im = self._yaw_c, self._yaw_re, self._yaw_im
        cos_tilt, cos_min, tmpu = self._cos_tilt, self._cos_min, self._tmpu
        mix_x, mix_w, lo, hi = self._mix_x, self._mix_w, self._lo, self._hi
        paper, track_yaw, clamp, rate_gain = (
            self._paper,
            self._track_yaw,
            self._clamp,
            self._yaw_rate_gain,
        )
        integral, dt, law = self.integral, self.dt, self.law
        p = qpos[:, :3]
        swap = [1, 0, 2]

        def tick(ff, spin, ref_p, yaw_rate):
            dot(qpos, wq, force)
            add(force, ff, force)
            dot(qvel, wv, tmp4)
            add(force, tmp4, force)
            if integral is not None:
                subtract(ref_p, p, tmp3)
                multiply(tmp3, dt, tmp3)
                add(integral, tmp3, integral)
                maximum(integral, -law.integral_max, out=integral)
                minimum(integral, law.integral_max, out=integral)
                multiply(integral, law.ki, tmp3)
                force[:, :3] += tmp3[:, swap]
            # Eq. 31 in the yaw frame: times the unit complex exp(i (yaw + pi)).
            add(yaw, pi, arg_im)
            exp(arg, rot)
            multiply(fh, rot, fb)
            if track_yaw:
                multiply(spin, rot, yaw_c)
                arctan2(yaw_im, yaw_re, x2)  # yaw - yaw_r, wrapped
            if paper:  # arcsin arguments [-fyb / g, -fxb / g] -> [phi_r, -theta_r]
                multiply(mfyb, inv_g, x0)
                multiply(mfxb, inv_g, x1)
                maximum(x012, lo3, out=x012)
                minimum(x012, hi3, out=x012)
                arcsin(x01, x01)
            else:  # [-arcsin(fyb / |f|), -arcsin(fxb / hypot(fxb, fz))], tilt limited
                hypot(mfxb, fz, hyp)
                arctan2(mfyb, hyp, x0)
                arctan2(mfxb, fz, x1)
                maximum(x012, lo3, out=x012)
                minimum(x012, hi3, out=x012)
            subtract(x01, meas, x01)
            if track_yaw and yaw_rate is not None:
                subtract(x2, rate_gain * yaw_rate, x2)
            # Eq. 32, the attitude PD and the mixer, then the rotor limits.
            maximum(cos_tilt, cos_min, out=tmpu)
            divide(fz, tmpu, x3)
            dot(xt, mix_x, out)
            dot(qvel, mix_w, tmp4)
            add(out, tmp4, out)
            if clamp:
                maximum(out, lo, out=out)
                minimum(out, hi, out=out)
            return out

        return tick
