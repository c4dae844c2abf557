"""The pre-flight check (flight.preflight, docs/preflight.md): its plan, its measures against
closed forms, its verdicts on the OS4 and on an airframe the controller cannot hold, the
refusal through ``uavform run`` that leaves nothing behind, the background verdict against the
foreground's, and determinism."""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from contract.errors import ScenarioError
from flight import preflight as pf
from flight.record import Flight
from flight.reference import hermite
from harness import jit_warm, pipeline
from harness.cli import main
from harness.setup import load_setup

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "scenarios" / "small.toml"
OS4 = ROOT / "mjcf" / "assets" / "os4.xml"


def _setup(tmp_path: Path, *, flight: dict | None = None, name: str = "small"):
    """small.toml with [flight] keys changed, read from tmp_path (its relative paths there)."""
    data = tomllib.loads(SMALL.read_text())
    data["name"] = name
    data.setdefault("flight", {}).update(flight or {})
    return load_setup(data, base_dir=str(tmp_path))


def _slow_rotors(tmp_path: Path) -> Path:
    """The OS4 with rotors behind a 0.4 s first-order filter (its own actuator dynamics):
    mjcf.checks passes it (thrust-to-weight 2.5, a positive time constant)."""
    text = re.sub(
        r'<motor class="os4" (name="rotor\d" site="rotor\d" gear="[^"]+")/>',
        r'<general class="os4" \1 ctrlrange="0 3.9853125" dyntype="filterexact" dynprm="0.4"/>',
        OS4.read_text(),
    )
    assert text.count('dyntype="filterexact"') == 4
    path = tmp_path / "slow_rotors.xml"
    path.write_text(text)
    return path


# -- the plan and the copy (no flight) ----------------------------------------------------------
def test_the_ticks_see_a_step_in_the_reference_and_nothing_across_it(tmp_path):
    copy = pf.check_scenario(_setup(tmp_path).scenario)
    plan = pf.step_plan(copy, 3.0)
    dt = copy.flight.control_dt
    ticks = dt * np.arange(round(3.0 / dt) + 1)
    p, v, a = hermite(plan.t, plan.p, plan.v, ticks)  # (K, U, 3)
    assert np.array_equal(v, np.zeros_like(v)) and np.array_equal(a, np.zeros_like(a))
    starts = copy.starts
    assert np.allclose(p[0], starts, rtol=1e-14, atol=0)  # tick 0: every reference at its start
    jumped = starts.copy()
    for test, axis in (("position step x", 0), ("position step y", 1), ("position step z", 2)):
        jumped[pf.TESTS.index(test), axis] += pf.STEP
    assert np.allclose(p[1:], jumped, rtol=1e-14, atol=0)  # then the step, held


def test_the_copy_keeps_the_sensing_alone_and_its_own_seed(tmp_path):
    s = _setup(tmp_path).scenario
    loud = s.replace(
        disturbances=s.disturbances.__class__(wind=(5.0, 0.0, 0.0), mass_error=0.2, latency=0.04)
    )
    copy = pf.check_scenario(loud)
    assert copy.disturbances.wind == (0.0, 0.0, 0.0) and copy.disturbances.mass_error == 0.0
    assert copy.disturbances.latency == 0.04  # the sensing is the flight's
    assert copy.seed == pf.SEED != s.seed
    assert copy.names == ("hover", "yaw", "step_x", "step_y", "step_z")
    assert copy.flight.log_dt == copy.flight.control_dt
    assert pf.digest_for(s) == pf.digest_for(s)
    # one verdict for every mission of this airframe, controller, plant and sensing
    other = s.replace(seed=s.seed + 1, name="other", target=s.target.__class__((1.0, 2.0, 3.0)),
                      terrain=dataclasses.replace(s.terrain, clearance=s.terrain.clearance + 5.0))  # fmt: skip
    assert pf.digest_for(s) == pf.digest_for(other)
    assert pf.digest_for(s) != pf.digest_for(loud)  # its sensing differs
    slower = s.replace(flight=dataclasses.replace(s.flight, control_dt=2 * s.flight.control_dt))
    assert pf.digest_for(s) != pf.digest_for(slower)


def test_the_check_never_reads_the_terrain(tmp_path):
    """The digest leaves [terrain] out because the check flies over its own flat ground: two
    missions whose terrain differs in every key (base, grid, relief) get the same checks, value
    for value, as well as the same digest."""
    s = _setup(tmp_path).scenario
    t = s.terrain
    other = s.replace(terrain=dataclasses.replace(
        t, base=t.base + 300.0, resolution=2 * t.resolution, count=t.count + 3))  # fmt: skip
    assert pf.digest_for(s) == pf.digest_for(other)
    here, there = pf.preflight(s), pf.preflight(other)
    assert here.inputs == there.inputs
    assert [(c.name, c.value) for c in here.checks] == [(c.name, c.value) for c in there.checks]


