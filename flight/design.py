"""The controller's gains designed from the airframe and the plant (docs/gains.md).

``design(frame, plant, mode)`` gives a ``Design``: the ``flight.control.Gains``, the
``Margins`` they keep on the linearised loops (``flight.margins``) and, where no gains keep the
targets, the reason in words (``problem``); ``design_gains`` is its gains, ``check_design``
raises ``DesignError`` with the reason. ``loop_plant(scenario, frame, physics_dt)`` collects
what the design reads besides the airframe (``flight.margins.LoopPlant``). Mode "paper" keeps
``Gains()`` as printed; "default" and "se3" share one design (the SE(3) law linearises to the
same cascade: k_x = m w_p^2, k_v = 2 zeta m w_p, k_R = I w_a^2, k_Omega = 2 zeta I w_a).

Per loop, for each damping ratio of ``ZETAS`` and today's, the highest w up to today's
``Gains()`` value that keeps ``PM_TARGET`` of phase margin and ``GM_TARGET`` of gain margin;
the (w, zeta) of the highest w wins, at today's cap today's zeta where it holds (so an
airframe today's gains serve keeps them exactly). The attitude's w is also bounded by the
torque authority (an ``ATTITUDE_ERROR`` error asks at most the torque the rotors give at hover
thrust, ``torque_authority``); yaw's demand is bounded by ``Gains.yaw_share`` in
``flight.control.make_law`` instead. The outer loops come after the attitude, on their loops
through its closed loop, w at most the attitude's / ``SEPARATION``; the integral, where on, is
in their loops. A loop that keeps the targets at no w down to its floor (``W_FLOOR``) makes
``problem``. Mass and inertia scale out of the loops; the torque authority does not.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from contract.memo import kept

from .control import Gains
from .margins import PM_REQUIRED, LoopMargin, LoopPlant, attitude_loop, loop_margin, outer_loop

__all__ = [
    "Design", "DesignError", "LoopMargin", "LoopPlant", "Margins", "attitude_lag",
    "check_design", "design", "design_gains", "filter_tau", "loop_plant", "margins",
    "torque_authority",
]  # fmt: skip

PM_TARGET = PM_REQUIRED + 5.0  # deg, designed to: 5 deg above for rounding, unmodelled lag
GM_TARGET = 6.0  # dB, designed to: the loop gain may double before the loop is unstable
SEPARATION = 4.0  # 1, attitude w over the outer loops' w at most (today's 20 / 4 = 5)
ATTITUDE_ERROR = 0.2  # rad, an attitude error that may ask at most the torque at hover
ZETAS = (0.7, 0.8, 0.9, 1.0)  # 1, damping ratios searched (above 1 a slow real pole)
# rad/s, the lowest w a loop may have: an attitude loop at 2 rad/s settles (2 %) in about
# 4 / (zeta w) = 2-3 s, a position loop at 0.5 rad/s in 8-11 s; slower is not holding it.
W_FLOOR = {"attitude": 2.0, "yaw": 0.5, "position": 0.5, "altitude": 0.5}
_BISECT = 18  # bisection steps on log w: (cap / floor)^(2^-18), under 1e-4 relative


class DesignError(ValueError):
    """No gains keep the design's margins: ``str(err)`` says which loop and what it kept."""


def loop_plant(scenario, frame, physics_dt=None, *, model=None, lag_compensated=False):
    """The ``LoopPlant`` of the scenario's flight of ``frame`` at MuJoCo step physics_dt s
    (None: ``[flight] physics_dt``, or unset the model's own, ``mjcf.timestep``): the rotor
    lag (where the model's actuators declare a filter, its time constant, read from ``model``,
    the compiled quadrotor, compiled from ``[flight] quadrotor`` if None; else
    ``motor_time_constant`` on the realistic plant, none on the ideal one), the control
    period, and the latency as the flight's plant rounds it (``flight.plant.Plant.lag``)."""
    from .plant import Plant, sensing_of

    fp = scenario.flight
    physics_dt = fp.physics_dt if physics_dt is None else physics_dt
    if physics_dt is None:
        from mjcf.timestep import model_timestep

        physics_dt = model_timestep(fp.quadrotor, scenario.resolve)[0]
    own = [a for a, kind in enumerate(frame.dynamics) if kind != "none"]
    taus = [0.0]
    if own:
        if model is None:
            from mjcf.quadrotor import load_spec

            model = load_spec(fp.quadrotor, resolve=scenario.resolve).compile()
        taus += [filter_tau(model, a, frame.dynamics[a], physics_dt) for a in own]
    if fp.plant == "realistic" and len(own) < len(frame.dynamics):
        taus.append(float(fp.motor_time_constant))
    dt = float(fp.control_dt)
    return LoopPlant(
        rotor_tau=max(taus),
        control_dt=dt,
        physics_dt=float(physics_dt),
        latency=Plant(sensing_of(scenario), dt).lag * dt,
        predict=fp.controller != "paper",
        filtered=max(taus) > 0.0,
        lag_compensated=bool(lag_compensated),
    )


