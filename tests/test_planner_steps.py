"""The steps of the compiled planner's loop (planner.kernel, kernel_hard, kernel_frame), each
called on its own against a hand computation, the guarded math of the kernels
(planner.kmath) compiled and interpreted alike, and the [planner] tuning fields.
"""

from __future__ import annotations

import importlib
import math
from pathlib import Path

import numpy as np
import pytest

from contract.planning import Limits, PlannerParams
from harness.setup import load_scenario, scenario_from_dict
from planner import kernel, kernel_frame, kernel_hard, kmath
from terrain.heightfield import Heightfield
from terrain.scenario_world import build_scenario_world
from tests.interpreted import interpreted
from tests.kernel_helpers import far_pairs

ROOT = Path(__file__).resolve().parents[1]
FLAT = Heightfield(np.array([-1e5, 1e5]), np.array([-1e5, 1e5]), np.zeros((2, 2))).record()


@pytest.fixture(scope="module")
def base():
    """The small scenario's mission record (the defaults of [planner] and [limits])."""
    from planner.mission import Mission

    s = load_scenario(ROOT / "scenarios" / "small.toml")
    return Mission.of(s, build_scenario_world(s)).record(10, 0)


def _with(prm, *, lo=-1e5, hi=1e5, floor=20.0, clearance=30.0, **changes):
    hard = prm.hard._replace(lo=np.full(3, float(lo)), hi=np.full(3, float(hi)), floor=floor,
                             clearance=clearance)  # fmt: skip
    return prm._replace(hard=hard, **changes)


def _forces(prm, k, p, v, ref, hist, gaps=None):
    """One call of kernel._forces with every obstacle far: (an, q, vel, acc, near)."""
    n = p.shape[0]
    gaps = np.full((1, n), 1e4) if gaps is None else gaps
    z3 = [np.zeros((n, 3)) for _ in range(8)]
    e, es, fb, vel, acc, qa, wa, an = z3
    near = np.zeros(n)
    kernel._forces(prm, k, False, p, v, hist, ref, gaps, np.zeros(gaps.shape, np.bool_),
                   np.zeros((*gaps.shape, 3)), e, es, fb, near, vel, acc, qa, wa, an,
                   far_pairs(n))  # fmt: skip
    return an, qa, vel, acc, near


def test_reference_motion_differentiates_a_parabola(base):
    prm = _with(base, frozen=True, ff=True)
    dt, tau, acc = prm.dt, prm.ff_tau, np.array([[0.2, -0.1, 0.05]])
    r0, v0 = np.array([[10.0, 20.0, 30.0]]), np.array([[1.0, 2.0, -0.5]])
    hist = np.zeros((3, 1, 3))
    _, _, vel, a0, _ = _forces(prm, 0, r0, np.zeros((1, 3)), r0, hist)
    # the first reference counts as having been there at rest
    assert np.array_equal(vel, np.zeros((1, 3))) and np.array_equal(a0, np.zeros((1, 3)))
    # step 1: the second difference sees a jump from rest, (r1 - r0) / dt^2, low-passed once
    r1 = r0 + v0 * dt + 0.5 * acc * dt * dt
    blend = dt / (tau + dt)
    _, _, vel, a1, _ = _forces(prm, 1, r1, np.zeros((1, 3)), r1, hist)
    acc1 = blend * (r1 - r0) / dt**2
    assert np.allclose(a1, acc1, rtol=1e-12)
    assert np.allclose(vel, (r1 - r0) / dt + 0.5 * dt * acc1, rtol=1e-12)
    assert np.array_equal(hist[0], r1) and np.array_equal(hist[1], r0)
    for k in range(2, 200):
        t = k * dt
        r = r0 + v0 * t + 0.5 * acc * t * t
        _, _, vel, ak, _ = _forces(prm, k, r, np.zeros((1, 3)), r, hist)
    # after 20 s (66 time constants) the filter has forgotten the jump: exact derivatives
    assert np.allclose(ak, acc, rtol=1e-9, atol=1e-12)
    assert np.allclose(vel, v0 + acc * t, rtol=1e-9)


