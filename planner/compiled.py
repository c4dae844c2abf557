"""The planner's loop compiled (numba): ``planner.core.run`` many steps per call.

``supports(mission)`` says whether the compiled loop covers a mission's configuration;
``run(scenario, world, mission, progress)`` plans it and returns the same ``Trace`` as the numpy
loop of ``planner.core`` (its reference), to within the rounding of a different order of
floating-point sums (BLAS products against scalar loops, an ulp a step; the test holds the two
to 1e-6 m over whole missions).

Covered: ``method = "uavform"`` with ``frozen_gain`` on, ``frame_smoothing`` off and, where
``target_relocation`` is on, ``[planner] fold_arms = false`` (the band targets); each of
guide_path, formation_wait, target_relocation, feed_forward, speed_governor, jerk_bound and
repulsion_cap on or off. Anything else (``method = "paper"``, which has frozen_gain off and so
the gain schedule; frame_smoothing; fold_arms) runs the numpy loop, silently.

The kernel (``planner.kernel``) returns to Python only where it must: for a terrain
nearest-point query (``terrain.nearest``, kept in numpy; asked only for the UAVs whose bound
on the terrain's gap fell below d_safe, ``planner.proximity``), at the progress points (about
200 a mission, only when a progress callable is given) and at the end. It is cached on disk
(``cache=True``): a cold process compiles it once (``warm``), later ones load it.
"""

from __future__ import annotations

import math

import numpy as np

from . import kernel_layout as K
from .kernel import steps
from .trace import LoopError, Recorder, Trace

__all__ = ["run", "supports", "warm"]


def supports(mission) -> bool:
    """Whether the compiled loop covers the mission's remedies (see the module's docstring)."""
    rem = mission.remedies
    if not rem.frozen_gain or rem.frame_smoothing:
        return False
    return not (rem.target_relocation and mission.params.fold_arms)


def _params(scenario, mission, n_max: int, every: int) -> np.ndarray:
    prm, rem, lim, g = mission.params, mission.remedies, mission.limits, mission.gains
    out = np.zeros(K.NPRM)
    spline = mission.guide is not None and mission.guide._spline is not None
    values = {
        K.DT: prm.dt, K.NMAX: n_max, K.EVERY: every, K.REACH: prm.d_safe,
        K.CLEAR: mission.hard.clearance, K.FLOOR: mission.hard.floor, K.KREP: prm.k_rep,
        K.LREP: prm.l_rep, K.DSAFE: prm.d_safe, K.KREPU: prm.k_rep_uav, K.LREPU: prm.l_rep_uav,
        K.DSAFEU: prm.d_safe_uav, K.SEP: lim.separation, K.DATT: prm.d_att, K.G: g.g,
        K.KSE: g.k_sub[0], K.KSW: g.k_sub[1], K.LE: g.l[0], K.LW: g.l[1], K.UMAX: prm.u_max,
        K.KZ: prm.kz, K.VH: lim.v_horizontal, K.VV: lim.v_vertical, K.AH: lim.a_horizontal,
        K.AV: lim.a_vertical, K.STAU: prm.speed_tau, K.JMAX: prm.jerk_max, K.FFTAU: prm.ff_tau,
        K.ARRIVE: prm.arrive_tol, K.SETTLE: prm.settle_speed, K.WAITLAG: prm.wait_lag,
        K.LEASH: prm.leash, K.REFACC: prm.ref_accel, K.FSPEED: prm.frame_speed_min,
        K.GUIDE: mission.guide is not None, K.WAIT: rem.formation_wait,
        K.RELOC: rem.target_relocation, K.FF: rem.feed_forward, K.GOV: rem.speed_governor,
        K.JERK: rem.jerk_bound, K.CAP: rem.repulsion_cap, K.SPLINE: spline,
    }  # fmt: skip
    for i, x in values.items():
        out[i] = float(x)
    out[K.TARGET : K.TARGET + 3] = mission.target
    out[K.LO : K.LO + 3], out[K.HI : K.HI + 3] = mission.hard.lo, mission.hard.hi
    out[K.TLO : K.TLO + 3], out[K.THI : K.THI + 3] = mission.space.lo, mission.space.hi
    return out


def _zones(world) -> np.ndarray:
    """(Z, 6) the zones' solids in scenario order (``planner.kernel_geometry``)."""
    from terrain.zones import Dome

    rows = []
    for z in world.zones:
        if isinstance(z, Dome):
            rows.append([0.0, *z.center, z.radius, 0.0])
        else:
            rows.append([1.0, *z.center, z.z[0], z.radius, z.z[1]])
    return np.array(rows, float).reshape(-1, 6)


def _terrain(world) -> tuple[np.ndarray, np.ndarray]:
    """The heightfield's flat bilinear coefficients (4, N) and its grid (8,)."""
    s = world.surface
    coef = np.ascontiguousarray(np.stack(s._flat))
    dx, dy = s.spacing
    grid = np.array([s.x[0], s.x[-1], s.y[0], s.y[-1], dx, dy, s.x.size, s.y.size], float)
    return coef, grid


