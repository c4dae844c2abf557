"""Scoring a run: every number of ``metrics.json``, recomputable from the run's saved files.

Definitions (from ``plan.npz``, ``flight.npz``, ``terrain.npz`` and ``scenario.json`` only;
nothing a planner says about itself, such as ``plan.target``, ``plan.influence``,
``plan.formed_time`` or ``plan.reached``, decides a score):

- tracking error of UAV i at logged sample m: ``|flight.p[i, m] - flight.ref_p[i, m]|``, over the
  whole flight; a crashed UAV's samples from its crash on are its logged wreck (``flight.p``,
  frozen where it came down) against its reference, and count. ``tracking_error_max`` is the
  max over UAVs and samples, ``tracking_error_rms`` the root mean square over the same samples,
  both over the finite ones (a reference that overflowed after a crash gives none);
  flyability (``tracking_error_p95``, ``tracking_error_stable_max``, ``rotor_saturation_share``,
  ``tilt_max``, ``thrust_margin_min``) is ``scoring.flyability``'s, up to a crash.
- formation error of wingman i: the distance to its rigid Eq. 8 slot, rebuilt by the scorer
  (``scoring.rigid``: frame, slots, geometric exclusions with their reasons, the forming test).
  Its scored samples: from the end of its forming hold on, outside excused steps. Per wingman,
  ``formation_error_max`` / ``_p95`` / ``_rms`` are over its scored samples; overall each is the
  worst wingman's own (the max over wingmen of each one's own max, p95, RMS), named by
  ``formation_error_max_wingman`` / ``_p95_wingman`` / ``_rms_wingman``, and
  ``formation_error_p95_pooled`` / ``_rms_pooled`` are those of all wingmen's scored samples
  pooled. The ``flown_`` ones the same on ``flight.npz`` (flown wingman against the flown
  leader's position and the planned leader's frame). A crash breaks the flown formation: from a
  wingman's crash on its wreck is measured against its slot, never excused; from the leader's
  crash on every wingman's slot follows the leader's wreck, never excused (``scoring.rigid``).
  ``formation_excused_share``: per wingman, the share of its scored time (the samples from the
  end of its forming hold to the mission's end) excused, None if it never formed; overall the
  largest (None: no wingman formed). ``formation_closest``: per wingman, its least distance to
  the slot over the samples outside exclusions (forming or not) and that sample's time, None
  when every sample is excused. ``formation_time``: t_f - t_0 (overall: the largest, None if a
  wingman never formed); ``formation_time_in_bound``: the share of the samples after the hold
  within the formation bound, excused ones included; ``formation_shape_error_max``: the largest
  translation- and rotation-invariant shape error once every wingman has formed, no exclusions
  (flown: on the logged positions, wrecks included).
- ``min_separation`` (= ``flown_min_separation``) and ``planned_min_separation``: the least
  distance between two UAVs, for each pair counted only once the pair has first been at least
  ``limits.separation`` apart (coincident starts are allowed, Table 1).
- ``min_clearance`` (= ``flown_min_clearance``): the least height above the terrain surface;
  ``zone_penetration_max`` (= ``flown_zone_penetration_max``): the deepest point inside any zone
  (0 when clean); the ``planned_`` ones on the plan.
- ``planned_arrival_error``: ``|plan.p[0, -1] - target|``, the leader's arrival judged from the
  saved positions (``leader_reached`` = that within ``[bounds] arrival_within``);
  ``leader_arrival_error`` the same on the flight; ``mission_time``: the plan's duration;
  ``path_length``: per UAV, the length of the flown path.
- ``stalled_at``: the plan's first stall (``scoring.stall``: ``[bounds] stall_time`` without
  the leader nearing the target, along the way round the obstacles (``scoring.geodesic``), or
  a wingman nearing its slot, short of the target), as
  {"time", "position", "duration"}, or None.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from contract.slots import cross_radius

from .bounds import score_bounds
from .flyability import flyability, tracking_errors
from .formation import finite_max, formation_scores, intervals, shape_max
from .geodesic import distance_to_go
from .limits import limit_of
from .reference import plan_consistency, reference_kinematics
from .results import Safety, Scores, Tracking, UavScore
from .rigid import Judgement, flown_positions, judge_flight, judge_plan, offsets_of
from .smoothness import smoothness
from .stall import Stall, find_stall

__all__ = [
    "compute_metrics",
    "intervals",
    "leader_lateral_deviation",
    "separations",
    "tracking_errors",
]


def separations(p: np.ndarray, radius: float) -> np.ndarray:
    """(U, U) m: for each pair the least distance once the pair first was ``radius`` apart.

    p: (U, T, 3). Pairs that never separate get +inf (nothing to score); the diagonal is +inf.
    """
    n = p.shape[0]
    out = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            d = np.linalg.norm(p[i] - p[j], axis=-1)
            apart = np.flatnonzero(d >= radius)
            if apart.size:
                out[i, j] = out[j, i] = float(np.nanmin(d[apart[0] :]))
    return out


def leader_lateral_deviation(plan, target) -> float:
    """m, the largest distance of the leader's planned path from its start-target segment."""
    p = np.asarray(plan.p[0])
    a, b = p[0], np.asarray(target, float)
    ab = b - a
    s = np.clip((p - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + s[:, None] * ab), axis=-1).max())


def _path_length(p: np.ndarray) -> float:
    """m, the length of the path p (T, 3), NaN steps left out."""
    return float(np.nansum(np.linalg.norm(np.diff(p, axis=0), axis=-1)))


