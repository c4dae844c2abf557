"""Where the wingmen are steered when their virtual targets fall in an obstacle (Remark 1).

Chen et al. 2014, Remark 1: a virtual target T*_i = p_lead + R S_i can fall inside a zone or under the
terrain; the paper lets repulsion fight attraction there. We move the target instead, always
continuously (so its finite-difference velocity and acceleration, the wingman's feed-forward,
stay bounded), and flag the wingman as under influence while its target is moved:

- weather cylinders (tall walls): the arm of the V that would cut into one is *folded back*
  toward the leader's wake, about the leader's vertical axis (``fold_arms``), like a goose
  closing a wing: the wingmen keep their distances to the leader along the arm and pass the
  cylinder in a narrower V; the fold angle follows with bounded rate and acceleration.
- radar domes: the target is pushed radially out of the dome (``ZoneSolids.push_out_of_domes``)
  which, over a dome, mostly lifts it (folding would not help against a dome the leader flies
  over).
- terrain: the target is lifted to terrain + clearance + margin.
- the box: each coordinate is brought inside the box less its margin.

The last three use ``soft_floor`` (a C1 max). Frame: world ENU, metres.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from terrain.zones import Cylinder, Dome


@dataclass(frozen=True)
class ZoneSolids:
    """The zones as the targets see them: the world's own solids (``terrain.zones``), by kind.

    Every distance is the solid's own (``Dome``, ``Cylinder``): the planner keeps no copy of
    the zones' geometry.
    """

    domes: tuple[Dome, ...]  # radar zones
    cylinders: tuple[Cylinder, ...]  # weather zones

    @classmethod
    def of(cls, solids) -> ZoneSolids:
        """From the world's zone solids (``World.zones``, in scenario order)."""
        return cls(
            tuple(z for z in solids if isinstance(z, Dome)),
            tuple(z for z in solids if isinstance(z, Cylinder)),
        )

    @functools.cached_property
    def _cylinder_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The cylinders' axes (C, 2) m, radii (C,) m and bottoms and tops (C, 2) m."""
        return (
            np.array([c.center for c in self.cylinders], float).reshape(-1, 2),
            np.array([c.radius for c in self.cylinders], float),
            np.array([c.z for c in self.cylinders], float).reshape(-1, 2),
        )

    def may_cross(self, a: np.ndarray, b: np.ndarray, margin: float) -> np.ndarray:
        """(W,) bool: segment a (3,) -> b[i] (W, 3) may pass within ``margin`` of a cylinder
        (a cheap conservative test: its horizontal projection within radius + margin of the
        axis, and its height range within the cylinder's widened by ``margin``)."""
        if not self.cylinders:
            return np.zeros(len(b), bool)
        center, radius, z = self._cylinder_arrays
        d = b[:, None, :2] - a[:2]  # (W, 1, 2)
        c = center[None] - a[:2]  # (1, C, 2)
        f = np.clip(np.sum(c * d, -1) / np.maximum(np.sum(d * d, -1), 1e-12), 0.0, 1.0)
        horiz = np.linalg.norm(c - f[..., None] * d, axis=-1) < radius + margin
        zlo = np.minimum(a[2], b[:, 2])[:, None]
        zhi = np.maximum(a[2], b[:, 2])[:, None]
        vert = (zhi > z[:, 0] - margin) & (zlo < z[:, 1] + margin)
        return np.any(horiz & vert, axis=1)

    def cylinder_distance(self, pts: np.ndarray) -> np.ndarray:
        """(C, ...) m, the signed distance of pts (..., 3) to each weather cylinder (negative
        inside): ``Cylinder.signed_distance``, the distance alone, cheap for the many points
        of the arm-folding search."""
        if not self.cylinders:
            return np.zeros((0, *np.shape(pts)[:-1]))
        return np.stack([c.signed_distance(pts) for c in self.cylinders])

    def push_out_of_domes(self, pts: np.ndarray, margin: float) -> np.ndarray:
        """Targets pts (W, 3) pushed radially out of each dome to a gap of ``margin``.

        The gap and the direction are ``Dome.radial``'s: the distance to the dome's sphere
        and the direction from its centre, which above the base are the dome's own signed
        distance and outward normal, so the push (``soft_floor`` on the gap) is continuous.
        Used for targets only; the UAVs' safety is the repulsion's and the hard constraints'.
        """
        if not self.domes:
            return pts
        radial = [d.radial(pts) for d in self.domes]
        gap = np.stack([g for g, _ in radial], axis=1)  # (W, D)
        if np.all(gap >= margin + SOFT_WIDTH):
            return pts
        unit = np.stack([u for _, u in radial], axis=1)  # (W, D, 3)
        lift = soft_floor(gap, margin, SOFT_WIDTH) - gap  # (W, D), 0 where clear
        return pts + np.sum(lift[..., None] * unit, axis=1)

    def push_out_of_cylinders(self, pts: np.ndarray, margin: float) -> np.ndarray:
        """Targets pts (W, 3) pushed horizontally away from each weather cylinder's axis to a
        wall gap of ``margin`` (``soft_floor`` on the gap rho - radius, so it is continuous),
        where they lie within the cylinder's height range. A target on the axis itself would
        be pushed east (the direction is undefined there); a slot on an arm from a leader
        outside the cylinder reaches the axis only if the arm is longer than the leader's
        distance to it."""
        if not self.cylinders:
            return pts
        out = pts.copy()
        center, radius, z = self._cylinder_arrays
        for c in range(len(radius)):
            d = out[:, :2] - center[c]
            rho = np.linalg.norm(d, axis=1)
            gap = rho - radius[c]
            span = (out[:, 2] >= z[c, 0]) & (out[:, 2] <= z[c, 1])
            act = span & (gap < margin + SOFT_WIDTH)
            if not act.any():
                continue
            unit = np.where(rho[:, None] > 1e-9, d / np.maximum(rho, 1e-9)[:, None], [1.0, 0.0])
            lift = soft_floor(gap, margin, SOFT_WIDTH) - gap
            out[:, :2] += np.where(act, lift, 0.0)[:, None] * unit
        return out