def filter_tau(model, a: int, kind: str, h: float) -> float:
    """s, the lag of actuator a's filter: "filterexact" its time constant tau; "filter"
    (Euler: act += h (ctrl - act) / tau) has the pole 1 - h / tau a step, -h / ln(1 - h / tau)."""
    tau = float(model.actuator_dynprm[a, 0])
    if kind == "filter" and h < tau:
        return -h / math.log1p(-h / tau)
    return tau


@dataclass(frozen=True)
class Margins:
    """The margins of a controller's loops on the linearised plant (module doc)."""

    attitude: LoopMargin  # roll and pitch (one loop per unit inertia)
    yaw: LoopMargin
    position: LoopMargin  # horizontal, through the attitude's closed loop
    altitude: LoopMargin
    separation: float  # 1, the attitude's crossover over the position's

    def loops(self) -> dict[str, LoopMargin]:
        return {"attitude": self.attitude, "yaw": self.yaw, "position": self.position,
                "altitude": self.altitude}  # fmt: skip

    @property
    def phase_margin(self) -> float:
        """deg, the least phase margin of the four loops."""
        return min(m.phase_margin for m in self.loops().values())


@dataclass(frozen=True)
class Design:
    """The designed gains, their margins, and why the targets were missed (None: met)."""

    gains: Gains
    margins: Margins
    problem: str | None = None


def attitude_lag(gains: Gains) -> float:
    """s, the attitude closed loop's lag to first order: A(s) = 1 - s Kd / Kp + O(s^2), the
    delays cancelling (module doc): 2 zeta_a / w_a (docs/gains.md: feed-forward preview)."""
    return 2.0 * gains.attitude_zeta / gains.attitude_omega


def margins(frame, gains: Gains, plant: LoopPlant, mode: str = "default", *,
            integral: bool = False) -> Margins:  # fmt: skip
    """The ``Margins`` of ``gains`` on ``plant`` (module doc). ``frame`` is not read (mass and
    inertia scale out of the loops); mode "paper": outer loops at ``Gains.paper_omega``, the
    position read late, no integral."""
    del frame
    paper = mode == "paper"
    wi = gains.integral_omega if integral and not paper else None
    wp = gains.paper_omega if paper else gains.position_omega
    wz = gains.paper_omega if paper else gains.altitude_omega
    predict = plant.predict and not paper
    att_loop, att_closed = attitude_loop(plant, gains.attitude_omega, gains.attitude_zeta)
    att = loop_margin(att_loop)
    yaw = loop_margin(attitude_loop(plant, gains.yaw_omega, gains.yaw_zeta)[0])
    kw = dict(integral=wi, predict=predict)
    pos = loop_margin(outer_loop(plant, wp, gains.position_zeta, inner=att_closed, **kw))
    alt = loop_margin(outer_loop(plant, wz, gains.altitude_zeta, **kw))
    return Margins(att, yaw, pos, alt, att.crossover / pos.crossover)


def torque_authority(frame, axis: int) -> float:
    """N m, the largest torque about body axis ``axis`` (1 roll, 2 pitch, 3 yaw) the rotors
    give both ways at hover thrust with the other torques zero: the hover ctrl moved along
    that torque's direction until a rotor meets a limit (``flight.control.yaw_authority`` is
    the + way about yaw)."""
    c0 = np.asarray(frame.hover_ctrl, float)
    dc = np.asarray(frame.inverse, float)[:, axis]  # ctrl per N m
    lo, hi = frame.ctrl_range[:, 0], frame.ctrl_range[:, 1]
    room = math.inf
    for step in (dc, -dc):
        with np.errstate(divide="ignore", invalid="ignore"):
            up = np.where(step > 0, (hi - c0) / step, np.inf)
            down = np.where(step < 0, (lo - c0) / step, np.inf)
        room = min(room, float(np.min(up)), float(np.min(down)))
    return max(room, 0.0)


def _search(holds: Callable[[float, float], bool], cap: float, zeta0: float, floor: float):
    """(w, zeta, met): per damping ratio (zeta0 first, then ZETAS) the highest w in [floor,
    cap] where ``holds(w, zeta)`` (bisection on log w: the margins fall as w rises); at the
    cap the first that holds there, else the highest w; met False where none holds at the
    floor (then (floor, zeta0))."""
    best = None
    for zeta in sorted({*ZETAS, zeta0}, key=lambda z: (abs(z - zeta0), z)):
        if holds(cap, zeta):
            return cap, zeta, True
        if not holds(floor, zeta):
            continue
        lo, hi = floor, cap
        for _ in range(_BISECT):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if holds(mid, zeta) else (lo, mid)
        if best is None or lo > best[0]:
            best = (lo, zeta)
    if best is None:
        return floor, zeta0, False
    return best[0], best[1], True


