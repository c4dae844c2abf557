"""Virtual targets moved out of obstacles (planner.targets, the paper's Remark 1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from contract.planning import FormationSpec, PlannerParams
from planner import formation, targets
from terrain.zones import Cylinder, Dome


def test_soft_floor_is_c1_and_exact_outside_its_band():
    x = np.linspace(-50.0, 50.0, 100001)
    y = targets.soft_floor(x, 10.0, 20.0)
    assert np.all(y >= np.maximum(x, 10.0) - 1e-12)
    assert np.array_equal(y[x >= 30.0], x[x >= 30.0])
    assert np.all(y[x <= -10.0] == 10.0)
    slope = np.diff(y) / np.diff(x)
    assert np.abs(np.diff(slope)).max() < 1e-3  # no kink


class _Cylinder:
    """A world with one weather cylinder, radius 100 m around (0, 0), z 0..1000 m."""

    def zone_signed_distance(self, pts):
        pts = np.asarray(pts, float)
        return (np.linalg.norm(pts[..., :2], axis=-1) - 100.0)[None]


CYL = targets.ZoneSolids.of((Cylinder((0.0, 0.0), 100.0, (0.0, 1000.0)),))
DOME = targets.ZoneSolids.of((Dome((0.0, 0.0, 0.0), 300.0),))


def test_arms_group_the_herringbone_rays():
    slot = formation.slots(FormationSpec(), 4)
    assert sorted(map(tuple, targets.arms(slot))) == [(0, 2), (1, 3)]
    assert np.allclose(targets.arm_angles(slot, targets.arms(slot)), math.radians(60.0))
    lone = formation.slots(FormationSpec(), 1)
    assert [list(g) for g in targets.arms(lone)] == [[0]]


def test_folded_slots_keep_distance_side_and_height():
    slot = formation.slots(FormationSpec(), 4)
    groups = targets.arms(slot)
    slot[:, 2] = [1.0, 2.0, 3.0, 4.0]
    out = targets.folded_slots(slot, groups, np.array([0.2, 0.3]))
    assert np.allclose(np.hypot(out[:, 0], out[:, 1]), np.hypot(slot[:, 0], slot[:, 1]))
    assert np.array_equal(np.sign(out[:, 1]), np.sign(slot[:, 1]))
    assert np.array_equal(out[:, 2], slot[:, 2])
    unchanged = targets.folded_slots(slot, groups, targets.arm_angles(slot, groups))
    assert np.allclose(unchanged, slot)


def test_fold_clears_the_cylinder_and_moves_continuously():
    # leader flying east past the cylinder, 150 m south of its axis: the left arm (north)
    # would cut into it while the leader passes
    slot = formation.slots(FormationSpec(spacing=150.0), 4)
    groups = targets.arms(slot)
    rot = formation.rotation(0.0, 0.0)
    own = targets.arm_angles(slot, groups)
    fold_min = math.radians(PlannerParams().fold_min_deg)
    phi, angles, clear, jumps = own.copy(), [], [], []
    for x in np.linspace(-600.0, 900.0, 1501):  # 1 m steps
        lead = np.array([x, -150.0, 500.0])
        want = targets.fold_arms(CYL, lead, rot, slot, groups, 20.0, phi, fold_min=fold_min)
        jumps.append(np.abs(want - phi).max())
        phi = phi + np.clip(want - phi, -0.02, 0.02)  # the planner's rate-limited follower
        angles.append(phi)
        wing = lead + targets.folded_slots(slot, groups, phi) @ rot.T
        clear.append(_Cylinder().zone_signed_distance(wing)[0].min())
    angles = np.array(angles)
    assert np.allclose(angles[0], own) and np.allclose(angles[-1], own)
    assert angles[:, 1].min() < own[1] - 0.5  # the left arm folded behind the leader
    assert np.allclose(angles[:, 0], own[0])  # the right arm never had to
    assert angles.min() >= fold_min - 1e-12
    assert min(clear) > 0.0  # no wingman target inside the cylinder
    # up to the deepest fold (the cylinder beside the arm) the wanted angle moves in small
    # steps; after it, it may open at once, the whole sweep being clear
    deepest = int(np.argmin(angles[:, 1]))
    assert np.max(np.array(jumps)[:deepest]) < 0.05


def test_cylinder_distance_matches_the_terrain_solid():
    solid = Cylinder((100.0, -50.0), 80.0, (10.0, 300.0))
    zones = targets.ZoneSolids.of((Dome((0.0, 0.0, 0.0), 50.0), solid))
    assert zones.cylinders == (solid,) and len(zones.domes) == 1
    pts = np.random.default_rng(0).uniform([-100, -250, -100], [300, 150, 450], (2000, 3))
    # the planner keeps no copy of the geometry: it is the solid's own distance, exactly
    assert np.array_equal(zones.cylinder_distance(pts)[0], solid.signed_distance(pts))
    assert np.allclose(zones.cylinder_distance(pts)[0], solid.nearest(pts)[1], atol=1e-9)
    assert zones.cylinder_distance(pts).shape == (1, 2000)
    assert targets.ZoneSolids.of(()).cylinder_distance(pts).shape == (0, 2000)


def test_may_cross_never_misses_a_segment_near_a_cylinder():
    # conservative: every segment whose dense samples come within the margin is flagged
    rng = np.random.default_rng(4)
    zones = targets.ZoneSolids.of((Cylinder((0.0, 0.0), 100.0, (0.0, 300.0)),))
    a = np.array([-250.0, 30.0, 150.0])
    b = rng.uniform([-400, -400, -200], [400, 400, 600], (3000, 3))
    f = np.linspace(0.0, 1.0, 401)
    near = zones.cylinder_distance(a + f[None, :, None] * (b - a)[:, None, :])[0].min(axis=1)
    flagged = zones.may_cross(a, b, 20.0)
    assert np.all(flagged[near < 20.0])
    assert flagged.mean() < 0.9 and (~flagged).any()  # and it does rule some out
    assert not targets.ZoneSolids.of(()).may_cross(a, b, 20.0).any()


def test_place_targets_lifts_clamps_and_pushes_out_of_domes():
    dome = DOME
    lead = np.array([0.0, -500.0, 200.0])
    offset = np.array([[0.0, 400.0, 0.0], [0.0, 0.0, -190.0], [5000.0, 0.0, 0.0]])
    out, moved = targets.place_targets(
        lead,
        offset,
        lead + offset,
        zones=dome,
        surface_height=lambda xy: np.zeros(xy.shape[:-1]),
        clearance=30.0,
        margin=50.0,
        lo=np.array([-1000.0, -1000.0, 0.0]),
        hi=np.array([1000.0, 1000.0, 1000.0]),
    )
    assert np.linalg.norm(out[0]) >= 300.0 + 30.0  # out of the dome (soft floor: margin - w)
    assert out[1, 2] >= 30.0 + 30.0  # above terrain + clearance + (margin - soft width)
    assert out[2, 0] <= 1000.0
    assert moved.all()
    same, moved = targets.place_targets(
        lead,
        np.array([[0.0, -300.0, 0.0]]),
        lead + np.array([[0.0, -300.0, 0.0]]),
        zones=dome,
        surface_height=lambda xy: np.zeros(xy.shape[:-1]),
        clearance=30.0,
        margin=50.0,
        lo=np.full(3, -1e4),
        hi=np.full(3, 1e4),
    )
    assert not moved.any() and np.allclose(same, lead + [0.0, -300.0, 0.0])


def test_dome_push_is_continuous():
    dome = DOME
    xs = np.linspace(-600.0, 600.0, 2401)
    pts = np.stack([xs, np.zeros_like(xs), np.full_like(xs, 250.0)], axis=1)
    out = dome.push_out_of_domes(pts, 50.0)
    assert np.all(np.linalg.norm(out, axis=1) >= 300.0 + 30.0 - 1e-9)
    assert np.abs(np.diff(out, axis=0)).max() < 5.0  # 0.5 m apart in, a few metres out
    assert pytest.approx(out[0]) == pts[0]


def test_follow_fold_bounds_the_tip_and_unfolds_exactly():
    from planner.steering import ArmFold, Arms, follow_fold

    prm = PlannerParams()
    arms = Arms.of(formation.slots(FormationSpec(), 4), prm)
    assert (arms.omega, arms.tip_speed, arms.tip_accel) == (0.5, 4.0, 0.5)
    assert arms.fold_min == math.radians(-30.0)
    assert np.allclose(arms.length, 400.0) and np.allclose(arms.own, math.radians(60.0))
    fold, dt = ArmFold.unfolded(arms), 0.1
    # one step by hand: the critically damped pull 0.25 * -0.1 rad/s^2 exceeds the tip's
    # 0.5 m/s^2 at 400 m (1.25e-3 rad/s^2), so it is clipped there
    one = follow_fold(fold, arms.own - 0.1, arms, dt)
    assert np.allclose(one.rate, -dt * prm.fold_accel / 400.0)
    assert np.allclose(one.angle, arms.own - dt * dt * prm.fold_accel / 400.0)
    folds = [fold]
    for _ in range(3000):
        folds.append(follow_fold(folds[-1], arms.own - np.array([0.0, 1.0]), arms, dt))
    for _ in range(6000):
        folds.append(follow_fold(folds[-1], arms.own, arms, dt))
    rate = np.array([f.rate for f in folds])
    assert np.abs(rate * arms.length).max() <= prm.fold_speed + 1e-12
    assert np.abs(rate * arms.length).max() == pytest.approx(prm.fold_speed)  # it was reached
    assert np.abs(np.diff(rate, axis=0) / dt * arms.length).max() <= prm.fold_accel + 1e-9
    assert np.array_equal(rate[:, 0], np.zeros(len(folds)))  # the right arm was never asked
    assert min(f.angle[1] for f in folds) < arms.own[1] - 0.9  # the left one folded
    assert np.array_equal(folds[-1].angle, arms.own) and np.array_equal(folds[-1].rate, [0, 0])


def test_wingman_targets_in_free_space_are_eq8():
    from planner.steering import ArmFold, Arms, TargetSpace, wingman_targets

    arms = Arms.of(formation.slots(FormationSpec(), 4), PlannerParams())
    space = TargetSpace(
        zones=targets.ZoneSolids.of(()),
        surface_height=lambda xy: np.zeros(np.shape(xy)[:-1]),
        clearance=30.0,
        margin=100.0,
        lo=np.full(3, -1e4),
        hi=np.full(3, 1e4),
    )
    lead, frame = np.array([100.0, 200.0, 500.0]), formation.FrameState(0.7, 0.1)
    out = wingman_targets(lead, frame, ArmFold.unfolded(arms), arms, space, 0.1)
    assert np.array_equal(out.raw, formation.virtual_targets(lead, frame, arms.slot))
    assert np.allclose(out.target, out.raw, atol=1e-9) and not out.moved.any()
    assert np.array_equal(out.fold.angle, arms.own) and np.array_equal(out.fold.rate, [0, 0])
    # over a cylinder beside the left arm, the arm starts folding and its targets follow it
    cyl = targets.ZoneSolids.of((Cylinder((-100.0, 380.0), 100.0, (0.0, 1000.0)),))
    space = TargetSpace(cyl, space.surface_height, 30.0, 20.0, space.lo, space.hi)
    lead, frame = np.zeros(3) + [0.0, 0.0, 500.0], formation.FrameState(0.0, 0.0)
    out = wingman_targets(lead, frame, ArmFold.unfolded(arms), arms, space, 0.1)
    assert out.fold.rate[1] < 0.0 and out.fold.angle[1] < arms.own[1]
    assert abs(out.fold.rate[0]) < 1e-12
    for _ in range(300):
        out = wingman_targets(lead, frame, out.fold, arms, space, 0.1)
    folded = lead + targets.folded_slots(arms.slot, arms.groups, out.fold.angle)
    assert np.allclose(out.target, folded, atol=1e-9)
    assert out.fold.angle[1] < arms.own[1] - 0.02  # a few degrees: the tip 5 m from the wall
    assert out.moved[[1, 3]].all() and not out.moved[[0, 2]].any()  # the left arm's
    assert cyl.cylinder_distance(out.target).min() >= 20.0  # the margin (the arm is clear)