# The fold search (``fold_arms``) is a numerical method, not a tuning: it tests FOLD_STEPS + 1
# candidate angles from the farthest fold to the arm's own (5 deg apart for the default
# herringbone's 90 deg range) and interpolates the clearance between them, so the answer moves
# continuously however coarse the candidates; each candidate arm is sampled at FOLD_SAMPLES
# points (17 m apart on a 400 m arm), well under the 100 m of the default target margin, so a
# sampled arm cannot pass a cylinder unseen. 19 x 24 points a step keep the search cheap.
FOLD_STEPS = 18  # candidate fold angles between the arm's own and the farthest fold
FOLD_SAMPLES = 24  # samples along each candidate arm
# An arm starts at the leader, so near a cylinder it can never keep more than the leader's own
# gap: it is clear at LEADER_GAP_SHARE of that gap when this is less than the margin (below 1,
# so that the arm's points next to the leader, whose gaps are about the leader's, stay clear).
LEADER_GAP_SHARE = 0.9


def arms(slot: np.ndarray) -> list[np.ndarray]:
    """Groups of wingmen whose slots lie on one ray from the leader (an arm of the V), each
    sorted from the leader outward (a lone slot is an arm of one). slot (W, 3)."""
    norm = np.maximum(np.linalg.norm(slot, axis=1), 1e-9)
    unit = slot / norm[:, None]
    groups: list[list[int]] = []
    for i in np.argsort(norm, kind="stable"):
        for g in groups:
            if np.linalg.norm(unit[g[0]] - unit[i]) < 1e-6:
                g.append(int(i))
                break
        else:
            groups.append([int(i)])
    return [np.array(g) for g in groups]


