"""What the renders, the video and the viewer draw into a MuJoCo scene beside the UAVs: lines,
each UAV's drop line to the terrain and its shadow (the altitude cue), the formation's rigid
slots and the mission's target; and the formation judged as ``scoring`` judges it.

The slots are the scorer's own (``scoring.rigid.judge_flight``, or ``judge_plan`` for a plan
alone): the Eq. 8 slot the formation error is measured against, rebuilt from the saved arrays
and the scenario, never the planner's virtual target. ``FormationMarks.at(t)`` gives the slots
and each wingman's distance to its slot at a mission time (linear between log samples).

Sizes are in pixels: ``pix`` is the frame's angle a pixel subtends (rad), so a mark at distance
d from the camera is ``px * pix * d`` metres. Each geom goes into the scene's free geoms
(``new_geom``); a full scene drops the rest silently (the viewer's user scene is 10,000 geoms).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from contract.setup import Setup
from terrain.heightfield import grid_height

from ..figures.series import field_of
from ..figures.surface import surface_of

__all__ = [
    "GOAL_RGBA",
    "SHADOW_RGBA",
    "FormationMarks",
    "add_drop_lines",
    "add_goal",
    "add_slots",
    "formation_marks",
    "ground_under",
    "new_geom",
    "polyline",
]

_LINE = mujoco.mjtGeom.mjGEOM_LINE
_SPHERE = mujoco.mjtGeom.mjGEOM_SPHERE
_CYLINDER = mujoco.mjtGeom.mjGEOM_CYLINDER
_EYE = np.eye(3).ravel()
_ZERO = np.zeros(3)
SHADOW_RGBA = np.array([0.05, 0.05, 0.05, 0.55], np.float32)  # a UAV's spot on the terrain
GOAL_RGBA = np.array([1.0, 0.84, 0.0, 0.6], np.float32)  # the mission's target: gold
SLOT_ALPHA = 0.55  # opacity of a slot marker (it shows the UAV behind it)
SLOT_EMISSION = 0.9  # a slot's colour from emission mostly: the wingman's, whatever the light


@dataclass(frozen=True)
class FormationMarks:
    """The formation as scored, over the log times: slots and errors of the W wingmen."""

    t: np.ndarray  # (N,) s
    slots: np.ndarray  # (W, N, 3) m, the rigid Eq. 8 slots
    error: np.ndarray  # (W, N) m, |p_i - slot_i| (NaN: no position)

    def at(self, when: float) -> tuple[np.ndarray, np.ndarray]:
        """(W, 3) m slots and (W,) m errors at mission time ``when`` (s), linear in between."""
        k = int(np.clip(np.searchsorted(self.t, when, side="right") - 1, 0, len(self.t) - 1))
        k1 = min(k + 1, len(self.t) - 1)
        span = self.t[k1] - self.t[k]
        f = 0.0 if span <= 0 else float(np.clip((when - self.t[k]) / span, 0.0, 1.0))
        slots = (1 - f) * self.slots[:, k] + f * self.slots[:, k1]
        return slots, (1 - f) * self.error[:, k] + f * self.error[:, k1]


@dataclass(frozen=True)
class _Run:  # attribute access to a plan or flight that may be a mapping (an np.load)
    t: np.ndarray
    p: np.ndarray
    crash_time: np.ndarray | None = None


def formation_marks(setup: Any, plan: Any, flight: Any) -> FormationMarks | None:
    """The scorer's slots and errors of the flight (of the plan if flight is None); None
    without a checked setup (``contract.setup.Setup`` with a formation), a plan or a wingman."""
    from scoring.rigid import judge_flight, judge_plan

    if not isinstance(setup, Setup) or plan is None or len(setup.scenario.uav) < 2:
        return None
    if getattr(setup.scenario, "formation", None) is None:  # a stand-in with no formation
        return None
    p = _Run(np.asarray(field_of(plan, "t"), float), np.asarray(field_of(plan, "p"), float))
    if flight is None:
        j = judge_plan(setup.scenario, setup.world, p)
    else:
        crash = field_of(flight, "crash_time")
        n = np.shape(field_of(flight, "p"))[0]
        f = _Run(
            np.asarray(field_of(flight, "t"), float),
            np.asarray(field_of(flight, "p"), float),
            np.full(n, np.nan) if crash is None else np.asarray(crash, float),
        )
        j = judge_flight(setup.scenario, setup.world, p, f)
    return FormationMarks(j.t, j.slots, j.distance)


def ground_under(setup: Any, p: np.ndarray) -> np.ndarray:
    """(U,) m: the terrain's height under each position (U, 3) (the box's floor without one)."""
    surface = surface_of(setup)
    p = np.nan_to_num(np.asarray(p, float))
    if surface is None:
        return np.full(len(p), float(setup.scenario.world.lo[2]))
    return np.asarray(grid_height(surface, p[:, 0], p[:, 1]), float)


def new_geom(scene) -> Any:
    """The scene's next free geom (counted in), or None when it is full."""
    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    return g


