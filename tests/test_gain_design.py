"""The gains designed from the airframe and the plant (``flight.design``, ``flight.margins``):
the margin computation against closed forms, the loops' delays against MuJoCo, the designed
margins against an independently written sampled-data model of the loop MuJoCo steps."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from contract.scenario import read_scenario
from flight.control import Gains, yaw_authority
from flight.design import (
    ATTITUDE_ERROR,
    GM_TARGET,
    PM_TARGET,
    DesignError,
    check_design,
    design,
    filter_tau,
    loop_plant,
    margins,
    torque_authority,
)
from flight.margins import PM_REQUIRED, LoopPlant, attitude_loop, loop_margin, pid
from mjcf.quadrotor import Airframe, airframe, airframe_of_model, load_spec

ROOT = Path(__file__).resolve().parents[1]
X2 = ROOT / "tests" / "models" / "skydio_x2.xml"
G = 9.81


def quad(mass, arm, ttw, *, x=False, kappa=0.016, ratio=0.3):
    """A quadrotor of ``mass`` kg, arm m, thrust-to-weight ttw (plus, or X with ``x``), its
    inertia ratio m arm^2 about roll and pitch (twice that about yaw)."""
    arm_x = arm / math.sqrt(2) if x else arm
    roll = [-arm_x, arm_x, arm_x, -arm_x] if x else [0.0, arm, 0.0, -arm]
    pitch = [arm_x, arm_x, -arm_x, -arm_x] if x else [arm, 0.0, -arm, 0.0]
    alloc = np.array([[1.0] * 4, roll, pitch, [kappa, -kappa, kappa, -kappa]])
    i = ratio * mass * arm**2
    return Airframe(
        name=f"{mass} kg", mass=mass, inertia=(i, i, 2 * i), drag=(0.0, 0.0, 0.0),
        allocation=alloc, inverse=np.linalg.inv(alloc),
        ctrl_range=np.tile([0.0, ttw * mass * G / 4], (4, 1)), thrust_per_ctrl=np.ones(4),
        thrust_coefficient=math.nan, gravity=G, body="b", actuators=("1", "2", "3", "4"),
    )  # fmt: skip


FRAMES = {
    "os4": lambda: airframe("os4"),
    "os4_x": lambda: airframe("os4_x"),
    "x2": lambda: airframe(str(X2)),
    "30 g X": lambda: quad(0.03, 0.04, 4.0, x=True),
    "30 g plus": lambda: quad(0.03, 0.04, 1.5),
    "5 kg plus": lambda: quad(5.0, 0.6, 1.5),
    "5 kg X": lambda: quad(5.0, 0.6, 4.0, x=True),
}


def plant_of(kind: str, h: float) -> LoopPlant:
    if kind == "ideal":
        return LoopPlant(0.0, 0.01, h)
    return LoopPlant(0.03, 0.01, h, 0.02, filtered=True, lag_compensated=kind == "compensated")


# The loop MuJoCo steps, written independently of flight.margins: one attitude axis per unit
# inertia, the PD held over a control period, n physics steps of MuJoCo's semi-implicit Euler
# (omega += h force, theta += h omega), a filtered rotor's force its state before the step.
def sampled(kp, kd, plant, k=1.0, extra=0):
    """(3 + extra)-square map of [theta, omega, act, the commands of the last extra ticks]
    over one control period: loop gain times k, the command applied extra ticks late."""
    e = np.eye(3 + extra)
    h, tau = plant.physics_dt, plant.rotor_tau
    law = -k * (kp * e[0] + kd * e[1])
    u = law if extra == 0 else e[2 + extra]
    if plant.lag_compensated and tau > 0:  # deadbeat: the rotor at the command in a period
        big = math.exp(-plant.control_dt / tau)
        u = (u - big * e[2]) / (1 - big)
    a = math.exp(-h / tau) if tau > 0 else 0.0
    th, om, act = e[0], e[1], e[2]
    for _ in range(round(plant.control_dt / h)):
        force = act if tau > 0 else u
        om = om + h * force
        th = th + h * om
        act = act * a + u * (1 - a) if tau > 0 else u
    return np.array([th, om, act, *([law] if extra else []), *e[3 : 2 + extra]])


def stable(*args, **kw) -> bool:
    return bool(np.max(np.abs(np.linalg.eigvals(sampled(*args, **kw)))) < 1.0)


def test_margin_of_a_pd_double_integrator_is_its_closed_form():
    """L = (Kd s + Kp) / s^2: |L| = 1 at w_c^2 = (Kd^2 + sqrt(Kd^4 + 4 Kp^2)) / 2, the phase
    margin atan(Kd w_c / Kp), the phase never -180 above it (no gain margin bound)."""
    for w, zeta in [(20.0, 0.8), (4.0, 0.9), (0.7, 1.0), (300.0, 0.3)]:
        kp, kd, _ = pid(w, zeta)
        m = loop_margin(lambda s, kp=kp, kd=kd: (kd * s + kp) / (s * s))
        wc = math.sqrt((kd**2 + math.sqrt(kd**4 + 4 * kp**2)) / 2)
        assert m.crossover == pytest.approx(wc, rel=1e-9)
        assert m.phase_margin == pytest.approx(math.degrees(math.atan(kd * wc / kp)), abs=1e-7)
        assert m.gain_margin == math.inf


def test_margin_of_a_delayed_integrator_is_its_closed_form():
    """L = K exp(-s T) / s: crossover K, phase margin 90 - K T (deg), the phase -180 at
    pi / (2 T), gain margin 20 log10(pi / (2 T K))."""
    for k, t in [(10.0, 0.02), (1.0, 0.3), (50.0, 0.001)]:
        m = loop_margin(lambda s, k=k, t=t: k * np.exp(-s * t) / s)
        assert m.crossover == pytest.approx(k, rel=1e-9)
        assert m.phase_margin == pytest.approx(90.0 - math.degrees(k * t), abs=1e-7)
        assert m.gain_margin == pytest.approx(20 * math.log10(math.pi / (2 * t * k)), abs=1e-7)


def test_the_rotor_lag_costs_its_first_order_phase():
    """The attitude loop with a lag tau over the same loop without: -atan(w tau) of phase,
    1 / sqrt(1 + (w tau)^2) of gain, at every frequency."""
    w = np.geomspace(0.1, 300, 50)
    lagged = attitude_loop(LoopPlant(0.03, 0.01, 0.002, filtered=True), 9.0, 0.8)[0]
    bare = attitude_loop(LoopPlant(0.0, 0.01, 0.002, filtered=True), 9.0, 0.8)[0]
    ratio = lagged(1j * w) / bare(1j * w)
    np.testing.assert_allclose(np.angle(ratio), -np.arctan(w * 0.03), atol=1e-12)
    np.testing.assert_allclose(np.abs(ratio), 1 / np.hypot(1, w * 0.03), rtol=1e-12)


def _mujoco_delays(h, tau, dt, *, invert=False, w=20.0, amp=0.05):
    """s, (angle, rate) delays MuJoCo gives the OS4's roll behind a held sinusoidal torque
    command: the phase beyond the double integrator's (angle) or integrator's (rate) and the
    lag's -atan(w tau) (without ``invert``: the lag inverted is a delay alone)."""
    spec = load_spec("os4")
    spec.option.timestep = h
    for act in spec.actuators:
        if tau > 0:
            act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
            act.dynprm = [tau] + [0.0] * (len(act.dynprm) - 1)
    m = spec.compile()
    m.dof_damping[:] = 0.0
    frame, d = airframe_of_model(m, "os4"), mujoco.MjData(m)
    d.act[:] = frame.hover_ctrl if tau > 0 else 0.0
    big = math.exp(-dt / tau) if tau > 0 else 0.0
    t = np.arange(round(6 * 2 * math.pi / w / dt)) * dt
    rec = np.zeros((len(t), 2))
    for k, tk in enumerate(t):
        q = d.qpos[3:7]
        rec[k] = (
            math.atan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] ** 2 + q[2] ** 2)),
            d.qvel[3],
        )
        torque = frame.inertia[0] * amp * w * w * math.sin(w * tk)
        want = frame.hover_ctrl + frame.inverse @ np.array([0.0, torque, 0.0, 0.0])
        d.ctrl[:] = (want - big * d.act) / (1 - big) if invert else want
        for _ in range(round(dt / h)):
            mujoco.mj_step(m, d)
    cols = [np.sin(w * t), np.cos(w * t), np.ones_like(t), t]
    cols += [np.exp(-t / tau)] if tau > 0 and not invert else []
    c = np.linalg.lstsq(np.column_stack(cols), rec, rcond=None)[0]
    angle = (c[0, 0] + 1j * c[1, 0]) / amp  # -1 for a double integrator without delay
    rate = (c[0, 1] + 1j * c[1, 1]) / (amp * w)  # -1j for an integrator
    lag = 0.0 if invert else math.atan(w * tau)
    return (-np.angle(-angle) - lag) / w, (-np.angle(rate * 1j) - lag) / w


