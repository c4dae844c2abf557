"""Virtual targets moved out of obstacles (the paper's Remark 1), in the compiled kernels.

``planner.kernel_geometry`` (soft_floor, push_out_of_domes, zone_nearest) and
``planner.kernel_fold`` (fold_arms, follow_fold, place_targets), held to closed forms and to
their own source run interpreted (``tests/interpreted.py``); ``planner.targets`` groups the
arms of the V.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from contract.planning import FormationSpec, PlannerParams
from planner import formation, kernel_fold, kernel_geometry, targets
from planner.steering import Arms
from terrain.heightfield import Heightfield
from terrain.zones import Cylinder, Dome, solid_table
from tests.interpreted import interpreted

ROOT = Path(__file__).resolve().parents[1]
CYL = solid_table((Cylinder((0.0, 0.0), 100.0, (0.0, 1000.0)),))
DOME = solid_table((Dome((0.0, 0.0, 0.0), 300.0),))
NONE = solid_table(())
STEPS = kernel_fold.FOLD_STEPS + 1  # the fold search's candidates
FLAT = Heightfield(np.array([-1e5, 1e5]), np.array([-1e5, 1e5]), np.zeros((2, 2))).record()


def rotation(psi: float, theta: float) -> np.ndarray:
    """R(psi, theta) of Eqs. 5-7 as planner.kernel._references builds it."""
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(theta), math.sin(theta)
    return np.array([[ct * cp, -sp, -st * cp], [ct * sp, cp, -st * sp], [st, 0.0, ct]])


def folded_slots(slot, arm_of, phi):
    """The slots (W, 3) with each arm at half-angle phi (A,) from the backward axis."""
    r = np.hypot(slot[:, 0], slot[:, 1])
    side = np.where(slot[:, 1] < 0.0, -1.0, 1.0)
    a = phi[arm_of]
    return np.stack([-r * np.cos(a), side * r * np.sin(a), slot[:, 2]], axis=1)


@pytest.fixture(scope="module")
def prm():
    """A mission record (the small scenario's) whose target placement the tests set."""
    from harness.setup import load_scenario
    from planner.mission import Mission
    from terrain.scenario_world import build_scenario_world

    s = load_scenario(ROOT / "scenarios" / "small.toml")
    return Mission.of(s, build_scenario_world(s)).record(10, 0)


def _placement(prm, clearance, margin, lo, hi):
    hard = prm.hard._replace(clearance=clearance)
    return prm._replace(target_margin=margin, hard=hard, space_lo=lo, space_hi=hi)


@njit
def _soft_floor_all(x, floor, width):
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = kernel_geometry.soft_floor(x[i], floor, width)
    return out


def test_soft_floor_is_c1_and_exact_outside_its_band():
    x = np.linspace(-50.0, 50.0, 100001)
    y = _soft_floor_all(x, 10.0, 20.0)
    assert np.all(y >= np.maximum(x, 10.0) - 1e-12)
    assert np.array_equal(y[x >= 30.0], x[x >= 30.0])
    assert np.all(y[x <= -10.0] == 10.0)
    slope = np.diff(y) / np.diff(x)
    assert np.abs(np.diff(slope)).max() < 1e-3  # no kink
    ref, _ = interpreted("tests.test_formation_targets", "_soft_floor_all", x[::97], 10.0, 20.0)
    assert np.array_equal(ref, y[::97])


def test_arms_group_the_herringbone_rays():
    slot = formation.slots(FormationSpec(), 4)
    assert sorted(map(tuple, targets.arms(slot))) == [(0, 2), (1, 3)]
    assert np.allclose(targets.arm_angles(slot, targets.arms(slot)), math.radians(60.0))
    lone = formation.slots(FormationSpec(), 1)
    assert [list(g) for g in targets.arms(lone)] == [[0]]


def _place(prm, arms, zones, p0, rot, fold, raw):
    n = raw.shape[0]
    pts, out, moved = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n)
    args = (prm, arms, zones, FLAT, p0, rot, fold, raw, pts, out, moved)
    kernel_fold.place_targets(*args)
    return out, moved, args


def test_folded_targets_keep_distance_side_and_height(prm):
    slot = formation.slots(FormationSpec(), 4)
    arms = Arms.of(slot, PlannerParams()).record()  # the arms grouped before the heights
    slot[:, 2] = [1.0, 2.0, 3.0, 4.0]
    arms = arms._replace(slot=slot)
    free = _placement(prm, 30.0, 50.0, np.full(3, -1e4), np.full(3, 1e4))
    p0, rot = np.array([0.0, 0.0, 500.0]), np.eye(3)
    fold = np.array([[0.2, 0.3], [0.0, 0.0]])
    raw = p0 + slot
    out, moved, args = _place(free, arms, NONE, p0, rot, fold, raw)
    body = out - p0
    assert np.allclose(body, folded_slots(slot, arms.arm_of, fold[0]), atol=1e-12)
    assert np.allclose(np.hypot(body[:, 0], body[:, 1]), np.hypot(slot[:, 0], slot[:, 1]))
    assert np.array_equal(np.sign(body[:, 1]), np.sign(slot[:, 1]))
    assert np.allclose(body[:, 2], slot[:, 2]) and moved.all()
    unfolded = np.array([arms.own, [0.0, 0.0]])
    same, moved, _ = _place(free, arms, NONE, p0, rot, unfolded, raw)
    assert np.array_equal(same, raw) and not moved.any()
    _, after = interpreted("planner.kernel_fold", "place_targets", *args)
    assert np.array_equal(after[9], out)