def design(frame, plant: LoopPlant, mode: str = "default", *, integral: bool = False) -> Design:
    """The ``Design`` of the module doc for ``frame`` (an ``mjcf.quadrotor.Airframe``) on
    ``plant``; mode "paper" keeps ``Gains()`` (its margins reported, never a problem).

    A pure function of its arguments' values, remembered (``_DESIGNS``, the last ``KEPT``):
    a search costs about 0.1 s, and every flight, pre-flight check and setup of one airframe,
    plant and law asks it the same question."""
    key = pickle.dumps((frame, plant, mode, integral))  # their values, arrays' bytes included
    return kept(_DESIGNS, key, lambda: _design(frame, plant, mode, integral), KEPT)


KEPT = 16  # designs remembered (per process)
_DESIGNS: dict[bytes, Design] = {}


def _design(frame, plant: LoopPlant, mode: str, integral: bool) -> Design:
    today = Gains()
    if mode == "paper":
        return Design(today, margins(frame, today, plant, mode, integral=integral))
    problems: list[str] = []
    cap = min(today.attitude_omega, _authority_omega(frame))
    if cap < W_FLOOR["attitude"]:
        problems.append(
            f"the rotors' torque at hover holds a {ATTITUDE_ERROR:g} rad attitude error only "
            f"up to w = {cap:.3g} rad/s, under the attitude loop's floor of "
            f"{W_FLOOR['attitude']:g} rad/s"
        )
        cap = W_FLOOR["attitude"]
    inner = _inner_margin(plant)
    wa, za = _loop(problems, "attitude", cap, today.attitude_zeta, plant, inner)
    wy, zy = _loop(problems, "yaw", today.yaw_omega, today.yaw_zeta, plant, inner)
    closed = attitude_loop(plant, wa, za)[1]
    wi = today.integral_omega if integral else None
    pcap = max(min(today.position_omega, wa / SEPARATION), W_FLOOR["position"])
    outer = _outer_margin(plant, wi, closed)
    wp, zp = _loop(problems, "position", pcap, today.position_zeta, plant, outer)
    high = _outer_margin(plant, wi, None)
    wz, zz = _loop(problems, "altitude", today.altitude_omega, today.altitude_zeta, plant, high)
    gains = dataclasses.replace(
        today, attitude_omega=wa, attitude_zeta=za, yaw_omega=wy, yaw_zeta=zy,
        position_omega=wp, position_zeta=zp, altitude_omega=wz, altitude_zeta=zz,
    )  # fmt: skip
    found = margins(frame, gains, plant, mode, integral=integral)
    return Design(gains, found, "; ".join(problems) or None)


def _authority_omega(frame) -> float:
    """rad/s, the highest attitude w at which an ATTITUDE_ERROR roll or pitch error asks at
    most the rotors' torque at hover (I w^2 e <= torque_authority)."""
    return min(
        math.sqrt(torque_authority(frame, axis) / (frame.inertia[axis - 1] * ATTITUDE_ERROR))
        for axis in (1, 2)
    )


def _inner_margin(plant: LoopPlant):
    return lambda w, zeta: loop_margin(attitude_loop(plant, w, zeta)[0])


def _outer_margin(plant: LoopPlant, wi, inner):
    def margin(w: float, zeta: float) -> LoopMargin:
        return loop_margin(
            outer_loop(plant, w, zeta, integral=wi, predict=plant.predict, inner=inner)
        )

    return margin


def _loop(problems: list[str], name: str, cap: float, zeta0: float, plant, margin):
    """(w, zeta) of one loop (``_search`` on ``margin(w, zeta)``); where none holds at its
    floor, why into problems, with the margins the best damping ratio keeps there."""

    def holds(w: float, zeta: float) -> bool:
        return margin(w, zeta).holds(PM_TARGET, GM_TARGET)

    w, zeta, met = _search(holds, cap, zeta0, min(W_FLOOR[name], cap))
    if not met:
        best = max((margin(w, z) for z in ZETAS), key=lambda m: m.phase_margin)
        problems.append(
            f"the {name} loop keeps at most {best.phase_margin:.1f} deg of phase margin "
            f"({best.gain_margin:.1f} dB of gain margin) at its floor of {w:.3g} rad/s, "
            f"under the {PM_TARGET:g} deg and {GM_TARGET:g} dB designed to (rotor lag "
            f"{plant.lag:g} s, control_dt {plant.control_dt:g} s, physics_dt "
            f"{plant.physics_dt:g} s, latency {plant.latency:g} s)"
        )
    return w, zeta


def design_gains(frame, plant: LoopPlant, mode: str = "default", *, integral: bool = False):
    """The designed ``Gains`` (``design``; with a problem, the gains at the floors)."""
    return design(frame, plant, mode, integral=integral).gains


def check_design(frame, plant: LoopPlant, mode: str = "default", *, integral: bool = False):
    """The ``Design``, or ``DesignError`` with its problem."""
    found = design(frame, plant, mode, integral=integral)
    if found.problem is not None:
        raise DesignError(found.problem)
    return found