@pytest.mark.parametrize(
    "h, tau, dt, invert",
    [(0.002, 0.03, 0.01, False), (0.01, 0.03, 0.01, False), (0.005, 0.03, 0.02, False),
     (0.002, 0.0, 0.01, False), (0.01, 0.0, 0.02, False), (0.002, 0.03, 0.01, True),
     (0.01, 0.03, 0.01, True)],
)  # fmt: skip
def test_the_loops_delays_are_mujocos(h, tau, dt, invert):
    """``LoopPlant``'s angle and rate delays against MuJoCo's measured phase, to 0.15 physics
    step (the hold's dt / 2, MuJoCo's h / 2 shifts, the inverted lag's dt / 2 more)."""
    plant = LoopPlant(tau, dt, h, filtered=tau > 0, lag_compensated=invert)
    angle, rate = _mujoco_delays(h, tau, dt, invert=invert)
    assert angle == pytest.approx(plant.angle_delay, abs=0.15 * h)
    assert rate == pytest.approx(plant.rate_delay, abs=0.15 * h)


@pytest.mark.parametrize("kind", ["ideal", "realistic", "compensated"])
@pytest.mark.parametrize("name", FRAMES)
def test_designed_margins_hold(name, kind):
    """Every designed loop keeps the targets on the linearised loops, the gains at most
    today's; the attitude and yaw loops, stepped as MuJoCo steps them (``sampled``), are
    stable with the loop gain doubled and with the continuous model's delay margin less 10 %
    added as whole control periods, and unstable with 10 % more than it (at least one more)."""
    frame = FRAMES[name]()
    plant = plant_of(kind, 0.01 if name == "x2" else 0.002)
    found = design(frame, plant)
    assert found.problem is None
    for loop, m in found.margins.loops().items():
        assert m.phase_margin >= PM_TARGET - 1e-6 >= PM_REQUIRED, loop
        assert m.gain_margin >= GM_TARGET, loop
    g, today = found.gains, Gains()
    assert g.attitude_omega <= today.attitude_omega and g.yaw_omega <= today.yaw_omega
    assert max(g.position_omega, g.altitude_omega) <= today.position_omega
    for w, zeta, m in [(g.attitude_omega, g.attitude_zeta, found.margins.attitude),
                       (g.yaw_omega, g.yaw_zeta, found.margins.yaw)]:  # fmt: skip
        kp, kd, _ = pid(w, zeta)
        assert stable(kp, kd, plant) and stable(kp, kd, plant, k=2.0)
        ticks = math.radians(m.phase_margin) / m.crossover / plant.control_dt
        assert stable(kp, kd, plant, extra=math.floor(0.9 * ticks))
        assert not stable(kp, kd, plant, extra=max(math.ceil(1.1 * ticks), math.floor(ticks) + 1))