def test_potential_force_far_from_everything_is_the_attraction(base):
    prm = _with(base, frozen=False, gains=base.gains._replace(g=-0.004))
    lim = Limits()
    p = np.array([[0.0, 0.0, 100.0], [-500.0, 0.0, 100.0]])
    ref = p + np.array([[10.0, 0.0, 0.0], [0.0, -50.0, 3.0]])
    e_sat = p - ref  # within d_att: not saturated
    _, q, _, _, near = _forces(prm, 0, p, np.zeros_like(p), ref, np.zeros((3, 2, 3)))
    assert np.array_equal(q, -0.004 * e_sat)  # 2 k_att (r - p), nothing else
    assert np.allclose(near, 500.0)
    # two UAVs a little beyond the separation: the wingman is pushed away from the leader
    # with the exponential field of the gap d (Sec. 3.3), the leader is not
    p = np.array([[0.0, 0.0, 100.0], [-30.0, 0.0, 100.0]])
    _, q, _, _, _ = _forces(prm, 0, p, np.zeros_like(p), p, np.zeros((3, 2, 3)))
    d = 30.0 - lim.separation
    a = 1 / math.sqrt(2 * prm.l_rep_uav)
    mag = (
        2.0 * prm.k_rep_uav * prm.l_rep_uav * max(d, a) * math.exp(-prm.l_rep_uav * max(d, a) ** 2)
    )
    assert np.allclose(q, [[0.0, 0.0, 0.0], [-mag, 0.0, 0.0]])


def test_the_command_is_the_potential_plus_the_clipped_control_less_the_drag(base):
    prm = _with(base, frozen=True, ff=False)
    gains = prm.gains
    p, v = np.array([[0.0, 0.0, 100.0]]), np.array([[2.0, 0.0, -1.0]])
    an, _, _, _, _ = _forces(prm, 0, p, v, p.copy(), np.zeros((3, 1, 3)))
    u = np.clip(-gains.ks_w * v, -prm.u_max, prm.u_max) - gains.l_w * v
    assert np.allclose(an, u - prm.kz * v, rtol=1e-12)


def _constrain(prm, p, v, a, an):
    n = p.shape[0]
    an = np.array(an, float)
    kernel_hard.constrain(prm, p, v, a, np.full((1, n), 1e4), np.zeros((1, n, 3)), an,
                          np.zeros((n, 3)))  # fmt: skip
    return an


def test_constrained_acceleration_bounds_the_jerk_and_governs_the_speed(base):
    prm, lim = _with(base, gov=True, jerk=True), Limits()
    p, v = np.zeros((1, 3)), np.zeros((1, 3))
    a = _constrain(prm, p, v, np.zeros((1, 3)), [[5.0, 0.0, -3.0]])
    step = prm.jerk_max * prm.dt  # from rest: each axis moves by at most jerk_max dt
    assert np.allclose(a, [[step, 0.0, -step]], rtol=1e-12)
    # near the horizontal speed limit the speed may rise by at most (limit - speed) / tau
    v = np.array([[lim.v_horizontal - 0.01, 0.0, 0.0]])
    a = _constrain(prm, p, v, np.array([[0.2, 0.0, 0.0]]), [[0.2, 0.0, 0.0]])
    assert a[0, 0] == pytest.approx(0.01 / prm.speed_tau, rel=1e-9)
    # the hard bounds: whatever the command, |a| and the next speed stay within the limits
    rng = np.random.default_rng(2)
    for _ in range(200):
        v = rng.uniform(-1.0, 1.0, (1, 3)) * [lim.v_horizontal, lim.v_horizontal, lim.v_vertical]
        v[0, :2] *= min(1.0, lim.v_horizontal / np.hypot(*v[0, :2]))
        a = _constrain(prm, p, v, rng.normal(0, 1, (1, 3)), rng.normal(0, 20, (1, 3)))
        assert np.hypot(*a[0, :2]) <= lim.a_horizontal and abs(a[0, 2]) <= lim.a_vertical
        vn = v + prm.dt * a
        assert np.hypot(*vn[0, :2]) <= lim.v_horizontal + 1e-9
        assert abs(vn[0, 2]) <= lim.v_vertical + 1e-9