def _safety(world, p: np.ndarray, sep: np.ndarray) -> Safety:
    """Separation (from ``separations``), least clearance, deepest zone point of p (U, T, 3)."""
    pts = p.reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    clearance = float(world.height_above_surface(pts).min())
    depth = 0.0
    if len(world.zones):
        depth = max(float(np.max(-world.zone_signed_distance(pts))), 0.0)
    finite = sep[np.isfinite(sep)]
    return Safety(float(finite.min()) if finite.size else None, clearance, depth)


def _stall(scenario, world, plan, j_plan: Judgement) -> Stall | None:
    """The plan's first stall (``scoring.stall``), its tolerances the arrival and forming ones."""
    b = scenario.bounds
    lead = np.asarray(plan.p, float)[0]
    to_go = distance_to_go(world, scenario.world, scenario.target.position, lead,
                           scenario.terrain.clearance, cross_radius(offsets_of(scenario)))  # fmt: skip
    return find_stall(plan.t, lead, scenario.target.position, j_plan.distance, b.stall_time,
                      b.arrival_within, b.formed_within, to_go)  # fmt: skip


def finite_rms(values: np.ndarray) -> float:
    """The root mean square of the finite values, 0 when there is none."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(values**2))) if values.size else 0.0


def _inf_none(x):
    """A per-UAV number as metrics.json holds it: +inf (nothing to score) as None."""
    return None if x == math.inf else x


def _uavs(plan, flight, track, seps, per, wingmen) -> tuple[UavScore, ...]:
    """Each UAV's breakdown; ``seps`` (flown, planned) separations, ``per`` (flyability,
    smoothness) per UAV, ``wingmen`` (planned, flown) per-wingman formation scores."""
    flyable, smooth = per
    names, crash = list(plan.names), np.asarray(flight.crash_time, dtype=float)
    several = len(names) > 1
    out = []
    for i, name in enumerate(names):
        formed = (wingmen[0][i - 1], wingmen[1][i - 1]) if i > 0 else (None, None)
        out.append(
            UavScore(
                name=name,
                tracking=Tracking(
                    _inf_none(finite_max(track[i])),
                    _inf_none(finite_rms(track[i])),
                ),
                path_length=_inf_none(_path_length(np.asarray(flight.p[i]))),
                planned_path_length=_inf_none(_path_length(np.asarray(plan.p[i]))),
                min_separation=_inf_none(float(seps[0][i].min())) if several else None,
                planned_min_separation=_inf_none(float(seps[1][i].min())) if several else None,
                crash_time=None if math.isnan(crash[i]) else float(crash[i]),
                crash_reason=flight.crash_reason[i] or None,
                flyability=flyable[i],
                smoothness=smooth[i],
                planned=formed[0],
                flown=formed[1],
            )
        )
    return tuple(out)


def compute_metrics(scenario, world, plan, flight) -> Scores:
    """Every metric (docs/scoring.md), per-UAV breakdowns and the bounds table, on ``world``
    (the scenario's ``terrain.world.World``)."""
    names, p_plan = list(plan.names), np.asarray(plan.p, float)
    track, flown = tracking_errors(flight), flown_positions(flight)
    sep_flown = separations(flown, scenario.limits.separation)
    sep_plan = separations(np.asarray(plan.p), scenario.limits.separation)
    target = np.asarray(scenario.target.position, float)
    form_bound, offsets = limit_of(scenario, "formation_error_max"), offsets_of(scenario)
    j_plan, j_flown = judge_plan(scenario, world, plan), judge_flight(scenario, world, plan, flight)
    f_plan, w_plan = formation_scores(
        j_plan, names[1:], form_bound, shape_max(j_plan, p_plan, offsets)
    )
    f_flown, w_flown = formation_scores(
        j_flown, names[1:], form_bound, shape_max(j_flown, np.asarray(flight.p, float), offsets)
    )
    fly_all, fly_uav = flyability(flight)
    smooth_all, smooth_uav = smoothness(scenario, plan, flight)
    crash = np.asarray(flight.crash_time, dtype=float)
    planned_arrival = float(np.linalg.norm(plan.p[0, -1] - target))
    scores = Scores(
        tracking=Tracking(finite_max(track), finite_rms(track)),
        planned=f_plan,
        flown=f_flown,
        planned_safety=_safety(world, np.asarray(plan.p), sep_plan),
        flown_safety=_safety(world, flown, sep_flown),
        leader_arrival_error=float(np.linalg.norm(flight.p[0, -1] - target)),
        planned_arrival_error=planned_arrival,
        mission_time=float(plan.t[-1] - plan.t[0]),
        leader_lateral_deviation_max=leader_lateral_deviation(plan, target),
        planned_kinematics=reference_kinematics(scenario, plan),
        plan_consistency=plan_consistency(scenario, plan),
        smoothness=smooth_all,
        crashes=int(np.sum(~np.isnan(crash))),
        flyability=fly_all,
        per_uav=_uavs(
            plan, flight, track, (sep_flown, sep_plan), (fly_uav, smooth_uav), (w_plan, w_flown)
        ),
        leader_reached=bool(planned_arrival <= scenario.bounds.arrival_within),
        planner_says_reached=bool(getattr(plan, "reached", False)),  # diagnostic only
        stalled_at=_stall(scenario, world, plan, j_plan),
        planner=getattr(plan, "provenance", None),
        controller=getattr(flight, "controller", None),
    )
    return dataclasses.replace(scores, bounds=score_bounds(scenario, scores))
