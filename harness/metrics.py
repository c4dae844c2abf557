"""Scoring a run: every number of ``metrics.json``, recomputable from the run's saved files.

Definitions (from ``plan.npz``, ``flight.npz``, ``terrain.npz`` and ``scenario.json`` only;
nothing a planner says about itself, such as ``plan.target``, ``plan.influence``,
``plan.formed_time`` or ``plan.reached``, decides a score):

- tracking error of UAV i at logged sample m: ``|flight.p[i, m] - flight.ref_p[i, m]|``, over the
  whole flight (a crashed UAV: up to its crash). ``tracking_error_max`` is the max over UAVs and
  samples, ``tracking_error_rms`` the root mean square over the same samples; flyability
  (``tracking_error_p95``, ``tracking_error_stable_max``, ``rotor_saturation_share``,
  ``tilt_max``, ``thrust_margin_min``) is ``harness.flyability``'s.
- formation error of wingman i: the distance to its rigid Eq. 8 slot, rebuilt by the harness
  (``harness.rigid``: frame, slots, geometric exclusions with their reasons, the forming test).
  ``formation_error_max`` / ``_p95`` / ``_rms``: over the samples after the forming hold and
  outside excused steps (planned; overall: the max, and the p95 and RMS of all wingmen's samples
  pooled); the ``flown_`` ones the same on ``flight.npz`` (flown wingman against the flown
  leader's position and the planned leader's frame). ``formation_excused_share``: the share of
  the mission's samples excused; ``formation_time``: t_f - t_0 (overall: the largest, None if a
  wingman never formed); ``formation_time_in_bound``: the share of the samples after the hold
  within the formation bound, excused ones included; ``formation_shape_error_max``: the largest
  translation- and rotation-invariant shape error once every wingman has formed, no exclusions.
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
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from terrain.scenario_world import world_of

from .bounds import all_pass, default_bounds, limit_of, score_bounds
from .flyability import flyability_bounds, flyability_metrics, tracking_errors
from .rigid import Judgement, flown_positions, judge_flight, judge_plan, offsets_of, shape_errors

__all__ = [
    "all_pass",
    "compute_metrics",
    "default_bounds",
    "intervals",
    "leader_lateral_deviation",
    "score_bounds",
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


def intervals(mask: np.ndarray, t: np.ndarray) -> list[list[float]]:
    """The [start, end] times (s) of the runs of True in ``mask`` (N,) over times ``t`` (N,)."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        return []
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [[float(t[a]), float(t[b])] for a, b in zip(starts, ends, strict=False)]


def leader_lateral_deviation(plan, target) -> float:
    """m, the largest distance of the leader's planned path from its start-target segment."""
    p = np.asarray(plan.p[0])
    a, b = p[0], np.asarray(target, float)
    ab = b - a
    s = np.clip((p - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + s[:, None] * ab), axis=-1).max())


def _max(values: np.ndarray) -> float:
    values = values[np.isfinite(values)]
    return float(values.max()) if values.size else 0.0