def test_descent_cap_keeps_the_downward_command_under_g(base):
    """The box's top braking a UAV that climbs at 5 m/s 0.5 m under it asks a downward
    acceleration the paper's a_vertical (10 m/s^2, more than g) allows and no quadrotor gives:
    descent_cap holds it to g (1 - descent_margin), a_vertical stays the upward limit."""
    from contract.planning import PlannerParams

    p, v = np.array([[0.0, 0.0, 99.5]]), np.array([[0.0, 0.0, 5.0]])
    cap = 9.81 * (1.0 - PlannerParams().descent_margin)
    assert base.a_down == pytest.approx(cap) and base.a_v == 10.0
    free = _with(base, hi=100.0, gov=False, jerk=False, a_down=base.a_v)
    assert _constrain(free, p, v, np.zeros((1, 3)), [[0.0, 0.0, 0.0]])[0, 2] < -cap - 1.0
    held = _with(base, hi=100.0, gov=False, jerk=False)
    assert _constrain(held, p, v, np.zeros((1, 3)), [[0.0, 0.0, 0.0]])[0, 2] >= -cap - 1e-9
    up = _constrain(held, p, -v, np.zeros((1, 3)), [[0.0, 0.0, 50.0]])[0, 2]
    assert up == pytest.approx(base.a_v)  # upward: a_vertical, as printed


def test_integrate_is_eq1_in_free_space_and_keeps_the_box(base):
    prm = _with(base, lo=0.0, hi=1000.0)
    dt = prm.dt
    p = np.array([[500.0, 500.0, 500.0], [999.95, 500.0, 500.0]])
    v = np.array([[1.0, -2.0, 0.5], [1.0, 0.0, 0.0]])
    a = np.array([[0.3, 0.0, -1.0], [0.0, 0.0, 0.0]])
    gaps, fresh = np.full((1, 2), 1e4), np.zeros((1, 2), np.bool_)
    pn, vn = np.zeros((2, 3)), np.zeros((2, 3))
    events = kernel_hard.integrate(prm, p, v, a, gaps, fresh, np.zeros((1, 2, 3)),
                                   np.zeros((0, 6)), FLAT, pn, vn, np.zeros((1, 2)),
                                   np.zeros((1, 7)), np.zeros(6))  # fmt: skip
    assert np.array_equal(pn[0], p[0] + dt * v[0] + 0.5 * dt * dt * a[0])
    assert np.array_equal(vn[0], v[0] + dt * a[0])
    # the second left the box: projected back onto it, its outward velocity removed
    assert events == 1 and pn[1, 0] == 1000.0 and vn[1, 0] == 0.0


def _guide():
    from planner.guide import GuidePath

    s = np.array([0.0, 50.0, 99.0, 100.0])  # a cap of 2 m/s braking to 0 over the last metre
    return GuidePath(np.stack([s, 0 * s, 0 * s], axis=1), s, np.tile([1.0, 0.0, 0.0], (4, 1)),
                     np.array([2.0, 2.0, 2.0, 0.0])).record()  # fmt: skip


def _advance(prm, lead, guide, *, p=None, ref=None, moved=None, psi=0.0, err=0.0):
    p = np.zeros((2, 3)) if p is None else p
    ref = np.zeros((2, 3)) if ref is None else ref
    moved = np.zeros(len(p) - 1) if moved is None else moved
    e = np.zeros((len(p), 3))
    e[0, 0] = err
    frame = np.array([psi, 0.3, 0.0, 0.0])
    kernel_frame.advance(prm, p, e, ref, moved, frame, lead, guide, np.zeros(6))


