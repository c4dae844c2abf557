"""The pre-flight check: the scenario's controller flown on its airframe before anything is
planned, and refused (exit 2) when it cannot hold it (docs/preflight.md).

``preflight(scenario)`` flies a copy of the scenario through ``flight.loop.fly`` (the mission's
own code path: the same airframe, controller, gains, plant, rotor lag, sensing noise and
latency, control and physics rates) with five UAVs of its airframe side by side over a flat
ground (``mjcf.flat``), each on a synthetic plan that tests one thing:

- ``hover``: holds its point;
- ``yaw step``: starts yawed ``YAW_STEP`` off its reference (psi_r = 0, the reference of
  ``[flight] yaw = "zero"``, and of ``"velocity"`` while the reference is at rest);
- ``position step x``, ``y``, ``z``: its reference jumps ``STEP`` m along one axis at the first
  control tick (the jump lies between two ticks: the controller sees a step in p_r with
  v_r = a_r = 0, never the interpolation across it).

The flight lasts ``window(gains)``: a few settling times of the slowest designed loop, at least
``WINDOW_MIN``. What is measured, and the bounds (``Bounds``), are in ``Check`` rows of the
``PreflightResult``; ``PreflightResult.refusal()`` is the one-line ``ScenarioError`` of the
failed ones. The design's own verdict (``flight.design``: no gains keep the margins at this
control rate) is a row too. Only the sensing of ``[disturbances]`` is kept: the wind, the gusts,
the true plant's errors and the start jitter are the mission's to score, not the controller's
to be refused for. Deterministic, and the mission's own: the copy's seed is ``SEED`` whatever the
scenario's, and its digest (``inputs_digest``) leaves out the tables the check never reads (the
target, the formation, the planner, the limits, the bounds, the campaign, the caps, the name and
the terrain: the test UAVs fly over a flat ground at height 0 of the check's own), so
that one verdict serves every mission of one airframe, controller, plant and sensing: a suite
(``harness.suite``) checks each of those once, not each mission.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from contract.errors import ScenarioError

__all__ = [
    "SEED",
    "TESTS",
    "Bounds",
    "Check",
    "PreflightResult",
    "check_scenario",
    "digest_for",
    "inputs_digest",
    "measure",
    "preflight",
    "step_plan",
    "window",
]

SEED = 20140  # the copy's seed, whatever the scenario's: its noise is the check's, not a mission's
# the scenario's tables the check never reads: left out of its digest (``inputs_digest``)
# (the terrain too: the test UAVs fly over a flat ground of the check's own, ``preflight``)
UNREAD = ("name", "target", "formation", "limits", "planner", "bounds", "campaign", "caps",
          "terrain")  # fmt: skip
KEY = "[flight] controller"  # the key a refusal names
STEP = 1.0  # m, the position steps
YAW_STEP = math.radians(30.0)  # rad, the yaw step
SETTLING = 8.0  # 1, the window is SETTLING / (zeta w) of the slowest loop: two 2 % settling times
WINDOW_MIN = 3.0  # s, the shortest window
SPACING = 20.0  # m, between the test UAVs (they never collide: mjcf.scene)
ALTITUDE = 50.0  # m, above the flat ground
TESTS = ("hover", "yaw step", "position step x", "position step y", "position step z")
_NAMES = ("hover", "yaw", "step_x", "step_y", "step_z")  # the test UAVs' names
_AXES = {"position step x": 0, "position step y": 1, "position step z": 2}


@dataclass(frozen=True)
class Bounds:
    """What the check holds the flight to (docs/preflight.md gives the reasons)."""

    hover: float = 0.1  # m, the hover's largest distance from its point (plus the noise's share)
    noise_share: float = 3.0  # 1, times the position noise's std added to the hover bound
    settle: float = 0.1  # 1, share of the step left over the window's last quarter
    overshoot: float = 0.25  # 1, share of the step beyond its target (a damping ratio of 0.4)
    tilt: float = math.radians(75.0)  # rad, the largest tilt (a flip is 90 deg)
    hover_clipped: float = 0.5  # 1, share of the hover's ticks with a rotor clipped
    step_clipped: float = 0.5  # 1, share of a step's ticks with a rotor clipped
    phase_margin: float = 45.0  # deg, the designed loops' least phase margin


@dataclass(frozen=True)
class Check:
    """One measured value against its bound."""

    name: str  # "hover", "position step x", "tilt", ...
    value: float  # the measured value, in unit
    bound: float  # its bound, in unit (value <= bound passes)
    unit: str  # "m", "deg", "%"
    text: str  # what was measured, in words (the refusal's part when it fails)
    at_least: bool = False  # value >= bound passes (else value <= bound)

    @property
    def passed(self) -> bool:
        """The bound held (a NaN never holds one)."""
        return bool(self.value >= self.bound if self.at_least else self.value <= self.bound)


@dataclass(frozen=True)
class PreflightResult:
    """The check's measured values and bounds, which failed, and what it cost."""

    airframe: str  # [flight] quadrotor: a built-in's name or the absolute path of its file
    controller: str  # [flight] controller
    plant: str  # [flight] plant
    checks: tuple[Check, ...]
    simulated_s: float  # s, the flight's length (the window)
    wall_s: float  # s, wall time of the check (the scene built, the flight, the measures)
    inputs: str = ""  # the digest of the flown copy (inputs_digest): who the verdict is for
    skipped: tuple[str, ...] = ()  # tests not run, with why
    extra: dict[str, Any] = field(default_factory=dict)  # where it ran ("background", ...)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> tuple[Check, ...]:
        return tuple(c for c in self.checks if not c.passed)

    def reason(self) -> str:
        """The refusal's text: who cannot hold what, and each failed measure."""
        who = f"the {self.controller} controller cannot hold {self.airframe}"
        return f"{who} on the {self.plant} plant: " + "; ".join(c.text for c in self.failed)

    def refusal(self) -> ScenarioError | None:
        """``ScenarioError(key="[flight] controller")`` when a check failed, else None."""
        return None if self.passed else ScenarioError(self.reason(), key=KEY)

    def to_json(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["checks"] = [dataclasses.asdict(c) for c in self.checks]
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> PreflightResult:
        data = dict(data)
        data["checks"] = tuple(Check(**c) for c in data["checks"])
        data["skipped"] = tuple(data.get("skipped", ()))
        return cls(**data)


def window(gains, *, paper: bool = False, yaw_max: float = math.inf) -> float:
    """s, the flight's length for ``gains`` (``flight.control.Gains``): ``SETTLING / (zeta w)``
    of the slowest of the position, altitude and yaw loops (the paper's law: its outer loops
    at ``paper_omega``), at least ``WINDOW_MIN``; and at least the yaw step's slew plus the yaw
    loop's settling where the yaw error is bounded (``yaw_max`` rad, the rotors' yaw authority
    share, ``flight.control.make_law``): the bounded error turns at w_y yaw_max / (2 zeta_y)
    rad/s, so ``YAW_STEP`` takes (YAW_STEP - yaw_max) / that rate before the loop is linear,
    then one 2 % settling time, all before the window's last quarter (where it is measured)."""
    wp = gains.paper_omega if paper else gains.position_omega
    wz = gains.paper_omega if paper else gains.altitude_omega
    loops = (
        (wp, gains.position_zeta),
        (wz, gains.altitude_zeta),
        (gains.yaw_omega, gains.yaw_zeta),
    )
    settle = max(SETTLING / (z * w) for w, z in loops)
    wy, zy = gains.yaw_omega, gains.yaw_zeta
    slew = max(0.0, YAW_STEP - yaw_max) / (wy * yaw_max / (2.0 * zy)) if yaw_max > 0 else 0.0
    return max(WINDOW_MIN, settle, (slew + 0.5 * SETTLING / (zy * wy)) / 0.75)


def _starts() -> np.ndarray:
    return np.array([(SPACING * i, 0.0, ALTITUDE) for i in range(len(TESTS))], float)


def check_scenario(scenario):
    """The copy of ``scenario`` the check flies: its five UAVs in a box around them, no zones,
    the sensing of its ``[disturbances]`` alone, samples every control tick, and the seed
    ``SEED``."""
    from contract.flight import Disturbances
    from contract.scenario import UAV
    from contract.world import WorldBox

    dist = scenario.disturbances
    sensing = ("noise_position", "noise_velocity", "noise_attitude", "noise_rate", "latency")
    starts = _starts()
    margin = SPACING  # m, room around the UAVs (a step is STEP m)
    box = WorldBox(
        x=(float(starts[0, 0] - margin), float(starts[-1, 0] + margin)),
        y=(-margin, margin),
        z=(0.0, 2 * ALTITUDE),
    )
    uavs = tuple(UAV(name=n, start=tuple(p)) for n, p in zip(_NAMES, starts, strict=True))
    fp = dataclasses.replace(scenario.flight, log_dt=scenario.flight.control_dt)
    return scenario.replace(
        uav=uavs, zones=(), world=box, flight=fp, seed=SEED,
        disturbances=Disturbances(**{k: getattr(dist, k) for k in sensing}),
    )  # fmt: skip


def step_plan(copy, seconds: float):
    """The tests' plan (``flight.reference.SimplePlan``): every reference at rest at its start,
    the steps' jumping by ``STEP`` between the first two control ticks (knots at a quarter and
    three quarters of the first period: no tick sees the curve across the jump)."""
    from .reference import SimplePlan

    dt = copy.flight.control_dt
    t = np.array([0.0, 0.25 * dt, 0.75 * dt, seconds])
    starts = copy.starts
    p = np.repeat(starts[:, None, :], t.size, axis=1)
    for test, axis in _AXES.items():
        p[TESTS.index(test), 2:, axis] += STEP
    zero = np.zeros_like(p)
    return SimplePlan(t=t, names=copy.names, p=p, v=zero, a=zero.copy())


def inputs_digest(copy) -> str:
    """A digest of the flown copy's keys (every default filled in, paths absolute) but the
    tables it never reads (``UNREAD``): a verdict computed elsewhere (``harness.jit_warm``, an
    earlier mission of a suite) is for this scenario only when it carries it."""
    from contract.scenario import scenario_to_dict

    keys = {k: v for k, v in scenario_to_dict(copy).items() if k not in UNREAD}
    text = json.dumps(keys, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def digest_for(scenario) -> str:
    """The ``inputs`` a verdict on ``scenario`` carries (``inputs_digest`` of its copy)."""
    from mjcf.timestep import with_physics_dt

    return inputs_digest(check_scenario(with_physics_dt(scenario)))


def _design(scenario, frame):
    """(the designed gains, the design's row or None): the gains the flight flies
    (``flight.design``, for the law of ``[flight] controller``) and, for the built-in laws
    that fly them, whether they keep the margins."""
    from .controllers import design_for, load_controller
    from .design import PM_REQUIRED

    spec = load_controller(scenario.flight.controller, resolve=scenario.resolve)
    law = spec.law or "default"
    found = design_for(scenario, frame, spec)
    if spec.cls is not None or law == "paper":  # a plug-in's own gains; the paper's as printed
        return found.gains, None
    pm = float(found.margins.phase_margin)
    text = found.problem or f"the designed loops keep {pm:.0f} deg of phase margin"
    value = pm if found.problem is None else math.nan  # a problem fails whatever the margin
    return found.gains, Check("design", float(value), PM_REQUIRED, "deg", text, at_least=True)


def _start_yaw() -> np.ndarray:
    yaw = np.zeros(len(TESTS))
    yaw[TESTS.index("yaw step")] = YAW_STEP
    return yaw


def preflight(scenario, *, bounds: Bounds = Bounds()) -> PreflightResult:
    """The pre-flight check of ``scenario``'s controller on its airframe (module doc), flown
    over a flat ground at height 0 under the check's box (``mjcf.flat``), whatever the
    scenario's terrain. Raises what the flight raises for a refused model or controller
    (``ScenarioError``); a failed check is no exception: ``refusal()``.
    """
    from mjcf.flat import flat_surface, flat_world
    from mjcf.quadrotor import airframe
    from mjcf.timestep import with_physics_dt

    from .control import make_law
    from .loop import fly

    t0 = time.perf_counter()
    scenario = with_physics_dt(scenario)
    frame = airframe(scenario.flight.quadrotor, resolve=scenario.resolve)
    gains, design_row = _design(scenario, frame)
    paper = _law_of(scenario) == "paper"
    law = make_law(frame, mode="paper" if paper else "default", gains=gains)
    seconds = window(gains, paper=paper, yaw_max=law.yaw_err_max)
    copy = check_scenario(scenario)
    world = flat_world(copy, flat_surface(copy.world, SPACING / 2, 0.0))
    flight = fly(copy, step_plan(copy, seconds), world=world, start_yaw=_start_yaw())
    checks = measure(flight, copy, seconds, bounds)
    skipped = ()
    return PreflightResult(
        airframe=_airframe_name(scenario), controller=scenario.flight.controller,
        plant=scenario.flight.plant, checks=(*([design_row] if design_row else []), *checks),
        simulated_s=float(seconds), wall_s=time.perf_counter() - t0,
        inputs=inputs_digest(copy), skipped=skipped,
    )  # fmt: skip


def _law_of(scenario) -> str:
    """The compiled law ``[flight] controller`` flies ("default" for a Python controller)."""
    from .controllers import load_controller

    return load_controller(scenario.flight.controller, resolve=scenario.resolve).law or "default"


def _airframe_name(scenario) -> str:
    """``[flight] quadrotor`` as ``scenario.json`` writes it (a file's path absolute), so that
    a verdict reads the same wherever it was computed."""
    from contract.scenario import scenario_to_dict

    return str(scenario_to_dict(scenario)["flight"]["quadrotor"])


def measure(flight, copy, seconds: float, bounds: Bounds = Bounds(), *, yawed: bool = True):
    """The rows (``Check``) of the flown tests: ``flight`` (a ``flight.record.Flight``) of the
    copy ``copy`` (``check_scenario``) over ``seconds``; yawed: the yaw step was flown."""
    from .plant import sensing_of

    late = flight.t >= 0.75 * seconds  # the window's last quarter
    rows = [_crash_row(flight), _tilt_row(flight, bounds)]
    hover_bound = bounds.hover + bounds.noise_share * sensing_of(copy).position
    i = TESTS.index("hover")
    drift = float(np.max(np.linalg.norm(flight.p[i] - flight.ref_p[i], axis=-1)))
    rows.append(Check("hover", drift, hover_bound, "m",
                      f"hover drifts {drift:.2g} m from its point (bound {hover_bound:.2g} m)"))  # fmt: skip
    rows.append(_clip_row(flight, "hover", bounds.hover_clipped))
    for test, axis in _AXES.items():
        rows += _step_rows(flight, TESTS.index(test), test, axis, late, bounds)
    steps = [TESTS.index(t) for t in _AXES]
    worst = max(steps, key=lambda i: _clipped_share(flight, i))
    rows.append(_clip_row(flight, TESTS[worst], bounds.step_clipped))
    if yawed:
        rows.append(_yaw_row(flight, late, bounds))
    return rows


def _crash_row(flight) -> Check:
    hit = [i for i, r in enumerate(flight.crash_reason) if r]
    finite = all(np.all(np.isfinite(a)) for a in (flight.p, flight.v, flight.rpy))
    if not hit:
        text = "no crash" if finite else "the flight's state is not finite"
        return Check("crash", 0.0 if finite else math.nan, 0.0, "", text)
    i = min(hit, key=lambda k: flight.crash_time[k])  # the first to crash
    what = f"the {TESTS[i]} crashed ({flight.crash_reason[i]}) at {flight.crash_time[i]:.2f} s"
    if len(hit) > 1:
        what += f", {len(hit) - 1} more of the {len(TESTS)} tests after it"
    return Check("crash", float(len(hit)), 0.0, "", what)


def _tilt_row(flight, bounds: Bounds) -> Check:
    tilt = np.where(np.isfinite(flight.tilt_max), flight.tilt_max, np.inf)  # NaN: the worst
    i = int(np.argmax(tilt))
    deg = math.degrees(float(tilt[i]))
    bound = math.degrees(bounds.tilt)
    return Check("tilt", deg, bound, "deg",
                 f"tilt reaches {deg:.0f} deg in the {TESTS[i]} (bound {bound:.0f} deg)")  # fmt: skip


def _clipped_share(flight, i: int) -> float:
    return float(flight.clipped_ticks[i]) / max(1, int(flight.control_ticks[i]))


def _clip_row(flight, test: str, bound: float) -> Check:
    share = 100.0 * _clipped_share(flight, TESTS.index(test))
    name = "hover clipping" if test == "hover" else "step clipping"
    text = f"rotors clipped on {share:.2g} % of the {test}'s ticks (bound {100 * bound:.0f} %)"
    return Check(name, share, 100.0 * bound, "%", text)


def _step_rows(flight, i: int, test: str, axis: int, late, bounds: Bounds) -> list[Check]:
    """A step's settling (the error over the window's last quarter) and overshoot."""
    moved = (flight.p[i, :, axis] - flight.p[i, 0, axis]) / STEP  # 1, the share of the step
    left = float(np.max(np.abs(1.0 - moved[late]))) * STEP
    by = float(flight.t[late][0])
    over = 100.0 * max(0.0, float(np.max(moved)) - 1.0)
    settle_bound = bounds.settle * STEP
    return [
        Check(test, left, settle_bound, "m",
              f"{test} settles to {left:.2g} m of {STEP:g} m by {by:.3g} s "
              f"(bound {settle_bound:.2g} m)"),
        Check(f"{test} overshoot", over, 100.0 * bounds.overshoot, "%",
              f"{test} overshoots by {over:.2g} % (bound {100 * bounds.overshoot:.0f} %)"),
    ]  # fmt: skip


def _yaw_row(flight, late, bounds: Bounds) -> Check:
    i = TESTS.index("yaw step")
    yaw = np.unwrap(flight.rpy[i, :, 2])
    left = math.degrees(float(np.max(np.abs(yaw[late]))))
    bound = math.degrees(bounds.settle * YAW_STEP)
    by = float(flight.t[late][0])
    text = (
        f"yaw step settles to {left:.2g} deg of {math.degrees(YAW_STEP):.0f} deg by {by:.3g} s "
        f"(bound {bound:.2g} deg)"
    )
    return Check("yaw step", left, bound, "deg", text)