def _stats(values: np.ndarray) -> tuple[float | None, float | None, float | None]:
    """(max, p95, rms) of the finite values, or Nones when there are none."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    if not values.size:
        return None, None, None
    return (
        float(values.max()),
        float(np.percentile(values, 95)),
        float(np.sqrt(np.mean(values**2))),
    )


def _path_length(p: np.ndarray) -> np.ndarray:
    steps = np.linalg.norm(np.diff(p, axis=1), axis=-1)
    return np.nansum(steps, axis=1)


def _world_terms(world, p: np.ndarray) -> tuple[float, float]:
    """(min clearance m, deepest zone penetration m) of the points p (..., 3)."""
    pts = p.reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    clearance = float(world.height_above_surface(pts).min())
    if len(world.zones):
        depth = float(np.max(-world.zone_signed_distance(pts)))
        return clearance, max(depth, 0.0)
    return clearance, 0.0


def _shape_max(j: Judgement, p: np.ndarray, offsets: np.ndarray) -> float | None:
    """The largest shape error once every wingman has formed (None if one never did)."""
    if len(offsets) == 0 or np.any(j.first_scored >= len(j.t)):
        return None
    start = int(j.first_scored.max())
    err = shape_errors(p[:, start:], offsets)
    return _max(err) if err.size else None


def formation_metrics(scenario, j: Judgement, names, prefix: str, bound: float):
    """(overall, per wingman name) formation metrics of one judgement; keys get ``prefix``."""
    excused = j.any_excused
    per: dict[str, dict[str, Any]] = {}
    for w, name in enumerate(names):
        scored = j.scored[w]
        mx, p95, rms = _stats(np.where(scored, j.distance[w], np.nan))
        after = j.after_hold[w]
        in_bound = float(np.mean(j.distance[w][after] <= bound)) if after.any() else None
        formed = j.formed_time[w]
        per[name] = {
            f"{prefix}formation_error_max": mx,
            f"{prefix}formation_error_p95": p95,
            f"{prefix}formation_error_rms": rms,
            f"{prefix}formation_time": None if math.isnan(formed) else float(formed - j.t[0]),
            f"{prefix}formation_excused_share": float(excused[w].mean()),
            f"{prefix}formation_time_in_bound": in_bound,
            f"{prefix}formation_excused": {
                reason: intervals(mask[w], j.t) for reason, mask in j.excused.items()
            },
        }
    pooled = np.where(j.scored, j.distance, np.nan)
    mx, p95, rms = _stats(pooled)
    times = [r[f"{prefix}formation_time"] for r in per.values()]
    shares = [r[f"{prefix}formation_time_in_bound"] for r in per.values()]
    overall = {
        f"{prefix}formation_error_max": mx,
        f"{prefix}formation_error_p95": p95,
        f"{prefix}formation_error_rms": rms,
        f"{prefix}formation_time": None if None in times or not times else max(times),
        f"{prefix}formation_excused_share": max(
            (r[f"{prefix}formation_excused_share"] for r in per.values()), default=0.0
        ),
        f"{prefix}formation_time_in_bound": None if None in shares or not shares else min(shares),
        f"{prefix}never_formed": [
            n for n, r in per.items() if r[f"{prefix}formation_time"] is None
        ],
    }
    return overall, per


def compute_metrics(scenario, plan, flight) -> dict[str, Any]:
    """Every metric (docs/scoring.md) plus per-UAV breakdowns and the bounds table."""
    names = list(plan.names)
    world = world_of(scenario)
    track = tracking_errors(flight)
    flown = flown_positions(flight)
    sep_flown = separations(flown, scenario.limits.separation)
    sep_plan = separations(np.asarray(plan.p), scenario.limits.separation)
    clear_flown, depth_flown = _world_terms(world, flown)
    clear_plan, depth_plan = _world_terms(world, np.asarray(plan.p))
    target = np.asarray(scenario.target.position, float)
    v = np.asarray(plan.v)
    a = np.asarray(plan.a)
    crash = np.asarray(flight.crash_time, dtype=float)
    form_bound = limit_of(scenario, "formation_error_max")
    offsets = offsets_of(scenario)
    j_plan = judge_plan(scenario, world, plan)
    j_flown = judge_flight(scenario, world, plan, flight)
    f_plan, w_plan = formation_metrics(scenario, j_plan, names[1:], "", form_bound)
    f_flown, w_flown = formation_metrics(scenario, j_flown, names[1:], "flown_", form_bound)
    flyable = flyability_metrics(scenario, flight)
    per_uav = {}
    for i, name in enumerate(names):
        row = {
            "tracking_error_max": _max(track[i]),
            "tracking_error_rms": float(np.sqrt(np.nanmean(track[i] ** 2))),
            "path_length": float(_path_length(np.asarray(flight.p[i : i + 1]))[0]),
            "planned_path_length": float(_path_length(np.asarray(plan.p[i : i + 1]))[0]),
            "min_separation": float(sep_flown[i].min()) if len(names) > 1 else None,
            "planned_min_separation": float(sep_plan[i].min()) if len(names) > 1 else None,
            "crash_time": None if math.isnan(crash[i]) else float(crash[i]),
            "crash_reason": flight.crash_reason[i] or None,
        }
        row.update(flyable["per_uav"][name])
        if i > 0:
            row.update(w_plan[name])
            row.update(w_flown[name])
        per_uav[name] = {k: (None if v_ == math.inf else v_) for k, v_ in row.items()}
    finite_sep = sep_flown[np.isfinite(sep_flown)]
    finite_sep_plan = sep_plan[np.isfinite(sep_plan)]
    min_sep = float(finite_sep.min()) if finite_sep.size else None
    metrics: dict[str, Any] = {
        "tracking_error_max": _max(track),
        "tracking_error_rms": float(np.sqrt(np.nanmean(track**2))),
        **f_plan,
        **f_flown,
        "formation_shape_error_max": _shape_max(j_plan, np.asarray(plan.p, float), offsets),
        "flown_formation_shape_error_max": _shape_max(j_flown, flown, offsets),
        "min_separation": min_sep,
        "flown_min_separation": min_sep,
        "planned_min_separation": float(finite_sep_plan.min()) if finite_sep_plan.size else None,
        "min_clearance": clear_flown,
        "flown_min_clearance": clear_flown,
        "planned_min_clearance": clear_plan,
        "zone_penetration_max": depth_flown,
        "flown_zone_penetration_max": depth_flown,
        "planned_zone_penetration_max": depth_plan,
        "leader_arrival_error": float(np.linalg.norm(flight.p[0, -1] - target)),
        "planned_arrival_error": float(np.linalg.norm(plan.p[0, -1] - target)),
        "mission_time": float(plan.t[-1] - plan.t[0]),
        "leader_lateral_deviation_max": leader_lateral_deviation(plan, target),
        "path_length": {n: per_uav[n]["path_length"] for n in names},
        "planned_v_horizontal_max": float(np.linalg.norm(v[..., :2], axis=-1).max()),
        "planned_v_vertical_max": float(np.abs(v[..., 2]).max()),
        "planned_a_horizontal_max": float(np.linalg.norm(a[..., :2], axis=-1).max()),
        "planned_a_vertical_max": float(np.abs(a[..., 2]).max()),
        "crashes": int(np.sum(~np.isnan(crash))),
        **flyable["overall"],
        "per_uav": per_uav,
    }
    metrics["leader_reached"] = bool(
        metrics["planned_arrival_error"] <= scenario.bounds.arrival_within
    )
    metrics["planner_says_reached"] = bool(getattr(plan, "reached", False))  # diagnostic only
    metrics["bounds"] = score_bounds(scenario, metrics) + flyability_bounds(
        scenario, {"overall": metrics}
    )
    return metrics