def test_today_gains_kept_where_they_have_margin():
    """On the ideal plant the OS4's attitude, yaw and altitude loops keep today's gains
    exactly (they keep over 50 deg); its position loop at today's 4 rad/s keeps under 40 deg
    through the attitude's closed loop, so the design lowers it."""
    frame, plant = airframe("os4"), plant_of("ideal", 0.002)
    today, g = Gains(), design(frame, plant).gains
    for key in ("attitude", "yaw", "altitude"):
        assert getattr(g, f"{key}_omega") == getattr(today, f"{key}_omega")
        assert getattr(g, f"{key}_zeta") == getattr(today, f"{key}_zeta")
    assert margins(frame, today, plant).position.phase_margin < 40.0
    assert 2.5 < g.position_omega < today.position_omega
    assert dataclasses.replace(g, position_omega=4.0, position_zeta=0.9) == today


def test_today_gains_lack_margin_on_the_realistic_plant():
    """The issue's measurement: today's attitude loop with the 30 ms lag keeps 17 deg at a
    27 rad/s crossover (11 deg on the X2's 10 ms step); the design's keeps 50."""
    old = margins(None, Gains(), plant_of("realistic", 0.002)).attitude
    assert old.phase_margin == pytest.approx(16.9, abs=0.1)
    assert old.crossover == pytest.approx(27.4, abs=0.1)
    assert margins(None, Gains(), plant_of("realistic", 0.01)).attitude.phase_margin < 12
    assert design(airframe("os4"), plant_of("realistic", 0.002)).margins.attitude.holds(49.99)


