"""The formation of PAPER.md section 2: slots, the virtual velocity rigid body, virtual targets.

Slot frame (the virtual velocity rigid body, Eqs. 5-7): x forward along the leader's velocity,
y left (horizontal: no roll), z up, built from the yaw psi and the inclination theta of the
leader's velocity. Virtual target of wingman i (Eq. 8): T*_i = p_lead + R(psi, theta) S_i.

Herringbone slots (Fig. 2): wingmen alternate between the arms, wingman 1 on the right arm,
wingman 2 on the left, 3 right, 4 left, ...; the j-th on an arm sits j * spacing from the leader
along that arm, the arms angle_deg apart and symmetric about the backward axis. So wingman 1 is
right-front, 2 left-front, 3 right-rear, 4 left-rear.

The frame at rest and its smoothness (choices of ours; the paper leaves them open): the frame
follows the direction b = v_lead + max(0, v0 - |v_lead|) t, with t the direction in which the
leader's reference is about to move (the guide path's tangent at it: toward T at the start,
the last heading at the end), so it is defined when the leader is at rest and holds its last
heading after the leader stops. The frame's angles then follow b with a bounded rate and a
bounded angular acceleration (``FrameState.follow``), so T*_i never jumps and its velocity and
acceleration stay within what a wingman can fly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import FormationSpec


def slots(spec: FormationSpec, n_wingmen: int) -> np.ndarray:
    """(W, 3) m, the slot of each wingman in the slot frame (x forward, y left, z up)."""
    if spec.shape == "custom":
        if spec.slots is None or len(spec.slots) != n_wingmen:
            raise ValueError(
                f"custom formation needs {n_wingmen} slots (got "
                f"{0 if spec.slots is None else len(spec.slots)})"
            )
        return np.array(spec.slots, dtype=float).reshape(n_wingmen, 3)
    half = math.radians(spec.angle_deg) / 2.0
    m = np.arange(1, n_wingmen + 1)
    along = np.ceil(m / 2.0) * spec.spacing
    side = np.where(m % 2 == 1, -1.0, 1.0)  # odd: right arm (-y), even: left arm (+y)
    return np.stack([-along * math.cos(half), side * along * math.sin(half), 0.0 * m], axis=-1)


def rotation(psi: float, theta: float) -> np.ndarray:
    """(3, 3) R(psi, theta): columns are the slot frame's x, y, z axes in world ENU (Eqs. 5-7).

    psi: yaw of the leader's velocity from east, counter-clockwise; theta: its inclination above
    the horizontal; no roll (y stays horizontal).
    """
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(theta), math.sin(theta)
    return np.array([[ct * cp, -sp, -st * cp], [ct * sp, cp, -st * sp], [st, 0.0, ct]])


def frame_direction(v_lead: np.ndarray, tangent: np.ndarray, v0: float) -> np.ndarray:
    """(3,) the direction the frame follows: v + max(0, v0 - |v|) t (never zero if |t| = 1)."""
    speed = float(np.linalg.norm(v_lead))
    return v_lead + max(0.0, v0 - speed) * tangent


def angles_of(direction: np.ndarray, theta_max: float) -> tuple[float, float]:
    """(psi, theta) rad of a direction (3,), theta clipped to +-theta_max."""
    psi = math.atan2(direction[1], direction[0])
    theta = math.atan2(direction[2], math.hypot(direction[0], direction[1]))
    return psi, max(-theta_max, min(theta_max, theta))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class FrameState:
    """The slot frame's angles (rad) and their rates (rad/s)."""

    psi: float
    theta: float
    psi_rate: float = 0.0
    theta_rate: float = 0.0

    def follow(
        self, psi_des: float, theta_des: float, *, dt: float, rate_max: float, accel_max: float
    ) -> FrameState:
        """One step toward (psi_des, theta_des): |rate| <= rate_max, |d rate/dt| <= accel_max.

        The commanded rate is the braking curve sqrt(2 a |d|) (so the frame stops on the
        desired angle without overshoot), capped by rate_max and by |d| / TAU near the end.
        """
        out = []
        for ang, rate, des, wrap in (
            (self.psi, self.psi_rate, psi_des, True),
            (self.theta, self.theta_rate, theta_des, False),
        ):
            d = _wrap(des - ang) if wrap else des - ang
            cmd = math.copysign(min(rate_max, 0.8 * math.sqrt(2.0 * accel_max * abs(d)),
                                    abs(d) / _TAU), d)
            rate = rate + max(-accel_max * dt, min(accel_max * dt, cmd - rate))
            rate = max(-rate_max, min(rate_max, rate))
            ang = ang + rate * dt
            out.append((_wrap(ang) if wrap else ang, rate))
        return FrameState(out[0][0], out[1][0], out[0][1], out[1][1])