def polyline(scene, pts: np.ndarray, rgba: np.ndarray, width: float) -> None:
    """Line geoms through the finite points (K, 3), ``width`` px wide."""
    pts = np.asarray(pts, float)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    for a, b in itertools.pairwise(pts):
        if (g := new_geom(scene)) is None:
            return
        mujoco.mjv_initGeom(g, _LINE, _ZERO, _ZERO, _EYE, rgba)
        mujoco.mjv_connector(g, _LINE, width, a, b)


def _metres(px: float, pix: float, cam: np.ndarray, at: np.ndarray) -> float:
    return px * pix * max(float(np.linalg.norm(np.asarray(at, float) - cam)), 1.0)


def add_drop_lines(scene, p, ground, colors, cam, pix, *, width: float, shadow_px: float) -> None:
    """Each UAV's line from p (U, 3) straight down to the terrain at ``ground`` (U,) m, in its
    colour, ``width`` px wide, ending on a dark disc of ``shadow_px`` px radius (its shadow)."""
    for i, rgba in enumerate(colors):
        if not np.all(np.isfinite(p[i])) or p[i][2] <= ground[i]:
            continue
        foot = np.array([p[i][0], p[i][1], ground[i]])
        polyline(scene, np.stack([p[i], foot]), rgba, width)
        if shadow_px > 0 and (g := new_geom(scene)) is not None:
            r = _metres(shadow_px, pix, cam, foot)
            size = np.array([r, r, 0.02 * r])
            mujoco.mjv_initGeom(g, _CYLINDER, size, foot + [0, 0, 0.05 * r], _EYE, SHADOW_RGBA)


def add_slots(scene, slots, colors, cam, pix, *, radius_px: float) -> None:
    """Wingman w's rigid slot (W, 3) as a translucent sphere in its colour (``colors[w + 1]``)."""
    for w, q in enumerate(np.asarray(slots, float)):
        if w + 1 >= len(colors) or not np.all(np.isfinite(q)) or (g := new_geom(scene)) is None:
            continue
        r = _metres(radius_px, pix, cam, q)
        rgba = np.array(colors[w + 1], np.float32)
        rgba[3] = SLOT_ALPHA
        mujoco.mjv_initGeom(g, _SPHERE, np.array([r, r, r]), q, _EYE, rgba)
        g.emission, g.specular = SLOT_EMISSION, 0.0


def add_goal(scene, target, ground: float, cam, pix, *, radius_px: float) -> None:
    """The mission's target point: a translucent gold sphere and its drop line to the terrain."""
    q = np.asarray(target, float)
    if (g := new_geom(scene)) is None:
        return
    r = _metres(radius_px, pix, cam, q)
    mujoco.mjv_initGeom(g, _SPHERE, np.array([r, r, r]), q, _EYE, GOAL_RGBA)
    g.emission, g.specular = SLOT_EMISSION, 0.0
    if q[2] > ground:
        polyline(scene, np.stack([q, [q[0], q[1], ground]]), GOAL_RGBA, 1.5)