def arm_angles(slot: np.ndarray, groups: list[np.ndarray]) -> np.ndarray:
    """(A,) rad, each arm's horizontal angle from the backward axis (0 straight behind)."""
    out = slot[[g[-1] for g in groups]]
    return np.arctan2(np.abs(out[:, 1]), -out[:, 0])


def folded_slots(slot: np.ndarray, groups: list[np.ndarray], angle: np.ndarray) -> np.ndarray:
    """The slots (W, 3) with arm a turned to the half-angle angle[a] (rad) from the backward
    axis (negative: past it, on the other side), keeping each slot's horizontal distance to
    the leader and its height."""
    out = slot.copy()
    if np.array_equal(angle, arm_angles(slot, groups)):
        return out
    for g, phi in zip(groups, angle, strict=True):
        r = np.hypot(slot[g, 0], slot[g, 1])
        side = np.where(slot[g, 1] < 0.0, -1.0, 1.0)
        out[g, 0] = -r * math.cos(phi)
        out[g, 1] = side * r * math.sin(phi)
    return out


def fold_arms(
    zones: ZoneSolids,
    p_lead: np.ndarray,
    rot: np.ndarray,
    slot: np.ndarray,
    groups: list[np.ndarray],
    margin: float,
    current: np.ndarray,
    *,
    fold_min: float,
) -> np.ndarray:
    """(A,) rad, the half-angle each arm should fold to, from its ``current`` one.

    An arm (the segment from the leader to its outermost slot, rot (3, 3) = R(psi, theta)) is
    clear at a half-angle when it keeps ``margin`` (or LEADER_GAP_SHARE of the leader's own gap,
    if smaller) from every weather cylinder. A clear arm opens up to the top of its clear
    interval (at most its own angle); a blocked one folds to the nearest clear angle below (at
    least ``fold_min`` rad, ``[planner] fold_min_deg``), or above if there is none below. The
    arm never jumps over a blocked interval while it is clear, so it does not sweep its
    wingmen through a cylinder. Crossings are interpolated on the gap between candidate
    angles, so the answer moves continuously with the leader.
    """
    own = arm_angles(slot, groups)
    ends = p_lead + slot[[g[-1] for g in groups]] @ rot.T
    if np.array_equal(current, own) and not zones.may_cross(p_lead, ends, margin).any():
        return own
    n_arm = len(groups)
    frac = np.linspace(0.0, 1.0, FOLD_STEPS + 1)
    low = np.minimum(fold_min, own)  # (A,), rad
    cand = low[:, None] + frac[None, :] * (own - low)[:, None]  # ascending, (A, J+1)
    out_slot = slot[[g[-1] for g in groups]]
    r = np.hypot(out_slot[:, 0], out_slot[:, 1])[:, None]
    side = np.where(out_slot[:, 1] < 0.0, -1.0, 1.0)[:, None]
    arm = np.stack(
        [-r * np.cos(cand), side * r * np.sin(cand), np.broadcast_to(out_slot[:, 2:3], cand.shape)],
        axis=-1,
    )  # (A, J+1, 3)
    f = np.linspace(0.0, 1.0, FOLD_SAMPLES + 1)[1:]
    pts = p_lead + f[None, None, :, None] * (arm @ rot.T)[:, :, None, :]  # (A, J+1, M, 3)
    dist = zones.cylinder_distance(np.vstack([pts.reshape(-1, 3), p_lead]))
    thr = min(margin, LEADER_GAP_SHARE * dist[:, -1].min())
    gap = dist[:, :-1].min(axis=0).reshape(n_arm, FOLD_STEPS + 1, FOLD_SAMPLES).min(axis=2)
    return np.array([_fold_one_arm(cand[a], gap[a] - thr, float(current[a])) for a in range(n_arm)])