def test_paper_mode_keeps_its_gains():
    found = design(airframe("os4"), plant_of("realistic", 0.002), "paper")
    assert found.gains == Gains() and found.problem is None


def test_se3_shares_the_default_design():
    frame, plant = airframe(str(X2)), plant_of("realistic", 0.01)
    assert design(frame, plant, "se3") == design(frame, plant, "default")


def test_a_remembered_design_is_the_search_for_those_values():
    """``design`` remembers its answers by its arguments' values: asked again it gives the
    search's own answer, and another airframe or plant (an equal value in a new object too)
    is its own question."""
    import flight.design as fd

    frame, plant = airframe("os4"), plant_of("realistic", 0.002)
    fd._DESIGNS.clear()
    first = design(frame, plant)
    assert design(airframe("os4"), plant_of("realistic", 0.002)) is first  # equal values
    assert first == fd._design(frame, plant, "default", False)  # the search itself, again
    heavy = dataclasses.replace(frame, mass=2.0 * frame.mass)
    assert design(heavy, plant) == fd._design(heavy, plant, "default", False)
    assert design(frame, dataclasses.replace(plant, rotor_tau=0.06)) != first
    assert len(fd._DESIGNS) == 3


@pytest.mark.parametrize(
    "plant, words",
    [(LoopPlant(0.03, 0.1, 0.002, 0.1, filtered=True), "position loop keeps at most 33."),
     (LoopPlant(1.0, 0.01, 0.002, 0.02, filtered=True), "attitude loop keeps at most")],
)  # fmt: skip
def test_a_plant_no_gains_hold_is_reported(plant, words):
    """A 10 Hz controller with its 0.1 s latency, or a 1 s rotor lag: no gains keep 50 deg
    at the loop's floor; the reason names the loop, the margin reached and the plant."""
    found = design(airframe("os4"), plant)
    assert words in found.problem and f"control_dt {plant.control_dt:g} s" in found.problem
    with pytest.raises(DesignError, match=words):
        check_design(airframe("os4"), plant)


def test_torque_authority_is_its_closed_form():
    """OS4 plus at hover (1.594 N a rotor of 3.985): roll and pitch 2 l min(hover, max -
    hover), yaw 4 (d / b) hover (d / b the model's yaw gear, 0.024 m), as
    ``flight.control.yaw_authority``."""
    frame = airframe("os4")
    hover, d_over_b = 0.65 * G / 4, abs(frame.allocation[3, 0])
    for axis in (1, 2):
        assert torque_authority(frame, axis) == pytest.approx(2 * 0.23 * hover, rel=1e-12)
    assert torque_authority(frame, 3) == pytest.approx(4 * d_over_b * hover, rel=1e-12)
    assert torque_authority(frame, 3) == pytest.approx(yaw_authority(frame), rel=1e-12)