_TAU = 20.0  # s, time constant of the frame's final approach to the desired angles


def frame_rate_max(slot: np.ndarray, v_h: float, v_v: float, cruise_fraction: float) -> float:
    """rad/s, the frame's rate bound: a slot's extra speed r * rate stays within half of the
    margin between the cruise speed and the limit (horizontal and vertical alike)."""
    r = float(np.max(np.linalg.norm(slot, axis=-1))) if len(slot) else 0.0
    margin = 0.5 * (1.0 - cruise_fraction) * min(v_h, v_v)
    return min(0.2, margin / max(r, 1.0))


def virtual_targets(p_lead: np.ndarray, frame: FrameState, slot: np.ndarray) -> np.ndarray:
    """Eq. 8: T*_i = p_lead + R(psi, theta) S_i. p_lead (3,), slot (W, 3). Returns (W, 3) m."""
    return p_lead + slot @ rotation(frame.psi, frame.theta).T


@dataclass(frozen=True)
class ZoneBounds:
    """Vertical cylinders that contain the zones, for a cheap first test (Z zones)."""

    center: np.ndarray  # (Z, 2) m
    radius: np.ndarray  # (Z,) m
    z: np.ndarray  # (Z, 2) m, bottom and top (a dome: its base and its top)
    dome: np.ndarray  # (Z,) bool, radar dome (else weather cylinder)

    @classmethod
    def of(cls, zones, surface_height) -> ZoneBounds:
        """From the scenario's zones; a dome stands on the terrain height at its centre."""
        if not zones:
            return cls(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), np.zeros(0, bool))
        center = np.array([z.center for z in zones], float)
        radius = np.array([z.radius for z in zones], float)
        base = np.asarray(surface_height(center), float)
        z = np.array([
            (b, b + zn.radius) if zn.kind == "radar" else zn.z for zn, b in zip(zones, base,
                                                                               strict=True)
        ], float)
        return cls(center, radius, z, np.array([zn.kind == "radar" for zn in zones]))

    def may_cross(self, a: np.ndarray, b: np.ndarray, margin: float) -> np.ndarray:
        """(W,) bool: segment a (3,) -> b[i] (W, 3) may pass within ``margin`` of a cylinder."""
        if not np.any(~self.dome):
            return np.zeros(len(b), bool)
        d = b[:, None, :2] - a[:2]  # (W, 1, 2)
        c = self.center[None] - a[:2]  # (1, Z, 2)
        f = np.clip(np.sum(c * d, -1) / np.maximum(np.sum(d * d, -1), 1e-12), 0.0, 1.0)
        horiz = np.linalg.norm(c - f[..., None] * d, axis=-1) < self.radius + margin
        zlo = np.minimum(a[2], b[:, 2])[:, None]
        zhi = np.maximum(a[2], b[:, 2])[:, None]
        vert = (zhi > self.z[:, 0] - margin) & (zlo < self.z[:, 1] + margin)
        return np.any(horiz & vert & ~self.dome, axis=1)

    def push_out_of_domes(self, pts: np.ndarray, margin: float) -> np.ndarray:
        """Targets pts (W, 3) pushed radially out of each dome to a gap of ``margin``.

        The dome is a half ball on the terrain at its centre (``terrain.zones.Dome``); above
        its base its outward normal is radial from the centre, so the push is continuous
        (``soft_floor`` on the gap). Used for targets only; the UAVs' safety is the repulsion's
        and the hard constraints'.
        """
        out = pts.copy()
        for z in np.flatnonzero(self.dome):
            c = np.array([*self.center[z], self.z[z, 0]])
            d = out - c
            dist = np.linalg.norm(d, axis=1)
            gap = dist - self.radius[z]
            lift = soft_floor(gap, margin, SOFT_WIDTH) - gap
            unit = d / np.maximum(dist, 1e-9)[:, None]
            unit[dist < 1e-9] = (0.0, 0.0, 1.0)
            out = out + lift[:, None] * unit
        return out


RETRACT_SAMPLES = 32  # samples along each leader-to-slot segment