def _fold_sweep(arms, zones, rot, margin, xs):
    n_arm = arms.own.shape[0]
    phi = arms.own.copy()
    want, cand, gap = np.zeros(n_arm), np.zeros(STEPS), np.zeros(STEPS)
    angles, jumps = [], []
    for x in xs:
        lead = np.array([x, -150.0, 500.0])
        kernel_fold.fold_arms(arms, zones, lead, rot, margin, phi, want, cand, gap)
        jumps.append(np.abs(want - phi).max())
        phi = phi + np.clip(want - phi, -0.02, 0.02)  # a rate-limited follower
        angles.append(phi)
    return np.array(angles), np.array(jumps)


def test_fold_clears_the_cylinder_and_moves_continuously():
    # leader flying east past the cylinder, 150 m south of its axis: the left arm (north)
    # would cut into it while the leader passes
    slot = formation.slots(FormationSpec(spacing=150.0), 4)
    arms = Arms.of(slot, PlannerParams()).record()
    rot, own = rotation(0.0, 0.0), arms.own
    xs = np.linspace(-600.0, 900.0, 1501)  # 1 m steps
    angles, jumps = _fold_sweep(arms, CYL, rot, 20.0, xs)
    clear = [
        min(kernel_fold.cylinder_distance(CYL[0], *q) for q in
            np.array([x, -150.0, 500.0]) + folded_slots(slot, arms.arm_of, phi) @ rot.T)
        for x, phi in zip(xs, angles, strict=True)
    ]  # fmt: skip
    assert np.allclose(angles[0], own) and np.allclose(angles[-1], own)
    assert angles[:, 1].min() < own[1] - 0.5  # the left arm folded behind the leader
    assert np.allclose(angles[:, 0], own[0])  # the right arm never had to
    assert angles.min() >= arms.fold_min - 1e-12
    assert min(clear) > 0.0  # no wingman target inside the cylinder
    # up to the deepest fold (the cylinder beside the arm) the wanted angle moves in small
    # steps; after it, it may open at once, the whole sweep being clear
    deepest = int(np.argmin(angles[:, 1]))
    assert np.max(jumps[:deepest]) < 0.05
    # one call against its interpreted run, mid-fold
    phi = angles[deepest]
    lead = np.array([xs[deepest], -150.0, 500.0])
    args = (arms, CYL, lead, rot, 20.0, phi, np.zeros(2), np.zeros(STEPS), np.zeros(STEPS))
    kernel_fold.fold_arms(*args)
    scratch = (np.zeros(2), np.zeros(STEPS), np.zeros(STEPS))
    _, after = interpreted("planner.kernel_fold", "fold_arms", *args[:6], *scratch)
    assert np.array_equal(after[6], args[6])


def test_zone_distances_match_the_terrain_solids():
    solid, dome = Cylinder((100.0, -50.0), 80.0, (10.0, 300.0)), Dome((0.0, 0.0, 0.0), 50.0)
    zones = solid_table((dome, solid))
    pts = np.random.default_rng(0).uniform([-100, -250, -100], [300, 150, 450], (2000, 3))
    got = np.array([kernel_fold.cylinder_distance(zones[1], *q) for q in pts])
    assert np.allclose(got, solid.signed_distance(pts), atol=1e-9)
    out = np.zeros(6)
    for z, zone in ((dome, zones[0]), (solid, zones[1])):
        near, dist = z.nearest(pts)[0], z.nearest(pts)[1]
        for q, pn, d in zip(pts[:200], near[:200], dist[:200], strict=True):
            assert kernel_geometry.zone_nearest(zone, *q, out) == pytest.approx(d, abs=1e-9)
            assert np.allclose(out[3:], pn, atol=1e-9)


def test_may_cross_never_misses_a_segment_near_a_cylinder():
    # conservative: every segment whose dense samples come within the margin is flagged
    rng = np.random.default_rng(4)
    solid = Cylinder((0.0, 0.0), 100.0, (0.0, 300.0))
    zones = solid_table((solid,))
    a = np.array([-250.0, 30.0, 150.0])
    b = rng.uniform([-400, -400, -200], [400, 400, 600], (3000, 3))
    f = np.linspace(0.0, 1.0, 401)
    seg = a + f[None, :, None] * (b - a)[:, None, :]
    near = solid.signed_distance(seg.reshape(-1, 3)).reshape(seg.shape[:2]).min(axis=1)
    flagged = np.array([kernel_fold._may_cross(zones, a, *e, 20.0) for e in b])
    assert np.all(flagged[near < 20.0])
    assert flagged.mean() < 0.9 and (~flagged).any()  # and it does rule some out
    assert not any(kernel_fold._may_cross(NONE, a, *e, 20.0) for e in b[:50])


