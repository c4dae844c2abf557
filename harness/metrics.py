"""Scoring a run: every number of ``metrics.json``, recomputable from the run's saved files.

Definitions (all from ``plan.npz``, ``flight.npz`` and ``terrain.npz``, nothing hidden):

- tracking error of UAV i at logged sample m: ``|flight.p[i, m] - flight.ref_p[i, m]|``, over the
  whole flight (a crashed UAV: up to its crash). ``tracking_error_max`` is the max over UAVs and
  samples, ``tracking_error_rms`` the root mean square over the same samples.
- formation error of wingman i at plan step k: ``|plan.p[i, k] - plan.target[i, k]|`` (the
  distance to its virtual target T*_i, PAPER.md section 2). Scored (PAPER.md Remark 1) only on
  steps with ``t >= plan.formed_time[i]`` (a wingman that never formed is scored from its start)
  and ``not plan.influence[i, k]`` (outside every obstacle's and UAV's repulsion range).
  ``formation_error_flown_max`` is the same on the flown positions, interpolated to plan steps.
- ``min_separation``: the least distance between two UAVs, for each pair counted only once the
  pair has first been at least ``limits.separation`` apart (coincident starts are allowed, Table 1).
- ``min_clearance``: the least height above the terrain surface; ``zone_penetration_max``: the
  deepest point inside any zone (0 when clean) — both for the flown and the planned positions.
- ``leader_arrival_error``: ``|flight.p[0, -1] - target|``; ``mission_time``: the plan's duration;
  ``path_length``: per UAV, the length of the flown path.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from terrain.scenario_world import world_of

FORMATION_DEFAULT_FLAT = 2.0  # m, the paper's claim for the no-obstacle case (Fig. 13)
FORMATION_DEFAULT_OBSTACLES = 8.0  # m, the paper's claim with terrain and zones (Fig. 18)
TRACKING_DEFAULT = 2.0  # m, the paper's claim (Fig. 14)
LIMIT_TOLERANCE = 1e-6  # relative slack on the planner's hard limits (float rounding)


def tracking_errors(flight) -> np.ndarray:
    """(U, M) m, |p - ref_p| at each logged sample; NaN after a UAV's crash."""
    err = np.linalg.norm(np.asarray(flight.p) - np.asarray(flight.ref_p), axis=-1)
    crash = np.asarray(flight.crash_time, dtype=float)
    t = np.asarray(flight.t)
    after = t[None, :] > np.where(np.isnan(crash), np.inf, crash)[:, None]
    return np.where(after, np.nan, err)


def formation_errors(plan) -> tuple[np.ndarray, np.ndarray]:
    """(U, N) m the planned formation error, and (U, N) bool the steps that are scored.

    The leader's row is all unscored (it has no slot).
    """
    err = np.linalg.norm(np.asarray(plan.p) - np.asarray(plan.target), axis=-1)
    formed = np.asarray(plan.formed_time, dtype=float)
    start = np.where(np.isnan(formed), -np.inf, formed)
    scored = (np.asarray(plan.t)[None, :] >= start[:, None]) & ~np.asarray(plan.influence, bool)
    scored[0] = False
    return err, scored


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
                out[i, j] = out[j, i] = float(d[apart[0] :].min())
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


def _flown_formation(plan, flight) -> np.ndarray:
    """(U, N) m: |flown position interpolated at plan times - T*_i|."""
    t = np.asarray(plan.t)
    ft = np.asarray(flight.t)
    flown = np.stack(
        [
            np.stack([np.interp(t, ft, flight.p[i, :, a]) for a in range(3)], -1)
            for i in range(len(flight.names))
        ]
    )
    inside = t <= ft[-1]
    err = np.linalg.norm(flown - np.asarray(plan.target), axis=-1)
    return np.where(inside[None, :], err, np.nan)