def _guide(guide) -> tuple[np.ndarray, ...]:
    """The guide path's breakpoints, spline coefficients, caps, tangents and points."""
    if guide is None:
        return np.zeros(2), np.zeros((4, 1, 3)), np.zeros(2), np.zeros((2, 3)), np.zeros((2, 3))
    spline = guide._spline
    coeffs = np.zeros((4, len(guide.s) - 1, 3)) if spline is None else spline.c
    return tuple(
        np.ascontiguousarray(x, dtype=float)
        for x in (guide.s, coeffs, guide.cap, guide.tangent, guide.points)
    )


def warm() -> float:
    """Compile the kernel, or load it from numba's cache, on a tiny mission of the planner's
    types; returns the seconds it took (the JIT's cost, outside any plan's timing)."""
    import time

    t0 = time.perf_counter()
    u, n = 2, 2
    prm = np.zeros(K.NPRM)
    prm[K.DT], prm[K.NMAX], prm[K.FFTAU], prm[K.DATT] = 0.1, n, 0.3, 80.0
    prm[K.AH] = prm[K.AV] = prm[K.VH] = prm[K.VV] = prm[K.STAU] = prm[K.WAITLAG] = 1.0
    prm[K.LEASH] = prm[K.LREP] = prm[K.LREPU] = 1.0
    prm[K.HI : K.HI + 3] = prm[K.THI : K.THI + 3] = 1e3
    zones = np.array([[0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [1.0, 5.0, 5.0, 0.0, 1.0, 2.0]])
    kk = 1 + len(zones)
    rec = [np.zeros((n, u, 3)) for _ in range(5)]
    grid = np.array([0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 2.0, 2.0])
    steps(prm, np.zeros(7, np.int64), np.full((u, 3), 50.0), np.zeros((u, 3)),
            np.zeros((u, 3)), np.zeros(2), np.zeros(8), np.zeros((3, u, 3)), np.full((kk, u), 1e9),
            np.zeros((kk, u, 3)), np.full((kk, u, 3), 50.0), np.zeros(u, np.int64),
            np.zeros(u, np.int64), np.zeros((u - 1, 3)), zones, np.zeros((4, 1)), grid,
            *_guide(None), *rec, np.zeros((n, u), bool))  # fmt: skip
    return time.perf_counter() - t0


def run(scenario, world, mission, starts: np.ndarray, lead0, frame0, *, progress=None) -> Trace:
    """Plan ``mission`` (``planner.core.Mission``) from the starts (U, 3) m at rest, the
    leader's reference lead0 (``LeaderReference`` or None) and the slot frame frame0."""
    from .proximity import Proximity

    prm_ = mission.params
    dt, n_uav = prm_.dt, starts.shape[0]
    n_max = math.ceil(prm_.t_max / dt) + 1
    every = max(1, n_max // 200) if progress is not None else 0
    prm = _params(scenario, mission, n_max, every)
    ist = np.zeros(7, np.int64)
    p, v, a = starts.astype(float).copy(), np.zeros((n_uav, 3)), np.zeros((n_uav, 3))
    frame = np.array([frame0.psi, frame0.theta], float)
    lead = np.zeros(8)
    if lead0 is not None:
        lead[0], lead[1], lead[2:5], lead[5:8] = lead0.s, lead0.speed, lead0.point, lead0.tangent
    hist = np.zeros((3, n_uav, 3))
    prox = Proximity(world, mission.hard.clearance, n_uav, world.n_obstacles, prm_.d_safe)
    supplied, due = np.zeros(n_uav, np.int64), np.zeros(n_uav, np.int64)
    slot = np.ascontiguousarray(mission.arms.slot, dtype=float).reshape(-1, 3)
    zones, (coef, grid) = _zones(world), _terrain(world)
    guide = _guide(mission.guide)
    rec = Recorder(n_max, n_uav)
    records = (rec.p, rec.v, rec.a, rec.target, rec.raw, rec.influence)
    start_gap = max(float(np.linalg.norm(p[0] - mission.target)), 1e-9)
    while True:
        steps(prm, ist, p, v, a, frame, lead, hist, prox.gap, prox.normal, prox.at, supplied,
                due, slot, zones, coef, grid, *guide, *records)  # fmt: skip
        status = ist[K.STATUS]
        if status == K.NEED_TERRAIN:  # planner.proximity's terrain query, for the UAVs due
            idx = np.flatnonzero(due)
            _, distance, normal = world.terrain_nearest(p[idx])
            prox._store(0, idx, p, np.empty_like(prox.gap), distance - prox.clearance, normal)
            prox.queries += 1
            prox.points += idx.size
            supplied[idx] = 1
        elif status == K.PROGRESS:
            done = 1.0 - float(np.linalg.norm(p[0] - mission.target)) / start_gap
            frac = done if mission.guide is None else lead[0] / mission.guide.length
            progress(min(1.0, max(0.0, frac)))
        elif status == K.BAD:
            k, i = int(ist[K.K_NEXT]), int(ist[K.BADUAV])
            raise LoopError("non-finite acceleration", i, k * dt, p[i].copy())
        else:
            break
    if progress is not None:
        progress(1.0)
    return rec.trace(
        int(ist[K.K_NEXT]),
        dt,
        reached=bool(ist[K.REACHED]),
        settled=bool(ist[K.SETTLED]),
        guide=mission.guide,
        hard_events=int(ist[K.EVENTS]),
        queries=prox.queries,
        zone_queries=int(ist[K.ZONEQ]),
    )
