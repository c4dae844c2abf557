"""The planner's time loop: all UAVs advance together, arrays with the UAV axis first.

One step k, for positions p (U, 3) and velocities v (U, 3) (row 0 the leader). Each remedy of
``method = "uavform"`` is a switch of ``[planner.remedies]`` (``contract.planning.Remedies``);
with all of them off (``method = "paper"``) the step is the paper's method as printed
(docs/method.md, "As printed"):

1. References r (U, 3): the leader's is the mission target T, or (the ``guide_path`` remedy) a
   point running along the guide path (``planner.guide``); wingman i's is its virtual target
   T*_i(k) of Eq. 8, or (``target_relocation``) that target moved out of the obstacles and into
   the box, with ``[planner] fold_arms`` its arm folded out of the weather cylinders first
   (``planner.kernel_fold``, ``planner.targets``, Remark 1). Their velocity and acceleration come from finite
   differences of r (the acceleration low-passed): the ``feed_forward`` remedy's input.
2. At most one nearest-point query of the terrain, for the UAVs near it, all at once; the
   zones are closed forms (the gaps' bounds of ``planner.compiled``).
3. The force of Eq. 1: q = repulsion (terrain, zones; other UAVs on wingmen; held at its peak
   below A with ``repulsion_cap``) + attraction toward r, plus the additional control u of the
   Riccati solution (clipped per Eq. 24): with ``frozen_gain`` one constant gain
   (``planner.riccati``), else G(k) of the whole force recomputed every step
   (``planner.kernel_paper``); minus the drag kz v.
4. The speed governor and the jerk bound (remedies), the hard constraints of Sec. 2.2.2, then
   Eq. 1 and the last-resort position enforcement.
5. The leader's reference advances (``guide_path``; slower while the leader lags it, or while a
   wingman is behind its slot, with ``formation_wait``), and the slot frame follows the
   leader's velocity: directly (Eqs. 5-7, held below frame_speed_min) or, with
   ``frame_smoothing``, with a bounded rate and angular acceleration.

Oscillation remedy: the guide path keeps the leader clear of the repulsion bands; the wingmen's
targets are moved out of obstacles instead of leaving attraction and repulsion to fight at a
wall; the repulsion is held at its peak below A and its stiffness is small against 1/dt^2; the
Riccati feedback damps the relative velocity; and the frame turns with bounded rate and
angular acceleration. Together they give bounded jerk and no chattering of the acceleration.

The loop itself is one numba kernel (``planner.kernel``, driven by ``planner.compiled``) for
every method and remedy; ``Mission`` (``planner.mission``) prepares what it reads and
``Mission.record`` hands it over as a typed record (``planner.kernel_layout.StepParams``).
"""

from __future__ import annotations

from .guide import NoPathError
from .mission import Mission
from .trace import LoopError, Trace

__all__ = ["LoopError", "NoPathError", "Trace", "run"]


def run(scenario, world, *, progress=None) -> Trace:
    """Plan the scenario on ``world`` (a ``terrain.world.World``): the compiled loop
    (``planner.compiled``) for every method and remedy.

    progress: optional callable(fraction in [0, 1]), called at most about 200 times.
    """
    from . import compiled  # numba: imported only when a plan is made

    return compiled.run(world, Mission.of(scenario, world), scenario.starts, progress=progress)
