"""The bounds table of a run: which measured numbers are judged, against what, and why they fail.

Each row: ``{"name", "value", "limit", "pass", "kind"}`` plus ``"why"`` where a failure has a
reason beyond the number (a wingman that never formed). ``kind``: ``bound`` (given in
``[bounds]``), ``default bound`` (the paper's claim or the harness's default), ``limit`` (a
``[limits]`` / ``[terrain]`` value the plan must respect), ``flight`` (crashes), ``arrival``.
Every value is one of ``harness.metrics``'s, measured from the saved arrays.
"""

from __future__ import annotations

from typing import Any

FORMATION_DEFAULT_FLAT = 2.0  # m, the paper's claim for the no-obstacle case (Fig. 13)
FORMATION_DEFAULT_OBSTACLES = 8.0  # m, the paper's claim with terrain and zones (Fig. 18)
TRACKING_DEFAULT = 2.0  # m, the paper's claim (Fig. 14)
EXCUSED_SHARE_DEFAULT = 0.5  # at most half of the mission excused
FORMATION_TIME_SHARE_DEFAULT = 0.5  # formed within the first half of the mission
LIMIT_TOLERANCE = 1e-6  # relative slack on the hard limits (float rounding)

# Optional bounds: the [bounds] key, the metric, and whether the metric must stay below it.
OPTIONAL = (
    ("formation_error_p95", True),
    ("formation_error_rms", True),
    ("flown_formation_error_p95", True),
    ("flown_formation_error_rms", True),
    ("formation_shape_error_max", True),
    ("flown_formation_shape_error_max", True),
    ("formation_time_in_bound", False),
)


def has_obstacles(scenario) -> bool:
    return bool(scenario.zones) or scenario.terrain.kind != "flat"


def default_bounds(scenario) -> dict[str, float]:
    """The bounds used when ``[bounds]`` leaves one out: the paper's own claims."""
    return {
        "tracking_error_max": TRACKING_DEFAULT,
        "formation_error_max": (
            FORMATION_DEFAULT_OBSTACLES if has_obstacles(scenario) else FORMATION_DEFAULT_FLAT
        ),
        "formation_excused_share": EXCUSED_SHARE_DEFAULT,
        "formation_time_share": FORMATION_TIME_SHARE_DEFAULT,
    }


def limit_of(scenario, key: str) -> float:
    """The limit in force for a default bound: the scenario's, else the default."""
    given = getattr(scenario.bounds, key)
    return default_bounds(scenario)[key] if given is None else given


def _row(name, value, limit, ok, kind, why=None) -> dict[str, Any]:
    row = {"name": name, "value": value, "limit": limit, "pass": bool(ok), "kind": kind}
    if why and not ok:
        row["why"] = why
    return row


def _upper(name, value, limit, kind, slack=0.0, why=None) -> dict[str, Any]:
    ok = value is not None and value <= limit * (1.0 + slack)
    return _row(name, value, limit, ok, kind, why or beyond(value, limit, "above"))


def _lower(name, value, limit, kind, slack=0.0) -> dict[str, Any]:
    ok = value is not None and value >= limit * (1.0 - slack)
    return _row(name, value, limit, ok, kind, beyond(value, limit, "below"))


def beyond(value, limit, side: str) -> str:
    """The plain reason of a failed row: the value against its limit."""
    if value is None:
        return "nothing to measure it on"
    return f"{format_value(value)} is {side} the limit {format_value(limit)}"


def _crashed(metrics: dict[str, Any]) -> str | None:
    """Which UAVs crashed, when and why ("wingman2 at 0.9 s (nan)")."""
    hits = [
        f"{name} at {format_value(row['crash_time'])} s ({row['crash_reason']})"
        for name, row in metrics.get("per_uav", {}).items()
        if row.get("crash_time") is not None
    ]
    return "crashed: " + ", ".join(hits) if hits else None


def row_values(row: dict[str, Any]) -> tuple[str, str]:
    """A bounds row's value and limit as people read them (``format_value``); a formation
    value that is missing because a wingman never formed reads "never formed"."""
    never = row["value"] is None and "never formed" in row.get("why", "")
    return format_value(row["value"], "never formed" if never else "none"), format_value(
        row["limit"]
    )