def retraction(world, bounds: ZoneBounds, p_lead: np.ndarray, offset: np.ndarray,
               margin: float) -> np.ndarray:
    """(W,) in [0, 1]: how far along its slot offset each virtual target may stay.

    PAPER.md Remark 1: a virtual target can fall inside a zone. We pull it back along the
    segment from the leader to the slot (offset (W, 3) m = R S_i) to the first point where
    that segment comes within ``margin`` of a weather cylinder (or within the leader's own
    gap, if the leader is nearer than that): the formation folds toward the leader around the
    cylinder, and the target moves continuously (unlike the nearest point on a cylinder,
    which flips sides as the slot crosses its axis). Domes are handled by
    ``ZoneBounds.push_out_of_domes`` instead (over a dome, pulling toward the leader would
    fold the whole formation onto it).
    """
    lam = np.ones(len(offset))
    check = bounds.may_cross(p_lead, p_lead + offset, margin)
    if not check.any():
        return lam
    f = np.linspace(0.0, 1.0, RETRACT_SAMPLES + 1)
    pts = p_lead + f[None, :, None] * offset[check][:, None, :]  # (W', M+1, 3)
    g = np.asarray(world.zone_signed_distance(pts))[~bounds.dome].min(axis=0)  # (W', M+1)
    thr = np.minimum(margin, 0.9 * g[:, :1])
    below = g < thr
    first = np.where(below.any(axis=1), np.argmax(below, axis=1), -1)
    out = np.ones(len(first))
    hit = first > 0
    j = first[hit]
    g0, g1 = g[hit, j - 1], g[hit, j]
    frac = (g0 - thr[hit, 0]) / np.maximum(g0 - g1, 1e-12)
    out[hit] = f[j - 1] + np.clip(frac, 0.0, 1.0) * (f[j] - f[j - 1])
    out[first == 0] = 0.0
    lam[check] = out
    return lam


def arms(slot: np.ndarray) -> list[np.ndarray]:
    """Groups of wingmen whose slots lie on one ray from the leader (an arm of the V), each
    sorted from the leader outward. slot (W, 3). Returns a list of index arrays."""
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
    return [np.array(g) for g in groups if len(g) > 1]


def space_on_arms(reach: np.ndarray, groups: list[np.ndarray], gap: float) -> np.ndarray:
    """Retracted distances (W,) m along the slots, spaced at least ``gap`` apart on each arm.

    A wingman retracted to the same point as its outer neighbour would sit on it: each inner
    wingman is kept at least ``gap`` closer to the leader than the next one out (never below 0).
    """
    out = reach.copy()
    for g in groups:
        for a, b in zip(g[-2::-1], g[:0:-1], strict=True):  # inner a, outer b, from outside in
            out[a] = max(0.0, min(out[a], out[b] - gap))
    return out


def place_targets(
    p_lead: np.ndarray,
    offset: np.ndarray,
    lam: np.ndarray,
    *,
    bounds: ZoneBounds,
    surface_height,
    clearance: float,
    margin: float,
    lo: np.ndarray,
    hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The targets the wingmen are steered to, from T*_i = p_lead + offset_i (Eq. 8).

    offset (W, 3) m = R(psi, theta) S_i, lam (W,) the retraction out of the weather cylinders
    (``retraction``, smoothed by the caller). The target is then pushed out of the domes
    (``ZoneBounds.push_out_of_domes``), its height raised to terrain +
    clearance + margin where lower, and each coordinate brought into [lo, hi] (the box less
    its margin), both with ``soft_floor`` so the target and its velocity stay continuous.
    Returns the targets (W, 3) and whether each differs from T*_i (W,) bool.
    """
    raw = p_lead + offset
    out = bounds.push_out_of_domes(p_lead + lam[:, None] * offset, margin)
    ground = surface_height(out[:, :2]) + clearance + margin
    out[:, 2] = ground + soft_floor(out[:, 2] - ground, 0.0, SOFT_WIDTH)
    out = -soft_floor(-soft_floor(out, lo, SOFT_WIDTH), -hi, SOFT_WIDTH)
    moved = np.any(np.abs(out - raw) > 1e-9, axis=-1)
    return out, moved


SOFT_WIDTH = 20.0  # m, half-width of the rounded corner of soft_floor


def soft_floor(x, floor, width: float):
    """max(x, floor) with its corner rounded over floor +- width (C1: a quadratic blend).

    Equal to x for x >= floor + width and to floor for x <= floor - width.
    """
    x = np.asarray(x, float)
    d = x - floor
    blend = floor + (d + width) ** 2 / (4.0 * width)
    return np.where(d >= width, x, np.where(d <= -width, floor, blend))