def test_leader_reference_cruises_waits_and_stops_at_the_end(base):
    prm, guide = _with(base, wait=True), _guide()
    lead = np.zeros(8)
    kernel_frame.start(prm._replace(guide=True), lead, np.zeros(4), guide, np.zeros(6))
    assert lead[0] == 0.0 and lead[1] == 0.0 and np.array_equal(lead[5:8], [1, 0, 0])
    _advance(prm, lead, guide)
    assert lead[0] == 0.0 and lead[1] == pytest.approx(prm.ref_accel * prm.dt)
    for _ in range(300):  # 30 s: up to the cap of 2 m/s at 0.1 m/s^2 (20 s)
        _advance(prm, lead, guide)
    assert lead[1] == pytest.approx(2.0)
    held = lead.copy()
    _advance(prm, held, guide, err=prm.leash)  # the leader lags: slow
    assert held[1] == pytest.approx(2.0 - prm.ref_accel * prm.dt)
    held = lead.copy()
    _advance(prm, held, guide, ref=np.array([[0.0, 0, 0], [prm.wait_lag, 0, 0]]))  # a wingman
    assert held[1] == pytest.approx(2.0 - prm.ref_accel * prm.dt)
    for _ in range(2000):
        _advance(prm, lead, guide)
    assert 100.0 - 1e-9 <= lead[0] <= 100.0 and lead[1] == 0.0
    assert np.allclose(lead[2:5], [100.0, 0.0, 0.0], atol=1e-9)