def _fold_one_arm(cand: np.ndarray, margin: np.ndarray, now: float) -> float:
    """The fold of one arm: candidates ascending (J+1,), their clearance margin (>= 0 clear)."""
    now = min(max(now, cand[0]), cand[-1])
    m_now = float(np.interp(now, cand, margin))
    j = int(np.clip(np.searchsorted(cand, now, side="right"), 1, len(cand) - 1))
    if m_now >= 0.0:  # clear: open up to the top of the clear interval
        above = np.flatnonzero(margin[j:] < 0.0)
        if not above.size:
            return float(cand[-1])
        k = j + int(above[0])  # first blocked candidate above; its predecessor (or now) clear
        lo_a, lo_m = (cand[k - 1], margin[k - 1]) if k - 1 >= j else (now, m_now)
        return _zero_crossing(lo_a, lo_m, cand[k], margin[k])
    below = np.flatnonzero(margin[:j] >= 0.0)
    if below.size:  # blocked: fold to the nearest clear angle below
        k = int(below[-1])
        hi_a, hi_m = (cand[k + 1], margin[k + 1]) if k + 1 < j else (now, m_now)
        return _zero_crossing(cand[k], margin[k], hi_a, hi_m)
    above = np.flatnonzero(margin[j:] >= 0.0)
    if above.size:  # nothing clear below: the nearest clear angle above
        k = j + int(above[0])
        lo_a, lo_m = (cand[k - 1], margin[k - 1]) if k - 1 >= j else (now, m_now)
        return _zero_crossing(lo_a, lo_m, cand[k], margin[k])
    return float(cand[0])


def _zero_crossing(a0: float, m0: float, a1: float, m1: float) -> float:
    """The angle between a0 and a1 where the margin, linear between m0 and m1, is 0."""
    if m0 == m1:
        return a0 if m0 >= 0.0 else a1
    w = min(max(m0 / (m0 - m1), 0.0), 1.0)
    return float(a0 + w * (a1 - a0))