def test_place_targets_lifts_clamps_and_pushes_out_of_domes(prm):
    lead = np.array([0.0, -500.0, 200.0])
    slot = np.array([[0.0, 400.0, 0.0], [0.0, 0.0, -190.0], [5000.0, 0.0, 0.0]])
    arms = Arms.of(slot, PlannerParams()).record()
    unfolded = np.array([arms.own, np.zeros_like(arms.own)])
    box = _placement(prm, 30.0, 50.0, np.array([-1000.0, -1000.0, 0.0]), np.full(3, 1000.0))
    out, moved, _ = _place(box, arms, DOME, lead, np.eye(3), unfolded, lead + slot)
    assert np.linalg.norm(out[0]) >= 300.0 + 30.0  # out of the dome (soft floor: margin - w)
    assert out[1, 2] >= 30.0 + 30.0  # above terrain + clearance + (margin - soft width)
    assert out[2, 0] <= 1000.0
    assert moved.all()
    one = np.array([[0.0, -300.0, 0.0]])
    arms = Arms.of(one, PlannerParams()).record()
    free = _placement(prm, 30.0, 50.0, np.full(3, -1e4), np.full(3, 1e4))
    same, moved, _ = _place(free, arms, DOME, lead, np.eye(3), np.array([arms.own, [0.0]]),
                            lead + one)  # fmt: skip
    assert not moved.any() and np.allclose(same, lead + one)


def test_dome_push_is_continuous():
    xs = np.linspace(-600.0, 600.0, 2401)
    pts = np.stack([xs, np.zeros_like(xs), np.full_like(xs, 250.0)], axis=1)
    out = np.zeros_like(pts)
    kernel_geometry.push_out_of_domes(pts, out, DOME, 50.0)
    assert np.all(np.linalg.norm(out, axis=1) >= 300.0 + 30.0 - 1e-9)
    assert np.abs(np.diff(out, axis=0)).max() < 5.0  # 0.5 m apart in, a few metres out
    assert pytest.approx(out[0]) == pts[0]
    _, after = interpreted("planner.kernel_geometry", "push_out_of_domes", pts[::40],
                           np.zeros_like(pts[::40]), DOME, 50.0)  # fmt: skip
    assert np.array_equal(after[1], out[::40])


def test_follow_fold_bounds_the_tip_and_unfolds_exactly():
    prm = PlannerParams()
    arms = Arms.of(formation.slots(FormationSpec(), 4), prm)
    assert (arms.omega, arms.tip_speed, arms.tip_accel) == (0.5, 4.0, 0.5)
    assert arms.fold_min == math.radians(-30.0)
    assert np.allclose(arms.length, 400.0) and np.allclose(arms.own, math.radians(60.0))
    rec, dt = arms.record(), 0.1
    fold = np.array([arms.own, [0.0, 0.0]])
    # one step by hand: the critically damped pull 0.25 * -0.1 rad/s^2 exceeds the tip's
    # 0.5 m/s^2 at 400 m (1.25e-3 rad/s^2), so it is clipped there
    one = fold.copy()
    kernel_fold.follow_fold(one, arms.own - 0.1, rec, dt)
    assert np.allclose(one[1], -dt * prm.fold_accel / 400.0)
    assert np.allclose(one[0], arms.own - dt * dt * prm.fold_accel / 400.0)
    _, after = interpreted("planner.kernel_fold", "follow_fold", fold.copy(), arms.own - 0.1,
                           rec, dt)  # fmt: skip
    assert np.array_equal(after[0], one)
    folds = [fold]
    for want in [arms.own - np.array([0.0, 1.0])] * 3000 + [arms.own] * 6000:
        f = folds[-1].copy()
        kernel_fold.follow_fold(f, want, rec, dt)
        folds.append(f)
    rate = np.array([f[1] for f in folds])
    assert np.abs(rate * arms.length).max() <= prm.fold_speed + 1e-12
    assert np.abs(rate * arms.length).max() == pytest.approx(prm.fold_speed)  # it was reached
    assert np.abs(np.diff(rate, axis=0) / dt * arms.length).max() <= prm.fold_accel + 1e-9
    assert np.array_equal(rate[:, 0], np.zeros(len(folds)))  # the right arm was never asked
    assert min(f[0, 1] for f in folds) < arms.own[1] - 0.9  # the left one folded
    assert np.array_equal(folds[-1][0], arms.own) and np.array_equal(folds[-1][1], [0, 0])