def test_wingmen_lag_is_along_the_frame_forward_axis(base):
    guide = _guide()
    cruising = np.array([50.0, 2.0, 50.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    p = np.zeros((3, 3))
    ref = np.array([[0.0, 0.0, 0.0], [5.0, 30.0, 9.0], [0.0, -10.0, 0.0]])  # flying north

    def speed(wait_lag, moved):
        lead = cruising.copy()
        _advance(base._replace(wait=True, wait_lag=wait_lag), lead, guide, p=p, ref=ref,
                 moved=np.array(moved, float), psi=math.pi / 2)  # fmt: skip
        return lead[1]

    assert speed(60.0, [0, 0]) == 2.0  # a lag of 30 m (not 31.7: only the forward axis) holds
    assert speed(30.0, [0, 0]) == pytest.approx(2.0 - base.ref_accel * base.dt)  # 30 m: slows
    assert speed(30.0, [1, 0]) == 2.0  # a moved target does not count; the other is ahead


def _record(prm, p, v, an, lead, length):
    n = p.shape[0]
    rec = [np.zeros((1, n, 3)) for _ in range(5)]
    return kernel._record(prm, 0, length, p, v, an, p, np.zeros((n - 1, 3)), np.zeros(n - 1),
                          np.full((1, n), 1e4), np.full(n, 1e4), lead, *rec,
                          np.zeros((1, n), np.bool_))  # fmt: skip


def test_the_stop_test_needs_the_path_end_the_target_and_rest(base):
    prm = base._replace(target=np.array([10.0, 0.0, 0.0]), arrive_tol=1.0, settle_speed=0.05,
                        guide=True)  # fmt: skip
    end, before = np.zeros(8), np.zeros(8)
    end[0], before[0] = 10.0, 9.0
    at = np.array([[10.5, 0.0, 0.5], [0.0, 0.0, 0.0]])
    rest, moving = np.zeros((2, 3)), np.array([[0.0, 0.0, 0.0], [0.0, 0.06, 0.0]])
    assert _record(prm, at, rest, rest, end, 10.0) == 3  # reached and settled
    assert _record(prm, at + [0.5, 0.5, -0.5], rest, rest, end, 10.0) == 0  # 1.22 m away
    assert _record(prm, at, rest, rest, before, 10.0) == 1  # the path not at its end
    assert _record(prm._replace(guide=False), at, rest, rest, before, 10.0) == 3
    assert _record(prm, at, moving, rest, end, 10.0) == 1  # a wingman still moving
    bad = rest.copy()
    bad[1, 2] = np.nan
    assert _record(prm, at, rest, bad, end, 10.0) == -2  # UAV 1's acceleration non-finite


def test_the_guarded_math_is_the_same_compiled_and_interpreted():
    xs = [4.0, 0.0, -0.0, -1e-300, -4.0, math.nan, math.inf]
    fast = [kmath.sqrt(x) for x in xs]
    slow = [interpreted("planner.kmath", "sqrt", x)[0] for x in xs[3:]]
    assert fast[:2] == [2.0, 0.0] and math.copysign(1.0, fast[2]) == -1.0
    assert all(math.isnan(f) and math.isnan(s) for f, s in zip(fast[3:6], slow[:3], strict=True))
    assert fast[6] == slow[3] == math.inf
    assert kmath.exp(1000.0) == interpreted("planner.kmath", "exp", 1000.0)[0] == math.inf
    assert kmath.exp(kmath.EXP_MAX) == math.exp(kmath.EXP_MAX) < math.inf
    assert math.isnan(kmath.exp(math.nan)) and kmath.exp(-1e4) == 0.0
    # kernels fed a negative decay l (the root of 2 l) or a NaN gap: the same number both
    # ways, where the interpreted run raised ValueError before the guard
    for module, name in (
        ("planner.kernel", "_magnitude"),
        ("planner.kernel_paper", "repulsion_slope"),
    ):
        for args in ((10.0, 1.0, -0.1, 60.0, True), (math.nan, 1.0, 0.1, 60.0, True)):
            fast = getattr(importlib.import_module(module), name)(*args)
            slow, _ = interpreted(module, name, *args)
            assert np.array_equal(fast, slow, equal_nan=True), (name, args)


def test_the_tuning_fields_come_from_the_planner_table():
    from contract.errors import ScenarioError
    from planner.mission import Mission

    base = {
        "name": "tuned",
        "world": {"x": [0.0, 1500.0], "y": [0.0, 1000.0], "z": [0.0, 500.0]},
        "uav": [
            {"name": "lead", "start": [100.0, 500.0, 200.0]},
            {"name": "w1", "start": [50.0, 400.0, 200.0]},
        ],
        "target": {"position": [1400.0, 500.0, 250.0]},
        "formation": {"spacing": 50.0},
    }
    tuned = {
        "speed_tau": 2.0,
        "ff_tau": 0.0,
        "fold_omega": 0.25,
        "fold_speed": 3.0,
        "fold_accel": 0.4,
        "fold_min_deg": 10.0,
        "frame_rate_cap": 0.1,
        "frame_tau": 5.0,
        "guide_radius": 100.0,
    }
    s = scenario_from_dict({**base, "planner": tuned})
    assert all(getattr(s.planner, k) == v for k, v in tuned.items())
    m = Mission.of(s, build_scenario_world(s))
    assert (m.arms.omega, m.arms.tip_speed, m.arms.tip_accel) == (0.25, 3.0, 0.4)
    assert m.arms.fold_min == pytest.approx(math.radians(10.0))
    assert m.frame.tau == 5.0 and m.frame.rate_max <= 0.1
    rec = m.record(10, 0)
    assert (rec.speed_tau, rec.ff_tau, rec.frame.tau) == (2.0, 0.0, 5.0)
    defaults = PlannerParams()
    assert (defaults.speed_tau, defaults.ff_tau, defaults.guide_radius) == (1.0, 0.3, 300.0)
    for key, bad in (("speed_tau", 0.0), ("ff_tau", -0.1), ("fold_min_deg", -91.0)):
        with pytest.raises(ScenarioError, match=rf"\[planner\] {key}"):
            scenario_from_dict({**base, "planner": {key: bad}})
