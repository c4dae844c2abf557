"""The planner's loop (``planner.kernel``, numba) driven from Python: every method and remedy.

``run(world, mission, starts, progress)`` plans a ``planner.mission.Mission`` and returns its
``Trace``. The kernel returns to Python only where it must: for a terrain nearest-point query
(``terrain.nearest``, kept in numpy; asked only for the UAVs whose bound on the terrain's gap
fell below d_safe), at the progress points (about 200 a mission, only when a progress callable
is given) and at the end. It is cached on disk (``cache=True``): a cold process compiles it
once (``warm``), later ones load it.

The gaps are 1-Lipschitz in the position: after a UAV moved by |dp| since its last query of an
obstacle, its gap is at least the queried gap - |dp|; while that bound stays at or above the
repulsion's range d_safe, nothing of the step depends on the exact value, so the UAV is not
queried again. Each obstacle keeps its own bound (the cache ``gap``, ``normal``, ``at``).
"""

from __future__ import annotations

import math

import numpy as np

from terrain.zones import solid_table

from . import kernel_layout as K
from .guide import GuideRecord
from .kernel import steps
from .trace import LoopError, Recorder, Trace

__all__ = ["run", "warm"]


class _Cache:
    """The obstacles' gaps at the last query (K, U) m, their normals (K, U, 3) and where each
    UAV last queried each (K, U, 3); the terrain's answers are written here by Python."""

    def __init__(self, world, clearance: float, n_uav: int):
        n_k = world.n_obstacles
        self.world, self.clearance = world, clearance
        self.gap = np.full((n_k, n_uav), -np.inf)
        self.normal, self.at = np.zeros((n_k, n_uav, 3)), np.zeros((n_k, n_uav, 3))
        self.supplied, self.due = np.zeros(n_uav, np.int64), np.zeros(n_uav, np.int64)
        self.queries = 0

    def answer(self, p: np.ndarray) -> None:
        """The terrain's nearest points for the UAVs the kernel marked ``due``."""
        idx = np.flatnonzero(self.due)
        _, distance, normal = self.world.terrain_nearest(p[idx])
        self.gap[0, idx] = distance - self.clearance
        self.normal[0, idx] = normal
        self.at[0, idx] = p[idx]
        self.supplied[idx] = 1
        self.queries += 1

    def arrays(self) -> tuple:
        return self.gap, self.normal, self.at, self.supplied, self.due


def run(world, mission, starts: np.ndarray, *, progress=None) -> Trace:
    """Plan ``mission`` (``planner.mission.Mission``) from the starts (U, 3) m at rest."""
    dt, n_uav = mission.params.dt, starts.shape[0]
    n_max = math.ceil(mission.params.t_max / dt) + 1
    every = max(1, n_max // 200) if progress is not None else 0
    prm, ist = K.as_record(mission.record(n_max, every)), np.zeros(K.N_IST, np.int64)
    variant = specialised(mission)
    p, v, a = starts.astype(float).copy(), np.zeros((n_uav, 3)), np.zeros((n_uav, 3))
    frame, lead, hist = np.zeros(4), np.zeros(8), np.zeros((3, n_uav, 3))
    arms = mission.arms.record()
    fold = np.zeros((2, arms.own.size))
    cache = _Cache(world, mission.hard.clearance, n_uav)
    guide = GuideRecord.none() if mission.guide is None else mission.guide.record()
    world_records = (arms, solid_table(world.zones), world.surface.record(), guide)
    rec = Recorder(n_max, n_uav)
    records = (rec.p, rec.v, rec.a, rec.target, rec.raw, rec.influence)
    start_gap = max(float(np.linalg.norm(p[0] - mission.target)), 1e-9)
    while True:
        steps(prm, ist, p, v, a, frame, lead, fold, hist, *cache.arrays(), *world_records, *records,
              *variant)  # fmt: skip
        status = ist[K.STATUS]
        if status == K.NEED_TERRAIN:
            cache.answer(p)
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
        int(ist[K.K_NEXT]), dt, reached=bool(ist[K.REACHED]), settled=bool(ist[K.SETTLED]),
        guide=mission.guide, hard_events=int(ist[K.EVENTS]), queries=cache.queries,
        zone_queries=int(ist[K.ZONEQ]),
    )  # fmt: skip


# The variants ``warm`` compiles: the default method's remedies and the paper method (no remedy)
WARM = ((None, None, None), (True, None, None))


def specialised(mission) -> tuple:
    """``steps``' last arguments (paper, fold_on, smooth_on): None for what the mission does
    not use, whose code numba then prunes before compiling (a branch on ``x is None`` of an
    argument typed None). Each combination is its own cached compile, so a mission compiles
    only its method: the default method about half the kernel."""
    rem, prm = mission.remedies, mission.params
    return (
        None if rem.frozen_gain else True,
        True if rem.target_relocation and prm.fold_arms else None,
        True if rem.frame_smoothing else None,
    )


def warm(variants: tuple = WARM) -> float:
    """Compile the kernel's ``variants`` (``specialised``'s tuples; default: both methods as
    shipped), or load them from numba's cache, on a tiny mission of the planner's types; returns
    the seconds it took (the JIT's cost, outside any plan's timing)."""
    import time

    from contract.planning import Limits, PlannerParams
    from terrain.heightfield import SurfaceRecord

    from .formation import FrameLimits
    from .mission import HardBounds, Mission
    from .riccati import receding_gains
    from .steering import Arms

    t0 = time.perf_counter()
    u, n = 2, 2
    prm0 = PlannerParams()
    slot = np.array([[-10.0, -10.0, 0.0]])
    box = np.full(3, 1e3)
    mission = Mission(
        params=prm0, remedies=prm0.active, limits=Limits(), target=np.zeros(3), guide=None,
        arms=Arms.of(slot, prm0), space_lo=np.zeros(3), space_hi=box,
        gains=receding_gains(prm0), paper_steps=3, frame=FrameLimits(1.0, 1.0, 1.0, 1.0, 1.0),
        hard=HardBounds(1.0, 1.0, np.zeros(3), box), heading=np.array([1.0, 0.0, 0.0]),
    )  # fmt: skip
    zones = np.array([[0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [1.0, 5.0, 5.0, 0.0, 1.0, 2.0]])
    kk = 1 + len(zones)
    rec = [np.zeros((n, u, 3)) for _ in range(5)]
    surf = SurfaceRecord(np.zeros((4, 1)), 0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 2, 2)
    arms = mission.arms.record()
    for variant in variants:
        steps(K.as_record(mission.record(n, 0)), np.zeros(K.N_IST, np.int64), np.full((u, 3), 50.0),
              np.zeros((u, 3)), np.zeros((u, 3)), np.zeros(4), np.zeros(8), np.zeros((2, 1)),
              np.zeros((3, u, 3)), np.full((kk, u), 1e9), np.zeros((kk, u, 3)),
              np.full((kk, u, 3), 50.0), np.zeros(u, np.int64), np.zeros(u, np.int64), arms, zones,
              surf, GuideRecord.none(), *rec, np.zeros((n, u), bool), *variant)  # fmt: skip
    return time.perf_counter() - t0