def test_the_torque_authority_bounds_the_attitude_loop():
    """Weak rotors for the inertia (ratio 3 m arm^2, thrust-to-weight 1.5): the attitude w is
    where an ATTITUDE_ERROR error asks the roll torque at hover, I w^2 e = tau; rotors too weak
    for the attitude floor are reported."""
    frame = quad(1.0, 0.3, 1.5, ratio=3.0)
    w = math.sqrt(torque_authority(frame, 1) / (frame.inertia[0] * ATTITUDE_ERROR))
    assert w < 6.0
    assert design(frame, plant_of("ideal", 0.002)).gains.attitude_omega == pytest.approx(w)
    weak = quad(1.0, 0.3, 1.01, ratio=3.0)
    assert "torque at hover" in design(weak, plant_of("ideal", 0.002)).problem


def test_mass_and_inertia_scale_out():
    """An airframe ten times heavier, with ten times the inertia and the thrust, gets the same
    gains (the loops are per unit mass and inertia; the authority scales with them)."""
    small = quad(0.5, 0.2, 2.0, ratio=3.0)
    big = dataclasses.replace(
        small, mass=5.0, inertia=tuple(10 * i for i in small.inertia),
        ctrl_range=10 * small.ctrl_range,
    )  # fmt: skip
    plant = plant_of("realistic", 0.002)
    assert design(small, plant).gains == design(big, plant).gains


def test_the_integral_is_in_the_outer_loops():
    frame, plant = airframe("os4"), plant_of("compensated", 0.002)
    with_integral = design(frame, plant, integral=True)
    assert with_integral.problem is None
    assert with_integral.margins.position.holds(PM_TARGET - 1e-6, GM_TARGET)
    assert with_integral.gains.position_omega < design(frame, plant).gains.position_omega
    assert margins(frame, with_integral.gains, plant, integral=True) == with_integral.margins


def test_loop_plant_of_a_scenario():
    """The realistic plant: the 30 ms lag as a filter state, the 20 ms latency predicted; the
    ideal: none; the paper mode: the latency read late; a latency rounded to whole ticks;
    ``physics_dt`` unset: the model's own step."""
    s = read_scenario(ROOT / "scenarios" / "small.toml")
    frame = airframe("os4")
    assert loop_plant(s, frame, 0.002) == LoopPlant(0.03, 0.01, 0.002, 0.02, True, True)
    ideal = s.replace(flight=dataclasses.replace(s.flight, plant="ideal"))
    assert loop_plant(ideal, frame, 0.002) == LoopPlant(0.0, 0.01, 0.002, 0.0, True, False)
    paper = s.replace(flight=dataclasses.replace(s.flight, controller="paper"))
    assert not loop_plant(paper, frame, 0.002).predict
    late = s.replace(disturbances=dataclasses.replace(s.disturbances, latency=0.026))
    assert loop_plant(late, frame, 0.002).latency == pytest.approx(0.03)
    own = s.replace(flight=dataclasses.replace(s.flight, quadrotor=str(X2), physics_dt=None))
    assert loop_plant(own, airframe(str(X2))).physics_dt == 0.01  # the model's own step


@pytest.mark.parametrize("kind", ["filter", "filterexact"])
def test_loop_plant_reads_the_models_own_filter(kind):
    """A model whose rotors declare a 50 ms filter keeps it on either plant; Euler's "filter"
    at a 10 ms step is the lag of its pole 1 - h / tau, -h / ln(1 - h / tau) = 44.8 ms."""
    spec = load_spec(str(X2))
    for act in spec.actuators:
        act.dyntype = getattr(mujoco.mjtDyn, f"mjDYN_{kind.upper()}")
        act.dynprm = [0.05] + [0.0] * (len(act.dynprm) - 1)
    model = spec.compile()
    frame = airframe_of_model(model, str(X2))
    want = -0.01 / math.log(1 - 0.01 / 0.05) if kind == "filter" else 0.05
    assert filter_tau(model, 0, kind, 0.01) == pytest.approx(want, rel=1e-12)
    s = read_scenario(ROOT / "scenarios" / "small.toml")
    for plant in ("realistic", "ideal"):
        s = s.replace(flight=dataclasses.replace(s.flight, plant=plant))
        got = loop_plant(s, frame, 0.01, model=model)
        assert got.rotor_tau == pytest.approx(want, rel=1e-12) and got.filtered