def test_the_window_is_two_settling_times_of_the_slowest_loop():
    from flight.control import Gains

    assert pf.window(Gains()) == pf.WINDOW_MIN  # 8 / (0.9 * 4) = 2.2 s: the floor
    slow = Gains(position_omega=1.0, position_zeta=0.9)
    assert pf.window(slow) == pytest.approx(8.0 / 0.9)


def _second_order(t, zeta, w):
    """The unit step response of w^2 / (s^2 + 2 zeta w s + w^2), zeta < 1 (closed form)."""
    wd = w * math.sqrt(1 - zeta**2)
    return 1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))


def _flight_of(copy, t, progress, yaw, hover_offset) -> Flight:
    """A Flight of the five tests of ``copy``: the steps along ``progress`` (share of STEP),
    the yaw test at ``yaw`` (rad), the hover ``hover_offset`` m off its point."""
    u, m = len(pf.TESTS), t.size
    ref = np.repeat(copy.starts[:, None, :], m, axis=1)
    p, rpy = ref.copy(), np.zeros((u, m, 3))
    for test, axis in (("position step x", 0), ("position step y", 1), ("position step z", 2)):
        i = pf.TESTS.index(test)
        ref[i, 1:, axis] += pf.STEP
        p[i, :, axis] += pf.STEP * progress
    p[pf.TESTS.index("hover"), :, 0] += hover_offset
    rpy[pf.TESTS.index("yaw step"), :, 2] = yaw
    nan = np.full(u, np.nan)
    return Flight(t=t, names=pf.TESTS, p=p, v=np.zeros_like(p), rpy=rpy,
                  rotor_speed=np.zeros((u, m, 4)), ref_p=ref, ref_v=np.zeros_like(p),
                  crash_time=nan, crash_reason=("",) * u, control_ticks=np.full(u, m),
                  clipped_ticks=np.zeros(u, int), tilt_max=np.full(u, 0.1),
                  thrust_margin_min=np.ones(u))  # fmt: skip


def test_the_measures_against_a_second_order_step_in_closed_form(tmp_path):
    """A step response of damping 0.5 overshoots by exp(-pi zeta / sqrt(1 - zeta^2)) = 16.3 %;
    one of damping 0.3 by 37.2 %, over the 25 % bound; the hover's offset and the yaw's
    remainder are read as they are."""
    copy = pf.check_scenario(_setup(tmp_path).scenario)
    t = np.arange(0.0, 6.0 + 1e-9, 0.01)
    for zeta, passes in ((0.5, True), (0.3, False)):
        yaw = np.radians(30.0) * np.exp(-t)
        flight = _flight_of(copy, t, _second_order(t, zeta, 4.0), yaw, 0.05)
        rows = {c.name: c for c in pf.measure(flight, copy, 6.0)}
        over = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
        assert rows["position step x overshoot"].value == pytest.approx(over, abs=0.05)
        assert rows["position step z overshoot"].passed is passes
        late = t >= 4.5
        left = np.max(np.abs(1 - _second_order(t[late], zeta, 4.0)))
        assert rows["position step y"].value == pytest.approx(left)
        assert rows["hover"].value == pytest.approx(0.05) and rows["hover"].passed
        yaw_left = math.degrees(math.radians(30.0) * math.exp(-4.5))
        assert rows["yaw step"].value == pytest.approx(yaw_left) and rows["yaw step"].passed


def test_a_nan_never_holds_a_bound_and_a_result_reads_back_from_json():
    bad = pf.Check("hover", math.nan, 0.1, "m", "hover drifts nan m")
    low = pf.Check("design", 50.0, 45.0, "deg", "margins", at_least=True)
    assert not bad.passed and low.passed
    result = pf.PreflightResult("os4", "default", "realistic", (bad, low), 3.0, 1.0, "abc")
    back = pf.PreflightResult.from_json(result.to_json())
    assert back == result and not back.passed and back.failed == (bad,)
    err = back.refusal()
    assert err.key == "[flight] controller"
    assert str(err) == (
        "[flight] controller: the default controller cannot hold os4 on the realistic plant: "
        "hover drifts nan m"
    )


def _values(result) -> list[tuple[str, str, str]]:
    """Each row's name, value and bound, exactly (repr: a NaN equals a NaN)."""
    return [(c.name, repr(c.value), repr(c.bound)) for c in result.checks]


# -- flown --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def os4_results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("os4")
    return {plant: pf.preflight(_setup(tmp, flight={"plant": plant}).scenario)
            for plant in ("realistic", "ideal")}  # fmt: skip