def compute_metrics(scenario, plan, flight) -> dict[str, Any]:
    """Every metric of SPEC.md plus per-UAV breakdowns and the bounds table."""
    names = list(plan.names)
    world = world_of(scenario)
    track = tracking_errors(flight)
    form, scored = formation_errors(plan)
    form_flown = _flown_formation(plan, flight)
    sep_flown = separations(np.asarray(flight.p), scenario.limits.separation)
    sep_plan = separations(np.asarray(plan.p), scenario.limits.separation)
    clear_flown, depth_flown = _world_terms(world, np.asarray(flight.p))
    clear_plan, depth_plan = _world_terms(world, np.asarray(plan.p))
    target = np.asarray(scenario.target.position, float)
    v = np.asarray(plan.v)
    a = np.asarray(plan.a)
    crash = np.asarray(flight.crash_time, dtype=float)
    per_uav = {}
    for i, name in enumerate(names):
        row = {
            "tracking_error_max": _max(track[i]),
            "tracking_error_rms": float(np.sqrt(np.nanmean(track[i] ** 2))),
            "path_length": float(_path_length(np.asarray(flight.p[i : i + 1]))[0]),
            "planned_path_length": float(_path_length(np.asarray(plan.p[i : i + 1]))[0]),
            "min_separation": float(sep_flown[i].min()) if len(names) > 1 else None,
            "crash_time": None if math.isnan(crash[i]) else float(crash[i]),
            "crash_reason": flight.crash_reason[i] or None,
        }
        if i > 0:
            row["formation_error_max"] = _max(np.where(scored[i], form[i], np.nan))
            row["formation_error_flown_max"] = _max(np.where(scored[i], form_flown[i], np.nan))
            row["formed_time"] = (
                None if math.isnan(plan.formed_time[i]) else float(plan.formed_time[i])
            )
            row["formation_scored_fraction"] = float(scored[i].mean())
            t = np.asarray(plan.t)
            formed = plan.formed_time[i]
            row["formation_excluded"] = {
                "not_formed_before": None if math.isnan(formed) else float(formed),
                "influence": intervals(np.asarray(plan.influence[i], bool), t),
            }
        per_uav[name] = row
    finite_sep = sep_flown[np.isfinite(sep_flown)]
    finite_sep_plan = sep_plan[np.isfinite(sep_plan)]
    metrics: dict[str, Any] = {
        "tracking_error_max": _max(track),
        "tracking_error_rms": float(np.sqrt(np.nanmean(track**2))),
        "formation_error_max": _max(np.where(scored, form, np.nan)),
        "formation_error_flown_max": _max(np.where(scored, form_flown, np.nan)),
        "min_separation": float(finite_sep.min()) if finite_sep.size else None,
        "planned_min_separation": float(finite_sep_plan.min()) if finite_sep_plan.size else None,
        "min_clearance": clear_flown,
        "planned_min_clearance": clear_plan,
        "zone_penetration_max": depth_flown,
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
        "leader_reached": bool(plan.reached),
        "per_uav": per_uav,
    }
    metrics["bounds"] = score_bounds(scenario, metrics)
    return metrics


def default_bounds(scenario) -> dict[str, float]:
    """The bounds used when ``[bounds]`` leaves one out: the paper's own claims."""
    obstacles = bool(scenario.zones) or scenario.terrain.kind != "flat"
    return {
        "tracking_error_max": TRACKING_DEFAULT,
        "formation_error_max": FORMATION_DEFAULT_OBSTACLES if obstacles else FORMATION_DEFAULT_FLAT,
    }


def score_bounds(scenario, metrics: dict[str, Any]) -> list[dict[str, Any]]:
    """The bounds table: each row ``{"name", "value", "limit", "pass"}`` (plus ``"kind"``)."""
    defaults = default_bounds(scenario)
    lim = scenario.limits
    rows: list[dict[str, Any]] = []

    def upper(name: str, value: float | None, limit: float, kind: str, slack: float = 0.0) -> None:
        ok = value is not None and value <= limit * (1.0 + slack)
        rows.append({"name": name, "value": value, "limit": limit, "pass": bool(ok), "kind": kind})

    for key in ("tracking_error_max", "formation_error_max"):
        given = getattr(scenario.bounds, key)
        limit = defaults[key] if given is None else given
        upper(key, metrics[key], limit, "bound" if given is not None else "default bound")
    upper("crashes", metrics["crashes"], 0, "flight")
    upper(
        "planned_v_horizontal_max",
        metrics["planned_v_horizontal_max"],
        lim.v_horizontal,
        "limit",
        LIMIT_TOLERANCE,
    )
    upper(
        "planned_v_vertical_max",
        metrics["planned_v_vertical_max"],
        lim.v_vertical,
        "limit",
        LIMIT_TOLERANCE,
    )
    upper(
        "planned_a_horizontal_max",
        metrics["planned_a_horizontal_max"],
        lim.a_horizontal,
        "limit",
        LIMIT_TOLERANCE,
    )
    upper(
        "planned_a_vertical_max",
        metrics["planned_a_vertical_max"],
        lim.a_vertical,
        "limit",
        LIMIT_TOLERANCE,
    )
    upper("planned_zone_penetration_max", metrics["planned_zone_penetration_max"], 0.0, "limit")
    rows.append(
        {
            "name": "planned_min_clearance",
            "value": metrics["planned_min_clearance"],
            "limit": scenario.terrain.clearance,
            "pass": bool(
                metrics["planned_min_clearance"]
                >= scenario.terrain.clearance * (1 - LIMIT_TOLERANCE)
            ),
            "kind": "limit (at least)",
        }
    )
    if metrics["planned_min_separation"] is not None:
        rows.append(
            {
                "name": "planned_min_separation",
                "value": metrics["planned_min_separation"],
                "limit": lim.separation,
                "pass": bool(
                    metrics["planned_min_separation"] >= lim.separation * (1 - LIMIT_TOLERANCE)
                ),
                "kind": "limit (at least)",
            }
        )
    rows.append(
        {
            "name": "leader_reached",
            "value": metrics["leader_reached"],
            "limit": True,
            "pass": bool(metrics["leader_reached"]),
            "kind": "planner",
        }
    )
    return rows


def all_pass(metrics: dict[str, Any]) -> bool:
    return all(row["pass"] for row in metrics["bounds"])