def place_targets(
    p_lead: np.ndarray,
    offset: np.ndarray,
    raw: np.ndarray,
    *,
    zones: ZoneSolids,
    surface_height,
    clearance: float,
    margin: float,
    lo: np.ndarray,
    hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The targets the wingmen are steered to, from T*_i = p_lead + offset_i (Eq. 8).

    offset (W, 3) m = R(psi, theta) S_i with the arms folded out of the weather cylinders
    (``fold_arms``, smoothed by the caller), raw (W, 3) the unfolded T*_i. The target is then
    pushed out of the domes
    (``ZoneSolids.push_out_of_domes``), its height raised to terrain +
    clearance + margin where lower, and each coordinate brought into [lo, hi] (the box less
    its margin), both with ``soft_floor`` so the target and its velocity stay continuous.
    Returns the targets (W, 3) and whether each differs from T*_i by more than MOVED_TOL (W,).
    """
    out = zones.push_out_of_domes(p_lead + offset, margin)
    ground = surface_height(out[:, :2]) + clearance + margin
    if np.any(out[:, 2] - ground < SOFT_WIDTH):
        out[:, 2] = ground + soft_floor(out[:, 2] - ground, 0.0, SOFT_WIDTH)
    if np.any(out - lo < SOFT_WIDTH) or np.any(hi - out < SOFT_WIDTH):
        out = -soft_floor(-soft_floor(out, lo, SOFT_WIDTH), -hi, SOFT_WIDTH)
    moved = np.linalg.norm(out - raw, axis=-1) > MOVED_TOL
    return out, moved


def band_targets(
    raw: np.ndarray,
    *,
    zones: ZoneSolids,
    surface_height,
    clearance: float,
    band: float,
    lo: np.ndarray,
    hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The targets of ``target_relocation`` (without ``[planner] fold_arms``): T*_i (W, 3) of
    Eq. 8 moved only where the slot itself lies within ``band`` m (d_safe) of an obstacle.

    Out of the domes radially, away from the weather cylinders' axes, above the terrain
    (all with ``soft_floor`` to a gap of band - SOFT_WIDTH, so a slot farther than ``band`` is
    not moved at all and a moved target returns to its slot as the slot clears), and into the
    box less ``[planner] box_margin`` (lo, hi), with ``soft_ceiling`` of half-width
    BOX_SOFT_WIDTH: a slot more than box_margin + BOX_SOFT_WIDTH inside the box is not
    moved, one at the wall by about 1.5 m). The steps the harness excuses
    (a slot within d_safe of an obstacle, or outside the box) are then the only steps where a
    wingman is steered elsewhere than to its rigid slot. Returns (targets (W, 3), moved (W,)).
    """
    margin = max(band - SOFT_WIDTH, 0.0)
    out = zones.push_out_of_cylinders(zones.push_out_of_domes(raw, margin), margin)
    ground = surface_height(out[:, :2]) + clearance + margin
    if np.any(out[:, 2] - ground < SOFT_WIDTH):
        out[:, 2] = ground + soft_floor(out[:, 2] - ground, 0.0, SOFT_WIDTH)
    if np.any(out - lo < BOX_SOFT_WIDTH) or np.any(hi - out < BOX_SOFT_WIDTH):
        out = -soft_ceiling(-soft_ceiling(out, hi, BOX_SOFT_WIDTH), -lo, BOX_SOFT_WIDTH)
    return out, np.linalg.norm(out - raw, axis=-1) > MOVED_TOL


def soft_ceiling(x, ceiling, width: float):
    """min(x, ceiling) with its corner rounded over ceiling +- width, C2: x below
    ceiling - width, ceiling above ceiling + width, and between them x0 + 2 w g(t) with
    x0 = ceiling - w, t = (x - x0) / (2 w), g(t) = t - t^3 + t^4 / 2, whose slope falls from 1
    to 0 along a smoothstep. A target following a slot at speed v through it decelerates by at
    most 0.75 v^2 / w, that deceleration itself ramping in and out (its jerk at most
    1.5 v^3 / w^2), so a jerk-bounded wingman can follow it without overshooting."""
    x = np.asarray(x, float)
    x0 = ceiling - width
    t = np.clip((x - x0) / (2.0 * width), 0.0, 1.0)
    blend = x0 + 2.0 * width * (t - t**3 + 0.5 * t**4)
    return np.where(x <= x0, x, blend)


# m, half-width of the box's rounded clamp in band_targets (soft_ceiling): a target sliding
# into it at the cruise speed of 5 m/s decelerates by at most 0.75 v^2 / w = 3.1 m/s^2 with a
# jerk of at most 1.5 v^3 / w^2 = 5.2 m/s^3 (a plain clip would stop it in one step and the
# wingman would overshoot into the box's wall), while a slot inside the box is moved by about
# 1.5 m at most (the harness excuses only slots outside the box)
BOX_SOFT_WIDTH = 6.0


# m: a target moved by less is not counted as moved: float noise of the placement, and a tenth
# of the 0.1 m of the default settle_tol, so an unmoved wingman's score is unaffected
MOVED_TOL = 0.01
# m, half-width of the rounded corner of soft_floor: a numerical smoothing, not a tuning (the
# distance the targets keep is target_margin). Its curvature 1/(2 SOFT_WIDTH) gives a target
# sliding through the corner at the cruise speed of 5 m/s an acceleration of v^2/(2 w) = 0.6
# m/s^2, small against the limits, so the wingman's feed-forward stays smooth.
SOFT_WIDTH = 20.0


def soft_floor(x, floor, width: float):
    """max(x, floor) with its corner rounded over floor +- width (C1: a quadratic blend).

    Equal to x for x >= floor + width and to floor for x <= floor - width.
    """
    x = np.asarray(x, float)
    d = x - floor
    blend = floor + (d + width) ** 2 / (4.0 * width)
    return np.where(d >= width, x, np.where(d <= -width, floor, blend))
