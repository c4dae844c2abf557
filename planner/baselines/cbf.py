"""The safety filter of the ``consensus_cbf`` baseline: control barrier functions for UAV pairs,
the terrain, the zones and the box, and each UAV's quadratic program (Wang, Ames and Egerstedt
2017, "Safety barrier certificates for collisions-free multirobot systems", IEEE Trans.
Robotics 33(3):661-674).

Every UAV is a double integrator p'' = u. Each safety condition is a distance d >= 0 (a pair
beyond the safe radius, the clearance floor over the terrain, a zone's surface, a wall of the
box) whose rate is d' = g . v and whose acceleration is d'' = g . u + kappa (g the gradient of d,
kappa what the motion adds: the pair's turning, the terrain's curvature). Its barrier is Wang et
al.'s braking-distance form,

    h = sqrt(2 a d) + d'           (h >= 0: braking at a stops the approach before d = 0),

which for a pair, braking together at 2a, is their h_ij = sqrt(4 a (|dp| - D_s)) + dp . dv / |dp|.
The filter keeps dh/dt + gamma h^3 >= 0, linear in u:

    -g . u <= sqrt(a / (2 d)) d' + kappa + gamma h^3   (= b).

Decentralised as in Wang et al.: UAV i takes half of each pair's condition, -n_ij . u_i <= b_ij / 2
(n_ij the unit vector from j to i), so the two halves sum to the pair's. Inside a margin (d < 0)
the barrier is continued as -sqrt(2 a |d|) + d', so h < 0 there and the same condition pushes the
UAV back out (h rises at gamma |h|^3, at most at RECOVERY a: a UAV that starts inside a margin,
on a wall of the box or beside another, leaves it without asking more than it has).

``SafetyQP``: one UAV's program min |u - u_nom|^2 over the acceleration and speed limits (a
16-sided polygon inscribed in the horizontal circle, an interval vertically) and its barrier
rows, solved by Clarabel, an interior-point solver: the constraints hold to its ~1e-8 accuracy
(an ADMM solver such as OSQP meets them only to its looser tolerance, which is the margin a
barrier would then need). Its matrices keep one sparsity from step to step; only their values
change (``clarabel.DefaultSolver.update``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

SIDES = 16  # sides of the polygons inscribed in the horizontal acceleration and speed circles:
# their inner radius is cos(pi / 16) = 98 % of the limit, every vertex on it
D_FLOOR = 1e-9  # m: a smaller |d| counts as this (the slope a / sqrt(2 a d) stays finite)
RHS_CAP = 1e3  # a row's right-hand side at most this many times the largest acceleration: a far
# obstacle's row, inactive anyway, keeps the program well scaled
SOLVED = (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved)
RECOVERY = 0.5  # -, share of its braking a barrier asks for at most to bring h back up to 0
ROW_SLACK = 1e-6  # m/s^2: a solution may break a row by at most this (Clarabel's ~1e-8, and room)


def braking_barrier(d, d_dot, a_brake: float):
    """h (m/s) and dh/dd (1/s) of the braking-distance barrier h = sgn(d) sqrt(2 a |d|) + d'.

    d (m) and d_dot (m/s) arrays of one shape; a_brake (m/s^2) the braking the barrier assumes.
    """
    d = np.asarray(d, float)
    root = np.sqrt(2.0 * a_brake * np.maximum(np.abs(d), D_FLOOR))
    h = np.where(d >= 0.0, root, -root) + d_dot
    return h, a_brake / root


def barrier_rhs(d, d_dot, kappa, a_brake: float, gamma: float) -> np.ndarray:
    """b of the row -g . u <= b that keeps dh/dt + gamma h^3 >= 0 (m/s^2), for distances d (m),
    rates d_dot (m/s) and the drift kappa (m/s^2) of d'' = g . u + kappa; where h < 0 the
    rise it asks for is at most RECOVERY a_brake."""
    h, slope = braking_barrier(d, d_dot, a_brake)
    return slope * d_dot + kappa + np.maximum(gamma * h**3, -RECOVERY * a_brake)


@dataclass(frozen=True)
class Rows:
    """Barrier rows c . u <= b of U UAVs: c (U, R, 3), b (U, R); R the same for every UAV."""

    c: np.ndarray
    b: np.ndarray


def pair_rows(p: np.ndarray, v: np.ndarray, d_safe: float, a_brake: float, gamma: float,
              engaged: np.ndarray | None = None) -> Rows:  # fmt: skip
    """Each UAV's half of every pair's barrier (Wang et al. 2017), U - 1 rows per UAV.

    p, v (U, 3); d_safe (m) the pair's safe distance; a_brake (m/s^2) each UAV's braking (the
    pair brakes at 2 a_brake); engaged (U, U) bool, the pairs held (default all; another
    pair's row is 0 . u <= 1). Coincident UAVs are parted along x (the lower index to -x).
    """
    n_uav = len(p)
    dp = p[:, None] - p[None]  # (U, U, 3): from j to i
    dist = np.linalg.norm(dp, axis=-1)
    apart = dist > 1e-9
    order = np.sign(np.arange(n_uav)[:, None] - np.arange(n_uav)[None])
    fallback = np.zeros_like(dp)
    fallback[..., 0] = order
    n = np.where(apart[..., None], dp / np.where(apart, dist, 1.0)[..., None], fallback)
    dv = v[:, None] - v[None]
    d_dot = np.einsum("ijk,ijk->ij", n, dv)
    kappa = (np.einsum("ijk,ijk->ij", dv, dv) - d_dot**2) / np.maximum(dist, 1e-9)
    b = 0.5 * barrier_rhs(dist - d_safe, d_dot, kappa, 2.0 * a_brake, gamma)
    if engaged is not None:
        n, b = np.where(engaged[..., None], n, 0.0), np.where(engaged, b, 1.0)
    off = ~np.eye(n_uav, dtype=bool)
    return Rows(-n[off].reshape(n_uav, n_uav - 1, 3), b[off].reshape(n_uav, n_uav - 1))


def sidestep(p: np.ndarray, u_nom: np.ndarray, d_safe: float, share: float) -> np.ndarray:
    """(U, 3) m/s^2, the right-hand rule that breaks the filter's deadlocks: where the nominals
    u_nom (U, 3) push UAV i and a UAV j within 2 d_safe (m) toward each other, ``share`` of i's
    half of that push turns to i's right of the line to j (horizontally); j turns to its own
    right, the other way, and the two pass. A formation braking or turning as one pushes no
    pair together, and is left alone.

    Projection onto a pair's half-space never moves a UAV across the line between the two, so
    UAVs sent straight at each other stop face to face for ever (Wang et al. 2017 note such
    deadlocks and perturb them); this perturbs them deterministically. It grows as the gap closes
    from 2 d_safe to d_safe; the filter's constraints hold whatever it adds.
    """
    dp = p[:, None] - p[None]
    dist = np.linalg.norm(dp, axis=-1)
    n = dp / np.maximum(dist, 1e-9)[..., None]
    side = np.stack([-n[..., 1], n[..., 0], np.zeros_like(dist)], axis=-1)  # z x n: i's right
    near = np.clip(2.0 - dist / d_safe, 0.0, 1.0)
    push = 0.5 * np.maximum(-np.einsum("ijk,ijk->ij", n, u_nom[:, None] - u_nom[None]), 0.0)
    w = share * near * push
    np.fill_diagonal(w, 0.0)
    return np.einsum("ij,ijk->ik", w, side)


def terrain_rows(world, p: np.ndarray, v: np.ndarray, floor: float, dt: float, a_brake: float,
                 gamma: float) -> Rows:  # fmt: skip
    """One row per UAV: the height above the surface minus ``floor`` (m), measured vertically as
    the clearance is scored. g = (-S_x, -S_y, 1); kappa = -v_xy' H v_xy, the surface's curvature
    along the velocity over one step (the second difference of the bilinear surface at
    +-v dt: exact inside a cell, the kinks between cells averaged over the step)."""
    xy, vxy = p[:, :2], v[:, :2] * dt
    s = world.surface
    grad = s.gradient(xy)
    g = np.concatenate([-grad, np.ones((len(p), 1))], axis=-1)
    d = world.height_above_surface(p) - floor
    curve = (s.height(xy + vxy) - 2.0 * s.height(xy) + s.height(xy - vxy)) / dt**2
    b = barrier_rhs(d, np.einsum("ij,ij->i", g, v), -curve, a_brake, gamma)
    return Rows(-g[:, None], b[:, None])


def zone_rows(world, p: np.ndarray, v: np.ndarray, margin: float, a_brake: float,
              gamma: float) -> Rows:  # fmt: skip
    """One row per zone and UAV: the signed distance to the zone's surface minus ``margin`` (m),
    g its outward normal (``terrain.zones``). kappa = 0: a zone is convex, so its distance is
    convex outside it and v' Hess v >= 0 only adds to d''; leaving it out is conservative."""
    n_zone = len(world.zones)
    c, b = np.zeros((len(p), n_zone, 3)), np.zeros((len(p), n_zone))
    for k, zone in enumerate(world.zones):
        _, dist, normal = zone.nearest(p)
        c[:, k] = -normal
        b[:, k] = barrier_rhs(dist - margin, np.einsum("ij,ij->i", normal, v), 0.0, a_brake, gamma)
    return Rows(c, b)


def box_rows(lo, hi, p: np.ndarray, v: np.ndarray, a_brake: float, gamma: float) -> Rows:
    """Six rows per UAV, one per wall of the box [lo, hi] (m, already shrunk by the margin)."""
    eye = np.eye(3)
    g = np.concatenate([eye, -eye])  # d = p - lo, then hi - p
    d = np.concatenate([p - np.asarray(lo), np.asarray(hi) - p], axis=-1)  # (U, 6)
    d_dot = np.concatenate([v, -v], axis=-1)
    b = barrier_rhs(d, d_dot, 0.0, a_brake, gamma)
    return Rows(np.broadcast_to(-g, (len(p), 6, 3)), b)


@dataclass(frozen=True)
class Envelope:
    """The acceleration and speed limits as polytopes: c_m . u <= a_m and c_m . v <= s_m.

    Rows: SIDES horizontal faces, then +z, -z. Every point of each lies within the limits.
    """

    c: np.ndarray  # (SIDES + 2, 3) unit face normals
    accel: np.ndarray  # (SIDES + 2,) m/s^2, the acceleration polytope's face distances
    speed: np.ndarray  # (SIDES + 2,) m/s, the speed polytope's face distances
    inner: float  # m/s^2, the largest acceleration available in every direction

    @classmethod
    def of(cls, limits, a_down: float) -> Envelope:
        """The polytopes of ``[limits]``, the downward acceleration at most a_down (m/s^2)."""
        ang = 2.0 * math.pi * (np.arange(SIDES) + 0.5) / SIDES
        c = np.zeros((SIDES + 2, 3))
        c[:SIDES, 0], c[:SIDES, 1] = np.cos(ang), np.sin(ang)
        c[SIDES, 2], c[SIDES + 1, 2] = 1.0, -1.0
        cos = math.cos(math.pi / SIDES)
        accel = np.r_[np.full(SIDES, limits.a_horizontal * cos), limits.a_vertical, a_down]
        speed = np.r_[np.full(SIDES, limits.v_horizontal * cos), limits.v_vertical,
                      limits.v_vertical]  # fmt: skip
        return cls(c, accel, speed, float(min(accel.min(), a_down)))

    def rows(self, v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """c (2 (SIDES + 2), 3), b: the acceleration faces, then the speed after one step
        (c . (v + u dt) <= s) for a UAV at velocity v (3,)."""
        return np.vstack([self.c, self.c]), np.r_[self.accel, (self.speed - self.c @ v) / dt]

    def clip(self, u: np.ndarray) -> np.ndarray:
        """Accelerations u (..., 3) brought within the limits: the horizontal part scaled into the
        circle of a_horizontal, the vertical clipped (a command the program could not meet)."""
        horiz = np.linalg.norm(u[..., :2], axis=-1, keepdims=True)
        scale = np.minimum(1.0, self.accel[0] / np.maximum(horiz, 1e-12))
        z = np.clip(u[..., 2:], -self.accel[SIDES + 1], self.accel[SIDES])
        return np.concatenate([u[..., :2] * scale, z], axis=-1)

    def govern(self, u: np.ndarray, v: np.ndarray, tau: float, ff: np.ndarray) -> np.ndarray:
        """Accelerations u (U, 3) whose speeds v (U, 3) near the limits exponentially (time
        constant tau, s) instead of meeting the hard speed rows: the horizontal push along v at
        most (inner speed - |v_xy|) / tau, the vertical within (+-v_vertical - v_z) / tau, but
        never below the feed-forward ff (U, 3) of a reference planned within the limits."""
        u = np.array(u, float)
        sh = np.linalg.norm(v[:, :2], axis=-1)
        unit = v[:, :2] / np.maximum(sh, 1e-9)[:, None]
        along = np.einsum("ij,ij->i", u[:, :2], unit)
        cap = np.maximum((self.speed[0] - sh) / tau, np.einsum("ij,ij->i", ff[:, :2], unit))
        u[:, :2] -= np.maximum(along - np.maximum(cap, 0.0), 0.0)[:, None] * unit
        top, bottom = self.speed[SIDES], self.speed[SIDES + 1]
        low = np.minimum((-bottom - v[:, 2]) / tau, ff[:, 2])
        u[:, 2] = np.clip(u[:, 2], low, np.maximum((top - v[:, 2]) / tau, ff[:, 2]))
        return u

    def brake(self, v: np.ndarray, dt: float) -> np.ndarray:
        """The hardest braking within the limits that does not reverse v (3,) in one step: the
        fallback when the program has no solution."""
        u = -np.asarray(v, float) / dt
        horiz = math.hypot(u[0], u[1])
        if horiz > self.accel[0]:
            u[:2] *= self.accel[0] / horiz
        u[2] = min(max(u[2], -self.accel[SIDES + 1]), self.accel[SIDES])
        return u


class SafetyQP:
    """One UAV's quadratic program min |u - u_nom|^2 s.t. c u <= b (n_rows rows), built once with
    a dense 3-column sparsity and updated in place each step; a_max (m/s^2) the largest
    acceleration limit (the scale of RHS_CAP)."""

    def __init__(self, n_rows: int, a_max: float):
        self.n_rows = n_rows
        self.cap = RHS_CAP * a_max  # m/s^2, the largest right-hand side kept
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False  # keep the rows as they are: their values are updated
        rows = np.tile(np.arange(n_rows), 3)
        self._indices, self._indptr = rows, np.arange(4) * n_rows
        a = sp.csc_matrix((np.ones(3 * n_rows), rows, self._indptr), shape=(n_rows, 3))
        p = sp.csc_matrix(2.0 * np.eye(3))
        cones = [clarabel.NonnegativeConeT(n_rows)]
        self._solver = clarabel.DefaultSolver(p, np.zeros(3), a, np.ones(n_rows), cones, settings)

    def solve(self, u_nom: np.ndarray, c: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """u (3,) m/s^2, or None when the program has no solution (infeasible, or not solved to
        within ROW_SLACK of every row)."""
        b = np.minimum(b, self.cap)
        self._solver.update(q=-2.0 * np.asarray(u_nom, float), A=np.ravel(c, order="F"), b=b)
        sol = self._solver.solve()
        if sol.status not in SOLVED:
            return None
        u = np.array(sol.x)
        if not np.all(np.isfinite(u)) or np.max(c @ u - b) > ROW_SLACK:
            return None
        return u