def format_value(value: Any, missing: str = "none") -> str:
    """A bounds-table value for people: 4 significant digits, ``missing`` for None."""
    if value is None:
        return missing
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _formation_rows(scenario, metrics: dict[str, Any]) -> list[dict[str, Any]]:
    b = scenario.bounds
    kind = "bound" if b.formation_error_max is not None else "default bound"
    limit = limit_of(scenario, "formation_error_max")
    rows = []
    for prefix in ("", "flown_"):
        never = metrics[f"{prefix}never_formed"]
        why = (
            f"{', '.join(never)} never formed: never within {b.formed_within:g} m of the rigid "
            f"slot for {b.formed_hold:g} s"
            if never
            else None
        )
        value = metrics[f"{prefix}formation_error_max"]
        row = _upper(f"{prefix}formation_error_max", value, limit, kind, why=why)
        if never:
            row["pass"] = False
        elif value is None:
            row["why"] = "no scored step: every step after forming was excused"
        rows.append(row)
    share = limit_of(scenario, "formation_excused_share")
    share_kind = "bound" if b.formation_excused_share is not None else "default bound"
    rows.append(
        _upper("formation_excused_share", metrics["formation_excused_share"], share, share_kind)
    )
    mission = metrics["mission_time"]
    if b.formation_time is not None:
        limit_t, kind_t = b.formation_time, "bound"
    else:
        limit_t = limit_of(scenario, "formation_time_share") * mission
        kind_t = "bound" if b.formation_time_share is not None else "default bound"
    never = metrics["never_formed"]
    why = f"{', '.join(never)} never formed" if never else None
    rows.append(_upper("formation_time", metrics["formation_time"], limit_t, kind_t, why=why))
    for key, below in OPTIONAL:
        given = getattr(b, key)
        if given is not None:
            check = _upper if below else _lower
            rows.append(check(key, metrics[key], given, "bound"))
    return rows


def score_bounds(scenario, metrics: dict[str, Any]) -> list[dict[str, Any]]:
    """The bounds table of ``metrics`` (the output of ``harness.metrics.compute_metrics``)."""
    lim = scenario.limits
    given = scenario.bounds.tracking_error_max
    rows = [
        _upper(
            "tracking_error_max",
            metrics["tracking_error_max"],
            limit_of(scenario, "tracking_error_max"),
            "bound" if given is not None else "default bound",
        ),
        *_formation_rows(scenario, metrics),
        _upper("crashes", metrics["crashes"], 0, "flight", why=_crashed(metrics)),
    ]
    for key, limit in (
        ("planned_v_horizontal_max", lim.v_horizontal),
        ("planned_v_vertical_max", lim.v_vertical),
        ("planned_a_horizontal_max", lim.a_horizontal),
        ("planned_a_vertical_max", lim.a_vertical),
    ):
        rows.append(_upper(key, metrics[key], limit, "limit", LIMIT_TOLERANCE))
    for side in ("planned_", "flown_"):
        rows.append(
            _upper(
                f"{side}zone_penetration_max", metrics[f"{side}zone_penetration_max"], 0.0, "limit"
            )
        )
        rows.append(
            _lower(
                f"{side}min_clearance",
                metrics[f"{side}min_clearance"],
                scenario.terrain.clearance,
                "limit (at least)",
                LIMIT_TOLERANCE,
            )
        )
        if metrics[f"{side}min_separation"] is not None:
            rows.append(
                _lower(
                    f"{side}min_separation",
                    metrics[f"{side}min_separation"],
                    lim.separation,
                    "limit (at least)",
                    LIMIT_TOLERANCE,
                )
            )
    rows.append(
        _upper(
            "planned_arrival_error",
            metrics["planned_arrival_error"],
            scenario.bounds.arrival_within,
            "arrival",
            why="the leader's last planned position is not at the target",
        )
    )
    return rows


def all_pass(metrics: dict[str, Any]) -> bool:
    return all(row["pass"] for row in metrics["bounds"])