@pytest.mark.parametrize("plant", ["realistic", "ideal"])
def test_the_os4_passes_on_both_plants(os4_results, plant):
    result = os4_results[plant]
    assert result.passed, result.reason()
    names = {c.name for c in result.checks}
    assert {"crash", "tilt", "hover", "position step x", "position step z"} <= names
    assert result.simulated_s >= pf.WINDOW_MIN and result.wall_s > 0


def test_the_reason_names_the_axis_and_the_measured_amount(tmp_path, os4_results):
    strict = pf.Bounds(settle=1e-6)  # a settling nothing reaches: each step's row fails
    result = pf.preflight(_setup(tmp_path).scenario, bounds=strict)
    rows = {c.name: c for c in result.checks}
    before = {c.name: c for c in os4_results["realistic"].checks}
    assert rows["position step x"].value == before["position step x"].value  # deterministic
    reason = str(result.refusal())
    for axis in "xyz":
        left = rows[f"position step {axis}"].value
        assert f"position step {axis} settles to {left:.2g} m of 1 m by " in reason
    assert reason.startswith("[flight] controller: the default controller cannot hold os4 on "
                             "the realistic plant: ")  # fmt: skip
    assert "hover" not in reason  # only what failed


HOT = """
from flight.control import Gains
from flight.controllers import Controller


class Hot(Controller):
    law = "default"

    def gains(self):  # twice the attitude bandwidth of before the design, blind to the lag
        return Gains(attitude_omega=40.0, position_omega=6.0, altitude_omega=6.0)
"""


def test_gains_blind_to_the_rotor_lag_are_refused_by_the_flight_itself(tmp_path):
    (tmp_path / "hot.py").write_text(HOT)
    result = pf.preflight(_setup(tmp_path, flight={"controller": "hot.py:Hot"}).scenario)
    rows = {c.name: c for c in result.checks}
    assert "design" not in rows  # a plug-in's own gains: the simulation alone judges them
    assert not rows["crash"].passed and "crashed (flip) at " in rows["crash"].text
    assert rows["tilt"].value > 90.0
    assert str(result.refusal()).startswith(
        "[flight] controller: the hot.py:Hot controller cannot hold os4 on the realistic "
        "plant: the "
    )


def test_an_airframe_the_controller_cannot_hold_is_refused_and_leaves_nothing(tmp_path, capsys):
    model = _slow_rotors(tmp_path)
    scenario = tmp_path / "slow.toml"
    scenario.write_text(SMALL.read_text().replace(
        "[bounds]", f'[flight]\nquadrotor = "{model.name}"\n\n[bounds]'))  # fmt: skip
    fresh = tmp_path / "runs" / "new"
    assert main(["--quiet", "run", str(scenario), "--out", str(fresh), "--no-video"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"uavform: error: {scenario}: [flight] controller: the default "
                          f"controller cannot hold {model.resolve()} on the realistic plant: ")  # fmt: skip
    assert len(err.splitlines()) == 1
    assert not fresh.exists()  # created by the run: removed
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["--quiet", "run", str(scenario), "--out", str(empty), "--no-video"]) == 2
    assert list(empty.iterdir()) == []  # an existing empty folder: left empty


def test_the_background_verdict_is_the_foregrounds(tmp_path, os4_results, monkeypatch):
    setup = _setup(tmp_path)
    with jit_warm.start("flight", preflight=setup.scenario) as warm:
        assert warm.wait()
        verdict = warm.verdict()
    assert verdict is not None and verdict.extra["where"] == "background"
    here = os4_results["realistic"]
    assert _values(verdict) == _values(here)  # bit for bit: the same seeds and kernels
    assert verdict.inputs == here.inputs == pf.digest_for(setup.scenario)
    monkeypatch.setattr(pf, "preflight", lambda *a, **k: pytest.fail("checked again"))
    if verdict.passed:  # taken as it is, not checked again
        assert pipeline.preflight(setup, verdict) is verdict
    else:
        with pytest.raises(ScenarioError, match=re.escape(verdict.reason())):
            pipeline.preflight(setup, verdict)


def test_a_verdict_for_another_scenario_or_none_is_checked_again(tmp_path, monkeypatch):
    setup = _setup(tmp_path)
    stale = pf.PreflightResult("os4", "default", "realistic", (), 3.0, 1.0, "another one")
    ran = []
    fresh = pf.PreflightResult("os4", "default", "realistic", (), 3.0, 1.0, "")
    monkeypatch.setattr(pf, "preflight", lambda s: ran.append(s) or fresh)
    assert pipeline.preflight(setup, stale) is fresh
    assert pipeline.preflight(setup, None) is fresh and len(ran) == 2
    failed = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    warm = jit_warm.Warmup(failed, tmp_path)
    assert not warm.wait() and warm.verdict() is None  # a failed process gives none
